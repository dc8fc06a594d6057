//! # hexo-tasks
//!
//! The paper's experiments as data and as environments (paper: "Experiments").
//!
//! **Does**:
//! - describe tasks, rooms and objects in TOML ([`desc`]: `assets/{tasks,scenes,objects}/*.toml`,
//!   embedded at build time; a new object, room or task is a new file), with the language
//!   instruction, object sets (`train`, `unseen`), spawn regions and success thresholds;
//! - draw an episode from a seed ([`sample`]), the same draw for the simulated wearer
//!   (`hexo-wearer`) and the robot, so exo and robot episodes of a seed are the same episode;
//! - turn a scene into geometry ([`scene`]: LiDAR primitives and MJCF, objects as mocap or free
//!   bodies);
//! - detect success honestly on plain state ([`success`]: the object's centre inside the tray's
//!   inner box, slower than 1 cm/s for 0.5 s, touching no hand, the robot not fallen);
//! - run the tasks on the simulated G1 + Inspire ([`robot`]): contact-only grasping (no welds,
//!   no attachments), upper body and hands on the robot's PD at the physics rate, a pluggable
//!   lower body ([`robot::LowerBody`]; today the `kinematic` one);
//! - a scripted expert per task on privileged state ([`expert`]) and evaluation over seeds in
//!   parallel ([`eval`], Wilson intervals in [`stats`]).
//!
//! **Does not**: learn policies (`hexo-policy`), balance or walk the robot (`hexo-control`'s
//! controller plugs in as a [`robot::LowerBody`]), record or convert (`hexo-record`,
//! `hexo-dataset`), or pose the wearer (`hexo-wearer`).
//!
//! ```no_run
//! use hexo_tasks::{Library, desc::ObjectSet, eval::{EvalConfig, evaluate}};
//! let lib = Library::builtin()?;
//! let report = evaluate(lib, &EvalConfig { task: "place_toy".into(), trials: 4, ..EvalConfig::default() })?;
//! println!("{:.0} %", 100.0 * report.success_rate);
//! # Ok::<(), hexo_tasks::TaskError>(())
//! ```

pub mod desc;
mod error;
pub mod eval;
pub mod expert;
pub mod robot;
pub mod sample;
pub mod scene;
pub mod stats;
pub mod success;

pub use desc::{Library, ObjectDesc, SceneDesc, TaskDesc};
pub use error::TaskError;
pub use sample::{TaskSample, episode_seed};
