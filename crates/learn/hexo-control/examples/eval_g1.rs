//! `hexo controller eval` without the app (no rerun / clap): a checkpoint on the full G1 model in
//! the default evaluation (pushes, randomisation, full-range arm motion), one JSON line per
//! setting: the goal setting and walking alone (no squats, arms still).
//!
//! `cargo run --release -p hexo-control --example eval_g1 -- CHECKPOINT [EPISODES] [SEED]`
#![expect(clippy::unwrap_used)] // a thin command-line tool

use std::path::Path;

use hexo_control::eval::{EvalConfig, eval_task_config, evaluate};
use hexo_control::g1::mujoco::G1Physics;
use hexo_control::runtime::ActorRuntime;

fn main() {
    let args: Vec<String> = std::env::args().collect();
    assert!(
        args.len() >= 2,
        "usage: eval_g1 CHECKPOINT [EPISODES] [SEED]"
    );
    let episodes: usize = args.get(2).map_or(200, |s| s.parse().unwrap());
    let seed: u64 = args.get(3).map_or(0, |s| s.parse().unwrap());
    let (mut actor, cfg) = ActorRuntime::load(Path::new(&args[1])).unwrap();
    let goal = EvalConfig {
        episodes,
        ..EvalConfig::default()
    };
    let walking = EvalConfig {
        squat: false,
        arm_range: 0.0,
        ..goal.clone()
    };
    for (name, e) in [("goal setting", goal), ("walking alone", walking)] {
        let task = eval_task_config(&cfg.task, &e, false);
        let phys = G1Physics::load_default(&task, cfg.seed).unwrap();
        let mut env = phys.vec_env(&task, episodes.min(50), 0).unwrap();
        let r = evaluate(&mut env, &mut actor, &e, seed).unwrap();
        println!("{}", serde_json::json!({"setting": name, "report": r}));
    }
}
