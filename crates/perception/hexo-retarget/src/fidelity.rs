//! How closely the written G1 arm follows the source motion itself: the segment directions of
//! the mocap's own joint positions against the G1's by forward kinematics of the written joints
//! (the "vs the source" figures of `hexo retarget`, the demo and the tests).
//!
//! Per frame and arm:
//!
//! - **source**: upper arm shoulder → elbow and forearm elbow → wrist from the motion's
//!   skeleton ([`hexo_exo::Skeleton`]: the file's joints; a stick figure for programmatic
//!   motions), in the motion's torso frame (`world_from_torso`, which rides on the chest
//!   segment, the common ancestor of the two shoulders);
//! - **G1**: the upper arm along the shoulder-yaw axis (pointing to the elbow) and the forearm
//!   along the wrist-roll axis (pointing to the wrist), by `hexo-kin` FK of the whole G1 model
//!   (MuJoCo's semantics) at the written body joints, in `torso_link`.
//!
//! The two torso frames need not agree (the human one is the skeleton's rest convention), so one
//! constant rotation between them is fitted on the upper arms of both sides over the whole
//! motion (least squares, Wahba/Kabsch) and removed; the errors are the angles left. The elbow
//! angle (between upper arm and forearm) needs no frame and is compared as it is.
//!
//! Where the G1 does not follow (its joint limits, the velocity limit, a residual of its IK),
//! [`unreachable`] lists each such arm and frame with the limited joints and the error left.

use hexo_exo::Skeleton;
use hexo_kin::{JointId, KinData, forward_kinematics};
use hexo_robot::{NUM_BODY_JOINTS, RobotKinematics, Side};
use nalgebra::{Isometry3, Matrix3, Rotation3, UnitQuaternion, Vector3};

use crate::compare::ErrorStats;
use crate::error::RetargetError;
use crate::targets::FrameDiagnostics;

/// Unit directions of one arm's segments in a torso frame.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ArmDirections {
    /// Shoulder → elbow.
    pub upper_arm: Vector3<f64>,
    /// Elbow → wrist.
    pub forearm: Vector3<f64>,
}

impl ArmDirections {
    /// The source's arm `side` in frame `i` of `skeleton`, in the torso frame of
    /// `world_from_torso`.
    #[must_use]
    pub fn of_skeleton(
        skeleton: &Skeleton,
        i: usize,
        world_from_torso: &Isometry3<f64>,
        side: Side,
    ) -> Self {
        let inv = world_from_torso.rotation.inverse();
        let [s, e, w] = skeleton.arm_points(i, side);
        let unit = |v: Vector3<f64>| v.try_normalize(1e-12).unwrap_or_else(Vector3::zeros);
        Self {
            upper_arm: unit(inv * (e - s)),
            forearm: unit(inv * (w - e)),
        }
    }

    /// The elbow angle (between upper arm and forearm), rad.
    #[must_use]
    pub fn elbow(&self) -> f64 {
        self.upper_arm.angle(&self.forearm)
    }
}

/// The G1's arm axes by FK of the whole model.
#[derive(Clone, Debug)]
pub struct G1ArmAxes {
    kin: RobotKinematics,
    data: KinData,
    /// Per arm: shoulder yaw, wrist roll.
    joints: [[JointId; 2]; 2],
    /// Per arm and axis: +1 or −1 so the axis points down the arm.
    signs: [[f64; 2]; 2],
}

impl G1ArmAxes {
    /// Reads the axes off `kin` (their signs from the model's zero pose).
    ///
    /// # Errors
    /// [`RetargetError::Kinematics`] from the FK.
    pub fn new(kin: RobotKinematics) -> Result<Self, RetargetError> {
        let mut data = KinData::new(&kin.model);
        let q = kin.q_from_joints(
            &Isometry3::identity(),
            &[0.0; NUM_BODY_JOINTS],
            &[0.0; hexo_robot::NUM_HAND_JOINTS],
        );
        forward_kinematics(&kin.model, &mut data, &q)?;
        let mut joints = [[JointId(0); 2]; 2];
        let mut signs = [[1.0; 2]; 2];
        for (k, side) in Side::BOTH.into_iter().enumerate() {
            let j = kin.arm_joints(side);
            joints[k] = [j[2], j[4]];
            // Upper arm: shoulder pitch → elbow; forearm: elbow → wrist yaw.
            let pairs = [(j[2], j[0], j[3]), (j[4], j[3], j[6])];
            for (m, (axis, from, to)) in pairs.into_iter().enumerate() {
                let along = data.joint_anchor(to) - data.joint_anchor(from);
                signs[k][m] = if data.joint_axis(axis).dot(&along) < 0.0 {
                    -1.0
                } else {
                    1.0
                };
            }
        }
        Ok(Self {
            kin,
            data,
            joints,
            signs,
        })
    }

    /// Both arms' directions (left, right) in `torso_link` for the body joints `body`.
    ///
    /// # Errors
    /// [`RetargetError::Kinematics`] for non-finite joints.
    pub fn directions(
        &mut self,
        body: &[f64; NUM_BODY_JOINTS],
    ) -> Result<[ArmDirections; 2], RetargetError> {
        let q = self.kin.q_from_joints(
            &Isometry3::identity(),
            body,
            &[0.0; hexo_robot::NUM_HAND_JOINTS],
        );
        forward_kinematics(&self.kin.model, &mut self.data, &q)?;
        let torso = self.data.world_from_body(self.kin.torso).rotation.inverse();
        Ok(std::array::from_fn(|k| {
            let axis = |m: usize| {
                (torso * self.data.joint_axis(self.joints[k][m]) * self.signs[k][m]).normalize()
            };
            ArmDirections {
                upper_arm: axis(0),
                forearm: axis(1),
            }
        }))
    }
}

/// The errors of a whole motion (see the module docs).
#[derive(Clone, Debug, PartialEq)]
pub struct SourceErrors {
    /// The fitted constant rotation, source torso frame from `torso_link`.
    pub source_from_g1: UnitQuaternion<f64>,
    /// Upper-arm direction error per frame, `[left, right]`, degrees.
    pub upper_arm_deg: Vec<[f64; 2]>,
    /// Forearm direction error per frame, `[left, right]`, degrees.
    pub forearm_deg: Vec<[f64; 2]>,
    /// Elbow angle error per frame, `[left, right]`, degrees (frame-free).
    pub elbow_deg: Vec<[f64; 2]>,
}

impl SourceErrors {
    fn stats(v: &[[f64; 2]], side: Side) -> ErrorStats {
        let k = usize::from(side == Side::Right);
        ErrorStats {
            samples: v.iter().map(|e| e[k]).collect(),
        }
    }

    /// Upper-arm errors of one arm, degrees.
    #[must_use]
    pub fn upper_arm(&self, side: Side) -> ErrorStats {
        Self::stats(&self.upper_arm_deg, side)
    }

    /// Forearm errors of one arm, degrees.
    #[must_use]
    pub fn forearm(&self, side: Side) -> ErrorStats {
        Self::stats(&self.forearm_deg, side)
    }

    /// Elbow-angle errors of one arm, degrees.
    #[must_use]
    pub fn elbow(&self, side: Side) -> ErrorStats {
        Self::stats(&self.elbow_deg, side)
    }

    /// One line per arm: median / p90 / max of the upper arm, forearm and elbow angle.
    #[must_use]
    pub fn summary(&self) -> String {
        let f = |s: ErrorStats| {
            format!(
                "{:.2}°/{:.2}°/{:.2}°",
                s.quantile(0.5),
                s.quantile(0.9),
                s.max()
            )
        };
        Side::BOTH
            .map(|side| {
                format!(
                    "{}: upper arm {}, forearm {}, elbow angle {} (median/p90/max)",
                    side.name(),
                    f(self.upper_arm(side)),
                    f(self.forearm(side)),
                    f(self.elbow(side))
                )
            })
            .join("; ")
    }
}

/// The comparison over a motion (feed it frame by frame, then [`SourceComparison::finish`]).
#[derive(Clone, Debug)]
pub struct SourceComparison {
    axes: G1ArmAxes,
    source: Vec<[ArmDirections; 2]>,
    g1: Vec<[ArmDirections; 2]>,
}

impl SourceComparison {
    /// A comparison on the G1 model `kin`.
    ///
    /// # Errors
    /// As [`G1ArmAxes::new`].
    pub fn new(kin: RobotKinematics) -> Result<Self, RetargetError> {
        Ok(Self {
            axes: G1ArmAxes::new(kin)?,
            source: Vec::new(),
            g1: Vec::new(),
        })
    }

    /// Adds one frame: the source's arms (left, right) and the written body joints.
    ///
    /// # Errors
    /// As [`G1ArmAxes::directions`].
    pub fn push(
        &mut self,
        source: [ArmDirections; 2],
        body: &[f64; NUM_BODY_JOINTS],
    ) -> Result<[ArmDirections; 2], RetargetError> {
        let g = self.axes.directions(body)?;
        self.source.push(source);
        self.g1.push(g);
        Ok(g)
    }

    /// Adds frame `i` of a motion with skeleton `skeleton` and torso `world_from_torso`.
    ///
    /// # Errors
    /// As [`G1ArmAxes::directions`].
    pub fn push_skeleton_frame(
        &mut self,
        skeleton: &Skeleton,
        i: usize,
        world_from_torso: &Isometry3<f64>,
        body: &[f64; NUM_BODY_JOINTS],
    ) -> Result<[ArmDirections; 2], RetargetError> {
        let source =
            Side::BOTH.map(|side| ArmDirections::of_skeleton(skeleton, i, world_from_torso, side));
        self.push(source, body)
    }

    /// Frames so far.
    #[must_use]
    pub fn len(&self) -> usize {
        self.source.len()
    }

    /// Whether no frame was added.
    #[must_use]
    pub fn is_empty(&self) -> bool {
        self.source.is_empty()
    }

    /// Fits the torso rotation on the upper arms and measures every frame.
    #[must_use]
    pub fn finish(&self) -> SourceErrors {
        let fit = |keep: &dyn Fn(&Vector3<f64>, &Vector3<f64>) -> bool| {
            let mut b = Matrix3::zeros();
            for (s, g) in self.source.iter().zip(&self.g1) {
                for k in 0..2 {
                    if keep(&s[k].upper_arm, &g[k].upper_arm) {
                        b += s[k].upper_arm * g[k].upper_arm.transpose();
                    }
                }
            }
            fit_rotation(&b)
        };
        // Fit on every frame, then refit twice without the frames the G1 could not follow
        // (upper arm off by more than 2° and three times the median): they are reported, not
        // allowed to tilt the fit.
        let mut r = fit(&|_, _| true);
        for _ in 0..2 {
            let mut e: Vec<f64> = self
                .source
                .iter()
                .zip(&self.g1)
                .flat_map(|(s, g)| (0..2).map(move |k| s[k].upper_arm.angle(&(r * g[k].upper_arm))))
                .collect();
            e.sort_by(f64::total_cmp);
            let limit = (3.0 * e.get(e.len() / 2).copied().unwrap_or(0.0)).max(2f64.to_radians());
            r = fit(&|s, g| s.angle(&(r * g)) <= limit);
        }
        let deg = |a: &Vector3<f64>, b: &Vector3<f64>| a.angle(b).to_degrees();
        let mut out = SourceErrors {
            source_from_g1: r,
            upper_arm_deg: Vec::with_capacity(self.len()),
            forearm_deg: Vec::with_capacity(self.len()),
            elbow_deg: Vec::with_capacity(self.len()),
        };
        for (s, g) in self.source.iter().zip(&self.g1) {
            out.upper_arm_deg.push(std::array::from_fn(|k| {
                deg(&s[k].upper_arm, &(r * g[k].upper_arm))
            }));
            out.forearm_deg.push(std::array::from_fn(|k| {
                deg(&s[k].forearm, &(r * g[k].forearm))
            }));
            out.elbow_deg.push(std::array::from_fn(|k| {
                (s[k].elbow() - g[k].elbow()).abs().to_degrees()
            }));
        }
        out
    }
}

/// One arm in one frame where the written G1 arm is off the source (see [`unreachable`]).
#[derive(Clone, Debug, PartialEq)]
pub struct Unreachable {
    /// Frame index.
    pub index: usize,
    /// Time of the frame, s.
    pub t: f64,
    /// The arm.
    pub side: Side,
    /// Its joints held at a position limit (robot description names).
    pub limited: Vec<&'static str>,
    /// Its joints slowed by the velocity limit.
    pub rate_limited: Vec<&'static str>,
    /// Error left: upper-arm direction, degrees.
    pub upper_arm_deg: f64,
    /// Error left: forearm direction, degrees.
    pub forearm_deg: f64,
    /// Error left: elbow angle, degrees.
    pub elbow_deg: f64,
    /// Error left: hand orientation, degrees, where the caller measured it (else 0).
    pub hand_deg: f64,
    /// Shoulder IK residual, degrees.
    pub shoulder_residual_deg: f64,
    /// Wrist IK residual (hand orientation), degrees.
    pub wrist_residual_deg: f64,
    /// Requested elbow beyond its limit, degrees.
    pub elbow_residual_deg: f64,
}

impl Unreachable {
    /// Column names of [`Unreachable::csv_row`].
    pub const CSV_HEADER: &'static str = "frame,t,side,upper_arm_deg,forearm_deg,elbow_angle_deg,hand_deg,shoulder_residual_deg,wrist_residual_deg,elbow_residual_deg,limited,rate_limited";

    /// One CSV row (joint lists separated by `|`).
    #[must_use]
    pub fn csv_row(&self) -> String {
        format!(
            "{},{:.4},{},{:.3},{:.3},{:.3},{:.3},{:.3},{:.3},{:.3},{},{}",
            self.index,
            self.t,
            self.side.name(),
            self.upper_arm_deg,
            self.forearm_deg,
            self.elbow_deg,
            self.hand_deg,
            self.shoulder_residual_deg,
            self.wrist_residual_deg,
            self.elbow_residual_deg,
            self.limited.join("|"),
            self.rate_limited.join("|")
        )
    }
}

/// Every arm and frame whose written G1 arm is off the source by more than `tolerance_deg`
/// (upper arm, forearm or elbow angle against the source's joints; or a shoulder, wrist or elbow
/// residual against the retargeter's own targets), with the arm's joints at a position limit or
/// slowed by the velocity limit: what the G1 could not reach, frame by frame. `diagnostics`
/// are the retargeter's, one per frame of `errors`; `hand_deg` the hand orientation errors per
/// frame `[left, right]`, degrees, where the caller measures them (may be empty).
#[must_use]
pub fn unreachable(
    diagnostics: &[FrameDiagnostics],
    errors: &SourceErrors,
    hand_deg: &[[f64; 2]],
    tolerance_deg: f64,
) -> Vec<Unreachable> {
    use hexo_robot::joints::arm_indices;
    let names = hexo_robot::joints::active_joint_names();
    let mut out = Vec::new();
    for (i, d) in diagnostics
        .iter()
        .enumerate()
        .take(errors.upper_arm_deg.len())
    {
        for (k, side) in Side::BOTH.into_iter().enumerate() {
            let u = Unreachable {
                index: i,
                t: d.stamp.as_secs_f64(),
                side,
                limited: arm_indices(side)
                    .into_iter()
                    .filter(|j| d.at_limit.contains(*j))
                    .map(|j| names[j])
                    .collect(),
                rate_limited: arm_indices(side)
                    .into_iter()
                    .filter(|j| d.rate_limited.contains(*j))
                    .map(|j| names[j])
                    .collect(),
                upper_arm_deg: errors.upper_arm_deg[i][k],
                forearm_deg: errors.forearm_deg[i][k],
                elbow_deg: errors.elbow_deg[i][k],
                hand_deg: hand_deg.get(i).map_or(0.0, |h| h[k]),
                shoulder_residual_deg: d.shoulder_residual[k].to_degrees(),
                wrist_residual_deg: d.wrist_residual[k].to_degrees(),
                elbow_residual_deg: d.elbow_residual[k].to_degrees(),
            };
            let worst = [
                u.upper_arm_deg,
                u.forearm_deg,
                u.elbow_deg,
                u.hand_deg,
                u.shoulder_residual_deg,
                u.wrist_residual_deg,
                u.elbow_residual_deg,
            ]
            .into_iter()
            .fold(0.0, f64::max);
            if worst > tolerance_deg {
                out.push(u);
            }
        }
    }
    out
}

/// A one-line summary of [`unreachable`]'s list: how many frames per arm, the joints most often
/// at a limit and velocity-limited, and the worst error left.
#[must_use]
pub fn unreachable_summary(list: &[Unreachable], frames: usize) -> String {
    if list.is_empty() {
        return format!("none of {frames} frames");
    }
    let count = |side: Side| list.iter().filter(|u| u.side == side).count();
    let tally = |joints: &dyn Fn(&Unreachable) -> &[&'static str]| {
        let mut c: Vec<(&str, usize)> = Vec::new();
        for u in list {
            for j in joints(u) {
                match c.iter_mut().find(|(n, _)| n == j) {
                    Some((_, k)) => *k += 1,
                    None => c.push((j, 1)),
                }
            }
        }
        c.sort_by(|a, b| b.1.cmp(&a.1).then(a.0.cmp(b.0)));
        if c.is_empty() {
            "none".to_owned()
        } else {
            c.iter()
                .take(4)
                .map(|(n, k)| format!("{n} ×{k}"))
                .collect::<Vec<_>>()
                .join(", ")
        }
    };
    let worst = list
        .iter()
        .map(|u| u.upper_arm_deg.max(u.forearm_deg))
        .fold(0.0, f64::max);
    let worst_hand = list.iter().map(|u| u.hand_deg).fold(0.0, f64::max);
    format!(
        "{} left / {} right of {frames} frames; at a joint limit: {}; velocity-limited: {}; worst error left {worst:.1}° (arm), {worst_hand:.1}° (hand)",
        count(Side::Left),
        count(Side::Right),
        tally(&|u| &u.limited),
        tally(&|u| &u.rate_limited),
    )
}

/// The rotation `R` maximising `tr(Rᵀ B)` for `B = Σ s gᵀ` (so `s ≈ R g`): `U diag(1, 1, d)
/// Vᵀ` from the SVD `B = U Σ Vᵀ`, `d = det(U Vᵀ)`; the identity for a degenerate `B`.
fn fit_rotation(b: &Matrix3<f64>) -> UnitQuaternion<f64> {
    if b.norm().is_nan() || b.norm() <= 1e-12 {
        return UnitQuaternion::identity();
    }
    let svd = b.svd(true, true);
    let (Some(u), Some(v_t)) = (svd.u, svd.v_t) else {
        return UnitQuaternion::identity();
    };
    let d = (u * v_t).determinant().signum();
    let m = u * Matrix3::from_diagonal(&Vector3::new(1.0, 1.0, d)) * v_t;
    if m.iter().all(|x| x.is_finite()) {
        UnitQuaternion::from_rotation_matrix(&Rotation3::from_matrix_unchecked(m))
    } else {
        UnitQuaternion::identity()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_fit_recovers_a_known_rotation() {
        let r = UnitQuaternion::from_euler_angles(0.1, -0.3, 0.7);
        let mut b = Matrix3::zeros();
        for k in 0..20 {
            let x = f64::from(k);
            let g = Vector3::new(x.sin(), (1.7 * x).cos(), 0.3 * x - 2.0).normalize();
            b += (r * g) * g.transpose();
        }
        assert!(fit_rotation(&b).angle_to(&r) < 1e-9);
        assert_eq!(fit_rotation(&Matrix3::zeros()).angle(), 0.0);
    }
}
