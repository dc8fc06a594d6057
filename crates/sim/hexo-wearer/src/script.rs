//! The scripted tasks of the paper's experiments, as the wearer performs them: **PlaceToy**
//! (pick up a toy lying left or right of the wearer, place it in the tray at the table's
//! centre) and **Walk & PlaceToy** (walk to the table first, stop, then the same).
//!
//! An episode is drawn from a seed ([`EpisodeParams::draw`]: toy, side, position and yaw,
//! operator speed, where the wearer stands; for walking, the start and walking speed) and turned
//! into a [`Script`]: a pure function of time ([`Script::state`]) giving the wearer's whole pose
//! — torso (a `hexo_sensors::motion::Carrier`, exact derivatives for the IMU), both arms (wrist
//! key poses with minimum-jerk interpolation and the human arm IK of [`crate::armik`]), hands,
//! head (looking at the toy, then the tray), legs, and the toys (grasped at the hand's closure,
//! released into the tray, falling to its bottom).
//!
//! Timeline of every recording:
//! ```text
//!  0 ─ home pose (calibration capture, odometry still start) ─ begin ─ rest ─ [walk] ─ reach ─
//!  descend ─ close ─ lift ─ carry to the tray ─ lower ─ open ─ retract ─ rest ─ end ─ tail
//! ```

use std::f64::consts::PI;

use hexo_exo::human::{ArmPose, HandPose, HumanFrame};
use hexo_robot::Side;
use hexo_sensors::jet::{Jet, window, window_integral};
use hexo_sensors::motion::{Carrier, GaitParams, Schedule, WalkPath};
use nalgebra::{Isometry3, Point3, Translation3, UnitQuaternion, Vector3};
use rand::Rng;

use crate::armik::{exo_torso_from_hand, forearm_from_hand, max_reach, solve_arm};
use crate::body::{ArmGeometry, BodyDims};
use crate::config::WearerConfig;
use crate::error::WearerError;
use crate::world::Layout;

/// The tasks.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum TaskKind {
    /// Table-top pick and place (the paper's Task 1).
    PlaceToy,
    /// Walk to the table, stop, pick and place (Task 2).
    WalkPlaceToy,
}

impl TaskKind {
    /// CLI names.
    pub const ALL: [(&'static str, TaskKind); 2] = [
        ("place_toy", TaskKind::PlaceToy),
        ("walk_place_toy", TaskKind::WalkPlaceToy),
    ];

    /// Parses a CLI name.
    #[must_use]
    pub fn parse(s: &str) -> Option<Self> {
        Self::ALL.iter().find(|(n, _)| *n == s).map(|(_, k)| *k)
    }

    /// CLI name.
    #[must_use]
    pub fn name(self) -> &'static str {
        match self {
            TaskKind::PlaceToy => "place_toy",
            TaskKind::WalkPlaceToy => "walk_place_toy",
        }
    }

    /// The shared task description (`hexo-tasks`' `assets/tasks/NAME.toml`).
    ///
    /// # Errors
    /// [`WearerError::Task`] if the built-in descriptions are broken.
    pub fn desc(self) -> Result<&'static hexo_tasks::TaskDesc, WearerError> {
        Ok(hexo_tasks::Library::builtin()?.task(self.name())?)
    }

    /// The language annotation of the episode: the task description's instruction (empty only
    /// if the built-in descriptions are broken, which the tests rule out).
    #[must_use]
    pub fn text(self) -> &'static str {
        self.desc().map_or("", |d| d.instruction.as_str())
    }
}

/// Which hand does the task.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ArmSide {
    /// Left.
    Left,
    /// Right.
    Right,
}

impl ArmSide {
    /// As `hexo_robot::Side`.
    #[must_use]
    pub fn side(self) -> Side {
        match self {
            ArmSide::Left => Side::Left,
            ArmSide::Right => Side::Right,
        }
    }
}

/// Walk & PlaceToy's walk.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct WalkParams {
    /// Start (x, y) of the pelvis, m.
    pub start: [f64; 2],
    /// Distance walked, m.
    pub distance: f64,
    /// Walking speed, m/s.
    pub speed: f64,
}

/// One episode's randomised parameters.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct EpisodeParams {
    /// Episode number in the batch.
    pub index: u32,
    /// The seed it was drawn from (batch seed mixed with the index).
    pub seed: u64,
    /// Task.
    pub task: TaskKind,
    /// Side of the toy (and the hand that takes it).
    pub side: ArmSide,
    /// Which toy (its object name in the task description).
    pub toy: String,
    /// Its index in the task's object set (and the world's toys).
    pub toy_index: usize,
    /// Height of its centre above the surface it stands on, m.
    pub toy_half_height: f64,
    /// Toy position on the table (x, y), m.
    pub toy_xy: [f64; 2],
    /// Toy yaw, rad.
    pub toy_yaw: f64,
    /// Operator speed factor (phases last nominal / speed).
    pub speed: f64,
    /// Pelvis (x, y) at the table, m.
    pub stand: [f64; 2],
    /// Heading at the table, rad.
    pub stand_yaw: f64,
    /// The walk, for Walk & PlaceToy.
    pub walk: Option<WalkParams>,
    /// Seed of the virtual exoskeleton (encoder zeros, IMU yaws and noise).
    pub exo_seed: u64,
    /// Seed of the Mid-360 and IMU noise.
    pub sensor_seed: u64,
}

pub use hexo_tasks::sample::episode_seed;

impl EpisodeParams {
    /// Draws episode `index` of a batch with seed `seed`: the shared task draw
    /// (`hexo_tasks::TaskSample`, the same as the robot's for this seed and index), then the
    /// wearer's own seeds from the same stream.
    ///
    /// # Errors
    /// [`WearerError::Task`] if the built-in task descriptions are broken.
    pub fn draw(
        _cfg: &WearerConfig,
        _layout: &Layout,
        task: TaskKind,
        seed: u64,
        index: u32,
    ) -> Result<Self, WearerError> {
        let lib = hexo_tasks::Library::builtin()?;
        let desc = lib.task(task.name())?;
        let scene = lib.scene(&desc.scene)?;
        let objects = lib.object_set(desc, hexo_tasks::desc::ObjectSet::Train)?;
        let (s, mut rng) = hexo_tasks::TaskSample::draw(desc, scene, &objects, seed, index);
        let side = match s.side {
            Side::Left => ArmSide::Left,
            Side::Right => ArmSide::Right,
        };
        let toy = objects[s.object_index.min(objects.len() - 1)];
        Ok(Self {
            index,
            seed: s.seed,
            task,
            side,
            toy: toy.name.clone(),
            toy_index: s.object_index,
            toy_half_height: toy.half_height,
            toy_xy: s.object_xy,
            toy_yaw: s.object_yaw,
            speed: s.speed,
            stand: s.stand,
            stand_yaw: s.stand_yaw,
            walk: s.walk.map(|w| WalkParams {
                start: w.start,
                distance: w.distance,
                speed: w.speed,
            }),
            exo_seed: rng.random(),
            sensor_seed: rng.random(),
        })
    }
}

/// Coarse phase of the task (ground truth for evaluation).
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Phase {
    /// Home pose, before the episode.
    Home,
    /// Arms coming to rest / resting.
    Rest,
    /// Walking to the table.
    Walk,
    /// Reaching for the toy.
    Reach,
    /// Closing the hand on the toy.
    Grasp,
    /// Carrying the toy to the tray.
    Carry,
    /// Opening the hand over the tray.
    Release,
    /// Arm going back to rest, episode ending.
    Retract,
    /// After the episode's end.
    Done,
}

impl Phase {
    /// Small integer code (ground-truth files).
    #[must_use]
    pub fn code(self) -> u8 {
        self as u8
    }
}

/// The wearer at one instant.
#[derive(Clone, Debug, PartialEq)]
pub struct WearerState {
    /// Seconds since the recording's start.
    pub t: f64,
    /// `world_from_torso` (pelvis origin, upper-body axes).
    pub world_from_torso: Isometry3<f64>,
    /// Arms (left, right) in the exo torso frame.
    pub arms: [ArmPose; 2],
    /// `torso_from_head`.
    pub torso_from_head: UnitQuaternion<f64>,
    /// Legs (left, right): hip flexion, knee flexion, rad.
    pub legs: [[f64; 2]; 2],
    /// Index of the episode's toy in the world's toys (the others wait out of sight).
    pub toy_index: usize,
    /// `world_from_toy` of the episode's toy.
    pub toy: Isometry3<f64>,
    /// Task phase.
    pub phase: Phase,
    /// Whether the hand holds the toy.
    pub holding: bool,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum KeyFrame {
    World,
    Torso,
}

#[derive(Clone, Copy, Debug, PartialEq)]
struct Key {
    t: f64,
    frame: KeyFrame,
    /// Wrist centre: world (World keys) or exo torso frame (Torso keys).
    wrist: Point3<f64>,
    swivel: f64,
    pronation: f64,
    wrist_flexion: f64,
    wrist_deviation: f64,
    closure: f64,
}

#[derive(Clone, Copy, Debug, PartialEq)]
struct HeadKey {
    t: f64,
    yaw: f64,
    pitch: f64,
}

#[derive(Clone, Copy, Debug, PartialEq)]
struct ToyPlan {
    kind: usize,
    initial: Isometry3<f64>,
    attach: f64,
    release: f64,
    hand_from_toy: Isometry3<f64>,
    at_release: Isometry3<f64>,
    rest: Isometry3<f64>,
    fall_s: f64,
}

/// A whole episode as a function of time.
#[derive(Clone, Debug)]
pub struct Script {
    /// The parameters.
    pub params: EpisodeParams,
    /// The torso trajectory.
    pub carrier: Carrier,
    dims: BodyDims,
    arms: ArmGeometry,
    keys: [Vec<Key>; 2],
    head: Vec<HeadKey>,
    walk: Option<(f64, f64, f64)>,
    toy: ToyPlan,
    phases: Vec<(f64, Phase)>,
    /// End of the home pose (the calibration window is `[0, home_end]`), s.
    pub home_end: f64,
    /// Episode begin, s.
    pub t_begin: f64,
    /// Episode end, s.
    pub t_end: f64,
    /// Recording length, s.
    pub duration: f64,
}

fn min_jerk(x: f64) -> f64 {
    let x = x.clamp(0.0, 1.0);
    x * x * x * (10.0 - 15.0 * x + 6.0 * x * x)
}

impl Script {
    /// Builds the script of one episode.
    ///
    /// # Errors
    /// [`WearerError::Unreachable`] when a key pose is out of the arm's reach (a configuration
    /// that puts toys too far).
    pub fn new(
        params: EpisodeParams,
        cfg: &WearerConfig,
        layout: &Layout,
        arms: &ArmGeometry,
    ) -> Result<Self, WearerError> {
        let dims = cfg.body.clone();
        let s = params.speed;
        let home_end = cfg.home_s;
        let t_begin = home_end;
        let rest1 = t_begin + 0.8 / s;
        let (carrier, walk, t_task) = match params.walk {
            None => (
                Carrier {
                    path: WalkPath::Line {
                        start: params.stand,
                        heading: params.stand_yaw,
                    },
                    schedule: Schedule::default(),
                    gait: GaitParams {
                        standing_height: dims.pelvis_height,
                        ..GaitParams::default()
                    },
                },
                None,
                rest1 + 0.2,
            ),
            Some(w) => {
                let a = t_begin + 0.4;
                let b = a + w.distance / w.speed + 1.0;
                let step_freq = 1.2 + 0.8 * w.speed;
                (
                    Carrier {
                        path: WalkPath::Line {
                            start: w.start,
                            heading: params.stand_yaw,
                        },
                        schedule: Schedule {
                            walks: vec![(a, b)],
                            ..Schedule::default()
                        },
                        gait: GaitParams {
                            standing_height: dims.pelvis_height,
                            speed: w.speed,
                            step_freq,
                            bob: 0.018,
                            sway: 0.015,
                            lean: 3f64.to_radians(),
                            ..GaitParams::default()
                        },
                    },
                    Some((a, b, step_freq)),
                    rest1.max(b + 0.3),
                )
            }
        };
        let torso_at = |t: f64| carrier.torso(t).pose * dims.torso_from_exo_torso();
        let mut this = Self {
            params: params.clone(),
            carrier: carrier.clone(),
            dims: dims.clone(),
            arms: *arms,
            keys: [Vec::new(), Vec::new()],
            head: Vec::new(),
            walk,
            toy: ToyPlan {
                kind: params.toy_index,
                initial: Isometry3::identity(),
                attach: f64::INFINITY,
                release: f64::INFINITY,
                hand_from_toy: Isometry3::identity(),
                at_release: Isometry3::identity(),
                rest: Isometry3::identity(),
                fall_s: 0.1,
            },
            phases: Vec::new(),
            home_end,
            t_begin,
            t_end: 0.0,
            duration: 0.0,
        };
        let active = params.side.side();
        let ka = ArmGeometry::k(active);
        let (l1, l2) = (arms.upper_arm, arms.forearm);
        // Torso-frame keys: home (the exoskeleton's) and rest.
        let torso_key = |side: Side, t: f64, home: bool| {
            let k = ArmGeometry::k(side);
            let sg = if side == Side::Left { 1.0 } else { -1.0 };
            let gh = arms.gh_rest[k];
            if home {
                Key {
                    t,
                    frame: KeyFrame::Torso,
                    wrist: gh + Vector3::new(l2, 0.0, -l1),
                    swivel: 0.0,
                    pronation: 0.0,
                    wrist_flexion: 0.0,
                    wrist_deviation: 0.0,
                    closure: 0.0,
                }
            } else {
                Key {
                    t,
                    frame: KeyFrame::Torso,
                    wrist: gh + Vector3::new(0.17, -0.03 * sg, -0.22),
                    swivel: 0.15,
                    pronation: 0.45,
                    wrist_flexion: 0.1,
                    wrist_deviation: 0.0,
                    closure: 0.15,
                }
            }
        };
        // The toy and the tray.
        let h = layout.table_height;
        let kind = params.toy_index;
        let half_height = params.toy_half_height;
        let toy0 = Isometry3::from_parts(
            Translation3::new(params.toy_xy[0], params.toy_xy[1], h + half_height),
            UnitQuaternion::from_axis_angle(&Vector3::z_axis(), params.toy_yaw),
        );
        let sg = if active == Side::Left { 1.0 } else { -1.0 };
        let (pron, wflex) = (1.05, 0.35);
        let grasp_world_target = toy0.translation.vector;
        let tray_target = Vector3::new(
            layout.tray_center[0],
            layout.tray_center[1] + 0.01 * sg,
            h + layout.tray_rim + half_height + 0.03,
        );
        let mut t = t_task;
        let step = |dt: f64| dt / s;
        t += step(1.2);
        let t_pre = t;
        t += step(0.5);
        let t_grasp = t;
        t += step(0.4);
        let t_closed = t;
        t += step(0.45);
        let t_lift = t;
        t += step(0.9);
        let t_over = t;
        t += step(0.35);
        let t_lower = t;
        t += step(0.35);
        let t_open = t;
        t += step(0.3);
        let t_up = t;
        t += step(0.9);
        let t_rest2 = t;
        let t_end = t + 0.5;
        // Wrist so that the grasp point lands on `target` (fixed point over the IK).
        let place_wrist = |target: Vector3<f64>, time: f64, swivel: f64| -> Point3<f64> {
            let mut wrist = Point3::from(target + Vector3::new(-0.06, -0.02 * sg, 0.05));
            let g = dims.grasp_point(active);
            for _ in 0..8 {
                let hand = world_hand_pose(
                    &torso_at(time),
                    arms,
                    active,
                    &wrist,
                    swivel,
                    forearm_from_hand(active, pron, wflex, 0.0),
                );
                let gp = hand * g;
                wrist += target - gp.coords;
            }
            wrist
        };
        let w_grasp = place_wrist(grasp_world_target, t_grasp, 0.35);
        let w_release = place_wrist(tray_target, t_lower, 0.3);
        let wk = |t: f64, wrist: Point3<f64>, swivel: f64, closure: f64| Key {
            t,
            frame: KeyFrame::World,
            wrist,
            swivel,
            pronation: pron,
            wrist_flexion: wflex,
            wrist_deviation: 0.0,
            closure,
        };
        let up = |p: Point3<f64>, dz: f64| p + Vector3::new(0.0, 0.0, dz);
        let closed = 0.8;
        for side in Side::BOTH {
            let k = ArmGeometry::k(side);
            let mut keys = vec![
                torso_key(side, t_begin, true),
                torso_key(side, rest1, false),
                torso_key(side, t_task, false),
            ];
            if side == active {
                keys.extend([
                    wk(t_pre, up(w_grasp, 0.07), 0.35, 0.0),
                    wk(t_grasp, w_grasp, 0.35, 0.0),
                    wk(t_closed, w_grasp, 0.35, closed),
                    wk(t_lift, up(w_grasp, 0.10), 0.32, closed),
                    wk(t_over, up(w_release, 0.06), 0.3, closed),
                    wk(t_lower, w_release, 0.3, closed),
                    wk(t_open, w_release, 0.3, 0.0),
                    wk(t_up, up(w_release, 0.07), 0.3, 0.05),
                    torso_key(side, t_rest2, false),
                ]);
            }
            keys.push(torso_key(side, t_end, false));
            this.keys[k] = keys;
        }
        // Reach check at every world key (where the wrist is far from the body).
        for key in &this.keys[ka] {
            if key.frame != KeyFrame::World {
                continue;
            }
            let exo = torso_at(key.t);
            let w = exo.inverse() * key.wrist;
            let d = (w - arms.gh_rest[ka]).norm();
            let reach = max_reach(l1, l2);
            if d > reach * 0.985 {
                return Err(WearerError::Unreachable {
                    episode: params.index,
                    side: active.name(),
                    what: "grasp or release",
                    distance: d,
                    reach,
                });
            }
        }
        // Head: neutral, down at the table, at the toy, at the tray, back.
        let look = |time: f64, target: Vector3<f64>| -> HeadKey {
            let torso = carrier.torso(time).pose;
            let head = torso * Point3::new(0.0, 0.0, dims.neck_height + dims.head_above_neck);
            let d = torso.rotation.inverse() * (target - head.coords);
            let yaw = d.y.atan2(d.x);
            let pitch = (-d.z).atan2(d.x.hypot(d.y));
            HeadKey {
                t: time,
                yaw: (0.75 * yaw).clamp(-1.0, 1.0),
                pitch: (0.8 * pitch - 0.1).clamp(-0.2, 0.9),
            }
        };
        let mut head = vec![
            HeadKey {
                t: 0.0,
                yaw: 0.0,
                pitch: 0.05,
            },
            HeadKey {
                t: t_begin,
                yaw: 0.0,
                pitch: 0.05,
            },
        ];
        if let Some((a, b, _)) = walk {
            head.push(HeadKey {
                t: a + 0.5,
                yaw: 0.0,
                pitch: 0.1,
            });
            head.push(HeadKey {
                t: b - 0.6,
                yaw: 0.0,
                pitch: 0.2,
            });
        } else {
            head.push(HeadKey {
                t: rest1,
                yaw: 0.0,
                pitch: 0.35,
            });
        }
        let tray_c = Vector3::new(layout.tray_center[0], layout.tray_center[1], h);
        head.extend([
            look(t_task, grasp_world_target),
            look(t_closed, grasp_world_target),
            look(t_over, tray_c),
            look(t_open, tray_c),
            HeadKey {
                t: t_rest2,
                yaw: 0.0,
                pitch: 0.35,
            },
        ]);
        this.head = head;
        this.phases = {
            let mut p = vec![(0.0, Phase::Home), (t_begin, Phase::Rest)];
            if let Some((a, b, _)) = walk {
                p.push((a, Phase::Walk));
                p.push((b, Phase::Rest));
            }
            p.extend([
                (t_task, Phase::Reach),
                (t_grasp, Phase::Grasp),
                (t_closed, Phase::Carry),
                (t_lower, Phase::Release),
                (t_open, Phase::Retract),
                (t_end, Phase::Done),
            ]);
            p
        };
        this.t_end = t_end;
        this.duration = t_end + cfg.tail_s;
        // The toy: grasped when the hand is half closed, released when it is half open.
        let t_attach = 0.5 * (t_grasp + t_closed);
        let t_release = 0.5 * (t_lower + t_open);
        let hand_attach = this.world_from_hand(active, t_attach);
        let hand_from_toy = hand_attach.inverse() * toy0;
        let at_release = this.world_from_hand(active, t_release) * hand_from_toy;
        let [hx, hy] = layout.tray_half;
        let margin = 0.035;
        let cx = at_release.translation.x.clamp(
            layout.tray_center[0] - hx + margin,
            layout.tray_center[0] + hx - margin,
        );
        let cy = at_release.translation.y.clamp(
            layout.tray_center[1] - hy + margin,
            layout.tray_center[1] + hy - margin,
        );
        let rest_z = h + layout.tray_floor + half_height;
        let (_, _, yaw) = at_release.rotation.euler_angles();
        let rest = Isometry3::from_parts(
            Translation3::new(cx, cy, rest_z),
            UnitQuaternion::from_axis_angle(&Vector3::z_axis(), yaw),
        );
        let drop = (at_release.translation.z - rest_z).max(0.0);
        this.toy = ToyPlan {
            kind,
            initial: toy0,
            attach: t_attach,
            release: t_release,
            hand_from_toy,
            at_release,
            rest,
            fall_s: (2.0 * drop / 9.81).sqrt().max(0.02),
        };
        Ok(this)
    }

    fn interp(&self, k: usize, t: f64) -> (Point3<f64>, [f64; 5]) {
        let keys = &self.keys[k];
        let exo_at = |tt: f64| self.carrier.torso(tt).pose * self.dims.torso_from_exo_torso();
        let scalars = |key: &Key| {
            [
                key.swivel,
                key.pronation,
                key.wrist_flexion,
                key.wrist_deviation,
                key.closure,
            ]
        };
        let to_exo = |key: &Key, exo_now: &Isometry3<f64>| match key.frame {
            KeyFrame::Torso => key.wrist,
            KeyFrame::World => exo_now.inverse() * key.wrist,
        };
        let i = keys.partition_point(|key| key.t <= t);
        let exo_now = exo_at(t);
        if i == 0 {
            return (to_exo(&keys[0], &exo_now), scalars(&keys[0]));
        }
        if i >= keys.len() {
            let last = &keys[keys.len() - 1];
            return (to_exo(last, &exo_now), scalars(last));
        }
        let (a, b) = (&keys[i - 1], &keys[i]);
        let u = min_jerk((t - a.t) / (b.t - a.t).max(1e-9));
        let (sa, sb) = (scalars(a), scalars(b));
        let sc = std::array::from_fn(|j| sa[j] + u * (sb[j] - sa[j]));
        let wrist = if a.frame == KeyFrame::Torso && b.frame == KeyFrame::Torso {
            a.wrist + (b.wrist - a.wrist) * u
        } else {
            let world = |key: &Key| match key.frame {
                KeyFrame::World => key.wrist,
                KeyFrame::Torso => exo_at(key.t) * key.wrist,
            };
            let (wa, wb) = (world(a), world(b));
            exo_now.inverse() * (wa + (wb - wa) * u)
        };
        (wrist, sc)
    }

    fn walk_weight(&self, t: f64) -> (f64, f64) {
        match self.walk {
            None => (0.0, 0.0),
            Some((a, b, f)) => {
                let w = window(Jet::t(t), a, b, 1.0).v;
                let s = window_integral(Jet::t(t), a, b, 1.0).v;
                (w, PI * f * s)
            }
        }
    }

    /// The arm of `side` at `t` (exo torso frame).
    #[must_use]
    pub fn arm(&self, side: Side, t: f64) -> ArmPose {
        let k = ArmGeometry::k(side);
        let (wrist, [swivel, pron, wflex, wdev, closure]) = self.interp(k, t);
        let mut pose = arm_pose(
            &self.arms,
            side,
            &wrist,
            swivel,
            forearm_from_hand(side, pron, wflex, wdev),
        );
        let (w, stride) = self.walk_weight(t);
        if w > 0.0 {
            let sg = if side == Side::Left { 1.0 } else { -1.0 };
            let swing = 0.28 * w * stride.sin() * sg;
            pose.torso_from_upper_arm = UnitQuaternion::from_axis_angle(&-Vector3::y_axis(), swing)
                * pose.torso_from_upper_arm;
            pose.elbow_flexion += 0.12 * w;
        }
        pose.hand = HandPose::grasp(closure.clamp(0.0, 1.0));
        pose
    }

    /// `world_from_hand` of `side` at `t`.
    #[must_use]
    pub fn world_from_hand(&self, side: Side, t: f64) -> Isometry3<f64> {
        let pose = self.arm(side, t);
        let k = ArmGeometry::k(side);
        let exo = self.carrier.torso(t).pose * self.dims.torso_from_exo_torso();
        exo * exo_torso_from_hand(
            &(self.arms.gh_rest[k] + pose.gh_offset),
            &pose.torso_from_upper_arm,
            pose.elbow_flexion,
            &pose.forearm_from_hand,
            self.arms.upper_arm,
            self.arms.forearm,
        )
    }

    fn head_at(&self, t: f64) -> UnitQuaternion<f64> {
        let keys = &self.head;
        let i = keys.partition_point(|k| k.t <= t);
        let (yaw, pitch) = if i == 0 {
            (keys[0].yaw, keys[0].pitch)
        } else if i >= keys.len() {
            (keys[keys.len() - 1].yaw, keys[keys.len() - 1].pitch)
        } else {
            let (a, b) = (&keys[i - 1], &keys[i]);
            let u = min_jerk((t - a.t) / (b.t - a.t).max(1e-9));
            (
                a.yaw + u * (b.yaw - a.yaw),
                a.pitch + u * (b.pitch - a.pitch),
            )
        };
        UnitQuaternion::from_axis_angle(&Vector3::z_axis(), yaw)
            * UnitQuaternion::from_axis_angle(&Vector3::y_axis(), pitch)
    }

    fn toy_pose(&self, t: f64) -> (Isometry3<f64>, bool) {
        let p = &self.toy;
        if t < p.attach {
            (p.initial, false)
        } else if t < p.release {
            (
                self.world_from_hand(self.params.side.side(), t) * p.hand_from_toy,
                true,
            )
        } else {
            let dt = t - p.release;
            if dt >= p.fall_s {
                (p.rest, false)
            } else {
                let u = dt / p.fall_s;
                let z = p.at_release.translation.z - 0.5 * 9.81 * dt * dt;
                let xy = p
                    .at_release
                    .translation
                    .vector
                    .lerp(&p.rest.translation.vector, u);
                (
                    Isometry3::from_parts(
                        Translation3::new(xy.x, xy.y, z.max(p.rest.translation.z)),
                        p.at_release.rotation.slerp(&p.rest.rotation, u),
                    ),
                    false,
                )
            }
        }
    }

    /// The phase at `t`.
    #[must_use]
    pub fn phase(&self, t: f64) -> Phase {
        let i = self.phases.partition_point(|(s, _)| *s <= t);
        self.phases[i.saturating_sub(1)].1
    }

    /// Everything at `t` (seconds since the recording's start).
    #[must_use]
    pub fn state(&self, t: f64) -> WearerState {
        let world_from_torso = self.carrier.torso(t).pose;
        let arms = [self.arm(Side::Left, t), self.arm(Side::Right, t)];
        let (w, stride) = self.walk_weight(t);
        let (_, pitch, _) = world_from_torso.rotation.euler_angles();
        let swing = 0.32 * w * stride.sin();
        let legs = [
            [pitch - swing, 0.06 + 0.5 * w * (-stride.cos()).max(0.0)],
            [pitch + swing, 0.06 + 0.5 * w * stride.cos().max(0.0)],
        ];
        let (toy, holding) = self.toy_pose(t);
        WearerState {
            t,
            world_from_torso,
            arms,
            torso_from_head: self.head_at(t),
            legs,
            toy_index: self.toy.kind,
            toy,
            phase: self.phase(t),
            holding,
        }
    }

    /// What the exoskeleton sees at `t`: the human frame in hexo-exo's conventions (torso = the
    /// back plate frame).
    #[must_use]
    pub fn human_frame(&self, state: &WearerState, stamp: hexo_core::Time) -> HumanFrame {
        HumanFrame {
            stamp,
            world_from_torso: state.world_from_torso * self.dims.torso_from_exo_torso(),
            // The scripted body bends at the hips only, with a rigid trunk: no waist motion.
            pelvis_from_torso: None,
            left: state.arms[0],
            right: state.arms[1],
        }
    }

    /// Times of the toy's grasp and release, s.
    #[must_use]
    pub fn grasp_times(&self) -> (f64, f64) {
        (self.toy.attach, self.toy.release)
    }

    /// Start and end of the walk, s.
    #[must_use]
    pub fn walk_span(&self) -> Option<(f64, f64)> {
        self.walk.map(|(a, b, _)| (a, b))
    }
}

/// The arm pose for a wrist centre (exo torso frame), with the shoulder-girdle offset that
/// follows the upper arm's elevation (up to 1.2 cm forward, 1 cm up when the arm is level).
#[must_use]
pub fn arm_pose(
    arms: &ArmGeometry,
    side: Side,
    wrist: &Point3<f64>,
    swivel: f64,
    forearm_from_hand: UnitQuaternion<f64>,
) -> ArmPose {
    let k = ArmGeometry::k(side);
    let (l1, l2) = (arms.upper_arm, arms.forearm);
    let s0 = arms.gh_rest[k];
    let first = solve_arm(side, &s0, wrist, swivel, l1, l2);
    let elevation = first.torso_from_upper_arm * Vector3::z();
    let e = (elevation.z.clamp(-1.0, 1.0).acos() / (PI / 2.0)).clamp(0.0, 1.0);
    let gh = Vector3::new(0.012 * e, 0.0, 0.010 * e * e);
    let sol = solve_arm(side, &(s0 + gh), wrist, swivel, l1, l2);
    ArmPose {
        torso_from_upper_arm: sol.torso_from_upper_arm,
        gh_offset: gh,
        elbow_flexion: sol.elbow_flexion,
        forearm_from_hand,
        hand: HandPose::default(),
    }
}

fn world_hand_pose(
    world_from_exo_torso: &Isometry3<f64>,
    arms: &ArmGeometry,
    side: Side,
    wrist_world: &Point3<f64>,
    swivel: f64,
    forearm_from_hand: UnitQuaternion<f64>,
) -> Isometry3<f64> {
    let k = ArmGeometry::k(side);
    let w = world_from_exo_torso.inverse() * wrist_world;
    let pose = arm_pose(arms, side, &w, swivel, forearm_from_hand);
    world_from_exo_torso
        * exo_torso_from_hand(
            &(arms.gh_rest[k] + pose.gh_offset),
            &pose.torso_from_upper_arm,
            pose.elbow_flexion,
            &pose.forearm_from_hand,
            arms.upper_arm,
            arms.forearm,
        )
}
