//! # hexo-control
//!
//! The RL whole-body balance controller of the G1 (paper: "Reinforcement Learning for Motion
//! Balance"): a lower-body policy that follows `[v_x*, ω_z*, h*]` commands and keeps balance while
//! the upper body follows the operator (or the VLA policy).
//!
//! **Does**
//! - the G1 task as pure functions ([`g1`]): observations `o_t = [c_t, ω_b, g_b, q, q̇, a_{t−1}]`
//!   with history, actions `q_des = q0 + scale·a` on the legs, the PD law at the physics rate,
//!   HOMIE's rewards, fall detection, command roles (1/3 squatting, switching every 4 s), the
//!   upper-body curriculum `r ∈ [0, 1]`, domain randomisation, and [`g1::G1VecEnv`], the batched
//!   env over any [`g1::G1Sim`] physics backend;
//! - the MuJoCo backend (`g1::mujoco`, feature `mujoco`, on `hexo-sim`): torque motors driven by
//!   the Rust PD law at the physics rate, physical randomisation as a pool of shared model
//!   variants, FK-computed start height, floor contact forces per foot;
//! - training on `hexo-robot`'s training model (hands welded, feet-only collisions) with the
//!   sim-to-sim check on the full model (`learn::sim2sim`), a per-foot gait clock
//!   ([`g1::gait`]), running observation normalisation ([`norm`], folded into the first layer
//!   for deployment), a penalty curriculum and a survival-driven upper-body curriculum;
//! - external ONNX locomotion policies (holosoma's G1 policies, through `tract-onnx`, feature
//!   `onnx-policy`) in the same evaluation (`external`);
//! - mirror symmetry maps built from `hexo-robot`'s joint table ([`mirror`]);
//! - PPO with GAE, clipped surrogate and value losses, KL-adaptive learning rate, global gradient
//!   clipping, entropy bonus, mirror augmentation and symmetry losses, NaN-safe updates,
//!   checkpoints (safetensors + config TOML) and bit-for-bit resume (`learn`, feature `train`,
//!   libtorch via `tch`);
//! - deployment without libtorch: [`runtime::ActorRuntime`] (plain-Rust MLP from the
//!   safetensors weights) and [`onnx`] export;
//! - evaluation metrics ([`eval`]) and a pure-Rust check environment ([`envs::PointMassEnv`]).
//!
//! **Does not**: implement physics itself (MuJoCo does, through `hexo-sim`), talk to the robot,
//! or render (`hexo controller play` records through `hexo-viz`).
//!
//! The committed controller lives in `assets/controller/` (the default of `hexo controller
//! eval` / `play`), with its config, training curve and figures (`assets/controller/README.md`).
//!
//! Main types: [`ControllerConfig`], [`env::VecEnv`], [`g1::G1VecEnv`], `g1::mujoco::G1Physics`
//! and `g1::mujoco::MujocoG1`, [`mirror::MirrorMap`],
//! [`runtime::ActorRuntime`], [`eval::EvalReport`], and with `train`: `learn::Trainer`.

pub mod checkpoint;
pub mod config;
pub mod env;
pub mod envs;
mod error;
pub mod eval;
#[cfg(feature = "onnx-policy")]
pub mod external;
pub mod g1;
#[cfg(feature = "train")]
pub mod learn;
pub mod mirror;
pub mod norm;
pub mod onnx;
pub mod play;
pub mod runtime;

pub use config::ControllerConfig;
pub use error::ControlError;

/// Sets libtorch's intra- and inter-op thread counts (`0` = all cores). Call once, before any
/// tensor work: OpenMP spin-waiting with more threads than free cores slows a small VM badly.
#[cfg(feature = "train")]
pub fn set_torch_threads(intra: usize, interop: usize) {
    let cores = std::thread::available_parallelism().map_or(1, std::num::NonZero::get);
    let intra = if intra == 0 { cores } else { intra };
    #[allow(clippy::cast_possible_truncation, clippy::cast_possible_wrap)]
    {
        tch::set_num_threads(intra as i32);
        tch::set_num_interop_threads(interop.max(1) as i32);
    }
}
