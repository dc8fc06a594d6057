//! Conversion throughput against real time, and memory against recording length.
//!
//! `cargo bench -p hexo-dataset --bench convert` (release). Prints, for test-pattern recordings
//! shaped like HumanoidExo captures (two episodes with gaps between them):
//! - throughput without video of a teleoperation-shaped recording (41 joint targets + state at
//!   100 Hz, base commands at 50 Hz) for each format, and of an exoskeleton-shaped one (adds
//!   exoskeleton frames at 100 Hz, Mid-360 scans of 20 k points at 10 Hz and its IMU at
//!   200 Hz, with the online odometry's poses recorded, so conversion skips decoding the
//!   scans), as recording-seconds per wall-second (× real time), median of 5 runs;
//! - throughput with three 30 fps cameras at the simulator's recorded 320 × 240 and at the
//!   D455's 640 × 480, for AV1 (LeRobot's default; presets 12 and 10) and H.264 (veryfast,
//!   ultrafast), median of 3 runs at 320 × 240, one at 640 × 480;
//! - peak resident memory of a conversion of a 15 s and a 60 s recording (child processes),
//!   which must stay flat with length.
#![allow(clippy::unwrap_used, clippy::expect_used)] // acceptable in benchmarks

use std::path::Path;
use std::time::Instant;

use hexo_dataset::Format;
use hexo_dataset::convert::{ConvertOptions, NoProgress, Pipeline, convert};
use hexo_dataset::video::Codec;
use hexo_record::{TestPatternConfig, TestPatternSource, WriterOptions, record};

/// The `hexo` binary's allocator, so the figures are the command's.
#[global_allocator]
static GLOBAL: mimalloc::MiMalloc = mimalloc::MiMalloc;

fn make(
    dir: &Path,
    name: &str,
    seconds: f64,
    image: Option<[u32; 2]>,
    exo: bool,
) -> std::path::PathBuf {
    let cfg = TestPatternConfig {
        episodes: 2,
        episode_s: 0.5 * seconds,
        gap_s: 0.5,
        cameras: image.is_some(),
        image_size: image.unwrap_or([640, 480]),
        exo_sensors: exo,
        ..Default::default()
    };
    let path = dir.join(name);
    record(
        &mut TestPatternSource::new(cfg),
        &path,
        &WriterOptions::default(),
        &mut |_| {},
    )
    .unwrap();
    path
}

fn time_convert(rec: &Path, out: &Path, opts: &ConvertOptions) -> f64 {
    let _ = std::fs::remove_dir_all(out);
    let t = Instant::now();
    let r = convert(
        &[rec.to_owned()],
        out,
        opts,
        &Pipeline::default(),
        &mut NoProgress,
    )
    .unwrap();
    assert_eq!(r.episodes, 2);
    t.elapsed().as_secs_f64()
}

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

fn peak_rss_kib() -> u64 {
    let s = std::fs::read_to_string("/proc/self/status").unwrap_or_default();
    s.lines()
        .find(|l| l.starts_with("VmHWM:"))
        .and_then(|l| l.split_whitespace().nth(1))
        .and_then(|v| v.parse().ok())
        .unwrap_or(0)
}

fn main() {
    // Child mode for the memory measurement.
    if let Ok(spec) = std::env::var("HEXO_BENCH_CHILD") {
        let (rec, out) = spec.split_once('|').unwrap();
        let opts = ConvertOptions {
            format: Format::LeRobotV3,
            ..Default::default()
        };
        convert(
            &[rec.into()],
            Path::new(out),
            &opts,
            &Pipeline::default(),
            &mut NoProgress,
        )
        .unwrap();
        println!("{}", peak_rss_kib());
        return;
    }
    if std::env::args().any(|a| a == "--list") {
        return;
    }
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("out");
    let rt = |wall: f64, rec_s: f64| rec_s / wall;
    // Recording-seconds are the episodes' (the gaps are not converted).
    let seconds = 60.0;
    let teleop = make(dir.path(), "teleop.mcap", seconds, None, false);
    let exo = make(dir.path(), "exo.mcap", seconds, None, true);
    let mb = |p: &Path| std::fs::metadata(p).map(|m| m.len()).unwrap_or(0) as f64 / 1e6;
    for (name, rec, format) in [
        ("teleop, lerobot-v3", &teleop, Format::LeRobotV3),
        ("teleop, lerobot-v2.1", &teleop, Format::LeRobotV21),
        ("teleop, dexvla-hdf5", &teleop, Format::DexVlaHdf5),
        (
            "exo + Mid-360 (online odometry), lerobot-v3",
            &exo,
            Format::LeRobotV3,
        ),
    ] {
        let o = ConvertOptions {
            format,
            ..Default::default()
        };
        let t = median((0..5).map(|_| time_convert(rec, &out, &o)).collect());
        println!(
            "no video, {name} ({:.0} MB): {:.1} ms for {seconds} s: {:.0}x real time",
            mb(rec),
            1e3 * t,
            rt(t, seconds)
        );
    }
    let vs = 30.0;
    for size in [[320, 240], [640, 480]] {
        let video = make(
            dir.path(),
            &format!("video{}.mcap", size[0]),
            vs,
            Some(size),
            false,
        );
        let v3 = ConvertOptions::default();
        for (name, codec, preset) in [
            ("av1 preset 12 (default)", Codec::Av1, None),
            ("av1 preset 10", Codec::Av1, Some("10")),
            ("h264 veryfast", Codec::H264, None),
            ("h264 ultrafast", Codec::H264, Some("ultrafast")),
        ] {
            let mut o = v3.clone();
            o.writer.video.codec = codec;
            o.writer.video.preset = preset.map(str::to_owned);
            let runs = if size[0] <= 320 { 3 } else { 1 };
            let t = median((0..runs).map(|_| time_convert(&video, &out, &o)).collect());
            println!(
                "3 cameras {}x{}@30, {name}: {t:.2} s for {vs} s: {:.1}x real time",
                size[0],
                size[1],
                rt(t, vs)
            );
        }
    }
    // Memory: 15 s vs 60 s recordings with 640 × 480 cameras, default (AV1) conversion.
    let exe = std::env::current_exe().unwrap();
    for secs in [15.0, 60.0] {
        let rec = make(
            dir.path(),
            &format!("mem{secs}.mcap"),
            secs,
            Some([640, 480]),
            false,
        );
        let o = dir.path().join(format!("mem{secs}"));
        let outp = std::process::Command::new(&exe)
            .env(
                "HEXO_BENCH_CHILD",
                format!("{}|{}", rec.display(), o.display()),
            )
            .output()
            .unwrap();
        let kib: u64 = String::from_utf8_lossy(&outp.stdout)
            .trim()
            .parse()
            .unwrap_or(0);
        let mb = std::fs::metadata(&rec).map(|m| m.len()).unwrap_or(0) as f64 / 1e6;
        println!(
            "memory: {secs} s recording ({mb:.0} MB): peak RSS {:.1} MiB",
            kib as f64 / 1024.0
        );
    }
}
