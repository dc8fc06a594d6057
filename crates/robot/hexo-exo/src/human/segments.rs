//! Arm segment frames from a skeleton's joint positions: the one rule every motion import
//! ([`super::bvh`], [`super::deepmimic`], and any other) uses to fill [`ArmPose`].
//!
//! Per frame and arm, in the torso frame:
//!
//! - **Upper arm**: its axis is exactly shoulder → elbow (`−z` of the frame). Its twist about
//!   that axis comes from the arm plane where the elbow is bent: the frame's `x` is the
//!   forearm's component across the upper arm, so the elbow's hinge axis (the plane's normal) is
//!   the frame's `−y`, as in [`crate::kin::upper_arm_from_forearm`]. Where the arm is nearly
//!   straight the plane is undefined, and the twist falls back smoothly to the source's own
//!   rotation of the upper-arm bone ([`ArmSample::upper_arm_bone`]), re-aligned once per motion
//!   by the constant twist that best matches the arm plane over the bent frames (so any rest
//!   pose and bone-axis convention gives the same result). Blend: weight 0 below
//!   [`STRAIGHT_DEG`] of flexion, 1 above [`BENT_DEG`], smoothstep between.
//! - **Elbow flexion**: the angle between upper arm and forearm, so the forearm is exactly
//!   elbow → wrist wherever the weight is 1. A hyperextended elbow (bent "backwards" relative to
//!   the bone's hinge) is a negative flexion, not a half turn of the upper arm: the sign (which
//!   way the hinge points) is chosen while the arm is straight, where the choice costs nothing,
//!   and kept while it is bent, and the twist is unwrapped frame to frame, so the frames have no
//!   flips.
//! - **Hand**: the source's hand rotation ([`ArmSample::hand`]) relative to that forearm; rigid
//!   with the forearm where the source has no wrist.
//!
//! The calibration of the fallback twist looks at the whole motion, so the result of one frame
//! depends on the others (imports are offline).

use nalgebra::{Point3, UnitQuaternion, Vector3};

use super::shortest_arc;
use crate::kin::upper_arm_from_forearm;

/// Below this elbow flexion (degrees) the upper arm's twist is the source bone's (re-aligned).
pub const STRAIGHT_DEG: f64 = 4.0;
/// Above this elbow flexion (degrees) the upper arm's twist is the arm plane's.
pub const BENT_DEG: f64 = 12.0;

/// What an import knows about one arm in one frame, torso frame (any unit: only directions
/// are used).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ArmSample {
    /// Glenohumeral centre.
    pub shoulder: Point3<f64>,
    /// Elbow centre.
    pub elbow: Point3<f64>,
    /// Wrist centre.
    pub wrist: Point3<f64>,
    /// The source's own rotation of the upper-arm bone (torso frame) with any fixed rest
    /// alignment whose `−z` runs along the bone: only its twist about the bone is used, where
    /// the arm is nearly straight.
    pub upper_arm_bone: UnitQuaternion<f64>,
    /// The hand's orientation (torso frame), where the source has a wrist.
    pub hand: Option<UnitQuaternion<f64>>,
}

/// One arm's segment frames in one frame (the parts of [`ArmPose`] an import derives from the
/// joints).
///
/// [`ArmPose`]: super::ArmPose
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ArmFrames {
    /// Upper-arm orientation (torso frame).
    pub torso_from_upper_arm: UnitQuaternion<f64>,
    /// Elbow flexion, rad (negative = hyperextension).
    pub elbow_flexion: f64,
    /// The hand relative to the non-pronating forearm.
    pub forearm_from_hand: UnitQuaternion<f64>,
    /// Weight of the arm plane in the twist (1 = bent: the forearm is exact).
    pub plane_weight: f64,
}

/// Per-frame geometry of one sample.
struct Geometry {
    /// The bone frame turned (shortest arc) so its `−z` is exactly shoulder → elbow.
    bone: UnitQuaternion<f64>,
    /// Angle between upper arm and forearm, rad, in [0, π].
    theta: f64,
    /// Twist from the bone frame's `x` to the arm plane's (positive flexion) `x`, rad.
    phi: f64,
    /// Blend weight of the plane.
    weight: f64,
}

fn wrap(a: f64) -> f64 {
    use std::f64::consts::{PI, TAU};
    let w = (a + PI).rem_euclid(TAU) - PI;
    if w <= -PI { w + TAU } else { w }
}

/// Smoothstep weight of the arm plane at flexion `theta` (rad).
#[must_use]
pub fn plane_weight(theta: f64) -> f64 {
    let s = ((theta.to_degrees() - STRAIGHT_DEG) / (BENT_DEG - STRAIGHT_DEG)).clamp(0.0, 1.0);
    s * s * (3.0 - 2.0 * s)
}

fn geometry(s: &ArmSample) -> Geometry {
    let down = -Vector3::z();
    let u = (s.elbow - s.shoulder)
        .try_normalize(1e-12)
        .unwrap_or_else(|| s.upper_arm_bone * down);
    let f = (s.wrist - s.elbow).try_normalize(1e-12).unwrap_or(u);
    let bone = shortest_arc(&(s.upper_arm_bone * down), &u) * s.upper_arm_bone;
    let across = f - u * f.dot(&u);
    let theta = across.norm().atan2(f.dot(&u));
    let (phi, weight) = match across.try_normalize(1e-9) {
        Some(x_p) => {
            let (x, z) = (bone * Vector3::x(), bone * Vector3::z());
            (
                x.cross(&x_p).dot(&z).atan2(x.dot(&x_p)),
                plane_weight(theta),
            )
        }
        None => (0.0, 0.0),
    };
    Geometry {
        bone,
        theta,
        phi,
        weight,
    }
}

/// The segment frames of one arm over a whole motion (see the module docs); one output per
/// sample, in order.
#[must_use]
pub fn arm_frames(samples: &[ArmSample]) -> Vec<ArmFrames> {
    use std::f64::consts::{FRAC_PI_2, PI};
    let geo: Vec<Geometry> = samples.iter().map(geometry).collect();
    // The bone's constant twist offset: the circular mean of the plane's twist over the bent
    // frames, weighted by how well each defines the plane.
    let (mut s, mut c) = (0.0, 0.0);
    for g in &geo {
        let w = g.weight * g.theta.sin().powi(2);
        s += w * g.phi.sin();
        c += w * g.phi.cos();
    }
    let phi0 = if s.hypot(c) > 1e-12 { s.atan2(c) } else { 0.0 };
    let mut out = Vec::with_capacity(samples.len());
    let (mut sign, mut prev) = (1.0, 0.0_f64);
    for (g, sample) in geo.iter().zip(samples) {
        let residual = |sign: f64| wrap(g.phi - phi0 + if sign < 0.0 { PI } else { 0.0 });
        let r = if g.weight <= 0.0 {
            // Straight: pick the hinge direction nearest the bone's, for free.
            sign = if residual(1.0).abs() <= FRAC_PI_2 {
                1.0
            } else {
                -1.0
            };
            residual(sign)
        } else {
            prev + wrap(residual(sign) - prev)
        };
        prev = r;
        let twist = phi0 + g.weight * r;
        let upper = g.bone * UnitQuaternion::from_axis_angle(&Vector3::z_axis(), twist);
        let elbow_flexion = sign * g.theta;
        let forearm = upper * upper_arm_from_forearm(elbow_flexion);
        out.push(ArmFrames {
            torso_from_upper_arm: upper,
            elbow_flexion,
            forearm_from_hand: sample
                .hand
                .map_or_else(UnitQuaternion::identity, |h| forearm.inverse() * h),
            plane_weight: g.weight,
        });
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{Rng, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    fn rot(axis: Vector3<f64>, a: f64) -> UnitQuaternion<f64> {
        UnitQuaternion::from_axis_angle(&nalgebra::Unit::new_normalize(axis), a)
    }

    /// An arm whose true upper-arm frame is `upper` and flexion `flex`, seen through a bone
    /// rotation with an arbitrary rest alignment `align` (−z → bone) and a twist error.
    fn sample(
        upper: UnitQuaternion<f64>,
        flex: f64,
        bone_twist: f64,
        hand: UnitQuaternion<f64>,
    ) -> ArmSample {
        let down = -Vector3::z();
        let shoulder = Point3::new(0.0, 0.2, 0.3);
        let elbow = shoulder + upper * down * 0.3;
        let forearm = upper * upper_arm_from_forearm(flex);
        let wrist = elbow + forearm * down * 0.25;
        ArmSample {
            shoulder,
            elbow,
            wrist,
            upper_arm_bone: upper * rot(Vector3::z(), bone_twist),
            hand: Some(forearm * hand),
        }
    }

    #[test]
    fn bent_arms_are_exact_whatever_the_bone_twist() {
        let mut rng = ChaCha8Rng::seed_from_u64(5);
        let samples: Vec<ArmSample> = (0..200)
            .map(|_| {
                let upper = rot(
                    Vector3::new(
                        rng.random_range(-1.0..1.0),
                        rng.random_range(-1.0..1.0),
                        rng.random_range(-1.0..1.0),
                    ),
                    rng.random_range(0.0..2.5),
                );
                let flex = rng.random_range(0.3..2.4);
                let hand = rot(Vector3::new(0.2, -0.5, 1.0), rng.random_range(-1.0..1.0));
                sample(upper, flex, rng.random_range(-3.0..3.0), hand)
            })
            .collect();
        for (s, f) in samples.iter().zip(arm_frames(&samples)) {
            let down = -Vector3::z();
            let u = (s.elbow - s.shoulder).normalize();
            let fa = (s.wrist - s.elbow).normalize();
            assert!((f.torso_from_upper_arm * down - u).norm() < 1e-9);
            let forearm = f.torso_from_upper_arm * upper_arm_from_forearm(f.elbow_flexion);
            assert!((forearm * down - fa).norm() < 1e-9);
            assert!(f.elbow_flexion > 0.0 && (f.plane_weight - 1.0).abs() < 1e-12);
            // The hand is the source's hand.
            let hand = forearm * f.forearm_from_hand;
            assert!(hand.angle_to(&s.hand.expect("hand")) < 1e-9);
        }
    }

    #[test]
    fn a_constant_bone_twist_is_calibrated_away_and_straight_arms_stay_continuous() {
        // The arm swings and straightens every cycle; the bone's rest alignment is 70° off.
        let offset = 70f64.to_radians();
        let samples: Vec<ArmSample> = (0..600)
            .map(|k| {
                let t = f64::from(k) / 100.0;
                let upper = rot(Vector3::y(), -0.6 * (1.3 * t).sin())
                    * rot(Vector3::x(), 0.3 + 0.2 * (0.7 * t).sin())
                    * rot(Vector3::z(), 0.4 * (0.9 * t).cos());
                let flex = (0.8 * (1.1 * t).sin()).max(0.0);
                sample(upper, flex, offset, UnitQuaternion::identity())
            })
            .collect();
        let frames = arm_frames(&samples);
        let mut prev: Option<UnitQuaternion<f64>> = None;
        for (k, (f, s)) in frames.iter().zip(&samples).enumerate() {
            // The true frame is recovered everywhere (bent: from the plane; straight: the bone
            // re-aligned by the calibrated offset, which is the true one here).
            let truth = s.upper_arm_bone * rot(Vector3::z(), -offset);
            assert!(
                f.torso_from_upper_arm.angle_to(&truth) < 1e-6,
                "frame {k}: {}",
                f.torso_from_upper_arm.angle_to(&truth)
            );
            if let Some(p) = prev {
                assert!(p.angle_to(&f.torso_from_upper_arm) < 0.05, "frame {k}");
            }
            prev = Some(f.torso_from_upper_arm);
        }
    }

    #[test]
    fn hyperextension_is_a_negative_flexion_not_a_flip() {
        use std::f64::consts::PI;
        let upper = rot(Vector3::x(), 0.4);
        // Bent forwards and straight again (the usual case), then 20° backwards and back.
        let flex = |k: usize| {
            #[allow(clippy::cast_precision_loss)]
            let s = (PI * (k % 200) as f64 / 199.0).sin();
            if k < 200 { 1.2 * s } else { -0.35 * s }
        };
        let samples: Vec<ArmSample> = (0..400)
            .map(|k| sample(upper, flex(k), 0.0, UnitQuaternion::identity()))
            .collect();
        let frames = arm_frames(&samples);
        for (k, (f, s)) in frames.iter().zip(&samples).enumerate() {
            assert!(f.torso_from_upper_arm.angle_to(&upper) < 1e-6, "frame {k}");
            let forearm = f.torso_from_upper_arm * upper_arm_from_forearm(f.elbow_flexion);
            let fa = (s.wrist - s.elbow).normalize();
            assert!((forearm * -Vector3::z() - fa).norm() < 1e-6, "frame {k}");
            assert!((f.elbow_flexion - flex(k)).abs() < 1e-9, "frame {k}");
        }
    }

    #[test]
    fn degenerate_samples_do_not_panic_or_produce_nan() {
        let p = Point3::origin();
        let s = ArmSample {
            shoulder: p,
            elbow: p,
            wrist: p,
            upper_arm_bone: UnitQuaternion::identity(),
            hand: None,
        };
        let f = arm_frames(&[s, s]);
        assert!(f.iter().all(|f| f.elbow_flexion == 0.0
            && f.torso_from_upper_arm.coords.iter().all(|v| v.is_finite())));
        assert!(arm_frames(&[]).is_empty());
    }
}
