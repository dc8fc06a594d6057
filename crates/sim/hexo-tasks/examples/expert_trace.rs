//! Traces one PlaceToy expert trial: phase changes, hand tracking error, toy height, contacts.
//! `cargo run --release -p hexo-tasks --example expert_trace -- SEED INDEX`

use hexo_tasks::desc::ObjectSet;
use hexo_tasks::expert::{ExpertConfig, PlaceExpert};
use hexo_tasks::robot::{KinematicLowerBody, RobotTaskModel, RobotTrial};
use hexo_tasks::success::Verdict;
use hexo_tasks::{Library, TaskSample};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let mut args = std::env::args().skip(1);
    let seed: u64 = args.next().map_or(Ok(0), |s| s.parse())?;
    let index: u32 = args.next().map_or(Ok(0), |s| s.parse())?;
    let lib = Library::builtin()?;
    let model = RobotTaskModel::new(lib, "place_toy", ObjectSet::Train)?;
    let objs: Vec<_> = model.objects.iter().collect();
    let (sample, rng) = TaskSample::draw(&model.task, &model.scene, &objs, seed, index);
    println!(
        "{} on the {} at ({:.3}, {:.3}) yaw {:.0}°, tempo {:.2}",
        sample.object,
        sample.side.name(),
        sample.object_xy[0],
        sample.object_xy[1],
        sample.object_yaw.to_degrees(),
        sample.speed
    );
    let mut trial = RobotTrial::new(&model, sample, Box::new(KinematicLowerBody::standing()))?;
    let mut expert = PlaceExpert::new(&trial, rng, ExpertConfig::default())?;
    let k = usize::from(trial.sample.side == hexo_robot::Side::Right);
    let mut phase = expert.phase();
    let started = std::time::Instant::now();
    let mut worst = 0.0_f64;
    while trial.time() < model.task.time_limit_s {
        let (base, upper) = expert.act(&trial)?;
        let v = trial.step(&base, &upper)?;
        let p = trial.privileged();
        let q = trial.data.body_q()?;
        let a = hexo_robot::joints::arm_indices(trial.sample.side);
        let idx = [a[0], a[1], a[2], a[3], a[4], a[5], a[6], 12, 14];
        let errs: Vec<f64> = idx.iter().map(|&i| q[i] - upper.body[i]).collect();
        let err = errs.iter().map(|e| e.abs()).fold(0.0, f64::max);
        worst = worst.max(err);
        let step = trial.data.steps();
        if expert.phase() != phase || step % 100 == 0 || v != Verdict::Pending {
            let o = p.world_from_object.translation.vector;
            let h = p.world_from_hand[k].translation.vector;
            println!(
                "t {:6.2} {:>9?} toy ({:.3} {:.3} {:.3}) v {:.3} hand ({:.3} {:.3} {:.3}) touch {:?} max joint err {:.3} {:?} errs {:.2?} ncon {}",
                p.t,
                expert.phase(),
                o.x,
                o.y,
                o.z,
                p.object_velocity.norm(),
                h.x,
                h.y,
                h.z,
                p.touching,
                worst,
                v,
                errs,
                trial.data.mj.contact().len()
            );
            if std::env::var_os("FORCES").is_some() {
                let ri = model.sim.robot_indices()?;
                for &j in &idx {
                    let d = ri.body_dof[j];
                    println!(
                        "    {:<28} q {:+.3} target {:+.3} act {:+.3} constraint {:+.3} passive {:+.3} applied {:+.3} bias {:+.3}",
                        hexo_robot::BODY_JOINTS[j].name,
                        q[j],
                        upper.body[j],
                        trial.data.mj.qfrc_actuator()[d],
                        trial.data.mj.qfrc_constraint()[d],
                        trial.data.mj.qfrc_passive()[d],
                        trial.data.mj.qfrc_applied()[d],
                        trial.data.mj.qfrc_bias()[d]
                    );
                }
            }
            if std::env::var_os("CONTACTS").is_some() {
                for c in trial.data.mj.contact() {
                    let n = |g: i32| {
                        model
                            .sim
                            .name(
                                hexo_sim::ObjKind::mjOBJ_GEOM,
                                usize::try_from(g).unwrap_or(0),
                            )
                            .unwrap_or_default()
                    };
                    println!("    {} – {} dist {:.4}", n(c.geom1), n(c.geom2), c.dist);
                }
            }
            worst = 0.0;
            phase = expert.phase();
        }
        if v != Verdict::Pending {
            break;
        }
    }
    println!(
        "{:?}; wall {:.2} s for {:.2} s simulated",
        expert.log,
        started.elapsed().as_secs_f64(),
        trial.time()
    );
    Ok(())
}
