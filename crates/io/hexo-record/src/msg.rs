//! What a recording holds: the [`Record`] enum over every message kind, the hexo-specific message
//! types (exoskeleton frames, joint targets, episode events, camera images), and the recording's
//! description ([`RecordingInfo`], [`Calibration`]).
//!
//! Shared sensor types come from `hexo-core` (`ImuSample`, `LidarScan`, `JointState`,
//! `BaseCommand`, `PoseStamped`).

use hexo_core::Time;
use hexo_core::msg::{BaseCommand, ImuSample, JointState, LidarScan, PoseStamped};
use nalgebra::UnitQuaternion;

/// Quality flags carried by exoskeleton frames and joint targets, OR-ed into the dataset's
/// `quality.flags` column. Upstream stages set them; `hexo dataset check` counts them.
pub mod flags {
    /// At least one joint encoder was invalid (the device's validity bit).
    pub const ENCODER_INVALID: u32 = 1 << 0;
    /// A forearm or glove IMU reading was invalid or stale.
    pub const IMU_INVALID: u32 = 1 << 1;
    /// A glove finger channel was invalid.
    pub const FINGER_INVALID: u32 = 1 << 2;
    /// Retargeting clamped a target to a joint limit.
    pub const RETARGET_CLAMPED: u32 = 1 << 3;
    /// Retargeting IK did not converge.
    pub const IK_NOT_CONVERGED: u32 = 1 << 4;
    /// LiDAR odometry reported degraded tracking.
    pub const ODOMETRY_DEGRADED: u32 = 1 << 5;
    /// An input sample was missing and was held or interpolated.
    pub const INPUT_DROPPED: u32 = 1 << 6;
    /// A kinematic replay found a self-collision.
    pub const SELF_COLLISION: u32 = 1 << 7;

    /// Human-readable names of the set bits, in bit order.
    #[must_use]
    pub fn names(bits: u32) -> Vec<&'static str> {
        const ALL: [(u32, &str); 8] = [
            (ENCODER_INVALID, "encoder_invalid"),
            (IMU_INVALID, "imu_invalid"),
            (FINGER_INVALID, "finger_invalid"),
            (RETARGET_CLAMPED, "retarget_clamped"),
            (IK_NOT_CONVERGED, "ik_not_converged"),
            (ODOMETRY_DEGRADED, "odometry_degraded"),
            (INPUT_DROPPED, "input_dropped"),
            (SELF_COLLISION, "self_collision"),
        ];
        ALL.iter()
            .filter(|(b, _)| bits & b != 0)
            .map(|(_, n)| *n)
            .collect()
    }
}

/// One arm of the exoskeleton at one instant.
///
/// Generic on purpose: the exoskeleton model (`hexo-exo`) names the encoder and finger channels
/// (their names go into [`Calibration::exo_encoder_names`] / [`Calibration::glove_finger_names`]).
#[derive(Clone, Debug, Default, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct ExoArm {
    /// Joint encoder angles in the exoskeleton's own joint order, including the passive DoF and
    /// the elbow motor, rad; shape (n_encoders).
    pub encoders: Vec<f64>,
    /// Per-encoder validity; shape (n_encoders).
    pub encoder_valid: Vec<bool>,
    /// Forearm IMU orientation `world_from_imu` (the IMU's own gravity-aligned world), `None`
    /// when invalid.
    pub forearm_imu: Option<UnitQuaternion<f64>>,
    /// Glove (wrist) IMU orientation, `None` when invalid.
    pub glove_imu: Option<UnitQuaternion<f64>>,
    /// Glove finger channels, normalised 0 (open) … 1 (closed); shape (n_fingers).
    pub fingers: Vec<f64>,
    /// Per-finger validity; shape (n_fingers).
    pub finger_valid: Vec<bool>,
}

/// One exoskeleton frame: both arms sampled together.
#[derive(Clone, Debug, Default, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct ExoFrame {
    /// Time of validity.
    pub stamp: Time,
    /// `[left, right]`.
    pub arms: [ExoArm; 2],
    /// [`flags`] bits.
    pub flags: u32,
}

/// Whole-robot joint position targets in `hexo-robot` order: the 29 body joints (unitree_sdk2
/// order) then the 12 Inspire joints, rad (hands as joint angles, not the [0, 1] command).
#[derive(Clone, Debug, Default, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct JointTargets {
    /// Time of validity.
    pub stamp: Time,
    /// Targets, rad; shape (41) = `hexo_robot::NUM_ACTIVE_JOINTS`.
    pub position: Vec<f64>,
    /// [`flags`] bits.
    pub flags: u32,
}

/// The three cameras of both the exoskeleton and the robot (paper: head D455, two wrist
/// fisheye cameras).
#[derive(
    Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord, serde::Serialize, serde::Deserialize,
)]
#[serde(rename_all = "snake_case")]
pub enum Camera {
    /// Head camera.
    Head,
    /// Left wrist camera.
    LeftWrist,
    /// Right wrist camera.
    RightWrist,
}

impl Camera {
    /// All cameras in dataset order.
    pub const ALL: [Camera; 3] = [Camera::Head, Camera::LeftWrist, Camera::RightWrist];

    /// Snake-case name (`head`, `left_wrist`, `right_wrist`).
    #[must_use]
    pub fn name(self) -> &'static str {
        match self {
            Camera::Head => "head",
            Camera::LeftWrist => "left_wrist",
            Camera::RightWrist => "right_wrist",
        }
    }

    /// Index in [`Camera::ALL`].
    #[must_use]
    pub fn index(self) -> usize {
        self as usize
    }
}

/// A compressed camera image.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct CameraImage {
    /// Which camera.
    pub camera: Camera,
    /// Time of exposure.
    pub stamp: Time,
    /// `jpeg` or `png` (Foxglove `CompressedImage.format`).
    pub format: String,
    /// The encoded bytes.
    pub data: Vec<u8>,
}

/// What an [`EpisodeEvent`] marks.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum EpisodeEventKind {
    /// An episode starts (its task text is in the event).
    Begin,
    /// The episode ends.
    End,
    /// The operator discarded the episode since its `Begin`.
    Discard,
}

/// Episode boundary with its language annotation.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct EpisodeEvent {
    /// When.
    pub stamp: Time,
    /// Begin, end or discard.
    pub kind: EpisodeEventKind,
    /// Episode number inside this recording (0-based).
    pub episode: u32,
    /// Task text, e.g. "Pick up the toy and place it in the tray".
    pub task: String,
    /// Operator's success verdict (meaningful at `End`).
    pub success: bool,
}

/// One message of a recording.
#[derive(Clone, Debug, PartialEq)]
#[non_exhaustive]
pub enum Record {
    /// Exoskeleton + glove frame (`/exo/frame`).
    Exo(ExoFrame),
    /// Mid-360 built-in IMU (`/livox/imu`), SI units.
    LidarImu(ImuSample),
    /// Mid-360 scan (`/livox/lidar`).
    Lidar(LidarScan),
    /// A camera image (`/camera/<name>/compressed`).
    Image(CameraImage),
    /// Measured G1 joint state, 41 joints in `hexo-robot` order (`/robot/joint_state`).
    RobotState(JointState),
    /// Whole-body joint targets (`/robot/joint_targets`).
    JointTargets(JointTargets),
    /// Base command for the RL controller (`/robot/base_command`).
    BaseCommand(BaseCommand),
    /// `world_from_torso` of the operator or robot (`/odometry/pose`).
    Pose(PoseStamped),
    /// Episode boundary (`/hexo/episode`).
    Episode(EpisodeEvent),
}

impl Record {
    /// Time of validity.
    #[must_use]
    pub fn stamp(&self) -> Time {
        match self {
            Record::Exo(m) => m.stamp,
            Record::LidarImu(m) => m.stamp,
            Record::Lidar(m) => m.stamp,
            Record::Image(m) => m.stamp,
            Record::RobotState(m) => m.stamp,
            Record::JointTargets(m) => m.stamp,
            Record::BaseCommand(m) => m.stamp,
            Record::Pose(m) => m.stamp,
            Record::Episode(m) => m.stamp,
        }
    }

    /// The MCAP topic this record is written to.
    #[must_use]
    pub fn topic(&self) -> &'static str {
        match self {
            Record::Exo(_) => topics::EXO,
            Record::LidarImu(_) => topics::LIDAR_IMU,
            Record::Lidar(_) => topics::LIDAR,
            Record::Image(m) => topics::camera(m.camera),
            Record::RobotState(_) => topics::ROBOT_STATE,
            Record::JointTargets(_) => topics::JOINT_TARGETS,
            Record::BaseCommand(_) => topics::BASE_COMMAND,
            Record::Pose(_) => topics::POSE,
            Record::Episode(_) => topics::EPISODE,
        }
    }
}

/// Topic names.
pub mod topics {
    use super::Camera;
    /// Exoskeleton frames (`hexo.ExoFrame`).
    pub const EXO: &str = "/exo/frame";
    /// Mid-360 IMU (`hexo.Imu`).
    pub const LIDAR_IMU: &str = "/livox/imu";
    /// Mid-360 scans (`foxglove.PointCloud`, fields x y z intensity offset_ns line).
    pub const LIDAR: &str = "/livox/lidar";
    /// Head camera (`foxglove.CompressedImage`).
    pub const CAMERA_HEAD: &str = "/camera/head/compressed";
    /// Left wrist camera.
    pub const CAMERA_LEFT_WRIST: &str = "/camera/left_wrist/compressed";
    /// Right wrist camera.
    pub const CAMERA_RIGHT_WRIST: &str = "/camera/right_wrist/compressed";
    /// Measured robot joints (`hexo.JointState`).
    pub const ROBOT_STATE: &str = "/robot/joint_state";
    /// Whole-body targets (`hexo.JointTargets`).
    pub const JOINT_TARGETS: &str = "/robot/joint_targets";
    /// Base command (`hexo.BaseCommand`).
    pub const BASE_COMMAND: &str = "/robot/base_command";
    /// Odometry `world_from_torso` (`foxglove.PoseInFrame`).
    pub const POSE: &str = "/odometry/pose";
    /// Episode boundaries (`hexo.EpisodeEvent`).
    pub const EPISODE: &str = "/hexo/episode";

    /// The topic of one camera.
    #[must_use]
    pub fn camera(camera: Camera) -> &'static str {
        match camera {
            Camera::Head => CAMERA_HEAD,
            Camera::LeftWrist => CAMERA_LEFT_WRIST,
            Camera::RightWrist => CAMERA_RIGHT_WRIST,
        }
    }
}

/// Where a recording's data comes from: an exoskeleton wearer or robot teleoperation.
/// Becomes the per-episode `source` of the dataset, so training can mix them in chosen ratios.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum DataSource {
    /// HumanoidExo (real or simulated wearer).
    Exo,
    /// Teleoperated robot (real or simulated).
    Teleop,
}

impl DataSource {
    /// `exo` or `teleop`.
    #[must_use]
    pub fn name(self) -> &'static str {
        match self {
            DataSource::Exo => "exo",
            DataSource::Teleop => "teleop",
        }
    }
}

/// The recording's description, written as the MCAP metadata record `hexo.recording`.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RecordingInfo {
    /// Exoskeleton or teleoperation.
    pub source: DataSource,
    /// Whether the data is simulated (MuJoCo) rather than from hardware.
    pub simulated: bool,
    /// Robot type string for datasets (default for hexo: `Unitree_G1_Inspire`).
    pub robot_type: String,
    /// Which device/program produced it, e.g. `hexo-sim 0.1.0` or `test-pattern`.
    pub producer: String,
    /// What the clock's zero is: `sim` (simulated time since start) or `unix`.
    pub clock: String,
    /// The odometry that ran online while recording and wrote `/odometry/pose`, e.g.
    /// `hexo-lio 0.1.0` (as the exoskeleton's computer runs FAST-LIO live for teleoperation);
    /// `None` when the recording has no online poses (conversion then runs the odometry).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub odometry: Option<String>,
}

impl RecordingInfo {
    /// Name of the MCAP metadata record.
    pub const METADATA_NAME: &'static str = "hexo.recording";
}

/// A camera's intrinsics (pinhole + distortion as Foxglove's `CameraCalibration`).
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CameraInfo {
    /// Which camera.
    pub camera: Camera,
    /// Image width, px.
    pub width: u32,
    /// Image height, px.
    pub height: u32,
    /// Focal lengths and principal point, px: `[fx, fy, cx, cy]`.
    pub intrinsics: [f64; 4],
    /// Distortion model name (`plumb_bob`, `kannala_brandt` for the fisheye wrist cameras).
    pub distortion_model: String,
    /// Distortion coefficients.
    pub distortion: Vec<f64>,
}

/// Calibration of a capture, stored as the MCAP attachment `calibration.json` at the start of the
/// file (written before the first message, so it survives truncation).
#[derive(Clone, Debug, Default, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Calibration {
    /// Camera intrinsics.
    pub cameras: Vec<CameraInfo>,
    /// Names of the exoskeleton encoder channels of one arm, in [`ExoArm::encoders`] order.
    pub exo_encoder_names: Vec<String>,
    /// Names of the glove finger channels, in [`ExoArm::fingers`] order.
    pub glove_finger_names: Vec<String>,
    /// Rigid extrinsics `a_from_b`, keyed by name (e.g. `torso_from_lidar`): translation (m) and
    /// rotation quaternion `[w, x, y, z]`.
    pub transforms: std::collections::BTreeMap<String, ([f64; 3], [f64; 4])>,
    /// Device-specific calibration owned by the stage that uses it (e.g. `hexo-exo`'s link
    /// lengths and wrist home quaternions under `"exo"`), kept verbatim.
    pub extra: serde_json::Map<String, serde_json::Value>,
}

impl Calibration {
    /// Attachment name.
    pub const ATTACHMENT_NAME: &'static str = "calibration.json";
}
