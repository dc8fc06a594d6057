//! The retargeting output: joint targets for the whole robot, and per-frame diagnostics.

use hexo_core::Time;
use hexo_exo::ArmFlags;
use hexo_robot::{BODY_JOINTS, HAND_JOINTS, NUM_ACTIVE_JOINTS, NUM_BODY_JOINTS, NUM_HAND_JOINTS};

use crate::filter::JointSet;

/// Targets for one frame. Legs are the default standing pose (the RL balance controller drives
/// them); the waist is the default pose unless a waist source is given; arms and hands come
/// from the exoskeleton.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct RobotTargets {
    /// Time of validity (the exoskeleton frame's).
    pub stamp: Time,
    /// Body joint targets, rad, unitree_sdk2 order (`hexo_robot::BODY_JOINTS`); shape (29).
    pub body: [f64; NUM_BODY_JOINTS],
    /// Inspire joint angles, rad (`hexo_robot::HAND_JOINTS` order: left then right); shape (12).
    pub hand: [f64; NUM_HAND_JOINTS],
    /// Inspire commands in [0, 1] (1 = open), same order; shape (12).
    pub hand_command: [f64; NUM_HAND_JOINTS],
}

impl RobotTargets {
    /// Column names of a trajectory table: `t`, the 29 body joints, the 12 hand joints (names as
    /// in the robot description).
    #[must_use]
    pub fn column_names() -> Vec<&'static str> {
        std::iter::once("t")
            .chain(BODY_JOINTS.iter().map(|j| j.name))
            .chain(HAND_JOINTS.iter().map(|j| j.name))
            .collect()
    }

    /// One table row in [`RobotTargets::column_names`] order (t in seconds, angles in rad).
    #[must_use]
    pub fn row(&self) -> Vec<f64> {
        std::iter::once(self.stamp.as_secs_f64())
            .chain(self.body)
            .chain(self.hand)
            .collect()
    }

    /// The 41 active joint targets (body then hand angles).
    #[must_use]
    pub fn active(&self) -> [f64; NUM_ACTIVE_JOINTS] {
        std::array::from_fn(|i| {
            if i < NUM_BODY_JOINTS {
                self.body[i]
            } else {
                self.hand[i - NUM_BODY_JOINTS]
            }
        })
    }
}

/// What happened in one frame, per arm where relevant (index 0 = left).
#[derive(Clone, Copy, Debug, Default, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct FrameDiagnostics {
    /// Time of validity.
    pub stamp: Time,
    /// Shoulder IK: remaining upper-arm orientation error, rad.
    pub shoulder_residual: [f64; 2],
    /// Wrist IK: remaining hand orientation error, rad.
    pub wrist_residual: [f64; 2],
    /// Elbow: how far the requested angle lies beyond the G1's joint limit, rad (0 when
    /// reachable).
    #[serde(default)]
    pub elbow_residual: [f64; 2],
    /// IK iterations, `[arm][shoulder, wrist]`.
    pub iterations: [[usize; 2]; 2],
    /// Joints whose target hit a limit (in the IK or the filter).
    pub at_limit: JointSet,
    /// Joints slowed by the velocity limit.
    pub rate_limited: JointSet,
    /// The exoskeleton decoder's flags (held / flagged input).
    pub exo_flags: [ArmFlags; 2],
}

impl FrameDiagnostics {
    /// Whether any input of this frame was held by the decoder.
    #[must_use]
    pub fn held(&self) -> bool {
        self.exo_flags.iter().any(|f| f.any_held())
    }
}
