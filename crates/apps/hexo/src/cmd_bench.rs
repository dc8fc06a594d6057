//! `hexo bench`: benchmarks that measure a baseline in the same run and report medians and ratios.
//!
//! Baseline and candidate are interleaved in short blocks, so load from other processes affects
//! both alike (criterion benches in the crates measure the same things one after the other).

use std::time::Instant;

use anyhow::Context as _;
use hexo_robot::{RobotDescription, SceneConfig, joints};
use hexo_sim::{SimData, SimModel};

/// Arguments of `hexo bench`.
#[derive(clap::Args)]
pub struct BenchArgs {
    #[command(subcommand)]
    what: What,
}

#[derive(clap::Subcommand)]
enum What {
    /// Physics step of the full G1 + Inspire scene: MuJoCo's own `mj_step` vs hexo's step with
    /// its health check, and the staged step with controls; camera frame time.
    Sim {
        /// Blocks per variant.
        #[arg(long, default_value_t = 60)]
        blocks: usize,
        /// Steps per block.
        #[arg(long, default_value_t = 200)]
        steps: usize,
        /// Also time camera frames (128×128).
        #[arg(long)]
        cameras: bool,
    },
    /// Throughput of `hexo retarget` on a long clip (the longest CMU clip of the shared mocap
    /// folder, looped): the whole chain (virtual exoskeleton + decode + retarget + CSV), the
    /// retargeting alone on decoded frames, and the Cartesian IK baseline on the same frames.
    Retarget {
        /// The clip (BVH; default: the longest of `../shared/data/mocap/cmu131/*.bvh`).
        #[arg(long)]
        clip: Option<std::path::PathBuf>,
        /// Loop the clip to at least this many seconds of motion.
        #[arg(long, default_value_t = 300.0)]
        seconds: f64,
        /// Repetitions of each measurement (the median is reported).
        #[arg(long, default_value_t = 3)]
        repeats: usize,
    },
    /// Conversion throughput on the simulated wearer's own recordings (retargeting included):
    /// `hexo convert` with the recorded online poses, against reading the same files alone (the
    /// floor) and converting with `--odometry rerun`, in one run, interleaved; with `--cameras`,
    /// conversion with video in each codec.
    Convert {
        /// Task recorded.
        #[arg(long, default_value = "walk_place_toy")]
        task: String,
        /// Episodes (one recording each).
        #[arg(long, default_value_t = 2)]
        episodes: u32,
        /// Seed of the recordings.
        #[arg(long, default_value_t = 0)]
        seed: u64,
        /// Runs of each variant (the median is reported; `--odometry rerun` runs 3 times, each
        /// video codec a third as often).
        #[arg(long, default_value_t = 9)]
        runs: usize,
        /// Record the three cameras (320 × 240, 30 fps) and time conversion with video: H.264
        /// (x264 veryfast) and AV1 (SVT-AV1 preset 12, the default), against reading alone.
        #[arg(long)]
        cameras: bool,
        /// With `--cameras`: also time both codecs with this ffmpeg (e.g. `/usr/bin/ffmpeg`,
        /// Debian's), as a baseline for the one on PATH.
        #[arg(long, requires = "cameras")]
        baseline_ffmpeg: Option<String>,
    },
}

/// The first line of `ffmpeg -version`, and where the executable is.
fn ffmpeg_version(ffmpeg: &str) -> String {
    let version = std::process::Command::new(ffmpeg)
        .arg("-version")
        .output()
        .ok()
        .and_then(|o| {
            String::from_utf8_lossy(&o.stdout)
                .lines()
                .next()
                .map(str::to_owned)
        })
        .unwrap_or_else(|| "does not run".to_owned());
    let path = std::env::var_os("PATH")
        .and_then(|paths| {
            std::env::split_paths(&paths)
                .map(|d| d.join(ffmpeg))
                .find(|p| p.is_file())
        })
        .map_or_else(|| ffmpeg.to_owned(), |p| p.display().to_string());
    format!("{path} ({version})")
}

fn median(v: &mut [f64]) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

pub fn run(args: &BenchArgs) -> anyhow::Result<()> {
    match args.what {
        What::Sim {
            blocks,
            steps,
            cameras,
        } => bench_sim(blocks, steps, cameras),
        What::Retarget {
            ref clip,
            seconds,
            repeats,
        } => crate::cmd_retarget::bench(clip.as_deref(), seconds, repeats),
        What::Convert {
            ref task,
            episodes,
            seed,
            runs,
            cameras,
            ref baseline_ffmpeg,
        } => bench_convert(
            task,
            episodes,
            seed,
            runs,
            cameras,
            baseline_ffmpeg.as_deref(),
        ),
    }
}

fn bench_convert(
    task: &str,
    episodes: u32,
    seed: u64,
    runs: usize,
    cameras: bool,
    baseline_ffmpeg: Option<&str>,
) -> anyhow::Result<()> {
    use hexo_dataset::convert::{
        ConvertOptions, NoProgress, OdometryMode, Pipeline, SKIPPABLE_TOPICS, convert,
    };
    use hexo_dataset::video::Codec;
    let dir = std::env::temp_dir().join(format!("hexo-bench-convert-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    let rec_dir = dir.join("recordings");
    let what = if cameras {
        "three 320 × 240 cameras at 30 fps"
    } else {
        "no cameras"
    };
    println!("recording {episodes} simulated {task} episodes ({what}, online odometry) ...");
    let eps = crate::cmd_sim_exo::record(&crate::cmd_sim_exo::RecordExoArgs {
        task: task.to_owned(),
        episodes,
        seed,
        out: rec_dir.clone(),
        config: None,
        width: None,
        height: None,
        no_cameras: !cameras,
        no_online_odometry: false,
    })?;
    let recordings: Vec<std::path::PathBuf> = eps.iter().map(|e| e.recording.clone()).collect();
    let convert_once = |opts: &ConvertOptions, k: usize| -> anyhow::Result<(f64, f64)> {
        let out = dir.join(format!("ds_{k}"));
        let t = Instant::now();
        let r = convert(
            &recordings,
            &out,
            opts,
            &Pipeline::default(),
            &mut NoProgress,
        )?;
        let wall = t.elapsed().as_secs_f64();
        std::fs::remove_dir_all(&out).with_context(|| format!("removing {}", out.display()))?;
        Ok((wall, r.recordings.iter().map(|r| r.seconds).sum()))
    };
    let read_once = || -> anyhow::Result<f64> {
        let t = Instant::now();
        for p in &recordings {
            let mut reader = hexo_record::RecordingReader::open(p)?;
            reader.skip_topics(&SKIPPABLE_TOPICS);
            for e in reader {
                e?;
            }
        }
        Ok(t.elapsed().as_secs_f64())
    };
    // The variants, each run interleaved with the others: (label, options, runs).
    let with = |odometry: OdometryMode, codec: Codec| {
        let mut o = ConvertOptions {
            odometry,
            ..Default::default()
        };
        o.writer.video.codec = codec;
        o
    };
    let runs = runs.max(1);
    let variants: Vec<(String, ConvertOptions, usize)> = if cameras {
        let mut v = Vec::new();
        let mut ffmpegs = vec![(String::new(), "ffmpeg".to_owned())];
        if let Some(b) = baseline_ffmpeg {
            ffmpegs.push((format!(", {b}"), b.to_owned()));
        }
        for (tag, ffmpeg) in &ffmpegs {
            println!("encoder{tag}: {}", ffmpeg_version(ffmpeg));
            for (label, codec) in [
                ("video H.264 (x264 veryfast)", Codec::H264),
                ("video AV1 (SVT-AV1 12, default)", Codec::Av1),
            ] {
                let mut o = with(OdometryMode::Auto, codec);
                o.writer.video.ffmpeg.clone_from(ffmpeg);
                v.push((format!("convert, {label}{tag}"), o, runs.div_ceil(3)));
            }
        }
        v
    } else {
        vec![
            (
                "convert (recorded online poses)".to_owned(),
                with(OdometryMode::Auto, Codec::Av1),
                runs,
            ),
            (
                "convert --odometry rerun".to_owned(),
                with(OdometryMode::Rerun, Codec::Av1),
                3,
            ),
        ]
    };
    let mut times: Vec<Vec<f64>> = vec![Vec::new(); variants.len()];
    let mut read = Vec::new();
    let mut rec_s = 0.0;
    let mut k = 0;
    for round in 0..runs {
        for (i, (_, opts, n)) in variants.iter().enumerate() {
            if round < *n {
                let (w, s) = convert_once(opts, k)?;
                times[i].push(w);
                rec_s = s;
                k += 1;
            }
        }
        read.push(read_once()?);
    }
    let _ = std::fs::remove_dir_all(&dir);
    let r = median(&mut read);
    println!(
        "{} recordings, {rec_s:.1} s of episodes, medians of {runs} interleaved rounds:",
        recordings.len()
    );
    let mut first = None;
    for ((label, _, _), t) in variants.iter().zip(&mut times) {
        let label = format!("{label} ({} runs)", t.len());
        let c = median(t);
        let ratio = first.map_or(String::new(), |f: f64| format!("   ratio {:.1}", c / f));
        first.get_or_insert(c);
        println!(
            "  {label:<66} {:>8.1} ms   {:>6.0}× real time{ratio}",
            c * 1e3,
            rec_s / c
        );
    }
    println!(
        "  {:<66} {:>8.1} ms   {:>6.0}× real time   ratio {:.2}",
        "reading alone (the floor)",
        r * 1e3,
        rec_s / r,
        r / first.unwrap_or(r)
    );
    Ok(())
}

#[allow(clippy::cast_precision_loss)]
fn bench_sim(blocks: usize, steps: usize, cameras: bool) -> anyhow::Result<()> {
    let desc = RobotDescription::load(&hexo_robot::default_assets_dir())
        .context("loading the robot description")?;
    let model = SimModel::robot(&desc, &SceneConfig::default())?;
    let key = model.robot_indices()?.stand_key;
    let q0 = joints::default_pose();
    let mut raw = mujoco_rs_data(&model);
    let mut ours = SimData::new(&model);
    let mut staged = SimData::new(&model);
    let (mut t_raw, mut t_ours, mut t_staged) = (Vec::new(), Vec::new(), Vec::new());
    for b in 0..blocks {
        if b % 10 == 0 {
            raw.reset_keyframe(key).ok();
            ours.reset();
            staged.reset();
        }
        let t = Instant::now();
        for _ in 0..steps {
            raw.step();
        }
        t_raw.push(t.elapsed().as_secs_f64() / steps as f64);
        let t = Instant::now();
        for _ in 0..steps {
            let _ = ours.step();
        }
        t_ours.push(t.elapsed().as_secs_f64() / steps as f64);
        let t = Instant::now();
        for _ in 0..steps {
            staged.step1();
            staged.set_body_ctrl(&q0)?;
            let _ = staged.step2();
        }
        t_staged.push(t.elapsed().as_secs_f64() / steps as f64);
    }
    let (r, o, s) = (
        median(&mut t_raw),
        median(&mut t_ours),
        median(&mut t_staged),
    );
    println!(
        "physics step, G1 + Inspire (nq {}, nv {}, nu {}), dt {} s, {blocks} interleaved blocks × {steps} steps, medians:",
        model.nq(),
        model.nv(),
        model.nu(),
        model.timestep
    );
    println!(
        "  MuJoCo mj_step (baseline)          {:>8.1} µs   {:>6.0}× real time",
        r * 1e6,
        model.timestep / r
    );
    println!(
        "  hexo SimData::step (+health check) {:>8.1} µs   ratio {:.3}",
        o * 1e6,
        o / r
    );
    println!(
        "  hexo staged step1 + PD ctrl + step2 {:>7.1} µs   ratio {:.3}",
        s * 1e6,
        s / r
    );
    if cameras {
        let cams = model.robot_indices()?.cameras.clone();
        let mut rdr = hexo_sim::render::Renderer::new(&model, 128, 128)?;
        let mut img = rdr.render(&mut ours, cams[0])?;
        for (cam, spec) in cams.iter().zip(hexo_robot::CAMERAS) {
            let mut times = Vec::new();
            for _ in 0..15 {
                let t = Instant::now();
                rdr.render_into(&mut ours, *cam, &mut img)?;
                times.push(t.elapsed().as_secs_f64());
            }
            println!(
                "  camera {:<12} 128×128        {:>8.1} ms (median of 15)",
                spec.name,
                median(&mut times) * 1e3
            );
        }
    }
    Ok(())
}

fn mujoco_rs_data(model: &SimModel) -> hexo_sim::RawData<'_> {
    hexo_sim::RawData::new(&model.mj)
}
