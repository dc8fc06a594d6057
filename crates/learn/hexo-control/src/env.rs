//! The batched-environment interface the learner, the evaluator and the player run on.
//!
//! A [`VecEnv`] steps `n` environments at once with row-major `f32` buffers and resets finished
//! environments itself (the returned observation of a finished env is already the first one of
//! its next episode; its summary is in [`StepResult::finished`]).

use crate::ControlError;
use crate::mirror::MirrorMap;

/// Shapes of a [`VecEnv`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct EnvSpec {
    /// Number of environments `n`.
    pub num_envs: usize,
    /// Actor observation length.
    pub obs_dim: usize,
    /// Critic (privileged) observation length.
    pub critic_obs_dim: usize,
    /// Action length.
    pub action_dim: usize,
    /// Policy steps per full episode (timeout).
    pub max_episode_steps: usize,
    /// Policy period, s.
    pub policy_dt_s: f64,
}

/// Observations of all environments.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Observations {
    /// Actor observations; shape (n × obs_dim), row-major.
    pub obs: Vec<f32>,
    /// Critic observations; shape (n × critic_obs_dim), row-major.
    pub critic_obs: Vec<f32>,
}

/// Why an episode ended.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub enum EpisodeEnd {
    /// Reached the episode length (bootstrapped, not a failure).
    Timeout,
    /// Fell (pelvis drop, tilt, body contact).
    Fell,
    /// The simulation diverged (non-finite state); the env was reset and the episode counted.
    Diverged,
}

/// Summary of one finished episode.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct EpisodeSummary {
    /// Environment index.
    pub env: usize,
    /// Sum of rewards.
    pub ret: f64,
    /// Policy steps.
    pub length: usize,
    /// Why it ended.
    pub end: EpisodeEnd,
    /// Per-term reward sums, in the env's [`VecEnv::reward_terms`] order.
    pub terms: Vec<f64>,
}

/// One step's command tracking of one env (for `eval`); `NaN` where not applicable.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TrackingSample {
    /// Commanded forward velocity, m/s.
    pub vx_cmd: f32,
    /// Measured forward velocity in the heading frame, m/s.
    pub vx: f32,
    /// Commanded yaw rate, rad/s.
    pub yaw_rate_cmd: f32,
    /// Measured yaw rate, rad/s.
    pub yaw_rate: f32,
    /// Commanded pelvis height, m.
    pub height_cmd: f32,
    /// Measured pelvis height above the lower sole, m.
    pub height: f32,
    /// The env's role is squatting (a height command below standing).
    pub squatting: bool,
    /// Policy steps since the command last changed (0 on the step it changed).
    pub steps_since_command: u32,
}

/// Outcome of one batched step.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct StepResult {
    /// Next observations (for finished envs: the first of the new episode).
    pub obs: Observations,
    /// Rewards; shape (n).
    pub rewards: Vec<f32>,
    /// Episode ended (any reason); shape (n).
    pub dones: Vec<bool>,
    /// Episode ended by timeout (bootstrap the value); shape (n).
    pub timeouts: Vec<bool>,
    /// Episodes that ended this step.
    pub finished: Vec<EpisodeSummary>,
    /// Tracking per env; shape (n), empty when the env does not report it.
    pub tracking: Vec<TrackingSample>,
}

/// Mirror maps of an environment's three vectors.
#[derive(Clone, Debug, PartialEq)]
pub struct EnvMirror {
    /// Actor observation map.
    pub obs: MirrorMap,
    /// Critic observation map.
    pub critic_obs: MirrorMap,
    /// Action map.
    pub action: MirrorMap,
}

/// Learning-relevant env state kept in checkpoints (for resume).
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct TaskState {
    /// Upper-body curriculum ratio `r ∈ [0, 1]` (1 for envs without one).
    pub curriculum_ratio: f64,
    /// Policy steps taken by this env batch so far (drives the curriculum check).
    pub common_step: u64,
    /// Weight factor of the negative reward terms (penalty curriculum; 1 without one).
    #[serde(default = "one")]
    pub penalty_scale: f64,
}

fn one() -> f64 {
    1.0
}

/// Batched environments.
pub trait VecEnv: Send {
    /// Shapes.
    fn spec(&self) -> EnvSpec;

    /// Names of the reward terms reported in [`EpisodeSummary::terms`].
    fn reward_terms(&self) -> Vec<&'static str>;

    /// Resets all envs with a seed and returns their observations.
    ///
    /// # Errors
    /// Backend failures that are not divergences.
    fn reset(&mut self, seed: u64) -> Result<Observations, ControlError>;

    /// Applies `actions` (n × action_dim, row-major) and advances one policy step.
    ///
    /// # Errors
    /// Backend failures that are not divergences (a diverged env is reset and reported as
    /// [`EpisodeEnd::Diverged`]).
    fn step(&mut self, actions: &[f32]) -> Result<StepResult, ControlError>;

    /// The mirror maps, or `None` for an env without left/right symmetry.
    fn mirror(&self) -> Option<EnvMirror>;

    /// Curriculum and step counters (saved in checkpoints).
    fn task_state(&self) -> TaskState;

    /// Restores [`VecEnv::task_state`] (resume) or forces a ratio (eval: `r = 1`).
    fn set_task_state(&mut self, state: TaskState);
}

impl<T: VecEnv + ?Sized> VecEnv for Box<T> {
    fn spec(&self) -> EnvSpec {
        (**self).spec()
    }
    fn reward_terms(&self) -> Vec<&'static str> {
        (**self).reward_terms()
    }
    fn reset(&mut self, seed: u64) -> Result<Observations, ControlError> {
        (**self).reset(seed)
    }
    fn step(&mut self, actions: &[f32]) -> Result<StepResult, ControlError> {
        (**self).step(actions)
    }
    fn mirror(&self) -> Option<EnvMirror> {
        (**self).mirror()
    }
    fn task_state(&self) -> TaskState {
        (**self).task_state()
    }
    fn set_task_state(&mut self, state: TaskState) {
        (**self).set_task_state(state);
    }
}
