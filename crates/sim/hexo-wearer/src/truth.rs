//! Ground truth beside each recording, for evaluation: `NAME.truth.csv`, one row per
//! exoskeleton frame.
//!
//! Columns (comma separated, a header line first; angles rad, lengths m, quaternions
//! `w x y z`):
//! ```text
//! t_ns phase holding                                   time, Phase code, toy in hand (0/1)
//! torso_x torso_y torso_z torso_qw torso_qx torso_qy torso_qz   world_from_torso (pelvis origin)
//! {left,right}_ua_q{w,x,y,z}                           torso_from_upper_arm (exo torso frame)
//! {left,right}_gh_{x,y,z}                              glenohumeral offset
//! {left,right}_elbow                                   elbow flexion
//! {left,right}_wr_q{w,x,y,z}                           forearm_from_hand
//! {left,right}_flex{0..4} _opp _spread                 fingers (0 open … 1 closed)
//! head_q{w,x,y,z}                                      torso_from_head
//! toy_x toy_y toy_z                                    the episode's toy
//! ```

use std::fmt::Write as _;
use std::io::{BufRead, BufWriter, Write};
use std::path::{Path, PathBuf};

use hexo_core::Time;
use hexo_exo::human::{ArmPose, HandPose};
use nalgebra::{Isometry3, Point3, Quaternion, Translation3, UnitQuaternion, Vector3};

use crate::error::WearerError;
use crate::script::WearerState;

/// One ground-truth row.
#[derive(Clone, Debug, PartialEq)]
pub struct TruthRow {
    /// Time.
    pub stamp: Time,
    /// Phase code (`Phase::code`).
    pub phase: u8,
    /// Whether the toy is in the hand.
    pub holding: bool,
    /// `world_from_torso` (pelvis origin, upper-body axes).
    pub world_from_torso: Isometry3<f64>,
    /// Arms (left, right), exo torso frame, as the exoskeleton should measure them.
    pub arms: [ArmPose; 2],
    /// `torso_from_head`.
    pub torso_from_head: UnitQuaternion<f64>,
    /// Toy position, world.
    pub toy: Point3<f64>,
}

/// The column names.
#[must_use]
pub fn header() -> String {
    let mut h = String::from(
        "t_ns,phase,holding,torso_x,torso_y,torso_z,torso_qw,torso_qx,torso_qy,torso_qz",
    );
    for s in ["left", "right"] {
        for c in [
            "ua_qw", "ua_qx", "ua_qy", "ua_qz", "gh_x", "gh_y", "gh_z", "elbow", "wr_qw", "wr_qx",
            "wr_qy", "wr_qz", "flex0", "flex1", "flex2", "flex3", "flex4", "opp", "spread",
        ] {
            let _ = write!(h, ",{s}_{c}");
        }
    }
    h.push_str(",head_qw,head_qx,head_qy,head_qz,toy_x,toy_y,toy_z");
    h
}

/// Number of columns.
pub const COLUMNS: usize = 3 + 7 + 2 * 19 + 4 + 3;

/// Writes the ground-truth file.
pub struct TruthWriter {
    path: PathBuf,
    w: BufWriter<std::fs::File>,
    line: String,
}

impl TruthWriter {
    /// Creates `path` and writes the header.
    ///
    /// # Errors
    /// [`WearerError::Io`].
    pub fn create(path: &Path) -> Result<Self, WearerError> {
        let io = |source| WearerError::Io {
            path: path.to_owned(),
            source,
        };
        let f = std::fs::File::create(path).map_err(io)?;
        let mut w = BufWriter::new(f);
        writeln!(w, "{}", header()).map_err(io)?;
        Ok(Self {
            path: path.to_owned(),
            w,
            line: String::with_capacity(1024),
        })
    }

    /// Appends the row of `state` at `stamp`.
    ///
    /// # Errors
    /// [`WearerError::Io`].
    pub fn push(
        &mut self,
        stamp: Time,
        state: &WearerState,
        toy_index: usize,
    ) -> Result<(), WearerError> {
        let l = &mut self.line;
        l.clear();
        let t = state.world_from_torso.translation.vector;
        let q = state.world_from_torso.rotation;
        let _ = write!(
            l,
            "{},{},{},{},{},{},{},{},{},{}",
            stamp.as_nanos(),
            state.phase.code(),
            u8::from(state.holding),
            t.x,
            t.y,
            t.z,
            q.w,
            q.i,
            q.j,
            q.k
        );
        for a in &state.arms {
            let u = a.torso_from_upper_arm;
            let g = a.gh_offset;
            let w = a.forearm_from_hand;
            let h = &a.hand;
            let _ = write!(
                l,
                ",{},{},{},{},{},{},{},{},{},{},{},{}",
                u.w, u.i, u.j, u.k, g.x, g.y, g.z, a.elbow_flexion, w.w, w.i, w.j, w.k
            );
            for f in h.flexion {
                let _ = write!(l, ",{f}");
            }
            let _ = write!(l, ",{},{}", h.thumb_opposition, h.spread);
        }
        let hq = state.torso_from_head;
        debug_assert_eq!(toy_index, state.toy_index);
        let toy = state.toy.translation.vector;
        let _ = write!(
            l,
            ",{},{},{},{},{},{},{}",
            hq.w, hq.i, hq.j, hq.k, toy.x, toy.y, toy.z
        );
        writeln!(self.w, "{l}").map_err(|source| WearerError::Io {
            path: self.path.clone(),
            source,
        })
    }

    /// Flushes the file.
    ///
    /// # Errors
    /// [`WearerError::Io`].
    pub fn finish(mut self) -> Result<(), WearerError> {
        self.w.flush().map_err(|source| WearerError::Io {
            path: self.path.clone(),
            source,
        })
    }
}

fn quat(v: &[f64]) -> UnitQuaternion<f64> {
    UnitQuaternion::from_quaternion(Quaternion::new(v[0], v[1], v[2], v[3]))
}

/// Reads a ground-truth file.
///
/// # Errors
/// [`WearerError::Io`], [`WearerError::Truth`] naming the line.
pub fn read_truth(path: &Path) -> Result<Vec<TruthRow>, WearerError> {
    let f = std::fs::File::open(path).map_err(|source| WearerError::Io {
        path: path.to_owned(),
        source,
    })?;
    let mut rows = Vec::new();
    for (i, line) in std::io::BufReader::new(f).lines().enumerate() {
        let line = line.map_err(|source| WearerError::Io {
            path: path.to_owned(),
            source,
        })?;
        let bad = |what: String| WearerError::Truth {
            path: path.to_owned(),
            line: i + 1,
            what,
        };
        if i == 0 {
            if line != header() {
                return Err(bad("not a hexo-wearer ground-truth header".into()));
            }
            continue;
        }
        let v: Vec<f64> = line
            .split(',')
            .map(str::parse::<f64>)
            .collect::<Result<_, _>>()
            .map_err(|e| bad(format!("{e}")))?;
        if v.len() != COLUMNS {
            return Err(bad(format!("{} columns, expected {COLUMNS}", v.len())));
        }
        if v.iter().any(|x| !x.is_finite()) {
            return Err(bad("non-finite value".into()));
        }
        let arm = |o: usize| ArmPose {
            torso_from_upper_arm: quat(&v[o..o + 4]),
            gh_offset: Vector3::new(v[o + 4], v[o + 5], v[o + 6]),
            elbow_flexion: v[o + 7],
            forearm_from_hand: quat(&v[o + 8..o + 12]),
            hand: HandPose {
                flexion: [v[o + 12], v[o + 13], v[o + 14], v[o + 15], v[o + 16]],
                thumb_opposition: v[o + 17],
                spread: v[o + 18],
            },
        };
        #[allow(clippy::cast_possible_truncation, clippy::cast_sign_loss)]
        rows.push(TruthRow {
            stamp: Time(v[0] as i64),
            phase: v[1] as u8,
            holding: v[2] > 0.5,
            world_from_torso: Isometry3::from_parts(
                Translation3::new(v[3], v[4], v[5]),
                quat(&v[6..10]),
            ),
            arms: [arm(10), arm(29)],
            torso_from_head: quat(&v[48..52]),
            toy: Point3::new(v[52], v[53], v[54]),
        });
    }
    Ok(rows)
}

/// The ground-truth file of a recording: `episode_000.mcap` → `episode_000.truth.csv`.
#[must_use]
pub fn truth_path(recording: &Path) -> PathBuf {
    recording.with_extension("truth.csv")
}

/// The truth row nearest to `t` (rows sorted by time).
#[must_use]
pub fn nearest(rows: &[TruthRow], t: Time) -> Option<&TruthRow> {
    let i = rows.partition_point(|r| r.stamp < t);
    match (i.checked_sub(1).and_then(|j| rows.get(j)), rows.get(i)) {
        (Some(a), Some(b)) => Some(if (t - a.stamp).0.abs() <= (b.stamp - t).0.abs() {
            a
        } else {
            b
        }),
        (a, b) => a.or(b),
    }
}
