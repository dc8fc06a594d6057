//! The robot side on MuJoCo: the kinematic lower body, success on real physics, the expert.
//! Skipped (with a note) when the G1 model is not installed; `HEXO_REQUIRE_ASSETS=1` fails then.

use hexo_tasks::desc::ObjectSet;
use hexo_tasks::eval::{EvalConfig, run_trial};
use hexo_tasks::robot::{
    BaseCommand, KinematicLowerBody, RobotTaskModel, RobotTrial, STAND_HEIGHT, UpperCommand,
};
use hexo_tasks::success::Verdict;
use hexo_tasks::{Library, TaskSample};

fn model() -> Option<RobotTaskModel> {
    let lib = Library::builtin().expect("builtin");
    match RobotTaskModel::new(lib, "place_toy", ObjectSet::Train) {
        Ok(m) => Some(m),
        Err(e) => {
            assert!(
                std::env::var_os("HEXO_REQUIRE_ASSETS").is_none(),
                "robot model required: {e}"
            );
            eprintln!("SKIPPED: no robot model ({e}); run scripts/setup.sh");
            None
        }
    }
}

fn sample(m: &RobotTaskModel, seed: u64, index: u32) -> TaskSample {
    let objs: Vec<_> = m.objects.iter().collect();
    TaskSample::draw(&m.task, &m.scene, &objs, seed, index).0
}

#[test]
fn kinematic_pelvis_follows_the_command_exactly_and_the_toy_rests_on_the_table() {
    let Some(m) = model() else { return };
    let s = sample(&m, 1, 0);
    let mut trial =
        RobotTrial::new(&m, s.clone(), Box::new(KinematicLowerBody::standing())).expect("trial");
    let rest = UpperCommand::rest();
    let start = trial.privileged();
    // Stand for 1 s: the toy stays where it was put, the arms hold their rest pose.
    for _ in 0..200 {
        assert_eq!(
            trial
                .step(&BaseCommand::stand(STAND_HEIGHT), &rest)
                .expect("step"),
            Verdict::Pending
        );
    }
    let p = trial.privileged();
    let d = p.world_from_object.translation.vector - start.world_from_object.translation.vector;
    assert!(d.norm() < 2e-3, "toy moved {d}");
    assert!(!p.touching[0] && !p.touching[1]);
    let q = trial.data.body_q().expect("q");
    for (i, want) in rest.body.iter().enumerate().skip(15) {
        assert!((q[i] - want).abs() < 0.05, "joint {i}: {} vs {want}", q[i]);
    }
    // Back away at 0.2 m/s for 1 s while turning at 0.1 rad/s: exactly where the command says.
    let cmd = BaseCommand {
        vx: -0.2,
        vy: 0.0,
        yaw_rate: 0.1,
        height: STAND_HEIGHT,
    };
    for _ in 0..200 {
        let _ = trial.step(&cmd, &rest).expect("step");
    }
    let a = start.world_from_pelvis;
    let b = trial.privileged().world_from_pelvis;
    let (_, _, ya) = a.rotation.euler_angles();
    let (_, _, yb) = b.rotation.euler_angles();
    // Exact up to the last step's integration, which reaction forces of the arms perturb by
    // ~1e-5 before the next step's write puts the pelvis back on the commanded path.
    assert!((yb - ya - 0.1).abs() < 1e-4, "yaw {}", yb - ya);
    let dist = (b.translation.vector - a.translation.vector).xy().norm();
    assert!((dist - 0.2).abs() < 2e-3, "moved {dist}");
    assert!((b.translation.z - STAND_HEIGHT).abs() < 1e-4);
}

#[test]
fn a_toy_dropped_into_the_tray_succeeds_and_one_on_the_table_does_not() {
    let Some(m) = model() else { return };
    for (into_tray, want) in [(true, Verdict::Success), (false, Verdict::Pending)] {
        let mut s = sample(&m, 2, 0);
        if into_tray {
            s.object_xy = m.tray.center;
        }
        let mut trial =
            RobotTrial::new(&m, s, Box::new(KinematicLowerBody::standing())).expect("trial");
        // Drop it from 3 cm above where it rests.
        let a = m.ids.object_qpos[trial.object];
        let floor = if into_tray {
            m.tray.floor_z
        } else {
            m.scene.table.height
        };
        trial.data.mj.qpos_mut()[a + 2] = floor + m.objects[trial.object].half_height + 0.03;
        let mut v = Verdict::Pending;
        for _ in 0..400 {
            v = trial
                .step(&BaseCommand::stand(STAND_HEIGHT), &UpperCommand::rest())
                .expect("step");
            if v != Verdict::Pending {
                break;
            }
        }
        assert_eq!(v, want, "into the tray: {into_tray}");
        if into_tray {
            let t = trial.detector.decided_at.expect("decided");
            assert!(t > 0.5 && t < 1.5, "decided at {t}");
        }
    }
}

#[test]
fn the_expert_places_the_toy_on_fixed_seeds_and_trials_are_deterministic() {
    let Some(m) = model() else { return };
    // One trial per toy (the expert's measured rate is ~60 %, `hexo task eval`; these seeds
    // pin that grasping, carrying and placing work end to end).
    for (seed, k, toy) in [
        (3, 0, "toy_cylinder"),
        (3, 9, "toy_cube"),
        (4, 11, "toy_duck"),
    ] {
        let cfg = EvalConfig {
            seed,
            ..EvalConfig::default()
        };
        let r = run_trial(&m, &cfg, k).expect("trial");
        eprintln!(
            "trial {k}: {} {} {:?} at {:.2} s, {:?}",
            r.object, r.side, r.verdict, r.time_s, r.expert
        );
        assert_eq!(r.object, toy);
        assert_eq!(r.verdict, Verdict::Success, "trial {k}: {r:?}");
        assert!(
            r.expert.transported,
            "placed by the hand, not pushed in: {r:?}"
        );
        if k == 0 {
            let again = run_trial(&m, &cfg, k).expect("trial");
            assert_eq!(r.verdict, again.verdict);
            assert_eq!(
                r.time_s.to_bits(),
                again.time_s.to_bits(),
                "same seed, same outcome"
            );
            assert_eq!(r.expert, again.expert);
        }
    }
}
