//! Human arm motion in the terms the exoskeleton measures, from BVH files ([`bvh`]), DeepMimic
//! clips ([`deepmimic`]) or programmatic trajectories ([`synthetic`]).
//!
//! ## Frames and units
//! - **World**: right-handed, Z up, metres (hexo's convention). Mocap files are converted at the
//!   reader: BVH by its configured up axis and unit ([`bvh::BvhMapping`]); DeepMimic is Y-up
//!   metres with the character facing +X and its right side on +Z.
//! - **Torso** (`torso`): the wearer's upper trunk (the segment the exoskeleton's back plate is
//!   strapped to): x forward, y left, z up.
//! - **Segment frames** (`upper_arm`, `forearm`, `hand`): each is aligned with the torso frame in
//!   the *reference pose*: arm hanging straight down, palm facing the thigh, thumb forward. So the
//!   arm points along the segment's −z. `forearm` is the non-pronating forearm (it only follows
//!   elbow flexion about the upper arm's −y); pronation belongs to `forearm_from_hand`, like the
//!   exoskeleton's forearm link and the G1's wrist roll.
//!
//! A mocap skeleton's segment frames come from its joint positions, by one rule for every
//! import ([`segments`]): the upper arm's axis is shoulder → elbow and its twist the arm plane's
//! where the elbow is bent (the source bone's own twist, re-aligned, where it is straight), the
//! forearm is exactly elbow → wrist, and the hand is the source's hand rotation relative to that
//! forearm. So neither the rest pose nor the bone-axis convention of a file changes the arm. The
//! hand's rest orientation is the shortest rotation from the reference hand (−z) onto the rest
//! hand bone: a T-pose hand is read as palm down, an arms-down rest as the reference pose; a
//! rest pose with palms forward would show up as a constant pronation offset.

pub mod bvh;
pub mod deepmimic;
pub mod segments;
pub mod skeleton;
pub mod synthetic;

pub use skeleton::{Skeleton, SkeletonArm, StickFigure};

use hexo_core::Time;
use hexo_robot::Side;
use nalgebra::{Isometry3, Matrix3, Rotation3, UnitQuaternion, Vector3};

use crate::error::MotionError;
use crate::kin::upper_arm_from_forearm;

/// Finger state of one hand, each 0 = open … 1 = closed.
#[derive(Clone, Copy, Debug, Default, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct HandPose {
    /// Flexion of thumb, index, middle, ring, little finger.
    pub flexion: [f64; 5],
    /// Thumb rotation towards the palm.
    pub thumb_opposition: f64,
    /// Finger spread.
    pub spread: f64,
}

impl HandPose {
    /// All fingers at one closure `c` (thumb opposition follows).
    #[must_use]
    pub fn grasp(c: f64) -> Self {
        Self {
            flexion: [c; 5],
            thumb_opposition: c,
            spread: 0.0,
        }
    }
}

/// One arm in the torso frame.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ArmPose {
    /// Upper-arm orientation.
    pub torso_from_upper_arm: UnitQuaternion<f64>,
    /// Glenohumeral centre displacement from its rest position (shoulder girdle motion), torso
    /// frame, m.
    pub gh_offset: Vector3<f64>,
    /// Elbow flexion, rad (0 = straight, negative = hyperextended).
    pub elbow_flexion: f64,
    /// Hand relative to the non-pronating forearm (pronation + wrist).
    pub forearm_from_hand: UnitQuaternion<f64>,
    /// Fingers.
    pub hand: HandPose,
}

impl ArmPose {
    /// Upper arm hanging, elbow at `elbow_flexion`, wrist neutral, hand open.
    #[must_use]
    pub fn hanging(elbow_flexion: f64) -> Self {
        Self {
            torso_from_upper_arm: UnitQuaternion::identity(),
            gh_offset: Vector3::zeros(),
            elbow_flexion,
            forearm_from_hand: UnitQuaternion::identity(),
            hand: HandPose::default(),
        }
    }

    /// Forearm orientation (`upper_arm · R(−y, flexion)`).
    #[must_use]
    pub fn torso_from_forearm(&self) -> UnitQuaternion<f64> {
        self.torso_from_upper_arm * upper_arm_from_forearm(self.elbow_flexion)
    }

    /// Hand orientation.
    #[must_use]
    pub fn torso_from_hand(&self) -> UnitQuaternion<f64> {
        self.torso_from_forearm() * self.forearm_from_hand
    }

    /// The same pose on the other side (mirror through the torso's x–z plane).
    #[must_use]
    pub fn mirrored(&self) -> Self {
        Self {
            torso_from_upper_arm: mirror_rotation(&self.torso_from_upper_arm),
            gh_offset: Vector3::new(self.gh_offset.x, -self.gh_offset.y, self.gh_offset.z),
            elbow_flexion: self.elbow_flexion,
            forearm_from_hand: mirror_rotation(&self.forearm_from_hand),
            hand: self.hand,
        }
    }

    fn is_finite(&self) -> bool {
        let q = |r: &UnitQuaternion<f64>| r.coords.iter().all(|v| v.is_finite());
        q(&self.torso_from_upper_arm)
            && q(&self.forearm_from_hand)
            && self.gh_offset.iter().all(|v| v.is_finite())
            && self.elbow_flexion.is_finite()
            && self
                .hand
                .flexion
                .iter()
                .chain([&self.hand.thumb_opposition, &self.hand.spread])
                .all(|v| v.is_finite())
    }
}

/// `M R M` with `M = diag(1, −1, 1)`: a rotation seen in the mirror through the x–z plane.
#[must_use]
pub fn mirror_rotation(r: &UnitQuaternion<f64>) -> UnitQuaternion<f64> {
    // For a quaternion (w, x, y, z) the mirrored rotation is (w, −x, y, −z).
    UnitQuaternion::new_unchecked(nalgebra::Quaternion::new(r.w, -r.i, r.j, -r.k))
}

/// One instant of human motion.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct HumanFrame {
    /// Time of validity.
    pub stamp: Time,
    /// The torso in the (Z-up, metres) world.
    pub world_from_torso: Isometry3<f64>,
    /// The trunk relative to the pelvis (`None` where the source has no pelvis, or the torso is
    /// the pelvis): the pelvis frame is the torso frame of the rest pose carried by the pelvis
    /// (root) segment, so an upright rest pose gives the identity. Drives the G1 waist.
    pub pelvis_from_torso: Option<UnitQuaternion<f64>>,
    /// The left arm.
    pub left: ArmPose,
    /// The right arm.
    pub right: ArmPose,
}

impl HumanFrame {
    /// One arm.
    #[must_use]
    pub fn arm(&self, side: Side) -> &ArmPose {
        match side {
            Side::Left => &self.left,
            Side::Right => &self.right,
        }
    }

    /// One arm, mutable.
    pub fn arm_mut(&mut self, side: Side) -> &mut ArmPose {
        match side {
            Side::Left => &mut self.left,
            Side::Right => &mut self.right,
        }
    }
}

/// A recorded or generated human motion: frames in increasing time.
#[derive(Clone, Debug, PartialEq)]
pub struct HumanMotion {
    /// Where it came from (file name or generator), for messages.
    pub origin: String,
    /// The frames, strictly increasing stamps; shape (n_frames).
    pub frames: Vec<HumanFrame>,
    /// Whether the source has wrist rotations (DeepMimic does not: the hand is rigid).
    pub has_wrists: bool,
    /// Whether [`ArmPose::hand`] comes from the source (otherwise it is open and the virtual
    /// exoskeleton plays its scripted grasp profile).
    pub has_fingers: bool,
    /// The source's own skeleton (joint positions per frame), where it has one (BVH,
    /// DeepMimic); programmatic motions have none (see [`HumanMotion::skeleton_or_stick_figure`]).
    pub skeleton: Option<Skeleton>,
}

impl HumanMotion {
    /// Builds and validates a motion.
    ///
    /// # Errors
    /// [`MotionError::Frame`]: no frames, a non-finite value, or a stamp not after the previous.
    pub fn new(
        origin: impl Into<String>,
        frames: Vec<HumanFrame>,
        has_wrists: bool,
        has_fingers: bool,
    ) -> Result<Self, MotionError> {
        let m = Self {
            origin: origin.into(),
            frames,
            has_wrists,
            has_fingers,
            skeleton: None,
        };
        m.validate()?;
        Ok(m)
    }

    /// Attaches the source's skeleton (one row of joint positions per frame).
    ///
    /// # Errors
    /// [`MotionError::Skeleton`] when it does not fit the frames ([`Skeleton::check`]).
    pub fn with_skeleton(mut self, skeleton: Skeleton) -> Result<Self, MotionError> {
        skeleton.check(&self.origin, self.frames.len())?;
        self.skeleton = Some(skeleton);
        Ok(self)
    }

    /// The source's skeleton, or a stick figure of `dims` built from the segment orientations.
    #[must_use]
    pub fn skeleton_or_stick_figure(&self, dims: &StickFigure) -> std::borrow::Cow<'_, Skeleton> {
        match &self.skeleton {
            Some(s) => std::borrow::Cow::Borrowed(s),
            None => std::borrow::Cow::Owned(Skeleton::stick_figure(self, dims)),
        }
    }

    /// Whether the frames carry the trunk relative to the pelvis (the waist source).
    #[must_use]
    pub fn has_trunk(&self) -> bool {
        self.frames.iter().all(|f| f.pelvis_from_torso.is_some())
    }

    /// Samples a function of time (s) at `rate_hz` over `[0, duration_s]`.
    ///
    /// # Errors
    /// As [`HumanMotion::new`].
    pub fn from_fn(
        origin: impl Into<String>,
        duration_s: f64,
        rate_hz: f64,
        mut f: impl FnMut(f64) -> HumanFrame,
    ) -> Result<Self, MotionError> {
        #[allow(clippy::cast_possible_truncation, clippy::cast_sign_loss)]
        let n = ((duration_s * rate_hz).floor().max(0.0) as usize) + 1;
        #[allow(clippy::cast_precision_loss)]
        let frames = (0..n).map(|k| f(k as f64 / rate_hz)).collect();
        Self::new(origin, frames, true, true)
    }

    /// Checks stamps and values.
    ///
    /// # Errors
    /// [`MotionError::Frame`].
    pub fn validate(&self) -> Result<(), MotionError> {
        if self.frames.is_empty() {
            return Err(MotionError::Frame {
                index: 0,
                t: 0.0,
                what: format!("{}: no frames", self.origin),
            });
        }
        for (i, f) in self.frames.iter().enumerate() {
            let t = f.stamp.as_secs_f64();
            if i > 0 && f.stamp <= self.frames[i - 1].stamp {
                return Err(MotionError::Frame {
                    index: i,
                    t,
                    what: format!(
                        "time does not increase (previous frame at {} s)",
                        self.frames[i - 1].stamp.as_secs_f64()
                    ),
                });
            }
            let iso = f.world_from_torso.to_homogeneous();
            let trunk = f
                .pelvis_from_torso
                .is_none_or(|r| r.coords.iter().all(|v| v.is_finite()));
            if !(f.left.is_finite()
                && f.right.is_finite()
                && trunk
                && iso.iter().all(|v| v.is_finite()))
            {
                return Err(MotionError::Frame {
                    index: i,
                    t,
                    what: "non-finite value".into(),
                });
            }
        }
        Ok(())
    }

    /// First stamp.
    #[must_use]
    pub fn start(&self) -> Time {
        self.frames.first().map_or(Time::ZERO, |f| f.stamp)
    }

    /// Last stamp.
    #[must_use]
    pub fn end(&self) -> Time {
        self.frames.last().map_or(Time::ZERO, |f| f.stamp)
    }

    /// Mean frame rate, Hz (0 for a single frame).
    #[must_use]
    pub fn rate_hz(&self) -> f64 {
        let span = (self.end() - self.start()).as_secs_f64();
        #[allow(clippy::cast_precision_loss)]
        if span > 0.0 {
            (self.frames.len() - 1) as f64 / span
        } else {
            0.0
        }
    }

    /// The pose at `t`, interpolated (slerp for rotations, linear otherwise) and held at the
    /// ends.
    #[must_use]
    pub fn sample(&self, t: Time) -> HumanFrame {
        let n = self.frames.len();
        if n == 0 {
            return HumanFrame {
                stamp: t,
                world_from_torso: Isometry3::identity(),
                pelvis_from_torso: None,
                left: ArmPose::hanging(0.0),
                right: ArmPose::hanging(0.0),
            };
        }
        let i = self.frames.partition_point(|f| f.stamp <= t);
        let mut out = if i == 0 {
            self.frames[0]
        } else if i >= n {
            self.frames[n - 1]
        } else {
            let (a, b) = (&self.frames[i - 1], &self.frames[i]);
            let s = (t - a.stamp).as_secs_f64() / (b.stamp - a.stamp).as_secs_f64();
            HumanFrame {
                stamp: t,
                world_from_torso: a.world_from_torso.lerp_slerp(&b.world_from_torso, s),
                pelvis_from_torso: match (a.pelvis_from_torso, b.pelvis_from_torso) {
                    (Some(x), Some(y)) => Some(x.slerp(&y, s)),
                    (x, y) => x.or(y),
                },
                left: lerp_arm(&a.left, &b.left, s),
                right: lerp_arm(&a.right, &b.right, s),
            }
        };
        out.stamp = t;
        out
    }
}

fn lerp_arm(a: &ArmPose, b: &ArmPose, s: f64) -> ArmPose {
    let l = |x: f64, y: f64| x + (y - x) * s;
    let mut hand = a.hand;
    for (h, (x, y)) in hand
        .flexion
        .iter_mut()
        .zip(a.hand.flexion.iter().zip(&b.hand.flexion))
    {
        *h = l(*x, *y);
    }
    hand.thumb_opposition = l(a.hand.thumb_opposition, b.hand.thumb_opposition);
    hand.spread = l(a.hand.spread, b.hand.spread);
    ArmPose {
        torso_from_upper_arm: a.torso_from_upper_arm.slerp(&b.torso_from_upper_arm, s),
        gh_offset: a.gh_offset.lerp(&b.gh_offset, s),
        elbow_flexion: l(a.elbow_flexion, b.elbow_flexion),
        forearm_from_hand: a.forearm_from_hand.slerp(&b.forearm_from_hand, s),
        hand,
    }
}

/// The shortest rotation taking unit vector `from` onto unit vector `to` (for anti-parallel
/// vectors: a half turn about an axis perpendicular to `from`, preferring x). Computed as the
/// normalised `(1 + from·to, from × to)`, accurate to rounding also for nearly parallel vectors.
#[must_use]
pub fn shortest_arc(from: &Vector3<f64>, to: &Vector3<f64>) -> UnitQuaternion<f64> {
    let d = from.dot(to);
    if d > -1.0 + 1e-12 {
        let c = from.cross(to);
        return UnitQuaternion::from_quaternion(nalgebra::Quaternion::new(1.0 + d, c.x, c.y, c.z));
    }
    let mut axis = from.cross(&Vector3::x());
    if axis.norm() < 1e-6 {
        axis = from.cross(&Vector3::y());
    }
    UnitQuaternion::from_axis_angle(&nalgebra::Unit::new_normalize(axis), std::f64::consts::PI)
}

/// The rotation whose columns are the given (orthonormal) axes.
#[must_use]
pub fn rotation_from_axes(
    x: &Vector3<f64>,
    y: &Vector3<f64>,
    z: &Vector3<f64>,
) -> UnitQuaternion<f64> {
    UnitQuaternion::from_rotation_matrix(&Rotation3::from_matrix_unchecked(Matrix3::from_columns(
        &[*x, *y, *z],
    )))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn mirror_is_m_r_m() {
        let m = Matrix3::from_diagonal(&Vector3::new(1.0, -1.0, 1.0));
        for k in 0..20 {
            let r = UnitQuaternion::from_euler_angles(
                f64::from(k) * 0.3,
                -f64::from(k) * 0.17,
                f64::from(k) * 0.71,
            );
            let want = m * r.to_rotation_matrix().matrix() * m;
            assert!(
                (mirror_rotation(&r).to_rotation_matrix().matrix() - want)
                    .abs()
                    .max()
                    < 1e-12
            );
        }
    }

    #[test]
    fn sampling_interpolates_and_holds() {
        let mk = |t: f64, e: f64| HumanFrame {
            stamp: Time::from_secs_f64(t),
            world_from_torso: Isometry3::identity(),
            pelvis_from_torso: None,
            left: ArmPose::hanging(e),
            right: ArmPose::hanging(e),
        };
        let m =
            HumanMotion::new("t", vec![mk(0.0, 0.0), mk(1.0, 1.0)], true, false).expect("valid");
        assert!((m.sample(Time::from_secs_f64(0.25)).left.elbow_flexion - 0.25).abs() < 1e-12);
        assert!((m.sample(Time::from_secs_f64(7.0)).left.elbow_flexion - 1.0).abs() < 1e-12);
        assert!(m.sample(Time::from_secs_f64(-1.0)).left.elbow_flexion.abs() < 1e-12);
        assert!((m.rate_hz() - 1.0).abs() < 1e-12);
        // Time going backwards and NaN are errors naming the frame.
        let e = HumanMotion::new("t", vec![mk(1.0, 0.0), mk(0.5, 0.0)], true, false)
            .expect_err("backwards");
        assert!(matches!(e, MotionError::Frame { index: 1, .. }), "{e}");
        let e = HumanMotion::new("t", vec![mk(0.0, f64::NAN)], true, false).expect_err("nan");
        assert!(matches!(e, MotionError::Frame { index: 0, .. }), "{e}");
    }

    #[test]
    fn shortest_arc_handles_opposite_vectors() {
        let r = shortest_arc(&-Vector3::z(), &Vector3::z());
        assert!((r * -Vector3::z() - Vector3::z()).norm() < 1e-12);
        let r = shortest_arc(&-Vector3::z(), &Vector3::y());
        // A pure abduction: forward stays forward.
        assert!((r * Vector3::x() - Vector3::x()).norm() < 1e-12);
    }
}
