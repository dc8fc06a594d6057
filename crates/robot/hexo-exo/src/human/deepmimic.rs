//! DeepMimic motion clips (`xbpeng/DeepMimic`, `data/motions/humanoid3d_*.txt`): JSON with a
//! `"Frames"` array; each frame is 44 numbers:
//!
//! ```text
//! [dt, root_pos(3), root_rot(4), chest(4), neck(4), r_hip(4), r_knee(1), r_ankle(4),
//!  r_shoulder(4), r_elbow(1), l_hip(4), l_knee(1), l_ankle(4), l_shoulder(4), l_elbow(1)]
//! ```
//!
//! `dt` is the frame's duration (the next frame starts `dt` later); positions are metres, the
//! world is Y-up; quaternions are `[w, x, y, z]` local rotations in the parent (the humanoid3d
//! character's joints have no rest rotation); elbows are 1-DoF angles about the character's +Z,
//! positive = flexion. The character faces +X with its right side on +Z, arms hanging at rest.
//! There are no wrists and no fingers: the hand is rigid with the forearm, the shoulder girdle
//! does not move. The arm segments come from the character's joint positions by the rule every
//! import uses ([`super::segments`]); for this hinge elbow that is the file's own shoulder
//! rotation and elbow angle, except that a hyperextended elbow stays a negative flexion.

use std::path::Path;

use nalgebra::{
    Isometry3, Matrix3, Point3, Quaternion, Rotation3, Translation3, UnitQuaternion, Vector3,
};

use super::segments::{ArmSample, arm_frames};
use super::{ArmPose, HumanFrame, HumanMotion, Skeleton, SkeletonArm};
use crate::error::MotionError;
use hexo_core::Time;
use hexo_robot::Side;

/// Numbers per frame.
pub const FRAME_LEN: usize = 44;

#[derive(serde::Deserialize)]
struct File {
    #[serde(rename = "Frames")]
    frames: Vec<Vec<f64>>,
}

/// A parsed clip.
#[derive(Clone, Debug, PartialEq)]
pub struct DeepMimic {
    /// File name, for messages.
    pub origin: String,
    /// Raw frames; shape (n_frames × 44).
    pub frames: Vec<[f64; FRAME_LEN]>,
}

/// `dm_from_torso`: the torso frame's axes (x forward, y left, z up) in DeepMimic coordinates
/// (forward +X, left −Z, up +Y).
#[must_use]
pub fn dm_from_torso() -> UnitQuaternion<f64> {
    let m = Matrix3::from_columns(&[Vector3::x(), -Vector3::z(), Vector3::y()]);
    UnitQuaternion::from_rotation_matrix(&Rotation3::from_matrix_unchecked(m))
}

impl DeepMimic {
    /// Reads a clip.
    ///
    /// # Errors
    /// [`MotionError::Io`], [`MotionError::DeepMimic`].
    pub fn load(path: &Path) -> Result<Self, MotionError> {
        let text = std::fs::read_to_string(path).map_err(|source| MotionError::Io {
            path: path.to_path_buf(),
            source,
        })?;
        Self::parse(&text, &path.display().to_string())
    }

    /// Parses clip text; `origin` names it in errors.
    ///
    /// # Errors
    /// [`MotionError::DeepMimic`]: invalid JSON (with line and column), a frame of the wrong
    /// length, a used quaternion (root, chest, shoulders) more than [`UNIT_TOLERANCE`] off unit
    /// norm, a non-positive `dt` before the last frame.
    pub fn parse(text: &str, origin: &str) -> Result<Self, MotionError> {
        let err = |frame: usize, what: String| MotionError::DeepMimic {
            origin: origin.to_string(),
            frame,
            what,
        };
        let file: File = serde_json::from_str(text)
            .map_err(|e| err(usize::MAX, format!("invalid JSON: {e}")))?;
        if file.frames.is_empty() {
            return Err(err(usize::MAX, "no frames".into()));
        }
        let n = file.frames.len();
        let mut frames = Vec::with_capacity(n);
        for (i, f) in file.frames.iter().enumerate() {
            let arr: [f64; FRAME_LEN] = f
                .as_slice()
                .try_into()
                .map_err(|_| err(i, format!("{} numbers, expected {FRAME_LEN}", f.len())))?;
            if i + 1 < n && arr[0] <= 0.0 {
                return Err(err(
                    i,
                    format!(
                        "duration {} s must be positive (time must increase)",
                        arr[0]
                    ),
                ));
            }
            for (name, at) in QUATS {
                let q = &arr[at..at + 4];
                let norm = q.iter().map(|v| v * v).sum::<f64>().sqrt();
                if (norm - 1.0).abs() > UNIT_TOLERANCE {
                    return Err(err(
                        i,
                        format!(
                            "{name} quaternion has norm {norm:.6} (used fields must be within {UNIT_TOLERANCE} of 1)"
                        ),
                    ));
                }
            }
            frames.push(arr);
        }
        Ok(Self {
            origin: origin.to_string(),
            frames,
        })
    }

    /// Frame start times, s; shape (n_frames).
    #[must_use]
    pub fn times(&self) -> Vec<f64> {
        let mut t = 0.0;
        self.frames
            .iter()
            .map(|f| {
                let now = t;
                t += f[0];
                now
            })
            .collect()
    }

    /// The clip in the exoskeleton's terms (see [`super`] for the frames).
    ///
    /// # Errors
    /// [`MotionError::Frame`] from validation.
    pub fn to_human(&self) -> Result<HumanMotion, MotionError> {
        let c = dm_from_torso();
        let ci = c.inverse();
        let quat = |f: &[f64; FRAME_LEN], at: usize| {
            UnitQuaternion::from_quaternion(Quaternion::new(f[at], f[at + 1], f[at + 2], f[at + 3]))
        };
        let times = self.times();
        let skeleton = self.skeleton();
        let mut frames = Vec::with_capacity(self.frames.len());
        let mut samples: [Vec<ArmSample>; 2] = Default::default();
        for (i, (f, t)) in self.frames.iter().zip(times).enumerate() {
            let root = quat(f, 4);
            let chest = quat(f, 8);
            let dm_world_from_torso = root * chest * c;
            // The chest joint sits 0.236 m above the root (humanoid3d.txt).
            let chest_pos =
                Vector3::new(f[1], f[2], f[3]) + root * Vector3::new(0.0, 0.236_151, 0.0);
            let world_from_torso =
                Isometry3::from_parts(Translation3::from(ci * chest_pos), ci * dm_world_from_torso);
            // The segment frames from the joint positions (`segments`), the shoulder's rotation
            // giving the twist where the arm is straight; the hand is rigid with the forearm.
            let torso_from_world = world_from_torso.inverse();
            for (k, (side, shoulder)) in [(Side::Left, 39), (Side::Right, 25)]
                .into_iter()
                .enumerate()
            {
                let [s, e, w] = skeleton.arm_points(i, side);
                samples[k].push(ArmSample {
                    shoulder: torso_from_world * s,
                    elbow: torso_from_world * e,
                    wrist: torso_from_world * w,
                    upper_arm_bone: ci * quat(f, shoulder) * c,
                    hand: None,
                });
            }
            frames.push(HumanFrame {
                stamp: Time::from_secs_f64(t),
                world_from_torso,
                pelvis_from_torso: Some(ci * chest * c),
                left: ArmPose::hanging(0.0),
                right: ArmPose::hanging(0.0),
            });
        }
        for (k, side) in Side::BOTH.into_iter().enumerate() {
            for (frame, s) in frames.iter_mut().zip(arm_frames(&samples[k])) {
                let arm = frame.arm_mut(side);
                arm.torso_from_upper_arm = s.torso_from_upper_arm;
                arm.elbow_flexion = s.elbow_flexion;
            }
        }
        HumanMotion::new(self.origin.clone(), frames, false, false)?.with_skeleton(skeleton)
    }

    /// The humanoid3d character's joint positions in every frame (world Z-up, metres), by
    /// forward kinematics over [`HUMANOID3D`].
    #[must_use]
    pub fn skeleton(&self) -> Skeleton {
        let ci = dm_from_torso().inverse();
        let mut positions = Vec::with_capacity(self.frames.len() * HUMANOID3D.len());
        let mut world: Vec<Isometry3<f64>> = Vec::with_capacity(HUMANOID3D.len());
        for f in &self.frames {
            world.clear();
            for j in &HUMANOID3D {
                let rot = match j.dof {
                    Dof::Root | Dof::Fixed => UnitQuaternion::identity(),
                    Dof::Spherical(at) => UnitQuaternion::from_quaternion(Quaternion::new(
                        f[at],
                        f[at + 1],
                        f[at + 2],
                        f[at + 3],
                    )),
                    Dof::Revolute(at) => UnitQuaternion::from_axis_angle(&Vector3::z_axis(), f[at]),
                };
                let local = match j.parent {
                    None => Isometry3::from_parts(
                        Translation3::new(f[1], f[2], f[3]),
                        UnitQuaternion::from_quaternion(Quaternion::new(f[4], f[5], f[6], f[7])),
                    ),
                    Some(_) => Isometry3::from_parts(Translation3::from(j.offset), rot),
                };
                let w = j.parent.map_or(local, |p| world[p] * local);
                positions.push(Point3::from(ci * w.translation.vector));
                world.push(w);
            }
        }
        Skeleton {
            names: HUMANOID3D.iter().map(|j| j.name.to_owned()).collect(),
            parents: HUMANOID3D.iter().map(|j| j.parent).collect(),
            positions,
            arms: [
                SkeletonArm {
                    shoulder: 12,
                    elbow: 13,
                    wrist: 14,
                },
                SkeletonArm {
                    shoulder: 6,
                    elbow: 7,
                    wrist: 8,
                },
            ],
        }
    }
}

/// How a humanoid3d joint moves, with its offset in a frame where it has one.
#[derive(Clone, Copy, Debug)]
enum Dof {
    Root,
    Spherical(usize),
    Revolute(usize),
    Fixed,
}

#[derive(Clone, Copy, Debug)]
struct Joint {
    name: &'static str,
    parent: Option<usize>,
    /// Attachment in the parent, DeepMimic coordinates (Y up, +Z right), m.
    offset: Vector3<f64>,
    dof: Dof,
}

const fn joint(name: &'static str, parent: Option<usize>, offset: [f64; 3], dof: Dof) -> Joint {
    Joint {
        name,
        parent,
        offset: Vector3::new(offset[0], offset[1], offset[2]),
        dof,
    }
}

/// The humanoid3d character (DeepMimic `data/characters/humanoid3d.txt`: joint IDs, parents
/// and `AttachX/Y/Z`), in its ID order; the frame offsets of the rotations are the motion
/// format's.
const HUMANOID3D: [Joint; 15] = [
    joint("root", None, [0.0, 0.0, 0.0], Dof::Root),
    joint("chest", Some(0), [0.0, 0.236_151, 0.0], Dof::Spherical(8)),
    joint("neck", Some(1), [0.0, 0.223_894, 0.0], Dof::Spherical(12)),
    joint(
        "right_hip",
        Some(0),
        [0.0, 0.0, 0.084_887],
        Dof::Spherical(16),
    ),
    joint(
        "right_knee",
        Some(3),
        [0.0, -0.421_546, 0.0],
        Dof::Revolute(20),
    ),
    joint(
        "right_ankle",
        Some(4),
        [0.0, -0.409_870, 0.0],
        Dof::Spherical(21),
    ),
    joint(
        "right_shoulder",
        Some(1),
        [-0.024_05, 0.243_50, 0.183_11],
        Dof::Spherical(25),
    ),
    joint(
        "right_elbow",
        Some(6),
        [0.0, -0.274_788, 0.0],
        Dof::Revolute(29),
    ),
    joint("right_wrist", Some(7), [0.0, -0.258_947, 0.0], Dof::Fixed),
    joint(
        "left_hip",
        Some(0),
        [0.0, 0.0, -0.084_887],
        Dof::Spherical(30),
    ),
    joint(
        "left_knee",
        Some(9),
        [0.0, -0.421_546, 0.0],
        Dof::Revolute(34),
    ),
    joint(
        "left_ankle",
        Some(10),
        [0.0, -0.409_870, 0.0],
        Dof::Spherical(35),
    ),
    joint(
        "left_shoulder",
        Some(1),
        [-0.024_05, 0.243_50, -0.183_11],
        Dof::Spherical(39),
    ),
    joint(
        "left_elbow",
        Some(12),
        [0.0, -0.274_788, 0.0],
        Dof::Revolute(43),
    ),
    joint("left_wrist", Some(13), [0.0, -0.258_947, 0.0], Dof::Fixed),
];

/// The quaternion fields this reader uses and their offsets in a frame. They are checked and
/// normalised; the others (neck, hips, ankles) are not read here and not checked (the shipped
/// `humanoid3d_kick.txt` has a right-hip quaternion 42 % off unit norm).
const QUATS: [(&str, usize); 4] = [
    ("root", 4),
    ("chest", 8),
    ("right shoulder", 25),
    ("left shoulder", 39),
];

/// Largest accepted |‖q‖ − 1| of a used quaternion; within it the quaternion is normalised (the
/// shipped clips reach 1.7 %, `humanoid3d_jump.txt`'s shoulders).
pub const UNIT_TOLERANCE: f64 = 0.05;

#[cfg(test)]
mod tests {
    use super::*;

    fn frame(dt: f64, l_shoulder: [f64; 4], l_elbow: f64) -> String {
        let mut v = vec![
            dt, 0.0, 0.9, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0,
        ];
        v.extend([1.0, 0.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0]); // r hip, r knee, r ankle
        v.extend([1.0, 0.0, 0.0, 0.0, 0.3]); // r shoulder, r elbow
        v.extend([1.0, 0.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0]); // l hip, l knee, l ankle
        v.extend(l_shoulder);
        v.push(l_elbow);
        assert_eq!(v.len(), FRAME_LEN);
        format!(
            "[{}]",
            v.iter().map(f64::to_string).collect::<Vec<_>>().join(", ")
        )
    }

    #[test]
    fn parses_and_converts_axes() {
        // Left shoulder rotated +90° about the character's forward axis (+X): the arm swings out
        // sideways (abduction) in DeepMimic's Y-up frame.
        let h = std::f64::consts::FRAC_1_SQRT_2;
        let text = format!(
            "{{\"Loop\": \"wrap\", \"Frames\": [{}, {}, {}]}}",
            frame(0.1, [1.0, 0.0, 0.0, 0.0], 0.0),
            frame(0.2, [h, h, 0.0, 0.0], 1.2),
            frame(0.2, [1.0, 0.0, 0.0, 0.0], 0.5)
        );
        let clip = DeepMimic::parse(&text, "inline").expect("parse");
        assert_eq!(clip.times(), vec![0.0, 0.1, 0.30000000000000004]);
        let m = clip.to_human().expect("human");
        assert!(!m.has_wrists && !m.has_fingers);
        let f1 = &m.frames[1];
        // Abduction in the torso frame: the left arm points left (+y).
        let dir = f1.left.torso_from_upper_arm * -Vector3::z();
        assert!((dir - Vector3::y()).norm() < 1e-9, "{dir}");
        assert!((f1.left.elbow_flexion - 1.2).abs() < 1e-12);
        // DeepMimic's own forearm direction, shoulder · Rz(elbow) · (0, −1, 0) in its Y-up
        // frame, is ours after the axis change: its elbow axis (+Z, the right) is our −y.
        let shoulder = UnitQuaternion::from_quaternion(Quaternion::new(h, h, 0.0, 0.0));
        let dm_dir =
            shoulder * (UnitQuaternion::from_axis_angle(&Vector3::z_axis(), 1.2) * -Vector3::y());
        let ours = f1.left.torso_from_forearm() * -Vector3::z();
        assert!((dm_from_torso().inverse() * dm_dir - ours).norm() < 1e-12);
        // The skeleton: the left upper arm points where the mapped segment does, the forearm
        // too, with humanoid3d's lengths; chest at identity → trunk identity.
        let s = m.skeleton.as_ref().expect("skeleton");
        let [sh, el, wr] = s.arm_points(1, hexo_robot::Side::Left);
        assert!(((el - sh).norm() - 0.274_788).abs() < 1e-9);
        assert!(((wr - el).norm() - 0.258_947).abs() < 1e-9);
        let r = f1.world_from_torso.rotation;
        assert!(((el - sh).normalize() - r * dir).norm() < 1e-9);
        assert!(((wr - el).normalize() - r * ours).norm() < 1e-9);
        assert!(sh.y > 0.1, "left is +y: {sh}");
        assert!(f1.pelvis_from_torso.expect("trunk").angle() < 1e-12);
        // World: Y-up metres → Z-up: root at height 0.9 plus the chest offset.
        assert!(
            (f1.world_from_torso.translation.vector - Vector3::new(0.0, 0.0, 0.9 + 0.236_151))
                .norm()
                < 1e-9
        );
    }

    #[test]
    fn bad_clips_are_errors_naming_the_frame() {
        let good = frame(0.1, [1.0, 0.0, 0.0, 0.0], 0.0);
        let short = "[0.1, 1, 2]";
        let e = DeepMimic::parse(&format!("{{\"Frames\": [{good}, {short}]}}"), "x")
            .expect_err("short");
        assert!(matches!(e, MotionError::DeepMimic { frame: 1, .. }), "{e}");
        let bad_q = frame(0.1, [2.0, 0.0, 0.0, 0.0], 0.0);
        let e = DeepMimic::parse(&format!("{{\"Frames\": [{bad_q}]}}"), "x").expect_err("quat");
        assert!(e.to_string().contains("left shoulder"), "{e}");
        let zero_dt = frame(0.0, [1.0, 0.0, 0.0, 0.0], 0.0);
        let e =
            DeepMimic::parse(&format!("{{\"Frames\": [{zero_dt}, {good}]}}"), "x").expect_err("dt");
        assert!(matches!(e, MotionError::DeepMimic { frame: 0, .. }), "{e}");
        let e = DeepMimic::parse("{\"Frames\": [[1, 2,", "x").expect_err("json");
        assert!(e.to_string().contains("line"), "{e}");
    }
}
