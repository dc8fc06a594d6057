//! External ONNX locomotion policies run through hexo's own evaluation (feature `onnx-policy`):
//! the yardstick beside every figure of ours.
//!
//! [`OnnxPolicy`] loads an actor graph with `tract-onnx` (pure Rust; any opset tract knows, so
//! LayerNorm/SiLU/normaliser graphs such as holosoma's FastSAC actor run as well as plain MLPs)
//! and reads the file's metadata. [`ExternalLayout`] says how a policy's observation and action
//! map onto hexo's G1 task; [`ExternalLayout::task_config`] turns an evaluation task config into
//! one that feeds the policy its own observation ([`crate::config::ObsKind`]), applies its
//! actions to its joints with its own default pose, action scale and PD gains, and leaves
//! everything else (commands, pushes, randomisation, episode structure, tracking metrics) as
//! hexo's evaluation has it.
//!
//! The first adapter is holosoma's G1 29-DoF locomotion policies (`holosoma-inference` 0.1.3,
//! `models/loco/g1_29dof/{fastsac,ppo}_g1_29dof.onnx`): 100 observations
//! ([`crate::config::ObsKind::HolosomaLoco`]), 29 actions, `q_des = q0 + 0.25 a` on all joints,
//! kp/kd from the ONNX metadata (`kp`, `kd`, `dof_names`), q0 from holosoma's `g1_29dof` robot
//! config. They take no height command and drive their arms themselves.

use std::collections::HashMap;
use std::path::{Path, PathBuf};

use hexo_robot::NUM_BODY_JOINTS;
use hexo_robot::joints::BODY_JOINTS;
use prost::Message as _;
use tract_onnx::prelude::*;

use crate::ControlError;
use crate::config::{ActionJoints, G1TaskConfig, ObsKind};
use crate::eval::BatchPolicy;

/// holosoma's `g1_29dof` default joint angles (`config_values/robot.py`), SDK order.
pub const HOLOSOMA_G1_DEFAULT_POSE: [f64; NUM_BODY_JOINTS] = [
    -0.312, 0.0, 0.0, 0.669, -0.363, 0.0, // left leg
    -0.312, 0.0, 0.0, 0.669, -0.363, 0.0, // right leg
    0.0, 0.0, 0.0, // waist
    0.2, 0.2, 0.0, 0.6, 0.0, 0.0, 0.0, // left arm
    0.2, -0.2, 0.0, 0.6, 0.0, 0.0, 0.0, // right arm
];

/// How an external policy's observation and action map onto the G1 task.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ExternalLayout {
    /// holosoma's G1 29-DoF locomotion policies (see the module docs).
    HolosomaLoco,
}

/// An ONNX actor: observation `[1, obs_dim]` in, action `[1, action_dim]` out.
pub struct OnnxPolicy {
    plan: std::sync::Arc<TypedRunnableModel>,
    /// Input width.
    pub obs_dim: usize,
    /// Output width.
    pub action_dim: usize,
    /// The file's `metadata_props`.
    pub metadata: HashMap<String, String>,
    /// The file.
    pub path: PathBuf,
}

impl std::fmt::Debug for OnnxPolicy {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("OnnxPolicy")
            .field("path", &self.path)
            .field("obs_dim", &self.obs_dim)
            .field("action_dim", &self.action_dim)
            .finish_non_exhaustive()
    }
}

fn bad(path: &Path, m: impl std::fmt::Display) -> ControlError {
    ControlError::checkpoint(path, m.to_string())
}

impl OnnxPolicy {
    /// Loads and optimises an ONNX actor whose single input is `[1, n]` (or `[batch, n]`).
    ///
    /// # Errors
    /// [`ControlError::Io`] when unreadable, [`ControlError::Checkpoint`] naming the file when it
    /// is not a one-input float policy tract can run.
    pub fn load(path: &Path) -> Result<Self, ControlError> {
        let bytes = std::fs::read(path).map_err(|e| ControlError::io(path, e))?;
        // Metadata and the declared input width from the protobuf itself.
        let proto = crate::onnx::ModelProto::decode(bytes.as_slice())
            .map_err(|e| bad(path, format!("not an ONNX model: {e}")))?;
        let metadata: HashMap<String, String> = proto
            .metadata_props
            .iter()
            .map(|p| (p.key.clone(), p.value.clone()))
            .collect();
        let graph = proto
            .graph
            .as_ref()
            .ok_or_else(|| bad(path, "the model has no graph"))?;
        let initialisers: Vec<&str> = graph.initializer.iter().map(|t| t.name.as_str()).collect();
        let inputs: Vec<_> = graph
            .input
            .iter()
            .filter(|i| !initialisers.contains(&i.name.as_str()))
            .collect();
        let [input] = inputs[..] else {
            return Err(bad(
                path,
                format!("expected one input, found {}", inputs.len()),
            ));
        };
        let dims: Vec<Option<i64>> = input
            .r#type
            .as_ref()
            .and_then(|t| t.tensor_type.as_ref())
            .and_then(|t| t.shape.as_ref())
            .map(|s| s.dim.iter().map(|d| d.dim_value).collect())
            .unwrap_or_default();
        let obs_dim = match dims[..] {
            [_, Some(n)] if n > 0 => usize::try_from(n).map_err(|e| bad(path, e))?,
            _ => {
                return Err(bad(
                    path,
                    format!("input {} must be [batch, n] with a fixed n", input.name),
                ));
            }
        };
        let plan = tract_onnx::onnx()
            .model_for_read(&mut bytes.as_slice())
            .and_then(|m| m.with_input_fact(0, f32::fact([1, obs_dim]).into()))
            .and_then(tract_onnx::prelude::InferenceModelExt::into_optimized)
            .and_then(|m| m.into_runnable())
            .map_err(|e| bad(path, format!("tract cannot run it: {e:#}")))?;
        let mut p = Self {
            plan,
            obs_dim,
            action_dim: 0,
            metadata,
            path: path.to_path_buf(),
        };
        p.action_dim = p.run(&vec![0.0; obs_dim])?.len();
        Ok(p)
    }

    /// One forward pass.
    ///
    /// # Errors
    /// [`ControlError::Checkpoint`] when tract fails or `obs` has the wrong width.
    pub fn run(&self, obs: &[f32]) -> Result<Vec<f32>, ControlError> {
        if obs.len() != self.obs_dim {
            return Err(ControlError::SizeMismatch {
                what: "ONNX policy input",
                expected: self.obs_dim,
                got: obs.len(),
            });
        }
        let input: Tensor = tract_ndarray::Array2::from_shape_vec((1, self.obs_dim), obs.to_vec())
            .map_err(|e| bad(&self.path, e))?
            .into();
        let out = self
            .plan
            .run(tvec!(input.into()))
            .map_err(|e| bad(&self.path, format!("{e:#}")))?;
        let view = out
            .first()
            .ok_or_else(|| bad(&self.path, "no output"))?
            .to_plain_array_view::<f32>()
            .map_err(|e| bad(&self.path, format!("{e:#}")))?;
        Ok(view.iter().copied().collect())
    }

    /// A float list from the metadata (`"[1.0, 2.0]"`, JSON).
    fn meta_floats(&self, key: &str) -> Result<Vec<f64>, ControlError> {
        let v = self
            .metadata
            .get(key)
            .ok_or_else(|| bad(&self.path, format!("metadata has no {key}")))?;
        serde_json::from_str(v).map_err(|e| bad(&self.path, format!("metadata {key}: {e}")))
    }

    /// Checks that the policy fits `layout` and returns the task config that runs it: `base`
    /// (an evaluation config of hexo's task) with the policy's observation, joints, default
    /// pose, action scale and gains.
    ///
    /// # Errors
    /// [`ControlError::SizeMismatch`] when the widths differ from the layout's,
    /// [`ControlError::Checkpoint`] when the metadata lacks the gains or names other joints.
    pub fn task_config(
        &self,
        layout: ExternalLayout,
        base: &G1TaskConfig,
    ) -> Result<G1TaskConfig, ControlError> {
        let mut t = base.clone();
        match layout {
            ExternalLayout::HolosomaLoco => {
                if self.obs_dim != crate::g1::obs::HOLOSOMA_OBS_DIM {
                    return Err(ControlError::SizeMismatch {
                        what: "holosoma locomotion observation",
                        expected: crate::g1::obs::HOLOSOMA_OBS_DIM,
                        got: self.obs_dim,
                    });
                }
                if self.action_dim != NUM_BODY_JOINTS {
                    return Err(ControlError::SizeMismatch {
                        what: "holosoma locomotion action",
                        expected: NUM_BODY_JOINTS,
                        got: self.action_dim,
                    });
                }
                if let Some(names) = self.metadata.get("dof_names") {
                    let names: Vec<String> = serde_json::from_str(names)
                        .map_err(|e| bad(&self.path, format!("metadata dof_names: {e}")))?;
                    let ours: Vec<&str> = BODY_JOINTS.iter().map(|j| j.name).collect();
                    if names != ours {
                        return Err(bad(
                            &self.path,
                            format!("dof_names {names:?} are not the G1's SDK order {ours:?}"),
                        ));
                    }
                }
                let kp = self.meta_floats("kp")?;
                let kd = self.meta_floats("kd")?;
                t.obs.kind = ObsKind::HolosomaLoco;
                t.obs.history = 1;
                t.obs.gait_clock = false;
                t.obs.normalize = false;
                t.action.joints = ActionJoints::All;
                t.action.scale = 0.25;
                t.action.default_pose = HOLOSOMA_G1_DEFAULT_POSE.to_vec();
                t.action.kp = kp;
                t.action.kd = kd;
                t.gait.period_s = 1.0;
                t.gait.offset = 0.5;
                // holosoma walks at its own height: the height command is not an input.
                t.commands.squatting = false;
            }
        }
        Ok(t)
    }
}

impl BatchPolicy for OnnxPolicy {
    fn act(&mut self, obs: &[f32], actions: &mut [f32]) {
        for (o, a) in obs
            .chunks_exact(self.obs_dim)
            .zip(actions.chunks_exact_mut(self.action_dim))
        {
            match self.run(o) {
                Ok(v) => a.copy_from_slice(&v),
                Err(e) => {
                    tracing::error!("{e}");
                    a.iter_mut().for_each(|x| *x = 0.0);
                }
            }
        }
    }
}
