//! # G1 arm IK (shoulder and wrist), over `hexo-kin`
//!
//! The two iterative IK problems of the paper's joint-space retargeting, on sub-chains of the G1
//! model that the simulator uses (`hexo_robot::RobotDescription`, the mjlab MJCF), solved with
//! `hexo_kin::SubChain` (Levenberg–Marquardt, joint limits, warm start).
//!
//! Frames: the human segment frames of `hexo_exo::human` (torso: x forward, y left, z up; every
//! segment aligned with the torso in the reference pose, arm hanging, palm facing the thigh).
//! The G1's zero pose is that reference pose with the elbow bent 90° (forearm forward), so the
//! fixed rotations between G1 links and human segments are read off the model, not assumed:
//!
//! ```text
//! shoulder_yaw_link = upper_arm · C_u        C_u = torso_from_shoulder_yaw_link(q = 0)
//! elbow_link        = forearm   · F⁻¹        F   = (C_u · shoulder_yaw_from_elbow(π/2))⁻¹
//! wrist_yaw_link    = hand      · H⁻¹        H   = elbow_from_wrist_yaw(0)⁻¹ · F
//! ```
//!
//! (`F` makes the human forearm coincide with the upper arm when the G1 elbow is at +90°, the
//! straight arm; `H` makes the hand coincide with the forearm at wrist zero. With the URDF's
//! numbers `C_u ≈ I` and `F = H = Ry(−π/2)`: the G1 forearm and hand run along their links' x.)
//!
//! - **Shoulder** ([`ArmSolver::shoulder`]): `torso_from_upper_arm` → shoulder pitch, roll, yaw
//!   reaching `torso_from_shoulder_yaw_link = torso_from_upper_arm · C_u`. The pitch axis is
//!   tilted ≈16° about x and the roll frame undoes it, so the angles are not a torso-aligned
//!   Euler set; the model's chain carries that exactly.
//! - **Elbow**: [`crate::ElbowMap`] (`q = π/2 − flexion` by default), checked against this FK in
//!   the tests.
//! - **Wrist** ([`ArmSolver::wrist`]): `forearm_from_hand` → wrist roll, pitch, yaw reaching
//!   `elbow_from_wrist_yaw = F · forearm_from_hand · H⁻¹`.
//! - **FK** ([`G1ArmIk::segments`]): segment orientations and elbow / wrist positions in
//!   `torso_link` for a 7-joint arm configuration, in the human frames.
//!
//! Each solve is warm-started from the caller's `q` (the previous frame); the stage
//! ([`crate::Retargeter`]) adds a restart from zero when a warm start ends trapped at a limit.

use hexo_exo::IkReport;
use hexo_kin::{Goal, IkOptions, KinData, SubChain, forward_kinematics};
use hexo_robot::{RobotDescription, RobotKinematics, Side};
use nalgebra::{Isometry3, Point3, UnitQuaternion};

use crate::error::RetargetError;

/// The G1 arm IK the retargeting pipeline drives (see the module docs for the frames).
pub trait ArmSolver {
    /// G1 shoulder `[pitch, roll, yaw]` (rad) for the human upper-arm orientation; `q` is the
    /// warm start (previous frame) and the result, always within the joint limits.
    fn shoulder(
        &mut self,
        side: Side,
        torso_from_upper_arm: &UnitQuaternion<f64>,
        q: &mut [f64; 3],
    ) -> IkReport;

    /// G1 wrist `[roll, pitch, yaw]` (rad) for the human `forearm_from_hand`; `q` as above.
    fn wrist(
        &mut self,
        side: Side,
        forearm_from_hand: &UnitQuaternion<f64>,
        q: &mut [f64; 3],
    ) -> IkReport;
}

/// Where a G1 arm's segments are, for position comparisons with a human arm (torso frame).
///
/// The G1's three shoulder axes do not meet in one point (the roll joint sits 1.4 cm off the
/// pitch axis, the elbow 1.6 cm in front of the upper-arm yaw axis), so the shoulder centre is
/// the point `c` and the upper-arm length `L` that fit `elbow(q) ≈ c + L ·
/// upper_arm_direction(q)` best (least squares over a grid of shoulder angles within the
/// limits); `fit_rms` (≈ 2 cm) is what is left: even an exact upper-arm direction puts the
/// G1's elbow up to a few cm from `c + L · d`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ArmGeometry {
    /// Shoulder centre in `torso_link`, m.
    pub shoulder: Point3<f64>,
    /// Shoulder centre → elbow joint, m.
    pub upper_arm: f64,
    /// Elbow joint → wrist centre (wrist yaw joint), m, at the straight arm.
    pub forearm: f64,
    /// RMS residual of the shoulder-centre fit, m.
    pub fit_rms: f64,
}

/// G1 arm segments for one arm configuration, in `torso_link`, human segment frames.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ArmSegments {
    /// Upper arm.
    pub torso_from_upper_arm: UnitQuaternion<f64>,
    /// Non-pronating forearm.
    pub torso_from_forearm: UnitQuaternion<f64>,
    /// Hand.
    pub torso_from_hand: UnitQuaternion<f64>,
    /// Elbow joint centre, m.
    pub elbow: Point3<f64>,
    /// Wrist centre (wrist yaw joint), m.
    pub wrist: Point3<f64>,
}

#[derive(Clone, Copy, Debug)]
struct ArmChains {
    /// `torso_link → shoulder_yaw_link` (root at the identity: FK gives torso-frame poses).
    shoulder: SubChain<3>,
    /// `shoulder_yaw_link → elbow_link`.
    elbow: SubChain<1>,
    /// `elbow_link → wrist_yaw_link`.
    wrist: SubChain<3>,
    cu: UnitQuaternion<f64>,
    f: UnitQuaternion<f64>,
    h: UnitQuaternion<f64>,
}

/// The G1 arm IK over `hexo-kin` sub-chains of the G1 model (both arms).
#[derive(Clone, Debug)]
pub struct G1ArmIk {
    arms: [ArmChains; 2],
    geometry: [ArmGeometry; 2],
    options: IkOptions,
}

impl G1ArmIk {
    /// Loads the G1 model from the default assets folder (`$HEXO_ASSETS` or `.deps/assets`).
    ///
    /// # Errors
    /// [`RetargetError::Robot`] (with the install command) when the model is not downloaded;
    /// [`RetargetError::Kinematics`].
    pub fn new() -> Result<Self, RetargetError> {
        Self::from_description(&RobotDescription::load(&hexo_robot::default_assets_dir())?)
    }

    /// Builds the sub-chains from a loaded robot description.
    ///
    /// # Errors
    /// [`RetargetError::Kinematics`] when a joint or link is missing from the model.
    pub fn from_description(desc: &RobotDescription) -> Result<Self, RetargetError> {
        Self::from_kinematics(&RobotKinematics::new(desc)?)
    }

    /// Builds the sub-chains from the robot's kinematic model.
    ///
    /// # Errors
    /// [`RetargetError::Kinematics`] when a link is missing from the model.
    pub fn from_kinematics(kin: &RobotKinematics) -> Result<Self, RetargetError> {
        let model = &kin.model;
        let mut data = KinData::new(model);
        forward_kinematics(model, &mut data, model.qpos0())?;
        let arm = |side: Side| -> Result<ArmChains, RetargetError> {
            let s = side.name();
            let j = kin.arm_joints(side);
            let body = |n: &str| model.body_id(&format!("{s}_{n}_link"));
            let mut shoulder =
                SubChain::extract(model, &data, [j[0], j[1], j[2]], body("shoulder_yaw")?)?;
            let mut elbow = SubChain::extract(model, &data, [j[3]], body("elbow")?)?;
            let mut wrist =
                SubChain::extract(model, &data, [j[4], j[5], j[6]], body("wrist_yaw")?)?;
            for_each_root(&mut shoulder, &mut elbow, &mut wrist);
            let cu = shoulder.fk(&[0.0; 3]).rotation;
            let f = (cu * elbow.fk(&[std::f64::consts::FRAC_PI_2]).rotation).inverse();
            let h = wrist.fk(&[0.0; 3]).rotation.inverse() * f;
            Ok(ArmChains {
                shoulder,
                elbow,
                wrist,
                cu,
                f,
                h,
            })
        };
        let options = IkOptions {
            orientation_tolerance: 1e-9,
            max_iterations: 100,
            ..IkOptions::default()
        };
        let mut ik = Self {
            arms: [arm(Side::Left)?, arm(Side::Right)?],
            geometry: [ArmGeometry {
                shoulder: Point3::origin(),
                upper_arm: 0.0,
                forearm: 0.0,
                fit_rms: 0.0,
            }; 2],
            options,
        };
        ik.geometry = [
            fit_geometry(&ik, Side::Left),
            fit_geometry(&ik, Side::Right),
        ];
        Ok(ik)
    }

    /// The arm's geometry (shoulder centre, segment lengths) in `torso_link`.
    #[must_use]
    pub fn geometry(&self, side: Side) -> &ArmGeometry {
        &self.geometry[usize::from(side == Side::Right)]
    }

    /// `torso_from_wrist_yaw_link` for a human hand orientation `torso_from_hand` (the fixed
    /// rotation between the G1 hand link and the human hand frame; see the module docs).
    #[must_use]
    pub fn wrist_link_from_hand(
        &self,
        side: Side,
        torso_from_hand: &UnitQuaternion<f64>,
    ) -> UnitQuaternion<f64> {
        torso_from_hand * self.arm(side).h.inverse()
    }

    fn arm(&self, side: Side) -> &ArmChains {
        &self.arms[usize::from(side == Side::Right)]
    }

    /// G1 FK of one arm (`q` = shoulder pitch, roll, yaw, elbow, wrist roll, pitch, yaw).
    #[must_use]
    pub fn segments(&self, side: Side, q: &[f64; 7]) -> ArmSegments {
        let a = self.arm(side);
        let torso_from_yaw = a.shoulder.fk(&[q[0], q[1], q[2]]);
        let torso_from_elbow = torso_from_yaw * a.elbow.fk(&[q[3]]);
        let torso_from_wrist = torso_from_elbow * a.wrist.fk(&[q[4], q[5], q[6]]);
        ArmSegments {
            torso_from_upper_arm: torso_from_yaw.rotation * a.cu.inverse(),
            torso_from_forearm: torso_from_elbow.rotation * a.f,
            torso_from_hand: torso_from_wrist.rotation * a.h,
            elbow: Point3::from(torso_from_elbow.translation.vector),
            wrist: Point3::from(torso_from_wrist.translation.vector),
        }
    }
}

/// Fits [`ArmGeometry`] on a 9 × 9 × 9 grid of shoulder angles (90 % of each range).
fn fit_geometry(ik: &G1ArmIk, side: Side) -> ArmGeometry {
    use hexo_robot::BODY_JOINTS;
    use hexo_robot::joints::arm_indices;
    use nalgebra::{Matrix4, Vector3, Vector4};
    let idx = arm_indices(side);
    let range = |k: usize, i: usize| {
        let j = &BODY_JOINTS[idx[k]];
        let mid = 0.5 * (j.lower + j.upper);
        #[allow(clippy::cast_precision_loss)]
        let s = i as f64 / 8.0 - 0.5;
        mid + 0.9 * s * (j.upper - j.lower)
    };
    let straight = std::f64::consts::FRAC_PI_2;
    let mut samples = Vec::with_capacity(729);
    for a in 0..9 {
        for b in 0..9 {
            for c in 0..9 {
                let q = [
                    range(0, a),
                    range(1, b),
                    range(2, c),
                    straight,
                    0.0,
                    0.0,
                    0.0,
                ];
                let s = ik.segments(side, &q);
                samples.push((s.elbow.coords, s.torso_from_upper_arm * -Vector3::z()));
            }
        }
    }
    // Normal equations of [I | d] · (c, L) = e.
    let mut ata = Matrix4::zeros();
    let mut atb = Vector4::zeros();
    for (e, d) in &samples {
        let mut row = nalgebra::Matrix3x4::zeros();
        row.fixed_view_mut::<3, 3>(0, 0).fill_with_identity();
        row.set_column(3, d);
        ata += row.transpose() * row;
        atb += row.transpose() * e;
    }
    let x = ata
        .cholesky()
        .map_or_else(Vector4::zeros, |ch| ch.solve(&atb));
    let c = Vector3::new(x[0], x[1], x[2]);
    #[allow(clippy::cast_precision_loss)]
    let rms = (samples
        .iter()
        .map(|(e, d)| (e - c - d * x[3]).norm_squared())
        .sum::<f64>()
        / samples.len() as f64)
        .sqrt();
    let s = ik.segments(side, &[0.0, 0.0, 0.0, straight, 0.0, 0.0, 0.0]);
    ArmGeometry {
        shoulder: Point3::from(c),
        upper_arm: x[3],
        forearm: (s.wrist - s.elbow).norm(),
        fit_rms: rms,
    }
}

/// Puts every chain's root at the identity, so their FK gives root-relative poses.
fn for_each_root(a: &mut SubChain<3>, b: &mut SubChain<1>, c: &mut SubChain<3>) {
    a.set_world_from_root(Isometry3::identity());
    b.set_world_from_root(Isometry3::identity());
    c.set_world_from_root(Isometry3::identity());
}

/// One LM solve from `start`.
fn solve_from(
    chain: &SubChain<3>,
    goal: &Goal,
    start: [f64; 3],
    opts: &IkOptions,
) -> Option<([f64; 3], IkReport)> {
    let (sol, r) = chain.solve(goal, start, opts).ok()?;
    let at_limit = r
        .at_limit
        .iter()
        .enumerate()
        .fold(0u64, |m, (i, a)| if *a { m | (1 << i) } else { m });
    let report = IkReport {
        iterations: r.iterations,
        rotation_error: r.orientation_error,
        point_error: 0.0,
        converged: r.converged,
        at_limit,
    };
    Some((sol, report))
}

/// Largest joint change, rad, for which the closed-form solution nearest the warm start is
/// taken as it is. At 100 Hz an arm moves far less per frame; a bigger change means the pose is
/// near the shoulder's or wrist's gimbal lock, where the closed form jumps between equivalent
/// angle sets and the damped solver, which stays near the warm start, is used instead.
const CLOSED_FORM_MAX_STEP: f64 = 0.3;

/// The closed-form solution ([`SubChain::orientation_solutions`]) nearest `q` (angles taken
/// modulo 2π toward `q`) and its orientation error, if it is within the joint limits and at
/// most [`CLOSED_FORM_MAX_STEP`] from `q` in every joint.
fn closed_form_near(
    chain: &SubChain<3>,
    target: &UnitQuaternion<f64>,
    q: &[f64; 3],
) -> Option<([f64; 3], f64)> {
    use std::f64::consts::TAU;
    let (lo, hi) = chain.limits();
    let sols = chain.orientation_solutions(target);
    let mut best: Option<([f64; 3], f64, f64)> = None;
    for (s, &error) in sols.as_slice().iter().zip(sols.errors()) {
        let near: [f64; 3] = std::array::from_fn(|i| s[i] + TAU * ((q[i] - s[i]) / TAU).round());
        if (0..3).any(|i| near[i] < lo[i] || near[i] > hi[i]) {
            continue;
        }
        let step = (0..3).map(|i| (near[i] - q[i]).abs()).fold(0.0, f64::max);
        if step <= CLOSED_FORM_MAX_STEP && best.is_none_or(|(_, _, b)| step < b) {
            best = Some((near, error, step));
        }
    }
    best.map(|(s, error, _)| (s, error))
}

/// The closed form when its solution near the warm start is within the limits (no iterations);
/// else a warm-started damped solve, and when that does not converge (a branch ended at a joint
/// limit) the analytic seeds and the zero pose are tried and the best result kept. Iterations
/// add up.
fn solve(
    chain: &SubChain<3>,
    target: UnitQuaternion<f64>,
    seeds: &[[f64; 3]],
    q: &mut [f64; 3],
    opts: &IkOptions,
) -> IkReport {
    if q.iter().all(|v| v.is_finite())
        && let Some((sol, rotation_error)) = closed_form_near(chain, &target, q)
    {
        *q = sol;
        return IkReport {
            iterations: 0,
            rotation_error,
            point_error: 0.0,
            converged: true,
            at_limit: 0,
        };
    }
    let goal = Goal::orientation(target);
    let Some((mut best, mut report)) = solve_from(chain, &goal, *q, opts) else {
        // Only a non-finite target or warm start gets here: keep `q`, report it as unreached.
        return IkReport {
            rotation_error: f64::INFINITY,
            ..IkReport::default()
        };
    };
    let mut iterations = report.iterations;
    if !report.converged {
        for seed in seeds.iter().chain(std::iter::once(&[0.0; 3])) {
            if let Some((sol, r)) = solve_from(chain, &goal, chain.clamp(*seed), opts) {
                iterations += r.iterations;
                if r.rotation_error < report.rotation_error {
                    (best, report) = (sol, r);
                }
                if report.converged {
                    break;
                }
            }
        }
    }
    report.iterations = iterations;
    *q = best;
    report
}

/// The two Euler-angle branches of `r = Ry(a) Rx(b) Rz(c)`.
fn yxz(r: &UnitQuaternion<f64>) -> [[f64; 3]; 2] {
    let m = r.to_rotation_matrix();
    let m = m.matrix();
    let b = (-m[(1, 2)]).clamp(-1.0, 1.0).asin();
    let a = m[(0, 2)].atan2(m[(2, 2)]);
    let c = m[(1, 0)].atan2(m[(1, 1)]);
    [[a, b, c], branch(a, b, c)]
}

/// The two Euler-angle branches of `r = Rx(a) Ry(b) Rz(c)`.
fn xyz(r: &UnitQuaternion<f64>) -> [[f64; 3]; 2] {
    let m = r.to_rotation_matrix();
    let m = m.matrix();
    let b = m[(0, 2)].clamp(-1.0, 1.0).asin();
    let a = (-m[(1, 2)]).atan2(m[(2, 2)]);
    let c = (-m[(0, 1)]).atan2(m[(0, 0)]);
    [[a, b, c], branch(a, b, c)]
}

/// The other branch of a proper Euler triple: `(a + π, π − b, c + π)`, wrapped.
fn branch(a: f64, b: f64, c: f64) -> [f64; 3] {
    use std::f64::consts::PI;
    let w = |x: f64| (x + PI).rem_euclid(2.0 * PI) - PI;
    [w(a + PI), w(PI - b), w(c + PI)]
}

/// Nominal shoulder tilt of the pitch axis about x (g1-robot.md §2), left arm; used only to seed
/// the solver (the model's chain is what is solved).
const SEED_TILT: f64 = 0.27931;

impl ArmSolver for G1ArmIk {
    fn shoulder(
        &mut self,
        side: Side,
        torso_from_upper_arm: &UnitQuaternion<f64>,
        q: &mut [f64; 3],
    ) -> IkReport {
        let a = self.arm(side);
        let target = torso_from_upper_arm * a.cu;
        // Seeds: target ≈ Rx(t) Ry(pitch) Rx(roll − t) Rz(yaw) ⇒ Rx(−t) · target is a Y–X–Z set.
        let t = if side == Side::Left {
            SEED_TILT
        } else {
            -SEED_TILT
        };
        let untilted = UnitQuaternion::from_axis_angle(&nalgebra::Vector3::x_axis(), -t) * target;
        let seeds = yxz(&untilted).map(|[p, r, y]| [p, r + t, y]);
        solve(&a.shoulder, target, &seeds, q, &self.options)
    }

    fn wrist(
        &mut self,
        side: Side,
        forearm_from_hand: &UnitQuaternion<f64>,
        q: &mut [f64; 3],
    ) -> IkReport {
        let a = self.arm(side);
        let target = a.f * forearm_from_hand * a.h.inverse();
        let seeds = xyz(&(a.wrist.fk(&[0.0; 3]).rotation.inverse() * target));
        solve(&a.wrist, target, &seeds, q, &self.options)
    }
}

/// The G1 arm IK against its expected behaviour, on the downloaded G1 model (skipped with a
/// message where `scripts/setup.sh` has not been run).
#[cfg(test)]
mod tests {
    use super::*;
    use crate::ElbowMap;
    use hexo_exo::human::HandPose;
    use hexo_exo::human::synthetic::{AngleRanges, random_angles, random_motion};
    use hexo_robot::{BODY_JOINTS, joints::arm_indices};
    use nalgebra::Vector3;
    use rand::{Rng, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    fn ik() -> Option<G1ArmIk> {
        match G1ArmIk::new() {
            Ok(k) => Some(k),
            Err(RetargetError::Robot(e)) => {
                eprintln!("SKIP: G1 model not available ({e})");
                None
            }
            Err(e) => panic!("G1 model present but unusable: {e}"),
        }
    }

    fn random_arm_q(rng: &mut ChaCha8Rng, side: Side) -> [f64; 7] {
        arm_indices(side).map(|i| {
            let j = &BODY_JOINTS[i];
            rng.random_range(j.lower * 0.9..j.upper * 0.9)
        })
    }

    #[test]
    fn the_closed_form_and_the_damped_solver_agree_on_g1_shoulders_and_wrists() {
        let Some(k) = ik() else { return };
        let mut rng = ChaCha8Rng::seed_from_u64(23);
        let opts = IkOptions {
            orientation_tolerance: 1e-9,
            max_iterations: 100,
            ..IkOptions::default()
        };
        let (mut closed, mut total) = (0, 0);
        for side in Side::BOTH {
            let a = k.arm(side);
            for (chain, first) in [(&a.shoulder, 0), (&a.wrist, 4)] {
                for _ in 0..300 {
                    let q = random_arm_q(&mut rng, side);
                    let q3 = [q[first], q[first + 1], q[first + 2]];
                    let target = chain.fk(&q3).rotation;
                    // A warm start one frame of fast motion away.
                    let warm: [f64; 3] =
                        std::array::from_fn(|i| q3[i] + rng.random_range(-0.05..0.05));
                    let warm = chain.clamp(warm);
                    total += 1;
                    let Some((cf, error)) = closed_form_near(chain, &target, &warm) else {
                        continue;
                    };
                    closed += 1;
                    assert!(error < 1e-9);
                    assert!((chain.fk(&cf).rotation.angle_to(&target) - error).abs() < 1e-12);
                    let (lm, _) =
                        solve_from(chain, &Goal::orientation(target), warm, &opts).expect("lm");
                    let d = (0..3).map(|i| (cf[i] - lm[i]).abs()).fold(0.0, f64::max);
                    assert!(
                        d < 1e-6,
                        "closed form {cf:?} vs damped {lm:?} from {warm:?}"
                    );
                }
            }
        }
        // Away from gimbal lock nearly every frame is solved in closed form.
        assert!(
            closed * 10 >= total * 9,
            "{closed} of {total} in closed form"
        );
    }

    #[test]
    fn a_missing_model_is_a_clear_error() {
        let e: RetargetError = RobotDescription::load(std::path::Path::new("/nonexistent/assets"))
            .expect_err("no model there")
            .into();
        assert!(e.to_string().contains("scripts/setup.sh"), "{e}");
    }

    #[test]
    fn zero_pose_is_the_reference_pose() {
        let Some(k) = ik() else { return };
        for side in Side::BOTH {
            let s = k.segments(
                side,
                &[0.0, 0.0, 0.0, std::f64::consts::FRAC_PI_2, 0.0, 0.0, 0.0],
            );
            // Elbow straight (q = π/2): every segment aligned with the torso, arm hanging.
            assert!(s.torso_from_upper_arm.angle() < 1e-3 && s.torso_from_forearm.angle() < 1e-3);
            assert!(s.torso_from_hand.angle() < 1e-3);
            assert!(s.wrist.z < s.elbow.z);
        }
    }

    #[test]
    fn shoulder_ik_round_trips_reachable_orientations() {
        let Some(mut k) = ik() else { return };
        let mut rng = ChaCha8Rng::seed_from_u64(1);
        for side in Side::BOTH {
            for _ in 0..500 {
                let q = random_arm_q(&mut rng, side);
                let target = k.segments(side, &q).torso_from_upper_arm;
                let mut sol = [0.0; 3];
                let r = k.shoulder(side, &target, &mut sol);
                let got = k
                    .segments(side, &[sol[0], sol[1], sol[2], q[3], q[4], q[5], q[6]])
                    .torso_from_upper_arm;
                assert!(
                    got.angle_to(&target) < 1e-6 && r.rotation_error < 1e-6,
                    "{r:?}"
                );
                for (v, i) in sol.iter().zip(&arm_indices(side)[..3]) {
                    assert!(*v >= BODY_JOINTS[*i].lower && *v <= BODY_JOINTS[*i].upper);
                }
            }
        }
    }

    #[test]
    fn the_tilted_pitch_axis_is_handled() {
        let Some(mut k) = ik() else { return };
        // Pitch alone turns the upper arm about the tilted axis Rx(0.279)·y, not about torso y.
        let s = k.segments(Side::Left, &[0.5, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0]);
        let axis = UnitQuaternion::from_axis_angle(&Vector3::x_axis(), 0.27931) * Vector3::y();
        let want = UnitQuaternion::from_axis_angle(&nalgebra::Unit::new_normalize(axis), 0.5);
        assert!(s.torso_from_upper_arm.angle_to(&want) < 1e-3);
        // A pure human flexion about torso −y needs roll and yaw as well — and is reached.
        let flex = UnitQuaternion::from_axis_angle(&-Vector3::y_axis(), 0.8);
        let mut q = [0.0; 3];
        let r = k.shoulder(Side::Left, &flex, &mut q);
        assert!(r.rotation_error < 1e-6);
        assert!(q[1].abs() > 0.01 && q[2].abs() > 0.01, "{q:?}");
    }

    #[test]
    fn warm_started_shoulder_ik_is_continuous() {
        let Some(mut k) = ik() else { return };
        let motion = random_motion(3, 20.0, 100.0, &AngleRanges::default()).expect("motion");
        for side in Side::BOTH {
            let mut q = [0.0; 3];
            let mut prev: Option<[f64; 3]> = None;
            for f in &motion.frames {
                k.shoulder(side, &f.arm(side).torso_from_upper_arm, &mut q);
                if let Some(p) = prev {
                    // The input moves < 0.1 rad per frame; a branch jump would be ≫ that.
                    let jump = q
                        .iter()
                        .zip(&p)
                        .map(|(a, b)| (a - b).abs())
                        .fold(0.0, f64::max);
                    assert!(jump < 0.3, "jump {jump} at {}", f.stamp);
                }
                prev = Some(q);
            }
        }
    }

    #[test]
    fn wrist_ik_round_trips_and_matches_the_human_frames() {
        let Some(mut k) = ik() else { return };
        let mut rng = ChaCha8Rng::seed_from_u64(2);
        for side in Side::BOTH {
            for _ in 0..500 {
                let q = random_arm_q(&mut rng, side);
                let s = k.segments(side, &q);
                let target = s.torso_from_forearm.inverse() * s.torso_from_hand;
                let mut sol = [0.0; 3];
                let r = k.wrist(side, &target, &mut sol);
                assert!(r.rotation_error < 1e-6, "{r:?}");
                let s2 = k.segments(side, &[q[0], q[1], q[2], q[3], sol[0], sol[1], sol[2]]);
                assert!(s2.torso_from_hand.angle_to(&s.torso_from_hand) < 1e-6);
            }
            // Human pronation with the elbow at 90°, thumb up → palm down: the G1 wrist roll.
            let a = hexo_exo::human::synthetic::ArmAngles {
                elbow: std::f64::consts::FRAC_PI_2,
                pronation: 0.7,
                ..Default::default()
            };
            let pose = a.pose(side, HandPose::default());
            let mut sol = [0.0; 3];
            k.wrist(side, &pose.forearm_from_hand, &mut sol);
            // (Pitch and yaw pick up the model's 1e-4 rad residual shoulder tilt.)
            assert!(
                (sol[0].abs() - 0.7).abs() < 1e-3 && sol[1].abs() < 1e-3 && sol[2].abs() < 1e-3,
                "{sol:?}"
            );
        }
    }

    #[test]
    fn arm_geometry_is_the_g1_arm() {
        let Some(k) = ik() else { return };
        for side in Side::BOTH {
            let g = k.geometry(side);
            eprintln!("{side:?}: {g:?}");
            // g1-robot.md §2: shoulder pitch at (0.0039, ±0.1, 0.24) in torso_link, the roll
            // joint 3.8 cm further out; upper arm ≈ 0.19 m, elbow → wrist yaw ≈ 0.18 m; the
            // arms mirror each other.
            let s = if side == Side::Left { 1.0 } else { -1.0 };
            assert!((g.shoulder.y * s - 0.14).abs() < 0.02, "{g:?}");
            assert!((0.15..0.25).contains(&g.upper_arm) && (0.15..0.22).contains(&g.forearm));
            // The axes miss one point by the pitch → roll offset (1.4 cm across the pitch
            // axis) and the elbow's 1.6 cm offset in front of the upper-arm (yaw) axis.
            assert!(g.fit_rms < 0.025, "{g:?}");
            // Any shoulder pose: the elbow is where the fit says, to those offsets.
            let mut rng = ChaCha8Rng::seed_from_u64(9);
            let mut worst = 0.0_f64;
            for _ in 0..500 {
                let q = random_arm_q(&mut rng, side);
                let seg = k.segments(side, &q);
                let want = g.shoulder + seg.torso_from_upper_arm * -Vector3::z() * g.upper_arm;
                worst = worst.max((seg.elbow - want).norm());
            }
            eprintln!("{side:?}: elbow off the fitted shoulder model by at most {worst:.4} m");
            assert!(worst < 0.045, "{worst}");
        }
        let (l, r) = (k.geometry(Side::Left), k.geometry(Side::Right));
        assert!(
            (l.shoulder.y + r.shoulder.y).abs() < 1e-3 && (l.upper_arm - r.upper_arm).abs() < 1e-4
        );
    }

    #[test]
    fn elbow_map_reproduces_the_human_forearm_direction() {
        let Some(k) = ik() else { return };
        let map = ElbowMap::default();
        let mut rng = ChaCha8Rng::seed_from_u64(3);
        for side in Side::BOTH {
            for _ in 0..100 {
                let a = random_angles(&mut rng, &AngleRanges::default());
                let pose = a.pose(side, HandPose::default());
                let mut shoulder = [0.0; 3];
                let mut kk = k.clone();
                kk.shoulder(side, &pose.torso_from_upper_arm, &mut shoulder);
                let q = [
                    shoulder[0],
                    shoulder[1],
                    shoulder[2],
                    map.apply(a.elbow),
                    0.0,
                    0.0,
                    0.0,
                ];
                let s = k.segments(side, &q);
                let (got, want) = (
                    s.torso_from_forearm * -Vector3::z(),
                    pose.torso_from_forearm() * -Vector3::z(),
                );
                // The model's shoulder tilt and counter-tilt differ by ~1e-4 rad, so its elbow
                // axis is 6e-5 rad off the human's: far below anything that matters.
                assert!(got.angle(&want) < 1e-3, "{}", got.angle(&want));
            }
        }
    }
}
