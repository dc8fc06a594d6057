//! Real clients read what we write: lerobot 0.4.4's `LeRobotDataset` (v3.0, video decoding
//! included) and h5py with DexVLA's loader logic. Skips (with a message) when the lerobot venv
//! or ffmpeg is missing; `scripts/test.sh` installs both.

mod common;

use std::process::Command;

use hexo_dataset::Format;
use hexo_dataset::check::read_episode;
use hexo_record::source::read_test_image_frame;

#[test]
fn lerobot_reads_our_v3_dataset_frame_by_frame() {
    let Some(py) = common::lerobot_python() else {
        common::skip("lerobot venv not installed at $HEXO_DEPS/lerobot-venv");
        return;
    };
    if !common::ffmpeg_ok() {
        common::skip("ffmpeg with libsvtav1 not installed");
        return;
    }
    let dir = tempfile::tempdir().unwrap();
    let rec = common::make_recording(dir.path(), "rec.mcap", common::cfg(2, 1.0, 3));
    let out = dir.path().join("ds");
    let report = common::run(&[rec], &out, &common::options(Format::LeRobotV3));
    assert_eq!(report.episodes, 2);
    let dump = dir.path().join("dump");
    let script = concat!(env!("CARGO_MANIFEST_DIR"), "/tests/py/lerobot_read.py");
    let o = Command::new(&py)
        .arg(script)
        .arg(&out)
        .arg(&dump)
        .output()
        .unwrap();
    assert!(
        o.status.success(),
        "lerobot failed:\n{}\n{}",
        String::from_utf8_lossy(&o.stdout),
        String::from_utf8_lossy(&o.stderr)
    );
    let res: serde_json::Value =
        serde_json::from_slice(&std::fs::read(dump.join("result.json")).unwrap()).unwrap();
    assert_eq!(res["len"].as_u64().unwrap() as usize, report.frames);
    assert_eq!(res["num_episodes"], 2);
    assert_eq!(res["fps"], 30);
    assert_eq!(res["video_keys"].as_array().unwrap().len(), 3);
    assert_eq!(res["state_names"][15], "kLeftShoulderPitch");
    for k in [
        "action",
        "observation.state",
        "observation.images.head",
        "timestamp",
    ] {
        assert!(
            res["stats_keys"].as_array().unwrap().iter().any(|s| s == k),
            "stats for {k}"
        );
    }
    // Values: what LeRobot returns equals what we wrote (bit for bit for float32 data).
    let journal = hexo_dataset::check::read_episode;
    let manifest_eps: Vec<hexo_dataset::EpisodeRecord> = (0..2)
        .map(|i| {
            serde_json::from_slice(
                &std::fs::read(out.join(format!("meta/hexo/episodes/{i:06}.json"))).unwrap(),
            )
            .unwrap()
        })
        .collect();
    let frames = res["frames"].as_array().unwrap();
    let mut g = 0usize;
    for ep in &manifest_eps {
        let ours = journal(&out, Format::LeRobotV3, ep).unwrap();
        // Episode begin times of the test pattern: gap 0.3 s, 1 s episodes.
        let begin_ns = 300_000_000 + ep.index as i64 * 1_300_000_000;
        for k in 0..ep.length {
            let f = &frames[g];
            assert_eq!(f["index"].as_u64().unwrap() as usize, g);
            assert_eq!(f["episode_index"].as_u64().unwrap() as usize, ep.index);
            assert_eq!(f["frame_index"].as_u64().unwrap() as usize, k);
            assert!((f["timestamp"].as_f64().unwrap() - k as f64 / 30.0).abs() < 1e-4);
            assert_eq!(f["task"], "Pick up the toy and place it in the tray.");
            for (i, v) in f["state"].as_array().unwrap().iter().enumerate() {
                assert_eq!(
                    v.as_f64().unwrap() as f32,
                    ours.states[k][i],
                    "state {i} frame {g}"
                );
            }
            for (i, v) in f["action"].as_array().unwrap().iter().enumerate() {
                assert_eq!(
                    v.as_f64().unwrap() as f32,
                    ours.actions[k][i],
                    "action {i} frame {g}"
                );
            }
            // Video: the decoded frame is the camera image of that instant (bar code), for all
            // three cameras.
            let want = common::expected_camera_frame(begin_ns, k as i64, 30);
            for cam in ["head", "left_wrist", "right_wrist"] {
                let got = f[format!("bar/observation.images.{cam}")].as_u64().unwrap();
                assert_eq!(got, want, "camera {cam}, dataset frame {g}");
            }
            g += 1;
        }
    }
    assert_eq!(g, frames.len());
    // Pixels: decoded AV1 frames stay close to the source images (lossy: JPEG q90 + AV1 crf 30).
    let mut checked = 0;
    for entry in std::fs::read_dir(&dump).unwrap() {
        let p = entry.unwrap().path();
        if p.extension().is_none_or(|e| e != "rgb") {
            continue;
        }
        let name = p.file_stem().unwrap().to_str().unwrap().to_owned();
        let (idx, cam) = name.split_once('_').unwrap();
        let idx: usize = idx.parse().unwrap();
        let camera = match cam {
            "observation.images.head" => hexo_record::Camera::Head,
            "observation.images.left_wrist" => hexo_record::Camera::LeftWrist,
            _ => hexo_record::Camera::RightWrist,
        };
        let decoded = std::fs::read(&p).unwrap();
        let frame_no = read_test_image_frame(&decoded, common::W, common::H);
        let src = hexo_record::source::test_image(common::W, common::H, camera, frame_no);
        let mad = decoded
            .iter()
            .zip(&src)
            .map(|(a, b)| f64::from(a.abs_diff(*b)))
            .sum::<f64>()
            / src.len() as f64;
        assert!(mad < 8.0, "frame {idx} {cam}: mean abs error {mad:.2}/255");
        checked += 1;
    }
    assert!(checked >= 6);
}

#[test]
fn h5py_reads_our_dexvla_episodes_as_dexvla_does() {
    let Some(py) = common::lerobot_python() else {
        common::skip("lerobot venv (with h5py) not installed at $HEXO_DEPS/lerobot-venv");
        return;
    };
    let dir = tempfile::tempdir().unwrap();
    // 10 s episodes: 300 frames, more than one 256-row block of the low-dimensional datasets.
    let rec = common::make_recording(dir.path(), "rec.mcap", common::cfg(2, 10.0, 4));
    let out = dir.path().join("h5");
    let report = common::run(&[rec.clone()], &out, &common::options(Format::DexVlaHdf5));
    assert_eq!(report.episodes, 2);
    let dump = dir.path().join("h5.json");
    let script = concat!(env!("CARGO_MANIFEST_DIR"), "/tests/py/dexvla_read.py");
    let o = Command::new(&py)
        .arg(script)
        .arg(&out)
        .arg(&dump)
        .output()
        .unwrap();
    assert!(
        o.status.success(),
        "h5py failed:\n{}",
        String::from_utf8_lossy(&o.stderr)
    );
    let res: serde_json::Value = serde_json::from_slice(&std::fs::read(&dump).unwrap()).unwrap();
    let eps = res["episodes"].as_array().unwrap();
    assert_eq!(eps.len(), 2);
    assert_eq!(
        res["task_config"]["camera_names"],
        serde_json::json!(["head", "left_wrist", "right_wrist"])
    );
    // Same frames as the LeRobot conversion of the same recording.
    let v3 = dir.path().join("v3");
    common::run(&[rec], &v3, &common::options(Format::LeRobotV3));
    for (i, e) in eps.iter().enumerate() {
        assert_eq!(e["path"], format!("teleop/episode_{i:06}.hdf5"));
        assert_eq!(e["sim"], true);
        assert_eq!(e["compress"], false);
        assert_eq!(e["source"], "teleop");
        assert_eq!(
            e["language_raw"],
            "Pick up the toy and place it in the tray."
        );
        let n = e["action"].as_array().unwrap().len();
        assert_eq!(e["qvel_shape"], serde_json::json!([n, 41]));
        for cam in ["head", "left_wrist", "right_wrist"] {
            assert_eq!(
                e["image_shapes"][cam],
                serde_json::json!([n, common::H, common::W, 3])
            );
            assert_eq!(e["image_dtypes"][cam], "uint8");
            assert!(e["first_image_mean"][cam].as_f64().unwrap() > 20.0);
        }
        let rec: hexo_dataset::EpisodeRecord = serde_json::from_slice(
            &std::fs::read(v3.join(format!("meta/hexo/episodes/{i:06}.json"))).unwrap(),
        )
        .unwrap();
        let ours = read_episode(&v3, Format::LeRobotV3, &rec).unwrap();
        assert_eq!(ours.actions.len(), n);
        for k in 0..n {
            for j in 0..33 {
                assert_eq!(
                    e["action"][k][j].as_f64().unwrap() as f32,
                    ours.actions[k][j]
                );
            }
            for j in 0..41 {
                assert_eq!(e["qpos"][k][j].as_f64().unwrap() as f32, ours.states[k][j]);
            }
        }
    }
}
