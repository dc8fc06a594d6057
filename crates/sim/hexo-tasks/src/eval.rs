//! Evaluation: trials over seeds, in parallel, with a table of outcomes.
//!
//! Trial `k` of a run with seed `s` draws its episode from `(s, k)` ([`crate::episode_seed`])
//! and runs on its own simulation state, so its outcome depends neither on the other trials nor
//! on the order or thread they run on.

use std::collections::BTreeMap;
use std::time::Instant;

use rayon::prelude::*;

use crate::TaskError;
use crate::desc::{Library, ObjectSet};
use crate::expert::{ExpertConfig, ExpertLog, PlaceExpert};
use crate::robot::{LowerBodyKind, RobotTaskModel, RobotTrial};
use crate::sample::TaskSample;
use crate::stats::wilson95;
use crate::success::Verdict;

/// Which policy acts.
#[derive(Clone, Debug, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Policy {
    /// The scripted expert on privileged state.
    Expert,
}

impl Policy {
    /// Parses a policy name.
    ///
    /// # Errors
    /// [`TaskError::UnknownName`] (checkpoints are not loadable yet).
    pub fn parse(s: &str) -> Result<Self, TaskError> {
        match s {
            "expert" => Ok(Self::Expert),
            _ => Err(TaskError::UnknownName {
                kind: "policy",
                name: s.to_owned(),
                valid: vec!["expert".into()],
            }),
        }
    }
}

/// What to evaluate.
#[derive(Clone, Debug, PartialEq)]
pub struct EvalConfig {
    /// Task name.
    pub task: String,
    /// Object set.
    pub objects: ObjectSet,
    /// Lower body.
    pub lower_body: LowerBodyKind,
    /// Policy.
    pub policy: Policy,
    /// Trials.
    pub trials: u32,
    /// Seed.
    pub seed: u64,
    /// Worker threads (0: all cores).
    pub threads: usize,
    /// The expert's settings.
    pub expert: ExpertConfig,
}

impl Default for EvalConfig {
    fn default() -> Self {
        Self {
            task: "place_toy".into(),
            objects: ObjectSet::Train,
            lower_body: LowerBodyKind::Kinematic,
            policy: Policy::Expert,
            trials: 10,
            seed: 0,
            threads: 0,
            expert: ExpertConfig::default(),
        }
    }
}

/// One trial's outcome.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct TrialResult {
    /// Trial index.
    pub index: u32,
    /// Episode seed.
    pub seed: u64,
    /// Object.
    pub object: String,
    /// Side of the toy.
    pub side: String,
    /// Verdict.
    pub verdict: Verdict,
    /// Time of the verdict (or the time limit), s.
    pub time_s: f64,
    /// What the expert achieved.
    pub expert: ExpertLog,
    /// Bad simulation states (a reset counts the trial as failed).
    pub bad_states: u32,
    /// Wall time, s.
    pub wall_s: f64,
}

/// Phase rates of an evaluation (fractions of trials).
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct PhaseRates {
    /// The toy lifted in the hand.
    pub grasp: f64,
    /// The toy carried over the tray in the hand.
    pub transport: f64,
    /// The hand opened over the tray.
    pub release: f64,
    /// Success.
    pub success: f64,
}

/// The whole evaluation.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct EvalReport {
    /// Task.
    pub task: String,
    /// Policy.
    pub policy: String,
    /// Lower body.
    pub lower_body: String,
    /// Object set.
    pub objects: String,
    /// Scene.
    pub scene: String,
    /// Seed.
    pub seed: u64,
    /// Trials.
    pub trials: u32,
    /// Successes.
    pub successes: u32,
    /// Success rate.
    pub success_rate: f64,
    /// Wilson 95 % interval of the success rate.
    pub ci95: (f64, f64),
    /// Per-phase rates.
    pub phases: PhaseRates,
    /// Trials where the robot fell.
    pub falls: u32,
    /// Mean time to success over the successful trials, s.
    pub mean_time_s: f64,
    /// Success rate per object.
    pub per_object: BTreeMap<String, (u32, u32)>,
    /// Mean grasp attempts per trial.
    pub mean_attempts: f64,
    /// Simulated seconds per wall second per thread.
    pub real_time_factor: f64,
    /// Every trial.
    pub results: Vec<TrialResult>,
}

/// Runs trial `index` of a run seeded `seed` on `model`.
///
/// # Errors
/// [`TaskError`] from the simulation or the expert.
pub fn run_trial(
    model: &RobotTaskModel,
    cfg: &EvalConfig,
    index: u32,
) -> Result<TrialResult, TaskError> {
    let started = Instant::now();
    let objs: Vec<&crate::ObjectDesc> = model.objects.iter().collect();
    let (sample, rng) = TaskSample::draw(&model.task, &model.scene, &objs, cfg.seed, index);
    let lower = cfg.lower_body.build()?;
    let mut trial = RobotTrial::new(model, sample, lower)?;
    let mut expert = PlaceExpert::new(&trial, rng, cfg.expert)?;
    let limit = model.task.time_limit_s;
    let mut verdict = Verdict::Pending;
    while trial.time() < limit {
        let (base, upper) = expert.act(&trial)?;
        verdict = trial.step(&base, &upper)?;
        if verdict != Verdict::Pending {
            break;
        }
    }
    Ok(TrialResult {
        index,
        seed: trial.sample.seed,
        object: trial.sample.object.clone(),
        side: trial.sample.side.name().to_owned(),
        verdict,
        time_s: trial.detector.decided_at.unwrap_or(limit),
        expert: expert.log,
        bad_states: trial.bad_states,
        wall_s: started.elapsed().as_secs_f64(),
    })
}

/// Evaluates `cfg` (builds the model, runs the trials in parallel).
///
/// # Errors
/// [`TaskError`] for bad names, missing robot assets, simulation failures.
pub fn evaluate(lib: &Library, cfg: &EvalConfig) -> Result<EvalReport, TaskError> {
    let model = RobotTaskModel::new(lib, &cfg.task, cfg.objects)?;
    evaluate_on(&model, cfg)
}

/// Evaluates on a built model.
///
/// # Errors
/// As [`evaluate`].
pub fn evaluate_on(model: &RobotTaskModel, cfg: &EvalConfig) -> Result<EvalReport, TaskError> {
    // Fail early on a lower body that cannot be built, and on a task the expert cannot do.
    let lower_name = cfg.lower_body.build()?.name().to_owned();
    if model.task.walk.is_some() {
        return Err(TaskError::Unsupported(format!(
            "the expert of task {} (walk, then place) is not written yet; place_toy works",
            model.task.name
        )));
    }
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(cfg.threads)
        .build()
        .map_err(|e| TaskError::Invalid(format!("thread pool: {e}")))?;
    let results: Vec<TrialResult> = pool.install(|| {
        (0..cfg.trials)
            .into_par_iter()
            .map(|k| run_trial(model, cfg, k))
            .collect::<Result<Vec<_>, _>>()
    })?;
    Ok(summarise(model, cfg, &lower_name, results))
}

fn summarise(
    model: &RobotTaskModel,
    cfg: &EvalConfig,
    lower: &str,
    results: Vec<TrialResult>,
) -> EvalReport {
    let n = u32::try_from(results.len()).unwrap_or(u32::MAX);
    let count = |f: &dyn Fn(&TrialResult) -> bool| {
        u32::try_from(results.iter().filter(|r| f(r)).count()).unwrap_or(0)
    };
    let successes = count(&|r| r.verdict == Verdict::Success);
    let rate = |k: u32| {
        if n == 0 {
            0.0
        } else {
            f64::from(k) / f64::from(n)
        }
    };
    let mut per_object: BTreeMap<String, (u32, u32)> = BTreeMap::new();
    for r in &results {
        let e = per_object.entry(r.object.clone()).or_default();
        e.1 += 1;
        if r.verdict == Verdict::Success {
            e.0 += 1;
        }
    }
    let times: Vec<f64> = results
        .iter()
        .filter(|r| r.verdict == Verdict::Success)
        .map(|r| r.time_s)
        .collect();
    #[allow(clippy::cast_precision_loss)]
    let mean_time_s = if times.is_empty() {
        0.0
    } else {
        times.iter().sum::<f64>() / times.len() as f64
    };
    let sim: f64 = results.iter().map(|r| r.time_s).sum();
    let wall: f64 = results.iter().map(|r| r.wall_s).sum();
    EvalReport {
        task: cfg.task.clone(),
        policy: "expert".into(),
        lower_body: lower.to_owned(),
        objects: format!("{:?}", cfg.objects).to_lowercase(),
        scene: model.scene.name.clone(),
        seed: cfg.seed,
        trials: n,
        successes,
        success_rate: rate(successes),
        ci95: wilson95(successes, n),
        phases: PhaseRates {
            grasp: rate(count(&|r| r.expert.grasped)),
            transport: rate(count(&|r| r.expert.transported)),
            release: rate(count(&|r| r.expert.released)),
            success: rate(successes),
        },
        falls: count(&|r| r.verdict == Verdict::Fallen),
        mean_time_s,
        per_object,
        mean_attempts: if n == 0 {
            0.0
        } else {
            results
                .iter()
                .map(|r| f64::from(r.expert.attempts))
                .sum::<f64>()
                / f64::from(n)
        },
        real_time_factor: if wall > 0.0 { sim / wall } else { 0.0 },
        results,
    }
}
