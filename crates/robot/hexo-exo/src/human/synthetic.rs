//! Programmatic human motion: anatomical arm angles ([`ArmAngles`]), random poses and smooth
//! random trajectories (seeded), and a scripted reach-and-grasp.
//!
//! Angles, left arm, torso frame (the right arm is the mirror image, so the same angles give the
//! mirrored pose):
//!
//! | angle | rotation | positive means |
//! |---|---|---|
//! | `flexion` | about −y | arm forward / up |
//! | `abduction` | about +x (after flexion) | arm out to the side |
//! | `rotation` | about the upper arm's −z | internal (forearm swings towards the body) |
//! | `elbow` | about the upper arm's −y | flexion (0 = straight) |
//! | `pronation` | about the forearm's −z | palm turns down (elbow at 90°, thumb up at 0) |
//! | `wrist_flexion` | about the hand's −x | towards the palm |
//! | `wrist_deviation` | about the hand's −y | towards the thumb (radial) |
//!
//! `torso_from_upper_arm = R(−y, flexion) R(x, abduction) R(−z, rotation)` and
//! `forearm_from_hand = R(−z, pronation) R(−x, wrist_flexion) R(−y, wrist_deviation)`.

use std::f64::consts::{PI, TAU};

use hexo_core::Time;
use hexo_robot::Side;
use nalgebra::{Isometry3, Translation3, Unit, UnitQuaternion, Vector3};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

use super::{ArmPose, HandPose, HumanFrame, HumanMotion};
use crate::error::MotionError;

/// Anatomical angles of one arm, rad (see the module docs).
#[derive(Clone, Copy, Debug, Default, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct ArmAngles {
    /// Shoulder flexion.
    pub flexion: f64,
    /// Shoulder abduction.
    pub abduction: f64,
    /// Humeral (internal) rotation.
    pub rotation: f64,
    /// Elbow flexion.
    pub elbow: f64,
    /// Forearm pronation.
    pub pronation: f64,
    /// Wrist flexion.
    pub wrist_flexion: f64,
    /// Wrist (radial) deviation.
    pub wrist_deviation: f64,
}

fn rot(axis: Vector3<f64>, angle: f64) -> UnitQuaternion<f64> {
    UnitQuaternion::from_axis_angle(&Unit::new_normalize(axis), angle)
}

impl ArmAngles {
    /// The pose of arm `side` with fingers `hand`.
    #[must_use]
    pub fn pose(&self, side: Side, hand: HandPose) -> ArmPose {
        let upper = rot(-Vector3::y(), self.flexion)
            * rot(Vector3::x(), self.abduction)
            * rot(-Vector3::z(), self.rotation);
        let wrist = rot(-Vector3::z(), self.pronation)
            * rot(-Vector3::x(), self.wrist_flexion)
            * rot(-Vector3::y(), self.wrist_deviation);
        let left = ArmPose {
            torso_from_upper_arm: upper,
            gh_offset: Vector3::zeros(),
            elbow_flexion: self.elbow,
            forearm_from_hand: wrist,
            hand,
        };
        match side {
            Side::Left => left,
            Side::Right => left.mirrored(),
        }
    }

    /// `[flexion, abduction, rotation, elbow, pronation, wrist_flexion, wrist_deviation]`.
    #[must_use]
    pub fn as_array(&self) -> [f64; 7] {
        [
            self.flexion,
            self.abduction,
            self.rotation,
            self.elbow,
            self.pronation,
            self.wrist_flexion,
            self.wrist_deviation,
        ]
    }

    /// From [`ArmAngles::as_array`]'s order.
    #[must_use]
    pub fn from_array(a: [f64; 7]) -> Self {
        Self {
            flexion: a[0],
            abduction: a[1],
            rotation: a[2],
            elbow: a[3],
            pronation: a[4],
            wrist_flexion: a[5],
            wrist_deviation: a[6],
        }
    }
}

/// Ranges `(low, high)` of each angle, rad.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct AngleRanges {
    /// Shoulder flexion.
    pub flexion: (f64, f64),
    /// Shoulder abduction.
    pub abduction: (f64, f64),
    /// Humeral rotation.
    pub rotation: (f64, f64),
    /// Elbow flexion.
    pub elbow: (f64, f64),
    /// Pronation.
    pub pronation: (f64, f64),
    /// Wrist flexion.
    pub wrist_flexion: (f64, f64),
    /// Wrist deviation.
    pub wrist_deviation: (f64, f64),
}

impl Default for AngleRanges {
    /// A manipulation workspace inside both the human's and the G1's range of motion.
    fn default() -> Self {
        Self {
            flexion: (-0.4, 1.6),
            abduction: (0.0, 1.2),
            rotation: (-0.7, 0.7),
            elbow: (0.15, 2.0),
            pronation: (-1.0, 1.0),
            wrist_flexion: (-0.8, 0.8),
            wrist_deviation: (-0.35, 0.35),
        }
    }
}

impl AngleRanges {
    fn as_array(&self) -> [(f64, f64); 7] {
        [
            self.flexion,
            self.abduction,
            self.rotation,
            self.elbow,
            self.pronation,
            self.wrist_flexion,
            self.wrist_deviation,
        ]
    }
}

/// A uniformly random pose within `ranges`.
pub fn random_angles(rng: &mut impl Rng, ranges: &AngleRanges) -> ArmAngles {
    ArmAngles::from_array(ranges.as_array().map(|(lo, hi)| {
        if hi > lo {
            rng.random_range(lo..hi)
        } else {
            lo
        }
    }))
}

/// A band-limited random signal in [0, 1]: a normalised sum of sines (0.05–0.6 Hz).
#[derive(Clone, Debug)]
struct Wave {
    terms: [(f64, f64, f64); 3],
}

impl Wave {
    fn new(rng: &mut ChaCha8Rng) -> Self {
        Self {
            terms: [0; 3].map(|_| {
                (
                    rng.random_range(0.05..0.6),
                    rng.random_range(0.0..TAU),
                    rng.random_range(0.3..1.0),
                )
            }),
        }
    }

    fn at(&self, t: f64) -> f64 {
        let total: f64 = self.terms.iter().map(|(_, _, a)| a).sum();
        let v: f64 = self
            .terms
            .iter()
            .map(|(f, p, a)| a * (TAU * f * t + p).sin())
            .sum();
        0.5 + 0.5 * v / total
    }
}

/// Smooth random motion of both arms within `ranges` (seeded), with shoulder-girdle motion of up
/// to ±1.5 cm, finger closure cycles, and the torso walking and turning in the world.
///
/// # Errors
/// Never for finite inputs (validation of the generated frames).
pub fn random_motion(
    seed: u64,
    duration_s: f64,
    rate_hz: f64,
    ranges: &AngleRanges,
) -> Result<HumanMotion, MotionError> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let arm_waves: Vec<Vec<Wave>> = (0..2)
        .map(|_| (0..12).map(|_| Wave::new(&mut rng)).collect())
        .collect();
    let (yaw_rate, speed) = (rng.random_range(-0.3..0.3), rng.random_range(0.0..0.8));
    let ranges = ranges.as_array();
    HumanMotion::from_fn(
        format!("random motion (seed {seed})"),
        duration_s,
        rate_hz,
        |t| {
            let arm = |k: usize, side: Side| {
                let w = &arm_waves[k];
                let angles = ArmAngles::from_array(std::array::from_fn(|i| {
                    let (lo, hi) = ranges[i];
                    lo + (hi - lo) * w[i].at(t)
                }));
                let c = w[7].at(t);
                let hand = HandPose {
                    flexion: [c, c, w[8].at(t), w[8].at(t), c],
                    thumb_opposition: w[9].at(t),
                    spread: 0.0,
                };
                let mut pose = angles.pose(side, hand);
                let gh = Vector3::new(w[10].at(t) - 0.5, 0.0, w[11].at(t) - 0.5) * 0.03;
                pose.gh_offset = match side {
                    Side::Left => gh,
                    Side::Right => Vector3::new(gh.x, -gh.y, gh.z),
                };
                pose
            };
            let yaw = yaw_rate * t;
            let world_from_torso = Isometry3::from_parts(
                Translation3::new(speed * t * yaw.cos(), speed * t * yaw.sin(), 1.2),
                UnitQuaternion::from_axis_angle(&Vector3::z_axis(), yaw)
                    * UnitQuaternion::from_euler_angles(0.05 * (0.7 * t).sin(), 0.1, 0.0),
            );
            HumanFrame {
                stamp: Time::from_secs_f64(t),
                world_from_torso,
                pelvis_from_torso: None,
                left: arm(0, Side::Left),
                right: arm(1, Side::Right),
            }
        },
    )
}

/// A scripted table-top task: both arms reach forward and down while the trunk leans forward,
/// the hands close, lift, return, open; one cycle every `period_s`.
///
/// # Errors
/// Never for finite inputs.
pub fn reach_and_grasp(
    duration_s: f64,
    rate_hz: f64,
    period_s: f64,
) -> Result<HumanMotion, MotionError> {
    HumanMotion::from_fn("reach and grasp", duration_s, rate_hz, |t| {
        let phase = (t / period_s).fract();
        let reach = 0.5 - 0.5 * (TAU * phase).cos(); // 0 → 1 → 0
        let grip = ((phase - 0.3) / 0.1).clamp(0.0, 1.0) * ((0.8 - phase) / 0.1).clamp(0.0, 1.0);
        let lift = ((phase - 0.4) / 0.1).clamp(0.0, 1.0) * ((0.7 - phase) / 0.1).clamp(0.0, 1.0);
        let angles = ArmAngles {
            flexion: 0.2 + 0.8 * reach + 0.25 * lift,
            abduction: 0.15 + 0.1 * reach,
            rotation: 0.2 * reach,
            elbow: PI / 2.0 - 0.6 * reach,
            pronation: 0.9 * reach,
            wrist_flexion: 0.2 * reach,
            wrist_deviation: 0.0,
        };
        let hand = HandPose::grasp(grip);
        // The trunk leans forward (up to 0.2 rad) and turns a little towards the reach, about
        // a pelvis fixed 0.3 m below the torso origin.
        let pelvis_from_torso = UnitQuaternion::from_axis_angle(&Vector3::z_axis(), 0.1 * reach)
            * UnitQuaternion::from_axis_angle(&Vector3::y_axis(), 0.2 * reach);
        let world_from_pelvis = Isometry3::translation(0.0, 0.0, 0.9);
        let world_from_torso = world_from_pelvis
            * Isometry3::from_parts(Translation3::identity(), pelvis_from_torso)
            * Isometry3::translation(0.0, 0.0, 0.3);
        HumanFrame {
            stamp: Time::from_secs_f64(t),
            world_from_torso,
            pelvis_from_torso: Some(pelvis_from_torso),
            left: angles.pose(Side::Left, hand),
            right: angles.pose(Side::Right, hand),
        }
    })
}

// ---------------------------------------------------------------------------------------------
// Synthetic BVH skeletons: a known motion written through a chosen rest pose, bone layout and
// Euler order, to check that the import recovers the arm whatever the file's conventions.
// ---------------------------------------------------------------------------------------------

/// The conventions of a synthetic BVH skeleton ([`posed_bvh`]).
#[derive(Clone, Debug, PartialEq)]
pub struct BvhLayout {
    /// The rest pose's torso (x forward, y left, z up) in file coordinates: upright Y-up for
    /// most files; lying or turned for LAFAN1-style rests.
    pub file_from_torso_rest: UnitQuaternion<f64>,
    /// The left arm's rest bone directions (upper arm, forearm, hand) in the rest torso frame:
    /// a T-pose `[y, y, y]`, arms down `[−z, −z, −z]`, … (the right arm mirrors them).
    pub arm_rest: [Vector3<f64>; 3],
    /// Roll of the upper-arm and forearm joint frames about their bones, rad: how the file's
    /// bone axes are turned (a different humeral twist convention).
    pub bone_roll: [f64; 2],
    /// Rotation channels, in the order listed on every `CHANNELS` line.
    pub order: [super::bvh::Channel; 3],
}

impl BvhLayout {
    /// Layouts in use: a CMU-like T-pose (Z-Y-X channels), an A-pose (Z-X-Y, bones rolled), arms
    /// down (X-Y-Z, rolled), a LAFAN1-like rest lying on its back with every arm bone along the
    /// file's x (Z-Y-X, rolled), and a skewed rest with arbitrary bone directions (Y-Z-X).
    #[must_use]
    pub fn examples() -> Vec<(&'static str, Self)> {
        use super::bvh::Channel::{XRotation as X, YRotation as Y, ZRotation as Z};
        let stand = super::rotation_from_axes(&Vector3::z(), &Vector3::x(), &Vector3::y());
        let lying = stand * UnitQuaternion::from_axis_angle(&Vector3::y_axis(), -PI / 2.0);
        let n = |x: f64, y: f64, z: f64| Vector3::new(x, y, z).normalize();
        let lafan = lying.inverse() * Vector3::x();
        vec![
            (
                "T-pose",
                Self {
                    file_from_torso_rest: stand,
                    arm_rest: [Vector3::y(); 3],
                    bone_roll: [0.0, 0.0],
                    order: [Z, Y, X],
                },
            ),
            (
                "A-pose",
                Self {
                    file_from_torso_rest: stand,
                    arm_rest: [n(0.0, 1.0, -1.0), n(0.2, 1.0, -1.0), n(0.0, 1.0, -1.2)],
                    bone_roll: [0.4, -0.9],
                    order: [Z, X, Y],
                },
            ),
            (
                "arms down",
                Self {
                    file_from_torso_rest: stand,
                    arm_rest: [-Vector3::z(); 3],
                    bone_roll: [1.3, 2.1],
                    order: [X, Y, Z],
                },
            ),
            (
                "LAFAN1-like",
                Self {
                    file_from_torso_rest: lying,
                    arm_rest: [lafan; 3],
                    bone_roll: [-2.6, 0.8],
                    order: [Z, Y, X],
                },
            ),
            (
                "skewed",
                Self {
                    file_from_torso_rest: stand * UnitQuaternion::from_euler_angles(0.3, -0.5, 2.0),
                    arm_rest: [n(0.5, 0.3, 0.8), n(-0.7, 0.2, 0.1), n(0.1, -0.9, 0.4)],
                    bone_roll: [3.0, -1.7],
                    order: [Y, Z, X],
                },
            ),
        ]
    }
}

/// The Euler angles (degrees, in `order`'s order) of `r = R_a(α) · R_b(β) · R_c(γ)`.
#[must_use]
pub fn euler_angles(order: [super::bvh::Channel; 3], r: &UnitQuaternion<f64>) -> [f64; 3] {
    use super::bvh::Channel as C;
    let axis = |c: C| match c {
        C::XRotation | C::XPosition => 0,
        C::YRotation | C::YPosition => 1,
        C::ZRotation | C::ZPosition => 2,
    };
    let (a, b, c) = (axis(order[0]), axis(order[1]), axis(order[2]));
    // +1 for an even permutation of (x, y, z).
    let e = if (b + 3 - a) % 3 == 1 { 1.0 } else { -1.0 };
    let m = r.to_rotation_matrix();
    let m = m.matrix();
    let beta = (e * m[(a, c)]).clamp(-1.0, 1.0).asin();
    let alpha = (-e * m[(b, c)]).atan2(m[(c, c)]);
    let gamma = (-e * m[(a, b)]).atan2(m[(a, a)]);
    [alpha, beta, gamma].map(f64::to_degrees)
}

/// A BVH file (cm, Y-up world) whose skeleton performs `frames` (torso pose and both arms in
/// the conventions of [`super`]) through `layout`'s rest pose, bone layout and channel order;
/// `frame_time` seconds apart. Joints: `Hips` (root) → `Spine` → `Chest` (the torso) → `Neck`,
/// `LeftShoulder` (collar) → `LeftArm` → `LeftForeArm` → `LeftHand`, the same on the right, and
/// legs; no fingers. The hands keep the importer's hand rest convention (see [`super`]), so the
/// imported hands are the given ones.
#[must_use]
pub fn posed_bvh(layout: &BvhLayout, frames: &[HumanFrame], frame_time: f64) -> super::bvh::Bvh {
    use super::bvh::{Bvh, BvhJoint, Channel};
    use super::shortest_arc;
    let q = layout.file_from_torso_rest;
    let mirror = |v: Vector3<f64>, side: Side| match side {
        Side::Left => v,
        Side::Right => Vector3::new(v.x, -v.y, v.z),
    };
    // (name, parent, offset in the rest torso frame, cm)
    let mut spec: Vec<(String, Option<usize>, Vector3<f64>)> = vec![
        ("Hips".into(), None, Vector3::zeros()),
        ("Spine".into(), Some(0), Vector3::new(0.0, 0.0, 20.0)),
        ("Chest".into(), Some(1), Vector3::new(0.0, 0.0, 25.0)),
        ("Neck".into(), Some(2), Vector3::new(0.0, 0.0, 15.0)),
    ];
    let lengths = [28.0, 25.0];
    for side in Side::BOTH {
        let n = if side == Side::Left { "Left" } else { "Right" };
        let b = spec.len();
        spec.push((
            format!("{n}Shoulder"),
            Some(2),
            mirror(Vector3::new(0.0, 4.0, 12.0), side),
        ));
        spec.push((
            format!("{n}Arm"),
            Some(b),
            mirror(Vector3::new(0.0, 12.0, 0.0), side),
        ));
        let up = mirror(layout.arm_rest[0].normalize(), side) * lengths[0];
        spec.push((format!("{n}ForeArm"), Some(b + 1), up));
        let fore = mirror(layout.arm_rest[1].normalize(), side) * lengths[1];
        spec.push((format!("{n}Hand"), Some(b + 2), fore));
    }
    for side in Side::BOTH {
        let n = if side == Side::Left { "Left" } else { "Right" };
        let b = spec.len();
        spec.push((
            format!("{n}UpLeg"),
            Some(0),
            mirror(Vector3::new(0.0, 9.0, -5.0), side),
        ));
        spec.push((format!("{n}Leg"), Some(b), Vector3::new(0.0, 0.0, -45.0)));
        spec.push((
            format!("{n}Foot"),
            Some(b + 1),
            Vector3::new(0.0, 0.0, -42.0),
        ));
    }
    let mut joints = Vec::with_capacity(spec.len());
    let mut num_channels = 0;
    for (j, (name, parent, offset)) in spec.iter().enumerate() {
        let mut channels = Vec::new();
        if parent.is_none() {
            channels.extend([Channel::XPosition, Channel::YPosition, Channel::ZPosition]);
        }
        channels.extend(layout.order);
        let end_site = match name.as_str() {
            "Neck" => Some(Vector3::new(0.0, 0.0, 20.0)),
            "LeftHand" => Some(layout.arm_rest[2].normalize() * 15.0),
            "RightHand" => Some(mirror(layout.arm_rest[2].normalize(), Side::Right) * 15.0),
            n if n.ends_with("Foot") => Some(Vector3::new(8.0, 0.0, -5.0)),
            _ => None,
        };
        joints.push(BvhJoint {
            name: name.clone(),
            parent: *parent,
            offset: q * offset,
            first_channel: num_channels,
            end_site: end_site.map(|s| q * s),
            line: j + 2,
            channels,
        });
        num_channels = joints[j].first_channel + joints[j].channels.len();
    }
    // The file's standing torso: forward → file +z, left → file +x, up → file +y.
    let stand = super::rotation_from_axes(&Vector3::z(), &Vector3::x(), &Vector3::y());
    // Each arm segment's rest frame in the rest torso frame: −z along the rest bone, rolled.
    let rest_frame = |dir: Vector3<f64>, roll: f64| {
        shortest_arc(&-Vector3::z(), &dir.normalize())
            * UnitQuaternion::from_axis_angle(&Vector3::z_axis(), roll)
    };
    let mut values = Vec::with_capacity(frames.len() * num_channels);
    let mut global = vec![UnitQuaternion::identity(); joints.len()];
    for f in frames {
        let file_from_torso = stand * f.world_from_torso.rotation;
        let g_torso = file_from_torso * q.inverse();
        for (j, (name, parent, _)) in spec.iter().enumerate() {
            let side = if name.starts_with("Left") {
                Side::Left
            } else {
                Side::Right
            };
            let arm = f.arm(side);
            let segment = |seg: UnitQuaternion<f64>, k: usize, roll: f64| {
                let rest = rest_frame(mirror(layout.arm_rest[k], side), roll);
                file_from_torso * seg * rest.inverse() * q.inverse()
            };
            global[j] = match name.trim_start_matches("Left").trim_start_matches("Right") {
                "Arm" => segment(arm.torso_from_upper_arm, 0, layout.bone_roll[0]),
                "ForeArm" => segment(arm.torso_from_forearm(), 1, layout.bone_roll[1]),
                "Hand" => segment(arm.torso_from_hand(), 2, 0.0),
                _ => g_torso,
            };
            let local = parent.map_or(global[j], |p| global[p].inverse() * global[j]);
            if parent.is_none() {
                let t = stand * f.world_from_torso.translation.vector * 100.0;
                values.extend([t.x, t.y - 45.0, t.z]);
            }
            values.extend(euler_angles(layout.order, &local));
        }
    }
    Bvh {
        origin: "synthetic.bvh".into(),
        joints,
        frame_time,
        num_channels,
        values,
    }
}

#[cfg(test)]
mod tests {

    #[test]
    fn euler_angles_invert_every_channel_order() {
        use crate::human::bvh::Channel::{XRotation as X, YRotation as Y, ZRotation as Z};
        let unit = |c| match c {
            X => Vector3::x_axis(),
            Y => Vector3::y_axis(),
            _ => Vector3::z_axis(),
        };
        for order in [
            [X, Y, Z],
            [X, Z, Y],
            [Y, X, Z],
            [Y, Z, X],
            [Z, X, Y],
            [Z, Y, X],
        ] {
            for k in 0..50 {
                let x = f64::from(k);
                let r = UnitQuaternion::from_euler_angles(x.sin() * 3.0, (0.7 * x).cos(), 0.3 * x);
                let a = euler_angles(order, &r);
                let back = (0..3).fold(UnitQuaternion::identity(), |acc, i| {
                    acc * UnitQuaternion::from_axis_angle(&unit(order[i]), a[i].to_radians())
                });
                assert!(back.angle_to(&r) < 1e-9, "{order:?}");
            }
        }
    }

    /// Known arm poses written through every example layout come back as they were: the upper
    /// arm (axis and twist), the elbow, the hand; whatever the rest pose, bone roll and order.
    #[test]
    fn synthetic_skeletons_import_as_the_poses_they_were_written_from() {
        use crate::human::bvh::BvhMapping;
        let mut rng = ChaCha8Rng::seed_from_u64(17);
        let ranges = AngleRanges {
            elbow: (0.25, 2.0),
            ..AngleRanges::default()
        };
        let frames: Vec<HumanFrame> = (0..60)
            .map(|k| HumanFrame {
                stamp: Time::from_secs_f64(f64::from(k) * 0.01),
                world_from_torso: Isometry3::from_parts(
                    Translation3::new(0.1, 0.2, 1.3),
                    UnitQuaternion::from_euler_angles(0.1, 0.2, 0.5 * f64::from(k)),
                ),
                pelvis_from_torso: None,
                left: random_angles(&mut rng, &ranges).pose(Side::Left, HandPose::default()),
                right: random_angles(&mut rng, &ranges).pose(Side::Right, HandPose::default()),
            })
            .collect();
        for (name, layout) in BvhLayout::examples() {
            let bvh = posed_bvh(&layout, &frames, 0.01);
            let m = bvh.to_human(&BvhMapping::default()).expect(name);
            for (f, g) in frames.iter().zip(&m.frames) {
                for side in Side::BOTH {
                    let (want, got) = (f.arm(side), g.arm(side));
                    let e = [
                        want.torso_from_upper_arm
                            .angle_to(&got.torso_from_upper_arm),
                        (want.elbow_flexion - got.elbow_flexion).abs(),
                        want.torso_from_hand().angle_to(&got.torso_from_hand()),
                    ];
                    assert!(e.iter().all(|e| *e < 1e-6), "{name} {side:?}: {e:?}");
                }
                // The trunk is the given one, up to the file's world convention (a yaw).
                let tilt = |r: &UnitQuaternion<f64>| (r * Vector3::z()).z;
                assert!(
                    (tilt(&f.world_from_torso.rotation) - tilt(&g.world_from_torso.rotation)).abs()
                        < 1e-6,
                    "{name}"
                );
            }
        }
    }
    use super::*;

    #[test]
    fn angle_conventions() {
        let hand = HandPose::default();
        let dir = |a: ArmAngles, side| a.pose(side, hand).torso_from_upper_arm * -Vector3::z();
        let q = PI / 2.0;
        assert!(
            (dir(
                ArmAngles {
                    flexion: q,
                    ..Default::default()
                },
                Side::Left
            ) - Vector3::x())
            .norm()
                < 1e-12
        );
        assert!(
            (dir(
                ArmAngles {
                    abduction: q,
                    ..Default::default()
                },
                Side::Left
            ) - Vector3::y())
            .norm()
                < 1e-12
        );
        assert!(
            (dir(
                ArmAngles {
                    abduction: q,
                    ..Default::default()
                },
                Side::Right
            ) + Vector3::y())
            .norm()
                < 1e-12
        );
        // Internal rotation with the elbow at 90° swings the forearm towards the body.
        let a = ArmAngles {
            rotation: q,
            elbow: q,
            ..Default::default()
        };
        for (side, medial) in [(Side::Left, -Vector3::y()), (Side::Right, Vector3::y())] {
            let f = a.pose(side, hand).torso_from_forearm() * -Vector3::z();
            assert!((f - medial).norm() < 1e-12, "{side:?} {f}");
        }
        // Pronation with the elbow at 90°, thumb up: the palm (medial normal) turns down.
        let a = ArmAngles {
            elbow: q,
            pronation: q,
            ..Default::default()
        };
        let palm = a.pose(Side::Left, hand).torso_from_hand() * -Vector3::y();
        assert!((palm + Vector3::z()).norm() < 1e-12, "{palm}");
    }

    #[test]
    fn random_motion_is_smooth_and_seeded() {
        let r = AngleRanges::default();
        let a = random_motion(11, 5.0, 100.0, &r).expect("motion");
        let b = random_motion(11, 5.0, 100.0, &r).expect("motion");
        assert_eq!(a, b);
        assert_eq!(a.frames.len(), 501);
        for w in a.frames.windows(2) {
            // < 0.6 Hz content: under 0.1 rad per 10 ms step.
            assert!(
                w[0].left
                    .torso_from_upper_arm
                    .angle_to(&w[1].left.torso_from_upper_arm)
                    < 0.1
            );
        }
        assert!(reach_and_grasp(4.0, 50.0, 4.0).is_ok());
    }
}
