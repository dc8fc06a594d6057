//! Observation layout, observation building and the mirror maps of the G1 task.
//!
//! One actor frame (paper: `o_t = [c_t, ω_b, g_b, q, q̇, a_{t−1}]`):
//!
//! | slice | content | scale |
//! |---|---|---|
//! | `c_t` (3, or 4 with `v_y*`) | `v_x*`, (`v_y*`), `ω_z*`, `h*` | lin_vel, (lin_vel), yaw_cmd, height_cmd |
//! | 3 | `ω_b` (IMU frame) | ang_vel |
//! | 3 | `g_b` (IMU frame) | 1 |
//! | 29 | `q − q0`, SDK order | dof_pos |
//! | 29 | `q̇` | dof_vel |
//! | n_a | `a_{t−1}` (clipped, unscaled) | 1 |
//!
//! The actor observation stacks `history` frames, **newest first**. The critic observation is
//! the current noise-free frame plus the pelvis linear velocity (pelvis frame, × lin_vel), the
//! pelvis height above the lower sole, and the two foot-contact flags.

use hexo_robot::NUM_BODY_JOINTS;
use hexo_robot::joints::{BODY_JOINTS, JointGroup, default_pose};
use rand::Rng;

use super::command::Command;
use super::state::RobotState;
use crate::config::{ActionJoints, G1TaskConfig, ImuFrame, ObsConfig, ObsKind};
use crate::env::EnvMirror;
use crate::mirror::MirrorMap;

/// Sizes and joint sets of the G1 task's vectors.
#[derive(Clone, Debug, PartialEq)]
pub struct ObsLayout {
    /// Command block length (3 or 4).
    pub command_dim: usize,
    /// One actor frame's length.
    pub frame_dim: usize,
    /// Frames stacked.
    pub history: usize,
    /// Actor observation length (`frame_dim × history`).
    pub obs_dim: usize,
    /// Critic observation length (`frame_dim + 6`).
    pub critic_obs_dim: usize,
    /// Body joints the policy drives, SDK indices (action order).
    pub action_joints: Vec<usize>,
    /// The other body joints (upper-body targets), SDK indices.
    pub upper_joints: Vec<usize>,
    /// The frame ends with the 4 gait-clock values.
    pub gait_clock: bool,
    /// The observation layout.
    pub kind: ObsKind,
}

/// Width of holosoma's G1 locomotion observation.
pub const HOLOSOMA_OBS_DIM: usize = 100;

/// Length of the gait-clock block.
pub const CLOCK_DIM: usize = 4;

/// Extra critic values after the frame: base velocity (3), height (1), contacts (2).
pub const CRITIC_EXTRA: usize = 6;

impl ObsLayout {
    /// The layout for a task config.
    #[must_use]
    pub fn new(cfg: &G1TaskConfig) -> Self {
        let action_joints: Vec<usize> = BODY_JOINTS
            .iter()
            .enumerate()
            .filter(|(_, j)| match cfg.action.joints {
                ActionJoints::Legs => j.group == JointGroup::Leg,
                ActionJoints::LegsWaist => matches!(j.group, JointGroup::Leg | JointGroup::Waist),
                ActionJoints::All => true,
            })
            .map(|(i, _)| i)
            .collect();
        let upper_joints = (0..NUM_BODY_JOINTS)
            .filter(|i| !action_joints.contains(i))
            .collect();
        let command_dim = if cfg.obs.command_vy { 4 } else { 3 };
        let gait_clock = cfg.obs.gait_clock && cfg.obs.kind == ObsKind::Hexo;
        let frame_dim = match cfg.obs.kind {
            ObsKind::Hexo => {
                command_dim
                    + 6
                    + 2 * NUM_BODY_JOINTS
                    + action_joints.len()
                    + if gait_clock { CLOCK_DIM } else { 0 }
            }
            ObsKind::HolosomaLoco => HOLOSOMA_OBS_DIM,
        };
        let history = cfg.obs.history.max(1);
        Self {
            command_dim,
            frame_dim,
            history,
            obs_dim: frame_dim * history,
            critic_obs_dim: frame_dim + CRITIC_EXTRA,
            action_joints,
            upper_joints,
            gait_clock,
            kind: cfg.obs.kind,
        }
    }

    /// Number of actions.
    #[must_use]
    pub fn action_dim(&self) -> usize {
        self.action_joints.len()
    }

    /// Mirror maps of actor obs, critic obs and actions.
    ///
    /// # Errors
    /// When the driven joints are not closed under mirroring (never for the built-in sets).
    pub fn mirror(&self) -> Result<EnvMirror, crate::ControlError> {
        if self.kind != ObsKind::Hexo {
            return Err(crate::ControlError::Config {
                origin: "task.obs.kind".into(),
                message: "mirror maps exist for hexo's own observation only".into(),
            });
        }
        let cmd = if self.command_dim == 4 {
            MirrorMap::signs(&[1.0, -1.0, -1.0, 1.0])
        } else {
            MirrorMap::signs(&[1.0, -1.0, 1.0])
        };
        let joints = MirrorMap::body_joints();
        let action = MirrorMap::joint_subset(&self.action_joints)?;
        // Clock: the feet swap.
        let clock = MirrorMap {
            perm: vec![2, 3, 0, 1],
            sign: vec![1.0; 4],
        };
        let ang = MirrorMap::angular_velocity();
        let grav = MirrorMap::velocity(); // gravity: (x, −y, z)
        let mut blocks = vec![&cmd, &ang, &grav, &joints, &joints, &action];
        if self.gait_clock {
            blocks.push(&clock);
        }
        let frame = MirrorMap::concat(&blocks);
        let contacts = MirrorMap {
            perm: vec![1, 0],
            sign: vec![1.0, 1.0],
        };
        let critic = MirrorMap::concat(&[
            &frame,
            &MirrorMap::velocity(),
            &MirrorMap::identity(1),
            &contacts,
        ]);
        Ok(EnvMirror {
            obs: frame.repeat(self.history),
            critic_obs: critic,
            action,
        })
    }
}

/// Angular velocity and projected gravity in the configured IMU frame.
#[must_use]
pub fn imu_signals(obs: &ObsConfig, s: &RobotState) -> ([f64; 3], [f64; 3]) {
    match obs.imu_frame {
        ImuFrame::Pelvis => (s.base_ang_vel_base.into(), s.projected_gravity().into()),
        ImuFrame::Torso => (
            s.torso_ang_vel_torso.into(),
            s.torso_projected_gravity().into(),
        ),
    }
}

/// Writes one actor frame (see the module table) into `out` (length `frame_dim`). With `noise`,
/// uniform noise of the configured half-widths (in physical units, then scaled) is added.
#[allow(clippy::cast_possible_truncation)]
pub fn write_frame<R: Rng + ?Sized>(
    cfg: &ObsConfig,
    layout: &ObsLayout,
    s: &RobotState,
    cmd: &Command,
    last_action: &[f32],
    mut noise: Option<&mut R>,
    out: &mut [f32],
) {
    let q0 = default_pose();
    let mut u = |half: f64| -> f64 {
        match noise.as_deref_mut() {
            Some(r) if half > 0.0 => r.random_range(-half..=half),
            _ => 0.0,
        }
    };
    let clip = cfg.clip;
    let mut k = 0;
    let mut put = |v: f64, out: &mut [f32]| {
        out[k] = v.clamp(-clip, clip) as f32;
        k += 1;
    };
    put(cmd.vx * cfg.lin_vel_scale, out);
    if layout.command_dim == 4 {
        put(cmd.vy * cfg.lin_vel_scale, out);
    }
    put(cmd.yaw_rate * cfg.yaw_cmd_scale, out);
    put(cmd.height * cfg.height_cmd_scale, out);
    let (w, g) = imu_signals(cfg, s);
    for v in w {
        put((v + u(cfg.noise_ang_vel)) * cfg.ang_vel_scale, out);
    }
    for v in g {
        put(v + u(cfg.noise_gravity), out);
    }
    for (q, q0) in s.q.iter().zip(&q0) {
        put((q - q0 + u(cfg.noise_dof_pos)) * cfg.dof_pos_scale, out);
    }
    for qd in &s.qd {
        put((qd + u(cfg.noise_dof_vel)) * cfg.dof_vel_scale, out);
    }
    for &a in last_action {
        put(f64::from(a), out);
    }
    debug_assert_eq!(
        k + if layout.gait_clock { CLOCK_DIM } else { 0 },
        layout.frame_dim
    );
}

/// Writes the gait clock into the last [`CLOCK_DIM`] values of a frame (nothing when the
/// layout has no clock).
#[allow(clippy::cast_possible_truncation)]
pub fn write_clock(layout: &ObsLayout, clock: &[f64; CLOCK_DIM], frame: &mut [f32]) {
    if layout.gait_clock {
        let n = layout.frame_dim;
        for (o, c) in frame[n - CLOCK_DIM..n].iter_mut().zip(clock) {
            *o = *c as f32;
        }
    }
}

/// Writes the critic observation: the noise-free `frame` then base velocity, height, contacts.
#[allow(clippy::cast_possible_truncation)]
pub fn write_critic(
    cfg: &ObsConfig,
    layout: &ObsLayout,
    s: &RobotState,
    frame: &[f32],
    out: &mut [f32],
) {
    out[..layout.frame_dim].copy_from_slice(frame);
    let v = s.base_lin_vel_base();
    let extra = [
        v.x * cfg.lin_vel_scale,
        v.y * cfg.lin_vel_scale,
        v.z * cfg.lin_vel_scale,
        s.pelvis_height(),
        f64::from(u8::from(s.feet[0].in_contact())),
        f64::from(u8::from(s.feet[1].in_contact())),
    ];
    for (o, e) in out[layout.frame_dim..].iter_mut().zip(extra) {
        *o = e.clamp(-cfg.clip, cfg.clip) as f32;
    }
}

/// Shifts a newest-first frame history by one and writes `frame` in front; shape
/// (history × frame_dim).
pub fn push_history(history: &mut [f32], frame: &[f32]) {
    let d = frame.len();
    history.copy_within(0..history.len() - d, d);
    history[..d].copy_from_slice(frame);
}

/// Fills every frame of the history with `frame` (at reset).
pub fn fill_history(history: &mut [f32], frame: &[f32]) {
    for chunk in history.chunks_exact_mut(frame.len()) {
        chunk.copy_from_slice(frame);
    }
}

/// Writes the policy's observation frame for the configured [`ObsKind`]: hexo's frame with the
/// gait clock, or holosoma's locomotion observation. `noise` as in [`write_frame`].
#[allow(clippy::cast_possible_truncation, clippy::too_many_arguments)]
pub fn write_policy_frame<R: Rng + ?Sized>(
    cfg: &G1TaskConfig,
    layout: &ObsLayout,
    s: &RobotState,
    cmd: &Command,
    last_action: &[f32],
    clock: &super::gait::GaitClock,
    noise: Option<&mut R>,
    out: &mut [f32],
) {
    match layout.kind {
        ObsKind::Hexo => {
            write_frame(&cfg.obs, layout, s, cmd, last_action, noise, out);
            write_clock(layout, &clock.observation(&cfg.gait, cmd), out);
        }
        ObsKind::HolosomaLoco => {
            write_holosoma_frame(cfg, s, cmd, last_action, clock, noise, out);
        }
    }
}

/// holosoma's `loco-g1-29dof` observation (see [`ObsKind::HolosomaLoco`]).
#[allow(clippy::cast_possible_truncation)]
fn write_holosoma_frame<R: Rng + ?Sized>(
    cfg: &G1TaskConfig,
    s: &RobotState,
    cmd: &Command,
    last_action: &[f32],
    clock: &super::gait::GaitClock,
    mut noise: Option<&mut R>,
    out: &mut [f32],
) {
    let o = &cfg.obs;
    let mut u = |half: f64| -> f64 {
        match noise.as_deref_mut() {
            Some(r) if half > 0.0 && o.noise => r.random_range(-half..=half),
            _ => 0.0,
        }
    };
    let q0 = cfg.action.q0();
    let (w, g) = imu_signals(o, s);
    let phases = clock.phases(&cfg.gait, cmd).unwrap_or([0.5, 0.5]);
    let mut v: Vec<f64> = Vec::with_capacity(HOLOSOMA_OBS_DIM);
    v.extend(last_action.iter().map(|a| f64::from(*a)));
    v.extend(w.iter().map(|x| (x + u(o.noise_ang_vel)) * 0.25));
    v.push(cmd.yaw_rate);
    v.extend([cmd.vx, cmd.vy]);
    v.extend(phases.map(|p| (std::f64::consts::TAU * p).cos()));
    v.extend(
        s.q.iter()
            .zip(&q0)
            .map(|(q, q0)| q - q0 + u(o.noise_dof_pos)),
    );
    v.extend(s.qd.iter().map(|qd| (qd + u(o.noise_dof_vel)) * 0.05));
    v.extend(g.iter().map(|x| x + u(o.noise_gravity)));
    v.extend(phases.map(|p| (std::f64::consts::TAU * p).sin()));
    debug_assert_eq!(v.len(), HOLOSOMA_OBS_DIM);
    for (d, x) in out.iter_mut().zip(v) {
        *d = x as f32;
    }
}
