//! `hexo retarget`: recorded human motion → virtual exoskeleton → home capture → decoding →
//! joint-space retargeting onto the G1 (`hexo_retarget::MotionRetargeter`), written as a G1
//! joint trajectory (CSV or parquet by extension) plus a rerun recording of the human skeleton
//! and the G1 side by side with the tracking errors. `--compare` also runs the Cartesian
//! end-effector IK baseline and reports where each method puts the G1's elbow.
//!
//! The tracking errors ("vs the source") are measured against the source motion itself: the
//! segment directions of the file's own joint positions against G1 FK of the written joints
//! (`hexo_retarget::fidelity`); the frames the G1 could not follow are listed one by one.
//!
//! Beside OUT go `<stem>.config.toml` (the resolved offline configuration and the source),
//! `<stem>.calibration.toml` (the home capture's calibration) and `<stem>.unreachable.csv`
//! (every arm and frame off the source by more than [`NOT_FOLLOWED_DEG`] in upper arm, forearm,
//! elbow angle or hand, with the joints at a limit or velocity-limited and the error left).

use std::path::{Path, PathBuf};
use std::time::Instant;

use anyhow::{Context as _, bail};
use hexo_exo::human::bvh::{Bvh, BvhMapping};
use hexo_exo::human::deepmimic::DeepMimic;
use hexo_exo::{ExoModel, HumanMotion, Skeleton, StickFigure};
use hexo_retarget::compare::{FrameElbows, Reference, human_arm_points};
use hexo_retarget::fidelity::unreachable_summary;
use hexo_retarget::{
    CartesianConfig, ElbowComparison, ErrorStats, FrameDiagnostics, G1ArmIk, MotionRetargeter,
    OfflineConfig, RobotTargets, SourceComparison, SourceErrors, Trajectory, Unreachable,
};
use hexo_robot::joints::{active_joint_names, arm_indices};
use hexo_robot::{RobotDescription, RobotKinematics, SceneConfig, Side};
use hexo_sim::{SimData, SimModel};
use nalgebra::{Isometry3, Point3, Translation3, UnitQuaternion, Vector3};

/// Arguments of `hexo retarget`.
#[derive(clap::Args)]
pub struct RetargetArgs {
    /// Human motion as BVH (CMU, LAFAN1, Mixamo, SMPL-style skeletons).
    #[arg(
        long,
        required_unless_present = "deepmimic",
        conflicts_with = "deepmimic"
    )]
    bvh: Option<PathBuf>,
    /// Human motion as a DeepMimic clip (`humanoid3d_*.txt`).
    #[arg(long)]
    deepmimic: Option<PathBuf>,
    /// How the BVH skeleton maps onto the arms (TOML, `hexo_exo::human::bvh::BvhMapping`;
    /// default: CMU / LAFAN / Mixamo / SMPL names, unit and up axis detected).
    #[arg(long, requires = "bvh")]
    bvh_mapping: Option<PathBuf>,
    /// Exoskeleton description (TOML; default: the built-in one sized to the G1 arm).
    #[arg(long)]
    exo: Option<PathBuf>,
    /// Offline configuration (TOML, `hexo_retarget::OfflineConfig`: virtual exoskeleton noise,
    /// decoder, retargeting; default: the built-in defaults).
    #[arg(long)]
    config: Option<PathBuf>,
    /// The G1 joint trajectory to write: `.csv` or `.parquet`.
    #[arg(long)]
    out: PathBuf,
    /// Rerun recording (default: `<OUT stem>.rrd` beside OUT).
    #[arg(long)]
    rrd: Option<PathBuf>,
    /// Do not write a rerun recording.
    #[arg(long, conflicts_with = "rrd")]
    no_rrd: bool,
    /// Poses logged to the recording per second of motion.
    #[arg(long, default_value_t = 30.0)]
    viz_hz: f64,
    /// Also run the Cartesian (end-effector) IK baseline and report elbow position errors.
    #[arg(long)]
    compare: bool,
}

/// Where the human motion comes from.
pub enum Source {
    /// A BVH file with an optional mapping file.
    Bvh(PathBuf, Option<PathBuf>),
    /// A DeepMimic clip.
    DeepMimic(PathBuf),
    /// A motion built in memory.
    Motion(Box<HumanMotion>),
}

/// One retargeting job (the CLI's and the demo's).
pub struct Job {
    /// The motion.
    pub source: Source,
    /// Exoskeleton description file (`None`: the default).
    pub exo: Option<PathBuf>,
    /// Offline configuration file (`None`: the default).
    pub config: Option<PathBuf>,
    /// Trajectory output.
    pub out: PathBuf,
    /// Rerun recording (`None`: none).
    pub rrd: Option<PathBuf>,
    /// Logged poses per second.
    pub viz_hz: f64,
    /// Run the Cartesian baseline too.
    pub compare: bool,
    /// Show a progress bar.
    pub progress: bool,
}

/// What a job did.
pub struct Report {
    /// Motion name.
    pub origin: String,
    /// Frames retargeted.
    pub frames: usize,
    /// Motion duration, s.
    pub duration_s: f64,
    /// Retargeting throughput (virtual exo + decode + retarget), frames per second of wall time.
    pub fps: f64,
    /// Upper-arm, forearm and elbow-angle errors against the source's own joint positions.
    pub source: SourceErrors,
    /// Hand orientation error against the source's hand rotation: worst, mean, degrees.
    pub hand_deg: [f64; 2],
    /// Arms and frames the G1 did not follow (off by more than [`NOT_FOLLOWED_DEG`]).
    pub unreachable: Vec<Unreachable>,
    /// Frames with a joint target at a limit.
    pub frames_at_limit: usize,
    /// Frames slowed by the velocity limit.
    pub frames_rate_limited: usize,
    /// Frames with held exoskeleton input.
    pub frames_held: usize,
    /// Largest waist angle, rad.
    pub waist_max: f64,
    /// Elbow errors (joint space, Cartesian baseline), with `compare`.
    pub elbows: Option<(ErrorStats, ErrorStats)>,
    /// Files written.
    pub files: Vec<PathBuf>,
}

/// An arm and frame off the source by more than this (degrees) is listed as not followed.
pub const NOT_FOLLOWED_DEG: f64 = 1.0;

pub fn run(args: &RetargetArgs) -> anyhow::Result<()> {
    let source = match (&args.bvh, &args.deepmimic) {
        (Some(b), None) => Source::Bvh(b.clone(), args.bvh_mapping.clone()),
        (None, Some(d)) => Source::DeepMimic(d.clone()),
        _ => bail!("give exactly one of --bvh FILE or --deepmimic FILE"),
    };
    let rrd = if args.no_rrd {
        None
    } else {
        Some(
            args.rrd
                .clone()
                .unwrap_or_else(|| args.out.with_extension("rrd")),
        )
    };
    let job = Job {
        source,
        exo: args.exo.clone(),
        config: args.config.clone(),
        out: args.out.clone(),
        rrd,
        viz_hz: args.viz_hz,
        compare: args.compare,
        progress: true,
    };
    let r = run_job(&job)?;
    print_report(&r);
    Ok(())
}

fn print_report(r: &Report) {
    println!("hexo retarget: {}", r.origin);
    println!(
        "  frames           {} ({:.1} s of motion)",
        r.frames, r.duration_s
    );
    println!(
        "  throughput       {:.0} frames/s (virtual exo + decode + retarget)",
        r.fps
    );
    println!(
        "  vs the source    the file's joint positions vs G1 FK of the written joints (torso frames aligned by a fitted {:.2}° rotation); median / p90 / max:",
        r.source.source_from_g1.angle().to_degrees()
    );
    for side in Side::BOTH {
        let f = |e: ErrorStats| {
            format!(
                "{:.2}° / {:.2}° / {:.2}°",
                e.quantile(0.5),
                e.quantile(0.9),
                e.max()
            )
        };
        println!(
            "    {:<5}          upper arm {}, forearm {}, elbow angle {}",
            side.name(),
            f(r.source.upper_arm(side)),
            f(r.source.forearm(side)),
            f(r.source.elbow(side))
        );
    }
    println!(
        "  hand             {:.2}° worst, {:.2}° mean (vs the source's hand rotation)",
        r.hand_deg[0], r.hand_deg[1]
    );
    println!(
        "  not followed     {} (> {NOT_FOLLOWED_DEG}°, per frame in <stem>.unreachable.csv)",
        unreachable_summary(&r.unreachable, r.frames)
    );
    println!(
        "  limits           {} frames with a joint at a limit, {} rate-limited, {} with held input",
        r.frames_at_limit, r.frames_rate_limited, r.frames_held
    );
    println!(
        "  waist            max |angle| {:.1}°",
        r.waist_max.to_degrees()
    );
    if let Some((js, c)) = &r.elbows {
        println!("  elbow vs human   joint space {js}; Cartesian IK baseline {c}");
    }
    for f in &r.files {
        println!("  wrote            {}", f.display());
    }
}

/// Loads a job's motion.
fn load_motion(source: &Source) -> anyhow::Result<HumanMotion> {
    Ok(match source {
        Source::Bvh(path, mapping) => {
            let mapping = match mapping {
                Some(m) => {
                    let text = std::fs::read_to_string(m)
                        .with_context(|| format!("reading {}", m.display()))?;
                    toml::from_str::<BvhMapping>(&text)
                        .with_context(|| format!("parsing {}", m.display()))?
                }
                None => BvhMapping::default(),
            };
            Bvh::load(path)?.to_human(&mapping)?
        }
        Source::DeepMimic(path) => DeepMimic::load(path)?.to_human()?,
        Source::Motion(m) => (**m).clone(),
    })
}

/// The recording's human frame: the torso's heading and ground position removed, so the human
/// stays at the origin facing +x next to the G1 (whose pelvis is fixed).
fn aligned_from_world(world_from_torso: &Isometry3<f64>) -> Isometry3<f64> {
    let x = world_from_torso.rotation * Vector3::x();
    let heading = x.y.atan2(x.x);
    let t = world_from_torso.translation.vector;
    Isometry3::from_parts(
        Translation3::new(t.x, t.y, 0.0),
        UnitQuaternion::from_axis_angle(&Vector3::z_axis(), heading),
    )
    .inverse()
}

#[allow(clippy::cast_possible_truncation)]
fn f32x3(p: &Point3<f64>) -> [f32; 3] {
    [p.x as f32, p.y as f32, p.z as f32]
}

/// The G1 kinematic replay for the recording.
struct G1View {
    model: SimModel,
    scene: Option<hexo_viz::SceneLogger>,
    world_from_pelvis: Isometry3<f64>,
}

/// Where the G1 stands in the recording, beside the human.
const G1_OFFSET_Y: f64 = -1.0;

#[allow(clippy::too_many_lines)]
pub fn run_job(job: &Job) -> anyhow::Result<Report> {
    let motion = load_motion(&job.source)?;
    let exo = match &job.exo {
        Some(p) => ExoModel::load(p)?,
        None => ExoModel::default_model()?,
    };
    let config = match &job.config {
        Some(p) => {
            let text =
                std::fs::read_to_string(p).with_context(|| format!("reading {}", p.display()))?;
            OfflineConfig::from_toml_str(&text, &p.display().to_string())?
        }
        None => OfflineConfig::default(),
    };
    hexo_retarget::trajectory::Format::from_path(&job.out)?;
    if let Some(dir) = job.out.parent().filter(|d| !d.as_os_str().is_empty()) {
        std::fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))?;
    }
    let desc = RobotDescription::load(&hexo_robot::default_assets_dir())
        .context("loading the robot description")?;
    let kin = RobotKinematics::new(&desc)?;
    let g1 = G1ArmIk::from_kinematics(&kin)?;
    let mut stage = MotionRetargeter::new(&motion, &exo, &config, g1.clone())?;

    let skeleton: Skeleton = motion
        .skeleton_or_stick_figure(&StickFigure::default())
        .into_owned();
    let mut comparison = if job.compare {
        Some(ElbowComparison::new(
            g1.clone(),
            kin.clone(),
            CartesianConfig::default(),
            &skeleton,
            Reference::G1Posture,
        )?)
    } else {
        None
    };

    // The recording.
    let rec = match &job.rrd {
        Some(path) => Some(hexo_viz::save_to("hexo_retarget", path)?),
        None => None,
    };
    let mut view = None;
    if let Some(rec) = &rec {
        rec.log_static("world", &rerun::ViewCoordinates::RIGHT_HAND_Z_UP())?;
        let model =
            SimModel::robot(&desc, &SceneConfig::default()).context("compiling the robot scene")?;
        if model.nq() != kin.model.nq() {
            bail!(
                "the robot scene has nq {} but the kinematic model {}: cannot replay",
                model.nq(),
                kin.model.nq()
            );
        }
        let stand = SimData::new(&model).base_pose()?;
        let world_from_pelvis = Isometry3::from_parts(
            Translation3::new(0.0, G1_OFFSET_Y, stand.translation.z),
            UnitQuaternion::identity(),
        );
        view = Some(G1View {
            model,
            scene: None,
            world_from_pelvis,
        });
    }
    if let (Some(rec), Some(v)) = (&rec, view.as_mut()) {
        v.scene = Some(hexo_viz::SceneLogger::new(rec, &v.model, "world/g1", &[2])?);
    }
    let mut data = view.as_ref().map(|v| SimData::new(&v.model));
    let names = active_joint_names();

    let bar = if job.progress {
        let b = indicatif::ProgressBar::new(motion.frames.len() as u64);
        b.set_style(
            indicatif::ProgressStyle::with_template(
                "{spinner} retarget [{bar:40}] {pos}/{len} frames ({per_sec}, {eta})",
            )
            .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar()),
        );
        b
    } else {
        indicatif::ProgressBar::hidden()
    };

    let mut targets: Vec<RobotTargets> = Vec::with_capacity(motion.frames.len());
    let mut retarget_time = 0.0;
    let mut source = SourceComparison::new(kin.clone())?;
    let mut diagnostics: Vec<FrameDiagnostics> = Vec::with_capacity(motion.frames.len());
    let mut hand_errors: Vec<[f64; 2]> = Vec::with_capacity(motion.frames.len());
    let mut logged: Vec<(usize, f64)> = Vec::new();
    let (mut at_limit, mut rate_limited, mut held, mut waist_max) =
        (0usize, 0usize, 0usize, 0.0_f64);
    let viz_dt = 1.0 / job.viz_hz.max(1e-3);
    let mut next_viz = f64::NEG_INFINITY;
    for (i, frame) in motion.frames.iter().enumerate() {
        let tick = Instant::now();
        let out = stage.step(frame).with_context(|| {
            format!(
                "{}: frame {i} (t = {:.3} s)",
                motion.origin,
                frame.stamp.as_secs_f64()
            )
        })?;
        retarget_time += tick.elapsed().as_secs_f64();
        let t = out.targets;
        let d = &out.diagnostics;
        diagnostics.push(*d);
        at_limit += usize::from(!d.at_limit.is_empty());
        rate_limited += usize::from(!d.rate_limited.is_empty());
        held += usize::from(d.held());
        waist_max = t.body[12..15].iter().fold(waist_max, |m, q| m.max(q.abs()));
        // Tracking against the source: its joints' segment directions vs G1 FK of the written
        // joints (measured once the torso alignment is fitted, after the loop); the hand against
        // the source's hand rotation as the exoskeleton saw it.
        source.push_skeleton_frame(&skeleton, i, &frame.world_from_torso, &t.body)?;
        hand_errors.push(std::array::from_fn(|k| {
            let side = Side::BOTH[k];
            let seg = g1.segments(side, &arm_indices(side).map(|j| t.body[j]));
            seg.torso_from_hand
                .angle_to(&out.truth[k].torso_from_hand())
                .to_degrees()
        }));
        let points = Side::BOTH.map(|s| human_arm_points(&skeleton, i, &frame.world_from_torso, s));
        let elbows: Option<FrameElbows> = match comparison.as_mut() {
            Some(c) => Some(c.frame(frame, &points, &t)?),
            None => None,
        };
        let now = frame.stamp.as_secs_f64();
        if let (Some(rec), Some(v), Some(data)) = (&rec, &view, data.as_mut())
            && now >= next_viz
        {
            next_viz = now + viz_dt;
            rec.set_duration_secs("motion_time", now);
            // The human skeleton, heading removed, at the origin.
            let a = aligned_from_world(&frame.world_from_torso);
            let joints: Vec<[f32; 3]> = skeleton.frame(i).iter().map(|p| f32x3(&(a * p))).collect();
            let segs: Vec<[f32; 3]> = skeleton
                .bones()
                .flat_map(|(p, c)| [joints[p], joints[c]])
                .collect();
            rec.log(
                "world/human/bones",
                &rerun::LineStrips3D::new(segs.chunks(2))
                    .with_radii([0.012])
                    .with_colors([0x4C7EE0FF]),
            )?;
            rec.log(
                "world/human/joints",
                &rerun::Points3D::new(joints.iter().copied())
                    .with_radii([0.02])
                    .with_colors([0x2B4FA8FF]),
            )?;
            // The G1 at the retargeted joints.
            let q = kin.q_from_joints(&v.world_from_pelvis, &t.body, &t.hand);
            data.mj.qpos_mut().copy_from_slice(&q);
            data.forward();
            if let Some(scene) = &v.scene {
                scene.log_poses(rec, data)?;
            }
            logged.push((i, now));
            for side in Side::BOTH {
                let k = usize::from(side == Side::Right);
                let s = side.name();
                hexo_viz::log_scalar(
                    rec,
                    &format!("ik/{s}/shoulder_residual_deg"),
                    d.shoulder_residual[k].to_degrees(),
                )?;
                hexo_viz::log_scalar(
                    rec,
                    &format!("ik/{s}/wrist_residual_deg"),
                    d.wrist_residual[k].to_degrees(),
                )?;
                if let Some(e) = &elbows {
                    hexo_viz::log_scalar(
                        rec,
                        &format!("elbow/{s}/joint_space_mm"),
                        e.joint_space[k] * 1e3,
                    )?;
                    hexo_viz::log_scalar(
                        rec,
                        &format!("elbow/{s}/cartesian_mm"),
                        e.cartesian[k] * 1e3,
                    )?;
                }
            }
            #[allow(clippy::cast_precision_loss)]
            {
                hexo_viz::log_scalar(
                    rec,
                    "limits/joints_at_limit",
                    d.at_limit.iter().count() as f64,
                )?;
                hexo_viz::log_scalar(
                    rec,
                    "limits/joints_rate_limited",
                    d.rate_limited.iter().count() as f64,
                )?;
            }
            for (name, q) in names.iter().zip(t.active()) {
                hexo_viz::log_scalar(rec, &format!("targets/{name}"), q)?;
            }
        }
        targets.push(t);
        bar.inc(1);
    }
    bar.finish_and_clear();

    // The tracking errors against the source, now that the torso alignment is fitted.
    let errors = source.finish();
    if let Some(rec) = &rec {
        for &(i, now) in &logged {
            rec.set_duration_secs("motion_time", now);
            for (k, side) in Side::BOTH.into_iter().enumerate() {
                let s = side.name();
                for (what, v) in [
                    ("upper_arm_deg", errors.upper_arm_deg[i][k]),
                    ("forearm_deg", errors.forearm_deg[i][k]),
                    ("elbow_angle_deg", errors.elbow_deg[i][k]),
                    ("hand_deg", hand_errors[i][k]),
                ] {
                    hexo_viz::log_scalar(rec, &format!("tracking/{s}/{what}"), v)?;
                }
            }
        }
    }
    let not_followed =
        hexo_retarget::unreachable(&diagnostics, &errors, &hand_errors, NOT_FOLLOWED_DEG);

    // Outputs.
    let mut files = Vec::new();
    Trajectory::from_targets(&targets).write(&job.out)?;
    files.push(job.out.clone());
    let stem = job.out.with_extension("");
    let cfg_path = PathBuf::from(format!("{}.config.toml", stem.display()));
    let source_name = match &job.source {
        Source::Bvh(p, _) | Source::DeepMimic(p) => p.display().to_string(),
        Source::Motion(m) => m.origin.clone(),
    };
    let exo_name = job.exo.as_ref().map_or_else(
        || "<built-in default>".to_owned(),
        |p| p.display().to_string(),
    );
    let header = format!(
        "# hexo retarget: resolved configuration\n# source = {source_name:?}\n# exo = {exo_name:?}\n\n"
    );
    write_file(&cfg_path, &(header + &config.to_toml()?))?;
    files.push(cfg_path);
    let cal_path = PathBuf::from(format!("{}.calibration.toml", stem.display()));
    stage.calibration().save(&cal_path)?;
    files.push(cal_path);
    let nf_path = PathBuf::from(format!("{}.unreachable.csv", stem.display()));
    let mut csv = String::from(Unreachable::CSV_HEADER);
    csv.push('\n');
    for u in &not_followed {
        csv.push_str(&u.csv_row());
        csv.push('\n');
    }
    write_file(&nf_path, &csv)?;
    files.push(nf_path);
    if let (Some(rec), Some(path)) = (&rec, &job.rrd) {
        rec.flush_blocking().context("writing the recording")?;
        files.push(path.clone());
    }

    let n = motion.frames.len();
    let hand_all = hand_errors.iter().flatten().copied();
    #[allow(clippy::cast_precision_loss)]
    let hand_deg = [
        hand_all.clone().fold(0.0, f64::max),
        hand_all.sum::<f64>() / (2 * n).max(1) as f64,
    ];
    #[allow(clippy::cast_precision_loss)]
    Ok(Report {
        origin: motion.origin.clone(),
        frames: n,
        duration_s: (motion.end() - motion.start()).as_secs_f64(),
        fps: n as f64 / retarget_time.max(1e-12),
        source: errors,
        hand_deg,
        unreachable: not_followed,
        frames_at_limit: at_limit,
        frames_rate_limited: rate_limited,
        frames_held: held,
        waist_max,
        elbows: comparison.map(|c| (c.joint_space, c.cartesian)),
        files,
    })
}

fn write_file(path: &Path, text: &str) -> anyhow::Result<()> {
    std::fs::write(path, text).with_context(|| format!("writing {}", path.display()))
}

/// The shared mocap folder (`$HEXO_MOCAP_DIR`, else `../shared/data/mocap` from the current
/// folder or from `$HEXO_ROOT`), if present.
pub fn mocap_dir() -> Option<PathBuf> {
    let mut candidates: Vec<PathBuf> = Vec::new();
    if let Ok(d) = std::env::var("HEXO_MOCAP_DIR") {
        candidates.push(d.into());
    }
    candidates.push(PathBuf::from("../shared/data/mocap"));
    if let Ok(root) = std::env::var("HEXO_ROOT") {
        candidates.push(Path::new(&root).join("../shared/data/mocap"));
    }
    candidates.into_iter().find(|d| d.is_dir())
}

/// The demo's retargeting segment: the built-in reach-and-grasp (12 s, trunk leaning into the
/// reach) and, where the shared mocap folder is present, a real CMU clip, each retargeted with
/// the Cartesian comparison into `out_dir/retarget/`. Returns a short summary.
pub fn demo_segment(out_dir: &Path) -> anyhow::Result<String> {
    let dir = out_dir.join("retarget");
    std::fs::create_dir_all(&dir).with_context(|| format!("creating {}", dir.display()))?;
    let mut jobs = vec![(
        "reach_and_grasp",
        Source::Motion(Box::new(hexo_exo::human::synthetic::reach_and_grasp(
            12.0, 100.0, 4.0,
        )?)),
    )];
    if let Some(m) = mocap_dir() {
        let clip = m.join("cmu131/131_03.bvh");
        if clip.is_file() {
            jobs.push(("cmu_131_03", Source::Bvh(clip, None)));
        }
    }
    let mut summary = String::new();
    for (name, source) in jobs {
        let job = Job {
            source,
            exo: None,
            config: None,
            out: dir.join(format!("{name}.csv")),
            rrd: Some(dir.join(format!("{name}.rrd"))),
            viz_hz: 30.0,
            compare: true,
            progress: true,
        };
        let r = run_job(&job)?;
        let (js, c) = r.elbows.unwrap_or_default();
        let fore = r
            .source
            .forearm_deg
            .iter()
            .flatten()
            .copied()
            .collect::<Vec<_>>();
        let upper = r
            .source
            .upper_arm_deg
            .iter()
            .flatten()
            .copied()
            .collect::<Vec<_>>();
        let (fore, upper) = (ErrorStats { samples: fore }, ErrorStats { samples: upper });
        summary.push_str(&format!(
            "  retarget {name:<16} {} frames at {:.0} frames/s; vs the source (both arms, median/p90): upper arm {:.2}°/{:.2}°, forearm {:.2}°/{:.2}°, hand {:.2}° mean; \
             not followed: {}; elbow error joint space {js} vs Cartesian IK {c}; waist max {:.1}°\n",
            r.frames,
            r.fps,
            upper.quantile(0.5),
            upper.quantile(0.9),
            fore.quantile(0.5),
            fore.quantile(0.9),
            r.hand_deg[1],
            unreachable_summary(&r.unreachable, r.frames),
            r.waist_max.to_degrees()
        ));
        summary.push_str(&format!(
            "  recording        {}\n",
            dir.join(format!("{name}.rrd")).display()
        ));
    }
    Ok(summary)
}

/// `motion` repeated until it lasts at least `seconds` (each repetition starts one frame
/// interval after the previous ends; the skeleton is repeated with it).
fn looped(motion: &HumanMotion, seconds: f64) -> anyhow::Result<HumanMotion> {
    let span = (motion.end() - motion.start()).as_secs_f64();
    let dt = if motion.rate_hz() > 0.0 {
        1.0 / motion.rate_hz()
    } else {
        0.01
    };
    #[allow(clippy::cast_possible_truncation, clippy::cast_sign_loss)]
    let reps = ((seconds / (span + dt)).ceil() as usize).max(1);
    let mut frames = Vec::with_capacity(motion.frames.len() * reps);
    for r in 0..reps {
        #[allow(clippy::cast_precision_loss)]
        let shift = hexo_core::Time::from_secs_f64(r as f64 * (span + dt));
        frames.extend(motion.frames.iter().map(|f| {
            let mut f = *f;
            f.stamp = hexo_core::Time(f.stamp.0 + shift.0);
            f
        }));
    }
    let mut out = HumanMotion::new(
        format!("{} (looped ×{reps})", motion.origin),
        frames,
        motion.has_wrists,
        motion.has_fingers,
    )?;
    if let Some(s) = &motion.skeleton {
        let mut s2 = s.clone();
        s2.positions = s.positions.repeat(reps);
        out = out.with_skeleton(s2)?;
    }
    Ok(out)
}

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

/// `hexo bench retarget` (see `cmd_bench`).
#[allow(clippy::cast_precision_loss)]
pub fn bench(clip: Option<&Path>, seconds: f64, repeats: usize) -> anyhow::Result<()> {
    let path = match clip {
        Some(p) => p.to_path_buf(),
        None => {
            let dir = mocap_dir()
                .context("no clip given and no shared mocap folder (../shared/data/mocap)")?
                .join("cmu131");
            let mut clips: Vec<PathBuf> = std::fs::read_dir(&dir)
                .with_context(|| format!("listing {}", dir.display()))?
                .filter_map(Result::ok)
                .map(|e| e.path())
                .filter(|p| p.extension().is_some_and(|e| e == "bvh"))
                .collect();
            clips.sort_by_key(|p| std::fs::metadata(p).map(|m| m.len()).unwrap_or(0));
            clips
                .pop()
                .with_context(|| format!("no .bvh clip in {}", dir.display()))?
        }
    };
    let clip = Bvh::load(&path)?.to_human(&BvhMapping::default())?;
    let motion = looped(&clip, seconds)?;
    let n = motion.frames.len();
    println!(
        "retargeting throughput: {} ({} frames, {:.1} s at {:.0} Hz) looped to {n} frames ({:.0} s), {repeats} repeats, medians:",
        path.display(),
        clip.frames.len(),
        (clip.end() - clip.start()).as_secs_f64(),
        clip.rate_hz(),
        (motion.end() - motion.start()).as_secs_f64()
    );
    let desc = RobotDescription::load(&hexo_robot::default_assets_dir())
        .context("loading the robot description")?;
    let kin = RobotKinematics::new(&desc)?;
    let g1 = G1ArmIk::from_kinematics(&kin)?;
    let exo = ExoModel::default_model()?;
    let config = OfflineConfig::default();
    let skeleton = motion
        .skeleton_or_stick_figure(&StickFigure::default())
        .into_owned();
    let tmp = std::env::temp_dir().join(format!("hexo_bench_retarget_{}.csv", std::process::id()));
    let (mut t_cli, mut t_sense, mut t_js, mut t_cart) =
        (Vec::new(), Vec::new(), Vec::new(), Vec::new());
    for _ in 0..repeats.max(1) {
        // `hexo retarget` as run from the command line, without a recording.
        let job = Job {
            source: Source::Motion(Box::new(motion.clone())),
            exo: None,
            config: None,
            out: tmp.clone(),
            rrd: None,
            viz_hz: 30.0,
            compare: false,
            progress: false,
        };
        let t = Instant::now();
        run_job(&job)?;
        t_cli.push(t.elapsed().as_secs_f64());
        // The stages alone: virtual exo + decode, then joint-space retargeting of the decoded
        // frames, then the Cartesian baseline on the same frames' scaled wrist targets.
        let mut stage = MotionRetargeter::new(&motion, &exo, &config, g1.clone())?;
        let t = Instant::now();
        let states: Vec<_> = motion
            .frames
            .iter()
            .map(|f| stage.sense(f).map(|(s, _)| s))
            .collect::<Result<_, _>>()?;
        t_sense.push(t.elapsed().as_secs_f64());
        let mut r = hexo_retarget::Retargeter::new(config.retarget.clone(), &exo, g1.clone())?;
        let t = Instant::now();
        for (s, f) in states.iter().zip(&motion.frames) {
            std::hint::black_box(r.step_with_trunk(s, f.pelvis_from_torso.as_ref()));
        }
        t_js.push(t.elapsed().as_secs_f64());
        let mut cmp = ElbowComparison::new(
            g1.clone(),
            kin.clone(),
            CartesianConfig::default(),
            &skeleton,
            Reference::G1Posture,
        )?;
        let mut baseline =
            hexo_retarget::CartesianArmIk::new(kin.clone(), CartesianConfig::default())?;
        let targets: Vec<[Isometry3<f64>; 2]> = motion
            .frames
            .iter()
            .enumerate()
            .map(|(i, f)| {
                Side::BOTH.map(|side| {
                    cmp.targets(
                        side,
                        f,
                        &human_arm_points(&skeleton, i, &f.world_from_torso, side),
                    )
                    .1
                })
            })
            .collect();
        let mut q = [[0.0; 7]; 2];
        let t = Instant::now();
        for tg in &targets {
            for (k, side) in Side::BOTH.into_iter().enumerate() {
                std::hint::black_box(baseline.solve(side, &tg[k], &mut q[k])?);
            }
        }
        t_cart.push(t.elapsed().as_secs_f64());
    }
    let _ = std::fs::remove_file(&tmp);
    for ext in ["config.toml", "calibration.toml"] {
        let _ = std::fs::remove_file(PathBuf::from(format!(
            "{}.{ext}",
            tmp.with_extension("").display()
        )));
    }
    let nf = n as f64;
    let row = |name: &str, t: f64| {
        println!(
            "  {name:<52} {:>9.0} frames/s  {:>7.1} µs/frame",
            nf / t,
            t / nf * 1e6
        );
    };
    let (cli, sense, js, cart) = (median(t_cli), median(t_sense), median(t_js), median(t_cart));
    row("hexo retarget (vexo + decode + retarget + FK + CSV)", cli);
    row("  virtual exoskeleton + decode", sense);
    row("  joint-space retargeting, both arms + hands", js);
    row(
        "Cartesian IK baseline, both arms (xr_teleoperate cost)",
        cart,
    );
    println!("  ratio joint-space / Cartesian baseline: {:.3}", js / cart);
    Ok(())
}
