//! The sim-to-sim check of a training run: every `train.eval_interval` iterations the current
//! actor is evaluated on the **full** robot model (fingers, every collision geom; the policy
//! trains on the simplified training model) with pushes and the arm range the curriculum has
//! reached, and the figures are appended to `eval_log.csv` in the run directory.

use std::io::Write as _;
use std::path::{Path, PathBuf};

use super::{IterationStats, Trainer};
use crate::ControlError;
use crate::config::{ControllerConfig, EnvKind};
use crate::env::VecEnv;
use crate::eval::{EvalConfig, EvalReport, eval_task_config, evaluate};
use crate::g1::G1VecEnv;
use crate::g1::mujoco::G1Physics;

/// The periodic evaluation (see the module docs).
pub struct Sim2Sim {
    interval: usize,
    ecfg: EvalConfig,
    cfg: ControllerConfig,
    physics: G1Physics,
    log: std::fs::File,
    path: PathBuf,
}

impl std::fmt::Debug for Sim2Sim {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Sim2Sim")
            .field("interval", &self.interval)
            .field("path", &self.path)
            .finish_non_exhaustive()
    }
}

/// Header of `eval_log.csv`.
pub const EVAL_LOG_HEADER: &str = "iteration,env_steps,arm_range,episodes,fall_rate,mean_length,vx_rmse,yaw_rate_rmse,height_rmse,squat_height_rmse";

impl Sim2Sim {
    /// The check for a run (`None` when `train.eval_interval` is 0 or the env is not the G1).
    ///
    /// # Errors
    /// Scene and I/O errors.
    pub fn new(cfg: &ControllerConfig, run_dir: &Path) -> Result<Option<Self>, ControlError> {
        if cfg.train.eval_interval == 0 || cfg.env != EnvKind::G1 {
            return Ok(None);
        }
        let ecfg = EvalConfig {
            episodes: cfg.train.eval_episodes.max(1),
            ..EvalConfig::default()
        };
        let mut full = cfg.clone();
        full.task = eval_task_config(&cfg.task, &ecfg, false);
        let physics = G1Physics::load_default(&full.task, cfg.seed ^ 0xE7A1)?;
        std::fs::create_dir_all(run_dir).map_err(|e| ControlError::io(run_dir, e))?;
        let path = run_dir.join("eval_log.csv");
        let fresh = !path.exists();
        let mut log = std::fs::OpenOptions::new()
            .create(true)
            .append(true)
            .open(&path)
            .map_err(|e| ControlError::io(&path, e))?;
        if fresh {
            writeln!(log, "{EVAL_LOG_HEADER}").map_err(|e| ControlError::io(&path, e))?;
        }
        Ok(Some(Self {
            interval: cfg.train.eval_interval,
            ecfg,
            cfg: full,
            physics,
            log,
            path,
        }))
    }

    /// Is a check due after this iteration?
    #[must_use]
    pub fn due(&self, iteration: usize) -> bool {
        iteration.is_multiple_of(self.interval.max(1))
    }

    /// Runs the check for the trainer's current actor and logs it.
    ///
    /// # Errors
    /// Env, runtime and I/O errors.
    pub fn run<E: VecEnv>(
        &mut self,
        tr: &Trainer<E>,
        s: &IterationStats,
    ) -> Result<EvalReport, ControlError> {
        let mut actor = tr.actor_runtime()?;
        let ecfg = EvalConfig {
            arm_range: s.curriculum_ratio,
            ..self.ecfg.clone()
        };
        let mut env = G1VecEnv::new(
            &self.cfg.task,
            self.physics.sims(ecfg.episodes),
            self.cfg.train.env_threads,
        )?;
        let r = evaluate(&mut env, &mut actor, &ecfg, s.iteration as u64)?;
        let f = |v: Option<f64>| v.map_or_else(|| "nan".to_owned(), |x| format!("{x:.4}"));
        writeln!(
            self.log,
            "{},{},{:.2},{},{:.4},{:.1},{},{},{},{}",
            s.iteration,
            s.env_steps,
            ecfg.arm_range,
            r.episodes,
            r.fall_rate,
            r.mean_length,
            f(r.vx_rmse),
            f(r.yaw_rate_rmse),
            f(r.height_rmse),
            f(r.squat_height_rmse)
        )
        .map_err(|e| ControlError::io(&self.path, e))?;
        Ok(r)
    }
}

/// One line for a progress display.
#[must_use]
pub fn summary(iteration: usize, arm_range: f64, r: &EvalReport) -> String {
    let f = |v: Option<f64>| v.map_or_else(|| "n/a".to_owned(), |x| format!("{x:.3}"));
    format!(
        "iteration {iteration} full model ({} episodes, r {arm_range:.2}): falls {:.0} %, vx RMSE {} m/s, yaw RMSE {} rad/s, height RMSE {} m",
        r.episodes,
        100.0 * r.fall_rate,
        f(r.vx_rmse),
        f(r.yaw_rate_rmse),
        f(r.height_rmse)
    )
}
