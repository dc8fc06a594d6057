//! The wearer's configuration (TOML, every field with its default; saved beside the recordings).
//!
//! How episodes vary (toy, side, position, yaw, tempo, where the wearer stands, the walk) is
//! not here: it is the task's, shared with the robot (`hexo-tasks`' `assets/tasks/*.toml`).

use hexo_exo::VirtualExoConfig;
use hexo_exo::virtual_exo::{EncoderNoise, GloveNoise, ImuNoise};
use hexo_sensors::imu::ImuParams;
use hexo_sensors::mid360::Mid360Params;

use crate::body::BodyDims;
use crate::error::WearerError;

/// The three cameras.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct CameraConfig {
    /// Render and record the head and wrist cameras (default: true; false needs no EGL).
    pub enabled: bool,
    /// Image width, px (default: 320: a quarter of the D455 stream's pixels; llvmpipe renders a
    /// frame in ~10–30 ms whatever the size, and conversion encodes three streams of it).
    pub width: u32,
    /// Image height, px (default: 240).
    pub height: u32,
    /// Frame rate, Hz (default: 30, the dataset rate).
    pub fps: f64,
    /// JPEG quality 1–100 (default: 90).
    pub jpeg_quality: u8,
    /// Downward tilt of the head camera on the wearer's head, degrees (default: 25; the head
    /// itself pitches towards what the wearer looks at).
    pub head_tilt_deg: f64,
}

impl Default for CameraConfig {
    fn default() -> Self {
        Self {
            enabled: true,
            width: 320,
            height: 240,
            fps: 30.0,
            jpeg_quality: 90,
            head_tilt_deg: 25.0,
        }
    }
}

/// The back-mounted Mid-360 and its IMU.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct LidarConfig {
    /// Record the Mid-360 scans and IMU (default: true).
    pub enabled: bool,
    /// Points per 0.1 s scan (default: 20 000, the sensor's 200 k points/s).
    pub points_per_scan: u32,
    /// Range and angle noise, dropouts and outliers as `hexo_sensors::mid360` models them
    /// (default: true; false = exact geometry).
    pub noise: bool,
    /// IMU noise densities, biases and random walks of the ICM-40609 (default: true).
    pub imu_noise: bool,
}

impl Default for LidarConfig {
    fn default() -> Self {
        Self {
            enabled: true,
            points_per_scan: 20_000,
            noise: true,
            imu_noise: true,
        }
    }
}

impl LidarConfig {
    /// The hexo-sensors LiDAR parameters. The wearer's own body is in the MuJoCo scene, so the
    /// analytic head-and-shoulders occlusion model is off.
    #[must_use]
    pub fn mid360(&self) -> Mid360Params {
        let base = if self.noise {
            Mid360Params::default()
        } else {
            Mid360Params::ideal()
        };
        Mid360Params {
            points_per_scan: self.points_per_scan,
            body_occlusion: false,
            ..base
        }
    }

    /// The hexo-sensors IMU parameters.
    #[must_use]
    pub fn imu(&self) -> ImuParams {
        if self.imu_noise {
            ImuParams::default()
        } else {
            ImuParams::ideal()
        }
    }
}

/// The simulated wearer.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct WearerConfig {
    /// Body dimensions (default: see [`BodyDims`]).
    pub body: BodyDims,
    /// Cameras (default: see [`CameraConfig`]).
    pub cameras: CameraConfig,
    /// LiDAR and IMU (default: see [`LidarConfig`]).
    pub lidar: LidarConfig,
    /// Exoskeleton frame rate, Hz (default: 100).
    pub exo_hz: f64,
    /// Home pose held at the start of every recording for the calibration capture (and the
    /// odometry's still initialisation), s (default: 1.5).
    pub home_s: f64,
    /// Idle time after the episode's end before the recording stops, s (default: 0.3).
    pub tail_s: f64,
    /// Virtual exoskeleton errors (default: IMU white noise 0.2°, tilt bias 0.3°, yaw drift
    /// 0.02 °/s, encoder noise 0.5 counts, glove noise 1 %; random encoder zeros and IMU world
    /// yaws, as on a freshly assembled unit). The seed is drawn per episode.
    pub virtual_exo: VirtualExoConfig,
}

impl Default for WearerConfig {
    fn default() -> Self {
        Self {
            body: BodyDims::default(),
            cameras: CameraConfig::default(),
            lidar: LidarConfig::default(),
            exo_hz: 100.0,
            home_s: 1.5,
            tail_s: 0.3,
            virtual_exo: VirtualExoConfig {
                imu: ImuNoise {
                    noise_deg: 0.2,
                    bias_deg: 0.3,
                    drift_deg_per_s: 0.02,
                    dropout: 0.0,
                },
                encoder: EncoderNoise {
                    noise_counts: 0.5,
                    dropout: 0.0,
                },
                glove: GloveNoise {
                    noise: 0.01,
                    dropout: 0.0,
                },
                ..VirtualExoConfig::default()
            },
        }
    }
}

impl WearerConfig {
    /// From TOML text (`origin` names it in errors).
    ///
    /// # Errors
    /// [`WearerError::Toml`], or [`WearerError::Config`] for values out of range.
    pub fn from_toml_str(text: &str, origin: &str) -> Result<Self, WearerError> {
        let c: Self = toml::from_str(text).map_err(|e| WearerError::Toml {
            origin: origin.to_owned(),
            source: Box::new(e),
        })?;
        c.validate()?;
        Ok(c)
    }

    /// The resolved configuration as TOML.
    ///
    /// # Errors
    /// [`WearerError::Config`] if serialisation fails.
    pub fn to_toml(&self) -> Result<String, WearerError> {
        toml::to_string(self).map_err(|e| WearerError::Config(e.to_string()))
    }

    /// Checks ranges.
    ///
    /// # Errors
    /// [`WearerError::Config`] naming the field.
    pub fn validate(&self) -> Result<(), WearerError> {
        let bad = |what: String| Err(WearerError::Config(what));
        let c = &self.cameras;
        if c.enabled && (c.width < 16 || c.height < 16 || c.width > 4096 || c.height > 4096) {
            return bad(format!(
                "cameras.width/height {}×{} must be 16…4096",
                c.width, c.height
            ));
        }
        if !(c.fps > 0.0 && c.fps <= 120.0) {
            return bad(format!("cameras.fps {} must be in (0, 120]", c.fps));
        }
        if c.jpeg_quality == 0 || c.jpeg_quality > 100 {
            return bad(format!(
                "cameras.jpeg_quality {} must be 1…100",
                c.jpeg_quality
            ));
        }
        if !(self.exo_hz >= 10.0 && self.exo_hz <= 1000.0) {
            return bad(format!("exo_hz {} must be in [10, 1000]", self.exo_hz));
        }
        if !(self.home_s >= 0.6 && self.home_s.is_finite()) {
            return bad(format!(
                "home_s {} must be ≥ 0.6 (calibration capture and odometry initialisation)",
                self.home_s
            ));
        }
        if !(self.tail_s >= 0.0 && self.tail_s.is_finite()) {
            return bad(format!("tail_s {} must be ≥ 0", self.tail_s));
        }
        if self.lidar.enabled && self.lidar.points_per_scan < 100 {
            return bad(format!(
                "lidar.points_per_scan {} must be ≥ 100",
                self.lidar.points_per_scan
            ));
        }
        self.body.validate()
    }
}
