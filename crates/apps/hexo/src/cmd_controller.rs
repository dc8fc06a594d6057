//! `hexo controller …`: train, evaluate, play and export the RL balance controller.
//!
//! Training needs libtorch (cargo feature `train`); eval, play and export-onnx run the
//! plain-Rust actor and work in every build.

use std::path::{Path, PathBuf};

use anyhow::{Context as _, bail};
use clap::{Subcommand, ValueEnum};
use hexo_control::config::{ControllerConfig, EnvKind};
use hexo_control::env::VecEnv;
use hexo_control::envs::PointMassEnv;
use hexo_control::eval::{EvalConfig, evaluate};
use hexo_control::g1::G1VecEnv;
use hexo_control::g1::mujoco::G1Physics;
use hexo_control::runtime::ActorRuntime;

/// The committed controller (the default `--checkpoint`).
pub const DEFAULT_CHECKPOINT: &str = concat!(
    env!("CARGO_MANIFEST_DIR"),
    "/../../learn/hexo-control/assets/controller"
);

/// `hexo controller` arguments.
#[derive(clap::Args)]
pub struct Args {
    #[command(subcommand)]
    command: Cmd,
}

/// Environment override on the command line.
#[derive(Clone, Copy, ValueEnum)]
enum EnvArg {
    /// The G1 in MuJoCo.
    G1,
    /// The pure-Rust point-mass check task.
    PointMass,
}

#[derive(Subcommand)]
enum Cmd {
    /// Train with PPO; progress live, `train_log.csv` and checkpoints under --out.
    Train {
        /// Config TOML (defaults for missing fields; see hexo_control::config).
        #[arg(long)]
        config: Option<PathBuf>,
        /// Resume from a checkpoint (its directory, or the run directory for the latest one).
        #[arg(long)]
        resume: Option<PathBuf>,
        /// Run directory.
        #[arg(long, default_value = "out/controller")]
        out: PathBuf,
        /// Override train.max_iterations.
        #[arg(long)]
        iterations: Option<usize>,
        /// Override the environment.
        #[arg(long, value_enum)]
        env: Option<EnvArg>,
    },
    /// Evaluate a checkpoint: fall rate and tracking errors over many episodes.
    Eval {
        /// Checkpoint (default: the committed controller).
        #[arg(long)]
        checkpoint: Option<PathBuf>,
        /// An external policy instead: `onnx:PATH` (holosoma's G1 29-DoF locomotion layout),
        /// evaluated with the same commands, pushes and randomisation.
        #[arg(long, value_name = "onnx:PATH")]
        policy: Option<String>,
        /// Evaluate the checkpoint and the holosoma yardsticks (installed by scripts/setup.sh)
        /// side by side, in the goal setting and on walking alone.
        #[arg(long)]
        suite: bool,
        /// Env seed.
        #[arg(long, default_value_t = 0)]
        seed: u64,
        /// Episodes.
        #[arg(long, default_value_t = 200)]
        episodes: usize,
        /// Parallel envs (default: min(episodes, 50)).
        #[arg(long)]
        num_envs: Option<usize>,
        /// The real robot's control setup: PD at 500 Hz, no randomisation, no noise.
        #[arg(long)]
        real_robot_setup: bool,
        /// Upper-body motion range r ∈ [0, 1] (the goals are stated for 1, the full range).
        #[arg(long, default_value_t = 1.0)]
        arm_range: f64,
        /// Print one JSON object.
        #[arg(long)]
        json: bool,
    },
    /// Run a checkpoint in MuJoCo with scripted commands while the arms move; writes a rerun
    /// recording (robot, command tracking curves) and a per-step trace (CSV).
    Play {
        /// Checkpoint (default: the committed controller).
        #[arg(long)]
        checkpoint: Option<PathBuf>,
        /// Command script CSV `t_s,vx,yaw_rate,height` (default: the demo script).
        #[arg(long)]
        commands: Option<PathBuf>,
        /// Seconds to run.
        #[arg(long, default_value_t = 16.0)]
        seconds: f64,
        /// Upper-body motion range r ∈ [0, 1] (the curriculum ratio; 1 = full range).
        #[arg(long, default_value_t = 0.5)]
        arm_range: f64,
        /// Output folder: `play.rrd` (open with `rerun`) and `trace.csv`.
        #[arg(long, default_value = "out/controller_play")]
        out: PathBuf,
    },
    /// Throughput: raw MuJoCo steps vs the G1 env's policy and physics steps on 1 and 2
    /// threads, and the learner's time per iteration (feature `train`).
    Bench {
        /// Config TOML (default: the CPU config).
        #[arg(long)]
        config: Option<PathBuf>,
        /// Parallel envs (default: the config's train.num_envs).
        #[arg(long)]
        num_envs: Option<usize>,
        /// Policy steps per measured block.
        #[arg(long, default_value_t = 50)]
        steps: usize,
        /// Blocks per variant (interleaved; medians reported).
        #[arg(long, default_value_t = 5)]
        blocks: usize,
        /// PPO iterations timed (0 = skip the learner).
        #[arg(long, default_value_t = 3)]
        iterations: usize,
    },
    /// Print the default config (every field, with its default) as TOML, to start a config file.
    DefaultConfig,
    /// Export the actor of a checkpoint to ONNX (input `obs` [batch, obs_dim], output `actions`).
    ExportOnnx {
        /// Checkpoint (default: the committed controller).
        #[arg(long)]
        checkpoint: Option<PathBuf>,
        /// Output file (default: `deploy.onnx` in the checkpoint directory).
        #[arg(long)]
        out: Option<PathBuf>,
    },
}

/// Runs `hexo controller …`.
///
/// # Errors
/// Anything the subcommand reports.
pub fn run(args: Args) -> anyhow::Result<()> {
    match args.command {
        Cmd::Train {
            config,
            resume,
            out,
            iterations,
            env,
        } => train(config.as_deref(), resume.as_deref(), &out, iterations, env),
        Cmd::Eval {
            checkpoint,
            policy,
            suite,
            seed,
            episodes,
            num_envs,
            real_robot_setup,
            arm_range,
            json,
        } => eval(
            &PolicyChoice::new(checkpoint.as_deref(), policy.as_deref())?,
            suite,
            seed,
            episodes,
            num_envs,
            real_robot_setup,
            arm_range,
            json,
        ),
        Cmd::Play {
            checkpoint,
            commands,
            seconds,
            arm_range,
            out,
        } => play(
            checkpoint.as_deref(),
            commands.as_deref(),
            seconds,
            arm_range,
            &out,
        )
        .map(|summary| println!("{summary}")),
        Cmd::Bench {
            config,
            num_envs,
            steps,
            blocks,
            iterations,
        } => bench(config.as_deref(), num_envs, steps, blocks, iterations),
        Cmd::ExportOnnx { checkpoint, out } => export(checkpoint.as_deref(), out.as_deref()),
        Cmd::DefaultConfig => {
            print!("{}", ControllerConfig::default().to_toml_string()?);
            Ok(())
        }
    }
}

fn checkpoint_path(p: Option<&Path>) -> anyhow::Result<PathBuf> {
    let p = p.map_or_else(|| PathBuf::from(DEFAULT_CHECKPOINT), Path::to_path_buf);
    if !p.exists() {
        bail!(
            "no checkpoint at {} (the committed controller lives in assets/controller; pass --checkpoint)",
            p.display()
        );
    }
    Ok(p)
}

/// The MuJoCo models a config needs (`None` for envs without physics).
fn physics_for(cfg: &ControllerConfig) -> anyhow::Result<Option<G1Physics>> {
    match cfg.env {
        EnvKind::G1 => Ok(Some(
            G1Physics::load_default(&cfg.task, cfg.seed).context("building the G1 MuJoCo scene")?,
        )),
        EnvKind::PointMass => Ok(None),
    }
}

/// The environment a config names, over the models of [`physics_for`].
fn make_env<'m>(
    cfg: &ControllerConfig,
    num_envs: usize,
    physics: Option<&'m G1Physics>,
) -> anyhow::Result<Box<dyn VecEnv + 'm>> {
    match (cfg.env, physics) {
        (EnvKind::PointMass, _) => Ok(Box::new(PointMassEnv::new(&cfg.point_mass, num_envs))),
        (EnvKind::G1, Some(p)) => Ok(Box::new(G1VecEnv::new(
            &cfg.task,
            p.sims(num_envs),
            cfg.train.env_threads,
        )?)),
        (EnvKind::G1, None) => bail!("the G1 environment needs its MuJoCo models"),
    }
}

#[cfg(feature = "train")]
fn train(
    config: Option<&Path>,
    resume: Option<&Path>,
    out: &Path,
    iterations: Option<usize>,
    env: Option<EnvArg>,
) -> anyhow::Result<()> {
    use hexo_control::checkpoint::CheckpointDir;
    use hexo_control::learn::Trainer;
    use indicatif::{ProgressBar, ProgressStyle};

    let mut cfg = match (config, resume) {
        (Some(c), _) => ControllerConfig::load(c)?,
        (None, Some(r)) => CheckpointDir::resolve(r)?.load_config()?,
        (None, None) => ControllerConfig::default(),
    };
    if let Some(n) = iterations {
        cfg.train.max_iterations = n;
    }
    if let Some(e) = env {
        cfg.env = match e {
            EnvArg::G1 => EnvKind::G1,
            EnvArg::PointMass => EnvKind::PointMass,
        };
    }
    let physics = physics_for(&cfg)?;
    let vec_env = make_env(&cfg, cfg.train.num_envs, physics.as_ref())?;
    let mut trainer = match resume {
        Some(r) => Trainer::resume(&cfg, vec_env, r, Some(out))?,
        None => Trainer::new(&cfg, vec_env, Some(out))?,
    };
    let start = trainer.state().iteration;
    let pb = ProgressBar::new(cfg.train.max_iterations as u64);
    pb.set_style(
        ProgressStyle::with_template(
            "{spinner} [{elapsed_precise}] {bar:30} {pos}/{len} it  {msg}",
        )
        .unwrap_or_else(|_| ProgressStyle::default_bar()),
    );
    pb.set_position(start as u64);
    // The sim-to-sim check: the current actor on the full robot model every eval_interval.
    let mut sim2sim = hexo_control::learn::sim2sim::Sim2Sim::new(&cfg, out)?;
    let last = trainer.train(|tr, s| {
        if let Some(check) = sim2sim.as_mut().filter(|c| c.due(s.iteration)) {
            match check.run(tr, s) {
                Ok(r) => pb.println(hexo_control::learn::sim2sim::summary(s.iteration, s.curriculum_ratio, &r)),
                Err(e) => pb.println(format!("iteration {}: sim-to-sim check failed: {e:#}", s.iteration)),
            }
        }
        let mut terms: Vec<&(&str, f64)> = s.reward_terms.iter().filter(|(_, v)| v.is_finite()).collect();
        terms.sort_by(|a, b| b.1.abs().total_cmp(&a.1.abs()));
        let top: Vec<String> = terms.iter().take(3).map(|(n, v)| format!("{n} {v:.2}")).collect();
        let total_s = (s.collect_s + s.learn_s).max(1e-9);
        pb.set_message(format!(
            "ret {:.2}  len {:.0}  fall {:.2}  r {:.2}  lr {:.1e}  kl {:.4}  {:.0} env steps/s (learner {:.0} %)  {}",
            s.mean_return,
            s.mean_length,
            s.fall_fraction,
            s.curriculum_ratio,
            s.update.learning_rate,
            s.update.kl,
            s.collect_fps * s.collect_s / total_s,
            100.0 * s.learn_s / total_s,
            top.join(", ")
        ));
        pb.set_position(s.iteration as u64);
        if s.update.nan_skips > 0 {
            pb.println(format!("iteration {}: {} update(s) skipped: non-finite gradients", s.iteration, s.update.nan_skips));
        }
    })?;
    pb.finish();
    if let Some(c) = last {
        println!("checkpoint: {}", c.0.display());
    }
    println!("log: {}", out.join("train_log.csv").display());
    Ok(())
}

#[cfg(not(feature = "train"))]
fn train(
    _: Option<&Path>,
    _: Option<&Path>,
    _: &Path,
    _: Option<usize>,
    _: Option<EnvArg>,
) -> anyhow::Result<()> {
    bail!(
        "this hexo was built without libtorch; rebuild with `cargo build -p hexo --features train` (after scripts/setup.sh)"
    )
}

/// What `hexo controller eval` evaluates.
#[derive(Clone, Debug)]
enum PolicyChoice {
    /// A hexo checkpoint.
    Checkpoint(PathBuf),
    /// An external ONNX policy (holosoma's layout).
    Onnx(PathBuf),
}

impl PolicyChoice {
    fn new(checkpoint: Option<&Path>, policy: Option<&str>) -> anyhow::Result<Self> {
        match (checkpoint, policy) {
            (Some(_), Some(_)) => bail!("give --checkpoint or --policy, not both"),
            (_, Some(p)) => match p.strip_prefix("onnx:") {
                Some(path) => Ok(Self::Onnx(PathBuf::from(path))),
                None => Ok(Self::Checkpoint(checkpoint_path(Some(Path::new(p)))?)),
            },
            (c, None) => Ok(Self::Checkpoint(checkpoint_path(c)?)),
        }
    }

    fn label(&self) -> String {
        match self {
            Self::Checkpoint(p) => format!("hexo {}", p.display()),
            Self::Onnx(p) => format!(
                "onnx {}",
                p.file_name().map_or_else(
                    || p.display().to_string(),
                    |f| f.to_string_lossy().into_owned()
                )
            ),
        }
    }
}

/// Where `scripts/setup.sh` puts holosoma's G1 locomotion policies.
fn holosoma_policies() -> Vec<PathBuf> {
    let deps = std::env::var_os("HEXO_DEPS").map_or_else(
        || PathBuf::from(concat!(env!("CARGO_MANIFEST_DIR"), "/../../../.deps")),
        PathBuf::from,
    );
    ["ppo_g1_29dof.onnx", "fastsac_g1_29dof.onnx"]
        .iter()
        .map(|f| deps.join("holosoma").join(f))
        .collect()
}

/// Evaluates one policy. The task config (randomisation, noise) is the checkpoint's, and for an
/// external policy that of `base` (the checkpoint it is compared with; the committed
/// controller when alone), turned into the evaluation config.
fn eval_one(
    choice: &PolicyChoice,
    base: &Path,
    ecfg: &EvalConfig,
    seed: u64,
    n: usize,
    real_robot_setup: bool,
) -> anyhow::Result<hexo_control::eval::EvalReport> {
    match choice {
        PolicyChoice::Checkpoint(ck) => {
            let (mut actor, mut cfg) =
                ActorRuntime::load(ck).with_context(|| format!("loading {}", ck.display()))?;
            cfg.task = hexo_control::eval::eval_task_config(&cfg.task, ecfg, real_robot_setup);
            let physics = physics_for(&cfg)?;
            let mut env = make_env(&cfg, n, physics.as_ref())?;
            Ok(evaluate(&mut env, &mut actor, ecfg, seed)?)
        }
        PolicyChoice::Onnx(path) => {
            use hexo_control::external::{ExternalLayout, OnnxPolicy};
            let mut policy = OnnxPolicy::load(path).with_context(|| {
                format!("loading {} (holosoma's policies: scripts/setup.sh installs them under .deps/holosoma)", path.display())
            })?;
            let (_, mut cfg) =
                ActorRuntime::load(base).with_context(|| format!("loading {}", base.display()))?;
            let task = hexo_control::eval::eval_task_config(&cfg.task, ecfg, real_robot_setup);
            cfg.task = policy.task_config(ExternalLayout::HolosomaLoco, &task)?;
            let physics = physics_for(&cfg)?;
            let mut env = make_env(&cfg, n, physics.as_ref())?;
            Ok(evaluate(&mut env, &mut policy, ecfg, seed)?)
        }
    }
}

fn report_line(r: &hexo_control::eval::EvalReport) -> String {
    let f = |v: Option<f64>| v.map_or_else(|| "n/a".to_owned(), |x| format!("{x:.4}"));
    format!(
        "{} episodes: {} falls ({:.2} %), {} diverged; vx RMSE {} m/s, yaw-rate RMSE {} rad/s, height RMSE {} m (squat {})",
        r.episodes,
        r.falls,
        100.0 * r.fall_rate,
        r.diverged,
        f(r.vx_rmse),
        f(r.yaw_rate_rmse),
        f(r.height_rmse),
        f(r.squat_height_rmse)
    )
}

#[allow(clippy::too_many_arguments)]
fn eval(
    choice: &PolicyChoice,
    suite: bool,
    seed: u64,
    episodes: usize,
    num_envs: Option<usize>,
    real_robot_setup: bool,
    arm_range: f64,
    json: bool,
) -> anyhow::Result<()> {
    let ecfg = EvalConfig {
        episodes,
        arm_range,
        ..EvalConfig::default()
    };
    let n = num_envs.unwrap_or(episodes.min(50)).max(1);
    let base = match choice {
        PolicyChoice::Checkpoint(p) => p.clone(),
        PolicyChoice::Onnx(_) => PathBuf::from(DEFAULT_CHECKPOINT),
    };
    if !suite {
        let report = eval_one(choice, &base, &ecfg, seed, n, real_robot_setup)?;
        if json {
            println!("{}", serde_json::to_string(&report)?);
        } else {
            println!("{}", report_line(&report));
        }
        return Ok(());
    }
    // The suite: the policy and the yardsticks, each in the goal setting and on walking alone
    // (no squats, arms still), same seeds.
    let mut policies = vec![choice.clone()];
    for p in holosoma_policies() {
        if p.exists() {
            policies.push(PolicyChoice::Onnx(p));
        } else {
            bail!(
                "{} is missing: scripts/setup.sh installs holosoma's policies (PyPI holosoma-inference)",
                p.display()
            );
        }
    }
    let walking = EvalConfig {
        squat: false,
        arm_range: 0.0,
        ..ecfg.clone()
    };
    let mut rows = Vec::new();
    for p in &policies {
        for (setting, e) in [("goal setting", &ecfg), ("walking alone", &walking)] {
            let r = eval_one(p, &base, e, seed, n, real_robot_setup)?;
            if !json {
                println!("{:<45} {:<14} {}", p.label(), setting, report_line(&r));
            }
            rows.push(serde_json::json!({"policy": p.label(), "setting": setting, "report": r}));
        }
    }
    if json {
        println!("{}", serde_json::Value::Array(rows));
    }
    Ok(())
}

/// `hexo controller play`: returns the summary line.
fn play(
    checkpoint: Option<&Path>,
    commands: Option<&Path>,
    seconds: f64,
    arm_range: f64,
    out: &Path,
) -> anyhow::Result<String> {
    let ck = checkpoint_path(checkpoint)?;
    let (mut actor, mut cfg) =
        ActorRuntime::load(&ck).with_context(|| format!("loading {}", ck.display()))?;
    let script = match commands {
        Some(p) => {
            let text =
                std::fs::read_to_string(p).with_context(|| format!("reading {}", p.display()))?;
            hexo_control::play::parse_command_script(
                &text,
                &p.display().to_string(),
                cfg.task.commands.stand_height,
            )?
        }
        None => hexo_control::play::demo_script(cfg.task.commands.stand_height),
    };
    if cfg.env != EnvKind::G1 {
        bail!(
            "play runs the G1 controller; {} is a {:?} checkpoint",
            ck.display(),
            cfg.env
        );
    }
    // The nominal robot: no randomisation, pushes or observation noise.
    cfg.task.domain.enabled = false;
    cfg.task.obs.noise = false;
    cfg.task.upper_body.curriculum = false;
    std::fs::create_dir_all(out).with_context(|| format!("creating {}", out.display()))?;
    let rrd = out.join("play.rrd");
    let csv = out.join("trace.csv");
    let physics = G1Physics::load_default(&cfg.task, cfg.seed)?;
    let mut env = physics.vec_env(&cfg.task, 1, 1)?;
    env.set_task_state(hexo_control::env::TaskState {
        curriculum_ratio: arm_range.clamp(0.0, 1.0),
        common_step: 0,
        penalty_scale: 1.0,
    });
    // The recording shows the robot with its render meshes: a second model of the same scene.
    let desc = hexo_robot::RobotDescription::load(&hexo_robot::default_assets_dir())?;
    let view_model = hexo_sim::SimModel::robot(
        &desc,
        &hexo_control::g1::mujoco::scene_config(&cfg.task, hexo_robot::RenderMeshes::Decimated),
    )?;
    let mut view = hexo_sim::SimData::new(&view_model);
    let rec = hexo_viz::save_to("hexo_controller_play", &rrd)?;
    rec.log_static("world", &rerun::ViewCoordinates::RIGHT_HAND_Z_UP())?;
    let scene = hexo_viz::SceneLogger::new(&rec, &view_model, "world/robot", &[2])?;
    let played = hexo_control::play::play_g1(
        &mut env,
        &mut actor,
        &script,
        seconds,
        0,
        |t, s, env| -> anyhow::Result<()> {
            rec.set_duration_secs("sim_time", t);
            if let Some(sim) = env.sims().next() {
                let qpos = sim.data.mj.qpos();
                view.mj.qpos_mut().copy_from_slice(qpos);
                view.mj.forward_kinematics();
                scene.log_poses(&rec, &view)?;
            }
            for (name, cmd, meas) in [
                ("vx", s.vx_cmd, s.vx),
                ("yaw_rate", s.yaw_rate_cmd, s.yaw_rate),
                ("height", s.height_cmd, s.height),
            ] {
                hexo_viz::log_scalar(&rec, &format!("tracking/{name}/command"), f64::from(cmd))?;
                hexo_viz::log_scalar(&rec, &format!("tracking/{name}/measured"), f64::from(meas))?;
            }
            Ok(())
        },
    )?;
    rec.flush_blocking().ok();
    hexo_control::play::write_trace_csv(&csv, &played.trace)?;
    let summary = hexo_control::play::summarise(&played.trace, cfg.task.policy_dt(), 1.0);
    Ok(format!(
        "{seconds} s in MuJoCo ({} scripted commands, arm motion r = {arm_range:.2}): {summary}, {} falls → {} (rerun), {}",
        script.len(),
        played.falls,
        rrd.display(),
        csv.display()
    ))
}

/// The `hexo demo` segment: the committed controller stands, walks a few steps, turns and
/// squats while the arms move (the default play script, 16 s); writes `controller/play.rrd`
/// and `controller/trace.csv` under `out` and returns a summary line.
///
/// # Errors
/// A missing controller or robot model, MuJoCo or recording errors.
pub fn demo_segment(out: &Path) -> anyhow::Result<String> {
    let dir = out.join("controller");
    let line = play(None, None, 16.0, 0.5, &dir)?;
    Ok(format!("controller: {line}"))
}

fn median(v: &mut [f64]) -> f64 {
    v.sort_by(f64::total_cmp);
    v.get(v.len() / 2).copied().unwrap_or(f64::NAN)
}

/// The CPU training config shipped with the crate.
const CPU_CONFIG: &str = include_str!("../../../learn/hexo-control/configs/g1_cpu.toml");

/// `hexo controller bench`.
#[allow(clippy::cast_precision_loss, clippy::too_many_lines)]
fn bench(
    config: Option<&Path>,
    num_envs: Option<usize>,
    steps: usize,
    blocks: usize,
    iterations: usize,
) -> anyhow::Result<()> {
    use hexo_control::g1::G1Sim as _;
    use std::time::Instant;
    let mut cfg = match config {
        Some(c) => ControllerConfig::load(c)?,
        None => ControllerConfig::from_toml_str(CPU_CONFIG, "configs/g1_cpu.toml")?,
    };
    cfg.env = EnvKind::G1;
    let n = num_envs.unwrap_or(cfg.train.num_envs).max(1);
    let task = &cfg.task;
    let dec = task.decimation;
    let physics = G1Physics::load_default(task, cfg.seed)?;
    let cores = std::thread::available_parallelism().map_or(1, std::num::NonZero::get);
    println!(
        "G1 env bench: {n} envs, {steps} policy steps × {dec} physics steps of {} ms per block, {blocks} blocks, {cores} cores; model copy {:.2} MB × {} physics variants",
        task.physics_dt * 1e3,
        physics.model_bytes() as f64 / 1e6,
        physics.num_variants()
    );
    // Baseline: the backend alone (PD at q0 on one simulation, no task logic), one thread, on
    // the config's model and on the full model (fingers, every collision geom) beside it.
    let mut full_task = task.clone();
    full_task.model = hexo_robot::ModelDetail::Full;
    let full = G1Physics::load_default(&full_task, cfg.seed)?;
    let mut raw = hexo_control::g1::mujoco::MujocoG1::new(&physics);
    let mut raw_full = hexo_control::g1::mujoco::MujocoG1::new(&full);
    let q0 = hexo_robot::joints::default_pose();
    for r in [&mut raw, &mut raw_full] {
        r.reset(
            &hexo_control::g1::InitialState { q: q0, yaw: 0.0 },
            &hexo_control::g1::DomainSample::nominal(),
        )?;
    }
    let gains = hexo_control::g1::pd::PdGains::from_table();
    let mut st = hexo_control::g1::RobotState::standing(0.75);
    let mut tau = [0.0; hexo_robot::NUM_BODY_JOINTS];
    let mut envs = Vec::new();
    for threads in [1usize, 2] {
        let mut e = physics.vec_env(task, n, threads)?;
        let obs = e.reset(cfg.seed)?;
        envs.push((threads, e, obs));
    }
    let na = envs[0].1.spec().action_dim;
    let mut lcg = 0x2545_F491_4F6C_DD1D_u64;
    let mut noise = move || {
        lcg = lcg
            .wrapping_mul(6_364_136_223_846_793_005)
            .wrapping_add(1_442_695_040_888_963_407);
        ((lcg >> 40) as f32 / (1u64 << 24) as f32 - 0.5) * 0.6
    };
    let mut raw_rate = Vec::new();
    let mut full_rate = Vec::new();
    let mut rates: Vec<Vec<f64>> = vec![Vec::new(); envs.len()];
    let mut actions = vec![0.0f32; n * na];
    for _ in 0..blocks {
        let k = steps * dec * 4;
        for (sim, out) in [(&mut raw, &mut raw_rate), (&mut raw_full, &mut full_rate)] {
            let t = Instant::now();
            for _ in 0..k {
                sim.read_state(&mut st);
                hexo_control::g1::pd::pd_torques(&gains, &q0, &st.q, &st.qd, &mut tau);
                if sim.step(&tau, &q0).is_err() {
                    sim.reset(
                        &hexo_control::g1::InitialState { q: q0, yaw: 0.0 },
                        &hexo_control::g1::DomainSample::nominal(),
                    )?;
                }
            }
            out.push(k as f64 / t.elapsed().as_secs_f64());
        }
        for (slot, (_, e, _)) in rates.iter_mut().zip(envs.iter_mut()) {
            let t = Instant::now();
            for _ in 0..steps {
                actions.iter_mut().for_each(|a| *a = noise());
                e.step(&actions)?;
            }
            slot.push((n * steps) as f64 / t.elapsed().as_secs_f64());
        }
    }
    let raw_med = median(&mut raw_rate);
    let full_med = median(&mut full_rate);
    println!(
        "  backend alone, full model (baseline): {:>9.0} physics steps/s  ({:.1} µs/step)",
        full_med,
        1e6 / full_med
    );
    println!(
        "  backend alone ({:?} model, 1 thread, PD at q0): {:>9.0} physics steps/s  ({:.1} µs/step, {:.2}× the full model)",
        task.model,
        raw_med,
        1e6 / raw_med,
        raw_med / full_med
    );
    let mut one = f64::NAN;
    for ((threads, _, _), r) in envs.iter().zip(rates.iter_mut()) {
        let m = median(r);
        if *threads == 1 {
            one = m;
        }
        println!(
            "  G1 env, {threads} thread(s):              {:>9.0} physics steps/s = {:>7.0} policy steps/s  ({:.2}× backend alone, {:.2}× 1 thread)",
            m * dec as f64,
            m,
            m * dec as f64 / raw_med,
            m / one
        );
    }
    drop(envs);
    #[cfg(feature = "train")]
    if iterations > 0 {
        let e = make_env(&cfg, n, Some(&physics))?;
        let mut tr = hexo_control::learn::Trainer::new(&cfg, e, None)?;
        let (mut c, mut l) = (Vec::new(), Vec::new());
        for _ in 0..iterations {
            let s = tr.iterate()?;
            c.push(s.collect_s);
            l.push(s.learn_s);
        }
        let (cm, lm) = (median(&mut c), median(&mut l));
        let per_it = (n * cfg.train.steps_per_env) as f64;
        println!(
            "  PPO iteration ({n} envs × {} steps = {per_it} transitions, torch threads {}, env threads {}): collect {cm:.2} s ({:.0} policy steps/s incl. the actor), learn {lm:.2} s ⇒ {:.0} policy steps/s overall",
            cfg.train.steps_per_env,
            cfg.train.torch_threads,
            cfg.train.env_threads,
            per_it / cm,
            per_it / (cm + lm)
        );
    }
    #[cfg(not(feature = "train"))]
    if iterations > 0 {
        println!("  learner: not timed (built without the `train` feature)");
    }
    Ok(())
}

fn export(checkpoint: Option<&Path>, out: Option<&Path>) -> anyhow::Result<()> {
    let ck = checkpoint_path(checkpoint)?;
    let dir = hexo_control::checkpoint::CheckpointDir::resolve(&ck)?;
    let (actor, cfg) = ActorRuntime::load(&dir.0)?;
    let out = out.map_or_else(|| dir.0.join("deploy.onnx"), Path::to_path_buf);
    hexo_control::onnx::export_actor(&actor.mlp, Some(&cfg), &out)?;
    println!(
        "{} ({} → {}) → {}",
        dir.0.display(),
        actor.mlp.in_dim(),
        actor.mlp.out_dim(),
        out.display()
    );
    Ok(())
}
