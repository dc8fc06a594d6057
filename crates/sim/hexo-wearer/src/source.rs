//! The wearer as a `hexo_record::Source`: everything a HumanoidExo capture holds, simulated,
//! time-ordered on one clock (zero at the recording's start).
//!
//! | topic | rate | from |
//! |---|---|---|
//! | `/exo/frame` | 100 Hz | `hexo_exo::VirtualExo` on the scripted human: raw encoder angles (counts · 2π / counts-per-rev, unit zeros drawn at random), both IMU quaternions in their own yawed worlds, glove raw values |
//! | `/livox/imu` | 200 Hz | `hexo_sensors::imu::ImuModel` on the exact torso kinematics of the back mount |
//! | `/livox/lidar` | 10 Hz | `hexo_sensors::mid360` scan pattern cast by `hexo_sim::MujocoCaster` on the same MuJoCo scene (the wearer's body included), stamped at the scan's start |
//! | `/camera/{head,left_wrist,right_wrist}/compressed` | 30 Hz | MuJoCo renders of the cameras on the wearer's head and gloves, JPEG |
//! | `/hexo/episode` | — | begin (with the task text) after the home pose, end after the retract |
//!
//! The calibration attachment carries the camera intrinsics, the exoskeleton's channel names,
//! the mount extrinsics (`torso_from_lidar`, `lidar_from_imu`, `torso_from_exo_torso`,
//! `hand_from_{left,right}_wrist_camera`) and, under `extra["exo"]`, what `hexo-dataset`'s
//! calibrate stage needs: the exoskeleton model (`model_toml`), the nominal calibration to start
//! the home capture from (`calibration`), the home-pose window (`home: {begin_ns, end_ns}`) and
//! the decoder thresholds (`decoder`); `extra["wearer"]` describes the episode.

use std::time::Instant;

use hexo_core::msg::ImuSample;
use hexo_core::{Duration, Time};
use hexo_exo::{DecoderConfig, ExoModel, VirtualExo, VirtualExoConfig};
use hexo_record::{
    Calibration, Camera, CameraImage, CameraInfo, DataSource, EpisodeEvent, EpisodeEventKind,
    ExoArm, ExoFrame, Record, RecordingInfo, Source, SourceError,
};
use hexo_robot::Side;
use hexo_sensors::imu::ImuModel;
use hexo_sensors::mid360::{Mid360Params, ScanBuffers, lidar_from_imu, simulate_scan_along};
use hexo_sim::MujocoCaster;
use nalgebra::{Isometry3, Quaternion, UnitQuaternion};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

use crate::body::wrist_camera_in_hand;
use crate::config::WearerConfig;
use crate::error::WearerError;
use crate::script::{Script, WearerState};
use crate::truth::TruthWriter;
use crate::world::{World, pose_data};

/// What stays alive across episodes: the ray caster's MuJoCo state (also rendered from) and the
/// EGL renderer (a few hundred ms to create).
pub struct Rig<'w> {
    world: &'w World,
    caster: MujocoCaster<'w>,
    #[cfg(feature = "render")]
    renderer: Option<hexo_sim::render::Renderer>,
    #[cfg(feature = "render")]
    image: hexo_sim::render::Image,
    cfg: WearerConfig,
}

impl<'w> Rig<'w> {
    /// A rig on `world`; creates the renderer when cameras are enabled.
    ///
    /// # Errors
    /// [`WearerError::Sim`] when rendering is asked for but no EGL device is available, or
    /// [`WearerError::Config`] when cameras are enabled in a build without `render`.
    pub fn new(world: &'w World, cfg: &WearerConfig) -> Result<Self, WearerError> {
        cfg.validate()?;
        let caster = MujocoCaster::new(&world.model, &world.scene);
        #[cfg(feature = "render")]
        let renderer = if cfg.cameras.enabled {
            Some(hexo_sim::render::Renderer::new(
                &world.model,
                cfg.cameras.width as usize,
                cfg.cameras.height as usize,
            )?)
        } else {
            None
        };
        #[cfg(not(feature = "render"))]
        if cfg.cameras.enabled {
            return Err(WearerError::Config(
                "cameras.enabled needs hexo-wearer's `render` feature".into(),
            ));
        }
        Ok(Self {
            world,
            caster,
            #[cfg(feature = "render")]
            renderer,
            #[cfg(feature = "render")]
            image: hexo_sim::render::Image {
                width: 0,
                height: 0,
                rgb: Vec::new(),
            },
            cfg: cfg.clone(),
        })
    }

    /// The world.
    #[must_use]
    pub fn world(&self) -> &'w World {
        self.world
    }

    /// The configuration.
    #[must_use]
    pub fn config(&self) -> &WearerConfig {
        &self.cfg
    }

    /// Poses the scene at `state` and renders `camera` (RGB, rows top to bottom).
    ///
    /// # Errors
    /// [`WearerError::Sim`] on a rendering failure; [`WearerError::Config`] without a renderer.
    pub fn render(
        &mut self,
        state: &WearerState,
        camera: Camera,
    ) -> Result<(u32, u32, Vec<u8>), WearerError> {
        pose_data(self.world, self.caster.data_mut(), state);
        self.render_posed(camera)?;
        #[cfg(feature = "render")]
        {
            Ok((
                self.cfg.cameras.width,
                self.cfg.cameras.height,
                self.image.rgb.clone(),
            ))
        }
        #[cfg(not(feature = "render"))]
        {
            Err(WearerError::Config("built without rendering".into()))
        }
    }

    fn render_posed(&mut self, camera: Camera) -> Result<(), WearerError> {
        #[cfg(feature = "render")]
        {
            let Some(r) = self.renderer.as_mut() else {
                return Err(WearerError::Config("cameras are disabled".into()));
            };
            let cam = self.world.idx.cameras[camera.index()];
            // mujoco-rs returns the image top row first.
            r.render_into(self.caster.data_mut(), cam, &mut self.image)?;
            Ok(())
        }
        #[cfg(not(feature = "render"))]
        {
            let _ = camera;
            Err(WearerError::Config("built without rendering".into()))
        }
    }
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Stream {
    Exo,
    Imu,
    Lidar,
    Camera(Camera),
}

/// Where the time went (for `hexo sim record-exo`'s summary).
#[derive(Clone, Copy, Debug, Default, PartialEq, serde::Serialize)]
pub struct SourceTimings {
    /// Camera images rendered.
    pub images: u64,
    /// Seconds rendering (and flipping).
    pub render_s: f64,
    /// Seconds JPEG-encoding.
    pub jpeg_s: f64,
    /// Scans cast.
    pub scans: u64,
    /// Seconds casting and simulating scans.
    pub lidar_s: f64,
    /// Exoskeleton frames.
    pub exo_frames: u64,
    /// Seconds in the script, the virtual exoskeleton and the IMU.
    pub exo_s: f64,
}

/// One episode of the simulated wearer as a recording source.
pub struct WearerSource<'a, 'w> {
    rig: &'a mut Rig<'w>,
    script: Script,
    vexo: VirtualExo,
    imu: ImuModel,
    rng: ChaCha8Rng,
    mid360: Mid360Params,
    torso_from_imu: Isometry3<f64>,
    torso_from_lidar: Isometry3<f64>,
    streams: Vec<(Stream, i64, i64)>,
    events: Vec<EpisodeEvent>,
    next_event: usize,
    end_ns: i64,
    posed_at: Option<i64>,
    truth: Option<TruthWriter>,
    bufs: ScanBuffers,
    timings: SourceTimings,
    name: String,
}

/// Converts a hexo-exo device frame into the recording's exoskeleton frame: encoder counts as
/// raw angles (`counts · 2π / counts_per_rev`, before any zero or sign: calibration happens
/// downstream), the elbow encoder appended to the coordinates, quaternions as read, glove raw
/// values.
#[must_use]
pub fn record_frame(model: &ExoModel, f: &hexo_exo::ExoFrame) -> ExoFrame {
    let arm = |side: Side| {
        let a = model.arm(side);
        let fa = f.arm(side);
        let n = a.dof();
        let mut encoders = vec![0.0; n + 1];
        let mut valid = vec![false; n + 1];
        if let Some(e) = &fa.encoders {
            for (i, (c, counts)) in a.coordinates.iter().zip(&e.counts).enumerate() {
                if let Some(raw) = c.encoder.raw_angle(*counts) {
                    encoders[i] = raw;
                    valid[i] = true;
                }
            }
        }
        if let Some(e) = &fa.elbow
            && let Some(raw) = a.elbow.encoder.raw_angle(e.counts)
        {
            encoders[n] = raw;
            valid[n] = true;
        }
        let q = |r: &Option<hexo_exo::sensors::ImuReading>| {
            r.as_ref().map(|r| {
                UnitQuaternion::new_unchecked(Quaternion::new(
                    r.wxyz[0], r.wxyz[1], r.wxyz[2], r.wxyz[3],
                ))
            })
        };
        let (fingers, finger_valid) = match &fa.glove {
            Some(g) => (g.raw.clone(), vec![true; g.raw.len()]),
            None => (vec![0.0; a.glove.len()], vec![false; a.glove.len()]),
        };
        ExoArm {
            encoders,
            encoder_valid: valid,
            forearm_imu: q(&fa.forearm_imu),
            glove_imu: q(&fa.glove_imu),
            fingers,
            finger_valid,
        }
    };
    ExoFrame {
        stamp: f.stamp,
        arms: [arm(Side::Left), arm(Side::Right)],
        flags: 0,
    }
}

fn ns(s: f64) -> i64 {
    #[allow(clippy::cast_possible_truncation)]
    let v = (s * 1e9).round() as i64;
    v
}

impl<'a, 'w> WearerSource<'a, 'w> {
    /// A source playing `script` on `rig`; writes ground truth to `truth` if given.
    #[must_use]
    pub fn new(rig: &'a mut Rig<'w>, script: Script, truth: Option<TruthWriter>) -> Self {
        let cfg = rig.cfg.clone();
        let world = rig.world;
        let vexo = VirtualExo::new(
            world.exo.clone(),
            VirtualExoConfig {
                seed: script.params.exo_seed,
                ..cfg.virtual_exo
            },
        );
        let mut rng = ChaCha8Rng::seed_from_u64(script.params.sensor_seed);
        let imu = ImuModel::new(cfg.lidar.imu(), &mut rng);
        let mid360 = cfg.lidar.mid360();
        let torso_from_lidar = cfg.body.torso_from_lidar();
        let torso_from_imu = torso_from_lidar * lidar_from_imu();
        let end_ns = ns(script.duration);
        let mut streams = vec![(Stream::Exo, ns(1.0 / cfg.exo_hz), 0)];
        if cfg.lidar.enabled {
            streams.push((Stream::Imu, cfg.lidar.imu().period_ns(), 0));
            streams.push((Stream::Lidar, mid360.scan_period_ns(), 0));
        }
        if cfg.cameras.enabled {
            for c in Camera::ALL {
                streams.push((Stream::Camera(c), ns(1.0 / cfg.cameras.fps), 0));
            }
        }
        let text = script.params.task.text().to_owned();
        let events = vec![
            EpisodeEvent {
                stamp: Time(ns(script.t_begin)),
                kind: EpisodeEventKind::Begin,
                episode: 0,
                task: text.clone(),
                success: false,
            },
            EpisodeEvent {
                stamp: Time(ns(script.t_end)),
                kind: EpisodeEventKind::End,
                episode: 0,
                task: text,
                success: true,
            },
        ];
        let name = format!("wearer-{}", script.params.task.name());
        Self {
            rig,
            script,
            vexo,
            imu,
            rng,
            mid360,
            torso_from_imu,
            torso_from_lidar,
            streams,
            events,
            next_event: 0,
            end_ns,
            posed_at: None,
            truth,
            bufs: ScanBuffers::default(),
            timings: SourceTimings::default(),
            name,
        }
    }

    /// The script played.
    #[must_use]
    pub fn script(&self) -> &Script {
        &self.script
    }

    /// Where the time went so far.
    #[must_use]
    pub fn timings(&self) -> SourceTimings {
        self.timings
    }

    /// Flushes the ground-truth file (call after the recording finished).
    ///
    /// # Errors
    /// [`WearerError::Io`].
    pub fn finish(&mut self) -> Result<(), WearerError> {
        match self.truth.take() {
            Some(t) => t.finish(),
            None => Ok(()),
        }
    }

    fn pick(&self) -> Option<usize> {
        let mut best: Option<usize> = None;
        for (i, s) in self.streams.iter().enumerate() {
            let t = s.2;
            let last_ok = match s.0 {
                Stream::Lidar => t + s.1 <= self.end_ns,
                _ => t <= self.end_ns,
            };
            if !last_ok {
                continue;
            }
            if best.is_none_or(|b| t < self.streams[b].2) {
                best = Some(i);
            }
        }
        best
    }

    fn pose_at(&mut self, t_ns: i64) {
        if self.posed_at == Some(t_ns) {
            return;
        }
        #[allow(clippy::cast_precision_loss)]
        let state = self.script.state(t_ns as f64 * 1e-9);
        pose_data(self.rig.world, self.rig.caster.data_mut(), &state);
        self.posed_at = Some(t_ns);
    }

    fn exo_record(&mut self, t_ns: i64) -> Result<Record, SourceError> {
        let tick = Instant::now();
        #[allow(clippy::cast_precision_loss)]
        let state = self.script.state(t_ns as f64 * 1e-9);
        let stamp = Time(t_ns);
        let frame = self.script.human_frame(&state, stamp);
        let (f, _) = self.vexo.read(&frame, true);
        if let Some(tw) = self.truth.as_mut() {
            tw.push(stamp, &state, self.script.params.toy_index)?;
        }
        self.timings.exo_frames += 1;
        self.timings.exo_s += tick.elapsed().as_secs_f64();
        Ok(Record::Exo(record_frame(&self.rig.world.exo, &f)))
    }

    fn imu_record(&mut self, t_ns: i64) -> Record {
        #[allow(clippy::cast_precision_loss)]
        let k = self
            .script
            .carrier
            .frame(t_ns as f64 * 1e-9, &self.torso_from_imu);
        let s: ImuSample = self.imu.sample(Time(t_ns), &k, &mut self.rng);
        Record::LidarImu(s)
    }

    fn lidar_record(&mut self, t_ns: i64, period: i64) -> Record {
        let tick = Instant::now();
        // The body is posed at the scan's middle; the sensor moves along its whole sweep.
        self.pose_at(t_ns + period / 2);
        let index = u64::try_from(t_ns / period.max(1)).unwrap_or(0);
        let carrier = &self.script.carrier;
        let mount = self.torso_from_lidar;
        let (scan, _tags) = simulate_scan_along(
            &self.mid360,
            &mut |t| carrier.frame(t, &mount).pose,
            &self.rig.world.scene,
            &mut self.rig.caster,
            Time::ZERO,
            index,
            &mut self.rng,
            &mut self.bufs,
        );
        self.timings.scans += 1;
        self.timings.lidar_s += tick.elapsed().as_secs_f64();
        Record::Lidar(scan)
    }

    fn camera_record(&mut self, t_ns: i64, camera: Camera) -> Result<Record, SourceError> {
        let tick = Instant::now();
        self.pose_at(t_ns);
        self.rig.render_posed(camera)?;
        self.timings.render_s += tick.elapsed().as_secs_f64();
        let tick = Instant::now();
        let c = &self.rig.cfg.cameras;
        #[cfg(feature = "render")]
        let data =
            hexo_record::jpeg::encode_jpeg(&self.rig.image.rgb, c.width, c.height, c.jpeg_quality)?;
        #[cfg(not(feature = "render"))]
        let data: Vec<u8> = {
            let _ = c;
            Vec::new()
        };
        self.timings.jpeg_s += tick.elapsed().as_secs_f64();
        self.timings.images += 1;
        Ok(Record::Image(CameraImage {
            camera,
            stamp: Time(t_ns),
            format: "jpeg".to_owned(),
            data,
        }))
    }
}

/// Pinhole intrinsics `[fx, fy, cx, cy]` of a MuJoCo camera with vertical field of view
/// `fovy_deg` rendering `w × h` (square pixels, principal point at the centre).
#[must_use]
pub fn intrinsics(fovy_deg: f64, w: u32, h: u32) -> [f64; 4] {
    let (fw, fh) = (f64::from(w), f64::from(h));
    let f = 0.5 * fh / (0.5 * fovy_deg.to_radians()).tan();
    [f, f, 0.5 * fw, 0.5 * fh]
}

fn iso_entry(m: &Isometry3<f64>) -> ([f64; 3], [f64; 4]) {
    let t = m.translation.vector;
    ([t.x, t.y, t.z], hexo_core::quat_to_wxyz(&m.rotation))
}

impl Source for WearerSource<'_, '_> {
    fn name(&self) -> &str {
        &self.name
    }

    fn info(&self) -> RecordingInfo {
        RecordingInfo {
            source: DataSource::Exo,
            simulated: true,
            robot_type: "Unitree_G1_Inspire".to_owned(),
            producer: format!(
                "hexo-wearer {} ({})",
                env!("CARGO_PKG_VERSION"),
                self.script.params.task.name()
            ),
            clock: "sim".to_owned(),
            odometry: None,
        }
    }

    fn calibration(&self) -> Option<Calibration> {
        let cfg = &self.rig.cfg;
        let world = self.rig.world;
        let exo = &world.exo;
        let mut cal = Calibration::default();
        if cfg.cameras.enabled {
            let (w, h) = (cfg.cameras.width, cfg.cameras.height);
            for c in Camera::ALL {
                let fovy = match c {
                    Camera::Head => hexo_robot::sensors::HEAD_CAMERA.fovy_deg,
                    Camera::LeftWrist => hexo_robot::sensors::wrist_camera(Side::Left).fovy_deg,
                    Camera::RightWrist => hexo_robot::sensors::wrist_camera(Side::Right).fovy_deg,
                };
                cal.cameras.push(CameraInfo {
                    camera: c,
                    width: w,
                    height: h,
                    intrinsics: intrinsics(fovy, w, h),
                    distortion_model: "plumb_bob".to_owned(),
                    distortion: vec![0.0; 5],
                });
            }
        }
        let a = &exo.left;
        cal.exo_encoder_names = a
            .coordinates
            .iter()
            .map(|c| c.name.clone())
            .chain(std::iter::once("elbow".to_owned()))
            .collect();
        cal.glove_finger_names = a.glove.iter().map(|g| g.name.clone()).collect();
        let t = &mut cal.transforms;
        t.insert("torso_from_lidar".into(), iso_entry(&self.torso_from_lidar));
        t.insert("lidar_from_imu".into(), iso_entry(&lidar_from_imu()));
        t.insert(
            "torso_from_exo_torso".into(),
            iso_entry(&cfg.body.torso_from_exo_torso()),
        );
        for side in Side::BOTH {
            t.insert(
                format!("hand_from_{}_wrist_camera", side.name()),
                iso_entry(&wrist_camera_in_hand(side)),
            );
        }
        let nominal = hexo_exo::Calibration::nominal(exo);
        let exo_extra = serde_json::json!({
            "model_toml": exo.to_toml().unwrap_or_default(),
            "calibration": nominal,
            "home": {
                "begin_ns": ns(0.1),
                "end_ns": ns(self.script.home_end - 0.05),
            },
            "decoder": DecoderConfig::default(),
        });
        cal.extra.insert("exo".into(), exo_extra);
        cal.extra.insert(
            "wearer".into(),
            serde_json::json!({
                "episode": self.script.params,
                "layout": world.layout,
                "body": cfg.body,
                "lidar": cfg.lidar,
                "exo_hz": cfg.exo_hz,
            }),
        );
        Some(cal)
    }

    fn duration_hint(&self) -> Option<Duration> {
        Some(Duration(self.end_ns))
    }

    fn next_record(&mut self) -> Result<Option<Record>, SourceError> {
        let next = self.pick();
        if let Some(e) = self.events.get(self.next_event)
            && next.is_none_or(|i| e.stamp.0 <= self.streams[i].2)
        {
            self.next_event += 1;
            return Ok(Some(Record::Episode(e.clone())));
        }
        let Some(i) = next else {
            return Ok(None);
        };
        let (stream, period, t) = self.streams[i];
        self.streams[i].2 = t + period;
        let rec = match stream {
            Stream::Exo => self.exo_record(t)?,
            Stream::Imu => self.imu_record(t),
            Stream::Lidar => self.lidar_record(t, period),
            Stream::Camera(c) => self.camera_record(t, c)?,
        };
        Ok(Some(rec))
    }
}
