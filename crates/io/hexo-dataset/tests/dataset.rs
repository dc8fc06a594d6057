//! Conversion behaviour: resume after a kill, append, de-duplication, discarded and truncated
//! episodes, commands from poses, flags, the quality check.

mod common;

use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::{Duration, Instant};

use hexo_core::Time;
use hexo_dataset::Format;
use hexo_dataset::check::{CheckConfig, check_dataset, read_episode};
use hexo_dataset::convert::{ConvertOptions, NoProgress, Pipeline, convert};
use hexo_record::{
    EpisodeEvent, EpisodeEventKind, Record, RecordingWriter, Source as _, TestPatternSource,
    WriterOptions,
};

fn records(out: &Path) -> Vec<hexo_dataset::EpisodeRecord> {
    let mut v = Vec::new();
    for i in 0.. {
        let p = out.join(format!("meta/hexo/episodes/{i:06}.json"));
        if !p.exists() {
            break;
        }
        v.push(serde_json::from_slice(&std::fs::read(p).unwrap()).unwrap());
    }
    v
}

fn all_files(dir: &Path, out: &mut Vec<PathBuf>) {
    if let Ok(rd) = std::fs::read_dir(dir) {
        for e in rd {
            let p = e.unwrap().path();
            if p.is_dir() {
                all_files(&p, out);
            } else {
                out.push(p);
            }
        }
    }
}

/// Child mode: convert as told by HEXO_CHILD_CONVERT (recording|out|format) and exit.
#[test]
fn child_convert() {
    let Ok(spec) = std::env::var("HEXO_CHILD_CONVERT") else {
        return;
    };
    let parts: Vec<&str> = spec.split('|').collect();
    let format = match parts[2] {
        "lerobot-v3" => Format::LeRobotV3,
        "lerobot-v2.1" => Format::LeRobotV21,
        _ => Format::DexVlaHdf5,
    };
    common::run(
        &[PathBuf::from(parts[0])],
        Path::new(parts[1]),
        &common::options(format),
    );
}

/// The next recording is opened while the last episode of the one before is committed: a
/// recording that cannot be opened stops the conversion only after the ones before it are in.
#[test]
fn a_recording_that_cannot_be_opened_fails_after_the_ones_before_are_committed() {
    let dir = tempfile::tempdir().unwrap();
    let mut cfg = common::cfg(2, 0.5, 3);
    cfg.cameras = false;
    let good = common::make_recording(dir.path(), "good.mcap", cfg);
    let bad = dir.path().join("bad.mcap");
    std::fs::write(&bad, b"not a recording").unwrap();
    let out = dir.path().join("ds");
    let opts = common::options(Format::LeRobotV3);
    let err = convert(
        &[good.clone(), bad],
        &out,
        &opts,
        &Pipeline::default(),
        &mut NoProgress,
    )
    .unwrap_err();
    assert!(err.to_string().contains("bad.mcap"), "{err}");
    assert_eq!(
        records(&out).len(),
        2,
        "the first recording's episodes are committed"
    );
    let report = common::run(&[good], &out, &opts);
    assert_eq!(report.episodes, 2);
    assert_eq!(
        report.recordings[0].skipped, 2,
        "and skipped when run again"
    );
}

/// Kill -9 a conversion at varied moments, rerun it, and compare with an uninterrupted one:
/// same episodes, same values, no leftover or duplicated files.
#[test]
fn killed_conversion_resumes_without_corrupt_or_duplicate_episodes() {
    let with_video = common::ffmpeg_ok();
    let dir = tempfile::tempdir().unwrap();
    let mut cfg = common::cfg(4, 0.8, 21);
    cfg.cameras = with_video;
    let rec = common::make_recording(dir.path(), "rec.mcap", cfg);
    let formats: &[Format] = if cfg!(feature = "hdf5") {
        &[Format::LeRobotV3, Format::LeRobotV21, Format::DexVlaHdf5]
    } else {
        &[Format::LeRobotV3, Format::LeRobotV21]
    };
    for &format in formats {
        let reference = dir.path().join(format!("ref-{}", format.name()));
        common::run(&[rec.clone()], &reference, &common::options(format));
        let ref_eps = records(&reference);
        assert_eq!(ref_eps.len(), 4);
        let mut interrupted = 0;
        for (trial, delay_ms) in [0u64, 15, 40, 90, 160].into_iter().enumerate() {
            let out = dir.path().join(format!("killed-{}-{trial}", format.name()));
            let mut child = Command::new(std::env::current_exe().unwrap())
                .args([
                    "--exact",
                    "child_convert",
                    "--nocapture",
                    "--test-threads",
                    "1",
                ])
                .env(
                    "HEXO_CHILD_CONVERT",
                    format!("{}|{}|{}", rec.display(), out.display(), format.name()),
                )
                .spawn()
                .unwrap();
            // Wait until the child has committed something or is staging, then kill it.
            let started = Instant::now();
            while started.elapsed() < Duration::from_secs(60) {
                if out.join("meta/hexo/episodes/000000.json").exists()
                    || out.join(".hexo-staging").exists()
                {
                    break;
                }
                if child.try_wait().unwrap().is_some() {
                    break;
                }
                std::thread::sleep(Duration::from_millis(2));
            }
            std::thread::sleep(Duration::from_millis(delay_ms));
            let _ = child.kill();
            let _ = child.wait();
            let before = records(&out).len();
            if before < 4 {
                interrupted += 1;
            }
            // Rerun: resumes.
            let report = common::run(&[rec.clone()], &out, &common::options(format));
            assert_eq!(
                report.episodes,
                4,
                "{} trial {trial}: resumed to completion",
                format.name()
            );
            let eps = records(&out);
            assert_eq!(eps.len(), 4);
            let resumed_skips: usize = report.recordings.iter().map(|r| r.skipped).sum();
            assert_eq!(
                resumed_skips, before,
                "committed episodes are skipped, not redone"
            );
            for (a, b) in eps.iter().zip(&ref_eps) {
                assert_eq!(a.key, b.key);
                assert_eq!(a.length, b.length);
                assert_eq!(a.from_index, b.from_index);
                let da = read_episode(&out, format, a).unwrap();
                let db = read_episode(&reference, format, b).unwrap();
                assert_eq!(da.states, db.states);
                assert_eq!(da.actions, db.actions);
            }
            // No leftovers: every data/video/episode file is a committed one.
            let mut files = Vec::new();
            for sub in ["data", "videos", "teleop", "exo"] {
                all_files(&out.join(sub), &mut files);
            }
            let committed: std::collections::HashSet<PathBuf> = eps
                .iter()
                .flat_map(|e| e.files.iter().map(|f| out.join(f)))
                .collect();
            for f in &files {
                assert!(committed.contains(f), "leftover {}", f.display());
            }
            assert_eq!(files.len(), committed.len());
            assert!(!out.join(".hexo-staging").exists());
            if format == Format::LeRobotV3 {
                let info: serde_json::Value =
                    serde_json::from_slice(&std::fs::read(out.join("meta/info.json")).unwrap())
                        .unwrap();
                assert_eq!(info["total_episodes"], 4);
                assert_eq!(
                    info["total_frames"],
                    eps.iter().map(|e| e.length).sum::<usize>()
                );
            }
        }
        assert!(
            interrupted >= 2,
            "{}: only {interrupted} kills landed mid-conversion",
            format.name()
        );
    }
}

#[test]
fn append_adds_and_rerun_never_duplicates() {
    let dir = tempfile::tempdir().unwrap();
    let mut c = common::cfg(2, 0.5, 1);
    c.cameras = false;
    let a = common::make_recording(dir.path(), "a.mcap", c.clone());
    c.seed = 2;
    c.source = hexo_record::DataSource::Exo;
    let b = common::make_recording(dir.path(), "b.mcap", c);
    let out = dir.path().join("ds");
    let opts = common::options(Format::LeRobotV3);
    assert_eq!(common::run(&[a.clone()], &out, &opts).episodes, 2);
    // Another recording without --append is refused, naming the reason.
    let err = convert(
        &[b.clone()],
        &out,
        &opts,
        &Pipeline::default(),
        &mut NoProgress,
    )
    .unwrap_err();
    assert!(err.to_string().contains("--append"), "{err}");
    let append = ConvertOptions {
        append: true,
        ..opts.clone()
    };
    let r = common::run(&[b.clone()], &out, &append);
    assert_eq!(r.episodes, 4);
    // Both again: nothing new.
    let r = common::run(&[a, b], &out, &append);
    assert_eq!(r.episodes, 4);
    assert_eq!(r.recordings.iter().map(|x| x.skipped).sum::<usize>(), 4);
    let eps = records(&out);
    assert_eq!(
        eps.iter().map(|e| e.source.name()).collect::<Vec<_>>(),
        ["teleop", "teleop", "exo", "exo"]
    );
    // Contiguous global indices.
    for w in eps.windows(2) {
        assert_eq!(w[1].from_index, w[0].from_index + w[0].length);
    }
    // v3 episode table carries the source per episode.
    let t = hexo_dataset::parquet_io::read_batches(
        &out.join("meta/episodes/chunk-000/file-000.parquet"),
    )
    .unwrap();
    let src = t[0].column_by_name("source").unwrap();
    assert_eq!(src.len(), 4);
}

fn write_custom(path: &Path, f: impl Fn(&mut RecordingWriter)) {
    let mut c = common::cfg(1, 1.0, 0);
    c.cameras = false;
    let src = TestPatternSource::new(c);
    let mut w = RecordingWriter::create(
        path,
        &src.info(),
        src.calibration().as_ref(),
        &WriterOptions::default(),
    )
    .unwrap();
    f(&mut w);
    w.finish().unwrap();
}

#[test]
fn discarded_and_unfinished_episodes_are_dropped_and_frames_resample_exactly() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("custom.mcap");
    let mut c = common::cfg(1, 1.0, 0);
    c.cameras = false;
    let pattern = TestPatternSource::new(c);
    write_custom(&path, |w| {
        let ev = |t: f64, kind, episode| {
            Record::Episode(EpisodeEvent {
                stamp: Time::from_secs_f64(t),
                kind,
                episode,
                task: "wave".into(),
                success: true,
            })
        };
        // Targets at 100 Hz for 4 s, linear in time so interpolation is exact.
        for k in 0..=400 {
            let t = Time(k * 10_000_000);
            if k == 10 {
                w.write(&ev(0.1, EpisodeEventKind::Begin, 0)).unwrap();
            }
            if k == 110 {
                w.write(&ev(1.1, EpisodeEventKind::End, 0)).unwrap();
                w.write(&ev(1.1, EpisodeEventKind::Begin, 1)).unwrap();
            }
            if k == 150 {
                w.write(&ev(1.5, EpisodeEventKind::Discard, 1)).unwrap();
                w.write(&ev(1.5, EpisodeEventKind::Begin, 2)).unwrap();
            }
            if k == 200 {
                w.write(&ev(2.0, EpisodeEventKind::End, 2)).unwrap();
                w.write(&ev(2.5, EpisodeEventKind::Begin, 3)).unwrap();
            }
            let mut q = pattern.targets_at(Time::ZERO);
            q[15] = 0.1 * t.as_secs_f64();
            w.write(&Record::JointTargets(hexo_record::JointTargets {
                stamp: t,
                position: q,
                flags: if k == 50 {
                    hexo_record::flags::RETARGET_CLAMPED
                } else {
                    0
                },
            }))
            .unwrap();
        }
    });
    let out = dir.path().join("ds");
    let r = common::run(&[path], &out, &common::options(Format::LeRobotV3));
    assert_eq!(r.episodes, 2, "episode 1 discarded, episode 3 never ended");
    let rep = &r.recordings[0];
    assert_eq!(rep.dropped.len(), 2, "{:?}", rep.dropped);
    let eps = records(&out);
    assert_eq!(eps[0].length, 31);
    assert_eq!(eps[1].length, 16);
    let d = read_episode(&out, Format::LeRobotV3, &eps[0]).unwrap();
    for (k, a) in d.actions.iter().enumerate() {
        // kLeftShoulderPitch is action element 3; t = 0.1 + k/30.
        let t = 0.1 + k as f64 / 30.0;
        assert!((f64::from(a[3]) - 0.1 * t).abs() < 1e-6, "frame {k}");
        // No state in the recording: state = targets one frame earlier.
        assert!((f64::from(d.states[k][15]) - 0.1 * (t - 1.0 / 30.0).max(0.0)).abs() < 1e-6);
        // No base command or pose: zero velocity, default height.
        assert_eq!(a[29..32], [0.0, 0.0, 0.0]);
        assert!((a[32] - 0.74).abs() < 1e-6);
    }
    // The flag at t = 0.5 s lands in exactly one frame.
    assert_eq!(d.flags.iter().filter(|&&f| f != 0).count(), 1);
    let report = check_dataset(
        &out,
        &CheckConfig {
            plots: false,
            ..Default::default()
        },
        None,
    )
    .unwrap();
    assert_eq!(report.episodes[0].flagged_frames, 1);
    assert!(
        report.episodes[0]
            .notes
            .iter()
            .any(|n| n.contains("retarget_clamped"))
    );
}

#[test]
fn commands_come_from_poses_when_the_recording_has_none() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("walk.mcap");
    let mut c = common::cfg(1, 1.0, 0);
    c.cameras = false;
    let pattern = TestPatternSource::new(c);
    let (vx, wz) = (0.4, 0.3);
    write_custom(&path, |w| {
        w.write(&Record::Episode(EpisodeEvent {
            stamp: Time::from_secs_f64(0.5),
            kind: EpisodeEventKind::Begin,
            episode: 0,
            task: "walk".into(),
            success: false,
        }))
        .unwrap();
        for k in 0..=300 {
            let t = Time(k * 10_000_000);
            let s = t.as_secs_f64();
            // Walking forward along the heading while turning: an arc.
            let yaw = wz * s;
            let (x, y) = if wz.abs() > 0.0 {
                (vx / wz * yaw.sin(), vx / wz * (1.0 - yaw.cos()))
            } else {
                (vx * s, 0.0)
            };
            let z = 1.0 - 0.05 * s;
            w.write(&Record::Pose(hexo_core::msg::PoseStamped {
                stamp: t,
                pose: nalgebra::Isometry3::from_parts(
                    nalgebra::Translation3::new(x, y, z),
                    nalgebra::UnitQuaternion::from_euler_angles(0.0, 0.0, yaw),
                ),
            }))
            .unwrap();
            w.write(&Record::JointTargets(hexo_record::JointTargets {
                stamp: t,
                position: pattern.targets_at(t),
                flags: 0,
            }))
            .unwrap();
            if k == 250 {
                w.write(&Record::Episode(EpisodeEvent {
                    stamp: t,
                    kind: EpisodeEventKind::End,
                    episode: 0,
                    task: "walk".into(),
                    success: true,
                }))
                .unwrap();
            }
        }
    });
    let out = dir.path().join("ds");
    common::run(&[path], &out, &common::options(Format::LeRobotV3));
    let eps = records(&out);
    let d = read_episode(&out, Format::LeRobotV3, &eps[0]).unwrap();
    for (k, a) in d.actions.iter().enumerate().skip(5) {
        assert!(
            (f64::from(a[29]) - vx).abs() < 0.01,
            "vx at frame {k}: {}",
            a[29]
        );
        assert!(f64::from(a[30]).abs() < 0.02, "vy at frame {k}: {}", a[30]);
        assert!(
            (f64::from(a[31]) - wz).abs() < 0.01,
            "yaw rate at frame {k}: {}",
            a[31]
        );
        // Height: nominal + 0.7 * (z - z0), z dropping 5 cm/s from 1.0.
        let t = 0.5 + k as f64 / 30.0;
        assert!(
            (f64::from(a[32]) - (0.74 - 0.7 * 0.05 * t)).abs() < 0.005,
            "height at frame {k}: {}",
            a[32]
        );
    }
}

#[test]
fn truncated_recording_converts_up_to_the_damage() {
    let dir = tempfile::tempdir().unwrap();
    let mut c = common::cfg(4, 0.6, 5);
    c.cameras = false;
    let full = common::make_recording(dir.path(), "full.mcap", c);
    let bytes = std::fs::read(&full).unwrap();
    let cut = dir.path().join("cut.mcap");
    std::fs::write(&cut, &bytes[..bytes.len() * 6 / 10]).unwrap();
    let out = dir.path().join("ds");
    let r = common::run(&[cut], &out, &common::options(Format::LeRobotV3));
    let rep = &r.recordings[0];
    let damage = rep.damage.as_ref().expect("damage reported");
    assert!(
        damage.contains("cut.mcap") && damage.contains("byte"),
        "{damage}"
    );
    assert!(
        r.episodes >= 1 && r.episodes < 4,
        "complete episodes before the damage: {}",
        r.episodes
    );
    // The converted episodes equal those of the full recording.
    let out_full = dir.path().join("ds_full");
    common::run(&[full], &out_full, &common::options(Format::LeRobotV3));
    let (a, b) = (records(&out), records(&out_full));
    for (x, y) in a.iter().zip(&b) {
        assert_eq!(
            read_episode(&out, Format::LeRobotV3, x).unwrap().actions,
            read_episode(&out_full, Format::LeRobotV3, y)
                .unwrap()
                .actions
        );
    }
}

#[test]
fn check_reports_limit_velocity_and_jump_violations() {
    use hexo_dataset::check::{EpisodeData, check_episode};
    let n = 20;
    let mut d = EpisodeData {
        states: vec![[0.0; 41]; n],
        actions: vec![[0.0; 33]; n],
        flags: vec![0; n],
        timestamps: Some((0..n).map(|k| k as f32 / 30.0).collect()),
        frame_index: Some((0..n as i64).collect()),
    };
    for a in &mut d.actions {
        a[32] = 0.74;
    }
    for s in &mut d.states {
        s[3] = 0.3; // knee inside its limits
    }
    d.states[5][18] = 3.0; // left elbow above 2.0944
    d.actions[10][3] = 1.0; // jump of 1 rad in kLeftShoulderPitch (and back)
    d.states[15][0] = 1.5; // hip pitch step of 1.5 rad in one frame: 45 rad/s > 32
    d.timestamps.as_mut().unwrap()[12] += 0.01;
    let c = check_episode(
        &d,
        30,
        &CheckConfig {
            plots: false,
            ..Default::default()
        },
    );
    assert_eq!(c.limit_violations, 1);
    assert!(c.velocity_violations >= 2);
    assert_eq!(c.jumps, 2);
    assert_eq!(c.time_gaps, 2);
    assert!(
        c.notes.iter().any(|n| n.contains("kLeftElbow")),
        "{:?}",
        c.notes
    );
    let clean = check_episode(
        &EpisodeData {
            states: vec![[0.0; 41]; 3]
                .into_iter()
                .map(|mut s| {
                    s[3] = 0.3;
                    s
                })
                .collect(),
            actions: vec![[0.0; 33]; 3],
            flags: vec![0; 3],
            timestamps: None,
            frame_index: None,
        },
        30,
        &CheckConfig::default(),
    );
    assert!(clean.clean(), "{clean:?}");
}

#[test]
fn odometry_mode_picks_recorded_poses_or_refuses() {
    use hexo_dataset::convert::{OdometryMode, StageContext, stages};
    use hexo_record::{DataSource, RecordingInfo};
    let info = |odometry: Option<&str>| RecordingInfo {
        source: DataSource::Exo,
        simulated: true,
        robot_type: "Unitree_G1_Inspire".to_owned(),
        producer: "test".to_owned(),
        clock: "sim".to_owned(),
        odometry: odometry.map(str::to_owned),
    };
    let stage = |odometry: Option<&str>, mode: OdometryMode| {
        let info = info(odometry);
        let options = ConvertOptions {
            odometry: mode,
            ..Default::default()
        };
        let ctx = StageContext {
            path: Path::new("rec.mcap"),
            info: &info,
            calibration: None,
            options: &options,
        };
        stages::odometry(&ctx).map(|s| s.reads(hexo_record::topics::LIDAR))
    };
    // Online poses are used as they are: the stage reads no scans.
    assert!(!stage(Some("hexo-lio"), OdometryMode::Auto).unwrap());
    assert!(!stage(Some("hexo-lio"), OdometryMode::Recorded).unwrap());
    // `recorded` without online poses is refused, naming the file.
    let err = stage(None, OdometryMode::Recorded).unwrap_err().to_string();
    assert!(
        err.contains("rec.mcap") && err.contains("no online odometry"),
        "{err}"
    );
    // Without a LiDAR calibration there is nothing to run the odometry on.
    assert!(!stage(None, OdometryMode::Rerun).unwrap());
}

#[test]
fn probing_with_and_without_a_summary_finds_the_same_cameras() {
    let dir = tempfile::tempdir().unwrap();
    let with = common::make_recording(dir.path(), "cams.mcap", common::cfg(2, 0.6, 9));
    let mut c = common::cfg(2, 0.6, 9);
    c.cameras = false;
    let without = common::make_recording(dir.path(), "nocams.mcap", c);
    let opts = ConvertOptions::default();
    let probe = |p: &Path| hexo_dataset::convert::probe_layout(p, &opts).unwrap();
    let full = probe(&with);
    assert_eq!(full.cameras.len(), 3);
    assert!(
        full.cameras
            .iter()
            .all(|c| (c.width, c.height) == (common::W, common::H))
    );
    assert!(probe(&without).cameras.is_empty());
    // A file cut by a crash has no summary: it is read for its first seconds instead.
    for (src, name) in [(&with, "cams_cut.mcap"), (&without, "nocams_cut.mcap")] {
        let bytes = std::fs::read(src).unwrap();
        let cut = dir.path().join(name);
        std::fs::write(&cut, &bytes[..bytes.len() * 8 / 10]).unwrap();
        assert_eq!(probe(&cut), probe(src), "{name}");
    }
}

/// A stage that fails at its `n`-th exoskeleton frame.
struct FailAt(usize);

impl hexo_dataset::convert::Stage for FailAt {
    fn name(&self) -> &'static str {
        "fail-at"
    }
    fn process(
        &mut self,
        record: Record,
        out: &mut Vec<Record>,
    ) -> Result<(), hexo_dataset::DatasetError> {
        if matches!(record, Record::Exo(_) | Record::RobotState(_)) {
            if self.0 == 0 {
                return Err(hexo_dataset::DatasetError::Stage {
                    stage: "fail-at",
                    time: record.stamp(),
                    reason: "planned failure".to_owned(),
                });
            }
            self.0 -= 1;
        }
        out.push(record);
        Ok(())
    }
}

#[test]
fn a_failing_stage_on_either_thread_stops_the_conversion_with_its_error() {
    let dir = tempfile::tempdir().unwrap();
    let mut c = common::cfg(3, 0.6, 4);
    c.cameras = false;
    let rec = common::make_recording(dir.path(), "rec.mcap", c);
    // calibrate runs on the front-stages thread, commands on the converting one; a front stage
    // that never fails makes the converting thread fail while the front thread still runs, and
    // without one (this recording has nothing to calibrate) everything runs on one thread.
    let fail_at = |n: usize| -> hexo_dataset::convert::StageFactory {
        Box::new(move |_| Ok(Box::new(FailAt(n))))
    };
    for (case, failing_front, threaded) in [
        ("front", true, true),
        ("later-threaded", false, true),
        ("later-inline", false, false),
    ] {
        let mut pipeline = Pipeline::default();
        if failing_front {
            pipeline.calibrate = fail_at(40);
        } else {
            pipeline.commands = fail_at(40);
            if threaded {
                pipeline.calibrate = fail_at(usize::MAX);
            }
        }
        let out = dir.path().join(format!("ds_{case}"));
        let err = convert(
            std::slice::from_ref(&rec),
            &out,
            &ConvertOptions::default(),
            &pipeline,
            &mut NoProgress,
        )
        .map(|_| ())
        .expect_err("the stage fails");
        let msg = err.to_string();
        assert!(msg.contains("planned failure"), "{case}: {msg}");
    }
}

#[test]
fn a_dataset_gets_its_metadata_with_its_first_episode_or_at_finish() {
    let dir = tempfile::tempdir().unwrap();
    let layout = hexo_dataset::Layout {
        fps: 30,
        robot_type: "Unitree_G1_Inspire".to_owned(),
        cameras: vec![],
    };
    let out = dir.path().join("empty");
    let w = hexo_dataset::DatasetWriter::open(
        &out,
        Format::LeRobotV3,
        layout,
        hexo_dataset::WriterOptions::default(),
    )
    .unwrap();
    // Nothing committed yet: no metadata claims a dataset.
    assert!(!out.join("meta/info.json").exists());
    let summary = w.finish().unwrap();
    assert_eq!(summary.episodes, 0);
    let info: serde_json::Value =
        serde_json::from_slice(&std::fs::read(out.join("meta/info.json")).unwrap()).unwrap();
    assert_eq!(info["total_episodes"], 0);
    assert!(
        out.join("meta/episodes/chunk-000/file-000.parquet")
            .exists()
    );
}

#[test]
fn a_camera_image_that_does_not_decode_or_fit_fails_its_episode_and_the_next_one_commits() {
    if !common::ffmpeg_ok() {
        common::skip("ffmpeg with libsvtav1 not installed");
        return;
    }
    use std::sync::Arc;
    let dir = tempfile::tempdir().unwrap();
    let (w, h) = (64u32, 48u32);
    let layout = hexo_dataset::Layout {
        fps: 30,
        robot_type: "Unitree_G1_Inspire".to_owned(),
        cameras: vec![hexo_dataset::CameraLayout {
            camera: hexo_record::msg::Camera::Head,
            width: w,
            height: h,
        }],
    };
    let out = dir.path().join("ds");
    let mut writer = hexo_dataset::DatasetWriter::open(
        &out,
        Format::LeRobotV3,
        layout,
        hexo_dataset::WriterOptions::default(),
    )
    .unwrap();
    let jpeg = |w: u32, h: u32| {
        let rgb: Vec<u8> = (0..w * h * 3).map(|i| (i % 251) as u8).collect();
        Arc::new(hexo_record::jpeg::encode_jpeg(&rgb, w, h, 90).unwrap())
    };
    let frame = |img: Arc<Vec<u8>>, k: i64| hexo_dataset::Frame {
        state: [0.0; hexo_dataset::STATE_DIM],
        action: [0.0; hexo_dataset::ACTION_DIM],
        images: vec![img],
        flags: 0,
        source_time: Time::from_nanos(k * 33_333_333),
    };
    let meta = |n: u32| hexo_dataset::EpisodeMeta {
        key: format!("test:{n}"),
        task: "place the toy".to_owned(),
        source: hexo_record::DataSource::Exo,
        recording: "test.mcap".to_owned(),
        recording_episode: n,
        success: true,
        simulated: true,
    };
    let good = jpeg(w, h);
    // An image that is not a JPEG, then one of the wrong size: each fails its episode, by the
    // end of it at the latest (frames are decoded on the encoder's thread).
    for (n, bad) in [
        (0, Arc::new(b"not a jpeg at all".to_vec())),
        (1, jpeg(w / 2, h)),
    ] {
        writer.begin(meta(n)).unwrap();
        let mut res = Ok(());
        for k in 0..40 {
            let img = if k == 5 { bad.clone() } else { good.clone() };
            res = writer.push(&frame(img, k));
            if res.is_err() {
                break;
            }
        }
        let err = match res {
            Err(e) => e,
            Ok(()) => writer.end().unwrap_err(),
        };
        let msg = err.to_string();
        assert!(
            msg.starts_with("stage video at 0.166")
                && msg.contains("observation.images.head: ")
                && (n == 0 || msg.contains("a 32 × 48 image in a 64 × 48 stream")),
            "episode {n}: {msg}"
        );
        writer.abort();
    }
    writer.begin(meta(2)).unwrap();
    for k in 0..40 {
        writer.push(&frame(good.clone(), k)).unwrap();
    }
    assert_eq!(writer.end().unwrap(), Some(0));
    let summary = writer.finish().unwrap();
    assert_eq!((summary.episodes, summary.frames), (1, 40));
    let recs = records(&out);
    assert_eq!(recs.len(), 1);
    assert_eq!(recs[0].key, "test:2");
    let stats = &recs[0].stats["observation.images.head"];
    // Image statistics come from the encoder's thread: every one of the 40 frames is sampled.
    assert_eq!(stats.count, 40);
    assert!(
        stats.mean.iter().all(|&m| m > 0.1 && m < 0.9),
        "{:?}",
        stats.mean
    );
    assert!(
        out.join("videos/observation.images.head/chunk-000/file-000.mp4")
            .exists()
    );
}
