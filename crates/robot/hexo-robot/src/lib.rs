//! # hexo-robot
//!
//! The single description of the robot: a Unitree G1 (29 body DoF) with two Inspire hands
//! (6 active + 6 passive DoF each), 41 active DoF in all (paper: "Robot Setup", "Camera View").
//!
//! **Does**:
//! - hold the joint table in unitree_sdk2 motor order ([`joints`]) with limits, efforts,
//!   velocities, the standing pose, PD gains and rotor armature; the Inspire hands' active and
//!   mimic joints and the robot's [0, 1] (1 = open) command normalisation;
//! - load the G1 MJCF downloaded from the mjlab wheel, check it against the table, fit the Inspire
//!   hands (built in MJCF from their kinematic facts, [`inspire`]) and the sensors ([`sensors`]):
//!   [`RobotDescription`];
//! - give the typed kinematic tree the kinematics core builds from
//!   ([`RobotDescription::kinematic_tree`]), and generate MuJoCo scenes ([`scene::generate`]).
//!
//! - build the robot's kinematic model for `hexo-kin` from that same tree ([`RobotKinematics`]).
//!
//! **Does not**: simulate (`hexo-sim`), implement kinematics algorithms (`hexo-kin`), or talk to the robot
//! (`hexo-bridge`).
//!
//! ```text
//! pelvis ─┬─ legs (0–11) ─ feet
//!         └─ waist (12–14) ─ torso_link ─┬─ head camera, mid360, imu_in_torso
//!                                         └─ arms (15–28) ─ wrist_yaw_link ─ Inspire hand, wrist camera
//! ```

pub mod description;
pub mod inspire;
pub mod joints;
pub mod kinematics;
pub mod meshes;
pub mod scene;
pub mod sensors;
pub mod training;
pub mod xml;

use std::path::PathBuf;

pub use description::{KinematicTree, RobotDescription, default_assets_dir};
pub use joints::{
    BODY_JOINTS, BodyJoint, Finger, HAND_JOINTS, HandJoint, MIMIC_JOINTS, NUM_ACTIVE_JOINTS,
    NUM_BODY_JOINTS, NUM_HAND_JOINTS, Side,
};
pub use kinematics::RobotKinematics;
pub use scene::{BodyActuation, Cone, ContactModel, ModelDetail, RenderMeshes, Scene, SceneConfig};
pub use sensors::CAMERAS;

/// Errors of the robot description.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum RobotError {
    /// A downloaded asset is missing.
    #[error("{reason}: {path} — install the robot assets with `{hint}`")]
    MissingAsset {
        /// The file or folder looked for.
        path: PathBuf,
        /// The OS error.
        reason: String,
        /// The command that installs it.
        hint: &'static str,
    },
    /// The model file is not well-formed XML.
    #[error("malformed XML at line {line}: {message} in {path}")]
    Xml {
        /// File.
        path: PathBuf,
        /// 1-based line.
        line: u32,
        /// Parser message.
        message: String,
    },
    /// The model file lacks something hexo needs, or has something it cannot read.
    #[error("{message} in {path}")]
    Model {
        /// File.
        path: PathBuf,
        /// What is wrong.
        message: String,
    },
    /// The model file disagrees with the joint table.
    #[error(
        "joint {joint}: {field} is {model} in the model but {table} in hexo's joint table ({path})"
    )]
    TableMismatch {
        /// File.
        path: PathBuf,
        /// Joint name.
        joint: &'static str,
        /// Which field.
        field: &'static str,
        /// Value in the table.
        table: String,
        /// Value in the file.
        model: String,
    },
    /// A mesh file is malformed.
    #[error("bad mesh at byte {offset}: {message} in {path}")]
    Mesh {
        /// File.
        path: PathBuf,
        /// Byte offset.
        offset: usize,
        /// What is wrong.
        message: String,
    },
    /// Reading or writing a file failed.
    #[error("{reason}: {path}")]
    Io {
        /// File.
        path: PathBuf,
        /// The OS error.
        reason: String,
    },
}
