//! The trainer of `hexo controller train` on the MuJoCo G1, without the app (no rerun / clap):
//! for machines where only this crate is built. Same config, checkpoints and `train_log.csv`,
//! so `hexo controller train --resume RUN` continues its runs.
//!
//! `cargo run --release -p hexo-control --example train_g1 -- CONFIG.toml RUN_DIR [--resume]`
#![expect(clippy::unwrap_used)] // a thin command-line tool

use std::path::Path;

use hexo_control::ControllerConfig;
use hexo_control::checkpoint::CheckpointDir;
use hexo_control::g1::mujoco::G1Physics;
use hexo_control::learn::Trainer;

fn main() {
    let args: Vec<String> = std::env::args().collect();
    assert!(
        args.len() >= 3,
        "usage: train_g1 CONFIG.toml RUN_DIR [--resume]"
    );
    let out = Path::new(&args[2]);
    let resume = args.iter().any(|a| a == "--resume");
    let cfg = ControllerConfig::load(Path::new(&args[1])).unwrap();
    let phys = G1Physics::load_default(&cfg.task, cfg.seed).unwrap();
    let env = phys
        .vec_env(&cfg.task, cfg.train.num_envs, cfg.train.env_threads)
        .unwrap();
    let mut tr = if resume {
        let ck = CheckpointDir::resolve(out).unwrap();
        Trainer::resume(&cfg, env, &ck.0, Some(out)).unwrap()
    } else {
        Trainer::new(&cfg, env, Some(out)).unwrap()
    };
    let mut check = hexo_control::learn::sim2sim::Sim2Sim::new(&cfg, out).unwrap();
    let last = tr
        .train(|tr, s| {
            if let Some(c) = check.as_mut().filter(|c| c.due(s.iteration)) {
                match c.run(tr, s) {
                    Ok(r) => println!(
                        "{}",
                        hexo_control::learn::sim2sim::summary(s.iteration, s.curriculum_ratio, &r)
                    ),
                    Err(e) => println!("sim-to-sim check failed: {e}"),
                }
            }
            println!(
                "it {:5}  steps {:9}  ret {:8.3}  len {:6.1}  fall {:.2}  r {:.2}  lr {:.1e}  kl {:.4}  collect {:.2} s ({:.0}/s)  learn {:.2} s  ({:.0} env steps/s overall)",
                s.iteration,
                s.env_steps,
                s.mean_return,
                s.mean_length,
                s.fall_fraction,
                s.curriculum_ratio,
                s.update.learning_rate,
                s.update.kl,
                s.collect_s,
                s.collect_fps,
                s.learn_s,
                s.collect_fps * s.collect_s / (s.collect_s + s.learn_s).max(1e-9)
            );
        })
        .unwrap();
    if let Some(c) = last {
        println!("checkpoint {}", c.0.display());
    }
}
