//! Shared test helpers: a small test-pattern recording and a conversion of it.
#![allow(dead_code)]

use std::path::{Path, PathBuf};

use hexo_dataset::Format;
use hexo_dataset::convert::{ConvertOptions, ConvertReport, NoProgress, Pipeline, convert};
use hexo_record::{TestPatternConfig, TestPatternSource, WriterOptions, record};

/// Image size of the test recordings (SVT-AV1 wants ≥ 64 px; small keeps tests fast).
pub const W: u32 = 128;
/// Height.
pub const H: u32 = 96;

pub fn cfg(episodes: u32, episode_s: f64, seed: u64) -> TestPatternConfig {
    TestPatternConfig {
        episodes,
        episode_s,
        gap_s: 0.3,
        image_size: [W, H],
        seed,
        ..Default::default()
    }
}

pub fn make_recording(dir: &Path, name: &str, cfg: TestPatternConfig) -> PathBuf {
    let path = dir.join(name);
    let mut src = TestPatternSource::new(cfg);
    record(&mut src, &path, &WriterOptions::default(), &mut |_| {}).unwrap();
    path
}

pub fn options(format: Format) -> ConvertOptions {
    ConvertOptions {
        format,
        ..Default::default()
    }
}

pub fn run(recs: &[PathBuf], out: &Path, opts: &ConvertOptions) -> ConvertReport {
    convert(recs, out, opts, &Pipeline::default(), &mut NoProgress).unwrap()
}

/// The lerobot venv's python, if installed (scripts/setup.d/60-lerobot.sh).
pub fn lerobot_python() -> Option<PathBuf> {
    let deps = std::env::var_os("HEXO_DEPS")
        .map(PathBuf::from)
        .unwrap_or_else(|| Path::new(env!("CARGO_MANIFEST_DIR")).join("../../../.deps"));
    let py = deps.join("lerobot-venv/bin/python");
    (py.exists() && deps.join("lerobot-venv/.complete-shared-torch").exists()).then_some(py)
}

/// Skips a test whose client or tool is missing, unless the run requires every asset
/// (`HEXO_REQUIRE_ASSETS=1`, as scripts/test.sh and CI set), where a missing client is a failure.
pub fn skip(why: &str) -> bool {
    assert!(
        std::env::var_os("HEXO_REQUIRE_ASSETS").is_none_or(|v| v != "1"),
        "{why} and HEXO_REQUIRE_ASSETS=1: run scripts/setup.sh"
    );
    eprintln!("SKIPPED: {why} (run scripts/setup.sh to install it)");
    true
}

pub fn ffmpeg_ok() -> bool {
    hexo_dataset::video::ffmpeg_has(&hexo_dataset::video::VideoOptions::default())
}

/// Camera frame number shown at dataset frame `k` of an episode beginning at `begin_ns`: the
/// latest camera image (30 Hz, stamped j · ⌊1e9/30⌋ ns) at or before the frame time.
pub fn expected_camera_frame(begin_ns: i64, k: i64, fps: i64) -> u64 {
    let t = begin_ns + k * 1_000_000_000 / fps;
    let period = 1_000_000_000 / 30;
    (t / period) as u64
}
