//! # hexo-exo
//!
//! The HumanoidExo arm exoskeleton, human side (paper: "Bridging the Embodiment Gap",
//! "Upper-Body Alignment"): the exoskeleton is isomorphic to the *human* arm, so its readings are
//! first turned into human arm segment orientations; `hexo-retarget` then maps those onto the
//! G1 joint by joint.
//!
//! **Does**:
//! - [`model`]: the exoskeleton description from TOML, a DH table per arm (standard or modified,
//!   [`dh`]) with active, passive (the two extra glenohumeral DoF) and coupled linkage joints,
//!   encoders, the elbow motor joint, IMU mounts, glove channels. Default:
//!   `config/default_exo.toml` (embedded; sized to the G1 arm).
//! - [`kin`]: FK of the upper-arm attachment, orientation and point Jacobians.
//! - [`ik`]: a small damped-least-squares IK over a chain trait (exo-side IK; the G1 side can use
//!   the same trait over a `hexo-kin` chain).
//! - [`sensors`]: the raw, time-stamped device messages; [`calib`]: calibration file and the
//!   home-pose capture; [`wrist`]: the two-IMU wrist formula (the paper's, corrected and
//!   derived); [`decode`]: raw frames → calibrated arm state, with held/flagged bad input.
//! - [`human`]: human motion from BVH ([`human::bvh`]), DeepMimic ([`human::deepmimic`]) and
//!   programmatic trajectories ([`human::synthetic`]) in one torso-frame convention, with the
//!   trunk relative to the pelvis where the source has it and the source's skeleton (joint
//!   positions) or a stick figure ([`human::skeleton`]). Every import derives the arm segments
//!   from the skeleton's joint positions by one rule ([`human::segments`]: upper-arm twist from
//!   the arm plane, forearm exactly elbow → wrist), whatever the file's rest pose or bone axes;
//!   synthetic BVH skeletons in chosen conventions test it ([`human::synthetic::posed_bvh`]).
//! - [`virtual_exo`]: what the exoskeleton would read on a recorded human (IK, quantisation,
//!   IMU noise, bias, drift, dropouts; seeded).
//!
//! **Does not**: know the G1 (that is `hexo-robot` / `hexo-kin` / `hexo-retarget`), talk to
//! hardware, or simulate physics.
//!
//! Main types: [`ExoModel`], [`ArmModel`], [`ArmData`], [`Calibration`], [`HomeCapture`],
//! [`ExoFrame`], [`ExoDecoder`], [`ExoState`], [`HumanMotion`], [`VirtualExo`].

pub mod calib;
pub mod decode;
pub mod dh;
pub mod error;
pub mod human;
pub mod ik;
pub mod kin;
pub mod model;
pub mod sensors;
pub mod virtual_exo;
pub mod wrist;

pub use calib::{Calibration, HomeCapture};
pub use decode::{ArmFlags, ArmState, DecoderConfig, ExoDecoder, ExoState};
pub use dh::{DhConvention, DhRow};
pub use error::{ExoError, MotionError};
pub use human::{ArmPose, HandPose, HumanFrame, HumanMotion, Skeleton, StickFigure};
pub use ik::{DlsParams, DlsSolver, IkChain, IkReport, IkTarget};
pub use kin::ArmData;
pub use model::{ArmModel, ExoConfig, ExoModel};
pub use sensors::{ArmFrame, ExoFrame};
pub use virtual_exo::{VirtualExo, VirtualExoConfig};
