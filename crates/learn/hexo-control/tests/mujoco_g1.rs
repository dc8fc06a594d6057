//! The MuJoCo backend of the G1 task against known values and hexo-kin: placement without
//! penetration, sole heights and floor forces at rest (Σ F_z = m g), site poses equal to
//! hexo-kin's forward kinematics, physical variants, PD stability with the policy gains at 5 ms
//! (and the ringing of an all-explicit PD), falls of an unactuated robot counted by the
//! evaluator, and diverged simulations reset and counted without stopping training.
//!
//! Needs the G1 model (`scripts/setup.sh`); skips without it unless `HEXO_REQUIRE_ASSETS=1`.
#![cfg(feature = "mujoco")]
#![allow(clippy::unwrap_used)] // acceptable in tests

use hexo_control::config::{ControllerConfig, G1TaskConfig};
use hexo_control::env::{EpisodeEnd, VecEnv};
use hexo_control::eval::{EvalConfig, evaluate};
use hexo_control::g1::mujoco::{G1Physics, MujocoG1};
use hexo_control::g1::pd::{PdGains, pd_torques};
use hexo_control::g1::{DomainSample, G1Sim, G1VecEnv, InitialState, RobotState, SimError};
use hexo_robot::joints::{BODY_JOINTS, JointGroup, default_pose};
use hexo_robot::{NUM_BODY_JOINTS, RobotDescription};
use nalgebra::Vector3;

const G: f64 = 9.81;

fn desc() -> Option<RobotDescription> {
    match RobotDescription::load(&hexo_robot::default_assets_dir()) {
        Ok(d) => Some(d),
        Err(e) if std::env::var_os("HEXO_REQUIRE_ASSETS").is_none() => {
            eprintln!("SKIP: {e}");
            None
        }
        Err(e) => panic!("{e}"),
    }
}

fn quiet() -> G1TaskConfig {
    let mut t = G1TaskConfig::default();
    t.domain.enabled = false;
    t.obs.noise = false;
    t
}

/// The legs' hold gains (stiff enough to stand without a policy; explicit PD with them needs
/// the 2 ms steps of [`at_rest_task`]).
fn hold_gains() -> PdGains {
    let mut g = PdGains::from_table();
    g.kp = BODY_JOINTS.map(|j| j.hold_kp);
    g.kd = BODY_JOINTS.map(|j| j.hold_kd);
    g
}

fn at_rest_task() -> G1TaskConfig {
    let mut t = quiet();
    t.physics_dt = 0.002;
    t.decimation = 10;
    t
}

fn stand(sim: &mut MujocoG1<'_>, seconds: f64, q_des: &[f64; NUM_BODY_JOINTS]) -> RobotState {
    let g = hold_gains();
    let mut s = RobotState::standing(0.75);
    sim.read_state(&mut s);
    let mut tau = [0.0; NUM_BODY_JOINTS];
    for _ in 0..(seconds / sim.timestep()).round() as usize {
        pd_torques(&g, q_des, &s.q, &s.qd, &mut tau);
        sim.step(&tau, q_des).unwrap();
        sim.read_state(&mut s);
    }
    s
}

#[test]
fn standing_at_q0_soles_on_the_floor_forces_carry_the_weight_and_match_kinematics() {
    let Some(desc) = desc() else { return };
    let task = at_rest_task();
    let phys = G1Physics::new(&desc, &task, 0).unwrap();
    let mut sim = MujocoG1::new(&phys);
    let q0 = default_pose();
    sim.reset(&InitialState { q: q0, yaw: 0.3 }, &DomainSample::nominal())
        .unwrap();
    // Placed by forward kinematics: the lowest collision point exactly on the floor.
    assert!(sim.lowest_point().abs() < 1e-9, "{}", sim.lowest_point());
    let mut s = RobotState::standing(0.0);
    sim.read_state(&mut s);
    for f in &s.feet {
        // The sole sites sit 2 mm below the foot capsules' bottom in the model.
        assert!(f.world_from_sole.translation.z.abs() < 0.004, "{f:?}");
    }
    assert!((s.heading() - 0.3).abs() < 1e-9);
    let h0 = s.pelvis_height();
    // Agrees with hexo-kin's forward kinematics of the same description at the same q.
    let kin = hexo_robot::RobotKinematics::new(&desc).unwrap();
    let hand_q = hexo_robot::joints::HAND_JOINTS.map(|h| h.lower);
    let q = kin.q_from_joints(&s.world_from_base, &s.q, &hand_q);
    let mut kd = hexo_kin::KinData::new(&kin.model);
    hexo_kin::forward_kinematics(&kin.model, &mut kd, &q).unwrap();
    for (k, name) in ["left_foot", "right_foot"].iter().enumerate() {
        let f = kin.frame(name).unwrap();
        let p = kd.world_from_frame(f).translation.vector;
        let e = (p - s.feet[k].world_from_sole.translation.vector).norm();
        assert!(e < 1e-6, "{name}: {e} m from hexo-kin");
    }
    let e = kd
        .world_from_body(kin.torso)
        .rotation
        .angle_to(&s.world_from_torso);
    assert!(e < 1e-6, "torso {e} rad");

    // Settle under PD: the floor carries the robot's weight, on the feet only.
    let s = stand(&mut sim, 1.5, &q0);
    let fz: f64 = s.feet.iter().map(|f| f.contact_force_world.z).sum();
    let mg = phys.robot_mass() * G;
    assert!(
        (fz - mg).abs() < 0.03 * mg,
        "Σ F_z {fz:.1} N vs m g {mg:.1} N"
    );
    assert!(s.feet.iter().all(|f| f.in_contact()));
    assert!(
        s.feet
            .iter()
            .all(|f| f.contact_force_world.xy().norm() < 0.1 * f.contact_force_world.z),
        "{:?}",
        s.feet
    );
    assert_eq!(s.body_contact_force, 0.0);
    for f in &s.feet {
        assert!(f.world_from_sole.translation.z.abs() < 0.006, "{f:?}");
        assert!(f.lin_vel_world.norm() < 0.01);
    }
    // The natural standing height at q0 (pelvis above the soles) stays where it started.
    let h = s.pelvis_height();
    assert!(
        (0.74..0.80).contains(&h) && (h - h0).abs() < 0.01,
        "h {h} (start {h0})"
    );
    eprintln!("standing pelvis height at q0: {h0:.4} m placed, {h:.4} m settled");
}

/// Worst step-to-step alternating velocity change (ringing) of the legs and of the upper body
/// of the floating robot (g = 0) under the policy gains, all joints swinging, after 1 s.
fn ringing(desc: &RobotDescription, actuation: hexo_robot::BodyActuation) -> [f64; 2] {
    let task = quiet();
    let cfg = hexo_robot::SceneConfig {
        actuation,
        ..hexo_control::g1::mujoco::scene_config(&task, hexo_robot::RenderMeshes::None)
    };
    let mut m = hexo_sim::SimModel::robot(desc, &cfg).unwrap();
    m.mj.opt_mut().gravity = [0.0; 3];
    let phys = G1Physics::from_model(m, &task, 0).unwrap();
    let mut sim = MujocoG1::new(&phys);
    let q0 = default_pose();
    sim.reset(&InitialState { q: q0, yaw: 0.0 }, &DomainSample::nominal())
        .unwrap();
    let a = phys.ids.base_qpos + 2;
    sim.data.mj.qpos_mut()[a] += 1.0;
    sim.data.forward();
    let g = PdGains::from_table();
    let mut s = RobotState::standing(0.0);
    sim.read_state(&mut s);
    let mut tau = [0.0; NUM_BODY_JOINTS];
    let dt = sim.timestep();
    let mut ring = [0.0f64; 2];
    let mut prev = s.qd;
    let mut prev_d = [0.0; NUM_BODY_JOINTS];
    for k in 0..(3.0 / dt) as usize {
        let t = k as f64 * dt;
        let mut q_des = q0;
        for (i, j) in BODY_JOINTS.iter().enumerate() {
            let amp = if j.group == JointGroup::Leg { 0.2 } else { 0.5 };
            q_des[i] = j.clamp(q0[i] + amp * (std::f64::consts::PI * 0.7 * t + i as f64).sin());
        }
        pd_torques(&g, &q_des, &s.q, &s.qd, &mut tau);
        sim.step(&tau, &q_des).unwrap();
        sim.read_state(&mut s);
        for (i, j) in BODY_JOINTS.iter().enumerate() {
            let d = s.qd[i] - prev[i];
            if t > 1.0 && d * prev_d[i] < 0.0 {
                let r = &mut ring[usize::from(j.group != JointGroup::Leg)];
                *r = r.max(d.abs().min(prev_d[i].abs()));
            }
            prev_d[i] = d;
        }
        prev = s.qd;
    }
    ring
}

#[test]
fn the_backends_pd_is_stable_at_5_ms_where_an_all_explicit_pd_rings() {
    let Some(desc) = desc() else { return };
    // The backend: legs on torque motors (PD in Rust), upper body on position servos.
    let [legs, upper] = ringing(&desc, hexo_robot::BodyActuation::LegTorque);
    assert!(
        legs < 1.0 && upper < 5.0,
        "legs {legs:.3}, upper {upper:.3} rad/s"
    );
    // All 29 joints explicit: the stiff, light upper-body joints ring at the 5 ms step.
    let [_, upper_explicit] = ringing(&desc, hexo_robot::BodyActuation::Torque);
    assert!(
        upper_explicit > 4.0 * upper,
        "{upper_explicit:.3} vs {upper:.3} rad/s"
    );
}

#[test]
fn physical_variants_change_mass_and_friction_and_the_floor_carries_the_new_weight() {
    let Some(desc) = desc() else { return };
    let mut task = G1TaskConfig::default();
    task.physics_dt = 0.002;
    task.decimation = 10;
    task.domain.physics_variants = 3;
    let phys = G1Physics::new(&desc, &task, 7).unwrap();
    assert_eq!(phys.num_variants(), 3);
    let nominal = phys.robot_mass();
    for k in 0..3 {
        let v = phys.variant(k);
        let s = &phys.samples[k];
        let mass: f64 = v.mj.body_mass().iter().sum();
        let expect: f64 = phys
            .nominal
            .mj
            .body_mass()
            .iter()
            .zip(&s.link_mass_factors)
            .map(|(m, f)| m * f)
            .sum::<f64>()
            + s.payload_kg
            + s.hand_payload_kg.iter().sum::<f64>();
        assert!(
            (mass - expect).abs() < 1e-6,
            "variant {k}: {mass} vs {expect}"
        );
        assert!(v.mj.geom_friction().iter().all(|f| f[0] == s.friction));
        // mj_setConst ran: the subtree mass of the root body is the new total.
        assert!((v.mj.body_subtreemass()[0] - mass).abs() < 1e-6);
        assert!((mass - nominal).abs() > 1e-3);
    }
    // An episode on variant 2 stands on it: Σ F_z = its m g.
    let mut sim = MujocoG1::new(&phys);
    let d = DomainSample {
        physics_variant: 2,
        ..DomainSample::nominal()
    };
    sim.reset(
        &InitialState {
            q: default_pose(),
            yaw: 0.0,
        },
        &d,
    )
    .unwrap();
    let s = stand(&mut sim, 1.5, &default_pose());
    let fz: f64 = s.feet.iter().map(|f| f.contact_force_world.z).sum();
    let mg = phys.variant(2).mj.body_mass().iter().sum::<f64>() * G;
    assert!((fz - mg).abs() < 0.05 * mg, "Σ F_z {fz:.1} vs {mg:.1}");
}

/// A backend that applies no torque at all (the robot collapses), or poisons the state.
struct Faulty<'m> {
    sim: MujocoG1<'m>,
    mode: Fault,
    steps: usize,
}

#[derive(Clone, Copy, PartialEq)]
enum Fault {
    ZeroTorque,
    /// A NaN in the joint velocities at this physics step of every episode.
    NanAt(usize),
}

impl G1Sim for Faulty<'_> {
    fn timestep(&self) -> f64 {
        self.sim.timestep()
    }
    fn physics_variants(&self) -> usize {
        self.sim.physics_variants()
    }
    fn reset(&mut self, init: &InitialState, d: &DomainSample) -> Result<(), SimError> {
        self.steps = 0;
        self.sim.reset(init, d)
    }
    fn step(
        &mut self,
        tau: &[f64; NUM_BODY_JOINTS],
        q_des: &[f64; NUM_BODY_JOINTS],
    ) -> Result<(), SimError> {
        self.steps += 1;
        match self.mode {
            // No leg torque (the upper body keeps its servos): the robot collapses.
            Fault::ZeroTorque => self.sim.step(&[0.0; NUM_BODY_JOINTS], q_des),
            Fault::NanAt(k) => {
                if self.steps == k {
                    let a = self.sim.physics().ids.base_dof + 8;
                    self.sim.data.mj.qvel_mut()[a] = f64::NAN;
                }
                self.sim.step(tau, q_des)
            }
        }
    }
    fn read_state(&self, out: &mut RobotState) {
        self.sim.read_state(out);
    }
    fn push_base(&mut self, dv: Vector3<f64>) {
        self.sim.push_base(dv);
    }
}

fn faulty(phys: &G1Physics, n: usize, mode: Fault) -> Vec<Faulty<'_>> {
    phys.sims(n)
        .into_iter()
        .map(|sim| Faulty {
            sim,
            mode,
            steps: 0,
        })
        .collect()
}

#[test]
fn an_unactuated_robot_falls_and_the_evaluator_counts_every_fall() {
    let Some(desc) = desc() else { return };
    let mut task = quiet();
    task.episode_s = 6.0;
    let phys = G1Physics::new(&desc, &task, 0).unwrap();
    let mut env = G1VecEnv::new(&task, faulty(&phys, 2, Fault::ZeroTorque), 1).unwrap();
    let mut zero = |_: &[f32], a: &mut [f32]| a.iter_mut().for_each(|v| *v = 0.0);
    let cfg = EvalConfig {
        episodes: 4,
        ..EvalConfig::default()
    };
    let r = evaluate(&mut env, &mut zero, &cfg, 3).unwrap();
    assert_eq!((r.episodes, r.falls, r.diverged), (4, 4, 0), "{r:?}");
    // Collapsed within 2 s of each start (a 6 s timeout would be 300 steps).
    assert!(r.fall_rate == 1.0 && r.mean_length < 100.0, "{r:?}");
}

#[test]
fn a_diverged_simulation_resets_that_env_and_is_counted() {
    let Some(desc) = desc() else { return };
    let task = quiet();
    let phys = G1Physics::new(&desc, &task, 0).unwrap();
    let mut env = G1VecEnv::new(&task, faulty(&phys, 2, Fault::NanAt(30)), 1).unwrap();
    let spec = env.spec();
    env.reset(1).unwrap();
    let a = vec![0.0; spec.num_envs * spec.action_dim];
    let mut diverged = 0;
    for step in 0..20 {
        let r = env.step(&a).unwrap();
        for f in &r.finished {
            assert_eq!(f.end, EpisodeEnd::Diverged);
            diverged += 1;
        }
        assert!(r.obs.obs.iter().all(|v| v.is_finite()), "step {step}");
    }
    // NaN at physics step 30 = policy step 8 of each episode: every env diverged at least twice.
    assert!(diverged >= 4, "{diverged}");
}

#[cfg(feature = "train")]
#[test]
fn training_survives_diverged_simulations() {
    let Some(desc) = desc() else { return };
    let mut cfg = ControllerConfig::default();
    cfg.task = quiet();
    cfg.network.actor_hidden = vec![32];
    cfg.network.critic_hidden = vec![32];
    cfg.train.num_envs = 2;
    cfg.train.steps_per_env = 12;
    cfg.train.torch_threads = 1;
    cfg.train.env_threads = 1;
    let phys = G1Physics::new(&desc, &cfg.task, 0).unwrap();
    let env = G1VecEnv::new(&cfg.task, faulty(&phys, 2, Fault::NanAt(30)), 1).unwrap();
    let mut tr = hexo_control::learn::Trainer::new(&cfg, env, None).unwrap();
    for _ in 0..2 {
        let s = tr.iterate().unwrap();
        assert!(s.update.surrogate.is_finite());
    }
    assert!(tr.state().diverged >= 4, "{:?}", tr.state());
}

/// The training model (hands welded, feet-only collisions) stands on its feet like the full one:
/// same mass, the floor carries it on the feet alone, fewer degrees of freedom and contacts, and
/// a body that reaches the floor still counts as one.
#[test]
fn the_training_model_stands_like_the_full_one_with_fewer_dofs_and_contacts() {
    let Some(desc) = desc() else { return };
    let mut task = at_rest_task();
    let full = G1Physics::new(&desc, &task, 0).unwrap();
    task.model = hexo_robot::ModelDetail::Training;
    let phys = G1Physics::new(&desc, &task, 0).unwrap();
    assert!(phys.nominal.robot_indices().unwrap().hands.is_none());
    assert_eq!(phys.nominal.nv(), 6 + NUM_BODY_JOINTS, "hands welded");
    assert!(full.nominal.nv() > phys.nominal.nv());
    assert!(
        (phys.robot_mass() - full.robot_mass()).abs() < 1e-9,
        "welding keeps the mass: {} vs {}",
        phys.robot_mass(),
        full.robot_mass()
    );
    let mut sim = MujocoG1::new(&phys);
    let q0 = default_pose();
    sim.reset(&InitialState { q: q0, yaw: 0.0 }, &DomainSample::nominal())
        .unwrap();
    assert!(sim.lowest_point().abs() < 1e-9);
    let s = stand(&mut sim, 1.5, &q0);
    let fz: f64 = s.feet.iter().map(|f| f.contact_force_world.z).sum();
    let mg = phys.robot_mass() * G;
    assert!(
        (fz - mg).abs() < 0.03 * mg,
        "Σ F_z {fz:.1} N vs m g {mg:.1} N"
    );
    assert_eq!(s.body_contact_force, 0.0);
    // Box–plane contacts only: at most 4 corners per foot (the full model: 7 capsules a foot).
    let ncon = sim.data.mj.contact().len();
    assert!((2..=8).contains(&ncon), "{ncon} contacts");
    let h = s.pelvis_height();
    assert!((0.74..0.80).contains(&h), "h {h}");
    // Unactuated, it falls, and the fall is a body contact (the explicit floor pairs).
    let mut g = PdGains::from_table();
    g.kp = [0.0; NUM_BODY_JOINTS];
    let mut tau = [0.0; NUM_BODY_JOINTS];
    let mut st = RobotState::standing(0.75);
    let mut touched = false;
    for _ in 0..1500 {
        sim.read_state(&mut st);
        pd_torques(&g, &q0, &st.q, &st.qd, &mut tau);
        if sim.step(&tau, &q0).is_err() {
            break;
        }
        sim.read_state(&mut st);
        touched |= st.body_contact_force > 10.0;
    }
    assert!(touched, "a falling robot presses a body on the floor");
}

/// The recipe's config (training model, gait clock, normalised single-frame observation,
/// penalty curriculum) trains for a few real iterations on the G1 without a NaN, and the
/// checkpoint's actor, normalisation folded in, acts as the trainer's does.
#[cfg(feature = "train")]
#[test]
fn the_cpu_recipe_runs_its_first_iterations_and_its_checkpoint_deploys() {
    let Some(desc) = desc() else { return };
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/configs/g1_cpu.toml");
    let mut cfg = ControllerConfig::load(std::path::Path::new(path)).unwrap();
    assert_eq!(cfg.task.model, hexo_robot::ModelDetail::Training);
    cfg.network.actor_hidden = vec![64, 64];
    cfg.network.critic_hidden = vec![64, 64];
    cfg.train.num_envs = 8;
    cfg.train.steps_per_env = 16;
    cfg.train.max_iterations = 2;
    cfg.train.save_interval = 2;
    cfg.train.torch_threads = 1;
    cfg.train.env_threads = 1;
    let phys = G1Physics::new(&desc, &cfg.task, 0).unwrap();
    let env = phys.vec_env(&cfg.task, cfg.train.num_envs, 1).unwrap();
    let dir = tempfile::tempdir().unwrap();
    let mut tr = hexo_control::learn::Trainer::new(&cfg, env, Some(dir.path())).unwrap();
    let mut stats = Vec::new();
    tr.train(|_, s| stats.push(s.clone())).unwrap();
    for s in &stats {
        assert!(
            s.update.surrogate.is_finite() && s.update.value_loss.is_finite(),
            "{s:?}"
        );
        assert_eq!(s.update.nan_skips, 0);
    }
    // The runtime (normalisation folded into the first layer) equals the trainer's actor.
    let (mut rt, loaded) = hexo_control::runtime::ActorRuntime::load(dir.path()).unwrap();
    assert!(loaded.task.obs.normalize && loaded.task.obs.gait_clock);
    let mine = tr.actor_runtime().unwrap();
    let layout = hexo_control::g1::ObsLayout::new(&cfg.task);
    let obs: Vec<f32> = (0..layout.obs_dim)
        .map(|i| ((i * 7) % 11) as f32 * 0.1 - 0.5)
        .collect();
    let (mut a, mut b) = (vec![0.0; 12], vec![0.0; 12]);
    rt.act(&obs, &mut a);
    mine.act_batch(&obs, &mut b);
    for (x, y) in a.iter().zip(&b) {
        assert!((x - y).abs() < 1e-4, "{a:?} vs {b:?}");
    }
}
