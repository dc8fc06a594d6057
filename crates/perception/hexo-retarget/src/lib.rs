//! # hexo-retarget
//!
//! Joint-space retargeting of the exoskeleton onto the Unitree G1 (paper: "Upper-Body
//! Alignment"): the exoskeleton's decoded state (`hexo_exo::ExoState`: upper-arm orientation,
//! elbow flexion, wrist rotation, glove closures, with held/flagged input) → targets for the 29
//! body joints (arms from the exoskeleton; waist and legs at the standing pose) and the 12 Inspire
//! joints, with velocity limits, optional smoothing and per-frame diagnostics.
//!
//! **Does**: the G1 shoulder and wrist IK on `hexo-kin` sub-chains of the G1 model
//! (`hexo_robot::RobotKinematics`; [`g1_arm`], [`G1ArmIk`]), the elbow map ([`ElbowMap`]), the
//! glove → Inspire mapping ([`hand`]), the waist from the wearer's trunk ([`WaistConfig`]),
//! target conditioning ([`filter`]), the output and diagnostics types ([`targets`]), and the
//! stage ([`Retargeter`]) over any [`ArmSolver`]; the whole offline chain from a recorded human
//! motion through a virtual exoskeleton ([`offline`], [`MotionRetargeter`]); G1 trajectory files
//! (CSV, and parquet with the `parquet` feature: [`trajectory`]); the Cartesian end-effector IK
//! baseline ([`cartesian`], xr_teleoperate's cost) and the elbow-position comparison with it
//! ([`compare`]); the written G1 arm against the source motion's own joint positions (G1 FK of
//! the written joints, the forearm along the wrist-roll axis) and the per-frame list of what the
//! G1 could not follow, with the limited joints and the error left ([`fidelity`]).
//!
//! **Does not**: read or write rerun recordings, simulate, or run the robot (the `hexo` app
//! and `hexo-sim` do); the legs are left to the balance controller (standing pose).
//!
//! Per frame, both arms and hands, on the G1 model: ≈12 µs median (≈15 µs with the exoskeleton
//! decoding in front; `cargo bench -p hexo-retarget`).
//!
//! Main types: [`Retargeter`], [`RetargetConfig`], [`G1ArmIk`], [`RobotTargets`],
//! [`FrameDiagnostics`], [`hand::HandMap`], [`filter::JointFilter`], [`MotionRetargeter`],
//! [`Trajectory`], [`CartesianArmIk`], [`ElbowComparison`], [`SourceComparison`].

pub mod cartesian;
pub mod compare;
pub mod error;
pub mod fidelity;
pub mod filter;
pub mod g1_arm;
pub mod hand;
pub mod offline;
pub mod pipeline;
pub mod targets;
pub mod trajectory;

pub use cartesian::{CartesianArmIk, CartesianConfig};
pub use compare::{ElbowComparison, ErrorStats};
pub use error::RetargetError;
pub use fidelity::{
    ArmDirections, G1ArmAxes, SourceComparison, SourceErrors, Unreachable, unreachable,
};
pub use filter::{JointFilter, JointSet, LimitConfig, Smoothing};
pub use g1_arm::{ArmGeometry, ArmSegments, ArmSolver, G1ArmIk};
pub use offline::{MotionRetargeter, OfflineConfig, OfflineFrame};
pub use pipeline::{ElbowMap, RetargetConfig, Retargeter, WaistConfig, WaistMode, waist_angles};
pub use targets::{FrameDiagnostics, RobotTargets};
pub use trajectory::Trajectory;
