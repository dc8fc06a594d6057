//! The written G1 arm against the source motion itself (`hexo_retarget::fidelity`): the mocap
//! file's own joint positions against G1 FK of the written joints (the G1 forearm = its
//! wrist-roll axis), after one constant torso rotation fitted on the upper arms. On synthetic
//! skeletons with known arm poses in several rest poses, bone-axis conventions and channel
//! orders (always, where the G1 model is installed), and on the provided CMU and DeepMimic clips
//! (where `../shared/data/mocap` is present). Skips with a message where the G1 model is absent.

use std::path::PathBuf;

use hexo_core::Time;
use hexo_exo::StickFigure;
use hexo_exo::human::bvh::{Bvh, BvhMapping};
use hexo_exo::human::deepmimic::DeepMimic;
use hexo_exo::human::synthetic::ArmAngles;
use hexo_exo::human::synthetic::{AngleRanges, BvhLayout, posed_bvh, random_angles};
use hexo_exo::{ExoModel, HandPose, HumanFrame, HumanMotion};
use hexo_retarget::fidelity::unreachable_summary;
use hexo_retarget::{
    G1ArmIk, MotionRetargeter, OfflineConfig, OfflineFrame, SourceComparison, SourceErrors,
    unreachable,
};
use hexo_robot::{RobotDescription, RobotKinematics, Side};
use nalgebra::{Isometry3, UnitQuaternion};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

fn g1() -> Option<(G1ArmIk, RobotKinematics)> {
    match RobotDescription::load(&hexo_robot::default_assets_dir()) {
        Ok(d) => {
            let kin = RobotKinematics::new(&d).expect("kinematics of an installed model");
            Some((G1ArmIk::from_kinematics(&kin).expect("arm ik"), kin))
        }
        Err(e) => {
            eprintln!("SKIP: {e}");
            None
        }
    }
}

fn mocap_dir() -> Option<PathBuf> {
    let dir = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../../../shared/data/mocap");
    if dir.is_dir() {
        Some(dir)
    } else {
        eprintln!("SKIP (mocap part): no mocap data at {}", dir.display());
        None
    }
}

fn retarget(motion: &HumanMotion, k: &G1ArmIk) -> Vec<OfflineFrame> {
    let exo = ExoModel::default_model().expect("exo");
    let mut r =
        MotionRetargeter::new(motion, &exo, &OfflineConfig::default(), k.clone()).expect("cal");
    r.run(motion, |_| {}).expect("retarget")
}

fn errors(motion: &HumanMotion, out: &[OfflineFrame], kin: &RobotKinematics) -> SourceErrors {
    let skeleton = motion.skeleton_or_stick_figure(&StickFigure::default());
    let mut c = SourceComparison::new(kin.clone()).expect("comparison");
    for (i, (f, o)) in motion.frames.iter().zip(out).enumerate() {
        c.push_skeleton_frame(&skeleton, i, &f.world_from_torso, &o.targets.body)
            .expect("fk");
    }
    c.finish()
}

fn name(m: &HumanMotion) -> String {
    std::path::Path::new(&m.origin)
        .file_stem()
        .and_then(|s| s.to_str())
        .unwrap_or(&m.origin)
        .to_owned()
}

/// The three CMU clips: forearm median ≤ 3°, p90 ≤ 8°, upper arm p90 ≤ 1°, on both arms.
#[test]
fn the_written_g1_arm_follows_the_cmu_mocap() {
    let Some((k, kin)) = g1() else { return };
    let Some(dir) = mocap_dir() else { return };
    for clip in ["131_01", "131_02", "131_03"] {
        let m = Bvh::load(&dir.join(format!("cmu131/{clip}.bvh")))
            .expect("bvh")
            .to_human(&BvhMapping::default())
            .expect("map");
        let out = retarget(&m, &k);
        let e = errors(&m, &out, &kin);
        let d: Vec<_> = out.iter().map(|o| o.diagnostics).collect();
        eprintln!(
            "{}: fitted torso rotation {:.2}°; {}; not followed (> 1°): {}",
            name(&m),
            e.source_from_g1.angle().to_degrees(),
            e.summary(),
            unreachable_summary(&unreachable(&d, &e, &[], 1.0), out.len())
        );
        for side in Side::BOTH {
            let (u, f) = (e.upper_arm(side), e.forearm(side));
            assert!(u.quantile(0.9) <= 1.0, "{clip} {side:?}: upper arm {u:?}");
            assert!(
                f.quantile(0.5) <= 3.0 && f.quantile(0.9) <= 8.0,
                "{clip} {side:?}: forearm median {} p90 {}",
                f.quantile(0.5),
                f.quantile(0.9)
            );
        }
    }
}

/// The DeepMimic clips (a hinge elbow, so the arm plane is the file's own): the same bounds.
#[test]
fn the_written_g1_arm_follows_the_deepmimic_clips() {
    let Some((k, kin)) = g1() else { return };
    let Some(dir) = mocap_dir() else { return };
    for clip in [
        "walk",
        "jog",
        "punch",
        "kick",
        "jump",
        "crawl",
        "getup_faceup",
    ] {
        let m = DeepMimic::load(&dir.join(format!("deepmimic/humanoid3d_{clip}.txt")))
            .expect("clip")
            .to_human()
            .expect("map");
        let out = retarget(&m, &k);
        let e = errors(&m, &out, &kin);
        let d: Vec<_> = out.iter().map(|o| o.diagnostics).collect();
        let list = unreachable(&d, &e, &[], 1.0);
        eprintln!(
            "{}: fitted torso rotation {:.2}°; {}; not followed (> 1°): {}",
            name(&m),
            e.source_from_g1.angle().to_degrees(),
            e.summary(),
            unreachable_summary(&list, out.len())
        );
        // The frames the G1 cannot follow are few, and they are the ones listed.
        for side in Side::BOTH {
            let (u, f) = (e.upper_arm(side), e.forearm(side));
            assert!(u.quantile(0.9) <= 1.0, "{clip} {side:?}: upper arm {u:?}");
            assert!(
                f.quantile(0.5) <= 3.0 && f.quantile(0.9) <= 8.0,
                "{clip} {side:?}"
            );
            let k = usize::from(side == Side::Right);
            for (i, fe) in e.forearm_deg.iter().enumerate() {
                if fe[k] > 1.0 {
                    assert!(list.iter().any(|u| u.index == i && u.side == side));
                }
            }
        }
    }
}

/// A pose beyond the G1's range (the left upper arm pulled far across the chest for a moment:
/// shoulder roll below its limit) is reported frame by frame, with the limited joint and the
/// error left; the reachable right arm, moving all along, is not.
#[test]
fn poses_the_g1_cannot_reach_are_reported_per_frame() {
    let Some((k, kin)) = g1() else { return };
    let bump = |t: f64| {
        if (1.5..2.5).contains(&t) {
            0.5 - 0.5 * (std::f64::consts::TAU * (t - 1.5)).cos()
        } else {
            0.0
        }
    };
    let m = HumanMotion::from_fn("across the chest", 4.0, 100.0, |t| {
        let left = ArmAngles {
            flexion: 0.3 + 0.3 * t.sin(),
            abduction: 0.3 - 2.2 * bump(t),
            elbow: 1.0,
            ..ArmAngles::default()
        };
        let right = ArmAngles {
            flexion: 0.5 + 0.4 * (1.3 * t).sin(),
            abduction: 0.3 + 0.2 * t.cos(),
            elbow: 1.2 + 0.3 * (2.0 * t).sin(),
            ..ArmAngles::default()
        };
        HumanFrame {
            stamp: Time::from_secs_f64(t),
            world_from_torso: Isometry3::translation(0.0, 0.0, 1.2),
            pelvis_from_torso: None,
            left: left.pose(Side::Left, HandPose::default()),
            right: right.pose(Side::Right, HandPose::default()),
        }
    })
    .expect("motion");
    let out = retarget(&m, &k);
    let e = errors(&m, &out, &kin);
    let d: Vec<_> = out.iter().map(|o| o.diagnostics).collect();
    let list = unreachable(&d, &e, &[], 1.0);
    eprintln!("{}", unreachable_summary(&list, out.len()));
    assert!(list.iter().all(|u| u.side == Side::Left), "{list:?}");
    assert!(list.len() > 20 && list.iter().all(|u| (1.5..2.8).contains(&u.t)));
    let peak = list
        .iter()
        .find(|u| (u.t - 2.0).abs() < 0.005)
        .expect("the peak is listed");
    assert!(
        peak.limited.contains(&"left_shoulder_roll_joint"),
        "{peak:?}"
    );
    assert!(
        peak.upper_arm_deg > 5.0 && peak.shoulder_residual_deg > 5.0,
        "{peak:?}"
    );
    let row = list[0].csv_row();
    assert_eq!(
        row.split(',').count(),
        hexo_retarget::Unreachable::CSV_HEADER.split(',').count()
    );
}

/// Known arm poses (random, within the G1's range, elbow bent 15°–115°) written as BVH through
/// every example rest pose, bone layout and channel order (`BvhLayout::examples`), each held
/// 0.5 s; on the last frame of each hold the written G1 forearm (wrist-roll axis) is within
/// 0.5° of the file's elbow → wrist, the upper arm too, and the fitted torso rotation is ≈ 0.
#[test]
fn synthetic_skeletons_in_any_convention_give_the_g1_forearm_within_half_a_degree() {
    let Some((k, kin)) = g1() else { return };
    let mut rng = ChaCha8Rng::seed_from_u64(29);
    let ranges = AngleRanges {
        elbow: (0.25, 2.0),
        ..AngleRanges::default()
    };
    let (poses, hold) = (40, 50);
    let mut frames = Vec::with_capacity(poses * hold);
    for p in 0..poses {
        let (l, r) = (
            random_angles(&mut rng, &ranges),
            random_angles(&mut rng, &ranges),
        );
        for _ in 0..hold {
            #[allow(clippy::cast_possible_wrap)]
            let stamp = Time(10_000_000 * frames.len() as i64);
            frames.push(HumanFrame {
                stamp,
                world_from_torso: Isometry3::from_parts(
                    nalgebra::Translation3::new(0.0, 0.0, 1.3),
                    UnitQuaternion::from_euler_angles(0.0, 0.1, 0.3 * f64::from(p as u32)),
                ),
                pelvis_from_torso: None,
                left: l.pose(Side::Left, HandPose::default()),
                right: r.pose(Side::Right, HandPose::default()),
            });
        }
    }
    for (name, layout) in BvhLayout::examples() {
        let m = posed_bvh(&layout, &frames, 0.01)
            .to_human(&BvhMapping::default())
            .expect(name);
        let e = errors(&m, &retarget(&m, &k), &kin);
        let (mut up, mut fore) = (0.0_f64, 0.0_f64);
        for p in 0..poses {
            let i = (p + 1) * hold - 1;
            up = up.max(e.upper_arm_deg[i][0]).max(e.upper_arm_deg[i][1]);
            fore = fore.max(e.forearm_deg[i][0]).max(e.forearm_deg[i][1]);
        }
        let fit = e.source_from_g1.angle().to_degrees();
        eprintln!(
            "{name}: {poses} held poses, worst upper arm {up:.3}°, forearm {fore:.3}°; fitted torso rotation {fit:.3}°"
        );
        assert!(up <= 0.5 && fore <= 0.5 && fit <= 0.5, "{name}");
    }
}
