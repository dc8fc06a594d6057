//! The default stages, one builder function per stage, on the real crates:
//!
//! ```text
//!  /exo/frame (raw) ─► calibrate ─► /exo/frame (calibrated) ─► retarget ─► /robot/joint_targets
//!                      hexo-exo HomeCapture over the        hexo-exo ExoDecoder,
//!                      home-pose window, then per frame     hexo-retarget Retargeter on the G1
//!  /livox/lidar + /livox/imu ───────────────────────────► odometry ─► /odometry/pose ─► commands
//!                                                          hexo-lio LioPipeline         ─► /robot/base_command
//! ```
//!
//! **What the recording has to say** (its `calibration.json` attachment):
//! - `extra["exo"]` turns the exoskeleton stages on: `{model_toml, calibration, home: {begin_ns,
//!   end_ns}, decoder}`, all optional — the hexo-exo model as TOML (default: hexo-exo's
//!   built-in), the calibration to start from (default: the model's nominal one), the home-pose
//!   window to capture the encoder zeros and the IMU home quaternions `q_f0`, `q_w0` in (the
//!   paper's wrist alignment; without it the given calibration is used as it is, which is right
//!   only if it was captured already), and the decoder thresholds. Without `extra["exo"]` both
//!   stages pass records through (teleoperation recordings, recordings with targets).
//! - `transforms["torso_from_lidar"]` (and `["lidar_from_imu"]`, default the Mid-360's) turns
//!   the odometry on.
//!
//! **Calibrated exoskeleton frames** (what calibrate hands retarget; same record type, values
//! calibrated): `encoders` = the model's joint coordinates then the elbow flexion, rad
//! (`sign · (raw − zero)`, wrapped); `forearm_imu` = `M_f q_f0* q_f M_f*` and `glove_imu` =
//! `M_w q_w0* q_w M_w*`, each segment's rotation since the home pose in the home forearm frame
//! (so `forearm_imu* · glove_imu` is the wrist, `hexo_exo::wrist`); `fingers` = closures
//! (0 open … 1 closed, unclamped). Exoskeleton frames inside the home window are consumed by
//! the capture (the episode starts after it). Raw encoder angles are `counts · 2π /
//! counts_per_rev` (hexo-record's convention for `ExoArm::encoders`).
//!
//! When a stage is on, records it would produce that the recording also carries
//! (`/robot/joint_targets`, `/odometry/pose`) are dropped, with one warning.

use hexo_core::msg::PoseStamped;
use hexo_core::{Time, quat_to_wxyz};
use hexo_exo::sensors::{
    ArmFrame, ElbowReading, EncoderReading, ExoFrame as DeviceFrame, GloveReading, ImuReading,
};
use hexo_exo::{
    ArmFlags, Calibration as ExoCalibration, DecoderConfig, ExoDecoder, ExoModel, HomeCapture,
};
use hexo_lio::{LioConfig, LioPipeline};
use hexo_record::{ExoFrame, JointTargets, Record, flags, topics};
use hexo_retarget::{G1ArmIk, RetargetConfig, Retargeter};
use hexo_robot::Side;
use nalgebra::{Isometry3, Translation3};

use super::{CommandsFromPose, DatasetError, OdometryMode, PassThrough, Stage, StageContext};

/// Counts per revolution of the identity encoders that carry calibrated angles into the
/// decoder (resolution 5.9e-9 rad: no second quantisation).
pub const CALIBRATED_COUNTS_PER_REV: u32 = 1 << 30;

/// Residual above which a shoulder or wrist IK counts as not converged, rad (default 0.05 ≈ 3°).
pub const IK_RESIDUAL_FLAG: f64 = 0.05;

/// **calibrate**: raw exoskeleton frames → calibrated ones (see the module docs), from the
/// recording's `extra["exo"]`; other records pass through.
///
/// # Errors
/// [`DatasetError::Stage`] when `extra["exo"]` is malformed or its model does not load.
pub fn calibrate(ctx: &StageContext<'_>) -> Result<Box<dyn Stage>, DatasetError> {
    match ExoSetup::from_context(ctx)? {
        None => Ok(Box::new(PassThrough("calibrate"))),
        Some(setup) => Ok(Box::new(CalibrateStage::new(setup, ctx)?)),
    }
}

/// **retarget**: calibrated exoskeleton frames → `Record::JointTargets` (41 values, hexo-robot
/// order, one per frame, same stamp), with the frame's flags and `flags::RETARGET_CLAMPED` /
/// `IK_NOT_CONVERGED` / the decoder's held-input flags; the G1 arm IK on the downloaded G1
/// model. The exoskeleton frames end here (later stages get their targets). Recordings without
/// `extra["exo"]` pass through.
///
/// # Errors
/// [`DatasetError::Stage`] when the G1 model is not installed or the configuration is bad.
pub fn retarget(ctx: &StageContext<'_>) -> Result<Box<dyn Stage>, DatasetError> {
    match ExoSetup::from_context(ctx)? {
        None => Ok(Box::new(PassThrough("retarget"))),
        Some(setup) => Ok(Box::new(RetargetStage::new(&setup)?)),
    }
}

/// **odometry**: `Record::Lidar` + `Record::LidarImu` → `Record::Pose` (`world_from_torso` of
/// hexo-lio's FAST-LIO2-class odometry, one per registered scan, world = gravity aligned at the
/// IMU's start), with the recording's `torso_from_lidar` and `lidar_from_imu`. Recordings
/// without `transforms["torso_from_lidar"]` pass through, and so do, under
/// [`OdometryMode::Auto`], recordings whose odometry ran online while recording
/// ([`hexo_record::RecordingInfo::odometry`]): their `/odometry/pose` records are used as they
/// are, and the reader does not decode their scans.
///
/// # Errors
/// [`DatasetError::Stage`] for a malformed transform, or [`OdometryMode::Recorded`] on a
/// recording without online odometry.
pub fn odometry(ctx: &StageContext<'_>) -> Result<Box<dyn Stage>, DatasetError> {
    match (ctx.options.odometry, &ctx.info.odometry) {
        (OdometryMode::Auto | OdometryMode::Recorded, Some(_)) => {
            return Ok(Box::new(PassThrough("odometry")));
        }
        (OdometryMode::Recorded, None) => {
            return Err(stage_err(
                "odometry",
                Time::ZERO,
                format!(
                    "{}: odometry mode `recorded`, but the recording has no online odometry",
                    ctx.path.display()
                ),
            ));
        }
        _ => {}
    }
    match ctx.calibration.map(lio_config).transpose()?.flatten() {
        Some(cfg) => Ok(Box::new(OdometryStage::new(cfg))),
        None => Ok(Box::new(PassThrough("odometry"))),
    }
}

/// hexo-lio's configuration for a recording: the default with the recording's
/// `torso_from_lidar` and `lidar_from_imu` (default: the Mid-360's); `None` without
/// `torso_from_lidar` (no LiDAR on the recorded body).
fn lio_config(cal: &hexo_record::Calibration) -> Result<Option<LioConfig>, DatasetError> {
    let iso = |(t, q): &([f64; 3], [f64; 4]), what: &str| -> Result<Isometry3<f64>, DatasetError> {
        hexo_core::check_unit_quat("transform", *q, 1e-6).map_err(|e| DatasetError::Stage {
            stage: "odometry",
            time: Time::ZERO,
            reason: format!("calibration transform {what}: {e}"),
        })?;
        Ok(Isometry3::from_parts(
            Translation3::new(t[0], t[1], t[2]),
            hexo_core::quat_from_wxyz(*q),
        ))
    };
    let Some(tl) = cal.transforms.get("torso_from_lidar") else {
        return Ok(None);
    };
    let torso_from_lidar = iso(tl, "torso_from_lidar")?;
    let lidar_from_imu = match cal.transforms.get("lidar_from_imu") {
        Some(e) => iso(e, "lidar_from_imu")?,
        None => LioConfig::default().imu_from_lidar().inverse(),
    };
    let mut cfg = LioConfig::default();
    cfg.set_imu_from_lidar(&lidar_from_imu.inverse());
    cfg.set_imu_from_torso(&(torso_from_lidar * lidar_from_imu).inverse());
    Ok(Some(cfg))
}

/// The odometry stage run live while recording, as a [`hexo_record::Tap`]: the exoskeleton's
/// computer runs the LiDAR odometry online (the paper's real-time FAST-LIO module), so the
/// recording carries `/odometry/pose` and says so in [`hexo_record::RecordingInfo::odometry`];
/// conversion then uses those poses instead of running hexo-lio again (`--odometry rerun` still
/// can). The poses are exactly what conversion's own odometry stage would compute.
pub struct LiveOdometry {
    stage: OdometryStage,
    out: Vec<Record>,
}

impl LiveOdometry {
    /// The name written into [`hexo_record::RecordingInfo::odometry`].
    pub const LABEL: &'static str = concat!("hexo-lio ", env!("CARGO_PKG_VERSION"), " (online)");

    /// The tap for a recording with `calibration`; `None` when it has no `torso_from_lidar`.
    ///
    /// # Errors
    /// [`DatasetError::Stage`] for a malformed transform.
    pub fn for_calibration(
        calibration: &hexo_record::Calibration,
    ) -> Result<Option<Self>, DatasetError> {
        Ok(lio_config(calibration)?.map(|cfg| Self {
            stage: OdometryStage::new(cfg),
            out: Vec::new(),
        }))
    }

    /// [`Self::for_calibration`] as a boxed [`hexo_record::Tap`], the form recorders take
    /// (e.g. `hexo_wearer::batch::record_episodes(…, Some(&LiveOdometry::tap), …)`).
    ///
    /// # Errors
    /// As [`Self::for_calibration`].
    pub fn tap(
        calibration: &hexo_record::Calibration,
    ) -> Result<Option<Box<dyn hexo_record::Tap>>, hexo_record::SourceError> {
        Ok(Self::for_calibration(calibration)?.map(|t| Box::new(t) as Box<dyn hexo_record::Tap>))
    }

    fn keep_poses(&mut self, out: &mut Vec<Record>) {
        out.extend(self.out.drain(..).filter(|r| matches!(r, Record::Pose(_))));
    }
}

impl hexo_record::Tap for LiveOdometry {
    fn annotate(&self, info: &mut hexo_record::RecordingInfo) {
        info.odometry = Some(Self::LABEL.to_owned());
    }

    fn process(
        &mut self,
        record: &Record,
        out: &mut Vec<Record>,
    ) -> Result<(), hexo_record::SourceError> {
        if matches!(record, Record::Lidar(_) | Record::LidarImu(_)) {
            self.stage.process(record.clone(), &mut self.out)?;
            self.keep_poses(out);
        }
        Ok(())
    }

    fn finish(&mut self, out: &mut Vec<Record>) -> Result<(), hexo_record::SourceError> {
        self.stage.finish(&mut self.out)?;
        self.keep_poses(out);
        Ok(())
    }
}

/// **commands**: poses → base commands `[vx, vy, ωz, h]` ([`CommandsFromPose`]), unless
/// the recording carries its own `/robot/base_command` (then those are used).
///
/// # Errors
/// Never.
pub fn commands(ctx: &StageContext<'_>) -> Result<Box<dyn Stage>, DatasetError> {
    Ok(Box::new(CommandsFromPose::new(
        ctx.options.commands.clone(),
    )))
}

fn stage_err(stage: &'static str, time: Time, reason: impl Into<String>) -> DatasetError {
    DatasetError::Stage {
        stage,
        time,
        reason: reason.into(),
    }
}

/// What `extra["exo"]` holds.
#[derive(Clone, Debug, Default, serde::Deserialize)]
#[serde(deny_unknown_fields)]
struct ExoExtra {
    #[serde(default)]
    model_toml: Option<String>,
    #[serde(default)]
    calibration: Option<ExoCalibration>,
    #[serde(default)]
    home: Option<HomeWindow>,
    #[serde(default)]
    decoder: Option<DecoderConfig>,
}

#[derive(Clone, Copy, Debug, serde::Deserialize)]
#[serde(deny_unknown_fields)]
struct HomeWindow {
    begin_ns: i64,
    end_ns: i64,
}

/// The exoskeleton set-up of a recording.
#[derive(Clone, Debug)]
pub struct ExoSetup {
    /// The exoskeleton model.
    pub model: ExoModel,
    /// The calibration to start from.
    pub calibration: ExoCalibration,
    /// The home-pose window, if the recording has one.
    pub home: Option<(Time, Time)>,
    /// Decoder thresholds.
    pub decoder: DecoderConfig,
}

impl ExoSetup {
    /// Reads `extra["exo"]`; `None` when the recording has none.
    ///
    /// # Errors
    /// [`DatasetError::Stage`] naming what is wrong.
    pub fn from_context(ctx: &StageContext<'_>) -> Result<Option<Self>, DatasetError> {
        let Some(v) = ctx.calibration.and_then(|c| c.extra.get("exo")) else {
            return Ok(None);
        };
        let where_ = format!("{} calibration.json extra.exo", ctx.path.display());
        let bad = |what: String| stage_err("calibrate", Time::ZERO, format!("{where_}: {what}"));
        let extra: ExoExtra = serde_json::from_value(v.clone()).map_err(|e| bad(e.to_string()))?;
        let model = match &extra.model_toml {
            Some(t) => exo_model_of(t, &format!("{where_}.model_toml")),
            None => exo_model_of(
                hexo_exo::model::DEFAULT_EXO_TOML,
                "<embedded default_exo.toml>",
            ),
        }
        .map_err(|e| bad(e.to_string()))?;
        let calibration = extra
            .calibration
            .unwrap_or_else(|| ExoCalibration::nominal(&model));
        calibration.check(&model).map_err(|e| bad(e.to_string()))?;
        let home = extra.home.map(|h| (Time(h.begin_ns), Time(h.end_ns)));
        if let Some((b, e)) = home
            && e <= b
        {
            return Err(bad(format!("home window [{b}, {e}] is empty")));
        }
        Ok(Some(Self {
            model,
            calibration,
            home,
            decoder: extra.decoder.unwrap_or_default(),
        }))
    }
}

/// The exoskeleton model of `text` (TOML), parsed once per process for the last distinct text:
/// both exoskeleton stages of every recording read the model the recording carries, and
/// parsing it took ~0.3 ms each time, 2 % of a conversion. Errors are not kept.
fn exo_model_of(text: &str, origin: &str) -> Result<ExoModel, hexo_exo::ExoError> {
    static LAST: std::sync::Mutex<Option<(String, ExoModel)>> = std::sync::Mutex::new(None);
    if let Ok(last) = LAST.lock()
        && let Some((t, model)) = last.as_ref()
        && t == text
    {
        return Ok(model.clone());
    }
    let model = ExoModel::from_toml_str(text, origin)?;
    if let Ok(mut last) = LAST.lock() {
        *last = Some((text.to_owned(), model.clone()));
    }
    Ok(model)
}

/// A recorded exoskeleton frame → the device frame hexo-exo decodes (raw angles back to counts
/// with `model`'s encoders; invalid channels become missing messages, so the decoder holds them).
///
/// # Errors
/// A message naming the arm when a channel count does not match the model.
pub fn device_frame(model: &ExoModel, f: &ExoFrame) -> Result<DeviceFrame, String> {
    let mut out = DeviceFrame {
        stamp: f.stamp,
        ..Default::default()
    };
    for (k, side) in Side::BOTH.into_iter().enumerate() {
        let a = model.arm(side);
        let r = &f.arms[k];
        let n = a.dof();
        if r.encoders.len() != n + 1 || r.encoder_valid.len() != r.encoders.len() {
            return Err(format!(
                "{} arm: {} encoder values (valid flags {}), the exoskeleton model has {} + elbow",
                side.name(),
                r.encoders.len(),
                r.encoder_valid.len(),
                n
            ));
        }
        if r.fingers.len() != a.glove.len() || r.finger_valid.len() != r.fingers.len() {
            return Err(format!(
                "{} arm: {} glove channels (valid flags {}), the model has {}",
                side.name(),
                r.fingers.len(),
                r.finger_valid.len(),
                a.glove.len()
            ));
        }
        let counts = |raw: f64, cpr: u32| -> i64 {
            let res = std::f64::consts::TAU / f64::from(cpr);
            #[allow(clippy::cast_possible_truncation)]
            let c = (raw.rem_euclid(std::f64::consts::TAU) / res).round() as i64;
            c.rem_euclid(i64::from(cpr))
        };
        let af: &mut ArmFrame = out.arm_mut(side);
        if r.encoder_valid[..n].iter().all(|v| *v) {
            af.encoders = Some(EncoderReading {
                stamp: f.stamp,
                counts: a
                    .coordinates
                    .iter()
                    .zip(&r.encoders)
                    .map(|(c, raw)| counts(*raw, c.encoder.counts_per_rev))
                    .collect(),
            });
        }
        if r.encoder_valid[n] {
            af.elbow = Some(ElbowReading {
                stamp: f.stamp,
                counts: counts(r.encoders[n], a.elbow.encoder.counts_per_rev),
            });
        }
        af.forearm_imu = r.forearm_imu.map(|q| ImuReading {
            stamp: f.stamp,
            wxyz: quat_to_wxyz(&q),
        });
        af.glove_imu = r.glove_imu.map(|q| ImuReading {
            stamp: f.stamp,
            wxyz: quat_to_wxyz(&q),
        });
        if r.finger_valid.iter().all(|v| *v) {
            af.glove = Some(GloveReading {
                stamp: f.stamp,
                raw: r.fingers.clone(),
            });
        }
    }
    Ok(out)
}

/// Applies `cal` to a raw recorded frame, in place (see the module docs for what comes out).
#[must_use]
pub fn calibrated_frame(model: &ExoModel, cal: &ExoCalibration, f: ExoFrame) -> ExoFrame {
    let mut out = f;
    for (k, side) in Side::BOTH.into_iter().enumerate() {
        let a = model.arm(side);
        let c = cal.arm(side);
        let r = &mut out.arms[k];
        let n = a.dof();
        for i in 0..=n {
            if i >= r.encoders.len() || !r.encoder_valid.get(i).copied().unwrap_or(false) {
                continue;
            }
            let enc = if i < n {
                c.encoder(&a.coordinates[i].encoder, i)
            } else {
                c.elbow_encoder(&a.elbow.encoder)
            };
            let res = enc.resolution();
            #[allow(clippy::cast_possible_truncation)]
            let counts = (r.encoders[i] / res).round() as i64;
            match enc.angle(counts) {
                Some(q) => r.encoders[i] = q,
                None => r.encoder_valid[i] = false,
            }
        }
        let w = c.wrist();
        r.forearm_imu = r.forearm_imu.map(|q| {
            w.forearm_from_imu * (w.forearm_imu_home.inverse() * q) * w.forearm_from_imu.inverse()
        });
        r.glove_imu = r.glove_imu.map(|q| {
            w.hand_from_imu * (w.glove_imu_home.inverse() * q) * w.hand_from_imu.inverse()
        });
        for (x, g) in r.fingers.iter_mut().zip(&c.glove) {
            *x = (*x - g.raw_open) / (g.raw_closed - g.raw_open);
        }
    }
    out
}

/// The calibrate stage.
pub struct CalibrateStage {
    setup: ExoSetup,
    capture: Option<HomeCapture>,
    calibration: Option<ExoCalibration>,
    path: String,
    dropped_before: usize,
}

impl CalibrateStage {
    /// A stage for `setup`.
    ///
    /// # Errors
    /// Never today (kept fallible for device set-ups that need checks).
    pub fn new(setup: ExoSetup, ctx: &StageContext<'_>) -> Result<Self, DatasetError> {
        let (capture, calibration) = match setup.home {
            Some(_) => (Some(HomeCapture::new(&setup.model)), None),
            None => {
                if setup.calibration.home_captured_at.is_none() {
                    tracing::warn!(
                        "{}: no home-pose window and a calibration that was never captured: \
                         the wrist uses identity home quaternions",
                        ctx.path.display()
                    );
                }
                (None, Some(setup.calibration.clone()))
            }
        };
        Ok(Self {
            setup,
            capture,
            calibration,
            path: ctx.path.display().to_string(),
            dropped_before: 0,
        })
    }

    /// The calibration in use (after the home window).
    #[must_use]
    pub fn calibration(&self) -> Option<&ExoCalibration> {
        self.calibration.as_ref()
    }
}

impl Stage for CalibrateStage {
    fn name(&self) -> &'static str {
        "calibrate"
    }

    fn process(&mut self, record: Record, out: &mut Vec<Record>) -> Result<(), DatasetError> {
        let Record::Exo(f) = record else {
            out.push(record);
            return Ok(());
        };
        if self.calibration.is_none() {
            let (b, e) = self.setup.home.unwrap_or((Time::ZERO, Time::ZERO));
            if f.stamp < b {
                self.dropped_before += 1;
                return Ok(());
            }
            if f.stamp <= e {
                let frame = device_frame(&self.setup.model, &f)
                    .map_err(|m| stage_err("calibrate", f.stamp, format!("{}: {m}", self.path)))?;
                if let Some(c) = self.capture.as_mut() {
                    c.push(&self.setup.model, &frame)
                        .map_err(|err| stage_err("calibrate", f.stamp, err.to_string()))?;
                }
                return Ok(());
            }
            let capture = self
                .capture
                .take()
                .unwrap_or_else(|| HomeCapture::new(&self.setup.model));
            let cal = capture
                .finish(&self.setup.model, &self.setup.calibration)
                .map_err(|err| {
                    stage_err(
                        "calibrate",
                        f.stamp,
                        format!(
                            "{}: home capture over [{b}, {e}] failed ({} frames): {err}",
                            self.path,
                            capture.frames()
                        ),
                    )
                })?;
            tracing::debug!(
                "{}: exoskeleton calibrated from {} home-pose frames",
                self.path,
                capture.frames()
            );
            self.calibration = Some(cal);
        }
        let Some(cal) = self.calibration.as_ref() else {
            return Ok(());
        };
        out.push(Record::Exo(calibrated_frame(&self.setup.model, cal, f)));
        Ok(())
    }
}

/// The model through which calibrated frames are decoded: every encoder an identity encoder of
/// [`CALIBRATED_COUNTS_PER_REV`] counts (zero 0, sign +1), IMU mountings identity, glove
/// channels open 0 / closed 1.
///
/// # Errors
/// The model's own validation error (as text).
pub fn calibrated_view(model: &ExoModel) -> Result<ExoModel, String> {
    let mut c = model.config().clone();
    let ident = hexo_exo::model::EncoderConfig {
        counts_per_rev: CALIBRATED_COUNTS_PER_REV,
        sign: 1.0,
        zero_deg: 0.0,
    };
    for arm in [&mut c.left, &mut c.right] {
        for j in &mut arm.joints {
            if j.encoder.is_some() {
                j.encoder = Some(ident);
            }
        }
        arm.elbow.encoder = ident;
        arm.forearm_imu = hexo_exo::model::ImuMountConfig::default();
        arm.glove_imu = hexo_exo::model::ImuMountConfig::default();
        for g in &mut arm.glove {
            g.raw_open = 0.0;
            g.raw_closed = 1.0;
        }
    }
    ExoModel::from_config(c, "calibrated view").map_err(|e| e.to_string())
}

/// The retarget stage.
pub struct RetargetStage {
    view: ExoModel,
    decoder: ExoDecoder,
    retargeter: Retargeter<G1ArmIk>,
    warned_targets: bool,
}

impl RetargetStage {
    /// A stage for `setup` on the G1 model of the default assets folder.
    ///
    /// # Errors
    /// [`DatasetError::Stage`].
    pub fn new(setup: &ExoSetup) -> Result<Self, DatasetError> {
        let err = |m: String| stage_err("retarget", Time::ZERO, m);
        let view = calibrated_view(&setup.model).map_err(err)?;
        let identity = ExoCalibration::nominal(&view);
        let decoder = ExoDecoder::new(view.clone(), identity, setup.decoder)
            .map_err(|e| err(e.to_string()))?;
        let ik = default_g1_arm_ik().map_err(|e| err(e.to_string()))?;
        let retargeter = Retargeter::new(RetargetConfig::default(), &view, ik)
            .map_err(|e| err(e.to_string()))?;
        Ok(Self {
            view,
            decoder,
            retargeter,
            warned_targets: false,
        })
    }
}

/// The G1 arm IK on the default assets folder's model, loaded once per process (parsing the
/// model costs ~1.5 ms, more than converting a second of recording) and cloned for each stage.
fn default_g1_arm_ik() -> Result<G1ArmIk, hexo_retarget::RetargetError> {
    static IK: std::sync::OnceLock<G1ArmIk> = std::sync::OnceLock::new();
    if let Some(ik) = IK.get() {
        return Ok(ik.clone());
    }
    let ik = G1ArmIk::new()?;
    Ok(IK.get_or_init(|| ik).clone())
}

/// hexo-record flag bits for a retargeted frame.
#[must_use]
pub fn retarget_flags(diag: &hexo_retarget::FrameDiagnostics) -> u32 {
    let mut bits = 0;
    for f in diag.exo_flags {
        if f.contains(ArmFlags::ENCODERS_HELD) || f.contains(ArmFlags::ELBOW_HELD) {
            bits |= flags::ENCODER_INVALID;
        }
        if f.contains(ArmFlags::WRIST_HELD) || f.contains(ArmFlags::IMU_INVALID) {
            bits |= flags::IMU_INVALID;
        }
        if f.contains(ArmFlags::GLOVE_HELD) || f.contains(ArmFlags::GLOVE_INVALID) {
            bits |= flags::FINGER_INVALID;
        }
        let missing = ArmFlags::ENCODERS_MISSING.0
            | ArmFlags::ELBOW_MISSING.0
            | ArmFlags::FOREARM_IMU_MISSING.0
            | ArmFlags::GLOVE_IMU_MISSING.0
            | ArmFlags::GLOVE_MISSING.0;
        if f.0 & missing != 0 {
            bits |= flags::INPUT_DROPPED;
        }
    }
    if !diag.at_limit.is_empty() {
        bits |= flags::RETARGET_CLAMPED;
    }
    if diag
        .shoulder_residual
        .iter()
        .chain(&diag.wrist_residual)
        .any(|r| *r > IK_RESIDUAL_FLAG)
    {
        bits |= flags::IK_NOT_CONVERGED;
    }
    bits
}

impl Stage for RetargetStage {
    fn name(&self) -> &'static str {
        "retarget"
    }

    fn process(&mut self, record: Record, out: &mut Vec<Record>) -> Result<(), DatasetError> {
        match record {
            Record::Exo(f) => {
                let frame =
                    device_frame(&self.view, &f).map_err(|m| stage_err("retarget", f.stamp, m))?;
                let state = self
                    .decoder
                    .decode(&frame)
                    .map_err(|e| stage_err("retarget", f.stamp, e.to_string()))?;
                let (targets, diag) = self.retargeter.step(&state);
                // The frame ends here: its flags go on in the targets', and no later stage
                // reads exoskeleton frames (handing each on to the converting thread cost more
                // than the rest of its way there).
                out.push(Record::JointTargets(JointTargets {
                    stamp: f.stamp,
                    position: targets.active().to_vec(),
                    flags: f.flags | retarget_flags(&diag),
                }));
            }
            Record::JointTargets(t) => {
                if !self.warned_targets {
                    self.warned_targets = true;
                    tracing::warn!(
                        "recorded /robot/joint_targets at {} ignored: the targets come from the \
                         exoskeleton frames",
                        t.stamp
                    );
                }
            }
            other => out.push(other),
        }
        Ok(())
    }
}

/// The odometry stage.
pub struct OdometryStage {
    lio: LioPipeline,
    warned_poses: bool,
    scans: usize,
    poses: usize,
}

impl OdometryStage {
    /// A stage running hexo-lio with `cfg`.
    #[must_use]
    pub fn new(cfg: LioConfig) -> Self {
        Self {
            lio: LioPipeline::new(cfg),
            warned_poses: false,
            scans: 0,
            poses: 0,
        }
    }

    fn drain(&mut self, out: &mut Vec<Record>) {
        for o in self.lio.drain_outputs() {
            self.poses += 1;
            out.push(Record::Pose(PoseStamped {
                stamp: o.stamp,
                pose: o.world_from_torso,
            }));
        }
        for e in self.lio.drain_events() {
            tracing::debug!("odometry: {e:?}");
        }
    }
}

impl Stage for OdometryStage {
    fn name(&self) -> &'static str {
        "odometry"
    }

    fn reads(&self, topic: &str) -> bool {
        topic == topics::LIDAR || topic == topics::LIDAR_IMU
    }

    fn process(&mut self, record: Record, out: &mut Vec<Record>) -> Result<(), DatasetError> {
        match record {
            Record::LidarImu(s) => {
                let stamp = s.stamp;
                self.lio
                    .push_imu(s)
                    .map_err(|e| stage_err("odometry", stamp, e.to_string()))?;
                out.push(Record::LidarImu(s));
            }
            Record::Lidar(scan) => {
                let stamp = scan.stamp;
                self.scans += 1;
                // The scan is consumed, not passed on: no later stage or the assembler uses
                // scans, and a copy of 20 k points per scan is not free.
                self.lio
                    .push_scan(scan, Vec::new())
                    .map_err(|e| stage_err("odometry", stamp, e.to_string()))?;
            }
            Record::Pose(p) => {
                if !self.warned_poses {
                    self.warned_poses = true;
                    tracing::warn!(
                        "recorded /odometry/pose at {} ignored: poses come from the LiDAR odometry",
                        p.stamp
                    );
                }
                return Ok(());
            }
            other => out.push(other),
        }
        self.drain(out);
        Ok(())
    }

    fn finish(&mut self, out: &mut Vec<Record>) -> Result<(), DatasetError> {
        self.lio
            .finish()
            .map_err(|e| stage_err("odometry", Time::ZERO, e.to_string()))?;
        self.drain(out);
        if self.scans > 0 && self.poses == 0 {
            tracing::warn!(
                "odometry: {} scans but no pose (no still start to initialise from?)",
                self.scans
            );
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used)]

    use super::*;

    #[test]
    fn the_model_cache_gives_the_model_of_the_text_it_is_given() {
        let a = hexo_exo::model::DEFAULT_EXO_TOML;
        let b = a.replacen("xyz = [0.0, 0.0, -0.1845]", "xyz = [0.0, 0.0, -0.1900]", 1);
        assert_ne!(a, b);
        let (model_a, model_b) = (
            ExoModel::from_toml_str(a, "a").unwrap(),
            ExoModel::from_toml_str(&b, "b").unwrap(),
        );
        assert_ne!(model_a, model_b);
        for (text, model) in [(a, &model_a), (&b, &model_b), (a, &model_a), (a, &model_a)] {
            assert_eq!(&exo_model_of(text, "t").unwrap(), model);
        }
        let err = exo_model_of("arms = 3", "broken.toml").unwrap_err();
        assert!(err.to_string().contains("broken.toml"), "{err}");
        assert_eq!(exo_model_of(a, "t").unwrap(), model_a);
    }
}
