//! The PPO learner on the pure-Rust point-mass task: it learns (seeded, deterministic), its
//! checkpoints round-trip and resume, the Rust runtime equals the tch actor, and non-finite
//! gradients skip the update.
#![allow(clippy::unwrap_used)] // acceptable in tests
#![cfg(feature = "train")]

use hexo_control::config::{ControllerConfig, EnvKind, NetworkConfig};
use hexo_control::env::VecEnv as _;
use hexo_control::envs::PointMassEnv;
use hexo_control::eval::{EvalConfig, evaluate};
use hexo_control::learn::adam::Adam;
use hexo_control::learn::ppo::{Mirrors, PpoLearner, Rollout};
use hexo_control::learn::{ActorCritic, Trainer};
use hexo_control::runtime::ActorRuntime;
use tch::{Device, Kind, Tensor};

/// libtorch's RNG and thread count are process-global: tests that train run one at a time.
static TORCH: std::sync::Mutex<()> = std::sync::Mutex::new(());

fn lock() -> std::sync::MutexGuard<'static, ()> {
    TORCH
        .lock()
        .unwrap_or_else(std::sync::PoisonError::into_inner)
}

fn tiny_config() -> ControllerConfig {
    let mut c = ControllerConfig {
        seed: 3,
        env: EnvKind::PointMass,
        ..ControllerConfig::default()
    };
    c.network = NetworkConfig {
        actor_hidden: vec![32, 32],
        critic_hidden: vec![32, 32],
        ..NetworkConfig::default()
    };
    c.train.num_envs = 16;
    c.train.steps_per_env = 32;
    c.train.max_iterations = 25;
    c.train.torch_threads = 1;
    c.train.device = hexo_control::config::DeviceChoice::Cpu;
    c.ppo.learning_rate = 3e-3;
    c
}

fn env(c: &ControllerConfig) -> PointMassEnv {
    PointMassEnv::new(&c.point_mass, c.train.num_envs)
}

fn eval_return(rt: &mut ActorRuntime, c: &ControllerConfig) -> f64 {
    let mut e = env(c);
    let cfg = EvalConfig {
        episodes: 32,
        ..EvalConfig::default()
    };
    evaluate(&mut e, rt, &cfg, 99).unwrap().mean_return
}

#[test]
fn short_training_improves_the_return_and_is_deterministic() {
    let _g = lock();
    let c = tiny_config();
    let run = |c: &ControllerConfig| {
        let mut tr = Trainer::new(c, env(c), None).unwrap();
        let mut before = tr.policy().actor_runtime().unwrap();
        let r0 = eval_return(&mut before, c);
        let mut returns = Vec::new();
        tr.train(|_, s| returns.push(s.mean_return)).unwrap();
        let mut after = tr.policy().actor_runtime().unwrap();
        (r0, eval_return(&mut after, c), returns)
    };
    let (r0, r1, curve) = run(&c);
    eprintln!("point mass: eval return {r0:.2} → {r1:.2}; train curve {curve:?}");
    // Random init scores ~20 of a possible ~100; a learned tracker gets well above.
    assert!(r1 > r0 + 20.0 && r1 > 60.0, "return {r0} → {r1}");
    let (q0, q1, curve2) = run(&c);
    assert_eq!((r0, r1), (q0, q1), "same seed, same result");
    assert_eq!(curve.len(), curve2.len());
    for (a, b) in curve.iter().zip(&curve2) {
        assert!(a.to_bits() == b.to_bits() || (a.is_nan() && b.is_nan()));
    }
    // Another seed gives another run.
    let (_, r_other, _) = run(&ControllerConfig { seed: 4, ..c });
    assert_ne!(r_other, r1);
}

#[test]
fn runtime_forward_equals_tch_on_g1_sizes() {
    let _g = lock();
    let net = NetworkConfig::default();
    tch::manual_seed(0);
    let ac = ActorCritic::new(&net, 474, 85, 12, Device::Cpu);
    let rt = ac.actor_runtime().unwrap();
    let obs = Tensor::randn([64, 474], (Kind::Float, Device::Cpu));
    let mu = tch::no_grad(|| ac.actor_mean(&obs));
    let host: Vec<f32> = Vec::try_from(&obs.flatten(0, -1)).unwrap();
    let expect: Vec<f32> = Vec::try_from(&mu.flatten(0, -1)).unwrap();
    let mut got = vec![0.0; 64 * 12];
    rt.act_batch(&host, &mut got);
    let max = got
        .iter()
        .zip(&expect)
        .map(|(a, b)| (a - b).abs())
        .fold(0.0f32, f32::max);
    assert!(max < 1e-4, "max |Δ| = {max}");
}

#[test]
fn checkpoints_round_trip_and_a_killed_run_resumes() {
    let _g = lock();
    let dir = tempfile::tempdir().unwrap();
    let mut c = tiny_config();
    c.train.max_iterations = 4;
    c.train.save_interval = 2;
    let mut tr = Trainer::new(&c, env(&c), Some(dir.path())).unwrap();
    tr.train(|_, _| {}).unwrap();
    let weights = tr.policy().to_named_tensors().unwrap();
    let lr = tr.state().learning_rate;
    // "Kill" it: drop the trainer, then resume from the run directory.
    drop(tr);
    let ck = hexo_control::checkpoint::CheckpointDir::resolve(dir.path()).unwrap();
    assert!(ck.0.ends_with("iter_000004"));
    let loaded = ck.load_config().unwrap();
    assert_eq!(loaded, c);
    let (mut rt, _) = ActorRuntime::load(dir.path()).unwrap();
    let c2 = ControllerConfig {
        train: hexo_control::config::TrainConfig {
            max_iterations: 6,
            ..c.train.clone()
        },
        ..c.clone()
    };
    let mut re = Trainer::resume(&c2, env(&c2), dir.path(), Some(dir.path())).unwrap();
    assert_eq!(re.state().iteration, 4);
    assert_eq!(re.state().learning_rate, lr);
    assert_eq!(re.policy().to_named_tensors().unwrap(), weights);
    // The plain-Rust runtime loaded from disk equals the resumed tch actor.
    let obs = [0.3f32, -0.2, 0.1, 0.0, 0.5, -0.5];
    let mut a = [0.0; 2];
    rt.act(&obs, &mut a);
    let t = tch::no_grad(|| {
        re.policy()
            .actor_mean(&Tensor::from_slice(&obs).reshape([1, 6]))
    });
    let b: Vec<f32> = Vec::try_from(&t.flatten(0, -1)).unwrap();
    assert!((a[0] - b[0]).abs() < 1e-6 && (a[1] - b[1]).abs() < 1e-6);
    re.train(|_, _| {}).unwrap();
    assert_eq!(re.state().iteration, 6);
    let log = std::fs::read_to_string(dir.path().join("train_log.csv")).unwrap();
    assert_eq!(
        log.lines().count(),
        1 + 6,
        "header + one row per iteration, appended on resume"
    );
    let ck = hexo_control::checkpoint::CheckpointDir::resolve(dir.path()).unwrap();
    assert!(ck.0.ends_with("iter_000006"));
}

#[test]
fn non_finite_gradients_skip_the_update() {
    let _g = lock();
    let c = tiny_config();
    tch::manual_seed(1);
    let mut e = env(&c);
    let obs = e.reset(1).unwrap();
    let ac = ActorCritic::new(&c.network, 6, 8, 2, Device::Cpu);
    let mut adam = Adam::new(ac.named_variables());
    let mirrors = Mirrors::new(&e.mirror().unwrap(), Device::Cpu);
    let n = c.train.num_envs;
    let mut ro = Rollout::default();
    ro.clear(n);
    for _ in 0..4 {
        let a = vec![0.1f32; n * 2];
        let r = e.step(&a).unwrap();
        ro.obs.extend_from_slice(&obs.obs);
        ro.critic_obs.extend_from_slice(&obs.critic_obs);
        ro.actions.extend_from_slice(&a);
        ro.rewards.extend(r.rewards.iter().map(|_| f32::NAN));
        ro.dones.extend_from_slice(&r.dones);
        ro.timeouts.extend_from_slice(&r.timeouts);
        ro.t += 1;
    }
    ro.last_critic_obs.clone_from(&obs.critic_obs);
    let before = ac.to_named_tensors().unwrap();
    let mut lr = 1e-3;
    let stats = PpoLearner {
        cfg: &c.ppo,
        policy: &ac,
        adam: &mut adam,
        lr: &mut lr,
        mirrors: Some(&mirrors),
    }
    .update(&ro);
    assert_eq!(stats.nan_skips, (c.ppo.epochs * c.ppo.minibatches) as u64);
    assert_eq!(adam.steps(), 0);
    assert_eq!(
        ac.to_named_tensors().unwrap(),
        before,
        "parameters untouched"
    );
    // With finite rewards the same rollout updates the parameters.
    ro.rewards.iter_mut().for_each(|r| *r = 0.5);
    let stats = PpoLearner {
        cfg: &c.ppo,
        policy: &ac,
        adam: &mut adam,
        lr: &mut lr,
        mirrors: Some(&mirrors),
    }
    .update(&ro);
    assert_eq!(stats.nan_skips, 0);
    assert!(
        stats.batch == 2 * 4 * n,
        "mirrored copies doubled the batch: {}",
        stats.batch
    );
    assert_ne!(ac.to_named_tensors().unwrap(), before);
}

#[test]
fn a_resumed_run_continues_bit_for_bit() {
    let _g = lock();
    let mut c = tiny_config();
    c.train.max_iterations = 6;
    c.train.save_interval = 2;
    // Uninterrupted.
    let a = tempfile::tempdir().unwrap();
    let mut tr = Trainer::new(&c, env(&c), Some(a.path())).unwrap();
    tr.train(|_, _| {}).unwrap();
    let straight = tr.policy().to_named_tensors().unwrap();
    let straight_state = tr.state().clone();
    drop(tr);
    // Stopped at iteration 4, resumed to 6.
    let b = tempfile::tempdir().unwrap();
    let c4 = ControllerConfig {
        train: hexo_control::config::TrainConfig {
            max_iterations: 4,
            ..c.train.clone()
        },
        ..c.clone()
    };
    let mut tr = Trainer::new(&c4, env(&c4), Some(b.path())).unwrap();
    tr.train(|_, _| {}).unwrap();
    drop(tr);
    let mut re = Trainer::resume(&c, env(&c), b.path(), Some(b.path())).unwrap();
    re.train(|_, _| {}).unwrap();
    assert_eq!(re.policy().to_named_tensors().unwrap(), straight);
    assert_eq!(re.state().learning_rate, straight_state.learning_rate);
    assert_eq!(re.state().env_steps, straight_state.env_steps);
    let log = |d: &std::path::Path| std::fs::read_to_string(d.join("train_log.csv")).unwrap();
    // The logged statistics continue unchanged too (timings differ: compare the first columns).
    let cols = |s: String| -> Vec<String> {
        s.lines()
            .map(|l| l.split(',').take(16).collect::<Vec<_>>().join(","))
            .collect()
    };
    assert_eq!(cols(log(a.path())), cols(log(b.path())));
}
