//! `hexo sim record-exo`: recordings of the simulated exoskeleton wearer (hexo-wearer), one MCAP
//! per episode (`DIR/TASK_NNN.mcap`) with its ground truth beside it.

use std::path::{Path, PathBuf};
use std::time::Instant;

use anyhow::{Context as _, bail};
use hexo_wearer::batch::{EpisodeSummary, record_episodes};
use hexo_wearer::{Rig, TaskKind, WearerConfig, World};

/// Arguments of `hexo sim record-exo`.
#[derive(clap::Args, Clone, Debug)]
pub struct RecordExoArgs {
    /// Task: place_toy or walk_place_toy.
    #[arg(long, default_value = "place_toy")]
    pub task: String,
    /// Number of episodes (one recording each).
    #[arg(long, default_value_t = 1)]
    pub episodes: u32,
    /// Seed: episode k is drawn from (seed, k); same seed, same recordings.
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// Output folder (TASK_NNN.mcap + TASK_NNN.truth.csv, wearer.toml, episodes.json).
    #[arg(long)]
    pub out: PathBuf,
    /// Wearer configuration (TOML; see the saved wearer.toml for every field).
    #[arg(long)]
    pub config: Option<PathBuf>,
    /// Camera image width, px (default 320).
    #[arg(long)]
    pub width: Option<u32>,
    /// Camera image height, px (default 240).
    #[arg(long)]
    pub height: Option<u32>,
    /// No cameras (no EGL needed; conversion then makes a dataset without videos).
    #[arg(long)]
    pub no_cameras: bool,
    /// Do not run the LiDAR odometry while recording (by default it runs live, as on the
    /// exoskeleton's computer, and `/odometry/pose` is recorded; without it, conversion runs it).
    #[arg(long)]
    pub no_online_odometry: bool,
}

/// The configuration the arguments ask for.
///
/// # Errors
/// Unreadable or invalid configuration file.
pub fn config(args: &RecordExoArgs) -> anyhow::Result<WearerConfig> {
    let mut cfg = match &args.config {
        Some(p) => {
            let text =
                std::fs::read_to_string(p).with_context(|| format!("reading {}", p.display()))?;
            WearerConfig::from_toml_str(&text, &p.display().to_string())?
        }
        None => WearerConfig::default(),
    };
    if let Some(w) = args.width {
        cfg.cameras.width = w;
    }
    if let Some(h) = args.height {
        cfg.cameras.height = h;
    }
    if args.no_cameras {
        cfg.cameras.enabled = false;
    }
    cfg.validate()?;
    Ok(cfg)
}

/// Records the episodes with a progress bar; returns their summaries.
///
/// # Errors
/// Bad arguments, MuJoCo/EGL failures, I/O.
pub fn record(args: &RecordExoArgs) -> anyhow::Result<Vec<EpisodeSummary>> {
    let Some(task) = TaskKind::parse(&args.task) else {
        bail!(
            "unknown task '{}' (known: {})",
            args.task,
            TaskKind::ALL
                .iter()
                .map(|(n, _)| *n)
                .collect::<Vec<_>>()
                .join(", ")
        );
    };
    if args.episodes == 0 {
        bail!("--episodes must be at least 1");
    }
    let cfg = config(args)?;
    let world = World::new(&cfg).context("building the wearer's MuJoCo scene")?;
    let mut rig = Rig::new(&world, &cfg).context("creating the wearer's cameras and LiDAR")?;
    let bar = indicatif::ProgressBar::new(1000);
    bar.set_style(
        indicatif::ProgressStyle::with_template(
            "{spinner} {msg:<16} [{bar:40}] {percent:>3}% ({eta})",
        )
        .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar()),
    );
    let n = args.episodes;
    let mut last_k = u32::MAX;
    let live: Option<&hexo_wearer::batch::LiveTap> = if args.no_online_odometry {
        None
    } else {
        Some(&hexo_dataset::convert::stages::LiveOdometry::tap)
    };
    let eps = record_episodes(
        &mut rig,
        task,
        n,
        args.seed,
        &args.out,
        live,
        &mut |k, t, d| {
            if k != last_k {
                last_k = k;
                bar.set_message(format!("episode {}/{}", k + 1, n));
            }
            #[allow(clippy::cast_possible_truncation, clippy::cast_sign_loss)]
            let pos = ((f64::from(k) + (t / d.max(1e-9)).min(1.0)) / f64::from(n) * 1000.0) as u64;
            bar.set_position(pos);
        },
    )?;
    bar.finish_and_clear();
    Ok(eps)
}

/// Prints the per-episode table and the totals.
pub fn print_summary(eps: &[EpisodeSummary], out: &Path) {
    println!(
        "{:>3} {:<15} {:<5} {:<12} {:>6} {:>7} {:>7} {:>8} {:>9} {:>9}",
        "ep", "task", "side", "toy", "speed", "rec s", "wall s", "MB", "ms/image", "ms/scan"
    );
    let (mut rec, mut wall, mut bytes) = (0.0, 0.0, 0u64);
    for e in eps {
        let p = &e.params;
        let t = &e.timings;
        #[allow(clippy::cast_precision_loss)]
        let per_img = if t.images > 0 {
            1e3 * (t.render_s + t.jpeg_s) / t.images as f64
        } else {
            0.0
        };
        #[allow(clippy::cast_precision_loss)]
        let per_scan = if t.scans > 0 {
            1e3 * t.lidar_s / t.scans as f64
        } else {
            0.0
        };
        #[allow(clippy::cast_precision_loss)]
        let mb = e.bytes as f64 / 1e6;
        println!(
            "{:>3} {:<15} {:<5} {:<12} {:>6.2} {:>7.1} {:>7.1} {:>8.1} {:>9.1} {:>9.1}",
            p.index,
            p.task.name(),
            format!("{:?}", p.side).to_lowercase(),
            p.toy.trim_start_matches("toy_"),
            p.speed,
            e.seconds,
            e.wall_s,
            mb,
            per_img,
            per_scan
        );
        rec += e.seconds;
        wall += e.wall_s;
        bytes += e.bytes;
    }
    #[allow(clippy::cast_precision_loss)]
    let mb = bytes as f64 / 1e6;
    println!(
        "{} episodes, {rec:.1} s recorded in {wall:.1} s ({:.2}x real time), {mb:.1} MB in {}",
        eps.len(),
        rec / wall.max(1e-9),
        out.display()
    );
}

/// Runs `hexo sim record-exo`.
///
/// # Errors
/// As [`record`].
pub fn run(args: &RecordExoArgs) -> anyhow::Result<()> {
    let started = Instant::now();
    let eps = record(args)?;
    print_summary(&eps, &args.out);
    println!(
        "wall time {:.1} s; convert with: hexo convert {}/{}_*.mcap --out DATASET",
        started.elapsed().as_secs_f64(),
        args.out.display(),
        args.task
    );
    Ok(())
}
