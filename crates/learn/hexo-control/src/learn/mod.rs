//! The PPO learner (libtorch through `tch`): actor-critic networks, Adam with saved state,
//! the PPO update with mirror symmetry, and the training loop with checkpoints and logs.

pub mod adam;
pub mod policy;
pub mod ppo;
#[cfg(feature = "mujoco")]
pub mod sim2sim;
mod trainer;

pub use policy::ActorCritic;
pub use ppo::UpdateStats;
pub use trainer::{IterationStats, Trainer, device_for};
