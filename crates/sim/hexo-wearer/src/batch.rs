//! Writing a batch of episodes: `DIR/TASK_NNN.mcap` (one recording per episode, each starting
//! with its own home-pose calibration), `DIR/TASK_NNN.truth.csv` (ground truth,
//! [`crate::truth`]), `DIR/wearer.toml` (the resolved configuration) and `DIR/episodes.json`
//! (each episode's parameters and figures).

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::time::Instant;

use hexo_record::{
    Calibration, RecordingStats, Source as _, SourceError, Tap, Tapped, WriterOptions, record,
};

use crate::error::WearerError;
use crate::script::{EpisodeParams, Script, TaskKind};
use crate::source::{Rig, SourceTimings, WearerSource};
use crate::truth::{TruthWriter, truth_path};

/// What one recorded episode is.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct EpisodeSummary {
    /// Parameters.
    pub params: EpisodeParams,
    /// The recording.
    pub recording: PathBuf,
    /// Its ground truth.
    pub truth: PathBuf,
    /// Recording length, s.
    pub seconds: f64,
    /// Wall time to simulate and write it, s.
    pub wall_s: f64,
    /// File size, bytes.
    pub bytes: u64,
    /// Messages per topic.
    pub messages: BTreeMap<String, u64>,
    /// Where the time went.
    pub timings: SourceTimings,
}

/// Builds the live processing of one recording from its calibration (e.g. hexo-dataset's
/// `LiveOdometry`, the exoskeleton computer's online LiDAR odometry); `None`: nothing to run.
pub type LiveTap = dyn Fn(&Calibration) -> Result<Option<Box<dyn Tap>>, SourceError>;

/// Records one episode to `path` (and its ground truth beside it), with `live`'s processing
/// recorded beside the raw data.
///
/// # Errors
/// [`WearerError::Record`] (writing, or the source failing), [`WearerError::Io`],
/// [`WearerError::Unreachable`] for a scene the body cannot perform.
pub fn record_episode(
    rig: &mut Rig<'_>,
    params: EpisodeParams,
    path: &Path,
    live: Option<&LiveTap>,
    progress: &mut dyn FnMut(f64, f64),
) -> Result<EpisodeSummary, WearerError> {
    let started = Instant::now();
    let world = rig.world();
    let cfg = rig.config().clone();
    let script = Script::new(params.clone(), &cfg, &world.layout, &world.arms)?;
    let duration = script.duration;
    let truth = truth_path(path);
    let tw = TruthWriter::create(&truth)?;
    let mut src = WearerSource::new(rig, script, Some(tw));
    let tap = match (live, src.calibration()) {
        (Some(f), Some(cal)) => {
            f(&cal).map_err(|e| WearerError::Config(format!("live tap: {e}")))?
        }
        _ => None,
    };
    let mut on_progress = |t: hexo_core::Time| progress(t.as_secs_f64(), duration);
    let stats: RecordingStats = match tap {
        Some(tap) => record(
            &mut Tapped::new(&mut src, tap),
            path,
            &WriterOptions::default(),
            &mut on_progress,
        )?,
        None => record(&mut src, path, &WriterOptions::default(), &mut on_progress)?,
    };
    src.finish()?;
    let timings = src.timings();
    Ok(EpisodeSummary {
        params,
        recording: path.to_owned(),
        truth,
        seconds: duration,
        wall_s: started.elapsed().as_secs_f64(),
        bytes: stats.bytes,
        messages: stats.messages,
        timings,
    })
}

/// Records `episodes` episodes of `task` into `out` (created), episode `k` drawn from
/// `(seed, k)`. `progress(k, t, duration)` is called as each episode advances.
///
/// # Errors
/// As [`record_episode`]; [`WearerError::Io`] for the folder and the summary files.
pub fn record_episodes(
    rig: &mut Rig<'_>,
    task: TaskKind,
    episodes: u32,
    seed: u64,
    out: &Path,
    live: Option<&LiveTap>,
    progress: &mut dyn FnMut(u32, f64, f64),
) -> Result<Vec<EpisodeSummary>, WearerError> {
    let io = |path: &Path| {
        let path = path.to_owned();
        move |source| WearerError::Io { path, source }
    };
    std::fs::create_dir_all(out).map_err(io(out))?;
    let cfg = rig.config().clone();
    let toml_path = out.join("wearer.toml");
    std::fs::write(
        &toml_path,
        format!(
            "# hexo-wearer configuration used for these recordings (task {}, seed {seed})\n{}",
            task.name(),
            cfg.to_toml()?
        ),
    )
    .map_err(io(&toml_path))?;
    let mut done = Vec::new();
    for k in 0..episodes {
        let params = EpisodeParams::draw(&cfg, &rig.world().layout, task, seed, k)?;
        let path = out.join(format!("{}_{k:03}.mcap", task.name()));
        let s = record_episode(rig, params, &path, live, &mut |t, d| progress(k, t, d))?;
        done.push(s);
        let json_path = out.join("episodes.json");
        let text = serde_json::to_string_pretty(&done)
            .map_err(|e| WearerError::Config(format!("episodes.json: {e}")))?;
        std::fs::write(&json_path, text).map_err(io(&json_path))?;
    }
    Ok(done)
}
