//! MJCF scene generation from the [`RobotDescription`] and the joint table.
//!
//! The scene is generated, never hand-edited: actuators, ranges, gains, armature and the standing
//! keyframe come from [`crate::joints`]; cameras and sensor sites from [`crate::sensors`]; the
//! hands from [`crate::inspire`].

use std::path::{Path, PathBuf};

use crate::description::{JointKind, RobotDescription};
use crate::joints::{BODY_JOINTS, HAND_JOINTS};
use crate::sensors::CAMERAS;
use crate::xml::{Element, fmt_vec};
use crate::{RobotError, meshes};

/// How the 29 body joints are actuated.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum BodyActuation {
    /// MuJoCo position actuators `τ = kp (u − q) − kv q̇` with the table's hold gains: holds the
    /// standing pose without a policy (implicit damping keeps it stable at 5 ms steps).
    HoldPd,
    /// Position actuators with the table's policy gains (`kp`, `kd`), as the RL controller and
    /// the real robot use them.
    PolicyPd,
    /// Torque motors (`ctrlrange` = effort limits); PD computed by the caller at the physics rate.
    Torque,
    /// Torque motors on the 12 leg joints (PD by the caller at the physics rate, as the RL
    /// controller's legs need it: exact law, randomised gains), position actuators with the
    /// policy gains on the waist and arms. HOMIE's split: the light, stiff upper-body joints
    /// (shoulder yaw kp 200 on a small inertia) ring under an explicit PD at 5 ms steps, while
    /// MuJoCo's implicit damping keeps them stable.
    LegTorque,
}

impl BodyActuation {
    /// Whether body joint `j` has a torque motor (`ctrl` in N·m) rather than a position
    /// actuator (`ctrl` = target angle).
    #[must_use]
    pub fn is_torque(self, j: &crate::joints::BodyJoint) -> bool {
        match self {
            Self::Torque => true,
            Self::LegTorque => j.group == crate::joints::JointGroup::Leg,
            Self::HoldPd | Self::PolicyPd => false,
        }
    }
}

/// Which meshes the visual geoms use.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum RenderMeshes {
    /// Decimated copies (~7 % of the triangles): fast software rendering (default).
    Decimated,
    /// The meshes as downloaded.
    Full,
    /// No visual meshes (physics only; collision primitives stay).
    None,
}

/// MuJoCo's friction cone (`<option cone>`).
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Cone {
    /// Pyramidal (MuJoCo's default; cheaper).
    Pyramidal,
    /// Elliptic (needed, with a high `impratio`, for objects held by contact alone).
    Elliptic,
}

/// The contact model: solver cone, impedance ratio and the Inspire fingers' friction.
///
/// The default is the cheap model the balance controller trains with (its hands hold nothing).
/// [`ContactModel::grasping`] is the one that lets the Inspire hands hold the PlaceToy toys by
/// contact forces alone (`shared/reference/grasping.md`, "E30F": with the default model the duck
/// was held in 0 of 486 grasp setups, with this one in 263; cost +47 % per step).
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct ContactModel {
    /// Friction cone (default: pyramidal).
    pub cone: Cone,
    /// Ratio of frictional to normal constraint impedance (default: 1, MuJoCo's).
    pub impratio: f64,
    /// Sliding, torsional and rolling friction of the hands' collision geoms (default:
    /// `1.0 0.02 0.001`).
    pub hand_friction: [f64; 3],
    /// Contact dimensionality of the hands' collision geoms (default: 4, with torsional
    /// friction).
    pub hand_condim: u8,
}

impl Default for ContactModel {
    fn default() -> Self {
        Self {
            cone: Cone::Pyramidal,
            impratio: 1.0,
            hand_friction: [1.0, 0.02, 0.001],
            hand_condim: 4,
        }
    }
}

impl ContactModel {
    /// Elliptic cones, `impratio` 30, finger friction 1.5 (grasping.md's E30F; timestep kept).
    #[must_use]
    pub fn grasping() -> Self {
        Self {
            cone: Cone::Elliptic,
            impratio: 30.0,
            hand_friction: [1.5, 0.05, 0.002],
            hand_condim: 4,
        }
    }
}

/// Scene options. Defaults: 5 ms implicitfast steps, hold gains, decimated meshes, a floor.
#[derive(Clone, Debug, PartialEq)]
pub struct SceneConfig {
    /// Physics time step, s (default: `0.005`).
    pub timestep: f64,
    /// Body actuation (default: [`BodyActuation::HoldPd`]).
    pub actuation: BodyActuation,
    /// Render meshes (default: [`RenderMeshes::Decimated`]).
    pub render_meshes: RenderMeshes,
    /// A checkered floor plane at z = 0 (default: `true`).
    pub floor: bool,
    /// Pelvis height of the standing keyframe, m (default: `0.7837`, mjlab's home pose with
    /// the same leg angles).
    pub stand_height: f64,
    /// Extra `<asset>` children (textures, materials, meshes of objects).
    pub extra_assets: Vec<Element>,
    /// Extra `<worldbody>` children (furniture, objects, walls). They come before the robot, so
    /// their joints come first in `qpos`.
    pub extra_worldbody: Vec<Element>,
    /// `qpos` of the joints in [`SceneConfig::extra_worldbody`] (document order) in the standing
    /// keyframe, e.g. `x y z qw qx qy qz` per free object (default: none).
    pub extra_key_qpos: Vec<f64>,
    /// Largest offscreen image (width, height) the scene must render (default: the largest
    /// camera resolution).
    pub offscreen: (usize, usize),
    /// Contact model (default: [`ContactModel::default`], pyramidal; tasks that grasp use
    /// [`ContactModel::grasping`]).
    pub contact: ContactModel,
    /// Full model or the simplified training model (default: [`ModelDetail::Full`]).
    pub detail: ModelDetail,
}

/// How much of the robot the scene simulates.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ModelDetail {
    /// Every joint and collision geom (evaluation, tasks, the demo, the bridge's simulated robot).
    #[default]
    Full,
    /// The locomotion-training model ([`crate::training`]): hands welded (no finger joints,
    /// actuators or mimic equalities), feet-only collisions plus a few frictionless pairs, Newton
    /// solver at 10 iterations / 20 line-search steps. About 2–3× faster per physics step.
    Training,
}

impl Default for SceneConfig {
    fn default() -> Self {
        let offscreen = CAMERAS.iter().fold((640, 480), |(w, h), c| {
            (w.max(c.resolution.0), h.max(c.resolution.1))
        });
        Self {
            timestep: 0.005,
            actuation: BodyActuation::HoldPd,
            render_meshes: RenderMeshes::Decimated,
            floor: true,
            stand_height: 0.7837,
            extra_assets: Vec::new(),
            extra_worldbody: Vec::new(),
            extra_key_qpos: Vec::new(),
            offscreen,
            contact: ContactModel::default(),
            detail: ModelDetail::Full,
        }
    }
}

/// A generated scene: the MJCF text and what it contains.
#[derive(Clone, Debug)]
pub struct Scene {
    /// Complete MJCF document.
    pub xml: String,
    /// Actuator names in `ctrl` order: 29 body joints (SDK order), then 12 hand joints.
    pub actuators: Vec<String>,
}

/// Generates the MJCF scene.
///
/// # Errors
/// [`RobotError`] when render meshes cannot be prepared.
pub fn generate(desc: &RobotDescription, cfg: &SceneConfig) -> Result<Scene, RobotError> {
    let mut root = desc.root.clone();
    let training = cfg.detail == ModelDetail::Training;
    if training {
        crate::training::simplify_body_tree(&mut root);
    }
    let mesh_dir: PathBuf = match cfg.render_meshes {
        RenderMeshes::Full => desc.mesh_dir.clone(),
        RenderMeshes::Decimated => meshes::ensure_render_meshes(
            &desc.mesh_dir,
            &desc
                .mesh_dir
                .parent()
                .unwrap_or(Path::new("."))
                .join("render"),
        )?,
        RenderMeshes::None => {
            root.remove_where(&|e| e.name == "geom" && e.get("mesh").is_some());
            desc.mesh_dir.clone()
        }
    };
    let mesh_dir = std::path::absolute(&mesh_dir).unwrap_or(mesh_dir);

    let mut assets: Vec<Element> = if cfg.render_meshes == RenderMeshes::None {
        desc.assets
            .iter()
            .filter(|e| e.name != "mesh")
            .cloned()
            .collect()
    } else {
        desc.assets.clone()
    };
    assets.push(
        Element::new("texture")
            .attr("name", "grid")
            .attr("type", "2d")
            .attr("builtin", "checker")
            .attr("rgb1", ".32 .34 .36")
            .attr("rgb2", ".24 .26 .28")
            .attr("width", "256")
            .attr("height", "256")
            .attr("mark", "edge")
            .attr("markrgb", ".5 .5 .5"),
    );
    assets.push(
        Element::new("material")
            .attr("name", "grid")
            .attr("texture", "grid")
            .attr("texrepeat", "1 1")
            .attr("texuniform", "true")
            .attr("reflectance", "0"),
    );
    assets.push(
        Element::new("texture")
            .attr("name", "sky")
            .attr("type", "skybox")
            .attr("builtin", "gradient")
            .attr("rgb1", ".55 .65 .75")
            .attr("rgb2", ".1 .12 .15")
            .attr("width", "64")
            .attr("height", "64"),
    );
    assets.extend(cfg.extra_assets.iter().cloned());

    let mut world = Element::new("worldbody").child(
        Element::new("light")
            .attr("name", "sun")
            .attr("pos", "0 0 4")
            .attr("dir", "0.2 0.3 -1")
            .attr("directional", "true")
            .attr("castshadow", "false")
            .attr("diffuse", ".7 .7 .7"),
    );
    if cfg.floor {
        world.children.push(
            Element::new("geom")
                .attr("name", "floor")
                .attr("type", "plane")
                .attr("size", "0 0 0.05")
                .attr("material", "grid")
                .attr("condim", "3")
                .attr("friction", "0.8 0.02 0.001"),
        );
    }
    world.children.extend(cfg.extra_worldbody.iter().cloned());
    world.children.push(root.clone());

    // Actuators: body joints in SDK order, then hands.
    let mut actuator = Element::new("actuator");
    let mut names = Vec::new();
    for j in &BODY_JOINTS {
        let e = if cfg.actuation.is_torque(j) {
            Element::new("motor").attr("ctrlrange", fmt_vec(&[-j.effort, j.effort]))
        } else {
            let (kp, kv) = if cfg.actuation == BodyActuation::HoldPd {
                (j.hold_kp, j.hold_kd)
            } else {
                (j.kp, j.kd)
            };
            Element::new("position")
                .attr("kp", format!("{kp}"))
                .attr("kv", format!("{kv}"))
                .attr("ctrlrange", fmt_vec(&[j.lower, j.upper]))
        };
        actuator.children.push(
            e.attr("name", j.name)
                .attr("joint", j.name)
                .attr("forcerange", fmt_vec(&[-j.effort, j.effort])),
        );
        names.push(j.name.to_owned());
    }
    for h in HAND_JOINTS.iter().filter(|_| !training) {
        actuator.children.push(
            Element::new("position")
                .attr("name", h.name)
                .attr("joint", h.name)
                .attr("kp", format!("{}", h.kp))
                .attr("dampratio", "1")
                .attr("ctrlrange", fmt_vec(&[h.lower, h.upper]))
                .attr("forcerange", fmt_vec(&[-h.effort, h.effort])),
        );
        names.push(h.name.to_owned());
    }

    let mut equality = Element::new("equality");
    if !training {
        equality.children.extend(crate::inspire::mimic_equalities());
    }

    let mut sensor = Element::new("sensor");
    sensor.children.extend(desc.sensors.iter().cloned());
    for (site, tag) in [("imu_in_torso", "torso")] {
        sensor.children.push(
            Element::new("gyro")
                .attr("name", format!("{tag}_gyro"))
                .attr("site", site),
        );
        sensor.children.push(
            Element::new("accelerometer")
                .attr("name", format!("{tag}_acc"))
                .attr("site", site),
        );
    }
    for site in ["imu_in_pelvis", "imu_in_torso"] {
        sensor.children.push(
            Element::new("framequat")
                .attr("name", format!("{site}_quat"))
                .attr("objtype", "site")
                .attr("objname", site),
        );
    }

    let tree = if training {
        RobotDescription {
            root: root.clone(),
            ..desc.clone()
        }
        .kinematic_tree()?
    } else {
        desc.kinematic_tree()?
    };
    let mut key = stand_keyframe(&tree, cfg.stand_height);
    key.qpos.splice(0..0, cfg.extra_key_qpos.iter().copied());

    let mut default = Element::new("default");
    default.children.extend(desc.defaults.iter().cloned());
    set_hand_contact(&mut default, &cfg.contact);
    let mut contact = Element::new("contact");
    contact.children.extend(desc.contact.iter().cloned());
    if training && cfg.floor {
        contact
            .children
            .extend(crate::training::contact_pairs("floor"));
    }
    let mut option = Element::new("option")
        .attr("timestep", format!("{}", cfg.timestep))
        .attr("integrator", "implicitfast")
        .attr(
            "cone",
            match cfg.contact.cone {
                Cone::Pyramidal => "pyramidal",
                Cone::Elliptic => "elliptic",
            },
        )
        .attr("impratio", format!("{}", cfg.contact.impratio));
    if training {
        option = option
            .attr("solver", "Newton")
            .attr("iterations", "10")
            .attr("ls_iterations", "20");
    }

    let doc = Element::new("mujoco")
        .attr("model", "hexo_g1_inspire")
        .child(
            Element::new("compiler")
                .attr("angle", "radian")
                .attr("meshdir", mesh_dir.to_string_lossy().into_owned())
                .attr("autolimits", "true"),
        )
        .child(option)
        .child(
            Element::new("visual")
                .child(
                    Element::new("global")
                        .attr("offwidth", format!("{}", cfg.offscreen.0))
                        .attr("offheight", format!("{}", cfg.offscreen.1)),
                )
                .child(Element::new("quality").attr("shadowsize", "0"))
                .child(
                    Element::new("headlight")
                        .attr("ambient", ".35 .35 .35")
                        .attr("diffuse", ".5 .5 .5"),
                ),
        )
        .child(default)
        .child(Element::new("asset").tap(|a| a.children = assets))
        .child(world)
        .child(contact)
        .child(equality)
        .child(actuator)
        .child(sensor)
        .child(Element::new("keyframe").child(key.with_ctrl(&names)));
    Ok(Scene {
        xml: format!(
            "<!-- generated by hexo-robot; do not edit -->\n{}",
            doc.to_xml()
        ),
        actuators: names,
    })
}

/// Sets friction and condim in the `inspire_collision` default class.
fn set_hand_contact(default: &mut Element, contact: &ContactModel) {
    fn walk(e: &mut Element, contact: &ContactModel) {
        if e.name == "default" && e.get("class") == Some("inspire_collision") {
            for g in e.children.iter_mut().filter(|c| c.name == "geom") {
                g.set("friction", fmt_vec(&contact.hand_friction));
                g.set("condim", format!("{}", contact.hand_condim));
            }
        }
        for c in &mut e.children {
            walk(c, contact);
        }
    }
    walk(default, contact);
}

trait Tap: Sized {
    fn tap(self, f: impl FnOnce(&mut Self)) -> Self;
}

impl Tap for Element {
    fn tap(mut self, f: impl FnOnce(&mut Self)) -> Self {
        f(&mut self);
        self
    }
}

struct Keyframe {
    qpos: Vec<f64>,
}

impl Keyframe {
    fn with_ctrl(&self, actuators: &[String]) -> Element {
        let ctrl: Vec<f64> = actuators
            .iter()
            .map(|a| {
                BODY_JOINTS
                    .iter()
                    .find(|j| j.name == a)
                    .map(|j| j.default_q)
                    .or_else(|| HAND_JOINTS.iter().find(|h| h.name == a).map(|h| h.lower))
                    .unwrap_or(0.0)
            })
            .collect();
        Element::new("key")
            .attr("name", "stand")
            .attr("qpos", fmt_vec(&self.qpos))
            .attr("ctrl", fmt_vec(&ctrl))
    }
}

/// The standing keyframe: pelvis at `height`, body joints at the table's `q0`, hands open.
fn stand_keyframe(tree: &crate::description::KinematicTree, height: f64) -> Keyframe {
    let mut qpos = Vec::with_capacity(tree.nq());
    for j in tree.joints() {
        match j.kind {
            JointKind::Free => qpos.extend([0.0, 0.0, height, 1.0, 0.0, 0.0, 0.0]),
            JointKind::Ball => qpos.extend([1.0, 0.0, 0.0, 0.0]),
            JointKind::Hinge | JointKind::Slide => {
                let q = BODY_JOINTS
                    .iter()
                    .find(|b| b.name == j.name)
                    .map(|b| b.default_q)
                    .or_else(|| {
                        HAND_JOINTS
                            .iter()
                            .find(|h| h.name == j.name)
                            .map(|h| h.lower)
                    })
                    .unwrap_or_else(|| j.range.map_or(0.0, |(lo, hi)| 0.0_f64.clamp(lo, hi)));
                qpos.push(q);
            }
        }
    }
    Keyframe { qpos }
}

/// Writes a generated scene to `path` atomically (temporary file, then rename).
///
/// # Errors
/// [`RobotError::Io`] naming the file.
pub fn write_scene(scene: &Scene, path: &Path) -> Result<(), RobotError> {
    if let Some(dir) = path.parent() {
        std::fs::create_dir_all(dir).map_err(|e| RobotError::Io {
            path: dir.to_path_buf(),
            reason: e.to_string(),
        })?;
    }
    let tmp = path.with_extension("xml.tmp");
    std::fs::write(&tmp, &scene.xml)
        .and_then(|()| std::fs::rename(&tmp, path))
        .map_err(|e| RobotError::Io {
            path: path.to_path_buf(),
            reason: e.to_string(),
        })
}
