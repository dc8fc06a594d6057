//! The training loop: collect a rollout from a [`VecEnv`], run the PPO update, log, checkpoint.

use std::collections::{HashMap, VecDeque};
use std::io::Write as _;
use std::path::{Path, PathBuf};
use std::time::Instant;

use tch::{Device, Tensor};

use super::adam::Adam;
use super::policy::{ActorCritic, log_prob};
use super::ppo::{Mirrors, PpoLearner, Rollout, UpdateStats};
use crate::ControlError;
use crate::checkpoint::{self, CheckpointData, CheckpointDir, TrainState, read_tensors};
use crate::config::{ControllerConfig, DeviceChoice};
use crate::env::{EnvMirror, EpisodeEnd, EpisodeSummary, Observations, VecEnv};
use crate::norm::RunningNorm;

/// What one iteration did (shown live and written to `train_log.csv`).
#[derive(Clone, Debug, PartialEq)]
pub struct IterationStats {
    /// Iterations completed (1-based after the first).
    pub iteration: usize,
    /// Env transitions so far.
    pub env_steps: u64,
    /// Mean return of the last 100 finished episodes (NaN before the first).
    pub mean_return: f64,
    /// Mean length of the last 100 finished episodes, policy steps.
    pub mean_length: f64,
    /// Fraction of the last 100 episodes that ended in a fall.
    pub fall_fraction: f64,
    /// Episodes finished this iteration.
    pub episodes: usize,
    /// Diverged simulations this iteration.
    pub diverged: usize,
    /// Upper-body curriculum ratio.
    pub curriculum_ratio: f64,
    /// PPO statistics.
    pub update: UpdateStats,
    /// Env steps per second during collection (policy steps × envs).
    pub collect_fps: f64,
    /// Collection wall time, s.
    pub collect_s: f64,
    /// Update wall time, s.
    pub learn_s: f64,
    /// Mean per-episode sum of each reward term over the last 100 episodes (env's order).
    pub reward_terms: Vec<(&'static str, f64)>,
}

/// PPO trainer over a [`VecEnv`].
pub struct Trainer<E: VecEnv> {
    cfg: ControllerConfig,
    env: E,
    policy: ActorCritic,
    adam: Adam,
    lr: f64,
    mirrors: Option<Mirrors>,
    state: TrainState,
    obs: Observations,
    recent: VecDeque<EpisodeSummary>,
    terms: Vec<&'static str>,
    run_dir: Option<PathBuf>,
    rollout: Rollout,
    /// Running statistics of the actor and critic observations (`task.obs.normalize`).
    norms: Option<(RunningNorm, RunningNorm)>,
    host_mirror: Option<EnvMirror>,
}

static INTEROP: std::sync::Once = std::sync::Once::new();

/// The learner device for a choice.
///
/// # Errors
/// [`ControlError::Config`] when CUDA is required but absent.
pub fn device_for(choice: DeviceChoice) -> Result<Device, ControlError> {
    match choice {
        DeviceChoice::Auto => Ok(Device::cuda_if_available()),
        DeviceChoice::Cpu => Ok(Device::Cpu),
        DeviceChoice::Cuda if tch::Cuda::is_available() => Ok(Device::Cuda(0)),
        DeviceChoice::Cuda => Err(ControlError::Config {
            origin: "train.device".into(),
            message: "CUDA requested but not available".into(),
        }),
    }
}

impl<E: VecEnv> Trainer<E> {
    /// A fresh trainer; `run_dir` (if any) receives `train_log.csv` and `checkpoints/`.
    ///
    /// # Errors
    /// Config, device and env-reset errors.
    pub fn new(
        cfg: &ControllerConfig,
        mut env: E,
        run_dir: Option<&Path>,
    ) -> Result<Self, ControlError> {
        cfg.validate().map_err(|message| ControlError::Config {
            origin: "<config>".into(),
            message,
        })?;
        let t = &cfg.train;
        let cores = std::thread::available_parallelism().map_or(1, std::num::NonZero::get);
        #[allow(clippy::cast_possible_truncation, clippy::cast_possible_wrap)]
        {
            tch::set_num_threads(if t.torch_threads == 0 {
                cores
            } else {
                t.torch_threads
            } as i32);
            let interop = t.torch_interop_threads.max(1) as i32;
            INTEROP.call_once(|| tch::set_num_interop_threads(interop));
        }
        if std::env::var_os("OMP_WAIT_POLICY").is_none() && cores <= 4 {
            tracing::warn!(
                "OMP_WAIT_POLICY is unset: libtorch's OpenMP threads spin-wait and slowed PPO updates \
                 5-9x on a loaded 2-core machine; `source scripts/env.sh` (or export OMP_WAIT_POLICY=PASSIVE)"
            );
        }
        let device = device_for(t.device)?;
        #[allow(clippy::cast_possible_wrap)]
        tch::manual_seed(cfg.seed as i64);
        let spec = env.spec();
        let policy = ActorCritic::new(
            &cfg.network,
            spec.obs_dim,
            spec.critic_obs_dim,
            spec.action_dim,
            device,
        );
        let adam = Adam::new(policy.named_variables());
        let host_mirror = env.mirror();
        let mirrors = host_mirror.as_ref().map(|m| Mirrors::new(m, device));
        let norms = (cfg.env == crate::config::EnvKind::G1 && cfg.task.obs.normalize).then(|| {
            (
                RunningNorm::new(spec.obs_dim),
                RunningNorm::new(spec.critic_obs_dim),
            )
        });
        let obs = env.reset(cfg.seed)?;
        let terms = env.reward_terms();
        if let Some(d) = run_dir {
            std::fs::create_dir_all(d).map_err(|e| ControlError::io(d, e))?;
            let p = d.join("config.toml");
            std::fs::write(&p, cfg.to_toml_string()?).map_err(|e| ControlError::io(&p, e))?;
        }
        Ok(Self {
            state: TrainState {
                iteration: 0,
                env_steps: 0,
                learning_rate: cfg.ppo.learning_rate,
                task: env.task_state(),
                nan_skips: 0,
                diverged: 0,
                seed: cfg.seed,
                recent: Vec::new(),
            },
            lr: cfg.ppo.learning_rate,
            cfg: cfg.clone(),
            env,
            policy,
            adam,
            mirrors,
            obs,
            recent: VecDeque::new(),
            terms,
            run_dir: run_dir.map(Path::to_path_buf),
            rollout: Rollout::default(),
            norms,
            host_mirror,
        })
    }

    /// A synchronisation point, taken after every checkpoint and on resume: all envs restart
    /// from a seed derived from the iteration and libtorch's generator is reseeded, so a run
    /// resumed from a checkpoint continues exactly as the uninterrupted run did.
    ///
    /// # Errors
    /// Env-reset errors.
    fn sync(&mut self) -> Result<(), ControlError> {
        let it = self.state.iteration as u64;
        let seed = self.cfg.seed.wrapping_add(it.wrapping_mul(0x9E37_79B9));
        #[allow(clippy::cast_possible_wrap)]
        tch::manual_seed(seed as i64);
        self.obs = self.env.reset(seed)?;
        self.state.seed = seed;
        Ok(())
    }

    /// Resumes from a checkpoint (weights, optimiser moments, learning rate, counters,
    /// curriculum). `cfg` should be the checkpoint's config (its `train.max_iterations` may be
    /// raised); the envs restart from a seed derived from the iteration.
    ///
    /// # Errors
    /// Checkpoint errors, or a network shape that differs from the checkpoint.
    pub fn resume(
        cfg: &ControllerConfig,
        env: E,
        checkpoint: &Path,
        run_dir: Option<&Path>,
    ) -> Result<Self, ControlError> {
        let dir = CheckpointDir::resolve(checkpoint)?;
        let mut tr = Self::new(cfg, env, run_dir)?;
        let (model, _) = read_tensors(&dir.model())?;
        tr.policy.load_named_tensors(&model, &dir.model())?;
        if let Some((o, c)) = tr.norms.as_mut() {
            match (
                RunningNorm::from_tensors(&model, "obs_norm"),
                RunningNorm::from_tensors(&model, "critic_norm"),
            ) {
                (Some(a), Some(b)) if a.dim() == o.dim() && b.dim() == c.dim() => {
                    *o = a;
                    *c = b;
                }
                _ => {
                    return Err(ControlError::checkpoint(
                        &dir.model(),
                        "the config normalises observations but the checkpoint has no \
                         obs_norm/critic_norm statistics of the right width",
                    ));
                }
            }
        }
        let (opt, meta) = read_tensors(&dir.optimizer())?;
        tr.adam.load_state(&opt, &meta, &dir.optimizer())?;
        let st = dir.load_state()?;
        tr.lr = st.learning_rate;
        tr.env.set_task_state(st.task);
        tr.recent = st.recent.iter().cloned().collect();
        tr.state = st;
        tr.sync()?;
        tracing::info!(
            "resumed {} at iteration {}",
            dir.0.display(),
            tr.state.iteration
        );
        Ok(tr)
    }

    /// The networks.
    #[must_use]
    pub fn policy(&self) -> &ActorCritic {
        &self.policy
    }

    /// The env.
    pub fn env_mut(&mut self) -> &mut E {
        &mut self.env
    }

    /// Counters.
    #[must_use]
    pub fn state(&self) -> &TrainState {
        &self.state
    }

    /// One iteration: `steps_per_env` policy steps in every env, then the PPO update.
    ///
    /// # Errors
    /// Env errors.
    #[allow(clippy::cast_precision_loss, clippy::too_many_lines)]
    pub fn iterate(&mut self) -> Result<IterationStats, ControlError> {
        let spec = self.env.spec();
        let n = spec.num_envs;
        let dev = self.policy.device();
        let t0 = Instant::now();
        let mut ro = std::mem::take(&mut self.rollout);
        ro.clear(n);
        let mut finished = 0;
        let mut diverged = 0;
        let std = self.policy.std().detach();
        for _ in 0..self.cfg.train.steps_per_env {
            // The network sees normalised observations; `self.obs` stays raw.
            let seen = self.normalised_obs(true);
            #[allow(clippy::cast_possible_wrap)]
            let o = Tensor::from_slice(&seen.obs)
                .reshape([n as i64, spec.obs_dim as i64])
                .to_device(dev);
            let actions = tch::no_grad(|| {
                let mu = self.policy.actor_mean(&o);
                let a = &mu + mu.randn_like() * &std;
                // Keep the executed action finite whatever the network does.
                let _ = log_prob(&mu, &std, &a);
                a
            });
            let a_host = Vec::<f32>::try_from(&actions.to_device(Device::Cpu).flatten(0, -1))?;
            let res = self.env.step(&a_host)?;
            ro.obs.extend_from_slice(&seen.obs);
            ro.critic_obs.extend_from_slice(&seen.critic_obs);
            ro.actions.extend_from_slice(&a_host);
            ro.rewards.extend_from_slice(&res.rewards);
            ro.dones.extend_from_slice(&res.dones);
            ro.timeouts.extend_from_slice(&res.timeouts);
            ro.t += 1;
            for f in res.finished {
                finished += 1;
                if f.end == EpisodeEnd::Diverged {
                    diverged += 1;
                }
                self.recent.push_back(f);
                if self.recent.len() > 100 {
                    self.recent.pop_front();
                }
            }
            self.obs = res.obs;
        }
        ro.last_critic_obs = self.normalised_obs(false).critic_obs;
        let collect_s = t0.elapsed().as_secs_f64();
        let t1 = Instant::now();
        let mut learner = PpoLearner {
            cfg: &self.cfg.ppo,
            policy: &self.policy,
            adam: &mut self.adam,
            lr: &mut self.lr,
            mirrors: self.mirrors.as_ref(),
        };
        let update = learner.update(&ro);
        let learn_s = t1.elapsed().as_secs_f64();
        self.rollout = ro;
        self.state.iteration += 1;
        self.state.env_steps += (n * self.cfg.train.steps_per_env) as u64;
        self.state.learning_rate = self.lr;
        self.state.nan_skips += update.nan_skips;
        self.state.diverged += diverged as u64;
        self.state.task = self.env.task_state();
        let k = self.recent.len().max(1) as f64;
        let mean = |f: &dyn Fn(&EpisodeSummary) -> f64| {
            if self.recent.is_empty() {
                f64::NAN
            } else {
                self.recent.iter().map(f).sum::<f64>() / k
            }
        };
        let reward_terms = self
            .terms
            .iter()
            .enumerate()
            .map(|(j, name)| {
                (
                    *name,
                    mean(&|e: &EpisodeSummary| e.terms.get(j).copied().unwrap_or(0.0)),
                )
            })
            .collect();
        Ok(IterationStats {
            iteration: self.state.iteration,
            env_steps: self.state.env_steps,
            mean_return: mean(&|e| e.ret),
            mean_length: mean(&|e| e.length as f64),
            fall_fraction: mean(&|e| f64::from(u8::from(e.end == EpisodeEnd::Fell))),
            episodes: finished,
            diverged,
            curriculum_ratio: self.state.task.curriculum_ratio,
            update,
            collect_fps: (n * self.cfg.train.steps_per_env) as f64 / collect_s.max(1e-9),
            collect_s,
            learn_s,
            reward_terms,
        })
    }

    /// The current observations as the networks see them: normalised (after adding them,
    /// with their mirror images, to the running statistics when `update`), or as they are
    /// without normalisation.
    fn normalised_obs(&mut self, update: bool) -> Observations {
        let mut out = self.obs.clone();
        let Some((o, c)) = self.norms.as_mut() else {
            return out;
        };
        if update {
            let m = self.host_mirror.as_ref();
            o.update(&self.obs.obs, m.map(|m| &m.obs));
            c.update(&self.obs.critic_obs, m.map(|m| &m.critic_obs));
        }
        o.normalise(&mut out.obs);
        c.normalise(&mut out.critic_obs);
        out
    }

    /// The actor as a plain-Rust runtime on raw observations (normalisation folded in).
    ///
    /// # Errors
    /// [`ControlError::Torch`], [`ControlError::SizeMismatch`].
    pub fn actor_runtime(&self) -> Result<crate::runtime::ActorRuntime, ControlError> {
        let mut rt = self.policy.actor_runtime()?;
        if let Some((o, _)) = &self.norms {
            #[allow(clippy::cast_possible_truncation)]
            let (mean, std): (Vec<f32>, Vec<f32>) = (
                o.mean.iter().map(|v| *v as f32).collect(),
                o.std().iter().map(|v| *v as f32).collect(),
            );
            rt.mlp.fold_input_normalisation(&mean, &std)?;
        }
        Ok(crate::runtime::ActorRuntime::new(rt.mlp))
    }

    /// Runs until `train.max_iterations`, saving every `save_interval` and at the end, logging
    /// each iteration to `train_log.csv` and to `on_iter` (which also gets the trainer, e.g.
    /// for a periodic evaluation of [`Trainer::actor_runtime`]).
    ///
    /// # Errors
    /// Env, checkpoint and I/O errors.
    pub fn train(
        &mut self,
        mut on_iter: impl FnMut(&Self, &IterationStats),
    ) -> Result<Option<CheckpointDir>, ControlError> {
        let mut csv = match &self.run_dir {
            Some(d) => Some(CsvLog::open(&d.join("train_log.csv"), &self.terms)?),
            None => None,
        };
        let mut last = None;
        while self.state.iteration < self.cfg.train.max_iterations {
            let st = self.iterate()?;
            if let Some(c) = csv.as_mut() {
                c.write(&st)?;
            }
            on_iter(self, &st);
            let every = self.cfg.train.save_interval.max(1);
            if self.run_dir.is_some()
                && (st.iteration % every == 0 || st.iteration == self.cfg.train.max_iterations)
            {
                last = self.save()?;
            }
            if st.iteration % every == 0 {
                self.sync()?;
            }
        }
        Ok(last)
    }

    /// Writes a checkpoint into `<run_dir>/checkpoints` (nothing without a run dir).
    ///
    /// # Errors
    /// Checkpoint and I/O errors.
    pub fn save(&self) -> Result<Option<CheckpointDir>, ControlError> {
        let Some(run) = &self.run_dir else {
            return Ok(None);
        };
        let spec = self.env.spec();
        let (optimizer, optimizer_meta) = self.adam.state()?;
        let model_meta = HashMap::from([
            ("obs_dim".to_owned(), spec.obs_dim.to_string()),
            ("critic_obs_dim".to_owned(), spec.critic_obs_dim.to_string()),
            ("action_dim".to_owned(), spec.action_dim.to_string()),
            (
                "activation".to_owned(),
                format!("{:?}", self.cfg.network.activation).to_lowercase(),
            ),
        ]);
        let mut model = self.policy.to_named_tensors()?;
        if let Some((o, c)) = &self.norms {
            model.extend(o.to_tensors("obs_norm"));
            model.extend(c.to_tensors("critic_norm"));
        }
        let state = TrainState {
            recent: self.recent.iter().cloned().collect(),
            ..self.state.clone()
        };
        let data = CheckpointData {
            model,
            model_meta,
            optimizer,
            optimizer_meta,
            state: &state,
            config: &self.cfg,
        };
        checkpoint::save(
            &run.join("checkpoints"),
            &data,
            self.cfg.train.keep_checkpoints,
        )
        .map(Some)
    }
}

/// `train_log.csv`: one row per iteration; appended to on resume.
struct CsvLog {
    file: std::fs::File,
    path: PathBuf,
}

impl CsvLog {
    fn open(path: &Path, terms: &[&'static str]) -> Result<Self, ControlError> {
        let fresh = !path.exists();
        let mut file = std::fs::OpenOptions::new()
            .create(true)
            .append(true)
            .open(path)
            .map_err(|e| ControlError::io(path, e))?;
        if fresh {
            let mut h = String::from(
                "iteration,env_steps,mean_return,mean_length,fall_fraction,episodes,diverged,curriculum_ratio,\
                 learning_rate,kl,surrogate,value_loss,entropy,actor_sym,critic_sym,grad_norm,nan_skips,\
                 collect_fps,collect_s,learn_s",
            );
            for t in terms {
                h.push(',');
                h.push_str("rew_");
                h.push_str(t);
            }
            writeln!(file, "{h}").map_err(|e| ControlError::io(path, e))?;
        }
        Ok(Self {
            file,
            path: path.to_path_buf(),
        })
    }

    fn write(&mut self, s: &IterationStats) -> Result<(), ControlError> {
        let u = &s.update;
        let mut line = format!(
            "{},{},{:.6},{:.2},{:.4},{},{},{:.4},{:.3e},{:.5},{:.5},{:.5},{:.4},{:.5},{:.5},{:.4},{},{:.1},{:.3},{:.3}",
            s.iteration,
            s.env_steps,
            s.mean_return,
            s.mean_length,
            s.fall_fraction,
            s.episodes,
            s.diverged,
            s.curriculum_ratio,
            u.learning_rate,
            u.kl,
            u.surrogate,
            u.value_loss,
            u.entropy,
            u.actor_sym,
            u.critic_sym,
            u.grad_norm,
            u.nan_skips,
            s.collect_fps,
            s.collect_s,
            s.learn_s
        );
        for (_, v) in &s.reward_terms {
            line.push_str(&format!(",{v:.5}"));
        }
        writeln!(self.file, "{line}").map_err(|e| ControlError::io(&self.path, e))
    }
}
