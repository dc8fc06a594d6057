//! Mutable simulation state, the staged step, and bad-state handling.
//!
//! ```text
//!   step1 (positions, velocities, sensors)  →  set controls  →  step2 (actuation, integration)
//!                                                                    │
//!                                                      health check ─┴─► Ok | Reset(BadState)
//! ```
//! `step1`/`step2` split MuJoCo's `mj_step` so controls are computed from the current
//! kinematics (MuJoCo's control callback position). A non-finite or diverged state never
//! escapes: it is detected after every step, the episode is reset to the standing keyframe (or
//! `qpos0` for non-robot scenes), and the event is counted and kept for the report.

use mujoco_rs::prelude::{MjData, MjModel, MjtWarning};
use nalgebra::{Isometry3, Translation3, UnitQuaternion, Vector3};

use hexo_core::quat_from_wxyz;
use hexo_robot::{BODY_JOINTS, HAND_JOINTS, NUM_BODY_JOINTS, NUM_HAND_JOINTS};

use crate::{SimError, SimModel};

/// Why a state was rejected.
#[derive(Clone, Debug, PartialEq)]
pub enum BadStateKind {
    /// A non-finite number in a state vector.
    NonFinite {
        /// `qpos`, `qvel` or `qacc`.
        field: &'static str,
        /// Index in that vector.
        index: usize,
    },
    /// A velocity beyond [`SimData::max_speed`]: the integration blew up.
    Diverged {
        /// Degree of freedom.
        dof: usize,
        /// Its speed (rad/s or m/s).
        speed: f64,
    },
    /// MuJoCo itself found a bad state (and reset the data); the warning's name.
    Mujoco(&'static str),
}

/// One rejected state.
#[derive(Clone, Debug, PartialEq)]
pub struct BadState {
    /// Simulation time at which it was found, s.
    pub time: f64,
    /// Step count of the episode at which it was found.
    pub step: u64,
    /// What was wrong.
    pub kind: BadStateKind,
}

impl std::fmt::Display for BadState {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match &self.kind {
            BadStateKind::NonFinite { field, index } => {
                write!(
                    f,
                    "non-finite {field}[{index}] at t = {:.3} s (step {})",
                    self.time, self.step
                )
            }
            BadStateKind::Diverged { dof, speed } => {
                write!(
                    f,
                    "diverged: |qvel[{dof}]| = {speed:.3e} at t = {:.3} s (step {})",
                    self.time, self.step
                )
            }
            BadStateKind::Mujoco(w) => write!(
                f,
                "MuJoCo warning {w} at t = {:.3} s (step {})",
                self.time, self.step
            ),
        }
    }
}

/// Result of a step.
#[derive(Clone, Debug, PartialEq)]
#[must_use]
pub enum StepStatus {
    /// The state is good.
    Ok,
    /// The state was bad; the data has been reset.
    Reset(BadState),
}

/// Bad-state statistics of one [`SimData`].
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Health {
    /// Number of bad states found (and resets done) since creation.
    pub resets: u64,
    /// The most recent events (at most [`Health::KEEP`]).
    pub events: Vec<BadState>,
}

impl Health {
    /// How many events are kept.
    pub const KEEP: usize = 64;

    fn record(&mut self, e: BadState) {
        self.resets += 1;
        if self.events.len() == Self::KEEP {
            self.events.remove(0);
        }
        self.events.push(e);
    }
}

const CHECKED_WARNINGS: [(MjtWarning, &str); 3] = [
    (MjtWarning::mjWARN_BADQPOS, "BADQPOS"),
    (MjtWarning::mjWARN_BADQVEL, "BADQVEL"),
    (MjtWarning::mjWARN_BADQACC, "BADQACC"),
];

/// The mutable simulation state of one episode, allocated from a [`SimModel`].
#[derive(Debug)]
pub struct SimData<'m> {
    model: &'m SimModel,
    /// The MuJoCo data (for anything the helpers below do not cover).
    pub mj: MjData<&'m MjModel>,
    /// Bad-state statistics.
    pub health: Health,
    /// Speed above which a dof counts as diverged, rad/s or m/s (default: `1e3`).
    pub max_speed: f64,
    step: u64,
    warnings_seen: [i32; 3],
}

impl<'m> SimData<'m> {
    /// Allocates a state and resets it (standing keyframe for robot scenes).
    #[must_use]
    pub fn new(model: &'m SimModel) -> Self {
        let mut data = Self {
            model,
            mj: MjData::new(&model.mj),
            health: Health::default(),
            max_speed: 1e3,
            step: 0,
            warnings_seen: [0; 3],
        };
        data.reset();
        data
    }

    /// The model this state belongs to.
    #[must_use]
    pub fn model(&self) -> &'m SimModel {
        self.model
    }

    /// Resets to the standing keyframe (robot scenes) or `qpos0`, and runs forward kinematics.
    pub fn reset(&mut self) {
        match self.model.robot.as_ref().map(|r| r.stand_key) {
            Some(key) => {
                if self.mj.reset_keyframe(key).is_err() {
                    self.mj.reset();
                }
            }
            None => self.mj.reset(),
        }
        self.step = 0;
        self.mj.forward();
        self.sync_warnings();
    }

    /// Simulation time, s.
    #[must_use]
    pub fn time(&self) -> f64 {
        self.mj.time()
    }

    /// Steps taken since the last reset.
    #[must_use]
    pub fn steps(&self) -> u64 {
        self.step
    }

    /// First stage: positions, velocities and sensors that depend on them, from the current state.
    /// Set controls after this and before [`SimData::step2`].
    pub fn step1(&mut self) {
        self.mj.step1();
    }

    /// Second stage: actuation, acceleration and integration; then the health check.
    pub fn step2(&mut self) -> StepStatus {
        self.mj.step2();
        self.step += 1;
        self.check()
    }

    /// One whole step (`mj_step`) with the controls as they are; then the health check.
    pub fn step(&mut self) -> StepStatus {
        self.mj.step();
        self.step += 1;
        self.check()
    }

    /// Recomputes everything derived from the state (`mj_forward`) without advancing time.
    pub fn forward(&mut self) {
        self.mj.forward();
    }

    fn sync_warnings(&mut self) {
        let w = self.mj.warning();
        for (slot, (kind, _)) in self.warnings_seen.iter_mut().zip(CHECKED_WARNINGS) {
            *slot = w[kind as usize].number;
        }
    }

    /// Checks the state; resets and records if it is bad.
    fn check(&mut self) -> StepStatus {
        let time = self.mj.time();
        let mut kind = None;
        // MuJoCo resets the data itself when it finds a bad qpos/qvel/qacc; it counts a warning.
        let w = self.mj.warning();
        for (seen, (k, name)) in self.warnings_seen.iter().zip(CHECKED_WARNINGS) {
            if w[k as usize].number > *seen {
                kind = Some(BadStateKind::Mujoco(name));
                break;
            }
        }
        if kind.is_none() {
            kind = first_non_finite(self.mj.qpos(), "qpos")
                .or_else(|| first_non_finite(self.mj.qvel(), "qvel"))
                .or_else(|| first_non_finite(self.mj.qacc(), "qacc"));
        }
        if kind.is_none()
            && let Some((dof, speed)) = self
                .mj
                .qvel()
                .iter()
                .map(|v| v.abs())
                .enumerate()
                .find(|(_, v)| *v > self.max_speed)
        {
            kind = Some(BadStateKind::Diverged { dof, speed });
        }
        match kind {
            None => StepStatus::Ok,
            Some(kind) => {
                let event = BadState {
                    time,
                    step: self.step,
                    kind,
                };
                tracing::warn!("bad simulation state, resetting: {event}");
                self.health.record(event.clone());
                self.reset();
                StepStatus::Reset(event)
            }
        }
    }

    // ---- robot helpers (scenes generated from the robot description) ----

    fn indices(&self) -> Result<&'m crate::RobotIndices, SimError> {
        self.model.robot_indices()
    }

    /// Body joint positions, SDK order, rad.
    ///
    /// # Errors
    /// [`SimError::NotARobotScene`].
    pub fn body_q(&self) -> Result<[f64; NUM_BODY_JOINTS], SimError> {
        let idx = self.indices()?;
        let qpos = self.mj.qpos();
        Ok(idx.body_qpos.map(|a| qpos[a]))
    }

    /// Body joint velocities, SDK order, rad/s.
    ///
    /// # Errors
    /// [`SimError::NotARobotScene`].
    pub fn body_qd(&self) -> Result<[f64; NUM_BODY_JOINTS], SimError> {
        let idx = self.indices()?;
        let qvel = self.mj.qvel();
        Ok(idx.body_dof.map(|a| qvel[a]))
    }

    /// Active hand joint angles, `HAND_JOINTS` order, rad.
    ///
    /// # Errors
    /// [`SimError::NotARobotScene`].
    pub fn hand_q(&self) -> Result<[f64; NUM_HAND_JOINTS], SimError> {
        let hands = self.indices()?.hands.as_ref().ok_or(SimError::NoHands)?;
        let qpos = self.mj.qpos();
        Ok(hands.qpos.map(|a| qpos[a]))
    }

    /// Sets the 29 body actuator controls (position targets in rad, or torques in N·m for
    /// torque scenes), clamped to each actuator's control range. Non-finite values are refused.
    ///
    /// # Errors
    /// [`SimError::NotARobotScene`], [`SimError::NonFiniteControl`].
    pub fn set_body_ctrl(&mut self, u: &[f64; NUM_BODY_JOINTS]) -> Result<(), SimError> {
        let idx = self.indices()?;
        if let Some(i) = u.iter().position(|v| !v.is_finite()) {
            return Err(SimError::NonFiniteControl { index: i });
        }
        let range = self.model.mj.actuator_ctrlrange();
        let ctrl = self.mj.ctrl_mut();
        for (i, &c) in idx.body_ctrl.iter().enumerate() {
            let [lo, hi] = range[c];
            ctrl[c] = u[i].clamp(lo, hi);
        }
        Ok(())
    }

    /// Sets the 12 hand targets in rad (clamped to the joint ranges).
    ///
    /// # Errors
    /// [`SimError::NotARobotScene`], [`SimError::NoHands`], [`SimError::NonFiniteControl`].
    pub fn set_hand_ctrl(&mut self, q: &[f64; NUM_HAND_JOINTS]) -> Result<(), SimError> {
        let idx = self.indices()?.hands.as_ref().ok_or(SimError::NoHands)?;
        if let Some(i) = q.iter().position(|v| !v.is_finite()) {
            return Err(SimError::NonFiniteControl {
                index: NUM_BODY_JOINTS + i,
            });
        }
        let ctrl = self.mj.ctrl_mut();
        for (i, h) in HAND_JOINTS.iter().enumerate() {
            ctrl[idx.ctrl[i]] = q[i].clamp(h.lower, h.upper);
        }
        Ok(())
    }

    /// Sets the 12 hand targets from robot commands in [0, 1] (1 = open).
    ///
    /// # Errors
    /// As [`SimData::set_hand_ctrl`].
    pub fn set_hand_command(&mut self, cmd: &[f64; NUM_HAND_JOINTS]) -> Result<(), SimError> {
        let mut q = [0.0; NUM_HAND_JOINTS];
        for (i, h) in HAND_JOINTS.iter().enumerate() {
            q[i] = h.denormalise(cmd[i]);
        }
        self.set_hand_ctrl(&q)
    }

    /// Writes body joint positions into `qpos` (kinematic replay; call [`SimData::forward`] after).
    ///
    /// # Errors
    /// [`SimError::NotARobotScene`].
    pub fn set_body_q(&mut self, q: &[f64; NUM_BODY_JOINTS]) -> Result<(), SimError> {
        let idx = self.indices()?;
        let qpos = self.mj.qpos_mut();
        for (i, &a) in idx.body_qpos.iter().enumerate() {
            qpos[a] = BODY_JOINTS[i].clamp(q[i]);
        }
        Ok(())
    }

    /// `world_from_pelvis` (the free base joint).
    ///
    /// # Errors
    /// [`SimError::NotARobotScene`].
    pub fn base_pose(&self) -> Result<Isometry3<f64>, SimError> {
        let a = self.indices()?.base_qpos;
        let q = &self.mj.qpos()[a..a + 7];
        Ok(Isometry3::from_parts(
            Translation3::new(q[0], q[1], q[2]),
            quat_from_wxyz([q[3], q[4], q[5], q[6]]),
        ))
    }

    /// Base velocity: linear in the world frame (m/s), angular in the pelvis frame (rad/s).
    ///
    /// # Errors
    /// [`SimError::NotARobotScene`].
    pub fn base_velocity(&self) -> Result<(Vector3<f64>, Vector3<f64>), SimError> {
        let a = self.indices()?.base_dof;
        let v = &self.mj.qvel()[a..a + 6];
        Ok((
            Vector3::new(v[0], v[1], v[2]),
            Vector3::new(v[3], v[4], v[5]),
        ))
    }

    /// `world_from_body` of any body (after `step1`/`forward`).
    #[must_use]
    pub fn body_pose(&self, body: usize) -> Isometry3<f64> {
        let p = self.mj.xpos()[body];
        let q = self.mj.xquat()[body];
        Isometry3::from_parts(Translation3::new(p[0], p[1], p[2]), quat_from_wxyz(q))
    }

    /// `world_from_site` of any site (after `step1`/`forward`).
    #[must_use]
    pub fn site_pose(&self, site: usize) -> Isometry3<f64> {
        let p = self.mj.site_xpos()[site];
        let m = self.mj.site_xmat()[site];
        let rot = nalgebra::Rotation3::from_matrix_unchecked(nalgebra::Matrix3::new(
            m[0], m[1], m[2], m[3], m[4], m[5], m[6], m[7], m[8],
        ));
        Isometry3::from_parts(
            Translation3::new(p[0], p[1], p[2]),
            UnitQuaternion::from_rotation_matrix(&rot),
        )
    }

    /// A sensor's values by sensor id.
    #[must_use]
    pub fn sensor(&self, id: usize) -> &[f64] {
        let adr = self.model.mj.sensor_adr()[id] as usize;
        let dim = self.model.mj.sensor_dim()[id] as usize;
        &self.mj.sensordata()[adr..adr + dim]
    }
}

fn first_non_finite(v: &[f64], field: &'static str) -> Option<BadStateKind> {
    v.iter()
        .position(|x| !x.is_finite())
        .map(|index| BadStateKind::NonFinite { field, index })
}
