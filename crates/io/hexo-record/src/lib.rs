//! # hexo-record
//!
//! HumanoidExo recordings: everything a capture holds, time-stamped on one clock, in one MCAP
//! file that opens in Foxglove and in rerun.
//!
//! **Does**: define the recording's contents ([`Record`], [`RecordingInfo`], [`Calibration`]),
//! write them ([`RecordingWriter`], [`record`] from any [`Source`]) and read them back as a
//! stream ([`RecordingReader`]: one chunk in memory at a time, damage reported as
//! file + byte offset + last channel + last time, everything before it kept; [`ReadAhead`]
//! runs one on a thread of its own).
//! **Does not**: interpret the data (retargeting is `hexo-retarget`, odometry `hexo-lio`,
//! datasets `hexo-dataset`), or talk to hardware (hardware drivers implement [`Source`]).
//!
//! ## Layout of a recording
//!
//! ```text
//!  MCAP header (profile "")
//!  Metadata  "hexo.recording"   source=exo|teleop, simulated, robot_type, producer, clock,
//!                               [odometry]
//!  Attachment "calibration.json" cameras, exo channel names, extrinsics, device extras
//!  Chunks (zstd, ≤ 4 MiB, closed at least every 1 s of recording time), topics:
//!    /exo/frame                 hexo.ExoFrame         encoders+validity per arm, forearm & glove
//!                                                     IMU quaternions, glove fingers, flags
//!    /livox/lidar               foxglove.PointCloud   x y z intensity (f32) offset_ns (u32) line (u8)
//!    /livox/imu                 hexo.Imu              gyro rad/s, specific force m/s²
//!    /camera/{head,left_wrist,right_wrist}/compressed  foxglove.CompressedImage (JPEG)
//!    /robot/joint_state         hexo.JointState       41 joints, hexo-robot order
//!    /robot/joint_targets       hexo.JointTargets     41 targets + flags
//!    /robot/base_command        hexo.BaseCommand      vx vy yaw_rate height
//!    /odometry/pose             foxglove.PoseInFrame  world_from_torso (the online odometry named
//!                                                     by the metadata's `odometry`, if any)
//!    /hexo/episode              hexo.EpisodeEvent     begin / end / discard + task text
//!  Summary + footer (absent if the writer was killed: the reader then stops at the last chunk)
//! ```
//!
//! All payloads are protobuf: Foxglove's schemas where Foxglove has one, hexo's own
//! (`hexo/hexo.proto`, [`wire`]) otherwise. Protobuf is the encoding that both viewers open:
//! rerun 0.36's MCAP importer decodes Foxglove protobuf schemas into archetypes and other
//! protobuf through reflection, but has no JSON decoder; protobuf is also 2–3× smaller than JSON
//! for joint arrays and needs no text formatting of floats.

pub mod codec;
mod error;
pub mod jpeg;
pub mod msg;
mod read_ahead;
mod reader;
pub mod source;
pub mod wire;
mod writer;

pub use error::{Damage, RecordError};
pub use msg::{
    Calibration, Camera, CameraImage, CameraInfo, DataSource, EpisodeEvent, EpisodeEventKind,
    ExoArm, ExoFrame, JointTargets, Record, RecordingInfo, flags, topics,
};
pub use read_ahead::{BATCH_WEIGHT, ReadAhead, batch_weight_limit, record_weight};
pub use reader::{Entry, RecordingReader};
pub use source::{
    ReplaySource, Source, SourceError, Tap, Tapped, TestPatternConfig, TestPatternSource, record,
};
pub use writer::{Compression, RecordingStats, RecordingWriter, WriterOptions};

/// Version of hexo's recording layout, stored in the `hexo.recording` metadata.
pub const FORMAT_VERSION: u32 = 1;
