//! Evaluation: fall rate and command-tracking errors of a policy over many episodes.
//!
//! Tracking errors are RMS over the policy steps of each episode that are at least `settle_s`
//! after a command change, on velocities averaged over a `smooth_s` window (a walking robot's
//! instantaneous pelvis velocity swings with every step; the command is a mean velocity). The
//! window restarts at every command change. Each env contributes the same number of episodes,
//! so short (fallen) episodes are not over-represented.

use serde::{Deserialize, Serialize};

use crate::ControlError;
use crate::config::G1TaskConfig;
use crate::env::{EpisodeEnd, TaskState, VecEnv};

/// Evaluation settings.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct EvalConfig {
    /// Episodes (rounded up to a multiple of the env count) (default: `200`).
    pub episodes: usize,
    /// Steps after a command change excluded from tracking errors, s (default: `1.0`).
    pub settle_s: f64,
    /// Velocity averaging window, s (default: `0.5`).
    pub smooth_s: f64,
    /// Forward-velocity command range, m/s (default: `[-0.5, 1.0]`, the goal range).
    pub vx: [f64; 2],
    /// Squat height range, m (default: `[0.35, 0.75]`).
    pub squat_height: [f64; 2],
    /// Yaw-rate command range when walking, rad/s (default: `[-0.8, 0.8]`, HOMIE's).
    pub yaw_rate: [f64; 2],
    /// Push period, s (default: `4.0`; the goals are stated with pushes).
    pub push_interval_s: f64,
    /// Largest push velocity change, m/s (default: `0.5`).
    pub push_velocity: f64,
    /// Upper-body motion range `r` during the evaluation (default: `1.0`, the full range the
    /// goals are stated for; lower values show what a partly trained curriculum handles).
    pub arm_range: f64,
    /// Squat roles among the commands (default: `true`; `false` = walking and standing only).
    pub squat: bool,
}

impl Default for EvalConfig {
    fn default() -> Self {
        Self {
            episodes: 200,
            settle_s: 1.0,
            smooth_s: 0.5,
            vx: [-0.5, 1.0],
            squat_height: [0.35, 0.75],
            yaw_rate: [-0.8, 0.8],
            push_interval_s: 4.0,
            push_velocity: 0.5,
            arm_range: 1.0,
            squat: true,
        }
    }
}

/// The task config used for evaluation: the training config with the goal command ranges
/// (`vx`, `yaw_rate`, `squat_height`), pushes every `push_interval_s`, the upper-body
/// curriculum off (the ratio is set by [`evaluate`]) and the rest of the randomisation as in
/// training. With `real_robot_setup`: PD at 500 Hz (dt 2 ms × 10) and no randomisation, pushes
/// or observation noise (the sim2sim check).
#[must_use]
pub fn eval_task_config(
    train: &G1TaskConfig,
    e: &EvalConfig,
    real_robot_setup: bool,
) -> G1TaskConfig {
    let mut t = train.clone();
    t.commands.vx = e.vx;
    t.commands.yaw_rate = e.yaw_rate;
    t.commands.squat_height = e.squat_height;
    t.domain.push_interval_s = e.push_interval_s;
    t.domain.push_velocity = e.push_velocity;
    t.upper_body.curriculum = false;
    t.commands.squatting = t.commands.squatting && e.squat;
    // The sim-to-sim check: whatever model trained, the full robot is evaluated.
    t.model = hexo_robot::ModelDetail::Full;
    t.random_initial_step = false;
    t.penalty_curriculum.enabled = false;
    if real_robot_setup {
        t.physics_dt = 0.002;
        t.decimation = 10;
        t.domain.enabled = false;
        t.obs.noise = false;
    }
    t
}

/// Results, as printed by `hexo controller eval --json`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct EvalReport {
    /// Episodes counted.
    pub episodes: usize,
    /// Episodes that ended in a fall.
    pub falls: usize,
    /// `falls / episodes`.
    pub fall_rate: f64,
    /// Episodes whose simulation diverged (not counted as falls).
    pub diverged: usize,
    /// Mean episode return.
    pub mean_return: f64,
    /// Mean episode length, policy steps.
    pub mean_length: f64,
    /// RMS forward-velocity error, m/s (`null` when the env does not report it).
    pub vx_rmse: Option<f64>,
    /// RMS yaw-rate error, rad/s.
    pub yaw_rate_rmse: Option<f64>,
    /// RMS pelvis-height error, m.
    pub height_rmse: Option<f64>,
    /// RMS pelvis-height error over squatting steps only, m.
    pub squat_height_rmse: Option<f64>,
    /// Policy steps that entered the tracking errors.
    pub tracking_samples: usize,
    /// Upper-body curriculum ratio during the evaluation.
    pub curriculum_ratio: f64,
}

/// Something that maps a batch of observations to actions.
pub trait BatchPolicy {
    /// `obs` is `[n, obs_dim]`, `actions` `[n, action_dim]`, row-major.
    fn act(&mut self, obs: &[f32], actions: &mut [f32]);
}

impl BatchPolicy for crate::runtime::ActorRuntime {
    fn act(&mut self, obs: &[f32], actions: &mut [f32]) {
        self.act_batch(obs, actions);
    }
}

impl<F: FnMut(&[f32], &mut [f32])> BatchPolicy for F {
    fn act(&mut self, obs: &[f32], actions: &mut [f32]) {
        self(obs, actions);
    }
}

#[derive(Default, Clone, Copy)]
struct Sq {
    sum: f64,
    n: usize,
}

impl Sq {
    fn add(&mut self, e: f64) {
        if e.is_finite() {
            self.sum += e * e;
            self.n += 1;
        }
    }
    fn rms(self) -> Option<f64> {
        (self.n > 0).then(|| (self.sum / self.n as f64).sqrt())
    }
}

/// Per-env moving window of measured velocities.
#[derive(Clone, Default)]
struct Window {
    vx: std::collections::VecDeque<f64>,
    yaw: std::collections::VecDeque<f64>,
}

/// Runs `policy` on `env` until every env has finished `ceil(episodes / n)` episodes, with
/// the curriculum ratio forced to `cfg.arm_range` (default 1: full-range upper-body motion).
///
/// # Errors
/// Env errors.
#[allow(clippy::cast_possible_truncation, clippy::cast_sign_loss)]
pub fn evaluate<E: VecEnv + ?Sized, P: BatchPolicy + ?Sized>(
    env: &mut E,
    policy: &mut P,
    cfg: &EvalConfig,
    seed: u64,
) -> Result<EvalReport, ControlError> {
    let spec = env.spec();
    let n = spec.num_envs;
    let quota = cfg.episodes.div_ceil(n.max(1)).max(1);
    let settle = (cfg.settle_s / spec.policy_dt_s).round() as u32;
    let smooth = ((cfg.smooth_s / spec.policy_dt_s).round() as usize).max(1);
    let state = env.task_state();
    let r = cfg.arm_range.clamp(0.0, 1.0);
    env.set_task_state(TaskState {
        curriculum_ratio: r,
        ..state
    });
    let mut obs = env.reset(seed)?.obs;
    let mut actions = vec![0.0; n * spec.action_dim];
    let mut done_count = vec![0usize; n];
    let mut windows = vec![Window::default(); n];
    let (mut evx, mut eyaw, mut eh, mut esq) =
        (Sq::default(), Sq::default(), Sq::default(), Sq::default());
    let (mut episodes, mut falls, mut diverged, mut ret, mut len) =
        (0usize, 0usize, 0usize, 0.0, 0.0);
    let max_steps = spec.max_episode_steps * (quota + 1) + 10;
    for _ in 0..max_steps {
        if done_count.iter().all(|&c| c >= quota) {
            break;
        }
        policy.act(&obs, &mut actions);
        let res = env.step(&actions)?;
        for (i, t) in res.tracking.iter().enumerate() {
            if done_count[i] >= quota {
                continue;
            }
            let w = &mut windows[i];
            if t.steps_since_command == 0 {
                w.vx.clear();
                w.yaw.clear();
            }
            w.vx.push_back(f64::from(t.vx));
            w.yaw.push_back(f64::from(t.yaw_rate));
            if w.vx.len() > smooth {
                w.vx.pop_front();
                w.yaw.pop_front();
            }
            if t.steps_since_command >= settle && w.vx.len() == smooth {
                let mvx = w.vx.iter().sum::<f64>() / smooth as f64;
                let myaw = w.yaw.iter().sum::<f64>() / smooth as f64;
                evx.add(mvx - f64::from(t.vx_cmd));
                eyaw.add(myaw - f64::from(t.yaw_rate_cmd));
                let e = f64::from(t.height) - f64::from(t.height_cmd);
                eh.add(e);
                if t.squatting {
                    esq.add(e);
                }
            }
        }
        for f in &res.finished {
            if done_count[f.env] >= quota {
                continue;
            }
            done_count[f.env] += 1;
            windows[f.env] = Window::default();
            episodes += 1;
            ret += f.ret;
            len += f.length as f64;
            match f.end {
                EpisodeEnd::Fell => falls += 1,
                EpisodeEnd::Diverged => diverged += 1,
                EpisodeEnd::Timeout => {}
            }
        }
        obs = res.obs.obs;
    }
    env.set_task_state(state);
    let e = episodes.max(1) as f64;
    Ok(EvalReport {
        episodes,
        falls,
        fall_rate: falls as f64 / e,
        diverged,
        mean_return: ret / e,
        mean_length: len / e,
        vx_rmse: evx.rms(),
        yaw_rate_rmse: eyaw.rms(),
        height_rmse: eh.rms(),
        squat_height_rmse: esq.rms(),
        tracking_samples: evx.n,
        curriculum_ratio: r,
    })
}
