//! `hexo demo`: the main job on its built-in default, segment by segment.
//!
//! 1. **robot** (`--stage robot`): the G1 + Inspire robot stands for 10 s under joint PD while
//!    both arms and all fingers move through a scripted motion; the three robot cameras render;
//!    everything goes into a rerun recording (`demo.rrd`).
//! 2. **pipeline** (`--stage pipeline`): the paper's data path on the simulated exoskeleton
//!    wearer: record PlaceToy and Walk & PlaceToy episodes (hexo-wearer), convert them to a
//!    LeRobot v3.0 dataset (calibrate → retarget → odometry → commands), run the quality report
//!    with the MuJoCo self-collision replay, compare the dataset with the ground truth, and
//!    write a rerun recording of one episode (`pipeline.rrd`).
//!
//! 3. **retarget** (`--stage retarget`): human motion (a built-in reach-and-grasp and, where
//!    `../shared/data/mocap` is present, a CMU clip) → virtual exoskeleton → joint-space
//!    retargeting onto the G1, with the Cartesian-IK baseline for comparison (`retarget/`).
//! 4. **controller** (`--stage controller`): the committed RL balance controller gets scripted
//!    stand / walk / turn / squat commands while the arms move (`controller/play.rrd`); the
//!    printed tracking errors show how far it follows them (today's checkpoint balances but
//!    stays in place).

use std::path::PathBuf;
use std::time::Instant;

use anyhow::Context as _;
use hexo_robot::{
    BODY_JOINTS, HAND_JOINTS, NUM_BODY_JOINTS, NUM_HAND_JOINTS, RobotDescription, SceneConfig,
    Side, joints,
};
use hexo_sim::{SimData, SimModel, StepStatus};

/// Arguments of `hexo demo`.
#[derive(clap::Args)]
pub struct DemoArgs {
    /// Output folder (recording, images).
    #[arg(long, default_value = "out/demo")]
    out: PathBuf,
    /// Simulated seconds.
    #[arg(long, default_value_t = 10.0)]
    seconds: f64,
    /// Camera frames per second (each frame renders all three cameras).
    #[arg(long, default_value_t = 5.0)]
    camera_hz: f64,
    /// Camera image width, pixels.
    #[arg(long, default_value_t = 320)]
    width: usize,
    /// Camera image height, pixels.
    #[arg(long, default_value_t = 240)]
    height: usize,
    /// Skip camera rendering (no EGL needed).
    #[arg(long)]
    no_render: bool,
    /// Which segments run.
    #[arg(long, value_enum, default_value = "all")]
    stage: Stage,
    /// PlaceToy episodes the pipeline records (plus one Walk & PlaceToy episode).
    #[arg(long, default_value_t = 2)]
    episodes: u32,
    /// Seed of the pipeline's episodes.
    #[arg(long, default_value_t = 0)]
    seed: u64,
}

/// Segments of the demo.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum Stage {
    /// Every segment.
    All,
    /// The robot standing, cameras, rerun recording.
    Robot,
    /// Exoskeleton recordings → dataset → quality report → ground truth.
    Pipeline,
    /// Human motion → virtual exoskeleton → G1 joint trajectory (and the Cartesian baseline).
    Retarget,
    /// The RL balance controller in sim.
    Controller,
}

/// Runs the demo's segments.
///
/// # Errors
/// The first segment that fails.
pub fn run(args: &DemoArgs) -> anyhow::Result<()> {
    let started = Instant::now();
    if matches!(args.stage, Stage::All | Stage::Robot) {
        robot_segment(args)?;
    }
    if matches!(args.stage, Stage::All | Stage::Pipeline) {
        crate::cmd_demo_pipeline::run(&crate::cmd_demo_pipeline::PipelineArgs {
            out: args.out.clone(),
            episodes: args.episodes,
            seed: args.seed,
            width: args.width,
            height: args.height,
            cameras: !args.no_render,
        })?;
    }
    if matches!(args.stage, Stage::All | Stage::Retarget) {
        println!(
            "\nhexo demo — retargeting: human motion → virtual exoskeleton → G1 (joint space vs. Cartesian IK)"
        );
        print!("{}", crate::cmd_retarget::demo_segment(&args.out)?);
    }
    if matches!(args.stage, Stage::All | Stage::Controller) {
        println!(
            "\nhexo demo — the RL balance controller on scripted stand / walk / turn / squat commands, arms moving (an early checkpoint: it balances, it does not yet follow the commands)"
        );
        println!("{}", crate::cmd_controller::demo_segment(&args.out)?);
    }
    println!(
        "\nhexo demo: total wall time {:.1} s",
        started.elapsed().as_secs_f64()
    );
    Ok(())
}

/// The scripted upper-body motion: smooth sinusoids around the standing pose, within limits.
fn arm_targets(t: f64) -> [f64; NUM_BODY_JOINTS] {
    let mut q = joints::default_pose();
    let ramp = (t / 1.0).min(1.0); // ease in over the first second
    let w = 2.0 * std::f64::consts::PI;
    for side in Side::BOTH {
        let s = if side == Side::Left { 1.0 } else { -1.0 };
        let [sp, sr, sy, el, wr, wp, wy] = joints::arm_indices(side);
        // Swing forward and back about the hanging pose: a PD-held robot (no balance controller
        // yet at this stage) tips over when both arms stay raised forward.
        q[sp] += ramp * -0.5 * (w * 0.25 * t).sin();
        q[sr] += ramp * s * 0.25 * (w * 0.2 * t).sin();
        q[sy] += ramp * 0.4 * (w * 0.3 * t).sin();
        q[el] += ramp * 0.4 * (w * 0.25 * t).sin();
        q[wr] += ramp * 0.6 * (w * 0.4 * t).sin();
        q[wp] += ramp * 0.4 * (w * 0.35 * t).sin();
        q[wy] += ramp * 0.3 * (w * 0.45 * t).sin();
    }
    let mut out = q;
    for (i, j) in BODY_JOINTS.iter().enumerate() {
        out[i] = j.clamp(q[i]);
    }
    out
}

/// Finger commands in [0, 1] (1 = open): a wave through the fingers, opening and closing.
fn hand_commands(t: f64) -> [f64; NUM_HAND_JOINTS] {
    let mut c = [1.0; NUM_HAND_JOINTS];
    for (i, slot) in c.iter_mut().enumerate() {
        #[allow(clippy::cast_precision_loss)]
        let phase = (i % 6) as f64 * 0.35;
        *slot = 0.5 + 0.5 * (2.0 * std::f64::consts::PI * 0.5 * t + phase).cos();
    }
    c
}

fn robot_segment(args: &DemoArgs) -> anyhow::Result<()> {
    let started = Instant::now();
    std::fs::create_dir_all(&args.out)
        .with_context(|| format!("creating {}", args.out.display()))?;
    println!(
        "hexo demo: G1 + Inspire hands standing, arms and fingers moving, cameras, rerun recording"
    );

    let desc = RobotDescription::load(&hexo_robot::default_assets_dir())
        .context("loading the robot description")?;
    let cfg = SceneConfig::default();
    let model = SimModel::robot(&desc, &cfg).context("compiling the robot scene")?;
    let idx = model.robot_indices()?.clone();
    let mut data = SimData::new(&model);

    let rrd = args.out.join("demo.rrd");
    let rec = hexo_viz::save_to("hexo_demo", &rrd)?;
    rec.log_static("world", &rerun::ViewCoordinates::RIGHT_HAND_Z_UP())?;
    let scene = hexo_viz::SceneLogger::new(&rec, &model, "world/robot", &[2])?;

    #[cfg(feature = "render")]
    let mut renderer = if args.no_render {
        None
    } else {
        Some(
            hexo_sim::render::Renderer::new(&model, args.width, args.height)
                .context("creating the camera renderer")?,
        )
    };

    let dt = model.timestep;
    #[allow(clippy::cast_possible_truncation, clippy::cast_sign_loss)]
    let steps = (args.seconds / dt).round() as usize;
    #[allow(clippy::cast_possible_truncation, clippy::cast_sign_loss)]
    let cam_every = ((1.0 / args.camera_hz.max(1e-3)) / dt).round().max(1.0) as usize;
    #[allow(clippy::cast_possible_truncation, clippy::cast_sign_loss)]
    let pose_every = ((1.0 / 30.0) / dt).round().max(1.0) as usize;

    let bar = indicatif::ProgressBar::new(steps as u64);
    bar.set_style(
        indicatif::ProgressStyle::with_template(
            "{spinner} {msg:<10} [{bar:40}] {pos}/{len} steps ({eta})",
        )
        .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar()),
    );
    bar.set_message("simulate");

    let mut zmin = f64::MAX;
    let mut zmax = f64::MIN;
    let mut z_start = None;
    let mut arm_err_max = 0.0_f64;
    let mut arm_err_sq = 0.0;
    let mut arm_err_n = 0usize;
    let mut hand_err_max = 0.0_f64;
    let mut frames = 0usize;
    let mut render_time = 0.0;
    let mut image = hexo_sim::render::Image {
        width: 0,
        height: 0,
        rgb: Vec::new(),
    };
    let physics_start = Instant::now();
    let mut physics_time = 0.0;

    for k in 0..steps {
        let t = data.time();
        let q_des = arm_targets(t);
        let hand_cmd = hand_commands(t);
        let tick = Instant::now();
        data.step1();
        data.set_body_ctrl(&q_des)?;
        data.set_hand_command(&hand_cmd)?;
        if let StepStatus::Reset(e) = data.step2() {
            tracing::warn!("{e}");
        }
        physics_time += tick.elapsed().as_secs_f64();

        let z = data.base_pose()?.translation.z;
        if k > 40 {
            z_start.get_or_insert(z);
            zmin = zmin.min(z);
            zmax = zmax.max(z);
        }
        let q = data.body_q()?;
        if t > 1.5 {
            for side in Side::BOTH {
                for i in joints::arm_indices(side) {
                    let e = (q[i] - q_des[i]).abs();
                    arm_err_max = arm_err_max.max(e);
                    arm_err_sq += e * e;
                    arm_err_n += 1;
                }
            }
            let hq = data.hand_q()?;
            for (i, h) in HAND_JOINTS.iter().enumerate() {
                // Fingers are slow, low-gain position servos: compare with the target of 0.3 s ago.
                let lagged = h.denormalise(hand_commands(t - 0.3)[i]);
                hand_err_max = hand_err_max.max((hq[i] - lagged).abs() / (h.upper - h.lower));
            }
        }

        if k % pose_every == 0 {
            rec.set_duration_secs("sim_time", data.time());
            scene.log_poses(&rec, &data)?;
            hexo_viz::log_scalar(&rec, "metrics/pelvis_height_m", z)?;
            for side in Side::BOTH {
                let [sp, _, _, el, _, _, _] = joints::arm_indices(side);
                for (i, label) in [(sp, "shoulder_pitch"), (el, "elbow")] {
                    hexo_viz::log_scalar(
                        &rec,
                        &format!("joints/{}_{label}/target", side.name()),
                        q_des[i],
                    )?;
                    hexo_viz::log_scalar(
                        &rec,
                        &format!("joints/{}_{label}/actual", side.name()),
                        q[i],
                    )?;
                }
            }
            let hq = data.hand_q()?;
            hexo_viz::log_scalar(
                &rec,
                "hands/R_index/target",
                HAND_JOINTS[9].denormalise(hand_cmd[9]),
            )?;
            hexo_viz::log_scalar(&rec, "hands/R_index/actual", hq[9])?;
        }
        #[cfg(feature = "render")]
        if let Some(r) = renderer.as_mut()
            && k % cam_every == 0
        {
            bar.set_message("render");
            rec.set_duration_secs("sim_time", data.time());
            for (cam, spec) in idx.cameras.iter().zip(hexo_robot::CAMERAS) {
                let tick = Instant::now();
                r.render_into(&mut data, *cam, &mut image)?;
                render_time += tick.elapsed().as_secs_f64();
                hexo_viz::log_rgb(
                    &rec,
                    &format!("cameras/{}", spec.name),
                    image.width,
                    image.height,
                    &image.rgb,
                )?;
                frames += 1;
            }
            bar.set_message("simulate");
        }
        bar.inc(1);
    }
    bar.finish_and_clear();
    rec.flush_blocking().ok();
    let _ = physics_start;

    #[allow(clippy::cast_precision_loss)]
    let arm_rms = (arm_err_sq / arm_err_n.max(1) as f64).sqrt();
    let z0 = z_start.unwrap_or(0.0);
    println!("\nsummary");
    println!(
        "  simulated        {:.1} s in {} steps of {} ms (MuJoCo {})",
        args.seconds,
        steps,
        dt * 1e3,
        hexo_sim::MUJOCO_VERSION
    );
    println!(
        "  model            nq {}  nv {}  nu {}  ({} body + {} hand actuators)",
        model.nq(),
        model.nv(),
        model.nu(),
        NUM_BODY_JOINTS,
        NUM_HAND_JOINTS
    );
    println!(
        "  physics          {:.1} µs/step, {:.0}× real time",
        physics_time / f64::from(u32::try_from(steps).unwrap_or(u32::MAX)) * 1e6,
        args.seconds / physics_time.max(1e-9)
    );
    println!(
        "  pelvis height    {z0:.3} m at start, range [{zmin:.3}, {zmax:.3}] m (Δ {:.1} mm)",
        1e3 * (zmax - zmin)
    );
    println!(
        "  arm tracking     RMS {:.2}°, max {:.2}° (PD hold gains, moving targets)",
        arm_rms.to_degrees(),
        arm_err_max.to_degrees()
    );
    println!(
        "  finger tracking  max {:.0} % of range vs. target 0.3 s earlier",
        100.0 * hand_err_max
    );
    println!(
        "  bad states       {} (reset and counted)",
        data.health.resets
    );
    if frames > 0 {
        #[allow(clippy::cast_precision_loss)]
        let per = render_time / frames as f64 * 1e3;
        println!(
            "  cameras          {frames} images ({} cameras, {}x{}), {per:.1} ms/image",
            idx.cameras.len(),
            args.width,
            args.height
        );
    }
    println!(
        "  recording        {}  (open with: rerun {})",
        rrd.display(),
        rrd.display()
    );
    println!(
        "  wall time        {:.1} s",
        started.elapsed().as_secs_f64()
    );
    Ok(())
}
