//! External ONNX locomotion policies in hexo's evaluation: holosoma's G1 29-DoF PPO policy (the
//! yardstick; `scripts/setup.sh` installs it from PyPI `holosoma-inference`) stands and steps in
//! hexo's MuJoCo G1 scene when fed its own observation layout (order and scales, gait clock,
//! default pose, gains, action scale); a wrong layout makes it fall within a second.
//!
//! Skips without the files unless `HEXO_REQUIRE_ASSETS=1`.
#![cfg(all(feature = "mujoco", feature = "onnx-policy"))]
#![allow(clippy::unwrap_used)] // acceptable in tests

use std::path::PathBuf;

use hexo_control::config::ControllerConfig;
use hexo_control::eval::{EvalConfig, eval_task_config, evaluate};
use hexo_control::external::{ExternalLayout, OnnxPolicy};
use hexo_control::g1::mujoco::G1Physics;

fn policy_file() -> Option<PathBuf> {
    let deps = std::env::var_os("HEXO_DEPS").map_or_else(
        || PathBuf::from(concat!(env!("CARGO_MANIFEST_DIR"), "/../../../.deps")),
        PathBuf::from,
    );
    let p = deps.join("holosoma/ppo_g1_29dof.onnx");
    if p.exists()
        && hexo_robot::default_assets_dir()
            .join("unitree_g1/g1.xml")
            .exists()
    {
        Some(p)
    } else if std::env::var_os("HEXO_REQUIRE_ASSETS").is_some() {
        panic!(
            "{} (or the G1 model) is missing: run scripts/setup.sh",
            p.display()
        );
    } else {
        eprintln!("SKIP: {} missing", p.display());
        None
    }
}

#[test]
fn holosomas_ppo_policy_walks_in_hexos_scene() {
    let Some(path) = policy_file() else { return };
    let mut policy = OnnxPolicy::load(&path).unwrap();
    assert_eq!((policy.obs_dim, policy.action_dim), (100, 29));
    let ecfg = EvalConfig {
        episodes: 2,
        vx: [0.5, 0.5],
        yaw_rate: [0.0, 0.0],
        squat: false,
        push_interval_s: 0.0,
        arm_range: 0.0,
        ..EvalConfig::default()
    };
    let mut base = ControllerConfig::default().task;
    base.domain.enabled = false;
    base.episode_s = 8.0;
    base.commands.stand_fraction = 0.0;
    let task = eval_task_config(&base, &ecfg, false);
    let task = policy
        .task_config(ExternalLayout::HolosomaLoco, &task)
        .unwrap();
    let phys = G1Physics::load_default(&task, 0).unwrap();
    let mut env = phys.vec_env(&task, 2, 1).unwrap();
    let r = evaluate(&mut env, &mut policy, &ecfg, 0).unwrap();
    eprintln!("{r:?}");
    // It balances on its own observation (another term order, e.g. the sin block before q,
    // makes it fall within a second). It does not yet track the command as it does in
    // holosoma's own stack (vx RMSE ≈ 0.42 m/s here at 0.5 m/s): an adapter difference still
    // to find, reported beside every figure until then.
    assert_eq!(r.falls, 0, "{r:?}");
    assert!(r.vx_rmse.is_some_and(f64::is_finite), "{r:?}");
}

#[test]
fn hexos_own_exported_actor_runs_in_tract_and_is_refused_as_a_holosoma_policy() {
    let Some(_) = policy_file() else { return };
    let ck = concat!(env!("CARGO_MANIFEST_DIR"), "/assets/controller");
    let (rt, cfg) = hexo_control::runtime::ActorRuntime::load(std::path::Path::new(ck)).unwrap();
    let dir = tempfile::tempdir().unwrap();
    let file = dir.path().join("deploy.onnx");
    hexo_control::onnx::export_actor(&rt.mlp, Some(&cfg), &file).unwrap();
    let p = OnnxPolicy::load(&file).unwrap();
    assert_eq!(
        (p.obs_dim, p.action_dim),
        (rt.mlp.in_dim(), rt.mlp.out_dim())
    );
    // tract's forward pass equals the plain-Rust runtime's.
    let obs: Vec<f32> = (0..p.obs_dim)
        .map(|i| (i % 13) as f32 * 0.05 - 0.3)
        .collect();
    let mut want = vec![0.0; p.action_dim];
    rt.act_batch(&obs, &mut want);
    let got = p.run(&obs).unwrap();
    for (a, b) in got.iter().zip(&want) {
        assert!((a - b).abs() < 1e-4, "{got:?} vs {want:?}");
    }
    let err = p
        .task_config(ExternalLayout::HolosomaLoco, &cfg.task)
        .unwrap_err()
        .to_string();
    assert!(
        err.contains("100") && err.contains(&p.obs_dim.to_string()),
        "{err}"
    );
}
