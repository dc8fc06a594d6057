//! The scripted PlaceToy expert: privileged object poses, `hexo-kin`'s IK on the robot's own
//! kinematic model, and the grasp strategy measured in `shared/reference/grasping.md` (C2).
//!
//! ```text
//!  settle ─ reach (joint space, above and behind) ─ approach ─ descend ─ close ─ lift ─┬─ carry (over the tray) ─ lower ─ open ─ retract ─ rest
//!                                                          └─ slipped: open, back up, retry (at most 3 attempts)
//! ```
//! The hand's palm is rolled 20° from palm-down towards the body's midline and its fingers
//! pitched 10° down; the toy sits 5 cm in front of the palm, 1.8 cm past the finger roots,
//! between index and middle finger (grasping.md's C2, re-tuned on the G1, see
//! [`ExpertConfig::default`]). The hand yaw follows the toy's yaw modulo its grasp symmetry (cube 90°,
//! cylinder and duck any: the duck is taken straight ahead). Each phase's hand path is a minimum-jerk Cartesian segment solved
//! by IK at every physics step (warm-started). Human-like timing: every phase lasts
//! `nominal / tempo` (the episode's drawn tempo), with a random pause of up to 0.15 s after
//! it and millimetre noise on the grasp point, all from the episode's seed.

use hexo_kin::{Goal, IkOptions, IkTarget, JointId, KinData, solve_ik};
use hexo_robot::joints::{Finger, arm_indices, hand_joint_index};
use hexo_robot::{BodyJoint, NUM_BODY_JOINTS, Side};
use nalgebra::{Isometry3, Matrix3, Rotation3, Translation3, UnitQuaternion, Vector3};
use rand::Rng;
use rand_chacha::ChaCha8Rng;

use crate::TaskError;
use crate::robot::{BaseCommand, Privileged, RobotTrial, STAND_HEIGHT, UpperCommand, rest_arm};

/// Expert phases.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum ExpertPhase {
    /// Standing still at the start.
    Settle,
    /// Hand (in joint space) to a point above and behind the grasp, fingers pre-shaped.
    Reach,
    /// Hand forward and down to 12 cm above the grasp pose.
    Approach,
    /// Straight down onto the toy.
    Descend,
    /// Fingers and thumb closing.
    Close,
    /// Lifting 10 cm.
    Lift,
    /// Over the tray, toy 6 cm above its resting height.
    Carry,
    /// Down until the toy is 4 mm above the tray floor.
    Lower,
    /// Hand opening.
    Open,
    /// Hand up and back to rest.
    Retract,
    /// Grasp lost: hand opening and going up before a new attempt.
    Recover,
    /// Hand held clear of the table and tray, open; waiting for the verdict.
    Done,
}

/// What the expert achieved (per-phase rates of an evaluation).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Serialize)]
pub struct ExpertLog {
    /// Grasp attempts started.
    pub attempts: u32,
    /// The toy was lifted off the table in the hand.
    pub grasped: bool,
    /// The toy reached the tray in the hand.
    pub transported: bool,
    /// The hand opened over the tray.
    pub released: bool,
    /// Gave up (toy off the table, or out of attempts).
    pub gave_up: bool,
}

/// The expert's settings.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ExpertConfig {
    /// Toy position in the hand-base frame at the grasp, m (right hand; the left mirrors z).
    pub object_in_hand: [f64; 3],
    /// Palm roll towards the midline, rad.
    pub palm_roll: f64,
    /// Finger pitch down, rad.
    pub finger_pitch: f64,
    /// Height above the grasp pose where the descent starts, m.
    pub approach: f64,
    /// Lift height, m.
    pub lift: f64,
    /// Toy height above its rest in the tray before lowering, m.
    pub over_tray: f64,
    /// Gap between the toy's bottom and the tray floor at release, m.
    pub release_gap: f64,
    /// Grasp-point noise (uniform ±), m.
    pub noise: f64,
    /// Longest random pause after a phase, s.
    pub max_pause: f64,
    /// Attempts before giving up.
    pub max_attempts: u32,
}

impl Default for ExpertConfig {
    fn default() -> Self {
        Self {
            // grasping.md's C2 had the toy at (−0.055, −0.155, −0.015), the palm rolled 45° and
            // the fingers pitched 25°; on the G1 in this scene (hand coming from above, IK
            // with the waist) 40 trials gave 35 % with those, 57 % with these (tuned on seeds 0
            // and 1: roll 30/20/15/10°, pitch 25/15/10/5°, ±1 cm offsets); 69.5 % on 200
            // trials of seed 0 with the duck taken straight ahead.
            object_in_hand: [-0.050, -0.155, -0.015],
            palm_roll: 20f64.to_radians(),
            finger_pitch: 10f64.to_radians(),
            approach: 0.12,
            lift: 0.10,
            over_tray: 0.06,
            release_gap: 0.004,
            noise: 0.002,
            max_pause: 0.15,
            max_attempts: 3,
        }
    }
}

#[derive(Clone, Copy, Debug)]
struct Segment {
    t0: f64,
    dur: f64,
    from: Isometry3<f64>,
    to: Isometry3<f64>,
    /// Hand closure from → to (0 open pre-shape, 1 closed, −1 fully open for release).
    c_from: f64,
    c_to: f64,
    pause: f64,
}

fn min_jerk(x: f64) -> f64 {
    let x = x.clamp(0.0, 1.0);
    x * x * x * (10.0 - 15.0 * x + 6.0 * x * x)
}

impl Segment {
    fn at(&self, t: f64) -> (Isometry3<f64>, f64) {
        let u = min_jerk((t - self.t0) / self.dur.max(1e-6));
        let p = self
            .from
            .translation
            .vector
            .lerp(&self.to.translation.vector, u);
        let r = self.from.rotation.slerp(&self.to.rotation, u);
        (
            Isometry3::from_parts(Translation3::from(p), r),
            self.c_from + u * (self.c_to - self.c_from),
        )
    }

    fn done(&self, t: f64) -> bool {
        t >= self.t0 + self.dur + self.pause
    }
}

/// The PlaceToy expert of one trial.
pub struct PlaceExpert {
    cfg: ExpertConfig,
    side: Side,
    rng: ChaCha8Rng,
    speed: f64,
    phase: ExpertPhase,
    seg: Segment,
    kin: KinData,
    q: Vec<f64>,
    /// IK joints: the arm's 7, then waist yaw and waist pitch.
    arm: [JointId; 9],
    hand_body: hexo_kin::BodyId,
    /// Their targets.
    arm_q: [f64; 9],
    /// Joint-space segment (reach, rest), when the phase moves in joint space.
    joint_seg: Option<([f64; 9], [f64; 9])>,
    /// What it achieved.
    pub log: ExpertLog,
    hand_from_object: Option<Isometry3<f64>>,
    last_pose: Isometry3<f64>,
    pre_grasp: Isometry3<f64>,
}

/// SDK indices of the IK joints of one side: the arm's 7, waist yaw, waist pitch.
fn ik_indices(side: Side) -> [usize; 9] {
    let a = arm_indices(side);
    [a[0], a[1], a[2], a[3], a[4], a[5], a[6], 12, 14]
}

fn rest9(side: Side) -> [f64; 9] {
    let r = rest_arm(side);
    [r[0], r[1], r[2], r[3], r[4], r[5], r[6], 0.0, 0.0]
}

/// Arm seeds of the global IK solve (left arm; the right mirrors rolls and yaws): a few
/// reaching postures in front of the body.
const SEEDS: [[f64; 7]; 4] = [
    [-0.6, 0.3, 0.0, 0.4, 0.0, 0.0, 0.0],
    [-0.3, 0.6, -0.3, 0.0, 0.0, 0.5, -0.5],
    [-0.8, 0.2, -0.3, 0.2, -0.5, 0.5, 0.0],
    [0.0, 0.9, 0.0, -0.5, 0.0, 0.7, -0.5],
];

/// Angle `a` brought into `[-s/2, s/2)` modulo `s` (0 → 0: any yaw).
fn wrap_mod(a: f64, s: f64) -> f64 {
    if s <= 0.0 {
        return 0.0;
    }
    (a + s / 2.0).rem_euclid(s) - s / 2.0
}

impl PlaceExpert {
    /// The expert for `trial`, its randomness continuing from the episode's generator.
    ///
    /// # Errors
    /// [`TaskError::Kin`] when the robot model lacks the hand bodies.
    pub fn new(
        trial: &RobotTrial<'_>,
        rng: ChaCha8Rng,
        cfg: ExpertConfig,
    ) -> Result<Self, TaskError> {
        let side = trial.sample.side;
        let kin = &trial.model.kin;
        let a = kin.arm_joints(side);
        let arm = [
            a[0],
            a[1],
            a[2],
            a[3],
            a[4],
            a[5],
            a[6],
            kin.body_joints[12],
            kin.body_joints[14],
        ];
        let hand_body = kin.model.body_id(match side {
            Side::Left => "L_hand_base_link",
            Side::Right => "R_hand_base_link",
        })?;
        let p = trial.privileged();
        let k = usize::from(side == Side::Right);
        let now = p.world_from_hand[k];
        let speed = trial.sample.speed.max(0.2);
        Ok(Self {
            cfg,
            side,
            rng,
            speed,
            phase: ExpertPhase::Settle,
            seg: Segment {
                t0: 0.0,
                dur: 0.4 / speed,
                from: now,
                to: now,
                c_from: 0.0,
                c_to: 0.0,
                pause: 0.0,
            },
            kin: KinData::new(&kin.model),
            q: kin.model.qpos0().to_vec(),
            arm,
            hand_body,
            arm_q: rest9(side),
            joint_seg: None,
            log: ExpertLog::default(),
            hand_from_object: None,
            last_pose: now,
            pre_grasp: now,
        })
    }

    /// The current phase.
    #[must_use]
    pub fn phase(&self) -> ExpertPhase {
        self.phase
    }

    fn hand_rotation(&self, yaw: f64) -> UnitQuaternion<f64> {
        // Palm down, fingers forward: hand x = world z, y = −world x, z = −world y.
        let m = Matrix3::from_columns(&[Vector3::z(), -Vector3::x(), -Vector3::y()]);
        let down = UnitQuaternion::from_rotation_matrix(&Rotation3::from_matrix_unchecked(m));
        let roll = match self.side {
            Side::Right => self.cfg.palm_roll,
            Side::Left => -self.cfg.palm_roll,
        };
        UnitQuaternion::from_axis_angle(&Vector3::z_axis(), yaw)
            * UnitQuaternion::from_axis_angle(&Vector3::y_axis(), self.cfg.finger_pitch)
            * UnitQuaternion::from_axis_angle(&Vector3::x_axis(), roll)
            * down
    }

    fn object_in_hand(&self) -> Vector3<f64> {
        let [x, y, z] = self.cfg.object_in_hand;
        match self.side {
            Side::Right => Vector3::new(x, y, z),
            Side::Left => Vector3::new(x, y, -z),
        }
    }

    /// The hand pose that grasps an object at `world_from_object`.
    fn grasp_pose(&mut self, trial: &RobotTrial<'_>, obj: &Isometry3<f64>) -> Isometry3<f64> {
        let o = &trial.model.objects[trial.object];
        let (_, _, oyaw) = obj.rotation.euler_angles();
        let pelvis_yaw = trial
            .privileged()
            .world_from_pelvis
            .rotation
            .euler_angles()
            .2;
        let rel = wrap_mod(oyaw - pelvis_yaw, o.grasp_symmetry_deg.to_radians());
        let r = self.hand_rotation(pelvis_yaw + rel);
        let n = self.cfg.noise;
        let noise = Vector3::new(
            self.rng.random_range(-n..=n),
            self.rng.random_range(-n..=n),
            0.0,
        );
        let p = obj.translation.vector + noise - r * self.object_in_hand();
        Isometry3::from_parts(Translation3::from(p), r)
    }

    fn pause(&mut self) -> f64 {
        self.rng.random_range(0.0..=self.cfg.max_pause) / self.speed
    }

    fn start(&mut self, t: f64, phase: ExpertPhase, nominal: f64, to: Isometry3<f64>, c_to: f64) {
        let c_from = self.seg.c_to;
        let pause = self.pause();
        self.phase = phase;
        self.joint_seg = None;
        self.seg = Segment {
            t0: t,
            dur: nominal / self.speed,
            from: self.last_pose,
            to,
            c_from,
            c_to,
            pause,
        };
    }

    fn up(p: &Isometry3<f64>, dz: f64) -> Isometry3<f64> {
        Isometry3::from_parts(
            Translation3::from(p.translation.vector + Vector3::new(0.0, 0.0, dz)),
            p.rotation,
        )
    }

    fn on_table(trial: &RobotTrial<'_>, p: &Privileged) -> bool {
        let s = &trial.model.scene;
        let o = p.world_from_object.translation.vector;
        let h = trial.model.objects[trial.object].half_height;
        (o.z - (s.table.height + h)).abs() < 0.03
            && (o.x - s.table.center[0]).abs() < s.table.size[0] / 2.0
            && (o.y - s.table.center[1]).abs() < s.table.size[1] / 2.0
            && !trial.model.tray.contains(&nalgebra::Point3::from(o))
    }

    fn next_phase(&mut self, trial: &RobotTrial<'_>, p: &Privileged) {
        let t = p.t;
        let k = usize::from(self.side == Side::Right);
        let c = self.cfg;
        match self.phase {
            ExpertPhase::Settle | ExpertPhase::Recover => {
                if self.log.attempts >= c.max_attempts || !Self::on_table(trial, p) {
                    self.log.gave_up = true;
                    self.start(t, ExpertPhase::Done, 1.0, self.last_pose, -1.0);
                    return;
                }
                self.log.attempts += 1;
                let g = self.grasp_pose(trial, &p.world_from_object);
                self.pre_grasp = Self::up(&g, c.approach);
                // The reach ends above and behind the pre-grasp pose, so the fingers come to
                // the toy from above and never sweep through the table's edge.
                let mut to = Self::up(&self.pre_grasp, 0.08);
                to.translation.vector +=
                    p.world_from_pelvis.rotation * Vector3::new(-0.10, 0.0, 0.0);
                self.start(t, ExpertPhase::Reach, 1.6, to, 0.0);
                // Reach in joint space to a global IK solution of the pre-grasp pose (tracking a
                // Cartesian path from the hanging arm gets caught at joint limits).
                if let Some(q) = self.global_ik(trial, p, &to) {
                    self.joint_seg = Some((self.arm_q, q));
                }
            }
            ExpertPhase::Reach => {
                self.start(t, ExpertPhase::Approach, 0.7, self.pre_grasp, 0.0);
            }
            ExpertPhase::Approach => {
                let to = Self::up(&self.seg.to, -c.approach);
                self.start(t, ExpertPhase::Descend, 0.8, to, 0.0);
            }
            ExpertPhase::Descend => {
                let to = self.seg.to;
                self.start(t, ExpertPhase::Close, 0.9, to, 1.0);
            }
            ExpertPhase::Close => {
                let to = Self::up(&self.seg.to, c.lift);
                self.start(t, ExpertPhase::Lift, 1.0, to, 1.0);
            }
            ExpertPhase::Lift => {
                let o = p.world_from_object.translation.vector;
                let h = trial.model.objects[trial.object].half_height;
                let lifted =
                    o.z > trial.model.scene.table.height + h + 0.5 * c.lift && p.touching[k];
                if !lifted {
                    let to = Self::up(&self.last_pose, c.approach);
                    self.start(t, ExpertPhase::Recover, 0.6, to, -1.0);
                    return;
                }
                self.log.grasped = true;
                let hand = p.world_from_hand[k];
                self.hand_from_object = Some(hand.inverse() * p.world_from_object);
                let tray = trial.model.tray;
                let target = Vector3::new(
                    tray.center[0],
                    tray.center[1],
                    tray.floor_z + h + c.release_gap + c.over_tray,
                );
                let to = Isometry3::from_parts(
                    Translation3::from(self.last_pose.translation.vector + (target - o)),
                    self.last_pose.rotation,
                );
                let dist = (target - o).norm();
                self.start(t, ExpertPhase::Carry, (dist / 0.12).max(1.0), to, 1.0);
            }
            ExpertPhase::Carry => {
                if !p.touching[k] {
                    let to = Self::up(&self.last_pose, 0.05);
                    self.start(t, ExpertPhase::Recover, 0.6, to, -1.0);
                    return;
                }
                self.log.transported = true;
                let h = trial.model.objects[trial.object].half_height;
                let o = p.world_from_object.translation.vector;
                let target_z = trial.model.tray.floor_z + h + c.release_gap;
                let to = Self::up(&self.last_pose, target_z - o.z);
                self.start(t, ExpertPhase::Lower, 0.8, to, 1.0);
            }
            ExpertPhase::Lower => {
                self.log.released = true;
                self.start(t, ExpertPhase::Open, 0.5, self.last_pose, -1.0);
            }
            ExpertPhase::Open => {
                // Up and back towards the body, clear of the tray and the table's edge.
                let back = p.world_from_pelvis.rotation * Vector3::new(-0.12, 0.0, 0.0);
                let mut to = Self::up(&self.last_pose, 0.10);
                to.translation.vector += back;
                self.start(t, ExpertPhase::Retract, 1.0, to, -1.0);
            }
            ExpertPhase::Retract => {
                // The hand stays up and back: the joint-space way down to the hanging rest
                // pose can wedge the hand against the thigh.
                self.start(t, ExpertPhase::Done, 1.5, self.last_pose, -1.0);
            }
            ExpertPhase::Done => {}
        }
    }

    fn hands(&self, closure: f64, cmd: &mut UpperCommand) {
        let lower = |f: Finger| hexo_robot::HAND_JOINTS[hand_joint_index(self.side, f)];
        let set = |cmd: &mut UpperCommand, f: Finger, v: f64| {
            cmd.hands[hand_joint_index(self.side, f)] = v;
        };
        let (fingers, bend, rot) = if closure >= 0.0 {
            (1.7 * closure, 0.5 * closure, 1.3)
        } else {
            // Opening for release: thumb rotation swings out to its lower limit.
            (
                0.0,
                0.0,
                1.3 + closure * (1.3 - lower(Finger::ThumbRotation).lower),
            )
        };
        for f in [Finger::Pinky, Finger::Ring, Finger::Middle, Finger::Index] {
            set(cmd, f, fingers);
        }
        set(cmd, Finger::ThumbBend, bend);
        set(cmd, Finger::ThumbRotation, rot);
    }

    /// The commands for the next physics step.
    ///
    /// # Errors
    /// [`TaskError::Kin`], [`TaskError::Sim`].
    pub fn act(
        &mut self,
        trial: &RobotTrial<'_>,
    ) -> Result<(BaseCommand, UpperCommand), TaskError> {
        let p = trial.privileged();
        if self.seg.done(p.t) {
            self.next_phase(trial, &p);
        }
        let mut cmd = UpperCommand::rest();
        let (pose, closure) = self.seg.at(p.t);
        if let Some((a, b)) = self.joint_seg {
            let u = min_jerk((p.t - self.seg.t0) / self.seg.dur.max(1e-6));
            for i in 0..9 {
                self.arm_q[i] = a[i] + u * (b[i] - a[i]);
            }
        } else if self.phase != ExpertPhase::Settle {
            self.solve(trial, &p, &pose)?;
        }
        self.last_pose = pose;
        for (i, q) in ik_indices(self.side).into_iter().zip(self.arm_q) {
            cmd.body[i] = q;
        }
        let c = if self.phase == ExpertPhase::Done {
            -1.0
        } else {
            closure
        };
        self.hands(c, &mut cmd);
        Ok((BaseCommand::stand(STAND_HEIGHT), cmd))
    }

    fn solve(
        &mut self,
        trial: &RobotTrial<'_>,
        p: &Privileged,
        pose: &Isometry3<f64>,
    ) -> Result<(), TaskError> {
        let kin = &trial.model.kin;
        let body = trial.data.body_q()?;
        let mut body_q: [f64; NUM_BODY_JOINTS] = body;
        for (i, q) in ik_indices(self.side).into_iter().zip(self.arm_q) {
            body_q[i] = q;
        }
        let hand = trial.data.hand_q()?;
        self.q = kin.q_from_joints(&p.world_from_pelvis, &body_q, &hand);
        let opts = IkOptions {
            max_iterations: 30,
            position_tolerance: 1e-4,
            orientation_tolerance: 2e-3,
            ..IkOptions::default()
        };
        let target = IkTarget::new(self.hand_body, Goal::pose(*pose).with_weights(1.0, 0.3));
        solve_ik(
            &kin.model,
            &mut self.kin,
            &mut self.q,
            &self.arm,
            &[target],
            &opts,
        )?;
        for (slot, id) in self.arm_q.iter_mut().zip(self.arm) {
            *slot = self.q[kin.model.joints()[id.0].qpos_adr];
        }
        for (slot, i) in self.arm_q.iter_mut().zip(ik_indices(self.side)) {
            let j: &BodyJoint = &hexo_robot::BODY_JOINTS[i];
            *slot = j.clamp(*slot);
        }
        Ok(())
    }

    /// IK of `pose` from several seeds; the best solution (position error, then the waist's
    /// excursion), or `None` if the kinematics fail.
    fn global_ik(
        &mut self,
        trial: &RobotTrial<'_>,
        p: &Privileged,
        pose: &Isometry3<f64>,
    ) -> Option<[f64; 9]> {
        let kin = &trial.model.kin;
        let body = trial.data.body_q().ok()?;
        let hand = trial.data.hand_q().ok()?;
        let opts = IkOptions {
            max_iterations: 100,
            position_tolerance: 1e-4,
            orientation_tolerance: 2e-3,
            ..IkOptions::default()
        };
        let target = IkTarget::new(self.hand_body, Goal::pose(*pose).with_weights(1.0, 0.3));
        let mut best: Option<(f64, [f64; 9])> = None;
        for seed in SEEDS {
            let mut s = seed;
            if self.side == Side::Right {
                for i in [1, 2, 4, 6] {
                    s[i] = -s[i];
                }
            }
            let mut body_q = body;
            for (i, q) in ik_indices(self.side)
                .into_iter()
                .zip([s[0], s[1], s[2], s[3], s[4], s[5], s[6], 0.0, 0.0])
            {
                body_q[i] = q;
            }
            let mut q = kin.q_from_joints(&p.world_from_pelvis, &body_q, &hand);
            let Ok(rep) = solve_ik(
                &kin.model,
                &mut self.kin,
                &mut q,
                &self.arm,
                &[target],
                &opts,
            ) else {
                continue;
            };
            let mut sol = [0.0; 9];
            for (slot, id) in sol.iter_mut().zip(self.arm) {
                *slot = q[kin.model.joints()[id.0].qpos_adr];
            }
            let score = rep.position_error
                + 0.05 * rep.orientation_error
                + 0.01 * (sol[7].abs() + sol[8].abs());
            if best.is_none_or(|(b, _)| score < b) {
                best = Some((score, sol));
            }
        }
        best.map(|(_, q)| q)
    }
}
