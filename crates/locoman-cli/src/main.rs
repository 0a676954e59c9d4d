//! `locoman`: the one command of locoman-rs. Subcommands follow the data flow; each is a thin
//! layer over the library crates.

mod bench;
mod bench_closed_loop;
mod bench_vision;
mod bench_wbc;
mod calibrate;
mod demo;
mod dynamics;
mod model_summary;
mod plan_standup;
mod real;
mod robot;
mod robustness;
mod run_log;
mod scenario;
mod sim;
mod teleop;
mod track;
mod vision;
mod workspace;

use anyhow::Result;
use clap::{Parser, Subcommand};

/// LocoMan in Rust: model, dynamics, whole-body control, simulation, experiments, teleoperation
/// and the real robot of a Go1 with two loco-manipulators.
#[derive(Parser)]
#[command(name = "locoman", version, about, long_about = None)]
struct Cli {
    /// Log filter (tracing's EnvFilter syntax), e.g. `info`, `locoman=debug`.
    #[arg(long, global = true, default_value = "warn", env = "LOCOMAN_LOG")]
    log: String,
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Print a summary of a robot model: bodies, joints with limits, frames, masses.
    Model(model_summary::Args),
    /// Evaluate the rigid-body dynamics at given or random states and print JSON (one line per state).
    Dynamics(dynamics::Args),
    /// The main demo: LocoMan's tour through the modes in MuJoCo, with an HTML report (3D replay, plots).
    Demo(demo::Args),
    /// Run the robot in the MuJoCo simulator (a mission, or the WBIC or PD stand) and write a run folder.
    Sim(sim::Args),
    /// The paper's workspace analysis (Fig. 4): reachable volumes of LocoMan's grippers and Go1's feet.
    Workspace(workspace::Args),
    /// The paper's trajectory tracking (Table IV, Fig. 5): 6D paths of the end effector and torso, MAEs and plots.
    Track(track::Args),
    /// The paper's real-world tasks in simulation (drawer, door, grasps, carrying, charger, pouring, bimanual hoisting and socks), with reports.
    Scenario(scenario::Args),
    /// The robustness sweep: every mode under pushes, friction, mass errors, latency and IMU dropout.
    Robustness(robustness::Args),
    /// Plan the bimanual stand-up's leg keyframes by simulating the whole robot (writes a transitions file).
    PlanStandup(plan_standup::Args),
    /// Drive LocoMan in the simulator from the keyboard, a gamepad or a network stream, with a live view.
    Teleop(teleop::Args),
    /// The real robot behind the safety layer; `--dry-run` runs against the Go1 emulator.
    Real(real::Args),
    /// Time the library's algorithms (median and p99) and compare with a baseline run.
    Bench(bench::Args),
    /// The vision teleoperation platform: synthetic runs, shell poses from a replay.
    Vision(vision::Args),
    /// Calibrate a camera rig (intrinsics, distortion, poses) from images of a tag board.
    Calibrate(calibrate::Args),
}

fn main() -> Result<()> {
    let cli = Cli::parse();
    tracing_subscriber::fmt()
        .with_env_filter(tracing_subscriber::EnvFilter::try_new(&cli.log)?)
        .with_writer(std::io::stderr)
        .init();
    let result = match cli.command {
        Command::Model(args) => model_summary::run(args),
        Command::Dynamics(args) => dynamics::run(args),
        Command::Sim(args) => sim::run(args),
        Command::Demo(args) => demo::run(args),
        Command::Bench(args) => bench::run(args),
        Command::Workspace(args) => workspace::run(args),
        Command::Track(args) => track::run(args),
        Command::Scenario(args) => scenario::run(args),
        Command::Robustness(args) => robustness::run(args),
        Command::Teleop(args) => teleop::run(args),
        Command::PlanStandup(args) => plan_standup::run(args),
        Command::Real(args) => real::run(args),
        Command::Vision(args) => vision::run(args),
        Command::Calibrate(args) => calibrate::run(args),
    };
    match result {
        // A closed pipe (`locoman model | head`) is the reader's choice, not a failure.
        Err(e) if is_broken_pipe(&e) => Ok(()),
        other => other,
    }
}

fn is_broken_pipe(e: &anyhow::Error) -> bool {
    e.chain()
        .filter_map(|c| c.downcast_ref::<std::io::Error>())
        .any(|io| io.kind() == std::io::ErrorKind::BrokenPipe)
}
