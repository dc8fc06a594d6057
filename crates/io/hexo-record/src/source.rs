//! Where records come from: the [`Source`] trait (simulator, exoskeleton, Mid-360, cameras, the
//! G1 itself all plug in here), [`record`] which drains a source into a file, and two sources
//! that ship with this crate: [`ReplaySource`] (an existing recording) and [`TestPatternSource`]
//! (a deterministic, documented test signal for pipelines and benchmarks, like a video test
//! card; it is not a simulation of anything).

use std::f64::consts::TAU;
use std::path::Path;

use hexo_core::msg::{BaseCommand, ImuSample, JointState, LidarPoint, LidarScan, PoseStamped};
use hexo_core::{Duration, Time};
use hexo_robot::{BODY_JOINTS, HAND_JOINTS, NUM_ACTIVE_JOINTS};
use nalgebra::{Isometry3, UnitQuaternion, Vector3};
use rand::{Rng as _, SeedableRng as _};

use crate::error::RecordError;
use crate::jpeg::encode_jpeg;
use crate::msg::{
    Calibration, Camera, CameraImage, CameraInfo, DataSource, EpisodeEvent, EpisodeEventKind,
    ExoArm, ExoFrame, JointTargets, Record, RecordingInfo,
};
use crate::reader::RecordingReader;
use crate::writer::{RecordingStats, RecordingWriter, WriterOptions};

/// Boxed error of a source.
pub type SourceError = Box<dyn std::error::Error + Send + Sync>;

/// A producer of time-ordered records: a device driver, the simulator, a file.
///
/// `next_record` returns records in non-decreasing stamp order across all topics (what a
/// recording on one clock is); `Ok(None)` ends the recording.
pub trait Source {
    /// Short name for messages, e.g. `sim`, `exo`, `test-pattern`.
    fn name(&self) -> &str;
    /// The recording's description.
    fn info(&self) -> RecordingInfo;
    /// Calibration to store at the start of the file, if the source has one.
    fn calibration(&self) -> Option<Calibration>;
    /// The next record, `Ok(None)` at the end.
    ///
    /// # Errors
    /// Whatever the device or simulator reports; [`record`] keeps what was written before.
    fn next_record(&mut self) -> Result<Option<Record>, SourceError>;
    /// Expected length of the recording, for progress bars.
    fn duration_hint(&self) -> Option<Duration> {
        None
    }
}

/// Drains `source` into a new recording at `path`, calling `progress` with each record's stamp.
/// If the source fails, the file is finished (everything written stays readable) and the error
/// is returned.
///
/// # Errors
/// [`RecordError::Source`] from the source, or any write error.
pub fn record(
    source: &mut dyn Source,
    path: &Path,
    options: &WriterOptions,
    progress: &mut dyn FnMut(Time),
) -> Result<RecordingStats, RecordError> {
    let info = source.info();
    let calibration = source.calibration();
    let mut writer = RecordingWriter::create(path, &info, calibration.as_ref(), options)?;
    let mut at = Time::ZERO;
    loop {
        match source.next_record() {
            Ok(Some(r)) => {
                at = r.stamp();
                writer.write(&r)?;
                progress(at);
            }
            Ok(None) => break,
            Err(source_err) => {
                writer.finish()?;
                return Err(RecordError::Source {
                    name: source.name().to_owned(),
                    at,
                    source: source_err,
                });
            }
        }
    }
    writer.finish()
}

/// Live processing while recording: what a device's computer derives online and records beside
/// the raw data. The exoskeleton's computer runs the LiDAR odometry live (the paper's
/// FAST-LIO module; teleoperation needs the base command in real time), so its
/// `/odometry/pose` goes into the recording and conversion need not run it again
/// (`hexo-dataset`'s `LiveOdometry` is that tap).
pub trait Tap {
    /// Marks in the recording's description what the tap adds (e.g. [`RecordingInfo::odometry`]).
    fn annotate(&self, info: &mut RecordingInfo);
    /// Sees each record before it is written; pushes what it derives onto `out` (written right
    /// after the record).
    ///
    /// # Errors
    /// Whatever the processing reports; recording stops there, keeping what was written.
    fn process(&mut self, record: &Record, out: &mut Vec<Record>) -> Result<(), SourceError>;
    /// End of the recording: pushes anything still held.
    ///
    /// # Errors
    /// As `process`.
    fn finish(&mut self, _out: &mut Vec<Record>) -> Result<(), SourceError> {
        Ok(())
    }
}

/// A source with a [`Tap`] applied: its records, each followed by what the tap derives from it.
pub struct Tapped<'a> {
    source: &'a mut dyn Source,
    tap: Box<dyn Tap + 'a>,
    queue: std::collections::VecDeque<Record>,
    derived: Vec<Record>,
    finished: bool,
}

impl<'a> Tapped<'a> {
    /// `source` through `tap`.
    pub fn new(source: &'a mut dyn Source, tap: Box<dyn Tap + 'a>) -> Self {
        Self {
            source,
            tap,
            queue: std::collections::VecDeque::new(),
            derived: Vec::new(),
            finished: false,
        }
    }
}

impl Source for Tapped<'_> {
    fn name(&self) -> &str {
        self.source.name()
    }
    fn info(&self) -> RecordingInfo {
        let mut info = self.source.info();
        self.tap.annotate(&mut info);
        info
    }
    fn calibration(&self) -> Option<Calibration> {
        self.source.calibration()
    }
    fn next_record(&mut self) -> Result<Option<Record>, SourceError> {
        loop {
            if let Some(r) = self.queue.pop_front() {
                return Ok(Some(r));
            }
            if self.finished {
                return Ok(None);
            }
            match self.source.next_record()? {
                Some(r) => {
                    self.tap.process(&r, &mut self.derived)?;
                    self.queue.push_back(r);
                }
                None => {
                    self.finished = true;
                    self.tap.finish(&mut self.derived)?;
                }
            }
            self.queue.extend(self.derived.drain(..));
        }
    }
    fn duration_hint(&self) -> Option<Duration> {
        self.source.duration_hint()
    }
}

/// An existing recording as a source (copy, trim or re-compress a file).
pub struct ReplaySource {
    reader: RecordingReader,
    info: RecordingInfo,
}

impl ReplaySource {
    /// Opens a recording.
    ///
    /// # Errors
    /// [`RecordError`] from [`RecordingReader::open`], or [`RecordError::BadMetadata`] if the
    /// file has no `hexo.recording` metadata.
    pub fn open(path: &Path) -> Result<Self, RecordError> {
        let reader = RecordingReader::open(path)?;
        let info = reader
            .info()
            .cloned()
            .ok_or_else(|| RecordError::BadMetadata {
                path: path.to_owned(),
                reason: "no hexo.recording metadata".to_owned(),
            })?;
        Ok(Self { reader, info })
    }
}

impl Source for ReplaySource {
    fn name(&self) -> &str {
        "replay"
    }
    fn info(&self) -> RecordingInfo {
        self.info.clone()
    }
    fn calibration(&self) -> Option<Calibration> {
        self.reader.calibration().cloned()
    }
    fn next_record(&mut self) -> Result<Option<Record>, SourceError> {
        match self.reader.next() {
            None => Ok(None),
            Some(Ok(e)) => Ok(Some(e.record)),
            Some(Err(e)) => Err(Box::new(e)),
        }
    }
}

/// Settings of the [`TestPatternSource`].
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct TestPatternConfig {
    /// Number of episodes (default: 2).
    pub episodes: u32,
    /// Length of each episode, s (default: 10).
    pub episode_s: f64,
    /// Idle time before, between and after episodes, s (default: 1).
    pub gap_s: f64,
    /// Camera image width and height, px (default: 640 × 480, the D455 / wrist stream size).
    pub image_size: [u32; 2],
    /// Camera rate, Hz (default: 30).
    pub camera_hz: f64,
    /// Produce the three camera streams (default: true).
    pub cameras: bool,
    /// JPEG quality (default: 90).
    pub jpeg_quality: u8,
    /// Joint state / target rate, Hz (default: 100).
    pub joint_hz: f64,
    /// Base command rate, Hz (default: 50).
    pub command_hz: f64,
    /// Also produce exoskeleton frames (100 Hz), Mid-360 scans (10 Hz) and IMU (200 Hz), as an
    /// exoskeleton capture has them (default: false: a teleoperation-shaped recording).
    pub exo_sensors: bool,
    /// Points per Mid-360 scan (default: 20000, the sensor's 200 k points/s at 10 Hz).
    pub lidar_points: usize,
    /// Which source the recording claims (default: `teleop`).
    pub source: DataSource,
    /// Seed of the random phases (default: 0).
    pub seed: u64,
    /// Task text of the episodes (default: the paper's PlaceToy task).
    pub task: String,
}

impl Default for TestPatternConfig {
    fn default() -> Self {
        Self {
            episodes: 2,
            episode_s: 10.0,
            gap_s: 1.0,
            image_size: [640, 480],
            camera_hz: 30.0,
            cameras: true,
            jpeg_quality: 90,
            joint_hz: 100.0,
            command_hz: 50.0,
            exo_sensors: false,
            lidar_points: 20_000,
            source: DataSource::Teleop,
            seed: 0,
            task: "Pick up the toy and place it in the tray.".to_owned(),
        }
    }
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Stream {
    Targets,
    State,
    Command,
    Pose,
    Camera(Camera),
    Exo,
    Lidar,
    Imu,
}

/// A deterministic test signal shaped like a HumanoidExo capture: smooth sinusoidal joint
/// targets inside the joint limits (velocities well under them), the robot state following the
/// targets one joint period late, a slowly varying base command, and three camera streams whose
/// images carry their own frame number (a binary bar code in the top rows) so video round trips
/// can be checked frame by frame. Same seed, same bytes.
pub struct TestPatternSource {
    cfg: TestPatternConfig,
    /// Per joint: (centre, amplitude, frequency Hz, phase); shape (41).
    waves: Vec<(f64, f64, f64, f64)>,
    streams: Vec<(Stream, Duration, Time)>,
    end: Time,
    events: Vec<EpisodeEvent>,
    next_event: usize,
    frame_counter: [u64; 3],
    rng: rand_chacha::ChaCha8Rng,
}

impl TestPatternSource {
    /// Builds the source.
    #[must_use]
    pub fn new(cfg: TestPatternConfig) -> Self {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(cfg.seed);
        let mut waves = Vec::with_capacity(NUM_ACTIVE_JOINTS);
        let limits = BODY_JOINTS
            .iter()
            .map(|j| (j.lower, j.upper, j.default_q, j.velocity))
            .chain(
                HAND_JOINTS
                    .iter()
                    .map(|j| (j.lower, j.upper, 0.5 * (j.lower + j.upper), 2.0)),
            );
        for (lo, hi, q0, vmax) in limits {
            let centre = q0.clamp(lo, hi);
            let room = (hi - centre).min(centre - lo).max(0.0);
            let amp = (0.5 * room).min(0.4 * (hi - lo));
            let freq: f64 = rng.random_range(0.1..0.4);
            // Keep the peak velocity (2π f A) under a tenth of the limit.
            let amp = amp.min(0.1 * vmax / (TAU * freq));
            waves.push((centre, amp, freq, rng.random_range(0.0..TAU)));
        }
        let period = |hz: f64| Duration::from_secs_f64(1.0 / hz);
        let mut streams = vec![
            (Stream::Targets, period(cfg.joint_hz), Time::ZERO),
            (Stream::State, period(cfg.joint_hz), Time::ZERO),
            (Stream::Command, period(cfg.command_hz), Time::ZERO),
            (Stream::Pose, period(cfg.command_hz), Time::ZERO),
        ];
        if cfg.cameras {
            for c in Camera::ALL {
                streams.push((Stream::Camera(c), period(cfg.camera_hz), Time::ZERO));
            }
        }
        if cfg.exo_sensors {
            streams.push((Stream::Exo, period(100.0), Time::ZERO));
            streams.push((Stream::Lidar, period(10.0), Time::ZERO));
            streams.push((Stream::Imu, period(200.0), Time::ZERO));
        }
        let mut events = Vec::new();
        let mut t = cfg.gap_s;
        for e in 0..cfg.episodes {
            let task = cfg.task.clone();
            events.push(EpisodeEvent {
                stamp: Time::from_secs_f64(t),
                kind: EpisodeEventKind::Begin,
                episode: e,
                task: task.clone(),
                success: false,
            });
            t += cfg.episode_s;
            events.push(EpisodeEvent {
                stamp: Time::from_secs_f64(t),
                kind: EpisodeEventKind::End,
                episode: e,
                task,
                success: true,
            });
            t += cfg.gap_s;
        }
        let end = Time::from_secs_f64(t);
        Self {
            cfg,
            waves,
            streams,
            end,
            events,
            next_event: 0,
            frame_counter: [0; 3],
            rng,
        }
    }

    /// Joint targets at `t`: shape (41), `hexo-robot` order, rad.
    #[must_use]
    pub fn targets_at(&self, t: Time) -> Vec<f64> {
        let s = t.as_secs_f64();
        self.waves
            .iter()
            .map(|(c, a, f, p)| c + a * (TAU * f * s + p).sin())
            .collect()
    }

    /// Base command at `t`.
    #[must_use]
    pub fn command_at(&self, t: Time) -> BaseCommand {
        let s = t.as_secs_f64();
        BaseCommand {
            stamp: t,
            vx: 0.3 * (TAU * 0.05 * s).sin(),
            vy: 0.1 * (TAU * 0.07 * s).sin(),
            yaw_rate: 0.2 * (TAU * 0.04 * s).cos(),
            height: 0.74 - 0.04 * (1.0 - (TAU * 0.03 * s).cos()),
        }
    }

    /// The test image of `camera` with frame number `frame` (shape (h, w, 3)): a per-camera
    /// colour gradient, a square moving with the frame number, and the frame number as a 16-bit
    /// bar code of black/white blocks across the top eighth of the image.
    #[must_use]
    pub fn image(&self, camera: Camera, frame: u64) -> Vec<u8> {
        let [w, h] = self.cfg.image_size;
        test_image(w, h, camera, frame)
    }

    fn pick(&mut self) -> Option<usize> {
        let mut best: Option<usize> = None;
        for (i, s) in self.streams.iter().enumerate() {
            if s.2 > self.end {
                continue;
            }
            if best.is_none_or(|b| s.2 < self.streams[b].2) {
                best = Some(i);
            }
        }
        best
    }
}

/// The test image (see [`TestPatternSource::image`]).
#[must_use]
pub fn test_image(w: u32, h: u32, camera: Camera, frame: u64) -> Vec<u8> {
    let (w, h) = (w as usize, h as usize);
    let mut img = vec![0u8; w * h * 3];
    let ci = camera.index();
    let side = (h / 4).max(2);
    let sx = (frame as usize * 7) % w.saturating_sub(side).max(1);
    let sy = h / 3 + (frame as usize * 3) % (h / 2).saturating_sub(side).max(1);
    let bar_h = (h / 8).max(1);
    let block = (w / 16).max(1);
    for y in 0..h {
        for x in 0..w {
            let o = (y * w + x) * 3;
            let px: [u8; 3] = if y < bar_h {
                let bit = (x / block).min(15);
                if (frame >> (15 - bit)) & 1 == 1 {
                    [255, 255, 255]
                } else {
                    [0, 0, 0]
                }
            } else if x >= sx && x < sx + side && y >= sy && y < sy + side {
                [[230, 40, 40], [40, 200, 40], [40, 60, 230]][ci]
            } else {
                #[allow(clippy::cast_possible_truncation)]
                let g = |v: usize, n: usize| (40 + 150 * v / n.max(1)) as u8;
                match ci {
                    0 => [g(x, w), g(y, h), 90],
                    1 => [90, g(x, w), g(y, h)],
                    _ => [g(y, h), 90, g(x, w)],
                }
            };
            img[o..o + 3].copy_from_slice(&px);
        }
    }
    img
}

/// Reads the frame number back from a (decoded, possibly lossy) test image.
#[must_use]
pub fn read_test_image_frame(rgb: &[u8], w: u32, h: u32) -> u64 {
    let (w, h) = (w as usize, h as usize);
    let block = (w / 16).max(1);
    let y = (h / 8).max(1) / 2;
    let mut v = 0u64;
    for bit in 0..16 {
        let x = bit * block + block / 2;
        let o = (y * w + x) * 3;
        let lum = (u32::from(rgb[o]) + u32::from(rgb[o + 1]) + u32::from(rgb[o + 2])) / 3;
        v = (v << 1) | u64::from(lum > 127);
    }
    v
}

impl Source for TestPatternSource {
    fn name(&self) -> &str {
        "test-pattern"
    }

    fn info(&self) -> RecordingInfo {
        RecordingInfo {
            source: self.cfg.source,
            simulated: true,
            robot_type: "Unitree_G1_Inspire".to_owned(),
            producer: concat!("hexo-record test-pattern ", env!("CARGO_PKG_VERSION")).to_owned(),
            clock: "sim".to_owned(),
            // The pattern writes scripted `/odometry/pose` records.
            odometry: Some("test-pattern".to_owned()),
        }
    }

    fn calibration(&self) -> Option<Calibration> {
        let [w, h] = self.cfg.image_size;
        let (fw, fh) = (f64::from(w), f64::from(h));
        Some(Calibration {
            cameras: Camera::ALL
                .iter()
                .filter(|_| self.cfg.cameras)
                .map(|&camera| CameraInfo {
                    camera,
                    width: w,
                    height: h,
                    intrinsics: [0.6 * fw, 0.6 * fw, 0.5 * fw, 0.5 * fh],
                    distortion_model: "plumb_bob".to_owned(),
                    distortion: vec![0.0; 5],
                })
                .collect(),
            ..Default::default()
        })
    }

    fn duration_hint(&self) -> Option<Duration> {
        Some(self.end - Time::ZERO)
    }

    fn next_record(&mut self) -> Result<Option<Record>, SourceError> {
        let Some(i) = self.pick() else {
            // Flush the remaining events (they are all at or before `end`).
            if let Some(e) = self.events.get(self.next_event) {
                self.next_event += 1;
                return Ok(Some(Record::Episode(e.clone())));
            }
            return Ok(None);
        };
        let (stream, period, t) = self.streams[i];
        if let Some(e) = self.events.get(self.next_event)
            && e.stamp <= t
        {
            self.next_event += 1;
            return Ok(Some(Record::Episode(e.clone())));
        }
        self.streams[i].2 = t + period;
        let rec = match stream {
            Stream::Targets => Record::JointTargets(JointTargets {
                stamp: t,
                position: self.targets_at(t),
                flags: 0,
            }),
            Stream::State => {
                let q = self.targets_at(t - period);
                let qn = self.targets_at(t);
                let v = q
                    .iter()
                    .zip(&qn)
                    .map(|(a, b)| (b - a) / period.as_secs_f64())
                    .collect();
                Record::RobotState(JointState {
                    stamp: t,
                    position: q,
                    velocity: v,
                    effort: vec![],
                })
            }
            Stream::Command => Record::BaseCommand(self.command_at(t)),
            Stream::Pose => {
                let s = t.as_secs_f64();
                let c = self.command_at(t);
                Record::Pose(PoseStamped {
                    stamp: t,
                    pose: Isometry3::from_parts(
                        Vector3::new(0.3 * s.sin(), 0.1 * s.cos(), c.height).into(),
                        UnitQuaternion::from_euler_angles(0.0, 0.0, 0.2 * s.sin()),
                    ),
                })
            }
            Stream::Camera(camera) => {
                let k = camera.index();
                let frame = self.frame_counter[k];
                self.frame_counter[k] += 1;
                let [w, h] = self.cfg.image_size;
                let rgb = self.image(camera, frame);
                let data = encode_jpeg(&rgb, w, h, self.cfg.jpeg_quality)?;
                Record::Image(CameraImage {
                    camera,
                    stamp: t,
                    format: "jpeg".to_owned(),
                    data,
                })
            }
            Stream::Exo => {
                let q = self.targets_at(t);
                let arm = |side: usize| {
                    let idx = hexo_robot::joints::arm_indices(if side == 0 {
                        hexo_robot::Side::Left
                    } else {
                        hexo_robot::Side::Right
                    });
                    ExoArm {
                        encoders: idx.iter().map(|&j| q[j]).collect(),
                        encoder_valid: vec![true; 7],
                        forearm_imu: Some(UnitQuaternion::from_euler_angles(q[idx[3]], 0.0, 0.0)),
                        glove_imu: Some(UnitQuaternion::from_euler_angles(
                            q[idx[4]], q[idx[5]], q[idx[6]],
                        )),
                        fingers: q[29 + 6 * side..35 + 6 * side].to_vec(),
                        finger_valid: vec![true; 6],
                    }
                };
                Record::Exo(ExoFrame {
                    stamp: t,
                    arms: [arm(0), arm(1)],
                    flags: 0,
                })
            }
            Stream::Lidar => {
                let n = self.cfg.lidar_points;
                let points = (0..n)
                    .map(|k| {
                        let a = k as f32 * 0.618_034 * std::f32::consts::TAU;
                        let r = self.rng.random_range(1.0f32..8.0);
                        LidarPoint {
                            position: Vector3::new(
                                r * a.cos(),
                                r * a.sin(),
                                self.rng.random_range(-0.5f32..2.0),
                            ),
                            intensity: self.rng.random_range(0.0f32..255.0),
                            #[allow(clippy::cast_possible_truncation, clippy::cast_sign_loss)]
                            offset_ns: (k as u64 * 100_000_000 / n.max(1) as u64) as u32,
                            #[allow(clippy::cast_possible_truncation)]
                            line: (k % 4) as u8,
                        }
                    })
                    .collect();
                Record::Lidar(LidarScan { stamp: t, points })
            }
            Stream::Imu => Record::LidarImu(ImuSample {
                stamp: t,
                gyro: Vector3::new(0.01 * t.as_secs_f64().sin(), 0.0, 0.02),
                accel: Vector3::new(0.0, 0.0, 9.81),
            }),
        };
        Ok(Some(rec))
    }
}
