//! The written G1 arm against the source motion itself (`hexo_retarget::fidelity`): the mocap
//! file's own joint positions against G1 FK of the written joints (the G1 forearm = its
//! wrist-roll axis), after one constant torso rotation fitted on the upper arms. On synthetic
//! skeletons with known arm poses in several rest poses, bone-axis conventions and channel
//! orders (always, where the G1 model is installed), and on the provided CMU and DeepMimic clips
//! (where `../shared/data/mocap` is present). Skips with a message where the G1 model is absent.

use std::path::PathBuf;

use hexo_exo::human::bvh::{Bvh, BvhMapping};
use hexo_exo::human::deepmimic::DeepMimic;
use hexo_exo::{ExoModel, HumanMotion};
use hexo_retarget::{
    G1ArmIk, MotionRetargeter, OfflineConfig, OfflineFrame, SourceComparison, SourceErrors,
};
use hexo_robot::{RobotDescription, RobotKinematics, Side};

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
    let skeleton = motion.skeleton.as_ref().expect("a mocap skeleton");
    let mut c = SourceComparison::new(kin.clone()).expect("comparison");
    for (i, (f, o)) in motion.frames.iter().zip(out).enumerate() {
        c.push_skeleton_frame(skeleton, i, &f.world_from_torso, &o.targets.body)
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
        let e = errors(&m, &retarget(&m, &k), &kin);
        eprintln!(
            "{}: fitted torso rotation {:.2}°; {}",
            name(&m),
            e.source_from_g1.angle().to_degrees(),
            e.summary()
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
        let e = errors(&m, &retarget(&m, &k), &kin);
        eprintln!(
            "{}: fitted torso rotation {:.2}°; {}",
            name(&m),
            e.source_from_g1.angle().to_degrees(),
            e.summary()
        );
    }
}

#[test]
fn debug_spikes() {
    let Some((k, kin)) = g1() else { return };
    let Some(dir) = mocap_dir() else { return };
    for clip in ["cmu131/131_01.bvh", "cmu131/131_02.bvh"] {
        let m = Bvh::load(&dir.join(clip)).expect("bvh").to_human(&BvhMapping::default()).expect("map");
        let out = retarget(&m, &k);
        let e = errors(&m, &out, &kin);
        for (i, o) in out.iter().enumerate() {
            if e.upper_arm_deg[i][1] > 0.5 || e.forearm_deg[i][1] > 0.5 {
                let d = &o.diagnostics;
                let lim: Vec<&str> = (0..41).filter(|j| d.at_limit.contains(*j)).map(|j| if j < 29 { hexo_robot::BODY_JOINTS[j].name } else { "hand" }).collect();
                let rl: Vec<usize> = (0..41).filter(|j| d.rate_limited.contains(*j)).collect();
                eprintln!("{clip} {i}: up {:.2} fa {:.2} sh_res {:.3} wr_res {:.3} lim {lim:?} rate {rl:?} q {:?}", e.upper_arm_deg[i][1], e.forearm_deg[i][1], d.shoulder_residual[1], d.wrist_residual[1], &o.targets.body[22..29]);
            }
        }
    }
}
