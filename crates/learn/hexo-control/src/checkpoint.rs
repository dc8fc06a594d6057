//! Checkpoint directories: weights, optimiser state, counters and the config, written atomically.
//!
//! ```text
//! <run>/checkpoints/
//!   latest                      text: the name of the newest checkpoint directory
//!   iter_000100/
//!     model.safetensors         actor.layers.{k}.{weight,bias} [out, in] / [out], actor.log_std [n_a],
//!                               critic.layers.{k}.{weight,bias}; f32; metadata obs_dim, action_dim, activation
//!     optimizer.safetensors     adam.{m,v}.<param name>; metadata step
//!     state.json                iteration, env steps, learning rate, curriculum, counters
//!     config.toml               the resolved ControllerConfig
//! ```
//!
//! A checkpoint is written into `iter_N.tmp` and renamed, then `latest` is replaced the same
//! way, so a training killed at any moment leaves the previous checkpoint intact.
//! Only this module reads or writes safetensors; the trainer (tch) and the runtime (plain Rust)
//! both go through it.

use std::collections::HashMap;
use std::path::{Path, PathBuf};

use safetensors::{Dtype, SafeTensors};
use serde::{Deserialize, Serialize};

use crate::ControlError;
use crate::config::ControllerConfig;
use crate::env::TaskState;

/// Weights file name.
pub const MODEL_FILE: &str = "model.safetensors";
/// Optimiser-state file name.
pub const OPTIMIZER_FILE: &str = "optimizer.safetensors";
/// Counters file name.
pub const STATE_FILE: &str = "state.json";
/// Config file name.
pub const CONFIG_FILE: &str = "config.toml";
/// Pointer to the newest checkpoint, inside the checkpoints directory.
pub const LATEST_FILE: &str = "latest";

/// One f32 tensor, row-major.
#[derive(Clone, Debug, PartialEq)]
pub struct NamedTensor {
    /// Name, e.g. `actor.layers.0.weight`.
    pub name: String,
    /// Shape.
    pub shape: Vec<usize>,
    /// Values; length = product of `shape`.
    pub data: Vec<f32>,
}

struct F32View<'a>(&'a NamedTensor);

impl safetensors::View for F32View<'_> {
    fn dtype(&self) -> Dtype {
        Dtype::F32
    }
    fn shape(&self) -> &[usize] {
        &self.0.shape
    }
    fn data(&self) -> std::borrow::Cow<'_, [u8]> {
        std::borrow::Cow::Owned(self.0.data.iter().flat_map(|v| v.to_le_bytes()).collect())
    }
    fn data_len(&self) -> usize {
        self.0.data.len() * 4
    }
}

/// Writes f32 tensors and string metadata to a safetensors file.
///
/// # Errors
/// [`ControlError::Io`] or [`ControlError::Checkpoint`].
pub fn write_tensors(
    path: &Path,
    tensors: &[NamedTensor],
    metadata: HashMap<String, String>,
) -> Result<(), ControlError> {
    for t in tensors {
        if t.shape.iter().product::<usize>() != t.data.len() {
            return Err(ControlError::checkpoint(
                path,
                format!(
                    "tensor {} shape {:?} ≠ {} values",
                    t.name,
                    t.shape,
                    t.data.len()
                ),
            ));
        }
    }
    let views = tensors.iter().map(|t| (t.name.clone(), F32View(t)));
    let bytes = safetensors::serialize(views, Some(metadata))
        .map_err(|e| ControlError::checkpoint(path, e.to_string()))?;
    std::fs::write(path, bytes).map_err(|e| ControlError::io(path, e))
}

/// Reads every tensor of a safetensors file (all must be f32) and its metadata.
///
/// # Errors
/// [`ControlError::Io`], or [`ControlError::Checkpoint`] for a malformed file or another dtype.
pub fn read_tensors(
    path: &Path,
) -> Result<(Vec<NamedTensor>, HashMap<String, String>), ControlError> {
    let bytes = std::fs::read(path).map_err(|e| ControlError::io(path, e))?;
    let st = SafeTensors::deserialize(&bytes)
        .map_err(|e| ControlError::checkpoint(path, e.to_string()))?;
    let (_, meta) = SafeTensors::read_metadata(&bytes)
        .map_err(|e| ControlError::checkpoint(path, e.to_string()))?;
    let mut out = Vec::new();
    for (name, view) in st.tensors() {
        if view.dtype() != Dtype::F32 {
            return Err(ControlError::checkpoint(
                path,
                format!("tensor {name} has dtype {:?}, expected F32", view.dtype()),
            ));
        }
        let data = view
            .data()
            .chunks_exact(4)
            .map(|b| f32::from_le_bytes([b[0], b[1], b[2], b[3]]))
            .collect();
        out.push(NamedTensor {
            name,
            shape: view.shape().to_vec(),
            data,
        });
    }
    out.sort_by(|a, b| a.name.cmp(&b.name));
    Ok((out, meta.metadata().clone().unwrap_or_default()))
}

/// Counters saved with each checkpoint.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct TrainState {
    /// Iterations completed.
    pub iteration: usize,
    /// Environment transitions collected (without mirrored copies).
    pub env_steps: u64,
    /// Current (adaptive) learning rate.
    pub learning_rate: f64,
    /// Curriculum and env step counter.
    pub task: TaskState,
    /// Updates skipped because of non-finite gradients, in all.
    pub nan_skips: u64,
    /// Diverged simulations reset, in all.
    pub diverged: u64,
    /// The env-reset seed used at the start of this run segment.
    pub seed: u64,
    /// The last (up to 100) finished episodes, for the logged statistics to continue
    /// unchanged on resume.
    #[serde(default)]
    pub recent: Vec<crate::env::EpisodeSummary>,
}

/// Paths of one checkpoint directory.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct CheckpointDir(pub PathBuf);

impl CheckpointDir {
    /// `model.safetensors`.
    #[must_use]
    pub fn model(&self) -> PathBuf {
        self.0.join(MODEL_FILE)
    }
    /// `optimizer.safetensors`.
    #[must_use]
    pub fn optimizer(&self) -> PathBuf {
        self.0.join(OPTIMIZER_FILE)
    }
    /// `state.json`.
    #[must_use]
    pub fn state(&self) -> PathBuf {
        self.0.join(STATE_FILE)
    }
    /// `config.toml`.
    #[must_use]
    pub fn config(&self) -> PathBuf {
        self.0.join(CONFIG_FILE)
    }

    /// Resolves a user path: a checkpoint directory, its `model.safetensors`, a checkpoints
    /// directory holding `latest`, or a run directory holding `checkpoints/latest`.
    ///
    /// # Errors
    /// [`ControlError::Checkpoint`] when nothing usable is found there.
    pub fn resolve(path: &Path) -> Result<Self, ControlError> {
        let p = if path.is_file() && path.file_name().is_some_and(|f| f == MODEL_FILE) {
            path.parent().map(Path::to_path_buf).unwrap_or_default()
        } else {
            path.to_path_buf()
        };
        for holder in [p.clone(), p.join("checkpoints")] {
            let latest = holder.join(LATEST_FILE);
            if latest.is_file() {
                let name =
                    std::fs::read_to_string(&latest).map_err(|e| ControlError::io(&latest, e))?;
                return Self::resolve_dir(&holder.join(name.trim()));
            }
        }
        Self::resolve_dir(&p)
    }

    fn resolve_dir(dir: &Path) -> Result<Self, ControlError> {
        let c = Self(dir.to_path_buf());
        if c.model().is_file() && c.config().is_file() {
            Ok(c)
        } else {
            Err(ControlError::checkpoint(
                dir,
                format!("no {MODEL_FILE} and {CONFIG_FILE} here"),
            ))
        }
    }

    /// Reads `config.toml`.
    ///
    /// # Errors
    /// [`ControlError::Io`] or [`ControlError::Config`].
    pub fn load_config(&self) -> Result<ControllerConfig, ControlError> {
        ControllerConfig::load(&self.config())
    }

    /// Reads `state.json`.
    ///
    /// # Errors
    /// [`ControlError::Io`] or [`ControlError::Checkpoint`].
    pub fn load_state(&self) -> Result<TrainState, ControlError> {
        let p = self.state();
        let text = std::fs::read_to_string(&p).map_err(|e| ControlError::io(&p, e))?;
        serde_json::from_str(&text).map_err(|e| ControlError::checkpoint(&p, e.to_string()))
    }
}

/// Everything a checkpoint holds, ready to write.
#[derive(Clone, Debug)]
pub struct CheckpointData<'a> {
    /// Network weights.
    pub model: Vec<NamedTensor>,
    /// Model metadata (`obs_dim`, `action_dim`, `activation`, …).
    pub model_meta: HashMap<String, String>,
    /// Optimiser moments.
    pub optimizer: Vec<NamedTensor>,
    /// Optimiser metadata (`step`).
    pub optimizer_meta: HashMap<String, String>,
    /// Counters.
    pub state: &'a TrainState,
    /// Config.
    pub config: &'a ControllerConfig,
}

/// Writes `checkpoints/iter_NNNNNN` atomically, points `latest` at it, and keeps only the
/// newest `keep` checkpoints.
///
/// # Errors
/// [`ControlError::Io`] or [`ControlError::Checkpoint`]; an earlier checkpoint is never
/// touched before the new one is complete.
pub fn save(
    checkpoints: &Path,
    data: &CheckpointData<'_>,
    keep: usize,
) -> Result<CheckpointDir, ControlError> {
    std::fs::create_dir_all(checkpoints).map_err(|e| ControlError::io(checkpoints, e))?;
    let name = format!("iter_{:06}", data.state.iteration);
    let tmp = checkpoints.join(format!("{name}.tmp"));
    if tmp.exists() {
        std::fs::remove_dir_all(&tmp).map_err(|e| ControlError::io(&tmp, e))?;
    }
    std::fs::create_dir_all(&tmp).map_err(|e| ControlError::io(&tmp, e))?;
    let t = CheckpointDir(tmp.clone());
    write_tensors(&t.model(), &data.model, data.model_meta.clone())?;
    write_tensors(&t.optimizer(), &data.optimizer, data.optimizer_meta.clone())?;
    let state = serde_json::to_string_pretty(data.state)
        .map_err(|e| ControlError::checkpoint(&t.state(), e.to_string()))?;
    std::fs::write(t.state(), state).map_err(|e| ControlError::io(&t.state(), e))?;
    std::fs::write(t.config(), data.config.to_toml_string()?)
        .map_err(|e| ControlError::io(&t.config(), e))?;
    let dir = checkpoints.join(&name);
    if dir.exists() {
        std::fs::remove_dir_all(&dir).map_err(|e| ControlError::io(&dir, e))?;
    }
    std::fs::rename(&tmp, &dir).map_err(|e| ControlError::io(&dir, e))?;
    let latest_tmp = checkpoints.join(format!("{LATEST_FILE}.tmp"));
    std::fs::write(&latest_tmp, &name).map_err(|e| ControlError::io(&latest_tmp, e))?;
    std::fs::rename(&latest_tmp, checkpoints.join(LATEST_FILE))
        .map_err(|e| ControlError::io(checkpoints, e))?;
    // Prune old ones (names sort by iteration).
    let mut all: Vec<PathBuf> = std::fs::read_dir(checkpoints)
        .map_err(|e| ControlError::io(checkpoints, e))?
        .filter_map(Result::ok)
        .map(|e| e.path())
        .filter(|p| {
            p.is_dir()
                && p.file_name()
                    .and_then(|f| f.to_str())
                    .is_some_and(|f| f.starts_with("iter_") && !f.ends_with(".tmp"))
        })
        .collect();
    all.sort();
    let excess = all.len().saturating_sub(keep.max(1));
    for old in &all[..excess] {
        if let Err(e) = std::fs::remove_dir_all(old) {
            tracing::warn!("could not prune {}: {e}", old.display());
        }
    }
    Ok(CheckpointDir(dir))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn tensors_round_trip_and_bad_files_are_errors() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("t.safetensors");
        let ts = vec![
            NamedTensor {
                name: "a.weight".into(),
                shape: vec![2, 3],
                data: vec![1.0, -2.0, 3.5, 0.0, f32::MIN_POSITIVE, 7.0],
            },
            NamedTensor {
                name: "a.bias".into(),
                shape: vec![2],
                data: vec![0.25, -0.5],
            },
        ];
        let meta = HashMap::from([("obs_dim".to_owned(), "3".to_owned())]);
        write_tensors(&p, &ts, meta.clone()).unwrap();
        let (back, m) = read_tensors(&p).unwrap();
        let mut sorted = ts.clone();
        sorted.sort_by(|a, b| a.name.cmp(&b.name));
        assert_eq!(back, sorted);
        assert_eq!(m, meta);
        std::fs::write(&p, b"not a safetensors file").unwrap();
        let err = read_tensors(&p).unwrap_err().to_string();
        assert!(err.contains("t.safetensors"), "{err}");
        let bad = NamedTensor {
            name: "x".into(),
            shape: vec![3],
            data: vec![1.0],
        };
        assert!(write_tensors(&p, &[bad], HashMap::new()).is_err());
    }

    #[test]
    fn save_is_atomic_points_latest_and_prunes() {
        let dir = tempfile::tempdir().unwrap();
        let cfg = ControllerConfig::default();
        let mut state = TrainState {
            iteration: 0,
            env_steps: 0,
            learning_rate: 1e-3,
            task: TaskState {
                curriculum_ratio: 0.1,
                common_step: 5,
                penalty_scale: 0.5,
            },
            recent: Vec::new(),
            nan_skips: 0,
            diverged: 0,
            seed: 1,
        };
        let w = vec![NamedTensor {
            name: "actor.layers.0.weight".into(),
            shape: vec![1, 1],
            data: vec![2.0],
        }];
        let ck = dir.path().join("checkpoints");
        for it in [10, 20, 30] {
            state.iteration = it;
            let data = CheckpointData {
                model: w.clone(),
                model_meta: HashMap::new(),
                optimizer: vec![],
                optimizer_meta: HashMap::new(),
                state: &state,
                config: &cfg,
            };
            save(&ck, &data, 2).unwrap();
        }
        let c = CheckpointDir::resolve(dir.path()).unwrap();
        assert!(c.0.ends_with("iter_000030"));
        assert_eq!(c.load_state().unwrap(), state);
        assert_eq!(c.load_config().unwrap(), cfg);
        assert!(!ck.join("iter_000010").exists() && ck.join("iter_000020").exists());
        assert_eq!(CheckpointDir::resolve(&c.model()).unwrap(), c);
        assert!(CheckpointDir::resolve(&dir.path().join("nope")).is_err());
    }
}
