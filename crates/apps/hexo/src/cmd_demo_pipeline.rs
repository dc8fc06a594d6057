//! `hexo demo`'s pipeline segment: simulated exoskeleton recordings → LeRobot v3.0 dataset →
//! quality report → comparison with the ground truth → rerun recording of one episode.

use std::path::{Path, PathBuf};
use std::time::Instant;

use anyhow::Context as _;
use hexo_dataset::check::{CheckConfig, check_dataset, read_episode};
use hexo_dataset::convert::{ConvertOptions, NoProgress, Pipeline, convert};
use hexo_dataset::layout::action_joint_indices;
use hexo_dataset::{EpisodeRecord, Format};
use hexo_record::{EpisodeEventKind, Record, RecordingReader};
use hexo_robot::{NUM_ACTIVE_JOINTS, Side};
use hexo_wearer::batch::EpisodeSummary;
use hexo_wearer::eval::{Accuracy, CommandTruth, Converted, evaluate, truth_exo_state};
use hexo_wearer::truth::read_truth;
use hexo_wearer::{Script, WearerConfig, World};

use crate::cmd_sim_exo::{RecordExoArgs, print_summary, record};

/// What the segment needs from `hexo demo`'s arguments.
pub struct PipelineArgs {
    /// Demo output folder.
    pub out: PathBuf,
    /// PlaceToy episodes (plus one Walk & PlaceToy).
    pub episodes: u32,
    /// Seed.
    pub seed: u64,
    /// Camera width, px.
    pub width: usize,
    /// Camera height, px.
    pub height: usize,
    /// Render the cameras.
    pub cameras: bool,
}

/// Runs the segment.
///
/// # Errors
/// Recording, conversion or check failures.
pub fn run(a: &PipelineArgs) -> anyhow::Result<()> {
    println!(
        "\nhexo demo — the paper's pipeline on a simulated exoskeleton wearer: record → convert \
         (calibrate, retarget, odometry, commands) → LeRobot v3.0 → quality report"
    );
    let started = Instant::now();
    let mut summaries: Vec<EpisodeSummary> = Vec::new();
    let exo_dir = a.out.join("exo");
    for (task, n) in [("place_toy", a.episodes), ("walk_place_toy", 1)] {
        if n == 0 {
            continue;
        }
        let args = RecordExoArgs {
            task: task.to_owned(),
            episodes: n,
            seed: a.seed,
            out: exo_dir.join(task),
            config: None,
            width: u32::try_from(a.width).ok(),
            height: u32::try_from(a.height).ok(),
            no_cameras: !a.cameras,
            no_online_odometry: false,
        };
        println!("\n[record] {n} {task} episode(s) → {}", args.out.display());
        let eps = record(&args)?;
        print_summary(&eps, &args.out);
        summaries.extend(eps);
    }
    let t_record = started.elapsed().as_secs_f64();

    // Convert.
    let ds = a.out.join("dataset");
    if ds.exists() {
        std::fs::remove_dir_all(&ds)
            .with_context(|| format!("removing the old {}", ds.display()))?;
    }
    let recordings: Vec<PathBuf> = summaries.iter().map(|s| s.recording.clone()).collect();
    let options = ConvertOptions::default();
    let tick = Instant::now();
    println!(
        "\n[convert] {} recordings → {} (LeRobot v3.0, 30 fps)",
        recordings.len(),
        ds.display()
    );
    let report = convert(
        &recordings,
        &ds,
        &options,
        &Pipeline::default(),
        &mut NoProgress,
    )
    .context("converting the exoskeleton recordings")?;
    let t_convert = tick.elapsed().as_secs_f64();
    let rec_s: f64 = report.recordings.iter().map(|r| r.seconds).sum();
    for r in &report.recordings {
        for d in &r.dropped {
            println!("  {}: dropped {d}", r.path.display());
        }
    }
    println!(
        "  {} episodes, {} frames; {rec_s:.1} s of recordings in {t_convert:.1} s ({:.1}x real time)",
        report.episodes,
        report.frames,
        rec_s / t_convert.max(1e-9)
    );

    // Quality report with the MuJoCo self-collision replay.
    println!(
        "\n[check] quality report (joint limits, velocities, jumps, time gaps, flags, self-collisions)"
    );
    let tick = Instant::now();
    let robot = crate::cmd_dataset::robot_collision_model();
    let check = match &robot {
        Ok(model) => {
            let mut checker = crate::cmd_dataset::MujocoSelfCollision::new(model)?;
            check_dataset(&ds, &CheckConfig::default(), Some(&mut checker))?
        }
        Err(e) => {
            println!("  self-collision replay not run: {e}");
            check_dataset(&ds, &CheckConfig::default(), None)?
        }
    };
    print!("{}", check.table());
    let t_check = tick.elapsed().as_secs_f64();

    // Against the ground truth.
    println!("\n[truth] converted dataset vs the wearer's ground truth (median / p95)");
    let tick = Instant::now();
    let accuracy = compare_with_truth(&ds, &summaries)?;
    print_accuracy(&accuracy);
    let t_truth = tick.elapsed().as_secs_f64();

    // Rerun recording of the last (walking) episode.
    let rrd = a.out.join("pipeline.rrd");
    let tick = Instant::now();
    if let Some(last) = summaries.last() {
        log_episode(&rrd, last, &ds, summaries.len() - 1)?;
    }
    let t_rrd = tick.elapsed().as_secs_f64();

    println!("\nwhere things are");
    println!(
        "  recordings   {}  (MCAP: open in Foxglove or rerun)",
        exo_dir.display()
    );
    println!(
        "  dataset      {}  (LeRobot v3.0: LeRobotDataset(\"hexo/demo\", root=...))",
        ds.display()
    );
    if let Some(p) = check.episodes.first().and_then(|e| e.plot.as_ref()) {
        println!(
            "  report plots {}",
            p.parent().unwrap_or(Path::new(".")).display()
        );
    }
    println!(
        "  rerun        {}  (open with: rerun {})",
        rrd.display(),
        rrd.display()
    );
    println!(
        "  timings      record {t_record:.1} s, convert {t_convert:.1} s, check {t_check:.1} s, \
         truth {t_truth:.1} s, rerun {t_rrd:.1} s; segment {:.1} s",
        started.elapsed().as_secs_f64()
    );
    Ok(())
}

fn episode_records(ds: &Path) -> anyhow::Result<Vec<EpisodeRecord>> {
    let mut out = Vec::new();
    for i in 0.. {
        let p = ds.join(format!("meta/hexo/episodes/{i:06}.json"));
        if !p.exists() {
            break;
        }
        let text = std::fs::read(&p).with_context(|| format!("reading {}", p.display()))?;
        out.push(
            serde_json::from_slice(&text).with_context(|| format!("parsing {}", p.display()))?,
        );
    }
    Ok(out)
}

fn begin_time(recording: &Path) -> anyhow::Result<hexo_core::Time> {
    let reader = RecordingReader::open(recording)?;
    for e in reader {
        if let Record::Episode(ev) = e?.record
            && ev.kind == EpisodeEventKind::Begin
        {
            return Ok(ev.stamp);
        }
    }
    anyhow::bail!("{}: no episode begin event", recording.display())
}

/// Per dataset episode: (summary index, accuracy).
fn compare_with_truth(
    ds: &Path,
    summaries: &[EpisodeSummary],
) -> anyhow::Result<Vec<(String, Accuracy)>> {
    let ik =
        hexo_retarget::G1ArmIk::new().context("loading the G1 arm model for the comparison")?;
    let exo = hexo_exo::ExoModel::default_model()?;
    let fk = |side: Side, q: &[f64; 7]| {
        let s = ik.segments(side, q);
        [
            s.torso_from_upper_arm,
            s.torso_from_forearm,
            s.torso_from_hand,
        ]
    };
    let idx = action_joint_indices();
    let mut out = Vec::new();
    for ep in episode_records(ds)? {
        let Some(s) = summaries.iter().find(|s| {
            s.recording.file_name().and_then(|n| n.to_str()) == Some(ep.recording.as_str())
                && ep.task == s.params.task.text()
        }) else {
            continue;
        };
        let truth = read_truth(&s.truth)?;
        let data = read_episode(ds, Format::LeRobotV3, &ep)?;
        let begin = begin_time(&s.recording)?;
        let frames: Vec<Converted> = data
            .actions
            .iter()
            .zip(&data.states)
            .enumerate()
            .map(|(k, (a, st))| {
                let mut targets = [0.0; NUM_ACTIVE_JOINTS];
                for (t, v) in targets.iter_mut().zip(st) {
                    *t = f64::from(*v);
                }
                for (j, &i) in idx.iter().enumerate() {
                    targets[i] = f64::from(a[j]);
                }
                let n = idx.len();
                #[allow(clippy::cast_possible_wrap)]
                Converted {
                    t: hexo_core::Time(begin.0 + k as i64 * 1_000_000_000 / 30),
                    targets,
                    base: [a[n], a[n + 1], a[n + 2], a[n + 3]].map(f64::from),
                }
            })
            .collect();
        let mut rt = hexo_retarget::Retargeter::new(
            hexo_retarget::RetargetConfig::default(),
            &exo,
            hexo_retarget::G1ArmIk::new()?,
        )?;
        let mut ideal =
            |row: &hexo_wearer::truth::TruthRow| rt.step(&truth_exo_state(&exo, row)).0.active();
        let acc = evaluate(
            &truth,
            &frames,
            &fk,
            Some(&mut ideal),
            &CommandTruth::default(),
        );
        out.push((format!("{} {}", s.params.task.name(), s.params.index), acc));
    }
    Ok(out)
}

fn print_accuracy(rows: &[(String, Accuracy)]) {
    println!(
        "  {:<17} {:>6} {:>13} {:>13} {:>13} {:>15} {:>15} {:>11} {:>11} {:>11}",
        "episode",
        "frames",
        "upper arm °",
        "forearm °",
        "hand °",
        "arm joints rad",
        "hand joints",
        "vx m/s",
        "ωz rad/s",
        "h m"
    );
    for (name, a) in rows {
        println!(
            "  {:<17} {:>6} {:>6.2}/{:<6.2} {:>6.2}/{:<6.2} {:>6.2}/{:<6.2} {:>7.3}/{:<7.3} {:>7.3}/{:<7.3} {:>5.3}/{:<5.3} {:>5.3}/{:<5.3} {:>5.3}/{:<5.3}",
            name,
            a.frames,
            a.upper_arm_deg.median,
            a.upper_arm_deg.p95,
            a.forearm_deg.median,
            a.forearm_deg.p95,
            a.hand_deg.median,
            a.hand_deg.p95,
            a.arm_joint_rad.median,
            a.arm_joint_rad.p95,
            a.hand_joint_rad.median,
            a.hand_joint_rad.p95,
            a.vx.median,
            a.vx.p95,
            a.yaw_rate.median,
            a.yaw_rate.p95,
            a.height.median,
            a.height.p95,
        );
    }
}

/// A rerun recording of one episode: the wearer's scene moving, the LiDAR scans in the world,
/// the three cameras, and the converted targets and commands.
fn log_episode(
    rrd: &Path,
    s: &EpisodeSummary,
    ds: &Path,
    dataset_index: usize,
) -> anyhow::Result<()> {
    let cfg = WearerConfig::default();
    let world = World::new(&cfg)?;
    let script = Script::new(s.params.clone(), &cfg, &world.layout, &world.arms)?;
    let rec = hexo_viz::save_to("hexo_demo_pipeline", rrd)?;
    rec.log_static("world", &rerun::ViewCoordinates::RIGHT_HAND_Z_UP())?;
    let scene = hexo_viz::SceneLogger::new(&rec, &world.model, "world/scene", &[0])?;
    let mut data = hexo_sim::SimData::new(&world.model);
    let mount = cfg.body.torso_from_lidar();
    let mut next_pose = 0.0;
    let mut image_count = [0u64; 3];
    let reader = RecordingReader::open(&s.recording)?;
    for e in reader {
        let e = e?;
        let t = e.log_time.as_secs_f64();
        rec.set_duration_secs("time", t);
        match e.record {
            Record::Image(img) => {
                let k = img.camera.index();
                image_count[k] += 1;
                if image_count[k] % 2 == 1 {
                    rec.log(
                        format!("cameras/{}", img.camera.name()),
                        &rerun::EncodedImage::from_file_contents(img.data),
                    )?;
                }
            }
            Record::Lidar(scan) => {
                let pose = script.carrier.frame(t, &mount).pose;
                let pts: Vec<[f32; 3]> = scan
                    .points
                    .iter()
                    .step_by(3)
                    .filter(|p| p.position.norm() > 0.3)
                    .map(|p| {
                        let w = pose * nalgebra::Point3::from(p.position.cast::<f64>());
                        #[allow(clippy::cast_possible_truncation)]
                        [w.x as f32, w.y as f32, w.z as f32]
                    })
                    .collect();
                rec.log(
                    "world/lidar",
                    &rerun::Points3D::new(pts).with_radii([0.01f32]),
                )?;
            }
            _ => {}
        }
        if t >= next_pose {
            next_pose = t + 1.0 / 15.0;
            let state = script.state(t);
            hexo_wearer::world::pose_data(&world, &mut data, &state);
            scene.log_poses(&rec, &data)?;
        }
    }
    // The dataset episode's targets and commands, on the same clock.
    if let Some(ep) = episode_records(ds)?
        .into_iter()
        .find(|e| e.index == dataset_index)
    {
        let d = read_episode(ds, Format::LeRobotV3, &ep)?;
        let names = hexo_dataset::layout::action_names();
        for (k, a) in d.actions.iter().enumerate() {
            #[allow(clippy::cast_precision_loss)]
            rec.set_duration_secs("time", script.t_begin + k as f64 / 30.0);
            for (j, name) in names.iter().enumerate() {
                if name.contains("Shoulder") || name.contains("Elbow") || name.starts_with("base_")
                {
                    hexo_viz::log_scalar(&rec, &format!("action/{name}"), f64::from(a[j]))?;
                }
            }
        }
    }
    rec.flush_blocking().ok();
    Ok(())
}
