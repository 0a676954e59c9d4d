//! `locoman demo`: the README's main job. Runs the built-in `tour` mission (stance sway, trot,
//! turn, stop, crouch, single foot, single gripper 6D, loco-manipulation) on LocoMan in the flat
//! scene with Go1-like sensor noise, the commander and WBIC on the Kalman-filter estimate, and
//! writes a run folder with `report.html` (3D replay and plots, opens offline), `run.mcap`
//! (the run's log, for Foxglove),
//! `summary.json` and `scene.mjcf`.

use crate::robot::{Base, Robot, RobotArgs};
use crate::sim;
use anyhow::Result;
use std::path::PathBuf;

/// Length of the built-in tour, s (its last step plus time to finish the last switch).
pub const TOUR_S: f64 = 62.0;

/// Arguments of `locoman demo`.
#[derive(clap::Args, Debug)]
pub struct Args {
    /// Run folder.
    #[arg(long, default_value = "runs/demo")]
    out: PathBuf,
    /// Simulated time, s (the whole tour by default).
    #[arg(long, default_value_t = TOUR_S)]
    duration: f64,
    /// Also write `run.rrd`, a Rerun recording (needs a build with `--features rerun`).
    #[arg(long)]
    rrd: bool,
    /// Also write `log.csv` (one text row per tick) beside `run.mcap`.
    #[arg(long)]
    csv: bool,
    /// Serve the run live over the Foxglove WebSocket protocol on this address.
    #[arg(long, value_name = "ADDR")]
    foxglove: Option<std::net::SocketAddr>,
}

/// Runs the demo.
pub fn run(args: Args) -> Result<()> {
    sim::run(sim::Args {
        robot: RobotArgs {
            urdf: None,
            robot: Robot::Locoman,
            base: Base::Floating,
        },
        scene: "flat".into(),
        duration: args.duration,
        out: Some(args.out),
        controller: sim::Controller::Wbc,
        mission: Some("tour".into()),
        report: true,
        rrd: args.rrd,
        csv: args.csv,
        foxglove: args.foxglove,
    })
}
