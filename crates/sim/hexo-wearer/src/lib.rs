//! # hexo-wearer
//!
//! A simulated HumanoidExo wearer, so the whole data path (record → convert → dataset) runs
//! without hardware: a kinematic human of the G1's upper-body size (the paper recruits such
//! operators) in a MuJoCo PlaceToy scene — a furnished room, a table, a tray and toys —
//! performing the paper's tasks ([`script`]: PlaceToy, Walk & PlaceToy), wearing
//! - the virtual exoskeleton (`hexo_exo::VirtualExo`: encoders with the passive glenohumeral
//!   DoF and the elbow, forearm and glove IMUs in their own yawed worlds, glove channels, with
//!   noise, random encoder zeros and a home pose at the start of every recording to calibrate
//!   from),
//! - a head camera (on the head, which turns to the toy and the tray) and two wrist cameras on
//!   the gloves at the robot's wrist-camera mount, rendered from the human's point of view (so
//!   images differ from the robot's, as in the paper),
//! - the back-mounted Mid-360 and its IMU (`hexo-sensors`' scan pattern and IMU model, cast by
//!   `hexo_sim::MujocoCaster` on the same scene: the wearer's own body is visible to it, as the
//!   real one is),
//!
//! and recorded through `hexo-record` ([`source::WearerSource`] is a `hexo_record::Source`),
//! with the task text, episode boundaries and ground truth ([`truth`]: torso pose, arm segment
//! poses, fingers, head, toy).
//!
//! **Does**: the body and world MJCF ([`body`], [`world`]), the human arm IK ([`armik`]), the
//! scripted tasks ([`script`]), the source ([`source`]), batches of episodes ([`batch`]).
//! **Does not**: physics (the body is posed kinematically; toys follow the hand), retargeting or
//! odometry (those run at conversion, `hexo-dataset`'s stages), or the robot side. The task
//! itself (room, table, tray, toys, instruction, randomisation) is `hexo-tasks`' description,
//! shared with the robot.
//!
//! Layering note: this sim-layer crate depends on `hexo-record` (io) for the `Source` trait and
//! message types; `hexo-record` depends only on `hexo-core` and `hexo-robot`, so there is no
//! cycle.
//!
//! Main types: [`World`], [`WearerConfig`], [`Script`], [`Rig`], [`WearerSource`].
//!
//! ```no_run
//! use hexo_wearer::{Rig, TaskKind, World, WearerConfig, batch::record_episodes};
//! let cfg = WearerConfig::default();
//! let world = World::new(&cfg)?;
//! let mut rig = Rig::new(&world, &cfg)?;
//! let out = std::path::Path::new("out/exo");
//! let eps = record_episodes(&mut rig, TaskKind::PlaceToy, 3, 0, out, None, &mut |_, _, _| {})?;
//! # Ok::<(), hexo_wearer::WearerError>(())
//! ```

pub mod armik;
pub mod batch;
pub mod body;
pub mod config;
mod error;
pub mod eval;
pub mod script;
pub mod source;
pub mod truth;
pub mod world;

pub use config::WearerConfig;
pub use error::WearerError;
pub use script::{EpisodeParams, Script, TaskKind, WearerState};
pub use source::{Rig, WearerSource};
pub use world::World;
