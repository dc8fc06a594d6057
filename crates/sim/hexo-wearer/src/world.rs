//! The PlaceToy world: the task scene shared with the robot (`hexo-tasks`' `living_room`:
//! `hexo-sensors`' furnished room with its coffee table taken out, so there is room to walk, a
//! table, a tray at its centre), the task's toys (one is used per episode, the others wait out
//! of sight), and the wearer's body, compiled once into one MuJoCo model that the cameras render
//! and the Mid-360 ray casts (`hexo_sim::MujocoCaster`).
//!
//! Every scene piece is also a `hexo_sensors::scene::Primitive` of the same name, so LiDAR
//! returns carry the surface's reflectivity; returns from the wearer's own body (visible to
//! the sensor as the real one is) carry none.

use std::fmt::Write as _;

use hexo_exo::ExoModel;
use hexo_robot::Side;
use hexo_sensors::scene::{Primitive, Scene, Shape};
use hexo_sim::{ObjKind, SimData, SimModel};
use hexo_tasks::desc::ObjectSet;
use hexo_tasks::scene::{
    Collide, FLOOR_ASSETS, ObjectMode, geom_xml, object_body_xml, static_primitives,
};
use hexo_tasks::{Library, ObjectDesc, SceneDesc};
use nalgebra::{Isometry3, UnitQuaternion};

use crate::body::{ArmGeometry, BodyDims, body_assets, body_mjcf, names};
use crate::config::WearerConfig;
use crate::error::WearerError;
use crate::script::WearerState;

/// Where things stand (world frame: the room's, z up): the shared task scene's numbers
/// (`hexo_tasks::SceneDesc`) in the form the wearer's script uses.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct Layout {
    /// The scene's name.
    pub scene: String,
    /// Nominal pelvis position at the table, (x, y), m; the wearer faces +x.
    pub stand: [f64; 2],
    /// Table centre (x, y), m.
    pub table_center: [f64; 2],
    /// Table depth (x) and width (y), m.
    pub table_size: [f64; 2],
    /// Table top height, m.
    pub table_height: f64,
    /// Tray centre (x, y), m.
    pub tray_center: [f64; 2],
    /// Tray half extents (x, y), m.
    pub tray_half: [f64; 2],
    /// Tray rim height above the table, m.
    pub tray_rim: f64,
    /// Tray floor thickness, m.
    pub tray_floor: f64,
}

impl Layout {
    /// The layout of a task scene.
    #[must_use]
    pub fn of(scene: &SceneDesc) -> Self {
        Self {
            scene: scene.name.clone(),
            stand: scene.stand.xy,
            table_center: scene.table.center,
            table_size: scene.table.size,
            table_height: scene.table.height,
            tray_center: scene.tray.center,
            tray_half: scene.tray.half,
            tray_rim: scene.tray.rim,
            tray_floor: scene.tray.floor,
        }
    }

    /// The layout of the built-in PlaceToy scene.
    ///
    /// # Errors
    /// [`WearerError::Task`] if the built-in descriptions are broken.
    pub fn place_toy() -> Result<Self, WearerError> {
        let lib = Library::builtin()?;
        let task = lib.task(crate::script::TaskKind::PlaceToy.name())?;
        Ok(Self::of(lib.scene(&task.scene)?))
    }

    /// x of the table's front edge (the side the wearer stands at), m.
    #[must_use]
    pub fn front_edge(&self) -> f64 {
        self.table_center[0] - 0.5 * self.table_size[0]
    }
}

/// MuJoCo addresses of the wearer's joints and the toys.
#[derive(Clone, Debug, PartialEq)]
pub struct Indices {
    /// qpos of the free root joint (xyz, wxyz).
    pub root: usize,
    /// qpos of the neck ball joint (wxyz).
    pub neck: usize,
    /// Per arm (left, right): gh slides x, y, z; shoulder ball; elbow; wrist ball.
    pub arms: [ArmIndices; 2],
    /// Per leg (left, right): hip, knee.
    pub legs: [[usize; 2]; 2],
    /// Per hand: finger joints (4 fingers × 2) then thumb (2).
    pub fingers: [[usize; 10]; 2],
    /// Mocap index of each toy, in the task's object order.
    pub toys: Vec<usize>,
    /// Camera ids: head, left wrist, right wrist (`hexo_record::Camera::ALL` order).
    pub cameras: [usize; 3],
    /// Body id of the torso.
    pub torso_body: usize,
}

/// qpos addresses of one arm.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ArmIndices {
    /// Glenohumeral slides x, y, z.
    pub gh: [usize; 3],
    /// Shoulder ball (wxyz).
    pub shoulder: usize,
    /// Elbow hinge.
    pub elbow: usize,
    /// Wrist ball (wxyz).
    pub wrist: usize,
}

/// The world: the compiled MuJoCo model and everything that describes it. Built once; each
/// episode allocates its state from it.
pub struct World {
    /// The compiled scene.
    pub model: SimModel,
    /// The scene's primitives (for LiDAR reflectivities).
    pub scene: Scene,
    /// Where things stand.
    pub layout: Layout,
    /// The task scene (shared with the robot, `hexo-tasks`).
    pub scene_desc: SceneDesc,
    /// The toys (the task's training objects; one is used per episode, the others wait out of
    /// sight).
    pub toys: Vec<ObjectDesc>,
    /// Body dimensions.
    pub dims: BodyDims,
    /// The exoskeleton model the wearer wears.
    pub exo: ExoModel,
    /// Arm geometry (shared with the exoskeleton).
    pub arms: ArmGeometry,
    /// MuJoCo addresses.
    pub idx: Indices,
    /// The MJCF the model was compiled from.
    pub mjcf: String,
}

/// The scene's primitives: the task scene (room without its coffee table, the table, the tray;
/// static) and one primitive per toy (their pose here is only nominal: toys are mocap bodies).
#[must_use]
pub fn scene_primitives(desc: &SceneDesc, toys: &[ObjectDesc]) -> Scene {
    let mut scene = static_primitives(desc);
    scene.name = "place_toy".into();
    for toy in toys {
        scene.primitives.push(Primitive {
            name: toy.name.clone(),
            pose: Isometry3::translation(0.0, 0.0, -5.0),
            shape: Shape::Box {
                half: [0.025, 0.025, 0.025],
            },
            reflectivity: toy.reflectivity,
        });
    }
    scene
}

/// The whole scene's MJCF.
#[must_use]
pub fn world_mjcf(
    desc: &SceneDesc,
    toys: &[ObjectDesc],
    scene: &Scene,
    dims: &BodyDims,
    arms: &ArmGeometry,
    cfg: &WearerConfig,
) -> String {
    let (w, h) = (cfg.cameras.width.max(64), cfg.cameras.height.max(64));
    let mut s = String::new();
    let _ = writeln!(
        s,
        r#"<mujoco model="hexo_wearer_place_toy">
<compiler angle="radian"/>
<option timestep="0.01" gravity="0 0 -9.81"/>
<visual>
  <global offwidth="{w}" offheight="{h}"/>
  <quality shadowsize="0" offsamples="0"/>
  <headlight ambient="0.35 0.35 0.35" diffuse="0.35 0.35 0.35" specular="0 0 0"/>
  <map znear="0.002" zfar="60"/>
</visual>
<default>
  <geom contype="0" conaffinity="0"/>
</default>
<asset>
{floor}{assets}</asset>
<worldbody>
  <light name="ceiling_lamp" pos="1.0 0.2 2.5" dir="0 0 -1" directional="false" diffuse="0.6 0.6 0.58" specular="0 0 0" castshadow="false" attenuation="1 0 0"/>
  <light name="window" pos="-2 -2 2.4" dir="0.5 0.5 -0.7" directional="true" diffuse="0.25 0.25 0.27" specular="0 0 0" castshadow="false"/>"#,
        floor = FLOOR_ASSETS,
        assets = body_assets(),
    );
    for p in &scene.primitives {
        if toys.iter().any(|t| t.name == p.name) {
            continue;
        }
        s.push_str(&geom_xml(desc, p, Collide::Nothing));
        s.push('\n');
    }
    for toy in toys {
        s.push_str(&object_body_xml(toy, ObjectMode::Mocap));
    }
    s.push_str(&body_mjcf(dims, arms, cfg.cameras.head_tilt_deg));
    s.push_str("</worldbody>\n</mujoco>\n");
    s
}

impl World {
    /// Builds and compiles the world for `cfg`, with hexo-exo's default exoskeleton.
    ///
    /// # Errors
    /// [`WearerError::Exo`] (model), [`WearerError::Sim`] (MuJoCo rejected the scene).
    pub fn new(cfg: &WearerConfig) -> Result<Self, WearerError> {
        Self::with_exo(cfg, ExoModel::default_model()?)
    }

    /// Builds the world around a given exoskeleton model.
    ///
    /// # Errors
    /// As [`World::new`].
    pub fn with_exo(cfg: &WearerConfig, exo: ExoModel) -> Result<Self, WearerError> {
        cfg.validate()?;
        let lib = Library::builtin()?;
        let task = lib.task(crate::script::TaskKind::PlaceToy.name())?;
        let scene_desc = lib.scene(&task.scene)?.clone();
        let toys: Vec<ObjectDesc> = lib
            .object_set(task, ObjectSet::Train)?
            .into_iter()
            .cloned()
            .collect();
        let layout = Layout::of(&scene_desc);
        let dims = cfg.body.clone();
        let arms = ArmGeometry::from_exo(&exo)?;
        let scene = scene_primitives(&scene_desc, &toys);
        let mjcf = world_mjcf(&scene_desc, &toys, &scene, &dims, &arms, cfg);
        let model = SimModel::from_xml_string(&mjcf)?;
        let idx = indices(&model, &toys)?;
        Ok(Self {
            model,
            scene,
            layout,
            scene_desc,
            toys,
            dims,
            exo,
            arms,
            idx,
            mjcf,
        })
    }
}

fn indices(model: &SimModel, toys: &[ObjectDesc]) -> Result<Indices, WearerError> {
    let qadr = model.mj.jnt_qposadr();
    let joint = |name: &str| -> Result<usize, WearerError> {
        let id = model.id(ObjKind::mjOBJ_JOINT, name)?;
        Ok(usize::try_from(qadr[id]).unwrap_or(0))
    };
    let mocap = |name: &str| -> Result<usize, WearerError> {
        let id = model.id(ObjKind::mjOBJ_BODY, name)?;
        usize::try_from(model.mj.body_mocapid()[id])
            .map_err(|_| WearerError::Config(format!("body {name} is not a mocap body")))
    };
    let cam = |name: &str| model.id(ObjKind::mjOBJ_CAMERA, name);
    let arm = |side: Side| -> Result<ArmIndices, WearerError> {
        let n = |p: &str| names::side(side, p);
        Ok(ArmIndices {
            gh: [joint(&n("gh_x"))?, joint(&n("gh_y"))?, joint(&n("gh_z"))?],
            shoulder: joint(&n("shoulder"))?,
            elbow: joint(&n("elbow"))?,
            wrist: joint(&n("wrist"))?,
        })
    };
    let fingers = |side: Side| -> Result<[usize; 10], WearerError> {
        let n = |p: &str| names::side(side, p);
        let mut out = [0; 10];
        for i in 0..4 {
            out[2 * i] = joint(&n(&format!("finger{i}_1")))?;
            out[2 * i + 1] = joint(&n(&format!("finger{i}_2")))?;
        }
        out[8] = joint(&n("thumb_1"))?;
        out[9] = joint(&n("thumb_2"))?;
        Ok(out)
    };
    Ok(Indices {
        root: joint(names::ROOT)?,
        neck: joint(names::NECK)?,
        arms: [arm(Side::Left)?, arm(Side::Right)?],
        legs: [
            [
                joint(&names::side(Side::Left, "hip"))?,
                joint(&names::side(Side::Left, "knee"))?,
            ],
            [
                joint(&names::side(Side::Right, "hip"))?,
                joint(&names::side(Side::Right, "knee"))?,
            ],
        ],
        fingers: [fingers(Side::Left)?, fingers(Side::Right)?],
        toys: toys
            .iter()
            .map(|t| mocap(&t.name))
            .collect::<Result<Vec<_>, _>>()?,
        cameras: [
            cam(names::HEAD_CAMERA)?,
            cam(&names::side(Side::Left, "wrist_camera"))?,
            cam(&names::side(Side::Right, "wrist_camera"))?,
        ],
        torso_body: model.id(ObjKind::mjOBJ_BODY, names::TORSO)?,
    })
}

/// Where toy `i` waits when it is not the episode's (out of sight, under the floor).
#[must_use]
pub fn parked(i: usize) -> Isometry3<f64> {
    #[allow(clippy::cast_precision_loss)]
    Isometry3::translation(0.3 * i as f64, 0.0, -5.0)
}

fn put_quat(q: &mut [f64], at: usize, r: &UnitQuaternion<f64>) {
    q[at] = r.w;
    q[at + 1] = r.i;
    q[at + 2] = r.j;
    q[at + 3] = r.k;
}

/// Writes `state` into `data` (qpos and mocap poses) and runs the kinematics and camera /
/// light placement (what ray casting and rendering need; no collision detection).
pub fn pose_data(world: &World, data: &mut SimData<'_>, state: &WearerState) {
    let idx = &world.idx;
    {
        let q = data.mj.qpos_mut();
        let t = state.world_from_torso.translation.vector;
        q[idx.root] = t.x;
        q[idx.root + 1] = t.y;
        q[idx.root + 2] = t.z;
        put_quat(q, idx.root + 3, &state.world_from_torso.rotation);
        put_quat(q, idx.neck, &state.torso_from_head);
        for k in 0..2 {
            let a = &state.arms[k];
            let ai = &idx.arms[k];
            for j in 0..3 {
                q[ai.gh[j]] = a.gh_offset[j];
            }
            put_quat(q, ai.shoulder, &a.torso_from_upper_arm);
            q[ai.elbow] = a.elbow_flexion;
            put_quat(q, ai.wrist, &a.forearm_from_hand);
            let h = &a.hand;
            let f = &idx.fingers[k];
            for (i, flex) in h.flexion[1..].iter().enumerate() {
                q[f[2 * i]] = 1.25 * flex;
                q[f[2 * i + 1]] = 1.35 * flex;
            }
            q[f[8]] = 0.9 * h.thumb_opposition;
            q[f[9]] = 0.7 * h.flexion[0];
            q[idx.legs[k][0]] = state.legs[k][0];
            q[idx.legs[k][1]] = state.legs[k][1];
        }
    }
    for (i, &m) in idx.toys.iter().enumerate() {
        let toy = if i == state.toy_index {
            state.toy
        } else {
            parked(i)
        };
        let t = toy.translation.vector;
        let r = toy.rotation;
        data.mj.mocap_pos_mut()[m] = [t.x, t.y, t.z];
        data.mj.mocap_quat_mut()[m] = [r.w, r.i, r.j, r.k];
    }
    data.mj.kinematics();
    data.mj.camlight();
}
