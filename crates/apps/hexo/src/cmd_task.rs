//! `hexo task`: the paper's tasks on the simulated G1 (hexo-tasks): evaluate a policy over
//! seeds, list the tasks, scenes and objects.

use std::path::PathBuf;
use std::time::Instant;

use anyhow::{Context as _, bail};
use hexo_tasks::Library;
use hexo_tasks::desc::ObjectSet;
use hexo_tasks::eval::{EvalConfig, EvalReport, Policy, evaluate};
use hexo_tasks::robot::LowerBodyKind;
use hexo_tasks::success::Verdict;

/// `hexo task …`.
#[derive(clap::Args, Debug)]
pub struct Args {
    #[command(subcommand)]
    cmd: Cmd,
}

#[derive(clap::Subcommand, Debug)]
enum Cmd {
    /// Run trials of a task with a policy and report the success rate (Wilson 95 % interval),
    /// per-phase rates, falls and times. Trial k draws its episode from (seed, k), so results do
    /// not depend on how many threads run or in which order.
    Eval(EvalArgs),
    /// List the tasks, scenes and objects (the TOML descriptions).
    List,
}

/// Arguments of `hexo task eval`.
#[derive(clap::Args, Debug)]
pub struct EvalArgs {
    /// Task (see `hexo task list`).
    #[arg(long, default_value = "place_toy")]
    task: String,
    /// Policy: `expert` (the scripted expert on privileged state).
    #[arg(long, default_value = "expert")]
    policy: String,
    /// Number of trials.
    #[arg(long, default_value_t = 20)]
    trials: u32,
    /// Seed: trial k is episode (seed, k).
    #[arg(long, default_value_t = 0)]
    seed: u64,
    /// Object set: train (the demonstrations' objects) or unseen.
    #[arg(long, default_value = "train")]
    objects: String,
    /// Scene set: train (the demonstrations' room) or unseen.
    #[arg(long, default_value = "train")]
    scene: String,
    /// Lower body: kinematic (the pelvis follows the command exactly) or controller.
    #[arg(long, default_value = "kinematic")]
    lower_body: String,
    /// Worker threads (0: all cores).
    #[arg(long, default_value_t = 0)]
    threads: usize,
    /// Also write the report (every trial) as JSON here.
    #[arg(long)]
    out: Option<PathBuf>,
    /// Print the summary as one JSON object on the last line.
    #[arg(long)]
    json: bool,
}

/// Runs `hexo task`.
///
/// # Errors
/// Bad names (the message lists the valid ones), missing robot assets, simulation failures.
pub fn run(args: Args) -> anyhow::Result<()> {
    let lib = Library::builtin()?;
    match args.cmd {
        Cmd::List => {
            for t in lib.tasks.values() {
                println!(
                    "task   {:<16} scene {:<12} objects train [{}] unseen [{}]  \"{}\"",
                    t.name,
                    t.scene,
                    t.objects.train.join(", "),
                    t.objects.unseen.join(", "),
                    t.instruction
                );
            }
            for s in lib.scenes.values() {
                println!("scene  {:<16} {}", s.name, s.description);
            }
            for o in lib.objects.values() {
                println!(
                    "object {:<16} {:.0} g  {}",
                    o.name,
                    o.mass * 1e3,
                    o.description
                );
            }
            Ok(())
        }
        Cmd::Eval(a) => eval(lib, &a),
    }
}

fn eval(lib: &Library, a: &EvalArgs) -> anyhow::Result<()> {
    lib.task(&a.task)?;
    let policy = Policy::parse(&a.policy)?;
    let objects = ObjectSet::parse(&a.objects)?;
    if a.scene != "train" {
        bail!(
            "unknown scene set '{}' (valid: train; task {} has no unseen scene yet)",
            a.scene,
            a.task
        );
    }
    let lower_body = LowerBodyKind::parse(&a.lower_body)?;
    if a.trials == 0 {
        bail!("--trials must be at least 1");
    }
    let cfg = EvalConfig {
        task: a.task.clone(),
        objects,
        lower_body,
        policy,
        trials: a.trials,
        seed: a.seed,
        threads: a.threads,
        ..EvalConfig::default()
    };
    let started = Instant::now();
    let report = evaluate(lib, &cfg).context("evaluation")?;
    let wall = started.elapsed().as_secs_f64();
    print_table(&report);
    println!(
        "{}/{} succeeded ({:.1} %, 95 % CI {:.1}–{:.1} %), falls {}, mean time {:.2} s; {:.1} s wall, {:.1}× real time per thread",
        report.successes,
        report.trials,
        100.0 * report.success_rate,
        100.0 * report.ci95.0,
        100.0 * report.ci95.1,
        report.falls,
        report.mean_time_s,
        wall,
        report.real_time_factor
    );
    if let Some(out) = &a.out {
        std::fs::write(out, serde_json::to_string_pretty(&report)?)
            .with_context(|| format!("writing {}", out.display()))?;
    }
    if a.json {
        let mut summary = serde_json::to_value(&report)?;
        if let Some(o) = summary.as_object_mut() {
            o.remove("results");
            o.insert(
                "ci95".into(),
                serde_json::json!([report.ci95.0, report.ci95.1]),
            );
            o.insert("wall_s".into(), serde_json::json!(wall));
        }
        println!("{}", serde_json::to_string(&summary)?);
    }
    Ok(())
}

fn print_table(r: &EvalReport) {
    println!(
        "task {} · policy {} · lower body {} · objects {} · scene {} · seed {}",
        r.task, r.policy, r.lower_body, r.objects, r.scene, r.seed
    );
    println!(
        "{:>4} {:<13} {:<6} {:<8} {:>7} {:>8} {:>7} {:>7}",
        "#", "object", "side", "verdict", "time s", "attempts", "grasped", "wall s"
    );
    for t in &r.results {
        let v = match t.verdict {
            Verdict::Success => "success",
            Verdict::Pending => "fail",
            Verdict::Fallen => "fallen",
        };
        println!(
            "{:>4} {:<13} {:<6} {:<8} {:>7.2} {:>8} {:>7} {:>7.2}",
            t.index, t.object, t.side, v, t.time_s, t.expert.attempts, t.expert.grasped, t.wall_s
        );
    }
    println!(
        "phases: grasp {:.1} %, transport {:.1} %, release {:.1} %, success {:.1} %",
        100.0 * r.phases.grasp,
        100.0 * r.phases.transport,
        100.0 * r.phases.release,
        100.0 * r.phases.success
    );
    for (o, (s, n)) in &r.per_object {
        println!("  {o:<13} {s}/{n}");
    }
}
