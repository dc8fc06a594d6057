//! # hexo-sim
//!
//! MuJoCo 3.17.0 (through `mujoco-rs`) standing in for the hardware: the G1 + Inspire robot
//! generated from `hexo-robot`, and any other MJCF scene.
//!
//! **Does**:
//! - [`SimModel`]: the immutable compiled model (built once, `Send + Sync`, shared by reference
//!   across threads) with index maps from hexo's joint table (SDK order) to MuJoCo's arrays;
//! - [`SimData`]: the mutable state allocated from it, with a staged step (`step1` → set
//!   controls → `step2`) and bad-state handling (non-finite or diverged states are detected after
//!   every step, the episode reset, the event counted and reported — never a panic);
//! - cameras rendered offscreen through EGL ([`render`], feature `render`, on by default) and ray
//!   casting for the simulated LiDAR ([`rays`]);
//! - kinematic replay of joint configurations with their self-collisions ([`collision`]).
//!
//! **Does not**: generate scenes (that is `hexo-robot`), compute kinematics for retargeting
//! (`hexo-kin`), or implement sensors' noise models (`hexo-sensors`).
//!
//! ```no_run
//! use hexo_sim::{SimData, SimModel};
//! let model = SimModel::robot_default(&hexo_robot::SceneConfig::default())?;
//! let mut data = SimData::new(&model);
//! for _ in 0..200 {
//!     data.step1();
//!     data.set_body_ctrl(&hexo_robot::joints::default_pose())?;
//!     let _ = data.step2();
//! }
//! # Ok::<(), hexo_sim::SimError>(())
//! ```

pub mod collision;
mod data;
mod model;
pub mod rays;
#[cfg(feature = "render")]
pub mod render;

use std::path::PathBuf;

pub use data::{BadState, BadStateKind, Health, SimData, StepStatus};
pub use model::{HandIndices, MUJOCO_VERSION, RobotIndices, SimModel};
pub use mujoco_rs::prelude::MjtObjBase as ObjKind;
pub use rays::MujocoCaster;
/// MuJoCo's own data type on a model, for baselines that bypass hexo's wrapper.
pub type RawData<'m> = mujoco_rs::prelude::MjData<&'m mujoco_rs::prelude::MjModel>;

/// Errors of the simulation crate.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum SimError {
    /// The linked MuJoCo library is not the version hexo is built for.
    #[error(
        "MuJoCo {found} is loaded but hexo needs {expected}: run scripts/setup.sh (installs it into .deps/mujoco)"
    )]
    WrongMujocoVersion {
        /// Version of the loaded library.
        found: String,
        /// Version required.
        expected: &'static str,
    },
    /// MuJoCo rejected the model.
    #[error("MuJoCo could not load the model{}: {message}", file.as_ref().map(|p| format!(" {}", p.display())).unwrap_or_default())]
    Load {
        /// The model file, if loaded from one.
        file: Option<PathBuf>,
        /// MuJoCo's message.
        message: String,
    },
    /// The robot description failed (missing download, wrong model, …).
    #[error(transparent)]
    Robot(#[from] hexo_robot::RobotError),
    /// An operation that needs a robot scene on another scene.
    #[error("this scene was not generated from the robot description")]
    NotARobotScene,
    /// The robot's hands are welded in this model (the training model): no hand joints to read
    /// or command.
    #[error("the hands are welded in this model (training model): no hand joints")]
    NoHands,
    /// A named object does not exist.
    #[error("no {kind} named {name}")]
    UnknownName {
        /// Object kind.
        kind: String,
        /// Name (or id).
        name: String,
    },
    /// A control value is NaN or infinite.
    #[error("non-finite control at index {index}")]
    NonFiniteControl {
        /// Index (0–28 body, 29–40 hands).
        index: usize,
    },
    /// Rendering failed.
    #[error("rendering failed: {0}")]
    Render(String),
}
