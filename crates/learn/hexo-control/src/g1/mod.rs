//! The G1 balance task: state, observations, actions + PD, commands, upper-body curriculum,
//! rewards, terminations, domain randomisation, and [`G1VecEnv`] over a [`G1Sim`] backend
//! (MuJoCo: `mujoco`, feature `mujoco`).
//!
//! Everything except [`G1VecEnv`]'s stepping is a pure function of plain data, so it is tested
//! without a simulator.

pub mod command;
pub mod curriculum;
pub mod domain;
mod env;
pub mod gait;
#[cfg(feature = "mujoco")]
pub mod mujoco;
pub mod obs;
pub mod pd;
pub mod reward;
pub mod state;

pub use command::{Command, Role};
pub use domain::{DomainSample, PhysicsSample};
pub use env::{G1Sim, G1VecEnv, InitialState, SimError};
pub use gait::GaitClock;
pub use obs::ObsLayout;
pub use state::{FootState, RobotState};
