//! DexVLA's HDF5 layout (act-plus-plus style, one file per episode), as its loader reads it
//! (`data_utils/utils.py`, `EpisodicDataset.load_from_h5`, `get_norm_stats`):
//!
//! ```text
//! DIR/{exo,teleop}/episode_NNNNNN.hdf5     one folder per source: DexVLA mixes folders with
//!                                          TASK_CONFIGS[...]["sample_weights"]
//!   attrs: sim (bool), compress (false), source, task, fps, episode_index, hexo_key
//!   /action                    (T, 33) f32   layout of `crate::layout`
//!   /language_raw              (1,)  utf-8   task text
//!   /observations/qpos         (T, 41) f32   state
//!   /observations/joint_positions (T, 41) f32  same as qpos (README layout)
//!   /observations/qvel         (T, 41) f32   finite-difference velocity of qpos, rad/s
//!   /observations/images/<cam> (T, H, W, 3) u8 RGB, chunks (1, H, W, 3)   cam: head, left_wrist, right_wrist
//! DIR/dexvla_task_config.json              a TASK_CONFIGS entry for these folders
//! ```

use crate::error::DatasetError;
use crate::journal::{Journal, write_file_derived};
use crate::layout::Layout;

/// An HDF5 episode being written.
#[cfg(feature = "hdf5")]
pub struct Hdf5Episode {
    path: std::path::PathBuf,
    file: hdf5_metno::File,
    qpos: hdf5_metno::Dataset,
    joint_positions: hdf5_metno::Dataset,
    qvel: hdf5_metno::Dataset,
    action: hdf5_metno::Dataset,
    images: Vec<(hdf5_metno::Dataset, u32, u32)>,
    prev_state: Option<[f32; crate::layout::STATE_DIM]>,
    fps: f32,
    n: usize,
    /// Rows of the state (qpos and joint_positions), qvel and action not yet written (one HDF5
    /// write per [`ROW_BLOCK`] frames instead of a resize and a write per frame and dataset).
    pending: [Vec<f32>; 3],
    /// Frames written to the low-dimensional datasets so far.
    written: usize,
}

/// Frames of low-dimensional data per HDF5 write (= the datasets' chunk rows).
#[cfg(feature = "hdf5")]
const ROW_BLOCK: usize = 256;

#[cfg(feature = "hdf5")]
impl Hdf5Episode {
    /// Creates the file and its growable datasets.
    ///
    /// # Errors
    /// [`DatasetError::Hdf5`].
    pub fn create(
        path: &std::path::Path,
        layout: &Layout,
        meta: &crate::writer::EpisodeMeta,
    ) -> Result<Self, DatasetError> {
        use crate::layout::{ACTION_DIM, STATE_DIM};
        use hdf5_metno::types::VarLenUnicode;
        let e = |err: hdf5_metno::Error| DatasetError::Hdf5 {
            path: path.to_owned(),
            reason: err.to_string(),
        };
        let file = hdf5_metno::File::create(path).map_err(e)?;
        let obs = file.create_group("observations").map_err(e)?;
        let imgs = obs.create_group("images").map_err(e)?;
        let grow2 = |g: &hdf5_metno::Group, name: &str, dim: usize| {
            g.new_dataset::<f32>()
                .chunk((256, dim))
                .shape((0.., dim))
                .create(name)
                .map_err(e)
        };
        let qpos = grow2(&obs, "qpos", STATE_DIM)?;
        let joint_positions = grow2(&obs, "joint_positions", STATE_DIM)?;
        let qvel = grow2(&obs, "qvel", STATE_DIM)?;
        let action = grow2(&file, "action", ACTION_DIM)?;
        let mut images = Vec::new();
        for cam in &layout.cameras {
            let (h, w) = (cam.height as usize, cam.width as usize);
            let ds = imgs
                .new_dataset::<u8>()
                .chunk((1, h, w, 3))
                .shape((0.., h, w, 3))
                .create(cam.camera.name())
                .map_err(e)?;
            images.push((ds, cam.width, cam.height));
        }
        let text: VarLenUnicode =
            meta.task
                .parse()
                .map_err(|err: hdf5_metno::types::StringError| DatasetError::Hdf5 {
                    path: path.to_owned(),
                    reason: err.to_string(),
                })?;
        file.new_dataset_builder()
            .with_data(&[text])
            .create("language_raw")
            .map_err(e)?;
        let attr_str = |name: &str, v: &str| -> Result<(), DatasetError> {
            let v: VarLenUnicode =
                v.parse()
                    .map_err(|err: hdf5_metno::types::StringError| DatasetError::Hdf5 {
                        path: path.to_owned(),
                        reason: err.to_string(),
                    })?;
            file.new_attr::<VarLenUnicode>()
                .create(name)
                .and_then(|a| a.write_scalar(&v))
                .map_err(e)
        };
        attr_str("source", meta.source.name())?;
        attr_str("task", &meta.task)?;
        attr_str("hexo_key", &meta.key)?;
        file.new_attr::<bool>()
            .create("sim")
            .and_then(|a| a.write_scalar(&meta.simulated))
            .map_err(e)?;
        file.new_attr::<bool>()
            .create("compress")
            .and_then(|a| a.write_scalar(&false))
            .map_err(e)?;
        file.new_attr::<bool>()
            .create("success")
            .and_then(|a| a.write_scalar(&meta.success))
            .map_err(e)?;
        file.new_attr::<u32>()
            .create("fps")
            .and_then(|a| a.write_scalar(&layout.fps))
            .map_err(e)?;
        #[allow(clippy::cast_precision_loss)]
        let fps = layout.fps as f32;
        Ok(Self {
            path: path.to_owned(),
            file,
            qpos,
            joint_positions,
            qvel,
            action,
            images,
            prev_state: None,
            fps,
            n: 0,
            pending: Default::default(),
            written: 0,
        })
    }

    /// Appends a frame (`images` decoded, in layout order).
    ///
    /// # Errors
    /// [`DatasetError::Hdf5`], [`DatasetError::SizeMismatch`].
    pub fn push(
        &mut self,
        frame: &crate::layout::Frame,
        images: &[Option<hexo_record::jpeg::RgbImage>],
    ) -> Result<(), DatasetError> {
        use crate::layout::STATE_DIM;
        use ndarray::{ArrayView4, s};
        let e = |err: hdf5_metno::Error| DatasetError::Hdf5 {
            path: self.path.clone(),
            reason: err.to_string(),
        };
        let k = self.n;
        let qv: Vec<f32> = match &self.prev_state {
            Some(p) => frame
                .state
                .iter()
                .zip(p)
                .map(|(a, b)| (a - b) * self.fps)
                .collect(),
            None => vec![0.0; STATE_DIM],
        };
        for (buf, row) in
            self.pending
                .iter_mut()
                .zip([&frame.state[..], &qv[..], &frame.action[..]])
        {
            buf.extend_from_slice(row);
        }
        for ((ds, w, h), img) in self.images.iter().zip(images) {
            let Some(img) = img else {
                return Err(DatasetError::SizeMismatch {
                    what: "hdf5 image",
                    expected: 1,
                    got: 0,
                });
            };
            if (img.width, img.height) != (*w, *h) {
                return Err(DatasetError::SizeMismatch {
                    what: "camera image size",
                    expected: (*w as usize) * (*h as usize),
                    got: img.width as usize * img.height as usize,
                });
            }
            let (h, w) = (*h as usize, *w as usize);
            ds.resize((k + 1, h, w, 3)).map_err(e)?;
            let view = ArrayView4::from_shape((1, h, w, 3), &img.data[..]).map_err(|x| {
                DatasetError::Hdf5 {
                    path: self.path.clone(),
                    reason: x.to_string(),
                }
            })?;
            ds.write_slice(view, s![k..k + 1, .., .., ..]).map_err(e)?;
        }
        self.prev_state = Some(frame.state);
        self.n += 1;
        if self.n - self.written >= ROW_BLOCK {
            self.write_rows()?;
        }
        Ok(())
    }

    /// Writes the pending low-dimensional rows.
    fn write_rows(&mut self) -> Result<(), DatasetError> {
        use crate::layout::{ACTION_DIM, STATE_DIM};
        use ndarray::{ArrayView2, s};
        let (from, to) = (self.written, self.n);
        if to == from {
            return Ok(());
        }
        let e = |err: hdf5_metno::Error| DatasetError::Hdf5 {
            path: self.path.clone(),
            reason: err.to_string(),
        };
        for (ds, buf, dim) in [
            (&self.qpos, &self.pending[0], STATE_DIM),
            (&self.joint_positions, &self.pending[0], STATE_DIM),
            (&self.qvel, &self.pending[1], STATE_DIM),
            (&self.action, &self.pending[2], ACTION_DIM),
        ] {
            ds.resize((to, dim)).map_err(e)?;
            let view = ArrayView2::from_shape((to - from, dim), &buf[..]).map_err(|x| {
                DatasetError::Hdf5 {
                    path: self.path.clone(),
                    reason: x.to_string(),
                }
            })?;
            ds.write_slice(view, s![from..to, ..]).map_err(e)?;
        }
        for buf in &mut self.pending {
            buf.clear();
        }
        self.written = to;
        Ok(())
    }

    /// Flushes and closes the file.
    ///
    /// # Errors
    /// [`DatasetError::Hdf5`].
    pub fn finish(mut self) -> Result<(), DatasetError> {
        self.write_rows()?;
        self.file.flush().map_err(|err| DatasetError::Hdf5 {
            path: self.path.clone(),
            reason: err.to_string(),
        })?;
        drop(self.file);
        Ok(())
    }
}

/// Writes `dexvla_task_config.json` (a `TASK_CONFIGS` entry: folders, sample weights in
/// proportion to their frames, camera names, longest episode) from the journal (not synced: see
/// [`write_file_derived`]); returns its path.
///
/// # Errors
/// I/O or JSON errors.
pub fn write_meta(journal: &Journal, layout: &Layout) -> Result<std::path::PathBuf, DatasetError> {
    let root = journal.root();
    let eps = journal.episodes();
    let mut dirs = Vec::new();
    let mut weights = Vec::new();
    for src in ["exo", "teleop"] {
        let frames: usize = eps
            .iter()
            .filter(|e| e.source.name() == src)
            .map(|e| e.length)
            .sum();
        if frames > 0 {
            dirs.push(root.join(src).display().to_string());
            weights.push(frames);
        }
    }
    let v = serde_json::json!({
        "dataset_dir": dirs,
        "sample_weights": weights,
        "episode_len": eps.iter().map(|e| e.length).max().unwrap_or(0),
        "camera_names": layout.cameras.iter().map(|c| c.camera.name()).collect::<Vec<_>>(),
        "fps": layout.fps,
        "tasks": journal.tasks(),
    });
    let path = root.join("dexvla_task_config.json");
    let bytes = serde_json::to_vec_pretty(&v).map_err(|source| DatasetError::Json {
        path: path.clone(),
        source,
    })?;
    write_file_derived(&path, &bytes)
}
