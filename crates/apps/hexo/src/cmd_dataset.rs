//! `hexo convert` (recordings → dataset) and `hexo dataset check` (quality report).

use std::path::{Path, PathBuf};

use clap::{Args as ClapArgs, Subcommand, ValueEnum};
use hexo_dataset::Format;
use hexo_dataset::check::{CheckConfig, check_dataset};
use hexo_dataset::convert::{ConvertOptions, OdometryMode, Pipeline, Progress, convert};
use hexo_dataset::video::Codec;

#[derive(Clone, Copy, ValueEnum)]
enum FormatArg {
    #[value(name = "lerobot-v3")]
    LeRobotV3,
    #[value(name = "lerobot-v2.1")]
    LeRobotV21,
    #[value(name = "dexvla-hdf5")]
    DexVlaHdf5,
}

#[derive(Clone, Copy, ValueEnum)]
enum OdometryArg {
    /// The recording's online poses when it has them, else run hexo-lio.
    Auto,
    /// Only the recording's online poses (an error without them).
    Recorded,
    /// Always run hexo-lio on the scans.
    Rerun,
}

#[derive(Clone, Copy, ValueEnum)]
enum CodecArg {
    Av1,
    H264,
}

/// `hexo convert`.
#[derive(ClapArgs)]
pub struct ConvertArgs {
    /// Recordings (.mcap), converted in order.
    #[arg(required = true)]
    recordings: Vec<PathBuf>,
    /// Dataset folder (created, resumed, or appended to with --append).
    #[arg(long)]
    out: PathBuf,
    /// Dataset format.
    #[arg(long, value_enum, default_value = "lerobot-v3")]
    format: FormatArg,
    /// Add to a dataset that holds episodes of other recordings.
    #[arg(long)]
    append: bool,
    /// Dataset rate, frames per second.
    #[arg(long, default_value_t = 30)]
    fps: u32,
    /// Task text for recordings without episode events.
    #[arg(long)]
    task: Option<String>,
    /// Video codec (LeRobot's default is AV1).
    #[arg(long, value_enum, default_value = "av1")]
    codec: CodecArg,
    /// Encoder preset (SVT-AV1 0-13, default 12 as LeRobot's; x264 name, default veryfast).
    #[arg(long)]
    preset: Option<String>,
    /// Where the poses behind the base commands come from.
    #[arg(long, value_enum, default_value = "auto")]
    odometry: OdometryArg,
}

/// `hexo dataset`.
#[derive(ClapArgs)]
pub struct DatasetArgs {
    #[command(subcommand)]
    command: DatasetCommand,
}

#[derive(Subcommand)]
enum DatasetCommand {
    /// Quality report: joint limits, velocities, jumps, time gaps, upstream flags; PNG plots.
    Check {
        /// Dataset folder.
        dir: PathBuf,
        /// No per-episode plots.
        #[arg(long)]
        no_plots: bool,
        /// Print the report as JSON.
        #[arg(long)]
        json: bool,
        /// Skip the MuJoCo self-collision replay of the targets.
        #[arg(long)]
        no_collisions: bool,
    },
}

/// The G1 scene the self-collision replay runs in (no render meshes: collision primitives only).
///
/// # Errors
/// When the G1 model is not installed or MuJoCo rejects the scene.
pub fn robot_collision_model() -> anyhow::Result<hexo_sim::SimModel> {
    let cfg = hexo_robot::SceneConfig {
        render_meshes: hexo_robot::RenderMeshes::None,
        ..Default::default()
    };
    Ok(hexo_sim::SimModel::robot_default(&cfg)?)
}

/// `hexo_dataset::check::CollisionChecker` on hexo-sim's kinematic replay
/// (`hexo_sim::collision::SelfCollision`): a frame collides when any two robot bodies that do
/// not touch in the standing pose interpenetrate by more than 2 mm.
pub struct MujocoSelfCollision<'m> {
    inner: hexo_sim::collision::SelfCollision<'m>,
    /// Colliding body pairs seen, with their frame counts.
    pub pairs: std::collections::BTreeMap<(String, String), usize>,
}

impl<'m> MujocoSelfCollision<'m> {
    /// A checker on a robot scene.
    ///
    /// # Errors
    /// When the scene is not a robot scene.
    pub fn new(model: &'m hexo_sim::SimModel) -> anyhow::Result<Self> {
        Ok(Self {
            inner: hexo_sim::collision::SelfCollision::new(model)?,
            pairs: std::collections::BTreeMap::new(),
        })
    }
}

impl hexo_dataset::check::CollisionChecker for MujocoSelfCollision<'_> {
    fn colliding_frames(
        &mut self,
        states: &[[f32; hexo_dataset::STATE_DIM]],
    ) -> Result<Vec<usize>, String> {
        let mut out = Vec::new();
        for (i, s) in states.iter().enumerate() {
            let q: [f64; hexo_robot::NUM_ACTIVE_JOINTS] = std::array::from_fn(|k| f64::from(s[k]));
            let hits = self
                .inner
                .collisions(&q)
                .map_err(|e| format!("frame {i}: {e}"))?;
            if !hits.is_empty() {
                out.push(i);
            }
            for (a, b) in hits {
                *self
                    .pairs
                    .entry((self.inner.body_name(a), self.inner.body_name(b)))
                    .or_default() += 1;
            }
        }
        Ok(out)
    }
}

struct Bars {
    multi: indicatif::MultiProgress,
    file: Option<indicatif::ProgressBar>,
    episodes: indicatif::ProgressBar,
}

impl Bars {
    fn new() -> Self {
        let multi = indicatif::MultiProgress::new();
        let episodes = multi.add(indicatif::ProgressBar::new_spinner());
        episodes.set_style(
            indicatif::ProgressStyle::with_template("{spinner} {msg}")
                .unwrap_or_else(|_| indicatif::ProgressStyle::default_spinner()),
        );
        episodes.set_message("0 episodes committed");
        Self {
            multi,
            file: None,
            episodes,
        }
    }
}

impl Progress for Bars {
    fn recording(&mut self, path: &Path, bytes: u64) {
        if let Some(b) = self.file.take() {
            b.finish();
        }
        let b = self.multi.insert(0, indicatif::ProgressBar::new(bytes));
        b.set_style(
            indicatif::ProgressStyle::with_template(
                "{msg} [{bar:40}] {bytes}/{total_bytes} ({binary_bytes_per_sec}, {eta})",
            )
            .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar()),
        );
        b.set_message(
            path.file_name()
                .and_then(|n| n.to_str())
                .unwrap_or("")
                .to_owned(),
        );
        self.file = Some(b);
    }
    fn position(&mut self, bytes: u64) {
        if let Some(b) = &self.file
            && bytes > 0
        {
            b.set_position(bytes);
        }
    }
    fn episode(&mut self, index: usize, frames: usize) {
        self.episodes
            .set_message(format!("episode {index} committed ({frames} frames)"));
        self.episodes.tick();
    }
    fn warn(&mut self, message: &str) {
        let _ = self.multi.println(format!("warning: {message}"));
    }
}

/// Runs `hexo convert` with the default pipeline ([`Pipeline::default`]: the stage functions of
/// `hexo_dataset::convert::stages`).
///
/// # Errors
/// Fatal conversion errors.
pub fn run_convert(args: ConvertArgs) -> anyhow::Result<()> {
    let mut options = ConvertOptions {
        format: match args.format {
            FormatArg::LeRobotV3 => Format::LeRobotV3,
            FormatArg::LeRobotV21 => Format::LeRobotV21,
            FormatArg::DexVlaHdf5 => Format::DexVlaHdf5,
        },
        fps: args.fps,
        append: args.append,
        task: args.task,
        odometry: match args.odometry {
            OdometryArg::Auto => OdometryMode::Auto,
            OdometryArg::Recorded => OdometryMode::Recorded,
            OdometryArg::Rerun => OdometryMode::Rerun,
        },
        ..Default::default()
    };
    options.writer.video.codec = match args.codec {
        CodecArg::Av1 => Codec::Av1,
        CodecArg::H264 => Codec::H264,
    };
    options.writer.video.preset = args.preset;
    let mut bars = Bars::new();
    let started = std::time::Instant::now();
    let report = convert(
        &args.recordings,
        &args.out,
        &options,
        &Pipeline::default(),
        &mut bars,
    )?;
    if let Some(b) = bars.file.take() {
        b.finish();
    }
    bars.episodes.finish_and_clear();
    let wall = started.elapsed().as_secs_f64();
    let mut rec_s = 0.0;
    for r in &report.recordings {
        rec_s += r.seconds;
        println!(
            "{}: {} episodes committed, {} already in the dataset, {} dropped, {} frames",
            r.path.display(),
            r.committed.len(),
            r.skipped,
            r.dropped.len(),
            r.frames
        );
        for d in &r.dropped {
            println!("  dropped: {d}");
        }
        if let Some(d) = &r.damage {
            println!("  damaged: {d}");
        }
    }
    println!(
        "{}: {} episodes, {} frames ({}); {:.1} s of recordings in {:.1} s ({:.1}x real time)",
        args.out.display(),
        report.episodes,
        report.frames,
        options.format.name(),
        rec_s,
        wall,
        rec_s / wall.max(1e-9)
    );
    Ok(())
}

/// Runs `hexo dataset`.
///
/// # Errors
/// When the dataset cannot be read.
pub fn run_dataset(args: DatasetArgs) -> anyhow::Result<()> {
    match args.command {
        DatasetCommand::Check {
            dir,
            no_plots,
            json,
            no_collisions,
        } => {
            let cfg = CheckConfig {
                plots: !no_plots,
                ..Default::default()
            };
            let model = if no_collisions {
                None
            } else {
                match robot_collision_model() {
                    Ok(m) => Some(m),
                    Err(e) => {
                        eprintln!("self-collision replay not run: {e}");
                        None
                    }
                }
            };
            let mut checker = match &model {
                Some(m) => Some(MujocoSelfCollision::new(m)?),
                None => None,
            };
            let report = check_dataset(
                &dir,
                &cfg,
                checker
                    .as_mut()
                    .map(|c| c as &mut dyn hexo_dataset::check::CollisionChecker),
            )?;
            if json {
                println!("{}", serde_json::to_string_pretty(&report)?);
                return Ok(());
            }
            print!("{}", report.table());
            for e in &report.episodes {
                for n in &e.notes {
                    println!("  episode {}: {n}", e.index);
                }
            }
            if let Some(p) = report.episodes.first().and_then(|e| e.plot.as_ref()) {
                println!("plots: {}", p.parent().unwrap_or(Path::new(".")).display());
            }
            match &checker {
                Some(c) if c.pairs.is_empty() => {
                    println!(
                        "self-collision replay (MuJoCo, G1 collision primitives): no collisions"
                    );
                }
                Some(c) => {
                    println!(
                        "self-collision replay (MuJoCo, G1 collision primitives): colliding body pairs"
                    );
                    for ((a, b), n) in &c.pairs {
                        println!("  {a} – {b}: {n} frames");
                    }
                }
                None => println!("self-collision replay: not run"),
            }
        }
    }
    Ok(())
}
