//! The retargeting stage: decoded exoskeleton state ([`hexo_exo::ExoState`]) → G1 joint targets.
//!
//! Per frame and arm, as the paper's "Upper-Body Alignment": the upper-arm orientation (exo FK,
//! done by the decoder) → G1 shoulder pitch, roll, yaw ([`ArmSolver::shoulder`], warm-started);
//! the elbow flexion → G1 elbow directly ([`ElbowMap`]); the wrist rotation (two-IMU formula,
//! done by the decoder) → G1 wrist roll, pitch, yaw ([`ArmSolver::wrist`]); the glove → the six
//! Inspire joints ([`crate::hand`]); the waist from the wearer's trunk where a source gives it
//! ([`WaistConfig`]). Then smoothing, joint limits and the velocity limit over all 41 joints
//! ([`crate::filter`]). Legs are the default standing pose.
//!
//! Held or flagged exoskeleton input (see `hexo_exo::decode`) arrives as its last good value, so
//! the output stays continuous; the flags are passed on in [`FrameDiagnostics`]. A frame that does
//! not advance in time (the decoder keeps the stamp when time goes backwards) gets `dt = 0`: the
//! velocity limit then holds every joint where it is.

use std::path::Path;

use hexo_exo::{ExoModel, ExoState, IkReport};
use hexo_robot::joints::WAIST_INDICES as WAIST;
use hexo_robot::joints::{arm_indices, default_pose};
use hexo_robot::{HAND_JOINTS, NUM_ACTIVE_JOINTS, NUM_BODY_JOINTS, Side};
use nalgebra::UnitQuaternion;

use crate::error::RetargetError;
use crate::filter::{JointFilter, LimitConfig, Smoothing};
use crate::g1_arm::ArmSolver;
use crate::hand::{HandMap, HandMapConfig};
use crate::targets::{FrameDiagnostics, RobotTargets};

/// The default configuration file (`config/default_retarget.toml`, embedded).
pub const DEFAULT_RETARGET_TOML: &str = include_str!("../config/default_retarget.toml");

/// Human elbow flexion → G1 elbow angle: `q = offset + sign · flexion`.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ElbowMap {
    /// G1 elbow angle at a straight human arm, degrees (default: 90: the G1's zero elbow has the
    /// forearm forward, so a straight arm is +90° about its y axis [derived: g1-robot.md §2]).
    #[serde(default = "d_elbow_offset")]
    pub offset_deg: f64,
    /// Direction (default: −1: flexing bends the G1 elbow towards negative angles).
    #[serde(default = "d_elbow_sign")]
    pub sign: f64,
}

fn d_elbow_offset() -> f64 {
    90.0
}
fn d_elbow_sign() -> f64 {
    -1.0
}

impl Default for ElbowMap {
    fn default() -> Self {
        Self {
            offset_deg: d_elbow_offset(),
            sign: d_elbow_sign(),
        }
    }
}

impl ElbowMap {
    /// The G1 elbow angle (rad; unclamped) for a human elbow flexion (rad).
    #[must_use]
    pub fn apply(&self, flexion: f64) -> f64 {
        self.offset_deg.to_radians() + self.sign * flexion
    }
}

/// Where the waist targets come from.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum WaistMode {
    /// The wearer's trunk relative to the pelvis where the input carries it
    /// ([`Retargeter::step_with_trunk`]); the standing pose where it does not.
    #[default]
    Trunk,
    /// Always the standing pose (waist at zero).
    Hold,
}

/// The waist mapping. The exoskeleton has no trunk sensor; a motion source that has a pelvis
/// (BVH with a spine, DeepMimic; on hardware, a pelvis IMU) gives `pelvis_from_torso`, which
/// is decomposed in the G1 waist's own chain order, `pelvis_from_torso = Rz(yaw) · Rx(roll) ·
/// Ry(pitch)` (waist yaw about the pelvis z, roll about x, pitch about y), and sent 1:1; the
/// joint limits (±2.62 rad yaw, ±0.52 rad roll and pitch) and the velocity limit then apply.
#[derive(Clone, Copy, Debug, Default, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct WaistConfig {
    /// `"trunk"` or `"hold"` (default: `"trunk"`: the trunk where the input has it, else the
    /// standing pose).
    #[serde(default)]
    pub mode: WaistMode,
}

/// The G1 waist `[yaw, roll, pitch]` (rad, SDK order of joints 12–14, unclamped) whose chain
/// `Rz(yaw) · Rx(roll) · Ry(pitch)` gives `pelvis_from_torso`; for |roll| < π/2 the
/// decomposition is unique.
#[must_use]
pub fn waist_angles(pelvis_from_torso: &UnitQuaternion<f64>) -> [f64; 3] {
    let m = pelvis_from_torso.to_rotation_matrix();
    let m = m.matrix();
    let roll = m[(2, 1)].clamp(-1.0, 1.0).asin();
    let pitch = (-m[(2, 0)]).atan2(m[(2, 2)]);
    let yaw = (-m[(0, 1)]).atan2(m[(1, 1)]);
    [yaw, roll, pitch]
}

/// The retargeting configuration file.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RetargetConfig {
    /// Elbow mapping (default: see [`ElbowMap`]).
    #[serde(default)]
    pub elbow: ElbowMap,
    /// Glove → Inspire mapping, both hands (default: see [`crate::hand`]).
    #[serde(default)]
    pub hand: HandMapConfig,
    /// Joint and velocity limits (default: see [`LimitConfig`]).
    #[serde(default)]
    pub limits: LimitConfig,
    /// Smoothing of the targets (default: none).
    #[serde(default)]
    pub smoothing: Smoothing,
    /// Waist targets (default: see [`WaistConfig`]).
    #[serde(default)]
    pub waist: WaistConfig,
    /// When a warm-started shoulder or wrist solve leaves more than this orientation error, rad,
    /// it is retried from the zero pose and the better solution kept: warm starting keeps the
    /// solution on one branch, but a branch can end at a joint limit while the human moves on
    /// (seen in DeepMimic's punch clip: the right arm stuck at the pitch and roll limits with a
    /// 1.1 rad error after the arm came down). The velocity limit spreads the switch over frames
    /// (default: 0.01).
    #[serde(default = "d_restart")]
    pub ik_restart_threshold: f64,
}

fn d_restart() -> f64 {
    0.01
}

impl Default for RetargetConfig {
    fn default() -> Self {
        Self {
            elbow: ElbowMap::default(),
            hand: HandMapConfig::default(),
            limits: LimitConfig::default(),
            smoothing: Smoothing::default(),
            waist: WaistConfig::default(),
            ik_restart_threshold: d_restart(),
        }
    }
}

impl RetargetConfig {
    /// From TOML text (`origin` names it in errors).
    ///
    /// # Errors
    /// [`RetargetError::Toml`].
    pub fn from_toml_str(text: &str, origin: &str) -> Result<Self, RetargetError> {
        toml::from_str(text).map_err(|e| RetargetError::Toml {
            origin: origin.into(),
            source: Box::new(e),
        })
    }

    /// Reads a file.
    ///
    /// # Errors
    /// [`RetargetError::Io`], [`RetargetError::Toml`].
    pub fn load(path: &Path) -> Result<Self, RetargetError> {
        let text = std::fs::read_to_string(path).map_err(|source| RetargetError::Io {
            path: path.into(),
            source,
        })?;
        Self::from_toml_str(&text, &path.display().to_string())
    }

    /// The resolved configuration as TOML (to save beside outputs).
    ///
    /// # Errors
    /// [`RetargetError::Config`] if serialisation fails.
    pub fn to_toml(&self) -> Result<String, RetargetError> {
        toml::to_string(self).map_err(|e| RetargetError::Config {
            origin: "serialise".into(),
            what: e.to_string(),
        })
    }
}

/// The retargeting stage over a G1 arm solver `S` ([`crate::G1ArmIk`] on the G1 model).
#[derive(Debug)]
pub struct Retargeter<S: ArmSolver> {
    config: RetargetConfig,
    solver: S,
    hands: [HandMap; 2],
    filter: JointFilter,
    shoulder: [[f64; 3]; 2],
    wrist: [[f64; 3]; 2],
    last_stamp: Option<hexo_core::Time>,
}

impl<S: ArmSolver> Retargeter<S> {
    /// A stage for the exoskeleton `exo` (its glove channels name the hand mapping's inputs).
    ///
    /// # Errors
    /// [`RetargetError::Config`] (unknown glove channel, bad elbow sign, non-finite limit).
    pub fn new(config: RetargetConfig, exo: &ExoModel, solver: S) -> Result<Self, RetargetError> {
        let origin = "retarget config";
        let bad = |what: String| RetargetError::Config {
            origin: origin.into(),
            what,
        };
        if config.elbow.sign != 1.0 && config.elbow.sign != -1.0 {
            return Err(bad(format!(
                "elbow.sign {} must be +1 or -1",
                config.elbow.sign
            )));
        }
        let l = &config.limits;
        if !(l.velocity_fraction > 0.0
            && l.hand_velocity > 0.0
            && l.margin >= 0.0
            && l.margin < 0.1)
        {
            return Err(bad(format!(
                "limits {l:?}: velocities must be positive, the margin in [0, 0.1) rad"
            )));
        }
        let hands = [
            HandMap::new(&config.hand, exo.arm(Side::Left), origin)?,
            HandMap::new(&config.hand, exo.arm(Side::Right), origin)?,
        ];
        let filter = JointFilter::new(config.smoothing, &config.limits);
        Ok(Self {
            config,
            solver,
            hands,
            filter,
            shoulder: [[0.0; 3]; 2],
            wrist: [[0.0; 3]; 2],
            last_stamp: None,
        })
    }

    /// The configuration.
    #[must_use]
    pub fn config(&self) -> &RetargetConfig {
        &self.config
    }

    /// The arm solver.
    #[must_use]
    pub fn solver(&self) -> &S {
        &self.solver
    }

    /// Retargets one decoded frame (waist at the standing pose).
    pub fn step(&mut self, state: &ExoState) -> (RobotTargets, FrameDiagnostics) {
        self.step_with_trunk(state, None)
    }

    /// Retargets one decoded frame, with the wearer's trunk relative to the pelvis for the
    /// waist where a source has it (see [`WaistConfig`]).
    pub fn step_with_trunk(
        &mut self,
        state: &ExoState,
        pelvis_from_torso: Option<&UnitQuaternion<f64>>,
    ) -> (RobotTargets, FrameDiagnostics) {
        let dt = match self.last_stamp {
            Some(t) if state.stamp > t => (state.stamp - t).as_secs_f64(),
            Some(_) => 0.0,
            None => 0.0,
        };
        if self.last_stamp.is_none_or(|t| state.stamp > t) {
            self.last_stamp = Some(state.stamp);
        }
        let mut diag = FrameDiagnostics {
            stamp: state.stamp,
            ..Default::default()
        };
        let mut q = [0.0; NUM_ACTIVE_JOINTS];
        q[..NUM_BODY_JOINTS].copy_from_slice(&default_pose());
        if let (WaistMode::Trunk, Some(trunk)) = (self.config.waist.mode, pelvis_from_torso) {
            let w = waist_angles(trunk);
            if w.iter().all(|v| v.is_finite()) {
                q[WAIST[0]..=WAIST[2]].copy_from_slice(&w);
            }
        }
        for (k, side) in Side::BOTH.into_iter().enumerate() {
            let arm = state.arm(side);
            let idx = arm_indices(side);
            diag.exo_flags[k] = arm.flags;
            let threshold = self.config.ik_restart_threshold;
            let r = solve_with_restart(threshold, &mut self.shoulder[k], |q| {
                self.solver.shoulder(side, &arm.torso_from_upper_arm, q)
            });
            diag.shoulder_residual[k] = r.rotation_error;
            diag.iterations[k][0] = r.iterations;
            for (j, i) in idx[..3].iter().enumerate() {
                q[*i] = self.shoulder[k][j];
                if r.at_limit & (1 << j) != 0 {
                    diag.at_limit.insert(*i);
                }
            }
            q[idx[3]] = self.config.elbow.apply(arm.elbow_flexion);
            let r = solve_with_restart(threshold, &mut self.wrist[k], |q| {
                self.solver.wrist(side, &arm.forearm_from_hand, q)
            });
            diag.wrist_residual[k] = r.rotation_error;
            diag.iterations[k][1] = r.iterations;
            for (j, i) in idx[4..].iter().enumerate() {
                q[*i] = self.wrist[k][j];
                if r.at_limit & (1 << j) != 0 {
                    diag.at_limit.insert(*i);
                }
            }
            let hand = self.hands[k].map(&arm.glove);
            q[NUM_BODY_JOINTS + 6 * k..NUM_BODY_JOINTS + 6 * (k + 1)].copy_from_slice(&hand.angles);
        }
        let requested_elbows = Side::BOTH.map(|side| q[arm_indices(side)[3]]);
        let report = self.filter.apply(&mut q, dt);
        for (k, side) in Side::BOTH.into_iter().enumerate() {
            let i = arm_indices(side)[3];
            let r = requested_elbows[k];
            if r.is_finite() {
                diag.elbow_residual[k] =
                    (r - r.clamp(self.filter.lower(i), self.filter.upper(i))).abs();
            }
        }
        diag.at_limit.0 |= report.at_limit.0;
        diag.rate_limited = report.rate_limited;
        let mut targets = RobotTargets {
            stamp: state.stamp,
            body: [0.0; NUM_BODY_JOINTS],
            hand: [0.0; 12],
            hand_command: [0.0; 12],
        };
        targets.body.copy_from_slice(&q[..NUM_BODY_JOINTS]);
        targets.hand.copy_from_slice(&q[NUM_BODY_JOINTS..]);
        for (c, (a, j)) in targets
            .hand_command
            .iter_mut()
            .zip(targets.hand.iter().zip(&HAND_JOINTS))
        {
            *c = j.normalise(*a);
        }
        (targets, diag)
    }
}

/// Warm-started solve; if its residual exceeds `threshold`, a second solve from zero, keeping
/// the better one.
fn solve_with_restart(
    threshold: f64,
    q: &mut [f64; 3],
    mut solve: impl FnMut(&mut [f64; 3]) -> IkReport,
) -> IkReport {
    let r = solve(q);
    if r.rotation_error <= threshold {
        return r;
    }
    let mut fresh = [0.0; 3];
    let r2 = solve(&mut fresh);
    if r2.rotation_error < r.rotation_error {
        *q = fresh;
        r2
    } else {
        r
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn default_file_is_the_default_config() {
        let c = RetargetConfig::from_toml_str(DEFAULT_RETARGET_TOML, "default").expect("parse");
        assert_eq!(c, RetargetConfig::default());
        let back = RetargetConfig::from_toml_str(&c.to_toml().expect("toml"), "round trip")
            .expect("parse");
        assert_eq!(back, c);
        assert!(RetargetConfig::from_toml_str("[elbow]\nofset_deg = 3", "typo").is_err());
        let s = RetargetConfig::from_toml_str(
            "[smoothing]\nkind = \"low_pass\"\ncutoff_hz = 5.0",
            "lp",
        )
        .expect("lp");
        assert_eq!(s.smoothing, Smoothing::LowPass { cutoff_hz: 5.0 });
    }

    #[test]
    fn a_trapped_warm_start_is_retried_from_zero() {
        // A solver that only converges from near zero (a warm start stuck at a limit does not).
        let solve = |q: &mut [f64; 3]| {
            let from_zero = q.iter().all(|v| v.abs() < 1e-9);
            if from_zero {
                *q = [0.1, 0.2, 0.3];
            }
            IkReport {
                rotation_error: if from_zero { 1e-12 } else { 1.1 },
                ..Default::default()
            }
        };
        let mut q = [-3.0, -2.2, 1.9];
        let r = solve_with_restart(0.01, &mut q, solve);
        assert_eq!(q, [0.1, 0.2, 0.3]);
        assert!(r.rotation_error < 1e-9);
        // A good warm start is kept as it is.
        let mut q = [0.5, 0.5, 0.5];
        let r = solve_with_restart(0.01, &mut q, |_q| IkReport {
            rotation_error: 1e-3,
            ..Default::default()
        });
        assert_eq!(q, [0.5, 0.5, 0.5]);
        assert!((r.rotation_error - 1e-3).abs() < 1e-15);
    }

    #[test]
    fn waist_angles_invert_the_waist_chain() {
        use nalgebra::Vector3;
        let r =
            |axis: nalgebra::Unit<Vector3<f64>>, a: f64| UnitQuaternion::from_axis_angle(&axis, a);
        for k in 0..200 {
            let x = f64::from(k);
            let want = [
                2.5 * (0.37 * x).sin(),
                1.4 * (0.91 * x + 1.0).sin(),
                3.0 * (0.53 * x + 2.0).sin(),
            ];
            let q = r(Vector3::z_axis(), want[0])
                * r(Vector3::x_axis(), want[1])
                * r(Vector3::y_axis(), want[2]);
            let got = waist_angles(&q);
            for (g, w) in got.iter().zip(want) {
                assert!((g - w).abs() < 1e-9, "{got:?} vs {want:?}");
            }
        }
        // The names: a forward lean is waist pitch, a sideways bend roll, a turn yaw.
        let lean = waist_angles(&r(Vector3::y_axis(), 0.3));
        assert!((lean[2] - 0.3).abs() < 1e-12 && lean[0].abs() < 1e-12 && lean[1].abs() < 1e-12);
        assert_eq!(hexo_robot::BODY_JOINTS[WAIST[0]].name, "waist_yaw_joint");
        assert_eq!(hexo_robot::BODY_JOINTS[WAIST[1]].name, "waist_roll_joint");
        assert_eq!(hexo_robot::BODY_JOINTS[WAIST[2]].name, "waist_pitch_joint");
    }

    #[test]
    fn elbow_map_matches_the_g1_zero_pose() {
        // The G1 elbow rotates about y and its forearm runs along +x at q = 0 (g1-robot.md §2:
        // elbow → wrist_roll offset (0.100, 0.0019, −0.010)): forearm direction Ry(q)·x. The human
        // forearm in the upper-arm frame is R(−y, flexion)·(−z). They agree for q = π/2 − flexion.
        let m = ElbowMap::default();
        for k in 0..=20 {
            let flex = f64::from(k) * 0.13;
            let q = m.apply(flex);
            let g1 = nalgebra::UnitQuaternion::from_axis_angle(&nalgebra::Vector3::y_axis(), q)
                * nalgebra::Vector3::x();
            let human = hexo_exo::kin::upper_arm_from_forearm(flex) * -nalgebra::Vector3::z();
            assert!((g1 - human).norm() < 1e-12);
        }
        // Straight arm and the G1 limits: flexion 0 → 90°, 150° flexion → −60° (the G1's lower limit).
        assert!((m.apply(0.0) - std::f64::consts::FRAC_PI_2).abs() < 1e-12);
        assert!((m.apply(150f64.to_radians()) - hexo_robot::BODY_JOINTS[18].lower).abs() < 1e-3);
    }
}
