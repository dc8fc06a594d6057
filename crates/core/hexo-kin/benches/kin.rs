//! Criterion benchmarks: FK of a 30-body humanoid, Jacobians, the general IK and the fixed-size
//! sub-chain solves that run per frame at 500 Hz. Run with `cargo bench -p hexo-kin`.
//!
//! `HEXO_BENCH_CPU_TIME=1 cargo bench -p hexo-kin` measures the benchmark thread's CPU time
//! (`/proc/thread-self/schedstat`) instead of wall time, under ids prefixed `cpu/` (wall-time ids are prefixed `wall/`): on a shared,
//! oversubscribed machine wall time mostly measures the other tenants. The kernel updates that
//! counter at scheduler ticks and switches, so single samples can be off by up to a tick; the
//! median over criterion's 100 samples of tens of ms each is not.
#![expect(clippy::unwrap_used)] // acceptable in benchmarks
#![allow(missing_docs)]

#[path = "../tests/common/mod.rs"]
mod common;

use std::hint::black_box;

use common::{humanoid_30, random_q};
use criterion::measurement::{Measurement, ValueFormatter};
use criterion::{BenchmarkGroup, Criterion, SamplingMode, Throughput};
use hexo_kin::*;
use nalgebra::Matrix6xX;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// A pool of reproducible problems, cycled through so timings are not one lucky case.
const POOL: usize = 64;

/// CPU time of the calling thread in ns (Linux), see the module docs.
struct ThreadCpuTime;

fn thread_cpu_ns() -> u64 {
    std::fs::read_to_string("/proc/thread-self/schedstat")
        .ok()
        .and_then(|s| s.split_whitespace().next().and_then(|v| v.parse().ok()))
        .unwrap_or(0)
}

struct NsFormatter;

impl ValueFormatter for NsFormatter {
    fn scale_values(&self, typical: f64, values: &mut [f64]) -> &'static str {
        let (factor, unit) = if typical < 1e3 {
            (1.0, "ns")
        } else if typical < 1e6 {
            (1e-3, "µs")
        } else {
            (1e-6, "ms")
        };
        values.iter_mut().for_each(|v| *v *= factor);
        unit
    }
    fn scale_throughputs(
        &self,
        _typical: f64,
        _throughput: &Throughput,
        _values: &mut [f64],
    ) -> &'static str {
        ""
    }
    fn scale_for_machines(&self, _values: &mut [f64]) -> &'static str {
        "ns"
    }
}

impl Measurement for ThreadCpuTime {
    type Intermediate = u64;
    type Value = u64;
    fn start(&self) -> u64 {
        thread_cpu_ns()
    }
    fn end(&self, start: u64) -> u64 {
        // A sample between two counter updates would read 0; criterion rejects zeros.
        thread_cpu_ns().saturating_sub(start).max(1)
    }
    fn add(&self, a: &u64, b: &u64) -> u64 {
        a + b
    }
    fn zero(&self) -> u64 {
        0
    }
    fn to_f64(&self, v: &u64) -> f64 {
        *v as f64
    }
    fn formatter(&self) -> &dyn ValueFormatter {
        &NsFormatter
    }
}

fn main() {
    if std::env::var_os("HEXO_BENCH_CPU_TIME").is_some() {
        let mut c = Criterion::default()
            .with_measurement(ThreadCpuTime)
            .measurement_time(std::time::Duration::from_secs(10))
            .configure_from_args();
        let mut g = c.benchmark_group("cpu");
        // Equal, long samples: each spans many scheduler ticks.
        g.sampling_mode(SamplingMode::Flat);
        bench_fk_jacobian(&mut g);
        bench_subchain(&mut g);
        g.finish();
        c.final_summary();
    } else {
        let mut c = Criterion::default().configure_from_args();
        let mut g = c.benchmark_group("wall");
        bench_fk_jacobian(&mut g);
        bench_subchain(&mut g);
        g.finish();
        c.final_summary();
    }
}

fn bench_fk_jacobian<M: Measurement>(g: &mut BenchmarkGroup<'_, M>) {
    let model = humanoid_30();
    let mut data = KinData::new(&model);
    let mut rng = ChaCha8Rng::seed_from_u64(0);
    let qs: Vec<Vec<f64>> = (0..POOL).map(|_| random_q(&model, &mut rng)).collect();
    let hand = model.frame_id("left_hand").unwrap();
    let mut jac = Matrix6xX::zeros(model.nv());
    let arm = model
        .joint_ids(&[
            "left_shoulder_pitch_joint",
            "left_shoulder_roll_joint",
            "left_shoulder_yaw_joint",
            "left_elbow_joint",
            "left_wrist_roll_joint",
            "left_wrist_pitch_joint",
            "left_wrist_yaw_joint",
        ])
        .unwrap();
    let mut sub = Matrix6xX::zeros(7);

    let mut i = 0;
    g.bench_function("fk/humanoid_30_bodies", |b| {
        b.iter(|| {
            i = (i + 1) % POOL;
            forward_kinematics(&model, &mut data, black_box(&qs[i])).unwrap();
        });
    });
    forward_kinematics(&model, &mut data, &qs[0]).unwrap();
    g.bench_function("jacobian/full_6x35_hand", |b| {
        b.iter(|| frame_jacobian(&model, black_box(&data), hand, &mut jac).unwrap());
    });
    g.bench_function("jacobian/subset_6x7_arm", |b| {
        b.iter(|| frame_jacobian_subset(&model, black_box(&data), hand, &arm, &mut sub).unwrap());
    });

    // General IK: 7-DoF arm, full hand pose, start 0.3 rad away from a reachable solution.
    let problems: Vec<(Vec<f64>, IkTarget)> = (0..POOL)
        .map(|_| {
            let q_true = random_q(&model, &mut rng);
            forward_kinematics(&model, &mut data, &q_true).unwrap();
            let target = IkTarget::new(hand, Goal::pose(*data.world_from_frame(hand)));
            let mut q0 = q_true.clone();
            for &j in &arm {
                q0[model.joint(j).unwrap().qpos_adr] += rng.random_range(-0.3..0.3);
            }
            (q0, target)
        })
        .collect();
    let opts = IkOptions::default();
    let mut q = problems[0].0.clone();
    g.bench_function("ik/general_7dof_pose", |b| {
        b.iter(|| {
            i = (i + 1) % POOL;
            q.copy_from_slice(&problems[i].0);
            solve_ik(&model, &mut data, &mut q, &arm, &[problems[i].1], &opts).unwrap()
        });
    });
}

fn bench_subchain<M: Measurement>(g: &mut BenchmarkGroup<'_, M>) {
    let model = humanoid_30();
    let mut data = KinData::new(&model);
    let mut rng = ChaCha8Rng::seed_from_u64(1);
    let shoulder = [
        "left_shoulder_pitch_joint",
        "left_shoulder_roll_joint",
        "left_shoulder_yaw_joint",
    ]
    .map(|n| model.joint_id(n).unwrap());
    let wrist = [
        "left_wrist_roll_joint",
        "left_wrist_pitch_joint",
        "left_wrist_yaw_joint",
    ]
    .map(|n| model.joint_id(n).unwrap());
    let upper_arm = model.body_id("left_shoulder_yaw_link").unwrap();
    let hand = model.frame_id("left_hand").unwrap();
    let q = random_q(&model, &mut rng);
    forward_kinematics(&model, &mut data, &q).unwrap();
    let sh = SubChain::<3>::extract(&model, &data, shoulder, upper_arm).unwrap();
    let wr = SubChain::<3>::extract(&model, &data, wrist, hand).unwrap();
    let opts = IkOptions::default();

    let sample = |chain: &SubChain<3>, rng: &mut ChaCha8Rng| -> [f64; 3] {
        let (lo, hi) = chain.limits();
        std::array::from_fn(|k| rng.random_range(0.8 * lo[k]..0.8 * hi[k]))
    };
    // (goal, warm start 2° per joint off as between 500 Hz ticks, cold start at zero)
    let make = |chain: &SubChain<3>, rng: &mut ChaCha8Rng, pose: bool| -> Vec<(Goal, [f64; 3])> {
        (0..POOL)
            .map(|_| {
                let q_true = sample(chain, rng);
                let x = chain.fk(&q_true);
                let goal = if pose {
                    Goal::pose(x)
                } else {
                    Goal::orientation(x.rotation)
                };
                let warm: [f64; 3] =
                    std::array::from_fn(|k| q_true[k] + rng.random_range(-0.035..0.035));
                (goal, warm)
            })
            .collect()
    };
    let sh_ori = make(&sh, &mut rng, false);
    let wr_ori = make(&wr, &mut rng, false);
    let wr_pose = make(&wr, &mut rng, true);

    let qs: Vec<[f64; 3]> = (0..POOL).map(|_| sample(&sh, &mut rng)).collect();
    let mut i = 0;
    g.bench_function("subchain3/fk", |b| {
        b.iter(|| {
            i = (i + 1) % POOL;
            sh.fk(black_box(&qs[i]))
        });
    });
    g.bench_function("subchain3/jacobian", |b| {
        b.iter(|| {
            i = (i + 1) % POOL;
            sh.jacobian(black_box(&qs[i]))
        });
    });
    for (name, chain, problems) in [
        ("subchain3/shoulder_orientation_warm", &sh, &sh_ori),
        ("subchain3/wrist_orientation_warm", &wr, &wr_ori),
        ("subchain3/wrist_pose_warm", &wr, &wr_pose),
    ] {
        g.bench_function(name, |b| {
            b.iter(|| {
                i = (i + 1) % POOL;
                chain
                    .solve(black_box(&problems[i].0), problems[i].1, &opts)
                    .unwrap()
            });
        });
    }
    // The closed form on the same shoulder problems (against the warm damped solve above).
    let sh_rot: Vec<_> = sh_ori
        .iter()
        .map(|(goal, _)| goal.world_from_target.rotation)
        .collect();
    g.bench_function("subchain3/shoulder_orientation_closed_form", |b| {
        b.iter(|| {
            i = (i + 1) % POOL;
            sh.orientation_solutions(black_box(&sh_rot[i]))
        });
    });
    g.bench_function("subchain3/shoulder_orientation_cold", |b| {
        b.iter(|| {
            i = (i + 1) % POOL;
            sh.solve(black_box(&sh_ori[i].0), [0.0; 3], &opts).unwrap()
        });
    });
    g.bench_function("subchain3/wrist_pose_cold", |b| {
        b.iter(|| {
            i = (i + 1) % POOL;
            wr.solve(black_box(&wr_pose[i].0), [0.0; 3], &opts).unwrap()
        });
    });

    // Baseline: the same shoulder problems through the general solver on the full model.
    let mut qf = data.q().to_vec();
    let adr = shoulder.map(|j| model.joint(j).unwrap().qpos_adr);
    g.bench_function("baseline/general_solver_shoulder_orientation_warm", |b| {
        b.iter(|| {
            i = (i + 1) % POOL;
            for k in 0..3 {
                qf[adr[k]] = sh_ori[i].1[k];
            }
            let t = IkTarget::new(upper_arm, sh_ori[i].0);
            solve_ik(&model, &mut data, &mut qf, &shoulder, &[t], &opts).unwrap()
        });
    });
}
