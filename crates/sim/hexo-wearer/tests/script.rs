//! The scripted tasks: every drawn episode is performable (targets in reach), starts in the
//! exoskeleton's exact home pose, moves smoothly, grasps the toy with the hand, ends with the toy
//! in the tray, and (Walk & PlaceToy) walks the drawn distance to the table.

use hexo_exo::ExoModel;
use hexo_robot::Side;
use hexo_wearer::body::ArmGeometry;
use hexo_wearer::script::Phase;
use hexo_wearer::world::Layout;
use hexo_wearer::{EpisodeParams, Script, TaskKind, WearerConfig};
use nalgebra::Vector3;

fn setup() -> (WearerConfig, Layout, ArmGeometry) {
    let cfg = WearerConfig::default();
    let arms = ArmGeometry::from_exo(&ExoModel::default_model().expect("model")).expect("arms");
    (cfg, Layout::place_toy().expect("layout"), arms)
}

#[test]
fn every_drawn_episode_is_performable_and_ends_with_the_toy_in_the_tray() {
    let (cfg, layout, arms) = setup();
    let mut sides = [0; 2];
    for task in [TaskKind::PlaceToy, TaskKind::WalkPlaceToy] {
        for i in 0..150 {
            let p = EpisodeParams::draw(&cfg, &layout, task, 11, i).expect("draw");
            sides[usize::from(p.side == hexo_wearer::script::ArmSide::Right)] += 1;
            let s = Script::new(p.clone(), &cfg, &layout, &arms)
                .unwrap_or_else(|e| panic!("{task:?} episode {i}: {e}"));
            let end = s.state(s.duration);
            let toy = end.toy.translation.vector;
            let [tx, ty] = layout.tray_center;
            let [hx, hy] = layout.tray_half;
            assert!(
                (toy.x - tx).abs() < hx && (toy.y - ty).abs() < hy,
                "{task:?} {i}: toy at {toy} not in the tray"
            );
            assert!((toy.z - (layout.table_height + 0.008 + p.toy_half_height)).abs() < 1e-9);
            // The grasp point is on the toy when the hand closes.
            let (t_attach, t_release) = s.grasp_times();
            let side = p.side.side();
            let hand = s.world_from_hand(side, t_attach);
            let g = hand * cfg.body.grasp_point(side);
            let toy0 = s.state(t_attach - 0.05).toy.translation.vector;
            assert!(
                (g.coords - toy0).norm() < 0.01,
                "{task:?} {i}: grasp point {g} vs toy {toy0}"
            );
            assert!(s.state(0.5 * (t_attach + t_release)).holding);
            assert_eq!(s.phase(0.1), Phase::Home);
            assert_eq!(s.phase(s.t_end + 0.01), Phase::Done);
        }
    }
    assert!(
        sides[0] > 100 && sides[1] > 100,
        "left/right both drawn: {sides:?}"
    );
}

#[test]
fn recordings_start_in_the_exoskeleton_home_pose() {
    let (cfg, layout, arms) = setup();
    let s = Script::new(
        EpisodeParams::draw(&cfg, &layout, TaskKind::PlaceToy, 0, 0).expect("draw"),
        &cfg,
        &layout,
        &arms,
    )
    .expect("script");
    for t in [0.0, 0.5, s.home_end - 0.01] {
        let st = s.state(t);
        for a in &st.arms {
            assert!(a.torso_from_upper_arm.angle() < 1e-9, "upper arm at {t}");
            assert!((a.elbow_flexion - std::f64::consts::FRAC_PI_2).abs() < 1e-9);
            assert!(a.forearm_from_hand.angle() < 1e-12);
            assert!(a.gh_offset.norm() < 1e-12);
            assert!(a.hand.flexion.iter().all(|f| f.abs() < 1e-12));
        }
        assert_eq!(st.phase, Phase::Home);
    }
}

#[test]
fn motion_is_smooth_at_the_exoskeleton_rate() {
    let (cfg, layout, arms) = setup();
    for task in [TaskKind::PlaceToy, TaskKind::WalkPlaceToy] {
        let s = Script::new(
            EpisodeParams::draw(&cfg, &layout, task, 4, 2).expect("draw"),
            &cfg,
            &layout,
            &arms,
        )
        .expect("script");
        let dt = 0.01;
        let mut prev = s.state(0.0);
        let mut t = dt;
        while t < s.duration {
            let st = s.state(t);
            for k in 0..2 {
                let (a, b) = (&prev.arms[k], &st.arms[k]);
                // < 5 rad/s on any segment (fast human reaching peaks at a few rad/s).
                assert!(
                    a.torso_from_upper_arm.angle_to(&b.torso_from_upper_arm) < 0.05,
                    "{task:?} upper arm at {t}"
                );
                assert!(
                    (a.elbow_flexion - b.elbow_flexion).abs() < 0.05,
                    "{task:?} elbow at {t}"
                );
                assert!(
                    a.forearm_from_hand.angle_to(&b.forearm_from_hand) < 0.05,
                    "{task:?} wrist at {t}"
                );
            }
            let dp =
                st.world_from_torso.translation.vector - prev.world_from_torso.translation.vector;
            assert!(dp.norm() < 0.015, "{task:?} torso jumped {dp} at {t}");
            let toy = |x: &hexo_wearer::WearerState| x.toy.translation.vector;
            assert!(
                (toy(&st) - toy(&prev)).norm() < 0.03,
                "{task:?} toy jumped at {t}"
            );
            prev = st;
            t += dt;
        }
    }
}

#[test]
fn the_walk_ends_at_the_table() {
    let (cfg, layout, arms) = setup();
    for i in 0..10 {
        let p = EpisodeParams::draw(&cfg, &layout, TaskKind::WalkPlaceToy, 9, i).expect("draw");
        let w = p.walk.expect("walk");
        let s = Script::new(p.clone(), &cfg, &layout, &arms).expect("script");
        let (a, b) = s.walk_span().expect("span");
        let start = s.state(a - 0.1).world_from_torso.translation.vector;
        let stop = s.state(b + 0.1).world_from_torso.translation.vector;
        assert!((start.xy() - Vector3::new(w.start[0], w.start[1], 0.0).xy()).norm() < 1e-9);
        // Gait sway and bob fade out with the walk: the pelvis stops at the stand point.
        assert!(
            (stop.x - p.stand[0]).abs() < 0.01 && (stop.y - p.stand[1]).abs() < 0.01,
            "{stop} vs {:?}",
            p.stand
        );
        assert!(((stop - start).xy().norm() - w.distance).abs() < 0.01);
        // Walking speed as drawn, in the middle of the walk.
        let k = s.carrier.torso(0.5 * (a + b));
        assert!(
            (k.velocity.xy().norm() - w.speed).abs() < 0.25 * w.speed,
            "{}",
            k.velocity
        );
        // The hands do the task after the walk.
        let (t_attach, _) = s.grasp_times();
        assert!(t_attach > b);
        let _ = Side::Left;
    }
}

#[test]
fn the_wearer_and_the_robot_draw_the_same_episode() {
    // One task description, one draw: exo episode k of seed s and robot trial k of seed s are
    // the same episode (toy, side, pose, tempo, stand, walk), with the task's instruction.
    let (cfg, layout, _) = setup();
    let lib = hexo_tasks::Library::builtin().expect("library");
    for task in [TaskKind::PlaceToy, TaskKind::WalkPlaceToy] {
        let desc = lib.task(task.name()).expect("task");
        assert_eq!(task.text(), desc.instruction);
        let scene = lib.scene(&desc.scene).expect("scene");
        let objs = lib
            .object_set(desc, hexo_tasks::desc::ObjectSet::Train)
            .expect("objects");
        for k in 0..20 {
            let p = EpisodeParams::draw(&cfg, &layout, task, 5, k).expect("draw");
            let (s, _) = hexo_tasks::TaskSample::draw(desc, scene, &objs, 5, k);
            assert_eq!(p.seed, s.seed);
            assert_eq!(p.toy, s.object);
            assert_eq!(p.side.side(), s.side);
            assert_eq!(
                (p.toy_xy, p.toy_yaw, p.speed),
                (s.object_xy, s.object_yaw, s.speed)
            );
            assert_eq!((p.stand, p.stand_yaw), (s.stand, s.stand_yaw));
            assert_eq!(p.walk.map(|w| w.start), s.walk.map(|w| w.start));
        }
    }
}
