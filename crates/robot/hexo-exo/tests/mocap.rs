//! The real recordings in `../shared/data/mocap/` (beside the workspace root): every clip parses
//! with the right frame count and rate, maps onto the arm segments, and drives the virtual
//! exoskeleton. Skipped with a message where the folder is absent (a user's clone has none).

use std::path::PathBuf;

use hexo_exo::human::bvh::{Bvh, BvhMapping, CMU_UNIT_M, UpAxis};
use hexo_exo::human::deepmimic::DeepMimic;
use hexo_exo::{HumanMotion, VirtualExo, VirtualExoConfig};

fn mocap_dir() -> Option<PathBuf> {
    let dir = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../../../shared/data/mocap");
    if dir.is_dir() {
        Some(dir)
    } else {
        eprintln!(
            "SKIP: no mocap data at {} (../shared/data/mocap beside the workspace root)",
            dir.display()
        );
        None
    }
}

fn check_motion(m: &HumanMotion) {
    for f in &m.frames {
        for arm in [&f.left, &f.right] {
            assert!(
                arm.elbow_flexion > -0.5 && arm.elbow_flexion < 3.0,
                "{}: elbow {}",
                m.origin,
                arm.elbow_flexion
            );
            assert!(
                arm.gh_offset.norm() < 0.15,
                "{}: girdle offset {}",
                m.origin,
                arm.gh_offset
            );
        }
    }
}

/// Drives the virtual exoskeleton with the clip: the exo IK reaches every upper-arm orientation.
fn drive_exo(m: &HumanMotion) -> f64 {
    let model = hexo_exo::ExoModel::default_model().expect("model");
    let mut vexo = VirtualExo::new(model, VirtualExoConfig::default());
    let mut worst: f64 = 0.0;
    let mut residuals = Vec::new();
    for (_, truth) in vexo.record(m, None) {
        for r in truth.ik {
            residuals.push(r.rotation_error);
            worst = worst.max(r.rotation_error);
        }
    }
    residuals.sort_by(f64::total_cmp);
    let p99 = residuals[residuals.len() * 99 / 100];
    eprintln!(
        "{}: exo IK rotation residual p99 {:.2e} rad, worst {:.2e} rad",
        m.origin, p99, worst
    );
    assert!(p99 < 1e-6, "{}: p99 {p99}", m.origin);
    worst
}

#[test]
fn cmu_clips_parse_map_and_drive_the_exo() {
    let Some(dir) = mocap_dir() else { return };
    for (name, frames) in [("131_01", 994), ("131_02", 1247), ("131_03", 1102)] {
        let path = dir.join("cmu131").join(format!("{name}.bvh"));
        let bvh = Bvh::load(&path).expect("parse");
        assert_eq!(bvh.frames(), frames, "{name}");
        assert_eq!(bvh.joints.len(), 31, "{name}");
        assert!(
            (bvh.rate_hz() - 120.0).abs() < 0.01,
            "{name}: {} Hz",
            bvh.rate_hz()
        );
        let m = bvh.to_human(&BvhMapping::default()).expect("map");
        assert_eq!(m.frames.len(), frames);
        assert!(m.has_wrists && m.has_fingers);
        check_motion(&m);
        // The cgspeed unit is detected: with it the torso sits about a metre above the floor.
        let explicit = bvh
            .to_human(&BvhMapping {
                unit_m: Some(CMU_UNIT_M),
                ..Default::default()
            })
            .expect("map");
        assert_eq!(
            m.frames[0].world_from_torso,
            explicit.frames[0].world_from_torso
        );
        drive_exo(&m);
    }
}

#[test]
fn cmu_clip_maps_the_same_when_written_z_up() {
    let Some(dir) = mocap_dir() else { return };
    let bvh = Bvh::load(&dir.join("cmu131/131_02.bvh")).expect("parse");
    // Rotate every vector by Rx(90°) (y → z, z → −y) and relabel the channels.
    let mut twin = bvh.clone();
    let t = |v: nalgebra::Vector3<f64>| nalgebra::Vector3::new(v.x, -v.z, v.y);
    use hexo_exo::human::bvh::Channel as C;
    for j in &mut twin.joints {
        j.offset = t(j.offset);
        j.end_site = j.end_site.map(t);
        for c in &mut j.channels {
            *c = match *c {
                C::YPosition => C::ZPosition,
                C::ZPosition => C::YPosition,
                C::YRotation => C::ZRotation,
                C::ZRotation => C::YRotation,
                other => other,
            };
        }
    }
    for (jt, j) in bvh.joints.iter().enumerate() {
        for (k, c) in j.channels.iter().enumerate() {
            if matches!(c, C::ZPosition | C::ZRotation) {
                for f in 0..bvh.frames() {
                    let i = f * bvh.num_channels + bvh.joints[jt].first_channel + k;
                    twin.values[i] = -bvh.values[i];
                }
            }
        }
    }
    let a = bvh.to_human(&BvhMapping::default()).expect("y-up");
    let b = twin
        .to_human(&BvhMapping {
            up: UpAxis::PosZ,
            ..Default::default()
        })
        .expect("z-up");
    for (x, y) in a.frames.iter().zip(&b.frames) {
        assert!(
            x.left
                .torso_from_upper_arm
                .angle_to(&y.left.torso_from_upper_arm)
                < 1e-9
        );
        assert!(
            x.right
                .forearm_from_hand
                .angle_to(&y.right.forearm_from_hand)
                < 1e-9
        );
        assert!(
            (x.world_from_torso.translation.vector - y.world_from_torso.translation.vector).norm()
                < 1e-9
        );
    }
}

#[test]
fn deepmimic_clips_parse_map_and_drive_the_exo() {
    let Some(dir) = mocap_dir() else { return };
    let clips = [
        ("walk", Some((39, 30.0))),
        ("jog", None),
        ("punch", Some((65, 30.0))),
        ("kick", Some((47, 30.0))),
        ("jump", Some((107, 60.0))),
        ("crawl", Some((177, 60.0))),
        ("getup_faceup", Some((227, 60.0))),
    ];
    for (name, expected) in clips {
        let path = dir.join("deepmimic").join(format!("humanoid3d_{name}.txt"));
        let clip = DeepMimic::load(&path).expect("parse");
        let m = clip.to_human().expect("map");
        if let Some((frames, rate)) = expected {
            assert_eq!(clip.frames.len(), frames, "{name}");
            assert!(
                (m.rate_hz() - rate).abs() < 0.5,
                "{name}: {} Hz",
                m.rate_hz()
            );
        }
        check_motion(&m);
        drive_exo(&m);
        if name == "punch" {
            // test-data.md: the right elbow spans 18–134° in this clip.
            let (lo, hi) = m.frames.iter().fold((f64::MAX, f64::MIN), |(lo, hi), f| {
                (lo.min(f.right.elbow_flexion), hi.max(f.right.elbow_flexion))
            });
            assert!(
                (lo.to_degrees() - 18.0).abs() < 2.0 && (hi.to_degrees() - 134.0).abs() < 2.0,
                "{lo} {hi}"
            );
        }
    }
}

/// The twist part (about the segment's own z) of the relative rotation `r`, rad in [0, π].
fn twist_about_z(r: &nalgebra::UnitQuaternion<f64>) -> f64 {
    (2.0 * r.k.atan2(r.w))
        .abs()
        .min(std::f64::consts::TAU - (2.0 * r.k.atan2(r.w)).abs())
}

/// Continuity on the real clips: the upper arm's twist never jumps from one frame to the next
/// by more than the source's own upper-arm bone twists in its largest step (+1°), and no frame
/// turns the upper arm by more than the bone's largest step plus what the forearm moved.
#[test]
fn the_upper_arm_twist_is_as_continuous_as_the_mocap() {
    let Some(dir) = mocap_dir() else { return };
    for name in ["131_01", "131_02", "131_03"] {
        let bvh = Bvh::load(&dir.join("cmu131").join(format!("{name}.bvh"))).expect("parse");
        let m = bvh.to_human(&BvhMapping::default()).expect("map");
        let s = m.skeleton.as_ref().expect("skeleton");
        let mut pose = Vec::new();
        let mut bones = Vec::new();
        for f in 0..bvh.frames() {
            bvh.global_pose(Some(f), Default::default(), &mut pose);
            // The upper-arm bones' rotations relative to the torso (`Chest2`, the shoulders'
            // common ancestor).
            let torso = bvh.joint_index("Chest2").expect("CMU torso");
            bones.push(
                [s.arms[0].shoulder, s.arms[1].shoulder]
                    .map(|j| pose[torso].rotation.inverse() * pose[j].rotation),
            );
        }
        for k in [0, 1] {
            let (mut ours, mut own, mut worst_excess) = (0.0_f64, 0.0_f64, 0.0_f64);
            for i in 1..m.frames.len() {
                let arm = |i: usize| {
                    if k == 0 {
                        &m.frames[i].left
                    } else {
                        &m.frames[i].right
                    }
                };
                let step = arm(i - 1).torso_from_upper_arm.inverse() * arm(i).torso_from_upper_arm;
                let bone = bones[i - 1][k].inverse() * bones[i][k];
                let fore = (arm(i - 1).torso_from_forearm() * -nalgebra::Vector3::z())
                    .angle(&(arm(i).torso_from_forearm() * -nalgebra::Vector3::z()));
                ours = ours.max(twist_about_z(&step));
                own = own.max(bone.angle());
                worst_excess = worst_excess.max(step.angle() - bone.angle() - fore);
            }
            eprintln!(
                "{name} arm {k}: largest twist step {:.2}°, largest bone step {:.2}°, worst step beyond bone + forearm {:.2}°",
                ours.to_degrees(),
                own.to_degrees(),
                worst_excess.to_degrees()
            );
            assert!(ours <= own + 1f64.to_radians(), "{name} arm {k}");
            assert!(worst_excess < 1f64.to_radians(), "{name} arm {k}");
        }
    }
}
