//! Recordings → dataset episodes.
//!
//! ```text
//!  RecordingReader ─► calibrate ─► retarget ─► odometry ─► commands ─► Assembler ─► DatasetWriter
//!   (streamed)        Stage        Stage        Stage        Stage      resample to fps,
//!                                                                       cut at episode events
//! ```
//! Each stage is a [`Stage`] trait object built per recording by a [`StageFactory`] of the
//! [`Pipeline`]; [`stages`] holds the one function per stage that builds today's default.
//! Records flow in time order; a stage may emit new records (the retarget stage turns
//! `/exo/frame` into `/robot/joint_targets`, which carry the frames' flags on; odometry turns
//! `/livox/*` into `/odometry/pose`, commands turns poses into `/robot/base_command`) and may
//! delay them by less than [`ConvertOptions::max_latency_s`].
//!
//! When calibrate or retarget has work (an exoskeleton recording), three threads share it: the
//! reader ([`hexo_record::ReadAhead`]), those two stages and the calling thread (the other
//! stages, the assembler, the writer); records cross between them in batches, a few batches at
//! most waiting, so memory stays bounded. Stages are therefore `Send`. Otherwise everything
//! runs on the calling thread.
//!
//! The [`Assembler`] builds a frame at `t_k = t_begin + k / fps` for every `k` with
//! `t_k ≤ t_end` of each episode (`/hexo/episode` begin … end) once the recording has passed
//! `t_k + max_latency_s`:
//! - state: `/robot/joint_state` interpolated linearly at `t_k`; when the recording has none
//!   (an exoskeleton capture), the joint targets at `t_k − 1/fps` (what a robot tracking them
//!   would be at);
//! - action: the joint targets interpolated at `t_k` (waist, arms, hands; see
//!   [`crate::layout`]), then the base command interpolated at `t_k`;
//! - images: per camera the latest image at or before `t_k` (never one from the future);
//! - flags: OR of the targets' flags (and of exoskeleton frames that reach it) over
//!   `(t_k − 1/fps, t_k]`.
//!
//! A recording without episode events is one episode, with [`ConvertOptions::task`] as its task.
//! An episode still open when the recording ends (cut by a crash) is dropped and reported; a
//! discarded one is dropped.

use std::collections::VecDeque;
use std::path::{Path, PathBuf};
use std::sync::Arc;

use hexo_core::msg::BaseCommand;
use hexo_core::{Duration, Time};
use hexo_record::{
    Calibration, Camera, Damage, EpisodeEventKind, ReadAhead, Record, RecordError, RecordingInfo,
    RecordingReader,
};

use crate::error::{DatasetError, io};
use crate::journal::Format;
use crate::layout::{
    ACTION_DIM, ACTION_JOINTS, CameraLayout, Frame, Layout, STATE_DIM, action_joint_indices,
};
use crate::writer::{DatasetWriter, EpisodeMeta, WriterOptions};

/// One pipeline stage over time-ordered records. Stages are `Send`: conversion runs the first
/// ones (calibrate, retarget) on a thread of their own.
pub trait Stage: Send {
    /// Name for messages.
    fn name(&self) -> &'static str;
    /// Consumes one record and pushes what goes downstream (usually the record itself, plus
    /// what the stage derives from it) onto `out`.
    ///
    /// # Errors
    /// [`DatasetError::Stage`] when the stage cannot go on.
    fn process(&mut self, record: Record, out: &mut Vec<Record>) -> Result<(), DatasetError>;
    /// End of the recording: pushes anything still held.
    ///
    /// # Errors
    /// As `process`.
    fn finish(&mut self, _out: &mut Vec<Record>) -> Result<(), DatasetError> {
        Ok(())
    }
    /// Whether the stage consumes records of `topic` (rather than only passing them on). The
    /// reader does not decode the [`SKIPPABLE_TOPICS`] that no stage reads.
    fn reads(&self, _topic: &str) -> bool {
        false
    }
    /// Whether the stage passes every record on unchanged and holds nothing (conversion then
    /// leaves it out).
    fn passes_through(&self) -> bool {
        false
    }
}

/// Topics that only stages use (the assembler does not): the LiDAR scans and the LiDAR's IMU,
/// ~95 % of an exoskeleton recording's bytes. When no stage reads them (online odometry was
/// recorded), the reader skips decoding them.
pub const SKIPPABLE_TOPICS: [&str; 2] =
    [hexo_record::topics::LIDAR, hexo_record::topics::LIDAR_IMU];

/// Where the poses behind the base commands come from.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum OdometryMode {
    /// The recording's online `/odometry/pose` when it declares online odometry
    /// ([`RecordingInfo::odometry`]), else hexo-lio run on its scans.
    #[default]
    Auto,
    /// Always the recording's online poses; a recording without them is an error.
    Recorded,
    /// Always hexo-lio on the recording's scans when it has a LiDAR calibration (recorded
    /// poses are then dropped).
    Rerun,
}

/// What a stage factory gets to know about the recording.
pub struct StageContext<'a> {
    /// The recording file.
    pub path: &'a Path,
    /// Its `hexo.recording` metadata.
    pub info: &'a RecordingInfo,
    /// Its calibration attachment, if any.
    pub calibration: Option<&'a Calibration>,
    /// The conversion's options.
    pub options: &'a ConvertOptions,
}

/// Builds a stage for one recording.
pub type StageFactory = Box<dyn Fn(&StageContext<'_>) -> Result<Box<dyn Stage>, DatasetError>>;

/// The four pluggable stages, in order.
pub struct Pipeline {
    /// Applies calibration to raw device data ([`stages::calibrate`]).
    pub calibrate: StageFactory,
    /// Exoskeleton frames → G1 joint targets ([`stages::retarget`]).
    pub retarget: StageFactory,
    /// Mid-360 scans + IMU → `world_from_torso` poses ([`stages::odometry`]).
    pub odometry: StageFactory,
    /// Poses → base commands for the RL controller ([`stages::commands`]).
    pub commands: StageFactory,
}

impl Default for Pipeline {
    fn default() -> Self {
        Self {
            calibrate: Box::new(stages::calibrate),
            retarget: Box::new(stages::retarget),
            odometry: Box::new(stages::odometry),
            commands: Box::new(stages::commands),
        }
    }
}

/// The default stage builders: one function per stage. Replace a [`Pipeline`] field to plug in
/// another implementation without touching this crate.
pub mod stages;

/// A stage that passes every record on unchanged.
pub struct PassThrough(pub &'static str);

impl Stage for PassThrough {
    fn name(&self) -> &'static str {
        self.0
    }
    fn process(&mut self, record: Record, out: &mut Vec<Record>) -> Result<(), DatasetError> {
        out.push(record);
        Ok(())
    }
    fn passes_through(&self) -> bool {
        true
    }
}

/// Settings of the commands stage.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct CommandsConfig {
    /// Finite-difference window for velocities, s (default: 0.2).
    pub window_s: f64,
    /// Robot pelvis height commanded when the operator stands upright, m (default: 0.74).
    pub nominal_height_m: f64,
    /// Robot height change per metre of operator torso height change (default: 0.7, the G1 /
    /// adult torso-height ratio) [guess].
    pub height_scale: f64,
    /// Lowest commanded height, m (default: 0.40).
    pub min_height_m: f64,
    /// Highest commanded height, m (default: 0.78).
    pub max_height_m: f64,
    /// Recording time during which recorded `/robot/base_command`s are looked for before poses
    /// are used instead, s (default: 0.3).
    pub decide_s: f64,
}

impl Default for CommandsConfig {
    fn default() -> Self {
        Self {
            window_s: 0.2,
            nominal_height_m: 0.74,
            height_scale: 0.7,
            min_height_m: 0.40,
            max_height_m: 0.78,
            decide_s: 0.3,
        }
    }
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum CommandMode {
    Deciding,
    Recorded,
    FromPose,
}

/// Base commands from `world_from_torso` poses: heading-frame planar velocity and yaw rate by
/// finite differences over a window (stamped at the window's middle), and the commanded height
/// `nominal + scale · (z − z_standing)`, clamped, with `z_standing` the first pose's height.
pub struct CommandsFromPose {
    cfg: CommandsConfig,
    mode: CommandMode,
    first: Option<Time>,
    held: Vec<Record>,
    poses: VecDeque<(Time, nalgebra::Isometry3<f64>)>,
    z_standing: Option<f64>,
}

impl CommandsFromPose {
    /// New stage.
    #[must_use]
    pub fn new(cfg: CommandsConfig) -> Self {
        Self {
            cfg,
            mode: CommandMode::Deciding,
            first: None,
            held: vec![],
            poses: VecDeque::new(),
            z_standing: None,
        }
    }

    fn on_pose(&mut self, t: Time, pose: nalgebra::Isometry3<f64>, out: &mut Vec<Record>) {
        let z_stand = *self.z_standing.get_or_insert(pose.translation.z);
        self.poses.push_back((t, pose));
        let w = Duration::from_secs_f64(self.cfg.window_s);
        while self.poses.len() > 2 && t - self.poses[1].0 >= w {
            self.poses.pop_front();
        }
        let (t0, p0) = self.poses[0];
        let dt = (t - t0).as_secs_f64();
        if dt < 0.5 * self.cfg.window_s || dt <= 0.0 {
            return;
        }
        let yaw = |p: &nalgebra::Isometry3<f64>| p.rotation.euler_angles().2;
        let (y0, y1) = (yaw(&p0), yaw(&pose));
        let mut dy = y1 - y0;
        while dy > std::f64::consts::PI {
            dy -= std::f64::consts::TAU;
        }
        while dy < -std::f64::consts::PI {
            dy += std::f64::consts::TAU;
        }
        let heading = y0 + 0.5 * dy;
        let v = (pose.translation.vector - p0.translation.vector) / dt;
        let (s, c) = heading.sin_cos();
        let z_mid = 0.5 * (pose.translation.z + p0.translation.z);
        let height = (self.cfg.nominal_height_m + self.cfg.height_scale * (z_mid - z_stand))
            .clamp(self.cfg.min_height_m, self.cfg.max_height_m);
        out.push(Record::BaseCommand(BaseCommand {
            stamp: Time(t0.0 + (t.0 - t0.0) / 2),
            vx: c * v.x + s * v.y,
            vy: -s * v.x + c * v.y,
            yaw_rate: dy / dt,
            height,
        }));
    }
}

impl Stage for CommandsFromPose {
    fn name(&self) -> &'static str {
        "commands"
    }

    fn process(&mut self, record: Record, out: &mut Vec<Record>) -> Result<(), DatasetError> {
        let t = record.stamp();
        let first = *self.first.get_or_insert(t);
        if self.mode == CommandMode::Deciding {
            if matches!(record, Record::BaseCommand(_)) {
                self.mode = CommandMode::Recorded;
                out.append(&mut self.held);
            } else if (t - first).as_secs_f64() > self.cfg.decide_s {
                self.mode = CommandMode::FromPose;
                for r in std::mem::take(&mut self.held) {
                    if let Record::Pose(p) = &r {
                        self.on_pose(p.stamp, p.pose, out);
                    }
                    out.push(r);
                }
            } else {
                self.held.push(record);
                return Ok(());
            }
        }
        if self.mode == CommandMode::FromPose
            && let Record::Pose(p) = &record
        {
            self.on_pose(p.stamp, p.pose, out);
        }
        out.push(record);
        Ok(())
    }

    fn finish(&mut self, out: &mut Vec<Record>) -> Result<(), DatasetError> {
        if self.mode == CommandMode::Deciding {
            self.mode = CommandMode::FromPose;
            for r in std::mem::take(&mut self.held) {
                if let Record::Pose(p) = &r {
                    self.on_pose(p.stamp, p.pose, out);
                }
                out.push(r);
            }
        }
        Ok(())
    }
}

/// Conversion settings (saved beside the dataset in `meta/hexo/dataset.json`).
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ConvertOptions {
    /// Output format (default: LeRobot v3.0).
    pub format: Format,
    /// Dataset rate, frames/s (default: 30).
    pub fps: u32,
    /// Add to a dataset holding episodes of other recordings (default: false; without it such a
    /// dataset is refused, while rerunning the same conversion always resumes).
    pub append: bool,
    /// Task text for recordings without episode events (default: none: such recordings fail).
    pub task: Option<String>,
    /// How long records may lag behind the recording's newest time through the stages, s
    /// (default: 0.5).
    pub max_latency_s: f64,
    /// Height used when a recording has neither base commands nor poses, m (default: 0.74).
    pub default_height_m: f64,
    /// Robot type string of the dataset (default: `Unitree_G1_Inspire`).
    pub robot_type: String,
    /// Where the poses come from (default: `auto`).
    pub odometry: OdometryMode,
    /// Commands stage settings.
    pub commands: CommandsConfig,
    /// Writer settings (video codec, …).
    pub writer: WriterOptions,
}

impl Default for ConvertOptions {
    fn default() -> Self {
        Self {
            format: Format::LeRobotV3,
            fps: 30,
            append: false,
            task: None,
            max_latency_s: 0.5,
            default_height_m: 0.74,
            robot_type: "Unitree_G1_Inspire".to_owned(),
            odometry: OdometryMode::Auto,
            commands: CommandsConfig::default(),
            writer: WriterOptions::default(),
        }
    }
}

/// Progress callbacks (the CLI draws bars with them).
pub trait Progress {
    /// A recording starts (`bytes`: its size).
    fn recording(&mut self, _path: &Path, _bytes: u64) {}
    /// Bytes of the current recording read so far.
    fn position(&mut self, _bytes: u64) {}
    /// An episode was committed.
    fn episode(&mut self, _index: usize, _frames: usize) {}
    /// Something was skipped or dropped.
    fn warn(&mut self, _message: &str) {}
}

/// No progress output.
pub struct NoProgress;
impl Progress for NoProgress {}

/// What happened to one recording.
#[derive(Clone, Debug, Default, PartialEq, serde::Serialize)]
pub struct RecordingReport {
    /// The file.
    pub path: PathBuf,
    /// Dataset indices of the episodes committed now.
    pub committed: Vec<usize>,
    /// Episodes already in the dataset (resume / de-duplication).
    pub skipped: usize,
    /// Episodes dropped, with why.
    pub dropped: Vec<String>,
    /// Where the recording is damaged, if it is.
    pub damage: Option<String>,
    /// Frames written.
    pub frames: usize,
    /// Recording time covered, s.
    pub seconds: f64,
}

/// What a conversion did.
#[derive(Clone, Debug, Default, PartialEq, serde::Serialize)]
pub struct ConvertReport {
    /// Per recording.
    pub recordings: Vec<RecordingReport>,
    /// Episodes in the dataset now.
    pub episodes: usize,
    /// Frames in the dataset now.
    pub frames: usize,
}

/// Unique key of an input episode.
#[must_use]
pub fn episode_key(path: &Path, file_len: u64, episode: u32) -> String {
    format!(
        "{}:{file_len}:{episode}",
        path.file_name()
            .and_then(|n| n.to_str())
            .unwrap_or("recording")
    )
}

/// Reads the start of a recording to find its cameras and their image sizes.
///
/// # Errors
/// Recording errors.
pub fn probe_layout(path: &Path, options: &ConvertOptions) -> Result<Layout, DatasetError> {
    let mut reader = RecordingReader::open(path)?;
    // A complete recording's summary says which cameras it has: only their chunks are read, up
    // to the first image of each. A recording without one (cut by a crash) is read for 3 s.
    let camera_topics = Camera::ALL.map(hexo_record::topics::camera);
    let (wanted, limit_s): (Vec<Camera>, f64) = match reader.summary_counts() {
        Some(counts) => {
            let others: Vec<&str> = counts
                .keys()
                .map(String::as_str)
                .filter(|t| !camera_topics.contains(t))
                .collect();
            reader.skip_topics(&others);
            let present = Camera::ALL.into_iter().filter(|&c| {
                counts
                    .get(hexo_record::topics::camera(c))
                    .is_some_and(|&n| n > 0)
            });
            (present.collect(), f64::INFINITY)
        }
        None => {
            reader.skip_topics(&SKIPPABLE_TOPICS);
            (Camera::ALL.to_vec(), 3.0)
        }
    };
    let mut sizes: [Option<(u32, u32)>; 3] = [None; 3];
    let mut first: Option<Time> = None;
    while !wanted.iter().all(|c| sizes[c.index()].is_some()) {
        let Some(e) = reader.next() else { break };
        let e = match e {
            Ok(e) => e,
            Err(RecordError::Damaged(_)) => break,
            Err(err) => return Err(err.into()),
        };
        let t0 = *first.get_or_insert(e.log_time);
        if let Record::Image(img) = &e.record
            && sizes[img.camera.index()].is_none()
        {
            let rgb = hexo_record::jpeg::decode_jpeg(&img.data)?;
            sizes[img.camera.index()] = Some((rgb.width, rgb.height));
        }
        if (e.log_time - t0).as_secs_f64() > limit_s {
            break;
        }
    }
    let cameras = Camera::ALL
        .iter()
        .filter_map(|&camera| {
            sizes[camera.index()].map(|(width, height)| CameraLayout {
                camera,
                width,
                height,
            })
        })
        .collect();
    Ok(Layout {
        fps: options.fps,
        robot_type: options.robot_type.clone(),
        cameras,
    })
}

/// Converts recordings into the dataset at `out` (created, resumed or appended to).
///
/// # Errors
/// Fatal errors only (the dataset folder cannot be written, an incompatible dataset); per-episode
/// problems and damaged recordings are in the report.
pub fn convert(
    recordings: &[PathBuf],
    out: &Path,
    options: &ConvertOptions,
    pipeline: &Pipeline,
    progress: &mut dyn Progress,
) -> Result<ConvertReport, DatasetError> {
    let Some(first) = recordings.first() else {
        return Err(DatasetError::Incompatible {
            path: out.to_owned(),
            reason: "no recordings given".to_owned(),
        });
    };
    let layout = probe_layout(first, options)?;
    let mut writer =
        DatasetWriter::open(out, options.format, layout.clone(), options.writer.clone())?;
    if !options.append {
        let prefixes: Vec<String> = recordings
            .iter()
            .map(|p| episode_key(p, std::fs::metadata(p).map(|m| m.len()).unwrap_or(0), 0))
            .map(|k| {
                k.rsplit_once(':')
                    .map(|(a, _)| format!("{a}:"))
                    .unwrap_or_default()
            })
            .collect();
        let foreign = writer
            .journal()
            .episodes()
            .iter()
            .filter(|e| !prefixes.iter().any(|p| e.key.starts_with(p)))
            .count();
        if foreign > 0 {
            return Err(DatasetError::Incompatible {
                path: out.to_owned(),
                reason: format!(
                    "dataset holds {foreign} episodes of other recordings; pass --append to add to it"
                ),
            });
        }
    }
    let mut report = ConvertReport::default();
    // Each recording after the first is opened, and its reading started, once the one before
    // has been read, while that one's last episode is committed. An error opening it is
    // returned after that commit.
    let open = |i: usize| {
        recordings
            .get(i)
            .map(|p| open_recording(p, options, pipeline))
    };
    let mut next = open(0);
    let mut i = 0;
    while let Some(opened) = next.take() {
        let read = read_recording(opened?, &mut writer, options, progress)?;
        i += 1;
        next = open(i);
        report
            .recordings
            .push(finish_recording(read, &mut writer, progress)?);
    }
    let summary = writer.finish()?;
    report.episodes = summary.episodes;
    report.frames = summary.frames;
    Ok(report)
}

/// A recording opened for conversion: its stages built and, when it has front stages, its
/// reader and front stages already running on their threads (so the next recording reads ahead
/// while the last episode of the one before is committed).
struct Opened {
    path: PathBuf,
    file_len: u64,
    info: RecordingInfo,
    later: Vec<Box<dyn Stage>>,
    front: Front,
}

/// Where an opened recording's records come from.
enum Front {
    /// Read and run on the converting thread (no front stages).
    Inline(Box<RecordingReader>),
    /// From the front-stages thread.
    Threaded {
        rx: std::sync::mpsc::Receiver<FrontMsg>,
        worker: std::thread::JoinHandle<()>,
    },
}

/// Opens `path`, builds its stages and, with front stages, starts its reader and front stages
/// on threads of their own.
fn open_recording(
    path: &Path,
    options: &ConvertOptions,
    pipeline: &Pipeline,
) -> Result<Opened, DatasetError> {
    let mut reader = RecordingReader::open(path)?;
    let info = reader
        .info()
        .cloned()
        .ok_or_else(|| DatasetError::Incompatible {
            path: path.to_owned(),
            reason: "not a hexo recording (no hexo.recording metadata)".to_owned(),
        })?;
    let calibration = reader.calibration().cloned();
    let ctx = StageContext {
        path,
        info: &info,
        calibration: calibration.as_ref(),
        options,
    };
    // The front stages (calibrate, retarget: the per-frame work) and the later ones. Stages
    // that only pass records on are left out.
    let mut front: Vec<Box<dyn Stage>> =
        vec![(pipeline.calibrate)(&ctx)?, (pipeline.retarget)(&ctx)?];
    let mut later: Vec<Box<dyn Stage>> =
        vec![(pipeline.odometry)(&ctx)?, (pipeline.commands)(&ctx)?];
    front.retain(|s| !s.passes_through());
    later.retain(|s| !s.passes_through());
    let unread: Vec<&str> = SKIPPABLE_TOPICS
        .into_iter()
        .filter(|topic| !front.iter().chain(&later).any(|s| s.reads(topic)))
        .collect();
    reader.skip_topics(&unread);
    let file_len = reader.file_len();
    // With front stages, three threads: the reader (decompressing and decoding), the front
    // stages and the converting one (the later stages, the assembler and the writer). Records
    // cross in batches; at most a few batches wait between two threads. Without front stages
    // all runs on the converting thread (a hand-off that saves no work costs more than it
    // saves).
    let front = if front.is_empty() {
        Front::Inline(Box::new(reader))
    } else {
        let reader = ReadAhead::new(reader)?;
        let (tx, rx) = std::sync::mpsc::sync_channel(QUEUED_BATCHES);
        let worker = std::thread::Builder::new()
            .name("hexo-front-stages".to_owned())
            .spawn(move || {
                run_front(Entries::Ahead(reader), front, &mut |msg| {
                    tx.send(msg).is_ok()
                });
            })
            .map_err(io(path))?;
        Front::Threaded { rx, worker }
    };
    Ok(Opened {
        path: path.to_owned(),
        file_len,
        info,
        later,
        front,
    })
}

/// A recording read to its end: what remains is flushing its later stages and its assembler
/// ([`finish_recording`]), which commits its last episode.
struct ReadRecording {
    later: Vec<Box<dyn Stage>>,
    asm: Assembler,
    report: RecordingReport,
    span: Option<(Time, Time)>,
}

/// Reads an opened recording to its end through its stages and the assembler (episodes that
/// end before it are committed on the way).
fn read_recording(
    opened: Opened,
    writer: &mut DatasetWriter,
    options: &ConvertOptions,
    progress: &mut dyn Progress,
) -> Result<ReadRecording, DatasetError> {
    let Opened {
        path,
        file_len,
        info,
        mut later,
        front,
    } = opened;
    let path = path.as_path();
    let mut report = RecordingReport {
        path: path.to_owned(),
        ..Default::default()
    };
    progress.recording(path, file_len);
    let mut asm = Assembler::new(path, file_len, &info, writer.layout(), options);
    let mut first: Option<Time> = None;
    let mut last = Time::ZERO;
    let mut bufs: Vec<Vec<Record>> = vec![Vec::new(); later.len() + 1];
    let mut handle = |msg: FrontMsg| -> Result<(), DatasetError> {
        match msg {
            FrontMsg::Batch {
                records,
                marks,
                position,
            } => {
                let mut records = records.into_iter();
                for (t, n) in marks {
                    first.get_or_insert(t);
                    last = last.max(t);
                    asm.watermark = asm.watermark.max(t);
                    for r in records.by_ref().take(n) {
                        push_through(
                            r,
                            &mut later,
                            &mut bufs,
                            &mut asm,
                            writer,
                            progress,
                            &mut report,
                        )?;
                    }
                }
                progress.position(position);
            }
            FrontMsg::Stopped(RecordError::Damaged(d)) => {
                let msg = d.to_string();
                progress.warn(&msg);
                report.damage = Some(msg);
                asm.damage = Some(d);
            }
            FrontMsg::Stopped(e) => {
                let msg = e.to_string();
                progress.warn(&msg);
                report.damage = Some(msg);
            }
            FrontMsg::Failed(e) => return Err(e),
        }
        Ok(())
    };
    match front {
        Front::Inline(reader) => {
            // Nothing costly per record: reading on this thread is faster than handing records
            // over (allocated on one thread, freed on another).
            let mut failed = None;
            run_front(
                Entries::Inline(*reader),
                Vec::new(),
                &mut |msg| match handle(msg) {
                    Ok(()) => true,
                    Err(e) => {
                        failed = Some(e);
                        false
                    }
                },
            );
            if let Some(e) = failed {
                return Err(e);
            }
        }
        Front::Threaded { rx, worker } => {
            // On an error the receiver is dropped: the front thread stops at its next batch.
            for msg in rx {
                handle(msg)?;
            }
            worker.join().map_err(|_| DatasetError::Stage {
                stage: "front stages",
                time: Time::ZERO,
                reason: format!("{}: the thread panicked", path.display()),
            })?;
        }
    }
    Ok(ReadRecording {
        later,
        asm,
        report,
        span: first.map(|f| (f, last)),
    })
}

/// Flushes a read recording's later stages and its assembler, committing its last episode.
fn finish_recording(
    read: ReadRecording,
    writer: &mut DatasetWriter,
    progress: &mut dyn Progress,
) -> Result<RecordingReport, DatasetError> {
    let ReadRecording {
        mut later,
        mut asm,
        mut report,
        span,
    } = read;
    // The front stages' remains came last; then the later stages', in order.
    for r in flush(&mut later)? {
        asm.push(r, writer, &mut *progress, &mut report)?;
    }
    asm.finish(writer, progress, &mut report)?;
    report.seconds = span.map_or(0.0, |(f, l)| (l - f).as_secs_f64());
    Ok(report)
}

/// Batches waiting between two threads at most.
const QUEUED_BATCHES: usize = 4;

/// What the front-stages thread sends on.
enum FrontMsg {
    /// Records out of the front stages; `marks` holds, per input entry in order, its log time
    /// and how many of `records` came out of it.
    Batch {
        records: Vec<Record>,
        marks: Vec<(Time, usize)>,
        /// The reader's file position after the batch.
        position: u64,
    },
    /// Reading stopped at this error (damage); what was read before it has been sent.
    Stopped(RecordError),
    /// A stage failed: the conversion of this recording stops.
    Failed(DatasetError),
}

/// The front stages' loop: reads entries, runs them through `front` and hands the results to
/// `emit` in batches (`emit` returns false when the consumer stopped); what the stages hold at
/// the end comes last, as a batch stamped with the last entry's time.
fn run_front(
    mut reader: Entries,
    mut front: Vec<Box<dyn Stage>>,
    emit: &mut dyn FnMut(FrontMsg) -> bool,
) {
    let mut bufs: Vec<Vec<Record>> = vec![Vec::new(); front.len() + 1];
    let mut records = Vec::new();
    let mut marks = Vec::new();
    let mut weight = 0;
    let mut sent = 0;
    let mut stopped = None;
    // Latest entry time (the stamp of what the stages flush at the end).
    let mut last = Time::ZERO;
    while let Some(entry) = reader.next() {
        let e = match entry {
            Ok(e) => e,
            Err(e) => {
                stopped = Some(e);
                break;
            }
        };
        last = last.max(e.log_time);
        weight += hexo_record::record_weight(&e.record);
        bufs[0].clear();
        bufs[0].push(e.record);
        if let Err(err) = run_chain(&mut front, &mut bufs) {
            emit(FrontMsg::Failed(err));
            return;
        }
        let out = &mut bufs[front.len()];
        marks.push((e.log_time, out.len()));
        records.append(out);
        if weight >= hexo_record::batch_weight_limit(sent) {
            weight = 0;
            sent += 1;
            let batch = FrontMsg::Batch {
                records: std::mem::take(&mut records),
                marks: std::mem::take(&mut marks),
                position: reader.position(),
            };
            if !emit(batch) {
                return; // the consumer stopped
            }
        }
    }
    let batch = FrontMsg::Batch {
        records,
        marks,
        position: reader.position(),
    };
    if !emit(batch) {
        return;
    }
    if let Some(e) = stopped
        && !emit(FrontMsg::Stopped(e))
    {
        return;
    }
    emit(match flush(&mut front) {
        Ok(records) => FrontMsg::Batch {
            marks: vec![(last, records.len())],
            records,
            position: reader.position(),
        },
        Err(e) => FrontMsg::Failed(e),
    });
}

/// A recording's entries, read on the calling thread or on one of their own.
enum Entries {
    Inline(RecordingReader),
    Ahead(ReadAhead),
}

impl Entries {
    fn position(&self) -> u64 {
        match self {
            Entries::Inline(r) => r.position(),
            Entries::Ahead(r) => r.position(),
        }
    }
}

impl Iterator for Entries {
    type Item = Result<hexo_record::Entry, RecordError>;

    fn next(&mut self) -> Option<Self::Item> {
        match self {
            Entries::Inline(r) => r.next(),
            Entries::Ahead(r) => r.next(),
        }
    }
}

/// Runs the records in `bufs[0]` through `chain`; the output is in `bufs[chain.len()]`.
fn run_chain(chain: &mut [Box<dyn Stage>], bufs: &mut [Vec<Record>]) -> Result<(), DatasetError> {
    for (i, stage) in chain.iter_mut().enumerate() {
        let (head, tail) = bufs.split_at_mut(i + 1);
        let (inp, out) = (&mut head[i], &mut tail[0]);
        out.clear();
        for r in inp.drain(..) {
            stage.process(r, out)?;
        }
    }
    Ok(())
}

/// Ends `chain`: each stage's [`Stage::finish`] output, in stage order, run through the stages
/// after it.
fn flush(chain: &mut [Box<dyn Stage>]) -> Result<Vec<Record>, DatasetError> {
    let mut all = Vec::new();
    for i in 0..chain.len() {
        let mut pending = Vec::new();
        chain[i].finish(&mut pending)?;
        for stage in chain.iter_mut().skip(i + 1) {
            let mut next = Vec::new();
            for r in pending.drain(..) {
                stage.process(r, &mut next)?;
            }
            pending = next;
        }
        all.append(&mut pending);
    }
    Ok(all)
}

/// Runs one record through the stage chain into the assembler.
fn push_through(
    record: Record,
    chain: &mut [Box<dyn Stage>],
    bufs: &mut [Vec<Record>],
    asm: &mut Assembler,
    writer: &mut DatasetWriter,
    progress: &mut dyn Progress,
    report: &mut RecordingReport,
) -> Result<(), DatasetError> {
    bufs[0].clear();
    bufs[0].push(record);
    run_chain(chain, bufs)?;
    let n = chain.len();
    for r in bufs[n].drain(..) {
        asm.push(r, writer, progress, report)?;
    }
    Ok(())
}

/// Time-ordered samples of one continuous signal.
#[derive(Default)]
struct Signal {
    samples: VecDeque<(Time, Vec<f64>)>,
}

impl Signal {
    fn push(&mut self, t: Time, v: Vec<f64>) {
        // Out-of-order samples (a stage's delayed output) are inserted in place.
        let pos = self
            .samples
            .iter()
            .rposition(|(s, _)| *s <= t)
            .map_or(0, |i| i + 1);
        self.samples.insert(pos, (t, v));
    }

    fn is_empty(&self) -> bool {
        self.samples.is_empty()
    }

    /// Linear interpolation at `t`, holding the first/last sample outside their span.
    fn at(&self, t: Time, out: &mut [f64]) -> bool {
        let Some(i) = self.samples.iter().rposition(|(s, _)| *s <= t) else {
            return match self.samples.front() {
                Some((_, v)) => {
                    copy(out, v);
                    true
                }
                None => false,
            };
        };
        let (t0, v0) = &self.samples[i];
        match self.samples.get(i + 1) {
            Some((t1, v1)) if *t1 > *t0 => {
                #[allow(clippy::cast_precision_loss)]
                let a = (t.0 - t0.0) as f64 / (t1.0 - t0.0) as f64;
                for (k, o) in out.iter_mut().enumerate() {
                    let (x0, x1) = (
                        v0.get(k).copied().unwrap_or(0.0),
                        v1.get(k).copied().unwrap_or(0.0),
                    );
                    *o = x0 + a * (x1 - x0);
                }
            }
            _ => copy(out, v0),
        }
        true
    }

    /// Drops samples no longer needed for times ≥ `t` (keeps the last one at or before it).
    fn prune_before(&mut self, t: Time) {
        while self.samples.len() > 1 && self.samples[1].0 <= t {
            self.samples.pop_front();
        }
    }
}

fn copy(out: &mut [f64], v: &[f64]) {
    for (k, o) in out.iter_mut().enumerate() {
        *o = v.get(k).copied().unwrap_or(0.0);
    }
}

struct Window {
    meta: EpisodeMeta,
    episode: u32,
    begin: Time,
    end: Option<Time>,
    next_k: i64,
    started: bool,
    skip: bool,
    failed: Option<String>,
}

/// Resamples the record stream at the dataset rate and cuts it into episodes (see the module
/// docs for the rules).
pub struct Assembler {
    path: PathBuf,
    file_len: u64,
    info: RecordingInfo,
    fps: u32,
    period: Duration,
    lag: Duration,
    cameras: Vec<Camera>,
    default_height: f64,
    default_task: Option<String>,
    windows: VecDeque<Window>,
    saw_events: bool,
    targets: Signal,
    state: Signal,
    base: Signal,
    images: Vec<VecDeque<(Time, Arc<Vec<u8>>)>>,
    flags: VecDeque<(Time, u32)>,
    saw_exo: bool,
    warned_base: bool,
    /// Newest time read from the recording.
    pub watermark: Time,
    /// Damage of the recording, if reading stopped early.
    pub damage: Option<Damage>,
    action_idx: [usize; ACTION_JOINTS],
    scratch: Vec<f64>,
}

impl Assembler {
    /// New assembler for one recording.
    #[must_use]
    pub fn new(
        path: &Path,
        file_len: u64,
        info: &RecordingInfo,
        layout: &Layout,
        options: &ConvertOptions,
    ) -> Self {
        Self {
            path: path.to_owned(),
            file_len,
            info: info.clone(),
            fps: layout.fps,
            period: Duration(1_000_000_000 / i64::from(layout.fps.max(1))),
            lag: Duration::from_secs_f64(options.max_latency_s),
            cameras: layout.cameras.iter().map(|c| c.camera).collect(),
            default_height: options.default_height_m,
            default_task: options.task.clone(),
            windows: VecDeque::new(),
            saw_events: false,
            targets: Signal::default(),
            state: Signal::default(),
            base: Signal::default(),
            images: layout.cameras.iter().map(|_| VecDeque::new()).collect(),
            flags: VecDeque::new(),
            saw_exo: false,
            warned_base: false,
            watermark: Time::ZERO,
            damage: None,
            action_idx: action_joint_indices(),
            scratch: vec![0.0; STATE_DIM],
        }
    }

    fn frame_time(&self, w: &Window, k: i64) -> Time {
        // Exact in integer ns: begin + k·1e9/fps.
        Time(w.begin.0 + k * 1_000_000_000 / i64::from(self.fps.max(1)))
    }

    fn open_window(&mut self, episode: u32, begin: Time, task: String, writer: &DatasetWriter) {
        let key = crate::convert::episode_key(&self.path, self.file_len, episode);
        let skip = writer.contains(&key);
        self.windows.push_back(Window {
            meta: EpisodeMeta {
                key,
                task,
                source: self.info.source,
                recording: self
                    .path
                    .file_name()
                    .and_then(|n| n.to_str())
                    .unwrap_or("")
                    .to_owned(),
                recording_episode: episode,
                success: false,
                simulated: self.info.simulated,
            },
            episode,
            begin,
            end: None,
            next_k: 0,
            started: false,
            skip,
            failed: None,
        });
    }

    /// Feeds one record.
    ///
    /// # Errors
    /// Fatal writer errors.
    pub fn push(
        &mut self,
        record: Record,
        writer: &mut DatasetWriter,
        progress: &mut dyn Progress,
        report: &mut RecordingReport,
    ) -> Result<(), DatasetError> {
        match record {
            Record::JointTargets(m) => {
                self.flags.push_back((m.stamp, m.flags));
                self.targets.push(m.stamp, m.position);
            }
            Record::RobotState(m) => self.state.push(m.stamp, m.position),
            Record::BaseCommand(b) => self
                .base
                .push(b.stamp, vec![b.vx, b.vy, b.yaw_rate, b.height]),
            Record::Exo(e) => {
                self.saw_exo = true;
                if e.flags != 0 {
                    self.flags.push_back((e.stamp, e.flags));
                }
            }
            Record::Image(img) => {
                if let Some(i) = self.cameras.iter().position(|c| *c == img.camera) {
                    self.images[i].push_back((img.stamp, Arc::new(img.data)));
                }
            }
            Record::Episode(ev) => {
                self.saw_events = true;
                match ev.kind {
                    EpisodeEventKind::Begin => {
                        let task = if ev.task.is_empty() {
                            self.default_task.clone().unwrap_or_default()
                        } else {
                            ev.task
                        };
                        self.open_window(ev.episode, ev.stamp, task, writer);
                    }
                    EpisodeEventKind::End => {
                        if let Some(w) = self
                            .windows
                            .iter_mut()
                            .rev()
                            .find(|w| w.episode == ev.episode && w.end.is_none())
                        {
                            w.end = Some(ev.stamp);
                            w.meta.success = ev.success;
                        }
                    }
                    EpisodeEventKind::Discard => {
                        if let Some(pos) = self.windows.iter().position(|w| w.episode == ev.episode)
                        {
                            let w = self.windows.remove(pos);
                            if w.is_some_and(|w| w.started && !w.skip) {
                                writer.abort();
                            }
                            report
                                .dropped
                                .push(format!("episode {}: discarded by the operator", ev.episode));
                        }
                    }
                }
            }
            _ => {}
        }
        self.drain(writer, progress, report, false)
    }

    /// End of the recording: emits what is left, drops an episode left open.
    ///
    /// # Errors
    /// Fatal writer errors.
    pub fn finish(
        &mut self,
        writer: &mut DatasetWriter,
        progress: &mut dyn Progress,
        report: &mut RecordingReport,
    ) -> Result<(), DatasetError> {
        if !self.saw_events && self.windows.is_empty() {
            // One episode spanning the recording.
            let first = [
                self.targets.samples.front().map(|s| s.0),
                self.state.samples.front().map(|s| s.0),
            ]
            .into_iter()
            .flatten()
            .min();
            if let Some(begin) = first {
                match self.default_task.clone() {
                    Some(task) => {
                        self.open_window(0, begin, task, writer);
                        if let Some(w) = self.windows.back_mut() {
                            w.end = Some(self.watermark);
                            w.meta.success = true;
                        }
                    }
                    None => report.dropped.push(
                        "recording has no episode events; pass --task to convert it as one episode"
                            .to_owned(),
                    ),
                }
            }
        }
        self.drain(writer, progress, report, true)
    }

    fn fail_front(
        &mut self,
        writer: &mut DatasetWriter,
        reason: String,
        report: &mut RecordingReport,
        progress: &mut dyn Progress,
    ) {
        if let Some(w) = self.windows.pop_front() {
            if w.started && !w.skip {
                writer.abort();
            }
            let msg = format!("episode {} dropped: {reason}", w.episode);
            progress.warn(&format!("{msg} ({})", self.path.display()));
            report.dropped.push(msg);
        }
    }

    fn drain(
        &mut self,
        writer: &mut DatasetWriter,
        progress: &mut dyn Progress,
        report: &mut RecordingReport,
        final_: bool,
    ) -> Result<(), DatasetError> {
        loop {
            let Some(w) = self.windows.front() else { break };
            if let Some(reason) = w.failed.clone() {
                self.fail_front(writer, reason, report, progress);
                continue;
            }
            if w.skip {
                // Already committed: nothing to build, done once its end is known.
                if w.end.is_some() || final_ {
                    let done = w.end.is_some();
                    self.windows.pop_front();
                    if done {
                        writer.note_skipped();
                        report.skipped += 1;
                    }
                    continue;
                }
                break;
            }
            let t = self.frame_time(w, w.next_k);
            if let Some(end) = w.end
                && t > end
            {
                // Episode complete.
                let Some(w) = self.windows.pop_front() else {
                    break;
                };
                if w.started {
                    let frames = writer.current_len();
                    if let Some(idx) = writer.end()? {
                        report.committed.push(idx);
                        report.frames += frames;
                        progress.episode(idx, frames);
                    }
                }
                continue;
            }
            if !final_ && self.watermark < t + self.lag {
                break;
            }
            if final_ && w.end.is_none() {
                let why = match &self.damage {
                    Some(d) => format!(
                        "the recording is cut at byte {} before the episode ended",
                        d.offset
                    ),
                    None => "the recording ends before the episode ended".to_owned(),
                };
                self.fail_front(writer, why, report, progress);
                continue;
            }
            let (started, no_task) = (w.started, w.meta.task.is_empty());
            if no_task {
                self.fail_front(
                    writer,
                    "no task text (pass --task)".to_owned(),
                    report,
                    progress,
                );
                continue;
            }
            match self.build_frame(t) {
                Ok(frame) => {
                    if !started {
                        let Some(meta) = self.windows.front().map(|w| w.meta.clone()) else {
                            break;
                        };
                        writer.begin(meta)?;
                        if let Some(w) = self.windows.front_mut() {
                            w.started = true;
                        }
                    }
                    if let Err(e) = writer.push(&frame) {
                        match e {
                            DatasetError::SizeMismatch { .. } | DatasetError::Record(_) => {
                                self.fail_front(writer, format!("at {t}: {e}"), report, progress);
                                continue;
                            }
                            other => return Err(other),
                        }
                    }
                    if let Some(w) = self.windows.front_mut() {
                        w.next_k += 1;
                    }
                }
                Err(reason) => {
                    self.fail_front(writer, format!("at {t}: {reason}"), report, progress);
                }
            }
        }
        self.prune();
        Ok(())
    }

    fn prune(&mut self) {
        let keep_from = match self.windows.front() {
            Some(w) => self.frame_time(w, w.next_k) - self.period,
            None => self.watermark - self.lag - self.lag,
        };
        self.targets.prune_before(keep_from);
        self.state.prune_before(keep_from);
        self.base.prune_before(keep_from);
        for q in &mut self.images {
            while q.len() > 1 && q[1].0 <= keep_from {
                q.pop_front();
            }
        }
        while self.flags.front().is_some_and(|(t, _)| *t <= keep_from) {
            self.flags.pop_front();
        }
    }

    fn build_frame(&mut self, t: Time) -> Result<Frame, String> {
        let mut state = [0f32; STATE_DIM];
        let mut action = [0f32; ACTION_DIM];
        if self.targets.is_empty() {
            return Err(if self.saw_exo {
                "the recording has exoskeleton frames but no /robot/joint_targets: the retarget stage \
                 (hexo_dataset::convert::stages::retarget) is not wired in this build"
                    .to_owned()
            } else {
                "no /robot/joint_targets in the recording".to_owned()
            });
        }
        let q = &mut self.scratch;
        self.targets.at(t, q);
        #[allow(clippy::cast_possible_truncation)]
        for (k, &i) in self.action_idx.iter().enumerate() {
            action[k] = q[i] as f32;
        }
        if self.state.is_empty() {
            self.targets.at(t - self.period, q);
        } else {
            self.state.at(t, q);
        }
        #[allow(clippy::cast_possible_truncation)]
        for (s, v) in state.iter_mut().zip(q.iter()) {
            *s = *v as f32;
        }
        let mut b = [0.0, 0.0, 0.0, self.default_height];
        if !self.base.at(t, &mut b) && !self.warned_base {
            self.warned_base = true;
            tracing::warn!(
                "{}: no base commands or poses; using zero velocity and height {} m",
                self.path.display(),
                self.default_height
            );
        }
        #[allow(clippy::cast_possible_truncation)]
        for (k, v) in b.iter().enumerate() {
            action[ACTION_JOINTS + k] = *v as f32;
        }
        let mut images = Vec::with_capacity(self.cameras.len());
        for (i, q) in self.images.iter().enumerate() {
            let img = q.iter().rev().find(|(s, _)| *s <= t).or_else(|| q.front());
            match img {
                Some((_, data)) => images.push(data.clone()),
                None => return Err(format!("camera {} has no image", self.cameras[i].name())),
            }
        }
        let lo = t - self.period;
        let flags = self
            .flags
            .iter()
            .filter(|(s, _)| *s > lo && *s <= t)
            .fold(0u32, |a, (_, f)| a | f);
        Ok(Frame {
            state,
            action,
            images,
            flags,
            source_time: t,
        })
    }
}
