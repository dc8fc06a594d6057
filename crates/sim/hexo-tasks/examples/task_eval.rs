//! Evaluates the PlaceToy expert (the library call behind `hexo task eval`), printing a line per
//! trial and the summary as JSON. `cargo run --release -p hexo-tasks --example task_eval -- TRIALS SEED`

use hexo_tasks::Library;
use hexo_tasks::eval::{EvalConfig, evaluate};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let mut args = std::env::args().skip(1);
    let trials: u32 = args.next().map_or(Ok(20), |s| s.parse())?;
    let seed: u64 = args.next().map_or(Ok(0), |s| s.parse())?;
    let mut cfg = EvalConfig {
        trials,
        seed,
        ..EvalConfig::default()
    };
    // Tuning: HEXO_EXPERT="x y z roll_deg pitch_deg" overrides the grasp geometry.
    if let Ok(v) = std::env::var("HEXO_EXPERT") {
        let n: Vec<f64> = v
            .split_whitespace()
            .map(str::parse)
            .collect::<Result<_, _>>()?;
        if let [x, y, z, r, p] = n[..] {
            cfg.expert.object_in_hand = [x, y, z];
            cfg.expert.palm_roll = r.to_radians();
            cfg.expert.finger_pitch = p.to_radians();
        }
    }
    let started = std::time::Instant::now();
    let mut r = evaluate(Library::builtin()?, &cfg)?;
    for t in &r.results {
        println!(
            "{:>4} {:<13} {:<6} {:?} {:.2} s {:?}",
            t.index, t.object, t.side, t.verdict, t.time_s, t.expert
        );
    }
    r.results.clear();
    println!("wall {:.1} s", started.elapsed().as_secs_f64());
    println!("{}", serde_json::to_string(&r)?);
    Ok(())
}
