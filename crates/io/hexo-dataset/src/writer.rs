//! [`DatasetWriter`]: episodes of [`Frame`]s in, a dataset of the chosen [`Format`] out, one
//! atomic commit per episode ([`crate::journal`]).

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use hexo_record::DataSource;

use crate::error::{DatasetError, io};
use crate::journal::{DatasetManifest, EpisodeRecord, Format, Journal};
use crate::layout::{ACTION_DIM, Frame, Layout, STATE_DIM};
use crate::parquet_io::{EpisodeTable, FLAGS_KEY, write_episode_table};
use crate::stats::{FeatureStats, ImageHistograms};
use crate::video::{VideoEncoder, VideoOptions};

/// Identity and annotations of one input episode.
#[derive(Clone, Debug, PartialEq)]
pub struct EpisodeMeta {
    /// Unique key (resume, de-duplication), e.g. `rec.mcap:123456:2`.
    pub key: String,
    /// Task text.
    pub task: String,
    /// exo or teleop.
    pub source: DataSource,
    /// Recording file name.
    pub recording: String,
    /// Episode number in the recording.
    pub recording_episode: u32,
    /// Operator's success verdict.
    pub success: bool,
    /// Whether the recording is simulated.
    pub simulated: bool,
}

/// Writer settings.
#[derive(Clone, Debug, Default, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct WriterOptions {
    /// Video encoding (LeRobot formats).
    pub video: VideoOptions,
}

pub use crate::stats::sampled_for_stats;

struct Current {
    meta: EpisodeMeta,
    staging: PathBuf,
    states: Vec<f32>,
    actions: Vec<f32>,
    flags: Vec<i64>,
    image_stats: Vec<ImageHistograms>,
    videos: Vec<VideoEncoder>,
    #[cfg(feature = "hdf5")]
    hdf5: Option<crate::dexvla::Hdf5Episode>,
}

/// Summary after [`DatasetWriter::finish`].
#[derive(Clone, Debug, Default, PartialEq, serde::Serialize)]
pub struct DatasetSummary {
    /// Episodes in the dataset.
    pub episodes: usize,
    /// Frames in the dataset.
    pub frames: usize,
    /// Episodes added by this writer.
    pub added: usize,
    /// Episodes skipped because they were already committed.
    pub skipped: usize,
}

/// Writes one dataset folder.
pub struct DatasetWriter {
    journal: Journal,
    format: Format,
    layout: Layout,
    options: WriterOptions,
    current: Option<Current>,
    added: usize,
    skipped: usize,
    /// The metadata files match the journal (written after the last commit, in this session).
    meta_current: bool,
    /// Metadata files written and not yet synced (synced at [`Self::finish`]).
    unsynced: Vec<PathBuf>,
}

impl DatasetWriter {
    /// Opens (or creates) the dataset at `root`. An existing dataset must be of the same format
    /// and layout; its committed episodes stay, uncommitted leftovers are removed.
    ///
    /// # Errors
    /// [`DatasetError::Incompatible`], [`DatasetError::Io`].
    pub fn open(
        root: &Path,
        format: Format,
        layout: Layout,
        options: WriterOptions,
    ) -> Result<Self, DatasetError> {
        #[cfg(not(feature = "hdf5"))]
        if format == Format::DexVlaHdf5 {
            return Err(DatasetError::Hdf5 {
                path: root.to_owned(),
                reason: "this build of hexo-dataset has no HDF5 support (feature `hdf5`)"
                    .to_owned(),
            });
        }
        let manifest = DatasetManifest {
            format,
            layout: layout.clone(),
            settings: serde_json::to_value(&options).unwrap_or_default(),
            created_by: concat!("hexo-dataset ", env!("CARGO_PKG_VERSION")).to_owned(),
        };
        let journal = Journal::open(root, manifest)?;
        let mut this = Self {
            journal,
            format,
            layout,
            options,
            current: None,
            added: 0,
            meta_current: false,
            skipped: 0,
            unsynced: Vec::new(),
        };
        // A new dataset gets its metadata with its first episode (or at finish, if none).
        if !this.journal.episodes().is_empty() {
            this.write_metadata()?;
            this.meta_current = true;
        }
        Ok(this)
    }

    /// The layout.
    #[must_use]
    pub fn layout(&self) -> &Layout {
        &self.layout
    }

    /// The journal (committed episodes).
    #[must_use]
    pub fn journal(&self) -> &Journal {
        &self.journal
    }

    /// Whether an episode with this key is already committed.
    #[must_use]
    pub fn contains(&self, key: &str) -> bool {
        self.journal.contains(key)
    }

    /// Counts an input episode skipped because it is committed already.
    pub fn note_skipped(&mut self) {
        self.skipped += 1;
    }

    /// Starts an episode (abandoning any episode in progress).
    ///
    /// # Errors
    /// [`DatasetError::Io`], [`DatasetError::Ffmpeg`], [`DatasetError::Hdf5`].
    pub fn begin(&mut self, meta: EpisodeMeta) -> Result<(), DatasetError> {
        self.abort();
        let staging = self.journal.staging_dir()?;
        let mut videos = Vec::new();
        if matches!(self.format, Format::LeRobotV3 | Format::LeRobotV21) {
            for cam in &self.layout.cameras {
                videos.push(VideoEncoder::start(
                    &staging.join(format!("{}.mp4", cam.key())),
                    cam.width,
                    cam.height,
                    self.layout.fps,
                    &self.options.video,
                    self.layout.cameras.len(),
                )?);
            }
        }
        #[cfg(feature = "hdf5")]
        let hdf5 = if self.format == Format::DexVlaHdf5 {
            Some(crate::dexvla::Hdf5Episode::create(
                &staging.join("episode.hdf5"),
                &self.layout,
                &meta,
            )?)
        } else {
            None
        };
        self.current = Some(Current {
            meta,
            staging,
            states: Vec::new(),
            actions: Vec::new(),
            flags: Vec::new(),
            image_stats: vec![ImageHistograms::default(); self.layout.cameras.len()],
            videos,
            #[cfg(feature = "hdf5")]
            hdf5,
        });
        Ok(())
    }

    /// Appends a frame to the episode in progress.
    ///
    /// # Errors
    /// [`DatasetError::SizeMismatch`] for a frame without one image per camera; encoder errors.
    pub fn push(&mut self, frame: &Frame) -> Result<(), DatasetError> {
        let Some(cur) = self.current.as_mut() else {
            return Err(DatasetError::Stage {
                stage: "writer",
                time: frame.source_time,
                reason: "frame outside an episode".to_owned(),
            });
        };
        if frame.images.len() != self.layout.cameras.len() {
            return Err(DatasetError::SizeMismatch {
                what: "frame images",
                expected: self.layout.cameras.len(),
                got: frame.images.len(),
            });
        }
        let k = cur.flags.len();
        cur.states.extend_from_slice(&frame.state);
        cur.actions.extend_from_slice(&frame.action);
        cur.flags.push(i64::from(frame.flags));
        for (v, img) in cur.videos.iter_mut().zip(&frame.images) {
            v.push_jpeg(img, frame.source_time)?;
        }
        // The video encoders keep the image statistics of their cameras; without video (HDF5),
        // the frames are decoded here.
        if !cur.videos.is_empty() {
            return Ok(());
        }
        #[cfg(feature = "hdf5")]
        let mut decoded: Vec<Option<hexo_record::jpeg::RgbImage>> = vec![None; frame.images.len()];
        #[cfg(feature = "hdf5")]
        if let Some(h) = cur.hdf5.as_mut() {
            for (i, img) in frame.images.iter().enumerate() {
                decoded[i] = Some(hexo_record::jpeg::decode_jpeg(img)?);
            }
            h.push(frame, &decoded)?;
        }
        if sampled_for_stats(k) {
            for (i, (acc, cam)) in cur
                .image_stats
                .iter_mut()
                .zip(&self.layout.cameras)
                .enumerate()
            {
                #[cfg(feature = "hdf5")]
                let rgb = match decoded[i].take() {
                    Some(r) => r,
                    None => hexo_record::jpeg::decode_jpeg(&frame.images[i])?,
                };
                #[cfg(not(feature = "hdf5"))]
                let rgb = hexo_record::jpeg::decode_jpeg(&frame.images[i])?;
                if (rgb.width, rgb.height) != (cam.width, cam.height) {
                    return Err(DatasetError::SizeMismatch {
                        what: "camera image size",
                        expected: cam.width as usize * cam.height as usize,
                        got: rgb.width as usize * rgb.height as usize,
                    });
                }
                acc.add(&rgb.data, cam.width, cam.height);
            }
        }
        Ok(())
    }

    /// Frames in the episode in progress.
    #[must_use]
    pub fn current_len(&self) -> usize {
        self.current.as_ref().map_or(0, |c| c.flags.len())
    }

    /// Drops the episode in progress (its staged files are deleted).
    pub fn abort(&mut self) {
        if let Some(cur) = self.current.take() {
            drop(cur.videos);
            let _ = std::fs::remove_dir_all(&cur.staging);
        }
    }

    /// Finishes the episode in progress and commits it. Returns its dataset index, or `None` for
    /// an empty episode (nothing is written).
    ///
    /// # Errors
    /// Encoder, Parquet, HDF5 or I/O errors; the episode is then not committed.
    pub fn end(&mut self) -> Result<Option<usize>, DatasetError> {
        let Some(mut cur) = self.current.take() else {
            return Ok(None);
        };
        let n = cur.flags.len();
        if n == 0 {
            let _ = std::fs::remove_dir_all(&cur.staging);
            return Ok(None);
        }
        let index = self.journal.next_index();
        // The videos first: their encoders hold the image statistics.
        let mut video_moves = Vec::new();
        for ((enc, cam), acc) in std::mem::take(&mut cur.videos)
            .into_iter()
            .zip(&self.layout.cameras)
            .zip(&mut cur.image_stats)
        {
            let encoded = enc.finish()?;
            if encoded.frames != n as u64 {
                return Err(DatasetError::Ffmpeg {
                    path: cur.staging.clone(),
                    reason: format!("encoded {} frames of {n}", encoded.frames),
                });
            }
            *acc = encoded.image_stats;
            video_moves.push((
                cur.staging.join(format!("{}.mp4", cam.key())),
                crate::lerobot::video_path(self.format, &cam.key(), index),
            ));
        }
        let from_index = self.journal.next_frame_index();
        let task_index = self.journal.task_index(&cur.meta.task);
        let fps = self.layout.fps;

        // Statistics (every non-video feature, then the cameras).
        let mut stats = BTreeMap::new();
        let f64s = |v: &[f32]| v.iter().map(|&x| f64::from(x)).collect::<Vec<f64>>();
        stats.insert(
            "observation.state".to_owned(),
            FeatureStats::of_vectors(&f64s(&cur.states), STATE_DIM),
        );
        stats.insert(
            "action".to_owned(),
            FeatureStats::of_vectors(&f64s(&cur.actions), ACTION_DIM),
        );
        #[allow(clippy::cast_precision_loss)]
        let col = |f: &dyn Fn(usize) -> f64| (0..n).map(f).collect::<Vec<f64>>();
        #[allow(clippy::cast_precision_loss)]
        {
            stats.insert(
                FLAGS_KEY.to_owned(),
                FeatureStats::of_vectors(&col(&|k| cur.flags[k] as f64), 1),
            );
            stats.insert(
                "timestamp".to_owned(),
                FeatureStats::of_vectors(
                    &col(&|k| f64::from((k as f64 / f64::from(fps)) as f32)),
                    1,
                ),
            );
            stats.insert(
                "frame_index".to_owned(),
                FeatureStats::of_vectors(&col(&|k| k as f64), 1),
            );
            stats.insert(
                "episode_index".to_owned(),
                FeatureStats::of_vectors(&col(&|_| index as f64), 1),
            );
            stats.insert(
                "index".to_owned(),
                FeatureStats::of_vectors(&col(&|k| (from_index + k) as f64), 1),
            );
            stats.insert(
                "task_index".to_owned(),
                FeatureStats::of_vectors(&col(&|_| task_index as f64), 1),
            );
        }
        for (acc, cam) in cur.image_stats.iter().zip(&self.layout.cameras) {
            stats.insert(cam.key(), acc.stats());
        }

        let mut moves: Vec<(PathBuf, String)> = Vec::new();
        match self.format {
            Format::LeRobotV3 | Format::LeRobotV21 => {
                let table = EpisodeTable {
                    states: &cur.states,
                    actions: &cur.actions,
                    flags: &cur.flags,
                    episode_index: index,
                    from_index,
                    task_index,
                    fps,
                };
                let staged = cur.staging.join("data.parquet");
                write_episode_table(&staged, &table)?;
                moves.push((staged, crate::lerobot::data_path(self.format, index)));
                moves.append(&mut video_moves);
            }
            Format::DexVlaHdf5 =>
            {
                #[cfg(feature = "hdf5")]
                if let Some(h) = cur.hdf5 {
                    h.finish()?;
                    moves.push((
                        cur.staging.join("episode.hdf5"),
                        format!("{}/episode_{index:06}.hdf5", cur.meta.source.name()),
                    ));
                }
            }
        }
        let record = EpisodeRecord {
            index,
            key: cur.meta.key.clone(),
            task: cur.meta.task.clone(),
            task_index,
            source: cur.meta.source,
            length: n,
            from_index,
            recording: cur.meta.recording.clone(),
            recording_episode: cur.meta.recording_episode,
            success: cur.meta.success,
            flagged_frames: cur.flags.iter().filter(|&&f| f != 0).count(),
            stats,
            files: vec![],
        };
        self.journal.commit(record, &moves)?;
        self.added += 1;
        self.meta_current = false;
        self.write_metadata()?;
        self.meta_current = true;
        Ok(Some(index))
    }

    /// Rewrites the format's metadata files from the journal (atomic per file; synced by
    /// [`Self::finish`], see [`crate::journal`]).
    ///
    /// # Errors
    /// JSON / Parquet / I/O errors.
    pub fn write_metadata(&mut self) -> Result<(), DatasetError> {
        let written = match self.format {
            Format::LeRobotV3 | Format::LeRobotV21 => {
                let mut w = crate::lerobot::write_meta(
                    self.format,
                    &self.journal,
                    &self.layout,
                    &self.options.video,
                )?;
                w.push(crate::modality::write_modality(
                    &self.journal.root().join("meta/modality.json"),
                    &self.layout,
                )?);
                w
            }
            Format::DexVlaHdf5 => vec![crate::dexvla::write_meta(&self.journal, &self.layout)?],
        };
        for p in written {
            if !self.unsynced.contains(&p) {
                self.unsynced.push(p);
            }
        }
        Ok(())
    }

    /// Finishes: abandons an unfinished episode, rewrites metadata, removes the staging folder.
    ///
    /// # Errors
    /// As [`Self::write_metadata`].
    pub fn finish(mut self) -> Result<DatasetSummary, DatasetError> {
        self.abort();
        // Written at open and after every commit; again only if a commit's write failed.
        if !self.meta_current {
            self.write_metadata()?;
        }
        crate::journal::sync_files(&self.unsynced)?;
        self.unsynced.clear();
        let staging = self.journal.staging_root();
        if staging.exists() {
            std::fs::remove_dir_all(&staging).map_err(io(&staging))?;
        }
        crate::journal::remove_old_staging(self.journal.root());
        let eps = self.journal.episodes();
        Ok(DatasetSummary {
            episodes: eps.len(),
            frames: eps.iter().map(|e| e.length).sum(),
            added: self.added,
            skipped: self.skipped,
        })
    }
}

impl Drop for DatasetWriter {
    fn drop(&mut self) {
        self.abort();
    }
}
