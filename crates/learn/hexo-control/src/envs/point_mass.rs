//! A batched 2-D point mass that tracks random velocity commands.
//!
//! State per env: position `p`, velocity `v` (1 kg, linear drag `c`); action `a ∈ ℝ²` is a force
//! `F = force_scale · clip(a, ±1)`; semi-implicit Euler `v ← v + (F − c v) dt`, `p ← p + v dt`.
//! Reward `exp(−‖v − v*‖² / 0.25) − 0.01 ‖a‖²`; the command `v*` is redrawn every
//! `resample_steps`. The env is symmetric under `y → −y`, so it exercises the mirror
//! augmentation and losses too. Leaving a disc of `max_distance` counts as a fall.
//!
//! Observation (6): `[v*_x, v*_y, v_x, v_y, a_{t−1,x}, a_{t−1,y}]`; critic (8): the same plus
//! `p / 10`.

use rand::{Rng as _, SeedableRng as _};
use rand_chacha::ChaCha8Rng;

use crate::ControlError;
use crate::config::PointMassConfig;
use crate::env::{
    EnvMirror, EnvSpec, EpisodeEnd, EpisodeSummary, Observations, StepResult, TaskState,
    TrackingSample, VecEnv,
};
use crate::mirror::MirrorMap;

const OBS: usize = 6;
const CRITIC: usize = 8;
const ACT: usize = 2;

#[derive(Clone, Debug)]
struct Body {
    p: [f64; 2],
    v: [f64; 2],
    cmd: [f64; 2],
    last_a: [f64; 2],
    steps: usize,
    since_cmd: u32,
    ret: f64,
    terms: [f64; 2],
    rng: ChaCha8Rng,
}

/// The batched point mass (see the module docs).
#[derive(Clone, Debug)]
pub struct PointMassEnv {
    cfg: PointMassConfig,
    bodies: Vec<Body>,
    common_step: u64,
}

impl PointMassEnv {
    /// `num_envs` point masses.
    #[must_use]
    pub fn new(cfg: &PointMassConfig, num_envs: usize) -> Self {
        let bodies = (0..num_envs)
            .map(|i| Body {
                p: [0.0; 2],
                v: [0.0; 2],
                cmd: [0.0; 2],
                last_a: [0.0; 2],
                steps: 0,
                since_cmd: 0,
                ret: 0.0,
                terms: [0.0; 2],
                rng: ChaCha8Rng::seed_from_u64(i as u64),
            })
            .collect();
        Self {
            cfg: cfg.clone(),
            bodies,
            common_step: 0,
        }
    }

    fn reset_body(cfg: &PointMassConfig, b: &mut Body) {
        b.p = [0.0; 2];
        b.v = [b.rng.random_range(-0.5..0.5), b.rng.random_range(-0.5..0.5)];
        b.last_a = [0.0; 2];
        b.steps = 0;
        b.ret = 0.0;
        b.terms = [0.0; 2];
        Self::draw_command(cfg, b);
    }

    fn draw_command(cfg: &PointMassConfig, b: &mut Body) {
        let s = cfg.max_speed;
        b.cmd = [b.rng.random_range(-s..=s), b.rng.random_range(-s..=s)];
        b.since_cmd = 0;
    }

    #[allow(clippy::cast_possible_truncation)]
    fn write_obs(b: &Body, obs: &mut [f32], critic: &mut [f32]) {
        let o = [b.cmd[0], b.cmd[1], b.v[0], b.v[1], b.last_a[0], b.last_a[1]];
        for (d, s) in obs.iter_mut().zip(o) {
            *d = s as f32;
        }
        critic[..OBS].copy_from_slice(obs);
        critic[OBS] = (b.p[0] / 10.0) as f32;
        critic[OBS + 1] = (b.p[1] / 10.0) as f32;
    }

    fn observations(&self) -> Observations {
        let n = self.bodies.len();
        let mut out = Observations {
            obs: vec![0.0; n * OBS],
            critic_obs: vec![0.0; n * CRITIC],
        };
        for (i, b) in self.bodies.iter().enumerate() {
            Self::write_obs(
                b,
                &mut out.obs[i * OBS..(i + 1) * OBS],
                &mut out.critic_obs[i * CRITIC..(i + 1) * CRITIC],
            );
        }
        out
    }
}

impl VecEnv for PointMassEnv {
    fn spec(&self) -> EnvSpec {
        EnvSpec {
            num_envs: self.bodies.len(),
            obs_dim: OBS,
            critic_obs_dim: CRITIC,
            action_dim: ACT,
            max_episode_steps: self.cfg.episode_steps,
            policy_dt_s: self.cfg.dt,
        }
    }

    fn reward_terms(&self) -> Vec<&'static str> {
        vec!["tracking", "effort"]
    }

    fn reset(&mut self, seed: u64) -> Result<Observations, ControlError> {
        let cfg = self.cfg.clone();
        for (i, b) in self.bodies.iter_mut().enumerate() {
            b.rng = ChaCha8Rng::seed_from_u64(
                seed.wrapping_mul(0x9E37_79B9_7F4A_7C15)
                    .wrapping_add(i as u64),
            );
            Self::reset_body(&cfg, b);
        }
        Ok(self.observations())
    }

    #[allow(clippy::cast_possible_truncation)]
    fn step(&mut self, actions: &[f32]) -> Result<StepResult, ControlError> {
        let n = self.bodies.len();
        if actions.len() != n * ACT {
            return Err(ControlError::SizeMismatch {
                what: "point-mass actions",
                expected: n * ACT,
                got: actions.len(),
            });
        }
        let cfg = self.cfg.clone();
        let mut res = StepResult {
            obs: Observations {
                obs: vec![0.0; n * OBS],
                critic_obs: vec![0.0; n * CRITIC],
            },
            rewards: vec![0.0; n],
            dones: vec![false; n],
            timeouts: vec![false; n],
            finished: Vec::new(),
            tracking: Vec::with_capacity(n),
        };
        for (i, b) in self.bodies.iter_mut().enumerate() {
            let a = [f64::from(actions[2 * i]), f64::from(actions[2 * i + 1])];
            for (k, ak) in a.iter().enumerate() {
                let f = cfg.force_scale * ak.clamp(-1.0, 1.0);
                b.v[k] += (f - cfg.drag * b.v[k]) * cfg.dt;
                b.p[k] += b.v[k] * cfg.dt;
            }
            let err2 = (b.v[0] - b.cmd[0]).powi(2) + (b.v[1] - b.cmd[1]).powi(2);
            let tracking = (-err2 / 0.25).exp();
            let effort = -0.01 * (a[0] * a[0] + a[1] * a[1]);
            let r = tracking + effort;
            b.ret += r;
            b.terms[0] += tracking;
            b.terms[1] += effort;
            b.last_a = a.map(|x| x.clamp(-1.0, 1.0));
            b.steps += 1;
            res.rewards[i] = r as f32;
            res.tracking.push(TrackingSample {
                vx_cmd: b.cmd[0] as f32,
                vx: b.v[0] as f32,
                yaw_rate_cmd: f32::NAN,
                yaw_rate: f32::NAN,
                height_cmd: f32::NAN,
                height: f32::NAN,
                squatting: false,
                steps_since_command: b.since_cmd,
            });
            b.since_cmd += 1;
            let fell = (b.p[0] * b.p[0] + b.p[1] * b.p[1]).sqrt() > cfg.max_distance;
            let timeout = b.steps >= cfg.episode_steps;
            if fell || timeout {
                res.dones[i] = true;
                res.timeouts[i] = timeout && !fell;
                res.finished.push(EpisodeSummary {
                    env: i,
                    ret: b.ret,
                    length: b.steps,
                    end: if fell {
                        EpisodeEnd::Fell
                    } else {
                        EpisodeEnd::Timeout
                    },
                    terms: b.terms.to_vec(),
                });
                Self::reset_body(&cfg, b);
            } else if b.steps % cfg.resample_steps.max(1) == 0 {
                Self::draw_command(&cfg, b);
            }
            Self::write_obs(
                b,
                &mut res.obs.obs[i * OBS..(i + 1) * OBS],
                &mut res.obs.critic_obs[i * CRITIC..(i + 1) * CRITIC],
            );
        }
        self.common_step += 1;
        Ok(res)
    }

    fn mirror(&self) -> Option<EnvMirror> {
        let obs = MirrorMap::signs(&[1.0, -1.0, 1.0, -1.0, 1.0, -1.0]);
        let critic_obs = MirrorMap::concat(&[&obs, &MirrorMap::signs(&[1.0, -1.0])]);
        Some(EnvMirror {
            obs,
            critic_obs,
            action: MirrorMap::signs(&[1.0, -1.0]),
        })
    }

    fn task_state(&self) -> TaskState {
        TaskState {
            curriculum_ratio: 1.0,
            common_step: self.common_step,
            penalty_scale: 1.0,
        }
    }

    fn set_task_state(&mut self, state: TaskState) {
        self.common_step = state.common_step;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn tracking_controller_beats_zero_actions_and_mirror_commutes_with_dynamics() {
        let cfg = PointMassConfig::default();
        let mut env = PointMassEnv::new(&cfg, 4);
        let obs = env.reset(3).unwrap();
        // A proportional controller on (v* − v) earns more than doing nothing.
        let mut good = 0.0;
        let mut o = obs.obs.clone();
        for _ in 0..100 {
            let a: Vec<f32> = o
                .chunks(OBS)
                .flat_map(|r| [(r[0] - r[2]) * 2.0, (r[1] - r[3]) * 2.0])
                .collect();
            let s = env.step(&a).unwrap();
            good += s.rewards.iter().sum::<f32>();
            o = s.obs.obs;
        }
        let mut env0 = PointMassEnv::new(&cfg, 4);
        env0.reset(3).unwrap();
        let mut idle = 0.0;
        for _ in 0..100 {
            idle += env0.step(&[0.0; 8]).unwrap().rewards.iter().sum::<f32>();
        }
        assert!(good > idle * 1.5 + 10.0, "good {good} idle {idle}");
        // Mirroring the state then stepping with the mirrored action equals stepping then mirroring.
        let m = env.mirror().unwrap();
        let mut e1 = PointMassEnv::new(&cfg, 1);
        e1.reset(5).unwrap();
        let mut e2 = e1.clone();
        let b = &mut e2.bodies[0];
        b.v[1] = -b.v[1];
        b.cmd[1] = -b.cmd[1];
        b.p[1] = -b.p[1];
        let a = [0.3_f32, 0.7];
        let s1 = e1.step(&a).unwrap();
        let s2 = e2.step(&m.action.apply(&a)).unwrap();
        let mirrored = m.obs.apply(&s1.obs.obs);
        for (x, y) in mirrored.iter().zip(&s2.obs.obs) {
            assert!((x - y).abs() < 1e-6);
        }
        assert!((s1.rewards[0] - s2.rewards[0]).abs() < 1e-6);
    }
}
