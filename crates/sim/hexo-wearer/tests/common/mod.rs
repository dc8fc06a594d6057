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
    record_with(world, cfg, task, seed, index, dir, None)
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
    record_with(
        world,
        cfg,
        task,
        seed,
        index,
        dir,
        Some(&hexo_dataset::convert::stages::LiveOdometry::tap),
    )
}

#[allow(clippy::too_many_arguments)]
fn record_with(
    world: &World,
    cfg: &WearerConfig,
    task: TaskKind,
    seed: u64,
    index: u32,
    dir: &Path,
    live: Option<&hexo_wearer::batch::LiveTap>,
) -> EpisodeSummary {
    let mut rig = Rig::new(world, cfg).expect("rig");
    let params = EpisodeParams::draw(cfg, &world.layout, task, seed, index).expect("draw");
    let path: PathBuf = dir.join(format!("{}_{index:03}.mcap", task.name()));
    record_episode(&mut rig, params, &path, live, &mut |_, _| {}).expect("record")
}
