//! The immutable simulation model: a compiled MuJoCo model plus, for robot scenes, the index maps
//! from hexo's joint table (SDK order) to MuJoCo's qpos / qvel / ctrl layout.

use std::path::Path;

use mujoco_rs::prelude::{MjModel, MjtObjBase};

use hexo_robot::{
    BODY_JOINTS, HAND_JOINTS, NUM_BODY_JOINTS, NUM_HAND_JOINTS, RobotDescription, SceneConfig,
};

use crate::SimError;

/// The MuJoCo version hexo is built and tested against.
pub const MUJOCO_VERSION: &str = "3.17.0";

/// Where the active hand joints sit in MuJoCo's arrays.
#[derive(Clone, Debug, PartialEq)]
pub struct HandIndices {
    /// qpos address of each active hand joint, `HAND_JOINTS` order.
    pub qpos: [usize; NUM_HAND_JOINTS],
    /// ctrl index of each hand actuator, `HAND_JOINTS` order.
    pub ctrl: [usize; NUM_HAND_JOINTS],
}

/// Where the robot's joints, bodies and sensors sit in MuJoCo's arrays.
#[derive(Clone, Debug, PartialEq)]
pub struct RobotIndices {
    /// qpos address of each body joint, SDK order.
    pub body_qpos: [usize; NUM_BODY_JOINTS],
    /// qvel (dof) address of each body joint, SDK order.
    pub body_dof: [usize; NUM_BODY_JOINTS],
    /// ctrl index of each body joint's actuator, SDK order.
    pub body_ctrl: [usize; NUM_BODY_JOINTS],
    /// The Inspire hands' joints and actuators; `None` in a model with welded hands
    /// (`hexo_robot::ModelDetail::Training`).
    pub hands: Option<HandIndices>,
    /// qpos address of the free base joint (position xyz, quaternion wxyz).
    pub base_qpos: usize,
    /// qvel address of the free base joint (linear velocity in world, angular in the pelvis frame).
    pub base_dof: usize,
    /// Body id of the pelvis.
    pub pelvis: usize,
    /// Body id of the torso.
    pub torso: usize,
    /// Keyframe id of the standing pose.
    pub stand_key: usize,
    /// Camera ids of the robot cameras, in `hexo_robot::CAMERAS` order.
    pub cameras: Vec<usize>,
}

/// The immutable simulation model. Build once, share by reference (`Send + Sync`); every
/// simulation state ([`crate::SimData`]) is allocated from it.
#[derive(Debug)]
pub struct SimModel {
    /// The compiled MuJoCo model.
    pub mj: MjModel,
    /// Robot index maps, for scenes generated from the robot description.
    pub robot: Option<RobotIndices>,
    /// Physics time step, s.
    pub timestep: f64,
}

fn check_version() -> Result<(), SimError> {
    let found = mujoco_rs::mujoco_version();
    if found != MUJOCO_VERSION {
        return Err(SimError::WrongMujocoVersion {
            found: found.to_owned(),
            expected: MUJOCO_VERSION,
        });
    }
    Ok(())
}

impl SimModel {
    /// Compiles an MJCF document (inline test scenes, task scenes).
    ///
    /// # Errors
    /// [`SimError::WrongMujocoVersion`] if the linked library is not 3.17.0; [`SimError::Load`]
    /// with MuJoCo's message for an invalid model.
    pub fn from_xml_string(xml: &str) -> Result<Self, SimError> {
        check_version()?;
        let mj = MjModel::from_xml_string(xml).map_err(|e| SimError::Load {
            file: None,
            message: e.to_string(),
        })?;
        let timestep = mj.opt().timestep;
        let robot = robot_indices(&mj).ok();
        Ok(Self {
            mj,
            robot,
            timestep,
        })
    }

    /// Compiles an MJCF file.
    ///
    /// # Errors
    /// As [`SimModel::from_xml_string`], naming the file.
    pub fn from_xml_file(path: &Path) -> Result<Self, SimError> {
        check_version()?;
        let mj = MjModel::from_xml(path).map_err(|e| SimError::Load {
            file: Some(path.to_path_buf()),
            message: e.to_string(),
        })?;
        let timestep = mj.opt().timestep;
        let robot = robot_indices(&mj).ok();
        Ok(Self {
            mj,
            robot,
            timestep,
        })
    }

    /// Generates the G1 + Inspire scene from the robot description and compiles it.
    ///
    /// # Errors
    /// [`SimError::Robot`] when the description cannot be built (e.g. the model is not
    /// downloaded: the message names `scripts/setup.sh`), [`SimError::Load`] otherwise.
    pub fn robot(desc: &RobotDescription, cfg: &SceneConfig) -> Result<Self, SimError> {
        let scene = hexo_robot::scene::generate(desc, cfg)?;
        let model = Self::from_xml_string(&scene.xml)?;
        if model.robot.is_none() {
            return Err(SimError::Load {
                file: None,
                message: "generated scene lacks robot joints".into(),
            });
        }
        Ok(model)
    }

    /// Loads the robot description from the default assets folder and builds the scene.
    ///
    /// # Errors
    /// As [`SimModel::robot`].
    pub fn robot_default(cfg: &SceneConfig) -> Result<Self, SimError> {
        let desc = RobotDescription::load(&hexo_robot::default_assets_dir())?;
        Self::robot(&desc, cfg)
    }

    /// Robot index maps.
    ///
    /// # Errors
    /// [`SimError::NotARobotScene`] when the model was not generated from the robot description.
    pub fn robot_indices(&self) -> Result<&RobotIndices, SimError> {
        self.robot.as_ref().ok_or(SimError::NotARobotScene)
    }

    /// Number of generalised coordinates.
    #[must_use]
    pub fn nq(&self) -> usize {
        self.mj.ffi().nq as usize
    }

    /// Number of degrees of freedom.
    #[must_use]
    pub fn nv(&self) -> usize {
        self.mj.ffi().nv as usize
    }

    /// Number of actuators.
    #[must_use]
    pub fn nu(&self) -> usize {
        self.mj.ffi().nu as usize
    }

    /// Id of a named object.
    ///
    /// # Errors
    /// [`SimError::UnknownName`].
    pub fn id(&self, kind: MjtObjBase, name: &str) -> Result<usize, SimError> {
        self.mj
            .name_to_id(kind, name)
            .ok_or_else(|| SimError::UnknownName {
                kind: format!("{kind:?}"),
                name: name.to_owned(),
            })
    }

    /// Name of an object by id.
    #[must_use]
    pub fn name(&self, kind: MjtObjBase, id: usize) -> Option<String> {
        self.mj.id_to_name(kind, id).map(str::to_owned)
    }
}

fn robot_indices(m: &MjModel) -> Result<RobotIndices, SimError> {
    let id = |kind: MjtObjBase, name: &str| {
        m.name_to_id(kind, name)
            .ok_or_else(|| SimError::UnknownName {
                kind: format!("{kind:?}"),
                name: name.to_owned(),
            })
    };
    let qposadr = m.jnt_qposadr();
    let dofadr = m.jnt_dofadr();
    let mut body_qpos = [0; NUM_BODY_JOINTS];
    let mut body_dof = [0; NUM_BODY_JOINTS];
    let mut body_ctrl = [0; NUM_BODY_JOINTS];
    for (i, j) in BODY_JOINTS.iter().enumerate() {
        let jid = id(MjtObjBase::mjOBJ_JOINT, j.name)?;
        body_qpos[i] = qposadr[jid] as usize;
        body_dof[i] = dofadr[jid] as usize;
        body_ctrl[i] = id(MjtObjBase::mjOBJ_ACTUATOR, j.name)?;
    }
    // A model without the first hand joint has welded hands; one with it must have them all.
    let hands = if m
        .name_to_id(MjtObjBase::mjOBJ_JOINT, HAND_JOINTS[0].name)
        .is_some()
    {
        let mut qpos = [0; NUM_HAND_JOINTS];
        let mut ctrl = [0; NUM_HAND_JOINTS];
        for (i, h) in HAND_JOINTS.iter().enumerate() {
            let jid = id(MjtObjBase::mjOBJ_JOINT, h.name)?;
            qpos[i] = qposadr[jid] as usize;
            ctrl[i] = id(MjtObjBase::mjOBJ_ACTUATOR, h.name)?;
        }
        Some(HandIndices { qpos, ctrl })
    } else {
        None
    };
    let base = id(MjtObjBase::mjOBJ_JOINT, "floating_base_joint")?;
    let cameras = hexo_robot::CAMERAS
        .iter()
        .map(|c| id(MjtObjBase::mjOBJ_CAMERA, c.name))
        .collect::<Result<Vec<_>, _>>()?;
    Ok(RobotIndices {
        body_qpos,
        body_dof,
        body_ctrl,
        hands,
        base_qpos: qposadr[base] as usize,
        base_dof: dofadr[base] as usize,
        pelvis: id(MjtObjBase::mjOBJ_BODY, "pelvis")?,
        torso: id(MjtObjBase::mjOBJ_BODY, "torso_link")?,
        stand_key: id(MjtObjBase::mjOBJ_KEY, "stand")?,
        cameras,
    })
}
