//! Shared helpers: small, fast configurations and one-episode recordings.
#![allow(dead_code)]

use std::path::{Path, PathBuf};

use hexo_wearer::batch::{EpisodeSummary, record_episode};
use hexo_wearer::{EpisodeParams, Rig, TaskKind, WearerConfig, World};

/// A configuration that records quickly: fewer LiDAR points, optional cameras at 128 × 96.
pub fn fast_config(cameras: bool) -> WearerConfig {
    let mut cfg = WearerConfig::default();
    cfg.cameras.enabled = cameras;
    cfg.cameras.width = 128;
    cfg.cameras.height = 96;
    cfg.lidar.points_per_scan = 6000;
    cfg
}

/// Whether EGL rendering works here (prints why not).
pub fn egl_ok(world: &World) -> bool {
    let cfg = fast_config(true);
    match Rig::new(world, &cfg) {
        Ok(_) => true,
        Err(e) => {
            eprintln!("SKIPPED camera part: no EGL rendering ({e}); run scripts/setup.sh");
            false
        }
    }
}

/// Records episode `index` of `task` with `seed` into `dir`.
pub fn record_one(
    world: &World,
    cfg: &WearerConfig,
    task: TaskKind,
    seed: u64,
    index: u32,
    dir: &Path,
) -> EpisodeSummary {
    let mut rig = Rig::new(world, cfg).expect("rig");
    let params = EpisodeParams::draw(cfg, &world.layout, task, seed, index);
    let path: PathBuf = dir.join(format!("{}_{index:03}.mcap", task.name()));
    record_episode(&mut rig, params, &path, None, &mut |_, _| {}).expect("record")
}

/// As [`record_one`], with the LiDAR odometry run live and its poses recorded.
pub fn record_one_online_odometry(
    world: &World,
    cfg: &WearerConfig,
    task: TaskKind,
    seed: u64,
    index: u32,
    dir: &Path,
) -> EpisodeSummary {
    let mut rig = Rig::new(world, cfg).expect("rig");
    let params = EpisodeParams::draw(cfg, &world.layout, task, seed, index);
    let path: PathBuf = dir.join(format!("{}_{index:03}.mcap", task.name()));
    let live = |cal: &hexo_record::Calibration| -> Result<
        Option<Box<dyn hexo_record::Tap>>,
        hexo_record::SourceError,
    > {
        Ok(
            hexo_dataset::convert::stages::LiveOdometry::for_calibration(cal)?
                .map(|t| Box::new(t) as Box<dyn hexo_record::Tap>),
        )
    };
    record_episode(&mut rig, params, &path, Some(&live), &mut |_, _| {}).expect("record")
}
