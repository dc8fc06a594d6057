//! [`G1VecEnv`]: the G1 balance task as a [`VecEnv`] over any physics backend implementing
//! [`G1Sim`] (MuJoCo through `hexo-sim`).
//!
//! Per policy step and env (envs stepped in parallel with rayon, one backend instance each):
//!
//! ```text
//! a_t ─clip─► q_des[driven] = q0 + scale·a_t   (applies after `action_delay` physics steps)
//!             q_des[upper]  = smooth curriculum targets (advance every physics step)
//! repeat decimation×:  τ = clamp(kp (q_des − q) − kd q̇ + offset + injection, ±effort)
//!                      sim.step(τ); sim.read_state()
//! rewards, fall / timeout, command redraw (every resample_s), push (every push_interval_s),
//! reset when done, observation (noisy actor frame into the newest-first history; critic)
//! ```

use hexo_robot::NUM_BODY_JOINTS;
use hexo_robot::joints::{BODY_JOINTS, default_pose};
use nalgebra::Vector3;
use rand::{Rng as _, SeedableRng as _};
use rand_chacha::ChaCha8Rng;
use rayon::prelude::*;

use super::command::{Command, Role, sample_command};
use super::curriculum::{Curriculum, UpperBodyTargets};
use super::domain::{DomainSample, initial_joints};
use super::gait::GaitClock;
use super::obs::{ObsLayout, fill_history, push_history, write_critic, write_policy_frame};
use super::pd::{PdGains, pd_torques};
use super::reward::{RewardInputs, check_fall, reward_terms, weighted_reward};
use super::state::RobotState;
use crate::ControlError;
use crate::config::{CurriculumSignal, G1TaskConfig, REWARD_TERMS};
use crate::env::{
    EnvMirror, EnvSpec, EpisodeEnd, EpisodeSummary, Observations, StepResult, TaskState,
    TrackingSample, VecEnv,
};

/// A failed physics step.
#[derive(Debug, thiserror::Error, PartialEq)]
#[non_exhaustive]
pub enum SimError {
    /// Non-finite or exploding state; the env is reset and the episode counted as diverged.
    #[error("simulation diverged at t = {time_s:.3} s")]
    Diverged {
        /// Simulated time of the failure, s.
        time_s: f64,
    },
    /// Anything else (aborts the step with [`ControlError::Sim`]).
    #[error("{0}")]
    Backend(String),
}

/// Where an episode starts.
#[derive(Clone, Debug, PartialEq)]
pub struct InitialState {
    /// Joint positions, SDK order, rad (joint velocities start at zero).
    pub q: [f64; NUM_BODY_JOINTS],
    /// Base heading, rad. The backend puts the pelvis at x = y = 0 with this yaw, level, at the
    /// height where the lower sole touches the floor without penetration, at rest.
    pub yaw: f64,
}

/// What a physics backend must provide for the G1 task: one robot, floor at z = 0, torque
/// (motor) actuators on the policy's joints (the legs) and torque motors or position servos with
/// the table's policy gains on the others, in SDK order, the Inspire hands held by the backend
/// (position actuators) or welded. The backend must be `Send` (one instance per env, stepped
/// on rayon's threads).
pub trait G1Sim: Send {
    /// Physics step, s (must equal the task's `physics_dt`).
    fn timestep(&self) -> f64;

    /// Number of physical variants of the robot the backend holds (friction, restitution,
    /// payloads, CoM shift, link masses; see [`super::domain::PhysicsSample`]); `1` = nominal
    /// only. [`DomainSample::physics_variant`] is drawn below it.
    fn physics_variants(&self) -> usize;

    /// Starts an episode at `init` on the physical variant `domain.physics_variant` (the
    /// actuator terms of `domain` are the task's; the backend ignores them).
    ///
    /// # Errors
    /// [`SimError::Backend`] when the model cannot be reset.
    fn reset(&mut self, init: &InitialState, domain: &DomainSample) -> Result<(), SimError>;

    /// One physics step. Joints on torque motors get `tau` (N·m, SDK order, the PD law already
    /// evaluated and clamped by the task); joints the backend drives with its own position
    /// servos (the same law `kp (q_des − q) − kd q̇` with the table's gains, integrated
    /// implicitly by the simulator, as HOMIE does for the upper body) get `q_des` (rad).
    ///
    /// # Errors
    /// [`SimError::Diverged`] on a non-finite or exploding state (MuJoCo's bad-qacc warnings).
    fn step(
        &mut self,
        tau: &[f64; NUM_BODY_JOINTS],
        q_des: &[f64; NUM_BODY_JOINTS],
    ) -> Result<(), SimError>;

    /// Writes the state after the last step (or reset) into `out`.
    fn read_state(&self, out: &mut RobotState);

    /// Adds `dv_world` (m/s) to the pelvis linear velocity (a push).
    fn push_base(&mut self, dv_world: Vector3<f64>);
}

/// One environment: its backend and the task's per-env memory.
struct Slot<S> {
    sim: S,
    rng: ChaCha8Rng,
    state: RobotState,
    cmd: Command,
    steps_since_cmd: u32,
    clock: GaitClock,
    upper: UpperBodyTargets,
    domain: DomainSample,
    gains: PdGains,
    history: Vec<f32>,
    action: Vec<f32>,
    last_action: Vec<f32>,
    last_last_action: Vec<f32>,
    q_des: [f64; NUM_BODY_JOINTS],
    tau: [f64; NUM_BODY_JOINTS],
    prev_qd: [f64; NUM_BODY_JOINTS],
    air_time: [f64; 2],
    last_contacts: [bool; 2],
    steps: usize,
    /// The step the episode started at (non-zero after a batch reset with
    /// `random_initial_step`): the episode has lasted `steps − start_step` steps.
    start_step: usize,
    ret: f64,
    terms: Vec<f64>,
}

/// Actor history and critic observation of one env.
type ObsPair = (Vec<f32>, Vec<f32>);

/// One env's step output.
struct SlotOut {
    obs: Vec<f32>,
    critic: Vec<f32>,
    reward: f32,
    done: bool,
    timeout: bool,
    finished: Option<EpisodeSummary>,
    tracking: TrackingSample,
}

/// The batched G1 task (see the module docs).
pub struct G1VecEnv<S: G1Sim> {
    cfg: G1TaskConfig,
    layout: ObsLayout,
    slots: Vec<Slot<S>>,
    curriculum: Curriculum,
    common_step: u64,
    /// Curriculum success values of the episodes finished since the last check.
    success: Vec<f64>,
    /// Penalty weight factor (penalty curriculum).
    penalty_scale: f64,
    /// Lengths (fraction of the full episode) of the episodes finished since the last penalty check.
    penalty_lengths: Vec<f64>,
    pool: Option<rayon::ThreadPool>,
}

impl<S: G1Sim> G1VecEnv<S> {
    /// The task over `sims` (one per env). `env_threads` = 0 uses rayon's global pool.
    ///
    /// # Errors
    /// [`ControlError::Config`] when a backend's timestep differs from `cfg.physics_dt`, or the
    /// thread pool cannot be built.
    pub fn new(cfg: &G1TaskConfig, sims: Vec<S>, env_threads: usize) -> Result<Self, ControlError> {
        let layout = ObsLayout::new(cfg);
        for (i, s) in sims.iter().enumerate() {
            if (s.timestep() - cfg.physics_dt).abs() > 1e-9 {
                return Err(ControlError::Config {
                    origin: format!("env {i}"),
                    message: format!(
                        "backend timestep {} s ≠ task.physics_dt {} s",
                        s.timestep(),
                        cfg.physics_dt
                    ),
                });
            }
        }
        let pool = if env_threads > 0 {
            Some(
                rayon::ThreadPoolBuilder::new()
                    .num_threads(env_threads)
                    .build()
                    .map_err(|e| ControlError::Config {
                        origin: "train.env_threads".into(),
                        message: e.to_string(),
                    })?,
            )
        } else {
            None
        };
        let n_a = layout.action_dim();
        let slots = sims
            .into_iter()
            .enumerate()
            .map(|(i, sim)| Slot {
                sim,
                rng: ChaCha8Rng::seed_from_u64(i as u64),
                state: RobotState::standing(cfg.commands.stand_height),
                cmd: Command::stand(cfg.commands.stand_height),
                steps_since_cmd: 0,
                clock: GaitClock::default(),
                upper: UpperBodyTargets::new(&layout.upper_joints, cfg.upper_body.interval_s),
                domain: DomainSample::nominal(),
                gains: PdGains::from_table(),
                history: vec![0.0; layout.obs_dim],
                action: vec![0.0; n_a],
                last_action: vec![0.0; n_a],
                last_last_action: vec![0.0; n_a],
                q_des: default_pose(),
                tau: [0.0; NUM_BODY_JOINTS],
                prev_qd: [0.0; NUM_BODY_JOINTS],
                air_time: [0.0; 2],
                last_contacts: [true; 2],
                steps: 0,
                start_step: 0,
                ret: 0.0,
                terms: vec![0.0; REWARD_TERMS.len()],
            })
            .collect();
        Ok(Self {
            cfg: cfg.clone(),
            layout,
            slots,
            curriculum: Curriculum::new(&cfg.upper_body),
            common_step: 0,
            success: Vec::new(),
            penalty_scale: if cfg.penalty_curriculum.enabled {
                cfg.penalty_curriculum.min_scale
            } else {
                1.0
            },
            penalty_lengths: Vec::new(),
            pool,
        })
    }

    /// The observation layout.
    #[must_use]
    pub fn layout(&self) -> &ObsLayout {
        &self.layout
    }

    /// The last state of env `i`.
    #[must_use]
    pub fn state(&self, i: usize) -> Option<&RobotState> {
        self.slots.get(i).map(|s| &s.state)
    }

    /// The command in force in env `i`.
    #[must_use]
    pub fn command(&self, i: usize) -> Option<Command> {
        self.slots.get(i).map(|s| s.cmd)
    }

    /// Overrides env `i`'s command (scripted play, deployment tests). It stays until the next
    /// redraw; set `task.commands.resample_s` large to keep it.
    pub fn set_command(&mut self, i: usize, cmd: Command) {
        if let Some(s) = self.slots.get_mut(i) {
            s.cmd = cmd;
            s.steps_since_cmd = 0;
        }
    }

    /// The backends (for rendering / recording).
    pub fn sims(&self) -> impl Iterator<Item = &S> {
        self.slots.iter().map(|s| &s.sim)
    }

    fn run<T: Send>(&self, f: impl FnOnce() -> T + Send) -> T {
        match &self.pool {
            Some(p) => p.install(f),
            None => f(),
        }
    }
}

impl<S: G1Sim> Slot<S> {
    /// New episode. Returns the first actor frame and critic observation.
    fn reset(&mut self, cfg: &G1TaskConfig, layout: &ObsLayout, r: f64) -> Result<(), SimError> {
        let nv = self.sim.physics_variants();
        self.domain = DomainSample::sample(&cfg.domain, nv, cfg.decimation, &mut self.rng);
        let mut gains = PdGains::from_table();
        if cfg.action.kp.len() == NUM_BODY_JOINTS {
            gains.kp.copy_from_slice(&cfg.action.kp);
        }
        if cfg.action.kd.len() == NUM_BODY_JOINTS {
            gains.kd.copy_from_slice(&cfg.action.kd);
        }
        for i in 0..NUM_BODY_JOINTS {
            gains.kp[i] *= self.domain.kp_factor[i];
            gains.kd[i] *= self.domain.kd_factor[i];
        }
        self.gains = gains;
        let q = initial_joints(&cfg.domain, &mut self.rng);
        let yaw = self
            .rng
            .random_range(-std::f64::consts::PI..std::f64::consts::PI);
        self.sim.reset(&InitialState { q, yaw }, &self.domain)?;
        self.sim.read_state(&mut self.state);
        self.cmd = sample_command(&cfg.commands, cfg.obs.command_vy, &mut self.rng);
        self.steps_since_cmd = 0;
        self.clock = GaitClock::default();
        self.upper.reset(r, &mut self.rng);
        self.q_des = cfg.action.q0();
        self.upper.write(&mut self.q_des);
        self.action.iter_mut().for_each(|v| *v = 0.0);
        self.last_action.iter_mut().for_each(|v| *v = 0.0);
        self.last_last_action.iter_mut().for_each(|v| *v = 0.0);
        self.tau = [0.0; NUM_BODY_JOINTS];
        self.prev_qd = self.state.qd;
        self.air_time = [0.0; 2];
        self.last_contacts = [true; 2];
        self.steps = 0;
        self.start_step = 0;
        self.ret = 0.0;
        self.terms.iter_mut().for_each(|v| *v = 0.0);
        let frame = self.noiseless_frame(cfg, layout);
        fill_history(&mut self.history, &frame);
        Ok(())
    }

    /// The current observation frame without sensor noise (history seed, critic input).
    fn noiseless_frame(&self, cfg: &G1TaskConfig, layout: &ObsLayout) -> Vec<f32> {
        let mut frame = vec![0.0; layout.frame_dim];
        write_policy_frame(
            cfg,
            layout,
            &self.state,
            &self.cmd,
            &self.action,
            &self.clock,
            None::<&mut ChaCha8Rng>,
            &mut frame,
        );
        frame
    }

    fn critic(&self, cfg: &G1TaskConfig, layout: &ObsLayout) -> Vec<f32> {
        let frame = self.noiseless_frame(cfg, layout);
        let mut critic = vec![0.0; layout.critic_obs_dim];
        write_critic(&cfg.obs, layout, &self.state, &frame, &mut critic);
        critic
    }

    /// Physics for one policy step; `Err` on divergence.
    fn physics(
        &mut self,
        cfg: &G1TaskConfig,
        layout: &ObsLayout,
        r: f64,
        actions: &[f32],
    ) -> Result<(), SimError> {
        let q0 = cfg.action.q0();
        let mut new_q_des = self.q_des;
        for (k, &j) in layout.action_joints.iter().enumerate() {
            new_q_des[j] = q0[j] + cfg.action.scale * f64::from(actions[k]);
        }
        let inj = cfg.domain.torque_injection;
        for sub in 0..cfg.decimation {
            self.upper.advance(cfg.physics_dt, r, &mut self.rng);
            if sub >= self.domain.action_delay {
                for &j in &layout.action_joints {
                    self.q_des[j] = new_q_des[j];
                }
            }
            self.upper.write(&mut self.q_des);
            for (i, j) in BODY_JOINTS.iter().enumerate() {
                let noise = if cfg.domain.enabled && inj > 0.0 {
                    self.rng.random_range(-inj..=inj) * j.effort
                } else {
                    0.0
                };
                self.gains.bias[i] = self.domain.actuation_offset[i] + noise;
            }
            pd_torques(
                &self.gains,
                &self.q_des,
                &self.state.q,
                &self.state.qd,
                &mut self.tau,
            );
            self.sim.step(&self.tau, &self.q_des)?;
            self.sim.read_state(&mut self.state);
            if !self.state.is_finite() {
                return Err(SimError::Diverged {
                    time_s: self.steps as f64 * cfg.policy_dt(),
                });
            }
        }
        Ok(())
    }

    #[allow(clippy::cast_possible_truncation, clippy::too_many_lines)]
    fn step(
        &mut self,
        cfg: &G1TaskConfig,
        layout: &ObsLayout,
        r: f64,
        penalty: f64,
        raw: &[f32],
    ) -> Result<SlotOut, ControlError> {
        let clip = cfg.action.clip as f32;
        let actions: Vec<f32> = raw
            .iter()
            .map(|a| {
                if a.is_finite() {
                    a.clamp(-clip, clip)
                } else {
                    0.0
                }
            })
            .collect();
        self.last_last_action.clone_from(&self.last_action);
        self.last_action.clone_from(&self.action);
        self.action.clone_from(&actions);
        let dt = cfg.policy_dt();
        let diverged = match self.physics(cfg, layout, r, &actions) {
            Ok(()) => false,
            Err(SimError::Diverged { .. }) => true,
            Err(SimError::Backend(m)) => return Err(ControlError::Sim { env: 0, message: m }),
        };
        self.steps += 1;
        self.clock.advance(&cfg.gait, &self.cmd, dt);
        let mut reward = 0.0;
        let mut done = false;
        let mut timeout = false;
        let mut end = EpisodeEnd::Timeout;
        let s = &self.state;
        let tracking = TrackingSample {
            vx_cmd: self.cmd.vx as f32,
            vx: s.base_lin_vel_heading().x as f32,
            yaw_rate_cmd: self.cmd.yaw_rate as f32,
            yaw_rate: s.yaw_rate_world() as f32,
            height_cmd: self.cmd.height as f32,
            height: s.pelvis_height() as f32,
            squatting: self.cmd.role == Role::Squat,
            steps_since_command: self.steps_since_cmd,
        };
        if diverged {
            done = true;
            end = EpisodeEnd::Diverged;
        } else {
            // Contacts and air time (legged_gym's filtered first contact).
            let contacts = [s.feet[0].in_contact(), s.feet[1].in_contact()];
            let mut first_contact = [false; 2];
            let air_before = self.air_time;
            for k in 0..2 {
                let filt = contacts[k] || self.last_contacts[k];
                first_contact[k] = self.air_time[k] > 0.0 && filt;
                self.air_time[k] += dt;
                if filt {
                    self.air_time[k] = 0.0;
                }
            }
            let air_at_touchdown = [air_before[0] + dt, air_before[1] + dt];
            self.last_contacts = contacts;
            let inputs = RewardInputs {
                state: s,
                cmd: &self.cmd,
                action: &self.action,
                last_action: &self.last_action,
                last_last_action: &self.last_last_action,
                action_joints: &layout.action_joints,
                upper_joints: &layout.upper_joints,
                q_des: &self.q_des,
                tau: &self.tau,
                prev_qd: &self.prev_qd,
                dt,
                contacts,
                first_contact,
                air_time: air_at_touchdown,
                scheduled_stance: self.clock.stance(&cfg.gait, &self.cmd),
                swing_height: cfg.gait.swing_height,
            };
            let terms = reward_terms(&cfg.rewards, &inputs);
            let mut scaled = vec![0.0; terms.len()];
            reward = weighted_reward(&cfg.rewards.scales, &terms, dt, penalty, &mut scaled);
            if cfg.rewards.only_positive {
                reward = reward.max(0.0);
            }
            for (acc, v) in self.terms.iter_mut().zip(&scaled) {
                *acc += v;
            }
            self.ret += reward;
            self.prev_qd = s.qd;
            if check_fall(&cfg.termination, s).is_some() {
                done = true;
                end = EpisodeEnd::Fell;
            } else if self.steps >= cfg.max_episode_steps() {
                done = true;
                timeout = true;
            }
        }
        let mut finished = None;
        if done {
            finished = Some(EpisodeSummary {
                env: 0,
                ret: self.ret,
                length: self.steps - self.start_step,
                end,
                terms: self.terms.clone(),
            });
            self.reset(cfg, layout, r).map_err(|e| ControlError::Sim {
                env: 0,
                message: e.to_string(),
            })?;
        } else {
            // Command redraw and pushes on their periods.
            self.steps_since_cmd += 1;
            let every = |period_s: f64| -> Option<usize> {
                (period_s > 0.0).then(|| ((period_s / dt).round() as usize).max(1))
            };
            if every(cfg.commands.resample_s).is_some_and(|n| self.steps.is_multiple_of(n)) {
                self.cmd = sample_command(&cfg.commands, cfg.obs.command_vy, &mut self.rng);
                self.steps_since_cmd = 0;
            }
            if cfg.domain.enabled
                && every(cfg.domain.push_interval_s).is_some_and(|n| self.steps.is_multiple_of(n))
            {
                let m = cfg.domain.push_velocity;
                let dv = Vector3::new(
                    self.rng.random_range(-m..=m),
                    self.rng.random_range(-m..=m),
                    0.0,
                );
                self.sim.push_base(dv);
            }
            let mut frame = vec![0.0; layout.frame_dim];
            let rng = if cfg.obs.noise {
                Some(&mut self.rng)
            } else {
                None
            };
            write_policy_frame(
                cfg,
                layout,
                &self.state,
                &self.cmd,
                &self.action,
                &self.clock,
                rng,
                &mut frame,
            );
            push_history(&mut self.history, &frame);
        }
        Ok(SlotOut {
            obs: self.history.clone(),
            critic: self.critic(cfg, layout),
            reward: reward as f32,
            done,
            timeout,
            finished,
            tracking,
        })
    }
}

impl<S: G1Sim> VecEnv for G1VecEnv<S> {
    fn spec(&self) -> EnvSpec {
        EnvSpec {
            num_envs: self.slots.len(),
            obs_dim: self.layout.obs_dim,
            critic_obs_dim: self.layout.critic_obs_dim,
            action_dim: self.layout.action_dim(),
            max_episode_steps: self.cfg.max_episode_steps(),
            policy_dt_s: self.cfg.policy_dt(),
        }
    }

    fn reward_terms(&self) -> Vec<&'static str> {
        REWARD_TERMS.to_vec()
    }

    fn reset(&mut self, seed: u64) -> Result<Observations, ControlError> {
        // A reset of the whole batch starts the curriculum checks afresh (what a resumed run
        // does too: these are not part of the checkpoint).
        self.success.clear();
        self.penalty_lengths.clear();
        let r = self.curriculum.ratio;
        let cfg = self.cfg.clone();
        let layout = self.layout.clone();
        let mut slots = std::mem::take(&mut self.slots);
        let res: Result<Vec<ObsPair>, ControlError> = self.run(|| {
            slots
                .par_iter_mut()
                .enumerate()
                .map(|(i, s)| {
                    s.rng = ChaCha8Rng::seed_from_u64(
                        seed.wrapping_mul(0x9E37_79B9_7F4A_7C15)
                            .wrapping_add(i as u64),
                    );
                    s.reset(&cfg, &layout, r).map_err(|e| ControlError::Sim {
                        env: i,
                        message: e.to_string(),
                    })?;
                    if cfg.random_initial_step {
                        s.steps = s.rng.random_range(0..cfg.max_episode_steps());
                        s.start_step = s.steps;
                    }
                    Ok((s.history.clone(), s.critic(&cfg, &layout)))
                })
                .collect()
        });
        self.slots = slots;
        let rows = res?;
        let mut out = Observations::default();
        for (o, c) in rows {
            out.obs.extend_from_slice(&o);
            out.critic_obs.extend_from_slice(&c);
        }
        Ok(out)
    }

    fn step(&mut self, actions: &[f32]) -> Result<StepResult, ControlError> {
        let n = self.slots.len();
        let n_a = self.layout.action_dim();
        if actions.len() != n * n_a {
            return Err(ControlError::SizeMismatch {
                what: "G1 actions",
                expected: n * n_a,
                got: actions.len(),
            });
        }
        let r = self.curriculum.ratio;
        let penalty = self.penalty_scale;
        let cfg = self.cfg.clone();
        let layout = self.layout.clone();
        let mut slots = std::mem::take(&mut self.slots);
        let outs: Result<Vec<SlotOut>, ControlError> = self.run(|| {
            slots
                .par_iter_mut()
                .zip(actions.par_chunks_exact(n_a))
                .enumerate()
                .map(|(i, (s, a))| {
                    s.step(&cfg, &layout, r, penalty, a).map_err(|e| match e {
                        ControlError::Sim { message, .. } => ControlError::Sim { env: i, message },
                        other => other,
                    })
                })
                .collect()
        });
        self.slots = slots;
        let outs = outs?;
        let mut res = StepResult {
            obs: Observations {
                obs: Vec::with_capacity(n * self.layout.obs_dim),
                critic_obs: Vec::with_capacity(n * self.layout.critic_obs_dim),
            },
            rewards: Vec::with_capacity(n),
            dones: Vec::with_capacity(n),
            timeouts: Vec::with_capacity(n),
            finished: Vec::new(),
            tracking: Vec::with_capacity(n),
        };
        let x_vel = REWARD_TERMS
            .iter()
            .position(|t| *t == "tracking_x_vel")
            .unwrap_or(0);
        let max_steps = self.cfg.max_episode_steps() as f64;
        let x_scale = self.cfg.rewards.scales.tracking_x_vel * self.cfg.policy_dt();
        for (i, o) in outs.into_iter().enumerate() {
            res.obs.obs.extend_from_slice(&o.obs);
            res.obs.critic_obs.extend_from_slice(&o.critic);
            res.rewards.push(o.reward);
            res.dones.push(o.done);
            res.timeouts.push(o.timeout);
            res.tracking.push(o.tracking);
            if let Some(mut f) = o.finished {
                f.env = i;
                // Survival: a time-out is a full episode survived (even one that started at a
                // random step), a fall the fraction of the full length it lasted.
                let survived = if f.end == EpisodeEnd::Timeout {
                    1.0
                } else {
                    f.length as f64 / max_steps
                };
                match self.cfg.upper_body.advance_on {
                    CurriculumSignal::Tracking if x_scale != 0.0 => {
                        self.success.push(f.terms[x_vel] / x_scale / max_steps);
                    }
                    CurriculumSignal::Tracking => {}
                    CurriculumSignal::Survival => self.success.push(survived),
                }
                self.penalty_lengths.push(survived);
                res.finished.push(f);
            }
        }
        self.common_step += 1;
        let pc = &self.cfg.penalty_curriculum;
        if pc.enabled
            && self
                .common_step
                .is_multiple_of(pc.check_steps.max(1) as u64)
            && !self.penalty_lengths.is_empty()
        {
            let mean = self.penalty_lengths.iter().sum::<f64>() / self.penalty_lengths.len() as f64;
            if mean > pc.up_fraction {
                self.penalty_scale = (self.penalty_scale * pc.step).min(1.0);
            } else if mean < pc.down_fraction {
                self.penalty_scale = (self.penalty_scale / pc.step).max(pc.min_scale);
            }
            self.penalty_lengths.clear();
        }
        // Curriculum check once per episode length (HOMIE's `common_step_counter % max_episode_length`).
        if self
            .common_step
            .is_multiple_of(self.cfg.max_episode_steps() as u64)
            && !self.success.is_empty()
        {
            let mean = self.success.iter().sum::<f64>() / self.success.len() as f64;
            if self.curriculum.update(mean) {
                tracing::info!(
                    "upper-body curriculum: r = {:.2} (success {mean:.3})",
                    self.curriculum.ratio
                );
            }
            self.success.clear();
        }
        Ok(res)
    }

    fn mirror(&self) -> Option<EnvMirror> {
        self.layout.mirror().ok()
    }

    fn task_state(&self) -> TaskState {
        TaskState {
            curriculum_ratio: self.curriculum.ratio,
            common_step: self.common_step,
            penalty_scale: self.penalty_scale,
        }
    }

    fn set_task_state(&mut self, state: TaskState) {
        self.curriculum.ratio = state.curriculum_ratio.clamp(0.0, 1.0);
        self.common_step = state.common_step;
        self.penalty_scale = if self.cfg.penalty_curriculum.enabled {
            state
                .penalty_scale
                .clamp(self.cfg.penalty_curriculum.min_scale, 1.0)
        } else {
            1.0
        };
    }
}
