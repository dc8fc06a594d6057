//! `hexo`: the command line. It parses arguments, calls the crates, prints and plots; nothing else.

mod cmd_bench;
mod cmd_controller;
mod cmd_dataset;
mod cmd_demo;
mod cmd_demo_pipeline;
mod cmd_info;
mod cmd_lio;
mod cmd_record;
mod cmd_retarget;
mod cmd_sim_exo;
mod cmd_sim_lidar;
mod cmd_task;

use clap::{Parser, Subcommand};

/// mimalloc: conversion hands records from thread to thread (allocated by the reader, freed by
/// the converting thread), which glibc's malloc served 10-20 % slower.
#[global_allocator]
static GLOBAL: mimalloc::MiMalloc = mimalloc::MiMalloc;

#[derive(Parser)]
#[command(
    name = "hexo",
    version,
    about = "HumanoidExo: exoskeleton data to whole-body G1 training data"
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Run the main job on the built-in default (at this stage: the robot standing while arms and
    /// fingers move, cameras, a rerun recording, a summary).
    Demo(cmd_demo::DemoArgs),
    /// Print the robot summary.
    Info(cmd_info::InfoArgs),
    /// Benchmarks that compare against a baseline measured in the same run.
    Bench(cmd_bench::BenchArgs),
    /// The RL balance controller: train, eval, play, export-onnx.
    Controller(cmd_controller::Args),
    /// LiDAR-inertial odometry of the operator's torso: run, eval, bench.
    Lio(cmd_lio::LioArgs),
    /// Simulation (LiDAR sequences, exoskeleton wearer recordings).
    Sim(cmd_sim_lidar::SimArgs),
    /// The paper's tasks on the simulated G1: evaluate a policy over seeds, list tasks.
    Task(cmd_task::Args),
    /// Write a recording (MCAP) from a source, or inspect one.
    Record(cmd_record::Args),
    /// Convert recordings to a dataset (LeRobot v3.0 / v2.1, DexVLA HDF5).
    Convert(cmd_dataset::ConvertArgs),
    /// Dataset tools (quality check).
    Dataset(cmd_dataset::DatasetArgs),
    /// Retarget recorded human motion (BVH, DeepMimic) through a virtual exoskeleton onto the
    /// G1: joint trajectory (CSV / parquet) and a rerun recording.
    Retarget(cmd_retarget::RetargetArgs),
}

fn main() -> anyhow::Result<()> {
    tracing_subscriber::fmt()
        .with_env_filter(
            tracing_subscriber::EnvFilter::try_from_default_env()
                .unwrap_or_else(|_| tracing_subscriber::EnvFilter::new("info")),
        )
        .with_writer(std::io::stderr)
        .init();
    let cli = Cli::parse();
    match cli.command {
        Command::Demo(args) => cmd_demo::run(&args),
        Command::Info(args) => cmd_info::run(&args),
        Command::Bench(args) => cmd_bench::run(&args),
        Command::Controller(args) => cmd_controller::run(args),
        Command::Lio(a) => cmd_lio::run(a),
        Command::Sim(a) => cmd_sim_lidar::run(a),
        Command::Task(a) => cmd_task::run(a),
        Command::Record(args) => cmd_record::run(args),
        Command::Convert(args) => cmd_dataset::run_convert(args),
        Command::Dataset(args) => cmd_dataset::run_dataset(args),
        Command::Retarget(args) => cmd_retarget::run(&args),
    }
}
