//! Diagnostics of the G1 env for a config: four envs under a zero policy (PD at `q0`), every
//! 10 policy steps and at each episode end the pelvis height, tilts, floor forces and the fall
//! reason, plus the largest observation entries (scaling checks).
//!
//! `cargo run --release -p hexo-control --example g1_fall_debug -- CONFIG.toml`
#![expect(clippy::unwrap_used)] // a diagnostic tool
use hexo_control::ControllerConfig;
use hexo_control::env::VecEnv;
use hexo_control::g1::mujoco::G1Physics;
use hexo_control::g1::reward::check_fall;
fn main() {
    let args: Vec<String> = std::env::args().collect();
    let cfg = ControllerConfig::load(std::path::Path::new(&args[1])).unwrap();
    let phys = G1Physics::load_default(&cfg.task, cfg.seed).unwrap();
    let mut env = phys.vec_env(&cfg.task, 4, 1).unwrap();
    env.reset(0).unwrap();
    let a = vec![0.0; 4 * 12];
    for k in 0..150 {
        let r = env.step(&a).unwrap();
        if k % 10 == 0 {
            let o = &r.obs.obs[..r.obs.obs.len() / 4];
            let (mi, mx) = o.iter().enumerate().fold((0, 0.0f32), |(bi, b), (i, v)| {
                if v.abs() > b { (i, v.abs()) } else { (bi, b) }
            });
            let c = &r.obs.critic_obs[..r.obs.critic_obs.len() / 4];
            let cm = c.iter().fold(0.0f32, |b, v| b.max(v.abs()));
            println!(
                "obs max |{mx:.2}| at {mi} (frame slot {}), mean |{:.3}|, critic max {cm:.2}",
                mi % 79,
                o.iter().map(|v| v.abs()).sum::<f32>() / o.len() as f32
            );
        }
        for i in 0..4 {
            let s = env.state(i).unwrap();
            if k % 10 == 0 || r.dones[i] {
                println!(
                    "k {k} env {i} done {} z {:.3} h {:.3} g {:?} torso_g {:.3} body {:.1} feet {:.1} {:.1} fall {:?}",
                    r.dones[i],
                    s.world_from_base.translation.z,
                    s.pelvis_height(),
                    s.projected_gravity().xy().norm(),
                    s.torso_projected_gravity().xy().norm(),
                    s.body_contact_force,
                    s.feet[0].contact_force_world.z,
                    s.feet[1].contact_force_world.z,
                    check_fall(&cfg.task.termination, s)
                );
            }
        }
    }
}
