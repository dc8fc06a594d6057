//! The wearer's recordings: deterministic given the seed, readable by hexo-record's reader with
//! every stream at its rate, and their exoskeleton frames decode back to the human poses the
//! ground truth holds (through a home-pose capture of the recording's own start, as on
//! hardware). Needs MuJoCo (scripts/setup.sh); the camera checks also need EGL.

mod common;

use std::collections::BTreeMap;

use hexo_core::Time;
use hexo_dataset::convert::stages::{calibrated_frame, calibrated_view, device_frame};
use hexo_exo::{Calibration, DecoderConfig, ExoDecoder, ExoModel, HomeCapture};
use hexo_record::{Camera, EpisodeEventKind, Record, RecordingReader, topics};
use hexo_robot::Side;
use hexo_wearer::TaskKind;
use hexo_wearer::World;
use hexo_wearer::truth::{nearest, read_truth};

#[test]
fn same_seed_same_bytes_other_seed_other_episode() {
    let cfg = common::fast_config(false);
    let world = World::new(&cfg).expect("world");
    let dir = tempfile::tempdir().expect("tmp");
    let (a, b, c) = (
        dir.path().join("a"),
        dir.path().join("b"),
        dir.path().join("c"),
    );
    for d in [&a, &b, &c] {
        std::fs::create_dir_all(d).expect("mkdir");
    }
    let ea = common::record_one(&world, &cfg, TaskKind::PlaceToy, 7, 0, &a);
    let eb = common::record_one(&world, &cfg, TaskKind::PlaceToy, 7, 0, &b);
    let ec = common::record_one(&world, &cfg, TaskKind::PlaceToy, 8, 0, &c);
    let bytes = |p: &std::path::Path| std::fs::read(p).expect("read");
    assert_eq!(
        bytes(&ea.recording),
        bytes(&eb.recording),
        "same seed, same recording"
    );
    assert_eq!(
        bytes(&ea.truth),
        bytes(&eb.truth),
        "same seed, same ground truth"
    );
    assert_ne!(bytes(&ea.recording), bytes(&ec.recording));
    assert_ne!(ea.params, ec.params);
}

#[test]
fn camera_images_are_deterministic_and_not_blank() {
    let cfg = common::fast_config(true);
    let world = World::new(&cfg).expect("world");
    if !common::egl_ok(&world) {
        return;
    }
    let mut rig = hexo_wearer::Rig::new(&world, &cfg).expect("rig");
    let params = hexo_wearer::EpisodeParams::draw(&cfg, &world.layout, TaskKind::PlaceToy, 3, 0)
        .expect("draw");
    let script =
        hexo_wearer::Script::new(params, &cfg, &world.layout, &world.arms).expect("script");
    let (t_grasp, _) = script.grasp_times();
    let state = script.state(t_grasp);
    for cam in Camera::ALL {
        let (w, h, a) = rig.render(&state, cam).expect("render");
        let (_, _, b) = rig.render(&state, cam).expect("render");
        assert_eq!((w, h), (128, 96));
        assert_eq!(a, b, "{cam:?}: same state, same image");
        let mean = a.iter().map(|&v| f64::from(v)).sum::<f64>() / a.len() as f64;
        let var = a
            .iter()
            .map(|&v| (f64::from(v) - mean).powi(2))
            .sum::<f64>()
            / a.len() as f64;
        assert!(
            var.sqrt() > 8.0,
            "{cam:?}: blank image (std {:.1})",
            var.sqrt()
        );
    }
    // The head camera moves with the head: a different head pose, a different image.
    let later = script.state(script.t_end);
    let (_, _, a) = rig.render(&state, Camera::Head).expect("render");
    let (_, _, b) = rig.render(&later, Camera::Head).expect("render");
    assert_ne!(a, b);
}

#[test]
fn recording_opens_with_every_stream_at_its_rate() {
    let cfg = common::fast_config(false);
    let world = World::new(&cfg).expect("world");
    let dir = tempfile::tempdir().expect("tmp");
    let ep = common::record_one(&world, &cfg, TaskKind::WalkPlaceToy, 1, 0, dir.path());
    let reader = RecordingReader::open(&ep.recording).expect("open");
    let info = reader.info().expect("info").clone();
    assert_eq!(info.source, hexo_record::DataSource::Exo);
    assert!(info.simulated);
    let cal = reader.calibration().expect("calibration").clone();
    assert!(cal.extra.contains_key("exo") && cal.extra.contains_key("wearer"));
    assert!(cal.transforms.contains_key("torso_from_lidar"));
    assert_eq!(cal.exo_encoder_names.len(), 6, "5 exo coordinates + elbow");
    let mut counts: BTreeMap<&str, u64> = BTreeMap::new();
    let mut last = Time(i64::MIN);
    let mut events = Vec::new();
    for e in reader {
        let e = e.expect("entry");
        assert!(e.log_time >= last, "time order");
        last = e.log_time;
        *counts.entry(e.record.topic()).or_default() += 1;
        if let Record::Episode(ev) = &e.record {
            events.push((ev.kind, ev.stamp, ev.task.clone()));
        }
        if let Record::Exo(f) = &e.record {
            for a in &f.arms {
                assert_eq!(a.encoders.len(), 6);
                assert!(a.encoder_valid.iter().all(|v| *v));
                assert!(a.forearm_imu.is_some() && a.glove_imu.is_some());
                assert_eq!(a.fingers.len(), 11);
            }
        }
    }
    let s = ep.seconds;
    let rate = |topic: &str| counts.get(topic).copied().unwrap_or(0) as f64 / s;
    assert!((rate(topics::EXO) - 100.0).abs() < 2.0, "{counts:?}");
    assert!((rate(topics::LIDAR_IMU) - 200.0).abs() < 3.0, "{counts:?}");
    assert!((rate(topics::LIDAR) - 10.0).abs() < 0.5, "{counts:?}");
    assert_eq!(events.len(), 2);
    assert_eq!(events[0].0, EpisodeEventKind::Begin);
    assert_eq!(events[1].0, EpisodeEventKind::End);
    assert_eq!(events[0].2, TaskKind::WalkPlaceToy.text());
    assert!(events[1].1.as_secs_f64() < s);
    assert_eq!(
        ep.messages.values().sum::<u64>(),
        counts.values().sum::<u64>()
    );
}

fn angle_deg(a: &nalgebra::UnitQuaternion<f64>, b: &nalgebra::UnitQuaternion<f64>) -> f64 {
    a.angle_to(b).to_degrees()
}

#[test]
fn exoskeleton_frames_decode_back_to_the_human_pose() {
    let cfg = common::fast_config(false);
    let world = World::new(&cfg).expect("world");
    let dir = tempfile::tempdir().expect("tmp");
    let ep = common::record_one(&world, &cfg, TaskKind::PlaceToy, 5, 0, dir.path());
    let truth = read_truth(&ep.truth).expect("truth");
    let model = ExoModel::default_model().expect("model");
    let reader = RecordingReader::open(&ep.recording).expect("open");
    let extra = reader.calibration().expect("cal").extra["exo"].clone();
    let begin = Time(extra["home"]["begin_ns"].as_i64().expect("begin"));
    let end = Time(extra["home"]["end_ns"].as_i64().expect("end"));
    let frames: Vec<hexo_record::ExoFrame> = reader
        .filter_map(|e| match e.expect("entry").record {
            Record::Exo(f) => Some(f),
            _ => None,
        })
        .collect();
    // Home capture over the recording's own home window, as on hardware.
    let mut capture = HomeCapture::new(&model);
    for f in frames.iter().filter(|f| f.stamp >= begin && f.stamp <= end) {
        capture
            .push(&model, &device_frame(&model, f).expect("frame"))
            .expect("push");
    }
    assert!(capture.frames() > 50);
    let cal = capture
        .finish(&model, &Calibration::nominal(&model))
        .expect("calibration");
    let mut decoder =
        ExoDecoder::new(model.clone(), cal.clone(), DecoderConfig::default()).expect("dec");
    // The calibrate stage's calibrated frames through the identity view decode to the same.
    let view = calibrated_view(&model).expect("view");
    let mut via_stage = ExoDecoder::new(
        view.clone(),
        Calibration::nominal(&view),
        DecoderConfig::default(),
    )
    .expect("dec");
    let (mut upper, mut elbow, mut wrist, mut glove, mut stage) =
        (0.0_f64, 0.0_f64, 0.0_f64, 0.0_f64, 0.0_f64);
    let mut n = 0;
    for f in frames.iter().filter(|f| f.stamp > end) {
        let state = decoder
            .decode(&device_frame(&model, f).expect("frame"))
            .expect("decode");
        let cf = calibrated_frame(&model, &cal, f.clone());
        let s2 = via_stage
            .decode(&device_frame(&view, &cf).expect("frame"))
            .expect("decode");
        let row = nearest(&truth, f.stamp).expect("truth row");
        assert_eq!(row.stamp, f.stamp);
        for (k, side) in Side::BOTH.into_iter().enumerate() {
            let (got, want) = (state.arm(side), &row.arms[k]);
            assert!(
                got.flags.0 == 0,
                "{side:?} flags {:?} at {}",
                got.flags.names(),
                f.stamp
            );
            upper = upper.max(angle_deg(
                &got.torso_from_upper_arm,
                &want.torso_from_upper_arm,
            ));
            elbow = elbow.max((got.elbow_flexion - want.elbow_flexion).abs().to_degrees());
            wrist = wrist.max(angle_deg(&got.forearm_from_hand, &want.forearm_from_hand));
            for (c, ch) in got.glove.iter().zip(&model.arm(side).glove) {
                glove = glove.max((c - hexo_exo::virtual_exo::closure(&want.hand, ch.dof)).abs());
            }
            let other = s2.arm(side);
            stage = stage
                .max(angle_deg(
                    &got.torso_from_upper_arm,
                    &other.torso_from_upper_arm,
                ))
                .max(angle_deg(&got.forearm_from_hand, &other.forearm_from_hand))
                .max((got.elbow_flexion - other.elbow_flexion).abs().to_degrees());
        }
        n += 1;
    }
    eprintln!(
        "decoded {n} frames: worst upper arm {upper:.3}°, elbow {elbow:.3}°, wrist {wrist:.3}°, \
         glove {glove:.3}; stage path vs direct {stage:.2e}°"
    );
    assert!(n > 500);
    // Exo IK + 14-bit encoders with 0.5 counts of noise: well under half a degree.
    assert!(upper < 0.5, "upper arm {upper}°");
    assert!(elbow < 0.1, "elbow {elbow}°");
    // Two IMUs with 0.2° noise, 0.3° tilt bias and 0.02°/s yaw drift each.
    assert!(wrist < 3.0, "wrist {wrist}°");
    assert!(glove < 0.06, "glove {glove}");
    assert!(
        stage < 1e-4,
        "the calibrate stage's frames decode differently: {stage}°"
    );
}
