//! The G1 + Inspire robot in a task scene: the model (built once per task and object set), a
//! trial's state, the lower body (a [`LowerBody`]: today [`KinematicLowerBody`], later the RL
//! controller), the upper body and hands on the robot's PD at the physics rate, and the task's
//! privileged state (object poses, hand contacts) for experts and success detection.
//!
//! Physics: MuJoCo at 5 ms steps with the grasping contact model
//! (`hexo_robot::ContactModel::grasping`: elliptic cones, `impratio` 30, finger friction 1.5).
//! Objects are free bodies held only by contact forces: nothing welds or attaches them.
//!
//! Per physics step:
//! ```text
//!  lower body writes pelvis + legs ─► step1 (kinematics, contacts) ─► upper-body targets into
//!  the position servos, gravity feed-forward into qfrc_applied ─► step2 (integration)
//! ```

use hexo_robot::joints::{WAIST_INDICES, arm_indices, leg_indices};
use hexo_robot::{
    BODY_JOINTS, BodyActuation, ContactModel, NUM_BODY_JOINTS, NUM_HAND_JOINTS, RenderMeshes,
    RobotDescription, RobotKinematics, SceneConfig, Side,
};
use hexo_sim::{ObjKind, SimData, SimModel, StepStatus};
use nalgebra::{Isometry3, Point3, Translation3, UnitQuaternion, Vector3};

use crate::TaskError;
use crate::desc::{Library, ObjectDesc, ObjectSet, SceneDesc, TaskDesc};
use crate::sample::TaskSample;
use crate::scene::{
    Collide, FLOOR_ASSETS, ObjectMode, geom_xml, object_body_xml, static_primitives,
};
use crate::success::{PlaceDetector, PlaceObservation, TrayBox, Verdict, fallen};

/// The base command of the lower body, `[vx, vy, ωz, h]` (heading frame, m/s, rad/s, m).
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub struct BaseCommand {
    /// Forward velocity, m/s.
    pub vx: f64,
    /// Leftward velocity, m/s.
    pub vy: f64,
    /// Yaw rate, rad/s.
    pub yaw_rate: f64,
    /// Pelvis height, m.
    pub height: f64,
}

impl BaseCommand {
    /// Standing still at `height`.
    #[must_use]
    pub fn stand(height: f64) -> Self {
        Self {
            vx: 0.0,
            vy: 0.0,
            yaw_rate: 0.0,
            height,
        }
    }
}

/// The robot's lower body: whatever moves the pelvis and the legs on a base command.
///
/// Implementations: [`KinematicLowerBody`] (the pelvis follows the command exactly, the legs
/// hold a pose); the RL controller (`hexo-control`'s runtime at 50 Hz) plugs in here once it
/// follows commands.
pub trait LowerBody: Send {
    /// Name reported with every result (`kinematic`, `controller`).
    fn name(&self) -> &'static str;
    /// Places the lower body at the start of a trial.
    ///
    /// # Errors
    /// [`TaskError::Sim`] for a scene without the robot.
    fn reset(
        &mut self,
        data: &mut SimData<'_>,
        world_from_pelvis: &Isometry3<f64>,
    ) -> Result<(), TaskError>;
    /// Before each physics step: drives the pelvis and legs for `cmd` over `dt`.
    ///
    /// # Errors
    /// [`TaskError::Sim`].
    fn before_step(
        &mut self,
        data: &mut SimData<'_>,
        cmd: &BaseCommand,
        dt: f64,
    ) -> Result<(), TaskError>;
}

/// Which lower body a trial runs with.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum LowerBodyKind {
    /// [`KinematicLowerBody`].
    Kinematic,
    /// The RL balance controller (not wired yet: it is being retrained).
    Controller,
}

impl LowerBodyKind {
    /// Parses `kinematic` / `controller`.
    ///
    /// # Errors
    /// [`TaskError::UnknownName`] listing the valid names.
    pub fn parse(s: &str) -> Result<Self, TaskError> {
        match s {
            "kinematic" => Ok(Self::Kinematic),
            "controller" => Ok(Self::Controller),
            _ => Err(TaskError::UnknownName {
                kind: "lower body",
                name: s.to_owned(),
                valid: vec!["kinematic".into(), "controller".into()],
            }),
        }
    }

    /// Builds it.
    ///
    /// # Errors
    /// [`TaskError::Unsupported`] for the controller (not wired yet).
    pub fn build(self) -> Result<Box<dyn LowerBody>, TaskError> {
        match self {
            Self::Kinematic => Ok(Box::new(KinematicLowerBody::standing())),
            Self::Controller => Err(TaskError::Unsupported(
                "the RL lower-body controller is not wired into the tasks yet (it is being retrained); use --lower-body kinematic".into(),
            )),
        }
    }
}

/// The pelvis follows the commanded planar velocity, yaw rate and height exactly; the legs hold
/// a pose. Nothing balances, so nothing falls: results name this lower body.
#[derive(Clone, Debug, PartialEq)]
pub struct KinematicLowerBody {
    /// Planar pose (x, y, yaw) of the pelvis.
    pub xy_yaw: [f64; 3],
    /// Pelvis height, m.
    pub height: f64,
    /// Leg joints (SDK order 0–11).
    pub legs: [f64; 12],
}

impl KinematicLowerBody {
    /// The standing pose of the joint table.
    #[must_use]
    pub fn standing() -> Self {
        let mut legs = [0.0; 12];
        for (i, l) in legs.iter_mut().enumerate() {
            *l = BODY_JOINTS[i].default_q;
        }
        Self {
            xy_yaw: [0.0; 3],
            height: STAND_HEIGHT,
            legs,
        }
    }

    fn write(&self, data: &mut SimData<'_>, v: [f64; 3], yaw_rate: f64) -> Result<(), TaskError> {
        let idx = data.model().robot_indices()?.clone();
        let q = UnitQuaternion::from_axis_angle(&Vector3::z_axis(), self.xy_yaw[2]);
        let qpos = data.mj.qpos_mut();
        let b = idx.base_qpos;
        qpos[b..b + 7].copy_from_slice(&[
            self.xy_yaw[0],
            self.xy_yaw[1],
            self.height,
            q.w,
            q.i,
            q.j,
            q.k,
        ]);
        for side in Side::BOTH {
            for j in leg_indices(side) {
                qpos[idx.body_qpos[j]] = self.legs[j];
            }
        }
        let qvel = data.mj.qvel_mut();
        let d = idx.base_dof;
        qvel[d..d + 6].copy_from_slice(&[v[0], v[1], v[2], 0.0, 0.0, yaw_rate]);
        for side in Side::BOTH {
            for j in leg_indices(side) {
                qvel[idx.body_dof[j]] = 0.0;
            }
        }
        Ok(())
    }
}

impl LowerBody for KinematicLowerBody {
    fn name(&self) -> &'static str {
        "kinematic"
    }

    fn reset(
        &mut self,
        data: &mut SimData<'_>,
        world_from_pelvis: &Isometry3<f64>,
    ) -> Result<(), TaskError> {
        let t = world_from_pelvis.translation.vector;
        let (_, _, yaw) = world_from_pelvis.rotation.euler_angles();
        self.xy_yaw = [t.x, t.y, yaw];
        self.height = t.z;
        self.write(data, [0.0; 3], 0.0)
    }

    fn before_step(
        &mut self,
        data: &mut SimData<'_>,
        cmd: &BaseCommand,
        dt: f64,
    ) -> Result<(), TaskError> {
        let yaw = self.xy_yaw[2];
        let (s, c) = yaw.sin_cos();
        let vx = c * cmd.vx - s * cmd.vy;
        let vy = s * cmd.vx + c * cmd.vy;
        let vz = (cmd.height - self.height) / dt.max(1e-9);
        // Written at the current pose with the commanded velocity: the integration of this step
        // carries the pelvis to the next pose, which the state already holds for the next write.
        self.write(data, [vx, vy, vz], cmd.yaw_rate)?;
        self.xy_yaw[0] += vx * dt;
        self.xy_yaw[1] += vy * dt;
        self.xy_yaw[2] += cmd.yaw_rate * dt;
        self.height = cmd.height;
        Ok(())
    }
}

/// Pelvis height of the standing pose, m (hexo-robot's keyframe).
pub const STAND_HEIGHT: f64 = 0.7837;

/// The upper body's resting pose while the other arm works: arms hanging beside the body
/// (the G1's elbow is at 90° at 0; 1.3 lets the forearm hang), clear of the table (SDK order of one arm, left; the right mirrors the
/// rolls and yaws).
pub const REST_ARM_LEFT: [f64; 7] = [0.2, 0.3, 0.0, 1.3, 0.0, 0.0, 0.0];

/// One arm's rest pose.
#[must_use]
pub fn rest_arm(side: Side) -> [f64; 7] {
    let mut q = REST_ARM_LEFT;
    if side == Side::Right {
        q[1] = -q[1];
        q[2] = -q[2];
        q[4] = -q[4];
        q[6] = -q[6];
    }
    q
}

/// Addresses of the task's objects and the hands in the model.
#[derive(Clone, Debug, PartialEq)]
pub struct TaskIds {
    /// Per object (the set's order): qpos address of its free joint.
    pub object_qpos: Vec<usize>,
    /// Per object: dof address of its free joint.
    pub object_dof: Vec<usize>,
    /// Per object: its geom ids.
    pub object_geoms: Vec<Vec<usize>>,
    /// Per hand (left, right): the geom ids of the hand (palm and fingers).
    pub hand_geoms: [Vec<usize>; 2],
    /// Per hand: body id of `{L,R}_hand_base_link`.
    pub hand_base: [usize; 2],
}

/// The compiled task scene with the robot. Built once; trials allocate from it.
pub struct RobotTaskModel {
    /// The task.
    pub task: TaskDesc,
    /// Its scene.
    pub scene: SceneDesc,
    /// The object set in the model (one is used per trial, the others wait on the floor).
    pub objects: Vec<ObjectDesc>,
    /// Which set.
    pub set: ObjectSet,
    /// The compiled model.
    pub sim: SimModel,
    /// The robot's kinematics (IK for experts).
    pub kin: RobotKinematics,
    /// Addresses.
    pub ids: TaskIds,
    /// The tray's inside.
    pub tray: TrayBox,
}

/// Where the unused objects wait (on the floor, in a corner of the room).
fn parked(i: usize, obj: &ObjectDesc) -> [f64; 3] {
    #[allow(clippy::cast_precision_loss)]
    [-3.0, -2.0 + 0.3 * i as f64, obj.half_height + 0.001]
}

impl RobotTaskModel {
    /// Builds the scene of `task` with the objects of `set`, the G1 + Inspire from the default
    /// assets folder.
    ///
    /// # Errors
    /// [`TaskError::UnknownName`], [`TaskError::EmptySet`], [`TaskError::Sim`] (robot assets
    /// missing, MuJoCo rejected the scene).
    pub fn new(lib: &Library, task: &str, set: ObjectSet) -> Result<Self, TaskError> {
        let desc = RobotDescription::load(&hexo_robot::default_assets_dir())
            .map_err(hexo_sim::SimError::from)?;
        Self::with_robot(lib, task, set, &desc, RenderMeshes::None)
    }

    /// As [`RobotTaskModel::new`] with a loaded robot description and render meshes.
    ///
    /// # Errors
    /// As [`RobotTaskModel::new`].
    pub fn with_robot(
        lib: &Library,
        task: &str,
        set: ObjectSet,
        desc: &RobotDescription,
        render_meshes: RenderMeshes,
    ) -> Result<Self, TaskError> {
        let t = lib.task(task)?.clone();
        let scene = lib.scene(&t.scene)?.clone();
        let objects: Vec<ObjectDesc> = lib.object_set(&t, set)?.into_iter().cloned().collect();
        let prims = static_primitives(&scene);
        let mut world = String::from("<worldbody>\n");
        for p in &prims.primitives {
            world.push_str(&geom_xml(&scene, p, Collide::TaskSurfaces));
            world.push('\n');
        }
        let mut key = Vec::new();
        for (i, o) in objects.iter().enumerate() {
            let pos = parked(i, o);
            world.push_str(&object_body_xml(o, ObjectMode::Free { pos, yaw: 0.0 }));
            key.extend([pos[0], pos[1], pos[2], 1.0, 0.0, 0.0, 0.0]);
        }
        world.push_str("</worldbody>\n");
        let parse = |text: &str| {
            hexo_robot::xml::Element::parse(text)
                .map_err(|e| TaskError::Invalid(format!("generated scene XML: {e}")))
        };
        let world = parse(&world)?;
        let assets = parse(&format!("<asset>{FLOOR_ASSETS}</asset>"))?;
        let cfg = SceneConfig {
            actuation: BodyActuation::PolicyPd,
            render_meshes,
            floor: false,
            extra_assets: assets.children,
            extra_worldbody: world.children,
            extra_key_qpos: key,
            contact: ContactModel::grasping(),
            ..SceneConfig::default()
        };
        let sim = SimModel::robot(desc, &cfg)?;
        let kin = RobotKinematics::new(desc).map_err(hexo_sim::SimError::from)?;
        let ids = task_ids(&sim, &objects)?;
        let tray = TrayBox::of(&scene, &t.success);
        Ok(Self {
            task: t,
            scene,
            objects,
            set,
            sim,
            kin,
            ids,
            tray,
        })
    }
}

fn task_ids(sim: &SimModel, objects: &[ObjectDesc]) -> Result<TaskIds, TaskError> {
    let m = &sim.mj;
    let mut object_qpos = Vec::new();
    let mut object_dof = Vec::new();
    let mut object_geoms = Vec::new();
    for o in objects {
        let j = sim.id(ObjKind::mjOBJ_JOINT, &format!("{}_free", o.name))?;
        object_qpos.push(usize::try_from(m.jnt_qposadr()[j]).unwrap_or(0));
        object_dof.push(usize::try_from(m.jnt_dofadr()[j]).unwrap_or(0));
        object_geoms.push(
            o.geoms
                .iter()
                .map(|g| sim.id(ObjKind::mjOBJ_GEOM, &g.name))
                .collect::<Result<Vec<_>, _>>()?,
        );
    }
    let parent = m.body_parentid();
    let geom_body = m.geom_bodyid();
    let ngeom = usize::try_from(m.ffi().ngeom).unwrap_or(0);
    let mut hand_geoms: [Vec<usize>; 2] = [Vec::new(), Vec::new()];
    let mut hand_base = [0; 2];
    for (k, p) in ["L_", "R_"].into_iter().enumerate() {
        let base = sim.id(ObjKind::mjOBJ_BODY, &format!("{p}hand_base_link"))?;
        hand_base[k] = base;
        for (g, &gb) in geom_body.iter().enumerate().take(ngeom) {
            let mut b = usize::try_from(gb).unwrap_or(0);
            while b != 0 && b != base {
                b = usize::try_from(parent[b]).unwrap_or(0);
            }
            if b == base {
                hand_geoms[k].push(g);
            }
        }
    }
    Ok(TaskIds {
        object_qpos,
        object_dof,
        object_geoms,
        hand_geoms,
        hand_base,
    })
}

/// Joint targets for the upper body and hands (what a policy or expert outputs each tick).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct UpperCommand {
    /// Targets of the 29 body joints, SDK order (the legs' entries are ignored: the lower body
    /// drives them).
    pub body: [f64; NUM_BODY_JOINTS],
    /// Hand joint targets, rad, `HAND_JOINTS` order.
    pub hands: [f64; NUM_HAND_JOINTS],
}

impl UpperCommand {
    /// The rest pose: waist straight, arms at [`rest_arm`], hands open.
    #[must_use]
    pub fn rest() -> Self {
        let mut body = hexo_robot::joints::default_pose();
        for side in Side::BOTH {
            for (i, q) in arm_indices(side).into_iter().zip(rest_arm(side)) {
                body[i] = q;
            }
        }
        for i in WAIST_INDICES {
            body[i] = 0.0;
        }
        Self {
            body,
            hands: hexo_robot::HAND_JOINTS.map(|h| h.lower),
        }
    }
}

/// The privileged state of a trial at one instant.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Privileged {
    /// Time since the trial's start, s.
    pub t: f64,
    /// `world_from_object` of the trial's object.
    pub world_from_object: Isometry3<f64>,
    /// Its linear velocity, m/s.
    pub object_velocity: Vector3<f64>,
    /// Whether each hand (left, right) touches it.
    pub touching: [bool; 2],
    /// `world_from_pelvis`.
    pub world_from_pelvis: Isometry3<f64>,
    /// `world_from_hand_base` of each hand.
    pub world_from_hand: [Isometry3<f64>; 2],
    /// Whether the robot has fallen.
    pub fallen: bool,
}

/// One trial: state, lower body, detector.
pub struct RobotTrial<'m> {
    /// The model.
    pub model: &'m RobotTaskModel,
    /// The simulation state.
    pub data: SimData<'m>,
    /// The lower body.
    pub lower: Box<dyn LowerBody>,
    /// The draw.
    pub sample: TaskSample,
    /// Which object of the set is used.
    pub object: usize,
    /// The success detector.
    pub detector: PlaceDetector,
    /// Gravity feed-forward on the waist, arms and hands (default: on; the G1's low-level
    /// command carries a feed-forward torque beside the PD targets).
    pub gravity_feedforward: bool,
    upper_dofs: Vec<usize>,
    /// Bad simulation states met (each reset the trial: it then counts as failed).
    pub bad_states: u32,
}

impl<'m> RobotTrial<'m> {
    /// Starts a trial of `sample` (drawn from this model's task and set) with `lower`.
    ///
    /// # Errors
    /// [`TaskError::Sim`], [`TaskError::Invalid`] for a sample of another object set.
    pub fn new(
        model: &'m RobotTaskModel,
        sample: TaskSample,
        mut lower: Box<dyn LowerBody>,
    ) -> Result<Self, TaskError> {
        let object = model
            .objects
            .iter()
            .position(|o| o.name == sample.object)
            .ok_or_else(|| {
                TaskError::Invalid(format!("object {} is not in this model", sample.object))
            })?;
        let mut data = SimData::new(&model.sim);
        let idx = model.sim.robot_indices()?.clone();
        // Object on the table.
        {
            let o = &model.objects[object];
            let a = model.ids.object_qpos[object];
            let q = UnitQuaternion::from_axis_angle(&Vector3::z_axis(), sample.object_yaw);
            let z = model.scene.table.height + o.half_height + 0.0005;
            data.mj.qpos_mut()[a..a + 7].copy_from_slice(&[
                sample.object_xy[0],
                sample.object_xy[1],
                z,
                q.w,
                q.i,
                q.j,
                q.k,
            ]);
        }
        // Arms at rest from the start (no swing from the keyframe's pose).
        let rest = UpperCommand::rest();
        {
            let qpos = data.mj.qpos_mut();
            for j in 12..NUM_BODY_JOINTS {
                qpos[idx.body_qpos[j]] = rest.body[j];
            }
        }
        let back = model.scene.stand.robot_back;
        let (px, py) = match sample.walk {
            Some(w) => (w.start[0], w.start[1]),
            None => (
                sample.stand[0] - back * sample.stand_yaw.cos(),
                sample.stand[1] - back * sample.stand_yaw.sin(),
            ),
        };
        let pelvis = Isometry3::from_parts(
            Translation3::new(px, py, STAND_HEIGHT),
            UnitQuaternion::from_axis_angle(&Vector3::z_axis(), sample.stand_yaw),
        );
        lower.reset(&mut data, &pelvis)?;
        data.set_body_ctrl(&rest.body)?;
        data.set_hand_ctrl(&rest.hands)?;
        data.forward();
        let mut upper_dofs: Vec<usize> = (12..NUM_BODY_JOINTS).map(|j| idx.body_dof[j]).collect();
        for h in &hexo_robot::HAND_JOINTS {
            if let Ok(j) = model.sim.id(ObjKind::mjOBJ_JOINT, h.name) {
                upper_dofs.push(usize::try_from(model.sim.mj.jnt_dofadr()[j]).unwrap_or(0));
            }
        }
        for m in &hexo_robot::MIMIC_JOINTS {
            if let Ok(j) = model.sim.id(ObjKind::mjOBJ_JOINT, m.name) {
                upper_dofs.push(usize::try_from(model.sim.mj.jnt_dofadr()[j]).unwrap_or(0));
            }
        }
        let detector = PlaceDetector::new(model.tray, &model.task.success);
        Ok(Self {
            model,
            data,
            lower,
            sample,
            object,
            detector,
            gravity_feedforward: true,
            upper_dofs,
            bad_states: 0,
        })
    }

    /// Time since the start, s.
    #[must_use]
    pub fn time(&self) -> f64 {
        self.data.time()
    }

    /// One physics step with these commands; updates the detector.
    ///
    /// # Errors
    /// [`TaskError::Sim`] (non-finite commands).
    pub fn step(&mut self, base: &BaseCommand, upper: &UpperCommand) -> Result<Verdict, TaskError> {
        let dt = self.model.sim.timestep;
        self.lower.before_step(&mut self.data, base, dt)?;
        self.data.step1();
        let mut body = upper.body;
        let q = self.data.body_q()?;
        for side in Side::BOTH {
            for j in leg_indices(side) {
                body[j] = q[j];
            }
        }
        self.data.set_body_ctrl(&body)?;
        self.data.set_hand_ctrl(&upper.hands)?;
        if self.gravity_feedforward {
            let bias: Vec<f64> = self
                .upper_dofs
                .iter()
                .map(|&d| self.data.mj.qfrc_bias()[d])
                .collect();
            let applied = self.data.mj.qfrc_applied_mut();
            for (&d, b) in self.upper_dofs.iter().zip(bias) {
                applied[d] = b;
            }
        }
        if let StepStatus::Reset(e) = self.data.step2() {
            self.bad_states += 1;
            tracing::warn!("trial {}: {e}", self.sample.index);
        }
        let p = self.privileged();
        let v = self.detector.update(&PlaceObservation {
            t: p.t,
            object: Point3::from(p.world_from_object.translation.vector),
            velocity: p.object_velocity,
            touching_hand: p.touching[0] || p.touching[1],
            fallen: p.fallen || self.bad_states > 0,
        });
        Ok(v)
    }

    /// The privileged state now.
    #[must_use]
    pub fn privileged(&self) -> Privileged {
        let m = self.model;
        let a = m.ids.object_qpos[self.object];
        let d = m.ids.object_dof[self.object];
        let qpos = self.data.mj.qpos();
        let qvel = self.data.mj.qvel();
        let world_from_object = Isometry3::from_parts(
            Translation3::new(qpos[a], qpos[a + 1], qpos[a + 2]),
            hexo_core::quat_from_wxyz([qpos[a + 3], qpos[a + 4], qpos[a + 5], qpos[a + 6]]),
        );
        let object_velocity = Vector3::new(qvel[d], qvel[d + 1], qvel[d + 2]);
        let mut touching = [false; 2];
        let og = &m.ids.object_geoms[self.object];
        for c in self.data.mj.contact() {
            let (g1, g2) = (
                usize::try_from(c.geom1).unwrap_or(usize::MAX),
                usize::try_from(c.geom2).unwrap_or(usize::MAX),
            );
            let other = if og.contains(&g1) {
                g2
            } else if og.contains(&g2) {
                g1
            } else {
                continue;
            };
            for (t, hand) in touching.iter_mut().zip(&m.ids.hand_geoms) {
                if hand.contains(&other) {
                    *t = true;
                }
            }
        }
        let world_from_pelvis = self
            .data
            .base_pose()
            .unwrap_or_else(|_| Isometry3::identity());
        let torso = m.sim.robot.as_ref().map_or(0, |r| r.torso);
        let up = self.data.body_pose(torso).rotation * Vector3::z();
        let fell = fallen(world_from_pelvis.translation.z, &up, 0.45, 1.0);
        Privileged {
            t: self.data.time(),
            world_from_object,
            object_velocity,
            touching,
            world_from_pelvis,
            world_from_hand: [
                self.data.body_pose(m.ids.hand_base[0]),
                self.data.body_pose(m.ids.hand_base[1]),
            ],
            fallen: fell,
        }
    }
}
