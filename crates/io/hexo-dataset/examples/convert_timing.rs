//! Times `convert` on one recording, for profiling (`perf record`):
//! `convert_timing make-exo|make-video|make-teleop FILE SECONDS` writes an exoskeleton-shaped test pattern
//! (no cameras) or a teleoperation-shaped one with three 320 × 240 cameras;
//! (env `CODEC=h264|av1`, `PRESET=…`, `THREADS=…` pick the video encoder)
//! `convert_timing FILE OUT REPEATS` converts FILE into OUT (LeRobot v3) REPEATS times.
#![allow(clippy::unwrap_used, clippy::expect_used)] // a measurement tool

use std::path::PathBuf;
use std::time::Instant;

use hexo_dataset::convert::{ConvertOptions, NoProgress, Pipeline, convert};
use hexo_record::{TestPatternConfig, TestPatternSource, WriterOptions, record};

/// The `hexo` binary's allocator, so the timings are the command's.
#[global_allocator]
static GLOBAL: mimalloc::MiMalloc = mimalloc::MiMalloc;

fn main() {
    let a: Vec<String> = std::env::args().collect();
    if let Some(kind @ ("make-exo" | "make-video" | "make-teleop")) = a.get(1).map(String::as_str) {
        let secs: f64 = a[3].parse().unwrap();
        let cfg = TestPatternConfig {
            episodes: 2,
            episode_s: 0.5 * secs,
            gap_s: 0.5,
            cameras: kind == "make-video",
            image_size: [320, 240],
            exo_sensors: kind == "make-exo",
            ..Default::default()
        };
        record(
            &mut TestPatternSource::new(cfg),
            &PathBuf::from(&a[2]),
            &WriterOptions::default(),
            &mut |_| {},
        )
        .unwrap();
        return;
    }
    let (rec, out, n): (PathBuf, PathBuf, usize) = (
        a[1].clone().into(),
        a[2].clone().into(),
        a[3].parse().unwrap(),
    );
    for _ in 0..n {
        let _ = std::fs::remove_dir_all(&out);
        let t = Instant::now();
        let mut o = ConvertOptions::default();
        if std::env::var("FORMAT").as_deref() == Ok("hdf5") {
            o.format = hexo_dataset::Format::DexVlaHdf5;
        }
        if let Ok(c) = std::env::var("CODEC") {
            o.writer.video.codec = if c == "h264" {
                hexo_dataset::video::Codec::H264
            } else {
                hexo_dataset::video::Codec::Av1
            };
        }
        o.writer.video.preset = std::env::var("PRESET").ok();
        if let Ok(t) = std::env::var("THREADS") {
            o.writer.video.threads = t.parse().unwrap();
        }
        let r = convert(
            std::slice::from_ref(&rec),
            &out,
            &o,
            &Pipeline::default(),
            &mut NoProgress,
        )
        .unwrap();
        let rec_s: f64 = r.recordings.iter().map(|r| r.seconds).sum();
        let wall = t.elapsed().as_secs_f64();
        println!("{:.1} ms, {:.0}x real time", 1e3 * wall, rec_s / wall);
    }
}
