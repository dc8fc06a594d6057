//! Deployment without libtorch: the actor MLP in plain Rust, and the 50 Hz controller loop
//! around it (observation history, last action, `q_des`).
//!
//! Weights come from a checkpoint's `model.safetensors` (`actor.layers.{k}.weight` `[out, in]`,
//! `actor.layers.{k}.bias` `[out]`) and are stored transposed (`[in, out]`) so each layer is a
//! sequence of contiguous `y += x_i · W_i` updates that the compiler vectorises. One forward of
//! the G1 actor (474 → 512 → 256 → 256 → 12) is ~0.44 M multiply-adds.

use std::path::Path;

use hexo_robot::NUM_BODY_JOINTS;
use hexo_robot::joints::default_pose;

use crate::ControlError;
use crate::checkpoint::{CheckpointDir, NamedTensor, read_tensors};
use crate::config::{Activation, ControllerConfig, G1TaskConfig};
use crate::g1::obs::{ObsLayout, fill_history, push_history, write_frame};
use crate::g1::{Command, RobotState};

/// One dense layer, weights transposed.
#[derive(Clone, Debug, PartialEq)]
pub struct Dense {
    /// Input width.
    pub in_dim: usize,
    /// Output width.
    pub out_dim: usize,
    /// Weights; shape (in_dim × out_dim), row-major (`w_t[i·out + o]` = `W[o, i]`).
    pub w_t: Vec<f32>,
    /// Bias; shape (out_dim).
    pub bias: Vec<f32>,
}

impl Dense {
    /// `y = W x + b`. Four input rows per pass over `y`, so each output element is loaded and
    /// stored once per four multiply-adds (the loop is otherwise bound by `y` traffic).
    pub fn forward(&self, x: &[f32], y: &mut [f32]) {
        y.copy_from_slice(&self.bias);
        let out = self.out_dim;
        let mut quads = self.w_t.chunks_exact(4 * out);
        let mut xq = x.chunks_exact(4);
        for (w, xs) in (&mut quads).zip(&mut xq) {
            let (w0, rest) = w.split_at(out);
            let (w1, rest) = rest.split_at(out);
            let (w2, w3) = rest.split_at(out);
            let (x0, x1, x2, x3) = (xs[0], xs[1], xs[2], xs[3]);
            for ((((yo, a), b), c), d) in y.iter_mut().zip(w0).zip(w1).zip(w2).zip(w3) {
                *yo += (a * x0 + b * x1) + (c * x2 + d * x3);
            }
        }
        for (xi, row) in xq
            .remainder()
            .iter()
            .zip(quads.remainder().chunks_exact(out))
        {
            for (yo, w) in y.iter_mut().zip(row) {
                *yo += w * xi;
            }
        }
    }
}

/// A plain-Rust MLP.
#[derive(Clone, Debug, PartialEq)]
pub struct Mlp {
    /// Layers, input first.
    pub layers: Vec<Dense>,
    /// Activation after every layer but the last.
    pub activation: Activation,
}

fn activate(a: Activation, y: &mut [f32]) {
    match a {
        Activation::Elu => y.iter_mut().for_each(|v| {
            if *v < 0.0 {
                *v = v.exp_m1();
            }
        }),
        Activation::Tanh => y.iter_mut().for_each(|v| *v = v.tanh()),
        Activation::Relu => y.iter_mut().for_each(|v| *v = v.max(0.0)),
    }
}

impl Mlp {
    /// Builds `prefix.layers.{k}` from named tensors.
    ///
    /// # Errors
    /// [`ControlError::Checkpoint`] naming `origin` when a layer is missing or shapes disagree.
    pub fn from_tensors(
        tensors: &[NamedTensor],
        prefix: &str,
        activation: Activation,
        origin: &Path,
    ) -> Result<Self, ControlError> {
        let find = |name: String| tensors.iter().find(|t| t.name == name);
        let mut layers = Vec::new();
        for k in 0.. {
            let (Some(w), Some(b)) = (
                find(format!("{prefix}.layers.{k}.weight")),
                find(format!("{prefix}.layers.{k}.bias")),
            ) else {
                break;
            };
            let [out_dim, in_dim] = w.shape[..] else {
                return Err(ControlError::checkpoint(
                    origin,
                    format!("{} has shape {:?}", w.name, w.shape),
                ));
            };
            if b.shape != [out_dim] {
                return Err(ControlError::checkpoint(
                    origin,
                    format!("{} has shape {:?}, expected [{out_dim}]", b.name, b.shape),
                ));
            }
            if let Some(prev) = layers
                .last()
                .map(|l: &Dense| l.out_dim)
                .filter(|p| *p != in_dim)
            {
                return Err(ControlError::checkpoint(
                    origin,
                    format!("{} takes {in_dim} inputs after a layer of {prev}", w.name),
                ));
            }
            let mut w_t = vec![0.0; in_dim * out_dim];
            for o in 0..out_dim {
                for i in 0..in_dim {
                    w_t[i * out_dim + o] = w.data[o * in_dim + i];
                }
            }
            layers.push(Dense {
                in_dim,
                out_dim,
                w_t,
                bias: b.data.clone(),
            });
        }
        if layers.is_empty() {
            return Err(ControlError::checkpoint(
                origin,
                format!("no {prefix}.layers.0.weight"),
            ));
        }
        Ok(Self { layers, activation })
    }

    /// Folds an input normalisation `x̂ = (x − mean) / std` into the first layer, so the MLP
    /// takes raw inputs: `W' = W / std` (per input), `b' = b − W' mean`.
    ///
    /// # Errors
    /// [`ControlError::SizeMismatch`] when the statistics do not have the input width.
    #[allow(clippy::cast_possible_truncation)]
    pub fn fold_input_normalisation(
        &mut self,
        mean: &[f32],
        std: &[f32],
    ) -> Result<(), ControlError> {
        let Some(l) = self.layers.first_mut() else {
            return Ok(());
        };
        if mean.len() != l.in_dim || std.len() != l.in_dim {
            return Err(ControlError::SizeMismatch {
                what: "observation normalisation",
                expected: l.in_dim,
                got: mean.len().min(std.len()),
            });
        }
        for i in 0..l.in_dim {
            let inv = 1.0 / f64::from(std[i]);
            for o in 0..l.out_dim {
                let w = &mut l.w_t[i * l.out_dim + o];
                *w = (f64::from(*w) * inv) as f32;
                l.bias[o] = (f64::from(l.bias[o]) - f64::from(*w) * f64::from(mean[i])) as f32;
            }
        }
        Ok(())
    }

    /// Input width.
    #[must_use]
    pub fn in_dim(&self) -> usize {
        self.layers.first().map_or(0, |l| l.in_dim)
    }

    /// Output width.
    #[must_use]
    pub fn out_dim(&self) -> usize {
        self.layers.last().map_or(0, |l| l.out_dim)
    }

    /// A scratch buffer pair large enough for every layer.
    #[must_use]
    pub fn scratch(&self) -> MlpScratch {
        let w = self.layers.iter().map(|l| l.out_dim).max().unwrap_or(0);
        MlpScratch {
            a: vec![0.0; w],
            b: vec![0.0; w],
        }
    }

    /// Forward one input into `out` (length [`Mlp::out_dim`]).
    ///
    /// # Panics
    /// When `x` or `out` have the wrong length (programming error).
    pub fn forward(&self, x: &[f32], scratch: &mut MlpScratch, out: &mut [f32]) {
        assert_eq!(x.len(), self.in_dim(), "MLP input length");
        assert_eq!(out.len(), self.out_dim(), "MLP output length");
        let n = self.layers.len();
        let MlpScratch { a, b } = scratch;
        // Layer k reads x (k = 0), `a` (k odd) or `b` (k even > 0) and writes the other one,
        // or `out` for the last layer.
        for (k, layer) in self.layers.iter().enumerate() {
            let last = k + 1 == n;
            let (i, o) = (layer.in_dim, layer.out_dim);
            if k == 0 {
                let y = if last { &mut *out } else { &mut a[..o] };
                layer.forward(x, y);
                if !last {
                    activate(self.activation, y);
                }
            } else if k % 2 == 1 {
                let y = if last { &mut *out } else { &mut b[..o] };
                layer.forward(&a[..i], y);
                if !last {
                    activate(self.activation, y);
                }
            } else {
                let y = if last { &mut *out } else { &mut a[..o] };
                layer.forward(&b[..i], y);
                if !last {
                    activate(self.activation, y);
                }
            }
        }
    }
}

/// Work buffers of [`Mlp::forward`].
#[derive(Clone, Debug, Default)]
pub struct MlpScratch {
    a: Vec<f32>,
    b: Vec<f32>,
}

/// The trained actor (mean action, no sampling) loaded from a checkpoint.
#[derive(Clone, Debug)]
pub struct ActorRuntime {
    /// The MLP.
    pub mlp: Mlp,
    scratch: MlpScratch,
}

impl ActorRuntime {
    /// Wraps an MLP.
    #[must_use]
    pub fn new(mlp: Mlp) -> Self {
        let scratch = mlp.scratch();
        Self { mlp, scratch }
    }

    /// Loads the actor of a checkpoint (directory, run directory or `model.safetensors`) and
    /// its config.
    ///
    /// # Errors
    /// [`ControlError::Checkpoint`], [`ControlError::Io`] or [`ControlError::Config`].
    pub fn load(path: &Path) -> Result<(Self, ControllerConfig), ControlError> {
        let dir = CheckpointDir::resolve(path)?;
        let cfg = dir.load_config()?;
        let (tensors, _) = read_tensors(&dir.model())?;
        let mut mlp = Mlp::from_tensors(&tensors, "actor", cfg.network.activation, &dir.model())?;
        // A checkpoint trained with observation normalisation carries its statistics.
        let get = |n: &str| tensors.iter().find(|t| t.name == n);
        if let (Some(mean), Some(std)) = (get("obs_norm.mean"), get("obs_norm.std")) {
            mlp.fold_input_normalisation(&mean.data, &std.data)?;
        }
        Ok((Self::new(mlp), cfg))
    }

    /// Mean action for one observation.
    pub fn act(&mut self, obs: &[f32], action: &mut [f32]) {
        self.mlp.forward(obs, &mut self.scratch, action);
    }

    /// Mean actions for a row-major batch `[n, obs_dim]` → `[n, action_dim]`, rows in parallel.
    pub fn act_batch(&self, obs: &[f32], actions: &mut [f32]) {
        use rayon::prelude::*;
        let (i, o) = (self.mlp.in_dim(), self.mlp.out_dim());
        obs.par_chunks_exact(i)
            .zip(actions.par_chunks_exact_mut(o))
            .for_each_init(|| self.mlp.scratch(), |s, (x, y)| self.mlp.forward(x, s, y));
    }
}

/// The deployed G1 controller: state + command in, joint targets out, at the policy rate.
#[derive(Clone, Debug)]
pub struct G1Controller {
    actor: ActorRuntime,
    task: G1TaskConfig,
    layout: ObsLayout,
    history: Vec<f32>,
    frame: Vec<f32>,
    action: Vec<f32>,
    clock: crate::g1::GaitClock,
    fresh: bool,
}

impl G1Controller {
    /// Loads a checkpoint.
    ///
    /// # Errors
    /// As [`ActorRuntime::load`], plus [`ControlError::SizeMismatch`] when the actor does not fit
    /// the observation layout of the checkpoint's config.
    pub fn load(path: &Path) -> Result<Self, ControlError> {
        let (actor, cfg) = ActorRuntime::load(path)?;
        Self::new(actor, &cfg.task)
    }

    /// Wraps an actor for a task layout.
    ///
    /// # Errors
    /// [`ControlError::SizeMismatch`] when the actor's widths do not match the layout.
    pub fn new(actor: ActorRuntime, task: &G1TaskConfig) -> Result<Self, ControlError> {
        let layout = ObsLayout::new(task);
        if actor.mlp.in_dim() != layout.obs_dim {
            return Err(ControlError::SizeMismatch {
                what: "actor input",
                expected: layout.obs_dim,
                got: actor.mlp.in_dim(),
            });
        }
        if actor.mlp.out_dim() != layout.action_dim() {
            return Err(ControlError::SizeMismatch {
                what: "actor output",
                expected: layout.action_dim(),
                got: actor.mlp.out_dim(),
            });
        }
        Ok(Self {
            history: vec![0.0; layout.obs_dim],
            frame: vec![0.0; layout.frame_dim],
            action: vec![0.0; layout.action_dim()],
            actor,
            task: task.clone(),
            layout,
            clock: crate::g1::GaitClock::default(),
            fresh: true,
        })
    }

    /// Forget the history (the next step starts a new episode).
    pub fn reset(&mut self) {
        self.fresh = true;
        self.clock = crate::g1::GaitClock::default();
        self.action.iter_mut().for_each(|a| *a = 0.0);
    }

    /// The observation layout.
    #[must_use]
    pub fn layout(&self) -> &ObsLayout {
        &self.layout
    }

    /// One policy step: writes `q_des` of the driven joints (SDK order slots; the others are
    /// left untouched) and returns the raw action.
    #[allow(clippy::cast_possible_truncation)]
    pub fn step(
        &mut self,
        state: &RobotState,
        cmd: &Command,
        q_des: &mut [f64; NUM_BODY_JOINTS],
    ) -> &[f32] {
        write_frame(
            &self.task.obs,
            &self.layout,
            state,
            cmd,
            &self.action,
            None::<&mut rand_chacha::ChaCha8Rng>,
            &mut self.frame,
        );
        if !self.fresh {
            // The task advances the clock after each policy step's physics.
            self.clock
                .advance(&self.task.gait, cmd, self.task.policy_dt());
        }
        crate::g1::obs::write_clock(
            &self.layout,
            &self.clock.observation(&self.task.gait, cmd),
            &mut self.frame,
        );
        if self.fresh {
            fill_history(&mut self.history, &self.frame);
            self.fresh = false;
        } else {
            push_history(&mut self.history, &self.frame);
        }
        let mut a = vec![0.0; self.action.len()];
        self.actor.act(&self.history, &mut a);
        let clip = self.task.action.clip as f32;
        for v in &mut a {
            *v = v.clamp(-clip, clip);
        }
        self.action = a;
        let q0 = default_pose();
        for (k, &j) in self.layout.action_joints.iter().enumerate() {
            q_des[j] = q0[j] + self.task.action.scale * f64::from(self.action[k]);
        }
        &self.action
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn tiny() -> Mlp {
        // 2 → 3 → 1 with hand-picked weights.
        let t = vec![
            NamedTensor {
                name: "actor.layers.0.weight".into(),
                shape: vec![3, 2],
                data: vec![1.0, 0.0, 0.0, 1.0, 1.0, -1.0],
            },
            NamedTensor {
                name: "actor.layers.0.bias".into(),
                shape: vec![3],
                data: vec![0.0, -1.0, 0.5],
            },
            NamedTensor {
                name: "actor.layers.1.weight".into(),
                shape: vec![1, 3],
                data: vec![1.0, 2.0, 3.0],
            },
            NamedTensor {
                name: "actor.layers.1.bias".into(),
                shape: vec![1],
                data: vec![0.1],
            },
        ];
        Mlp::from_tensors(&t, "actor", Activation::Elu, Path::new("mem")).unwrap()
    }

    #[test]
    fn forward_equals_hand_computation() {
        let m = tiny();
        let mut s = m.scratch();
        let mut y = [0.0];
        m.forward(&[0.5, 2.0], &mut s, &mut y);
        // h = [0.5, 1.0, 0.5 − 2 + 0.5 = −1 → e^−1 − 1]; y = 0.5 + 2 + 3 (e^−1 − 1) + 0.1.
        let expect = 0.5 + 2.0 + 3.0 * ((-1.0f32).exp() - 1.0) + 0.1;
        assert!((y[0] - expect).abs() < 1e-6, "{} vs {expect}", y[0]);
    }

    #[test]
    fn bad_shapes_are_errors() {
        let t = vec![
            NamedTensor {
                name: "actor.layers.0.weight".into(),
                shape: vec![3, 2],
                data: vec![0.0; 6],
            },
            NamedTensor {
                name: "actor.layers.0.bias".into(),
                shape: vec![2],
                data: vec![0.0; 2],
            },
        ];
        assert!(Mlp::from_tensors(&t, "actor", Activation::Elu, Path::new("f")).is_err());
        assert!(Mlp::from_tensors(&[], "actor", Activation::Elu, Path::new("f")).is_err());
    }
}
