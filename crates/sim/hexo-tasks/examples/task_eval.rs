//! Evaluates the PlaceToy expert (the library call behind `hexo task eval`), printing a line per
//! trial and the summary as JSON. `cargo run --release -p hexo-tasks --example task_eval -- TRIALS SEED`

use hexo_tasks::Library;
use hexo_tasks::eval::{EvalConfig, evaluate};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let mut args = std::env::args().skip(1);
    let trials: u32 = args.next().map_or(Ok(20), |s| s.parse())?;
    let seed: u64 = args.next().map_or(Ok(0), |s| s.parse())?;
    let cfg = EvalConfig { trials, seed, ..EvalConfig::default() };
    let started = std::time::Instant::now();
    let mut r = evaluate(Library::builtin()?, &cfg)?;
    for t in &r.results {
        println!("{:>4} {:<13} {:<6} {:?} {:.2} s {:?}", t.index, t.object, t.side, t.verdict, t.time_s, t.expert);
    }
    r.results.clear();
    println!("wall {:.1} s", started.elapsed().as_secs_f64());
    println!("{}", serde_json::to_string(&r)?);
    Ok(())
}
