//! `ControllerConfig`: every number of the controller, its task and its training, in one TOML.
//!
//! Each field's doc states its default. Unknown fields are an error. The resolved config is
//! written as `config.toml` beside every checkpoint, so a checkpoint always carries the
//! observation layout and scales it was trained with (the sim2real failure most often reported
//! by peers is a train/deploy observation mismatch, `rl-controller.md` §12).
//!
//! Sources of the defaults: HOMIE (`rl-controller.md`), adapted from its 27 to our 29 DoF, and
//! the paper's observation `o_t = [c_t, ω_b, g_b, q, q̇, a_{t−1}]`, `c_t = [v_x*, ω_z*, h*]`.

use serde::{Deserialize, Serialize};
use std::path::Path;

use crate::ControlError;

/// Everything: seed, environment choice, networks, PPO, training loop, the G1 task.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ControllerConfig {
    /// Master seed; environments, network init and mini-batch shuffling derive from it (default: `1`).
    pub seed: u64,
    /// Which environment the trainer and `hexo controller eval` build (default: `"g1"`).
    pub env: EnvKind,
    /// Actor and critic networks.
    pub network: NetworkConfig,
    /// PPO and the symmetry losses.
    pub ppo: PpoConfig,
    /// Rollout sizes, iterations, checkpoints, threads, device.
    pub train: TrainConfig,
    /// The G1 balance task (observations, actions, commands, curriculum, rewards, DR).
    pub task: G1TaskConfig,
    /// The small pure-Rust point-mass task used to check the learner.
    pub point_mass: PointMassConfig,
}

impl Default for ControllerConfig {
    fn default() -> Self {
        Self {
            seed: 1,
            env: EnvKind::G1,
            network: NetworkConfig::default(),
            ppo: PpoConfig::default(),
            train: TrainConfig::default(),
            task: G1TaskConfig::default(),
            point_mass: PointMassConfig::default(),
        }
    }
}

impl ControllerConfig {
    /// Parses a TOML string.
    ///
    /// # Errors
    /// [`ControlError::Config`] naming `origin` (a file name) and the TOML error with its offset.
    pub fn from_toml_str(text: &str, origin: &str) -> Result<Self, ControlError> {
        let cfg: Self = toml::from_str(text).map_err(|e| ControlError::Config {
            origin: origin.to_owned(),
            message: e.to_string(),
        })?;
        cfg.validate().map_err(|message| ControlError::Config {
            origin: origin.to_owned(),
            message,
        })?;
        Ok(cfg)
    }

    /// Reads a TOML file.
    ///
    /// # Errors
    /// [`ControlError::Io`] or [`ControlError::Config`].
    pub fn load(path: &Path) -> Result<Self, ControlError> {
        let text = std::fs::read_to_string(path).map_err(|e| ControlError::io(path, e))?;
        Self::from_toml_str(&text, &path.display().to_string())
    }

    /// The resolved config as TOML (every field written out).
    ///
    /// # Errors
    /// [`ControlError::Config`] if serialisation fails (it does not for valid configs).
    pub fn to_toml_string(&self) -> Result<String, ControlError> {
        toml::to_string_pretty(self).map_err(|e| ControlError::Config {
            origin: "<serialise>".into(),
            message: e.to_string(),
        })
    }

    /// Checks value ranges that serde cannot.
    ///
    /// # Errors
    /// A message naming the field.
    pub fn validate(&self) -> Result<(), String> {
        let t = &self.train;
        if t.num_envs == 0 || t.steps_per_env == 0 {
            return Err("train.num_envs and train.steps_per_env must be > 0".into());
        }
        let p = &self.ppo;
        if p.minibatches == 0 || p.epochs == 0 {
            return Err("ppo.minibatches and ppo.epochs must be > 0".into());
        }
        if !(0.0..=1.0).contains(&p.gamma) || !(0.0..=1.0).contains(&p.lambda) {
            return Err("ppo.gamma and ppo.lambda must be in [0, 1]".into());
        }
        let k = &self.task;
        if k.decimation == 0 || k.physics_dt <= 0.0 {
            return Err("task.decimation must be > 0 and task.physics_dt > 0".into());
        }
        if k.obs.history == 0 {
            return Err("task.obs.history must be ≥ 1".into());
        }
        let c = &k.commands;
        for (name, r) in [
            ("vx", c.vx),
            ("vy", c.vy),
            ("yaw_rate", c.yaw_rate),
            ("squat_height", c.squat_height),
        ] {
            if r[0] > r[1] {
                return Err(format!(
                    "task.commands.{name}: lower bound {} above upper bound {}",
                    r[0], r[1]
                ));
            }
        }
        if c.squat_fraction + c.stand_fraction > 1.0
            || c.squat_fraction < 0.0
            || c.stand_fraction < 0.0
        {
            return Err(
                "task.commands.squat_fraction + stand_fraction must be within [0, 1]".into(),
            );
        }
        for (name, v) in [
            ("default_pose", &k.action.default_pose),
            ("kp", &k.action.kp),
            ("kd", &k.action.kd),
        ] {
            if !v.is_empty() && v.len() != hexo_robot::NUM_BODY_JOINTS {
                return Err(format!(
                    "task.action.{name} has {} values; it needs {} (SDK order) or none",
                    v.len(),
                    hexo_robot::NUM_BODY_JOINTS
                ));
            }
        }
        if !(0.0..=1.0).contains(&k.upper_body.init_ratio) {
            return Err("task.upper_body.init_ratio must be in [0, 1]".into());
        }
        Ok(())
    }
}

/// The environment behind `train` / `eval`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum EnvKind {
    /// The G1 in MuJoCo (needs a [`crate::g1::G1Sim`] implementation, `hexo-sim`).
    G1,
    /// [`crate::envs::PointMassEnv`]: a batched 2-D point mass tracking velocity commands.
    PointMass,
}

/// Hidden activation.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Activation {
    /// `x > 0 ? x : exp(x) − 1` (HOMIE / rsl_rl).
    Elu,
    /// `tanh(x)`.
    Tanh,
    /// `max(x, 0)`.
    Relu,
}

/// Actor and critic MLPs (`rl-controller.md` §4).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct NetworkConfig {
    /// Actor hidden layer widths (default: `[512, 256, 256]`).
    pub actor_hidden: Vec<usize>,
    /// Critic hidden layer widths (default: `[512, 256, 256]`).
    pub critic_hidden: Vec<usize>,
    /// Hidden activation (default: `"elu"`).
    pub activation: Activation,
    /// Initial standard deviation of the Gaussian policy, action units (default: `1.0`).
    pub init_noise_std: f64,
    /// Factor on the actor's output-layer weights at initialisation (default: `1.0`; `0.01`
    /// starts the mean action near zero, "What Matters in On-Policy RL" (Andrychowicz et al.
    /// 2021): a near-zero mean is mirror-symmetric from the start, so the symmetry losses do
    /// not dominate the first updates).
    pub actor_output_init_scale: f64,
}

impl Default for NetworkConfig {
    fn default() -> Self {
        Self {
            actor_hidden: vec![512, 256, 256],
            critic_hidden: vec![512, 256, 256],
            activation: Activation::Elu,
            init_noise_std: 1.0,
            actor_output_init_scale: 1.0,
        }
    }
}

/// Learning-rate schedule.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum LrSchedule {
    /// Fixed learning rate.
    Fixed,
    /// rsl_rl's KL-adaptive rate: ÷1.5 when KL > 2·desired, ×1.5 when KL < desired/2.
    Adaptive,
}

/// PPO (`rl-controller.md` §9) and mirror symmetry (§8).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct PpoConfig {
    /// Surrogate clip ε (default: `0.2`).
    pub clip: f64,
    /// Clip the value loss around the old values with the same ε (default: `true`).
    pub clipped_value_loss: bool,
    /// Value-loss coefficient (default: `1.0`).
    pub value_coef: f64,
    /// Entropy-bonus coefficient (default: `0.01`).
    pub entropy_coef: f64,
    /// Passes over each rollout (default: `5`).
    pub epochs: usize,
    /// Mini-batches per pass (default: `4`).
    pub minibatches: usize,
    /// Initial Adam learning rate (default: `1e-3`).
    pub learning_rate: f64,
    /// Learning-rate schedule (default: `"adaptive"`).
    pub schedule: LrSchedule,
    /// Target KL for the adaptive schedule (default: `0.01`).
    pub desired_kl: f64,
    /// Lower bound of the adaptive learning rate (default: `1e-5`).
    pub min_lr: f64,
    /// Upper bound of the adaptive learning rate (default: `1e-2`).
    pub max_lr: f64,
    /// Discount γ (default: `0.99`).
    pub gamma: f64,
    /// GAE λ (default: `0.95`).
    pub lambda: f64,
    /// Global gradient-norm clip (default: `1.0`).
    pub max_grad_norm: f64,
    /// Mirror symmetry (paper: "Each transition is mirrored across the robot's x–z plane").
    pub symmetry: SymmetryConfig,
}

impl Default for PpoConfig {
    fn default() -> Self {
        Self {
            clip: 0.2,
            clipped_value_loss: true,
            value_coef: 1.0,
            entropy_coef: 0.01,
            epochs: 5,
            minibatches: 4,
            learning_rate: 1e-3,
            schedule: LrSchedule::Adaptive,
            desired_kl: 0.01,
            min_lr: 1e-5,
            max_lr: 1e-2,
            gamma: 0.99,
            lambda: 0.95,
            max_grad_norm: 1.0,
            symmetry: SymmetryConfig::default(),
        }
    }
}

/// Mirror-symmetry switches.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct SymmetryConfig {
    /// Store each transition's mirror image beside it (obs, critic obs and action mirrored, same
    /// reward and done; GAE on each stream) (default: `true`).
    pub augment: bool,
    /// Weight of `mean Σ_j (μ(flip o) − flip μ(o))²` (default: `1.0`; `0` switches it off).
    pub actor_loss_coef: f64,
    /// Weight of `mean (V(flip o_c) − sg V(o_c))²` (default: `1.0`; `0` switches it off).
    pub critic_loss_coef: f64,
}

impl Default for SymmetryConfig {
    fn default() -> Self {
        Self {
            augment: true,
            actor_loss_coef: 1.0,
            critic_loss_coef: 1.0,
        }
    }
}

/// Compute device for the learner.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum DeviceChoice {
    /// CUDA when available, else CPU.
    Auto,
    /// CPU.
    Cpu,
    /// CUDA device 0 (error when absent).
    Cuda,
}

/// The training loop.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct TrainConfig {
    /// Parallel environments (default: `4096`; a 2-core CPU wants far fewer, e.g. 64).
    pub num_envs: usize,
    /// Policy steps per environment per iteration (default: `24`, legged_gym; HOMIE uses 50).
    pub steps_per_env: usize,
    /// Iterations to run (default: `8000`: HOMIE's maintainer reports 6k–8k suffice).
    pub max_iterations: usize,
    /// Save a checkpoint every this many iterations (default: `100`); the last one is always saved.
    pub save_interval: usize,
    /// Checkpoints kept (older ones deleted; default: `5`).
    pub keep_checkpoints: usize,
    /// libtorch intra-op threads; `0` = all cores (default: `0`).
    pub torch_threads: usize,
    /// libtorch inter-op threads (default: `1`).
    pub torch_interop_threads: usize,
    /// Threads stepping environments (rayon); `0` = all cores (default: `0`).
    pub env_threads: usize,
    /// Learner device (default: `"auto"`).
    pub device: DeviceChoice,
    /// Every this many iterations `hexo controller train` evaluates the current actor on the
    /// full robot model (the sim-to-sim check of a policy trained on the training model) and
    /// appends the figures to `eval_log.csv`; `0` = never (default: `0`).
    pub eval_interval: usize,
    /// Episodes of that evaluation (20 s each, pushes, the current arm range) (default: `8`).
    pub eval_episodes: usize,
}

impl Default for TrainConfig {
    fn default() -> Self {
        Self {
            num_envs: 4096,
            steps_per_env: 24,
            max_iterations: 8000,
            save_interval: 100,
            keep_checkpoints: 5,
            torch_threads: 0,
            torch_interop_threads: 1,
            env_threads: 0,
            device: DeviceChoice::Auto,
            eval_interval: 0,
            eval_episodes: 8,
        }
    }
}

/// Which joints the policy drives.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum ActionJoints {
    /// The 12 leg joints (HOMIE; the waist follows the upper-body targets like the arms).
    Legs,
    /// Legs and the 3 waist joints (15).
    LegsWaist,
    /// All 29 body joints (external whole-body locomotion policies that drive their arms too;
    /// the upper-body curriculum then has no joints to move).
    All,
}

/// The observation a policy was trained with.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum ObsKind {
    /// hexo's frame (`o_t = [c_t, ω_b, g_b, q, q̇, a_{t−1}]` (+ gait clock), see `g1::obs`).
    #[default]
    Hexo,
    /// holosoma's G1 29-DoF locomotion policies (`holosoma-inference` 0.1.3, `loco-g1-29dof`):
    /// terms in alphabetical order — last action (29), base angular velocity × 0.25, commanded
    /// ω_z, commanded (v_x, v_y), cos of the two feet's gait phases, q − q0 (29), q̇ × 0.05 (29),
    /// projected gravity, sin of the phases: 100 values; 1 s gait period, right foot half a
    /// period behind, both at π while standing.
    HolosomaLoco,
}

/// Frame of the angular velocity and projected gravity in the observation.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum ImuFrame {
    /// Pelvis IMU (`LowState_.imu_state`, HOMIE).
    Pelvis,
    /// Torso IMU (`rt/secondary_imu`; the paper's wording "in the torso frame").
    Torso,
}

/// The G1 balance task.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct G1TaskConfig {
    /// Physics step, s (default: `0.005`, HOMIE; the real-robot check uses 0.002).
    pub physics_dt: f64,
    /// Physics steps per policy step (default: `4` → 50 Hz; real-robot check: 10).
    pub decimation: usize,
    /// Episode length, s (default: `20.0`).
    pub episode_s: f64,
    /// Observation layout, scales, noise.
    pub obs: ObsConfig,
    /// Action space.
    pub action: ActionConfig,
    /// Command sampling (walk / stand / squat roles).
    pub commands: CommandConfig,
    /// Upper-body targets and their curriculum.
    pub upper_body: UpperBodyConfig,
    /// Reward scales and parameters.
    pub rewards: RewardConfig,
    /// Fall detection.
    pub termination: TerminationConfig,
    /// Domain randomisation.
    pub domain: DomainConfig,
    /// The robot model the task simulates (default: `"full"`; training configs use
    /// `"training"`: hands welded, feet-only collisions, see `hexo_robot::training`).
    /// Evaluation always runs the full model.
    pub model: hexo_robot::ModelDetail,
    /// The gait clock (observation and contact-schedule rewards).
    pub gait: GaitConfig,
    /// Start each env at a random step of its episode on a reset of the whole batch, so
    /// time-outs do not all fall on the same step (rsl_rl's `init_at_random_ep_len`)
    /// (default: `false`; evaluation turns it off).
    pub random_initial_step: bool,
    /// Penalty weights ramped with episode length.
    pub penalty_curriculum: PenaltyCurriculumConfig,
}

/// The per-foot gait clock: phase `φ ∈ [0, 1)` advancing at `1 / period_s` while a motion is
/// commanded, the right foot `offset` behind the left; a foot's stance is `φ < stance_ratio`.
/// While standing or squatting the clock is held at mid-stance for both feet.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct GaitConfig {
    /// Gait period, s (default: `0.8`, unitree_rl_gym's G1).
    pub period_s: f64,
    /// Phase offset of the right foot (default: `0.5`).
    pub offset: f64,
    /// Stance fraction of the period (default: `0.55`).
    pub stance_ratio: f64,
    /// Swing-foot sole height target of `feet_swing_height`, m (default: `0.08`).
    pub swing_height: f64,
}

impl Default for GaitConfig {
    fn default() -> Self {
        Self {
            period_s: 0.8,
            offset: 0.5,
            stance_ratio: 0.55,
            swing_height: 0.08,
        }
    }
}

/// Negative reward terms weighted by a factor `s ∈ [min_scale, 1]` that grows while episodes
/// last and shrinks when they get short (holosoma's penalty curriculum): checked every
/// `check_steps` policy steps of the batch over the episodes finished since.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct PenaltyCurriculumConfig {
    /// Switch (default: `false`: penalties at full weight).
    pub enabled: bool,
    /// Initial and smallest factor (default: `0.1`).
    pub min_scale: f64,
    /// Factor applied per level up / divided per level down (default: `1.05`).
    pub step: f64,
    /// Level up when the mean finished-episode length exceeds this fraction of the full length
    /// (default: `0.8`).
    pub up_fraction: f64,
    /// Level down when it is below this fraction (default: `0.4`).
    pub down_fraction: f64,
    /// Check period, policy steps of the batch (default: `48`).
    pub check_steps: usize,
}

impl Default for PenaltyCurriculumConfig {
    fn default() -> Self {
        Self {
            enabled: false,
            min_scale: 0.1,
            step: 1.05,
            up_fraction: 0.8,
            down_fraction: 0.4,
            check_steps: 48,
        }
    }
}

impl Default for G1TaskConfig {
    fn default() -> Self {
        Self {
            physics_dt: 0.005,
            decimation: 4,
            episode_s: 20.0,
            obs: ObsConfig::default(),
            action: ActionConfig::default(),
            commands: CommandConfig::default(),
            upper_body: UpperBodyConfig::default(),
            rewards: RewardConfig::default(),
            termination: TerminationConfig::default(),
            domain: DomainConfig::default(),
            model: hexo_robot::ModelDetail::Full,
            gait: GaitConfig::default(),
            random_initial_step: false,
            penalty_curriculum: PenaltyCurriculumConfig::default(),
        }
    }
}

impl G1TaskConfig {
    /// Policy period, s.
    #[must_use]
    pub fn policy_dt(&self) -> f64 {
        self.physics_dt * self.decimation as f64
    }

    /// Policy steps per episode.
    #[must_use]
    #[allow(clippy::cast_possible_truncation, clippy::cast_sign_loss)]
    pub fn max_episode_steps(&self) -> usize {
        (self.episode_s / self.policy_dt()).round().max(1.0) as usize
    }
}

/// Observation layout and scales (`rl-controller.md` §3; training-side scales).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ObsConfig {
    /// Frames stacked in the actor observation, newest first (default: `6`).
    pub history: usize,
    /// Include the lateral velocity command `v_y*` in `c_t` (default: `false`: the paper's
    /// `c_t = [v_x*, ω_z*, h*]`; the exoskeleton data gives no lateral command).
    pub command_vy: bool,
    /// IMU frame for `ω_b` and `g_b` (default: `"pelvis"`).
    pub imu_frame: ImuFrame,
    /// Scale of the linear-velocity commands and of the critic's base velocity (default: `2.0`).
    pub lin_vel_scale: f64,
    /// Scale of the yaw-rate command (default: `0.5`; HOMIE's real deploy uses 0.25 — one
    /// scale for train and deploy: the checkpoint's config is what the runtime reads).
    pub yaw_cmd_scale: f64,
    /// Scale of the height command (default: `1.0`).
    pub height_cmd_scale: f64,
    /// Scale of the angular velocity (default: `0.5`).
    pub ang_vel_scale: f64,
    /// Scale of `q − q0` (default: `1.0`).
    pub dof_pos_scale: f64,
    /// Scale of `q̇` (default: `0.05`).
    pub dof_vel_scale: f64,
    /// Observations are clipped to ±this after scaling (default: `100.0`).
    pub clip: f64,
    /// Add uniform observation noise (actor only; default: `true`).
    pub noise: bool,
    /// Noise half-width on `q`, rad (default: `0.02`).
    pub noise_dof_pos: f64,
    /// Noise half-width on `q̇`, rad/s (default: `2.0`, i.e. 0.1 in observation units).
    pub noise_dof_vel: f64,
    /// Noise half-width on `ω`, rad/s (default: `0.5`).
    pub noise_ang_vel: f64,
    /// Noise half-width on `g_b` (default: `0.05`).
    pub noise_gravity: f64,
    /// Append the gait clock `[sin 2πφ_l, cos 2πφ_l, sin 2πφ_r, cos 2πφ_r]` to each frame
    /// (default: `false`).
    pub gait_clock: bool,
    /// The observation layout (default: `"hexo"`; `"holosoma-loco"` runs holosoma's ONNX
    /// locomotion policies through the same evaluation).
    pub kind: ObsKind,
    /// Normalise actor and critic observations by running mean and standard deviation (kept
    /// in the checkpoint as `obs_norm.*` / `critic_norm.*`, folded into the first layer for
    /// deployment) (default: `false`).
    pub normalize: bool,
}

impl Default for ObsConfig {
    fn default() -> Self {
        Self {
            history: 6,
            command_vy: false,
            imu_frame: ImuFrame::Pelvis,
            lin_vel_scale: 2.0,
            yaw_cmd_scale: 0.5,
            height_cmd_scale: 1.0,
            ang_vel_scale: 0.5,
            dof_pos_scale: 1.0,
            dof_vel_scale: 0.05,
            clip: 100.0,
            noise: true,
            noise_dof_pos: 0.02,
            noise_dof_vel: 2.0,
            noise_ang_vel: 0.5,
            noise_gravity: 0.05,
            gait_clock: false,
            normalize: false,
            kind: ObsKind::Hexo,
        }
    }
}

/// Action space: `q_des = q0 + scale · a` on the driven joints.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ActionConfig {
    /// Joints the policy drives (default: `"legs"`).
    pub joints: ActionJoints,
    /// Action scale, rad per action unit (default: `0.25`; the paper writes `q_des = q0 + a`,
    /// i.e. the scale folded into `a`).
    pub scale: f64,
    /// Actions are clipped to ±this before scaling (default: `100.0`).
    pub clip: f64,
    /// The pose actions are offsets from, SDK order, 29 values (default: empty = the joint
    /// table's `q0`; external policies bring their own).
    pub default_pose: Vec<f64>,
    /// PD stiffness per body joint, SDK order (default: empty = the table's policy gains).
    pub kp: Vec<f64>,
    /// PD damping per body joint, SDK order (default: empty = the table's policy gains).
    pub kd: Vec<f64>,
}

impl ActionConfig {
    /// The action offset pose: [`ActionConfig::default_pose`] or the table's `q0`.
    #[must_use]
    pub fn q0(&self) -> [f64; hexo_robot::NUM_BODY_JOINTS] {
        let mut q = hexo_robot::joints::default_pose();
        if self.default_pose.len() == q.len() {
            q.copy_from_slice(&self.default_pose);
        }
        q
    }
}

impl Default for ActionConfig {
    fn default() -> Self {
        Self {
            joints: ActionJoints::Legs,
            scale: 0.25,
            clip: 100.0,
            default_pose: Vec::new(),
            kp: Vec::new(),
            kd: Vec::new(),
        }
    }
}

/// Command sampling (`rl-controller.md` §5). Each env draws a role at reset and every
/// `resample_s`: squat with probability `squat_fraction`, stand still with `stand_fraction`,
/// walk/turn otherwise — so about a third of the envs squat at any time and roles switch.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct CommandConfig {
    /// Role and command redraw period, s (default: `4.0`).
    pub resample_s: f64,
    /// Enable squatting roles (height commands) (default: `true`).
    pub squatting: bool,
    /// Fraction of squat draws (default: `0.333…`).
    pub squat_fraction: f64,
    /// Fraction of stand-still draws (default: `0.1667`).
    pub stand_fraction: f64,
    /// Forward velocity range when walking, m/s (default: `[-0.6, 1.1]`, a margin around the
    /// evaluated −0.5…1.0).
    pub vx: [f64; 2],
    /// Lateral velocity range when walking, m/s; used only with `obs.command_vy` (default: `[-0.3, 0.3]`).
    pub vy: [f64; 2],
    /// Yaw-rate range when walking, rad/s (default: `[-0.8, 0.8]`).
    pub yaw_rate: [f64; 2],
    /// Pelvis height above the lower sole for walking and standing, m (default: `0.785`, the
    /// G1's natural height at `q0`: 0.786 m placed by forward kinematics, 0.7855 m settled in
    /// MuJoCo; HOMIE's 0.74 is measured to the ankle of its 27-DoF model).
    pub stand_height: f64,
    /// Pelvis height range when squatting, m (default: `[0.30, 0.785]`; evaluated 0.35…0.75).
    pub squat_height: [f64; 2],
}

impl Default for CommandConfig {
    fn default() -> Self {
        Self {
            resample_s: 4.0,
            squatting: true,
            squat_fraction: 1.0 / 3.0,
            stand_fraction: 1.0 / 6.0,
            vx: [-0.6, 1.1],
            vy: [-0.3, 0.3],
            yaw_rate: [-0.8, 0.8],
            stand_height: 0.785,
            squat_height: [0.30, 0.785],
        }
    }
}

/// Upper-body targets and the curriculum ratio `r` (`rl-controller.md` §6).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct UpperBodyConfig {
    /// Grow `r` from `init_ratio` as the policy succeeds; `false` = full range from the start
    /// (default: `true`).
    pub curriculum: bool,
    /// Initial `r` (default: `0.0`).
    pub init_ratio: f64,
    /// Increment of `r` per success (default: `0.05`).
    pub ratio_step: f64,
    /// Success: mean `tracking_x_vel` term value over finished episodes (normalised by the full
    /// episode length) above this fraction of its maximum 1 (default: `0.8`).
    pub success_threshold: f64,
    /// New targets every this many seconds; the applied target moves smoothly to it over the
    /// interval (default: `1.0`).
    pub interval_s: f64,
    /// What counts as success for the curriculum (default: `"tracking"`, HOMIE's).
    pub advance_on: CurriculumSignal,
}

/// The success signal of the upper-body curriculum.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum CurriculumSignal {
    /// Mean `tracking_x_vel` term over finished episodes, normalised by the full episode length
    /// (HOMIE): the ratio waits for velocity tracking.
    Tracking,
    /// Mean finished-episode length over the full length (survival): the arms' range grows as
    /// soon as the robot stays up with them.
    Survival,
}

impl Default for UpperBodyConfig {
    fn default() -> Self {
        Self {
            curriculum: true,
            init_ratio: 0.0,
            ratio_step: 0.05,
            success_threshold: 0.8,
            interval_s: 1.0,
            advance_on: CurriculumSignal::Tracking,
        }
    }
}

/// Reward scales (multiplied by the policy dt, legged_gym convention) and parameters
/// (`rl-controller.md` §7). HOMIE's `contact_momentum` is left out (its definition is not in
/// the reference). Joint penalties apply to the policy-driven joints.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct RewardConfig {
    /// Per-term scales.
    pub scales: RewardScales,
    /// σ of the exponential tracking kernels, (m/s)² (default: `0.25`).
    pub tracking_sigma: f64,
    /// Soft joint-position limit, fraction of the range around its middle (default: `0.975`).
    pub soft_dof_pos_limit: f64,
    /// Soft joint-velocity limit, fraction of the limit (default: `0.8`).
    pub soft_dof_vel_limit: f64,
    /// Soft torque limit, fraction of the effort limit (default: `0.95`).
    pub soft_torque_limit: f64,
    /// Contact force above which `feet_contact_forces` penalises, N (default: `400.0`).
    pub max_contact_force: f64,
    /// Admissible lateral foot distance, m (default: `[0.2, 0.35]`).
    pub feet_distance: [f64; 2],
    /// Admissible lateral knee distance, m (default: `[0.2, 0.35]`).
    pub knee_distance: [f64; 2],
    /// Swing-foot sole height target, m (default: `0.14`).
    pub clearance_target: f64,
    /// Air-time bonus offset, s (default: `0.5`).
    pub air_time_target: f64,
    /// Commands with pelvis height ≥ this count as standing tall; posture terms apply only then
    /// (default: `0.78`, 5 mm below `commands.stand_height`, as HOMIE's 0.735 below 0.74).
    pub tall_height: f64,
    /// Clip the total per-step reward at zero from below (default: `false`).
    pub only_positive: bool,
}

impl Default for RewardConfig {
    fn default() -> Self {
        Self {
            scales: RewardScales::default(),
            tracking_sigma: 0.25,
            soft_dof_pos_limit: 0.975,
            soft_dof_vel_limit: 0.8,
            soft_torque_limit: 0.95,
            max_contact_force: 400.0,
            feet_distance: [0.2, 0.35],
            knee_distance: [0.2, 0.35],
            clearance_target: 0.14,
            air_time_target: 0.5,
            tall_height: 0.78,
            only_positive: false,
        }
    }
}

macro_rules! reward_scales {
    ($( $(#[$doc:meta])* $name:ident = $default:expr ),* $(,)?) => {
        /// Reward-term scales (a scale of 0 switches the term off). Defaults: HOMIE.
        #[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
        #[serde(deny_unknown_fields, default)]
        pub struct RewardScales {
            $( $(#[$doc])* pub $name: f64, )*
        }
        impl Default for RewardScales {
            fn default() -> Self { Self { $( $name: $default, )* } }
        }
        /// Names of the reward terms, in [`RewardScales::as_array`] order.
        pub const REWARD_TERMS: &[&str] = &[ $( stringify!($name), )* ];
        impl RewardScales {
            /// The scales in [`REWARD_TERMS`] order.
            #[must_use]
            pub fn as_array(&self) -> Vec<f64> { vec![ $( self.$name, )* ] }
        }
    };
}

reward_scales! {
    /// `exp(−(v_x* − v_x)²/σ)` (default: `1.5`).
    tracking_x_vel = 1.5,
    /// `exp(−(v_y* − v_y)²/σ)` (default: `1.0`).
    tracking_y_vel = 1.0,
    /// `exp(−(ω_z* − ω_z)²/σ)` (default: `2.0`).
    tracking_ang_vel = 2.0,
    /// `v_z²`, tall only (default: `-0.5`).
    lin_vel_z = -0.5,
    /// `ω_x² + ω_y²` (default: `-0.025`).
    ang_vel_xy = -0.025,
    /// `g_x² + g_y²` of the pelvis (default: `-1.5`).
    orientation = -1.5,
    /// `Σ (a_t − a_{t−1})²` (default: `-0.01`).
    action_rate = -0.01,
    /// `exp(−4 |h − h*|)`, h = pelvis height above the lower sole (default: `2.0`).
    tracking_base_height = 2.0,
    /// `Σ |q − q0|` of hip roll and yaw, tall only (default: `-0.2`).
    deviation_hip_joint = -0.2,
    /// `Σ |q − q0|` of ankle roll and pitch, tall only (default: `-0.5`).
    deviation_ankle_joint = -0.5,
    /// `Σ_knees |(k_norm − 0.5)(h − h*)|`, k_norm = knee angle normalised over its range (default: `-0.75`).
    deviation_knee_joint = -0.75,
    /// `Σ q̈²` (default: `-2.5e-7`).
    dof_acc = -2.5e-7,
    /// `Σ` excess over the soft position limits, rad (default: `-2.0`).
    dof_pos_limits = -2.0,
    /// `Σ (t_air − target)` on touchdown while moving (default: `0.05`).
    feet_air_time = 0.05,
    /// `Σ_swing (z_sole − target)² ‖v_xy‖`, h* ≥ 0.71 only (default: `-0.25`).
    feet_clearance = -0.25,
    /// 1 when the lateral foot distance is inside its band, tall only (default: `0.5`).
    feet_distance_lateral = 0.5,
    /// 1 when the lateral knee distance is inside its band, tall only (default: `1.0`).
    knee_distance_lateral = 1.0,
    /// `Σ_contact ‖(R_sole e_z)_xy‖²` (default: `-2.0`).
    feet_ground_parallel = -2.0,
    /// `(yaw_left − yaw_right)²` of the soles, tall only (default: `-3.0`).
    feet_parallel = -3.0,
    /// `Σ (a_t − 2a_{t−1} + a_{t−2})²` (default: `-0.05`).
    smoothness = -0.05,
    /// `Σ |τ q̇|` (default: `-2e-5`).
    joint_power = -2e-5,
    /// 1 when a foot's horizontal force exceeds 5× its vertical force (default: `-1.5`).
    feet_stumble = -1.5,
    /// `Σ τ²` (default: `-2.5e-6`).
    torques = -2.5e-6,
    /// `Σ q̇²` (default: `-1e-4`).
    dof_vel = -1e-4,
    /// `Σ` excess over the soft velocity limits, clipped to 1 (default: `-2e-3`).
    dof_vel_limits = -2e-3,
    /// `Σ` excess over the soft torque limits, N·m (default: `-0.1`).
    torque_limits = -0.1,
    /// 1 while at least one foot touches the ground (default: `0.75`).
    no_fly = 0.75,
    /// `Σ (q_target − q)²` of the upper-body joints (default: `-0.1`).
    joint_tracking_error = -0.1,
    /// `Σ_contact ‖v_xy‖²` of the soles (default: `-0.25`).
    feet_slip = -0.25,
    /// `Σ max(‖F‖ − max_contact_force, 0)` (default: `-2.5e-4`).
    feet_contact_forces = -2.5e-4,
    /// `Σ` of `q_des` beyond the hard joint limits, rad (default: `-1.0`).
    action_vanish = -1.0,
    /// `Σ |q − q0|` of the legs when commanded to stand still tall (default: `-0.15`).
    stand_still = -0.15,
    /// 1 every step the robot is up (default: `0.0`).
    alive = 0.0,
    /// Feet whose contact matches the gait clock's stance/swing (both in contact while the
    /// clock is held), 0–2 (default: `0.0`; unitree_rl_gym's `contact`).
    contact_schedule = 0.0,
    /// `Σ_swing (z_sole − gait.swing_height)²` of feet out of contact while moving (default:
    /// `0.0`; unitree_rl_gym's `feet_swing_height`).
    feet_swing_height = 0.0,
}

/// Fall detection (`rl-controller.md` §10, plus a pelvis-drop test).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct TerminationConfig {
    /// Fall when `‖g_xy‖` of the pelvis exceeds this (default: `0.8`, ≈ 53°).
    pub max_gravity_xy: f64,
    /// Fall when the torso's `‖g_xy‖` exceeds this (default: `0.9`, ≈ 64°: the waist adds up to
    /// 0.52 rad of pitch on top of the pelvis).
    pub max_torso_gravity_xy: f64,
    /// Fall when the pelvis is lower than this above the floor, m (default: `0.2`, below the
    /// deepest squat command).
    pub min_pelvis_height: f64,
    /// Fall when a non-foot body presses the floor harder than this, N (default: `10.0`).
    pub max_body_contact_force: f64,
}

impl Default for TerminationConfig {
    fn default() -> Self {
        Self {
            max_gravity_xy: 0.8,
            max_torso_gravity_xy: 0.9,
            min_pelvis_height: 0.2,
            max_body_contact_force: 10.0,
        }
    }
}

/// Domain randomisation (`rl-controller.md` §10). Ranges are `[lo, hi]`, uniform.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct DomainConfig {
    /// Master switch (default: `true`; eval in the real-robot setup turns it off).
    pub enabled: bool,
    /// Physical variants of the robot model the simulator builds (friction, restitution,
    /// payloads, CoM shift, link masses drawn once each); every episode picks one at random
    /// (default: `32`; MuJoCo keeps one model copy per variant, shared by all env threads).
    pub physics_variants: usize,
    /// Per-step torque noise, fraction of the effort limit (default: `0.05`).
    pub torque_injection: f64,
    /// Per-episode torque offset, fraction of the effort limit (default: `0.05`).
    pub actuation_offset: f64,
    /// Torso payload, kg (default: `[-5.0, 10.0]`).
    pub payload_kg: [f64; 2],
    /// Payload per hand, kg (default: `[-0.1, 0.3]`).
    pub hand_payload_kg: [f64; 2],
    /// Torso CoM displacement per axis, m (default: `0.1`).
    pub com_displacement: f64,
    /// Link-mass factor (default: `[0.8, 1.2]`).
    pub link_mass_factor: [f64; 2],
    /// Friction coefficient (default: `[0.1, 3.0]`).
    pub friction: [f64; 2],
    /// Restitution (default: `[0.0, 1.0]`).
    pub restitution: [f64; 2],
    /// Kp factor (default: `[0.9, 1.1]`).
    pub kp_factor: [f64; 2],
    /// Kd factor (default: `[0.9, 1.1]`).
    pub kd_factor: [f64; 2],
    /// Initial joint positions: `q0 × U(factor)` (default: `[0.8, 1.2]`).
    pub init_joint_factor: [f64; 2],
    /// Initial joint positions: `+ U(±offset)`, rad (default: `0.1`).
    pub init_joint_offset: f64,
    /// Push period, s; `0` = no pushes (default: `4.0`).
    pub push_interval_s: f64,
    /// Largest horizontal push velocity change, m/s (default: `0.5`).
    pub push_velocity: f64,
    /// Largest action delay, physics steps (default: `3` = decimation − 1).
    pub max_action_delay: usize,
}

impl Default for DomainConfig {
    fn default() -> Self {
        Self {
            enabled: true,
            physics_variants: 32,
            torque_injection: 0.05,
            actuation_offset: 0.05,
            payload_kg: [-5.0, 10.0],
            hand_payload_kg: [-0.1, 0.3],
            com_displacement: 0.1,
            link_mass_factor: [0.8, 1.2],
            friction: [0.1, 3.0],
            restitution: [0.0, 1.0],
            kp_factor: [0.9, 1.1],
            kd_factor: [0.9, 1.1],
            init_joint_factor: [0.8, 1.2],
            init_joint_offset: 0.1,
            push_interval_s: 4.0,
            push_velocity: 0.5,
            max_action_delay: 3,
        }
    }
}

/// The point-mass check task ([`crate::envs::PointMassEnv`]).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct PointMassConfig {
    /// Step, s (default: `0.05`).
    pub dt: f64,
    /// Episode length, steps (default: `100`).
    pub episode_steps: usize,
    /// Velocity command redraw period, steps (default: `25`).
    pub resample_steps: usize,
    /// Largest commanded speed per axis, m/s (default: `1.0`).
    pub max_speed: f64,
    /// Force per action unit, N (mass 1 kg) (default: `4.0`).
    pub force_scale: f64,
    /// Linear drag, 1/s (default: `0.5`).
    pub drag: f64,
    /// Fall (terminate) when the distance from the start exceeds this, m (default: `20.0`).
    pub max_distance: f64,
}

impl Default for PointMassConfig {
    fn default() -> Self {
        Self {
            dt: 0.05,
            episode_steps: 100,
            resample_steps: 25,
            max_speed: 1.0,
            force_scale: 4.0,
            drag: 0.5,
            max_distance: 20.0,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn default_round_trips_through_toml() {
        let cfg = ControllerConfig::default();
        let text = cfg.to_toml_string().unwrap();
        let back = ControllerConfig::from_toml_str(&text, "test").unwrap();
        assert_eq!(cfg, back);
        assert_eq!(REWARD_TERMS.len(), cfg.task.rewards.scales.as_array().len());
        assert_eq!(cfg.task.max_episode_steps(), 1000);
    }

    #[test]
    fn unknown_and_invalid_fields_are_errors_naming_the_file() {
        let err = ControllerConfig::from_toml_str("[ppo]\nclipp = 0.3\n", "my.toml")
            .unwrap_err()
            .to_string();
        assert!(err.contains("my.toml") && err.contains("clipp"), "{err}");
        let err = ControllerConfig::from_toml_str("[task.commands]\nvx = [1.0, -1.0]\n", "b.toml")
            .unwrap_err()
            .to_string();
        assert!(err.contains("task.commands.vx"), "{err}");
        // Partial files fill in defaults.
        let cfg =
            ControllerConfig::from_toml_str("seed = 7\n[train]\nnum_envs = 8\n", "c.toml").unwrap();
        assert_eq!(
            (cfg.seed, cfg.train.num_envs, cfg.train.steps_per_env),
            (7, 8, 24)
        );
    }
}
