//! Record → convert → dataset, end to end on simulated episodes, against the ground truth:
//! the default pipeline (calibrate → retarget → odometry → commands) turns a PlaceToy recording
//! into a LeRobot v3.0 episode whose arm targets put the G1's arm segments where the human's
//! were and match an ideal retargeting of the true pose, and a Walk & PlaceToy recording into
//! base commands that follow the true torso motion. lerobot's own `LeRobotDataset` then reads
//! the episode (skipped without the lerobot venv, ffmpeg or EGL). Needs MuJoCo and the G1 model.
//!
//! Documented bounds (the figures of the default configuration are printed; see the report):
//! - arm segments (G1 FK of the targets vs the human): median < 2°, p95 < 5° per segment;
//! - arm joints vs the ideal retargeting of the truth: median < 0.02 rad, p95 < 0.06 rad;
//! - hand joints vs ideal: p95 < 0.05 rad;
//! - base commands while walking: vx RMS < 0.12 m/s, vy RMS < 0.08 m/s, yaw rate RMS < 0.15 rad/s,
//!   height RMS < 0.03 m; standing still: |v| median < 0.02 m/s.

mod common;

use std::path::{Path, PathBuf};
use std::process::Command;

use hexo_dataset::check::{CheckConfig, CollisionChecker, check_dataset, read_episode};
use hexo_dataset::convert::{ConvertOptions, NoProgress, OdometryMode, Pipeline, convert};
use hexo_dataset::layout::action_joint_indices;
use hexo_dataset::{EpisodeRecord, Format, STATE_DIM};
use hexo_record::{EpisodeEventKind, Record, RecordingReader};
use hexo_robot::{NUM_ACTIVE_JOINTS, Side};
use hexo_wearer::eval::{Accuracy, CommandTruth, Converted, evaluate, truth_exo_state};
use hexo_wearer::truth::read_truth;
use hexo_wearer::{TaskKind, World};

fn g1() -> Option<hexo_retarget::G1ArmIk> {
    match hexo_retarget::G1ArmIk::new() {
        Ok(k) => Some(k),
        Err(e) => {
            eprintln!("SKIPPED: the G1 model is not installed ({e}); run scripts/setup.sh");
            None
        }
    }
}

fn episode_record(ds: &Path, i: usize) -> EpisodeRecord {
    let p = ds.join(format!("meta/hexo/episodes/{i:06}.json"));
    serde_json::from_slice(&std::fs::read(p).expect("episode json")).expect("parse")
}

fn begin(recording: &Path) -> hexo_core::Time {
    for e in RecordingReader::open(recording).expect("open") {
        if let Record::Episode(ev) = e.expect("entry").record
            && ev.kind == EpisodeEventKind::Begin
        {
            return ev.stamp;
        }
    }
    panic!("no begin event");
}

fn accuracy(ds: &Path, recording: &Path, truth: &Path, ik: &hexo_retarget::G1ArmIk) -> Accuracy {
    let ep = episode_record(ds, 0);
    let data = read_episode(ds, Format::LeRobotV3, &ep).expect("episode");
    let t0 = begin(recording);
    let idx = action_joint_indices();
    let frames: Vec<Converted> = data
        .actions
        .iter()
        .zip(&data.states)
        .enumerate()
        .map(|(k, (a, s))| {
            let mut targets = [0.0; NUM_ACTIVE_JOINTS];
            for (t, v) in targets.iter_mut().zip(s) {
                *t = f64::from(*v);
            }
            for (j, &i) in idx.iter().enumerate() {
                targets[i] = f64::from(a[j]);
            }
            let n = idx.len();
            Converted {
                t: hexo_core::Time(t0.0 + k as i64 * 1_000_000_000 / 30),
                targets,
                base: [a[n], a[n + 1], a[n + 2], a[n + 3]].map(f64::from),
            }
        })
        .collect();
    let rows = read_truth(truth).expect("truth");
    let exo = hexo_exo::ExoModel::default_model().expect("exo");
    let mut rt = hexo_retarget::Retargeter::new(
        hexo_retarget::RetargetConfig::default(),
        &exo,
        hexo_retarget::G1ArmIk::new().expect("ik"),
    )
    .expect("retargeter");
    let fk = |side: Side, q: &[f64; 7]| {
        let s = ik.segments(side, q);
        [
            s.torso_from_upper_arm,
            s.torso_from_forearm,
            s.torso_from_hand,
        ]
    };
    let mut ideal =
        |row: &hexo_wearer::truth::TruthRow| rt.step(&truth_exo_state(&exo, row)).0.active();
    evaluate(
        &rows,
        &frames,
        &fk,
        Some(&mut ideal),
        &CommandTruth::default(),
    )
}

struct Replay<'m>(hexo_sim::collision::SelfCollision<'m>);

impl CollisionChecker for Replay<'_> {
    fn colliding_frames(&mut self, states: &[[f32; STATE_DIM]]) -> Result<Vec<usize>, String> {
        let mut out = Vec::new();
        for (i, s) in states.iter().enumerate() {
            let q: [f64; NUM_ACTIVE_JOINTS] = std::array::from_fn(|k| f64::from(s[k]));
            if !self.0.collisions(&q).map_err(|e| e.to_string())?.is_empty() {
                out.push(i);
            }
        }
        Ok(out)
    }
}

fn lerobot_python() -> Option<PathBuf> {
    let deps = std::env::var_os("HEXO_DEPS")
        .map(PathBuf::from)
        .unwrap_or_else(|| Path::new(env!("CARGO_MANIFEST_DIR")).join("../../../.deps"));
    let py = deps.join("lerobot-venv/bin/python");
    (py.exists() && deps.join("lerobot-venv/.complete").exists()).then_some(py)
}

#[test]
fn place_toy_converts_to_lerobot_and_matches_the_ground_truth() {
    let Some(ik) = g1() else { return };
    let world = World::new(&common::fast_config(false)).expect("world");
    let cameras = common::egl_ok(&world);
    let cfg = common::fast_config(cameras);
    let world = World::new(&cfg).expect("world");
    let dir = tempfile::tempdir().expect("tmp");
    let ep = common::record_one(&world, &cfg, TaskKind::PlaceToy, 21, 0, dir.path());
    let ds = dir.path().join("ds");
    let report = convert(
        std::slice::from_ref(&ep.recording),
        &ds,
        &ConvertOptions::default(),
        &Pipeline::default(),
        &mut NoProgress,
    )
    .expect("convert");
    assert_eq!(report.episodes, 1, "{report:?}");
    let r = &report.recordings[0];
    assert!(r.dropped.is_empty() && r.damage.is_none(), "{r:?}");
    let s = hexo_wearer::Script::new(ep.params.clone(), &cfg, &world.layout, &world.arms)
        .expect("script");
    let want_frames = ((s.t_end - s.t_begin) * 30.0).floor() as usize + 1;
    assert!(
        report.frames.abs_diff(want_frames) <= 1,
        "{} frames, expected {want_frames}",
        report.frames
    );

    let acc = accuracy(&ds, &ep.recording, &ep.truth, &ik);
    eprintln!(
        "PlaceToy accuracy: {}",
        serde_json::to_string_pretty(&acc).expect("json")
    );
    assert_eq!(acc.frames, report.frames);
    for (name, st) in [
        ("upper arm", acc.upper_arm_deg),
        ("forearm", acc.forearm_deg),
        ("hand", acc.hand_deg),
    ] {
        assert!(st.median < 2.0 && st.p95 < 5.0, "{name}: {st:?}");
    }
    assert!(
        acc.arm_joint_rad.median < 0.02 && acc.arm_joint_rad.p95 < 0.06,
        "{:?}",
        acc.arm_joint_rad
    );
    assert!(acc.hand_joint_rad.p95 < 0.05, "{:?}", acc.hand_joint_rad);
    // Standing still: the odometry's commands say so.
    assert!(
        acc.vx.median < 0.02 && acc.vy.median < 0.02,
        "{:?} {:?}",
        acc.vx,
        acc.vy
    );
    assert!(acc.height.p95 < 0.02, "{:?}", acc.height);

    // The quality report: within limits, no jumps or gaps, no self-collision of the G1.
    let robot = hexo_sim::SimModel::robot_default(&hexo_robot::SceneConfig {
        render_meshes: hexo_robot::RenderMeshes::None,
        ..Default::default()
    })
    .expect("robot scene");
    let mut replay = Replay(hexo_sim::collision::SelfCollision::new(&robot).expect("replay"));
    let check = check_dataset(
        &ds,
        &CheckConfig {
            plots: false,
            ..Default::default()
        },
        Some(&mut replay),
    )
    .expect("check");
    let e = &check.episodes[0];
    eprintln!("{}", check.table());
    assert_eq!(e.limit_violations, 0, "{:?}", e.notes);
    assert_eq!(e.time_gaps, 0, "{:?}", e.notes);
    assert_eq!(e.jumps, 0, "{:?}", e.notes);
    assert_eq!(e.self_collisions, Some(0), "{:?}", e.notes);

    // lerobot reads it, values as written.
    if !cameras {
        return;
    }
    let Some(py) = lerobot_python() else {
        eprintln!("SKIPPED lerobot part: venv not installed at $HEXO_DEPS/lerobot-venv");
        return;
    };
    let dump = dir.path().join("dump");
    let script = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../../io/hexo-dataset/tests/py/lerobot_read.py"
    );
    let o = Command::new(&py)
        .arg(script)
        .arg(&ds)
        .arg(&dump)
        .output()
        .expect("python");
    assert!(
        o.status.success(),
        "lerobot failed:\n{}\n{}",
        String::from_utf8_lossy(&o.stdout),
        String::from_utf8_lossy(&o.stderr)
    );
    let res: serde_json::Value =
        serde_json::from_slice(&std::fs::read(dump.join("result.json")).expect("result"))
            .expect("json");
    assert_eq!(res["len"].as_u64().expect("len") as usize, report.frames);
    assert_eq!(res["num_episodes"], 1);
    assert_eq!(res["video_keys"].as_array().expect("keys").len(), 3);
    let ours = read_episode(&ds, Format::LeRobotV3, &episode_record(&ds, 0)).expect("episode");
    for (k, f) in res["frames"].as_array().expect("frames").iter().enumerate() {
        assert_eq!(f["task"], TaskKind::PlaceToy.text());
        for (i, v) in f["action"].as_array().expect("action").iter().enumerate() {
            assert_eq!(
                v.as_f64().expect("f") as f32,
                ours.actions[k][i],
                "action {i} frame {k}"
            );
        }
        for (i, v) in f["state"].as_array().expect("state").iter().enumerate() {
            assert_eq!(
                v.as_f64().expect("f") as f32,
                ours.states[k][i],
                "state {i} frame {k}"
            );
        }
    }
}

#[test]
fn walk_place_toy_commands_follow_the_torso() {
    let Some(ik) = g1() else { return };
    let cfg = common::fast_config(false);
    let world = World::new(&cfg).expect("world");
    let dir = tempfile::tempdir().expect("tmp");
    // Recorded as the exoskeleton's computer does: the LiDAR odometry runs live and its poses
    // go into the recording.
    let ep =
        common::record_one_online_odometry(&world, &cfg, TaskKind::WalkPlaceToy, 2, 0, dir.path());
    let reader = RecordingReader::open(&ep.recording).expect("open");
    assert_eq!(
        reader.info().and_then(|i| i.odometry.clone()).as_deref(),
        Some(hexo_dataset::convert::stages::LiveOdometry::LABEL)
    );
    assert!(
        ep.messages.get("/odometry/pose").copied().unwrap_or(0) > 50,
        "{:?}",
        ep.messages
    );
    let ds = dir.path().join("ds");
    let report = convert(
        std::slice::from_ref(&ep.recording),
        &ds,
        &ConvertOptions::default(),
        &Pipeline::default(),
        &mut NoProgress,
    )
    .expect("convert");
    assert_eq!(report.episodes, 1, "{report:?}");
    // Conversion with the recorded poses (the default) gives exactly what running the odometry
    // again in conversion gives.
    let rerun_ds = dir.path().join("ds_rerun");
    let rerun = convert(
        std::slice::from_ref(&ep.recording),
        &rerun_ds,
        &ConvertOptions {
            odometry: OdometryMode::Rerun,
            ..Default::default()
        },
        &Pipeline::default(),
        &mut NoProgress,
    )
    .expect("convert, odometry rerun");
    assert_eq!(rerun.episodes, 1, "{rerun:?}");
    let a = read_episode(&ds, Format::LeRobotV3, &episode_record(&ds, 0)).expect("episode");
    let b =
        read_episode(&rerun_ds, Format::LeRobotV3, &episode_record(&rerun_ds, 0)).expect("episode");
    assert_eq!(a.actions.len(), b.actions.len());
    assert!(
        a.actions == b.actions,
        "recorded vs rerun odometry actions differ"
    );
    let acc = accuracy(&ds, &ep.recording, &ep.truth, &ik);
    eprintln!(
        "Walk & PlaceToy accuracy: {}",
        serde_json::to_string_pretty(&acc).expect("json")
    );
    let walk = ep.params.walk.expect("walk");
    assert!(
        acc.max_speed > 0.8 * walk.speed,
        "{} vs {}",
        acc.max_speed,
        walk.speed
    );
    assert!(acc.vx.rms < 0.12, "{:?}", acc.vx);
    assert!(acc.vy.rms < 0.08, "{:?}", acc.vy);
    assert!(acc.yaw_rate.rms < 0.15, "{:?}", acc.yaw_rate);
    assert!(acc.height.rms < 0.03, "{:?}", acc.height);
    assert!(acc.arm_joint_rad.median < 0.02, "{:?}", acc.arm_joint_rad);
}
