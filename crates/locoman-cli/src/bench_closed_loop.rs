//! `locoman bench sim --closed-loop`: the loop `locoman sim` runs (LocoMan in the flat scene,
//! MuJoCo at 2 kHz, the runtime's pipeline at 400 Hz: estimator policy with the Kalman filter,
//! commander, WBIC, joint PD; the default torso sway), without its logs, timed three ways in one
//! run: the whole loop, the physics alone (the backend's `step`, timed inside the loop by a
//! wrapper), and the controller alone (the rest of the tick). Rates are per second of wall
//! time, with the real-time factor each would allow.

use crate::bench::Args;
use anyhow::Result;
use locoman_robot::{GroundTruth, Robot, RobotCommand, RobotError, SensorReadings};
use locoman_runtime::Runtime;
use locoman_sim::SimRobot;
use std::time::{Duration, Instant};

/// A backend whose `step` (the physics of one control tick) is timed.
struct TimedRobot<'a> {
    inner: &'a mut SimRobot,
    physics: Duration,
}

impl Robot for TimedRobot<'_> {
    fn joint_count(&self) -> usize {
        self.inner.joint_count()
    }
    fn control_dt(&self) -> f64 {
        self.inner.control_dt()
    }
    fn read(&self) -> &SensorReadings {
        self.inner.read()
    }
    fn write(&mut self, command: &RobotCommand) -> Result<(), RobotError> {
        self.inner.write(command)
    }
    fn step(&mut self) -> Result<(), RobotError> {
        let start = Instant::now();
        let result = self.inner.step();
        self.physics += start.elapsed();
        result
    }
    fn truth(&self) -> Option<&GroundTruth> {
        self.inner.truth()
    }
}

/// Runs the closed-loop benchmark: `args.samples` control ticks after the settle.
pub(crate) fn run(args: &Args) -> Result<()> {
    let model = args.robot.load()?;
    let scene = locoman_sim::Scene::builtin("flat")?;
    let config = locoman_experiments::runtime_config(&model, &scene);
    let ticks = args.samples.clamp(400, 400_000);
    let mut best: Option<(f64, f64, f64, f64)> = None;
    let mut dt = 0.0;
    let mut substeps = 0;
    for _ in 0..args.rounds.max(1) {
        let mut sim = SimRobot::new(&model, scene.sim.clone(), &scene)?;
        dt = sim.control_dt();
        substeps = sim.substeps();
        let mut runtime = Runtime::new(&model, config.clone())?;
        let mut operator = crate::sim::Sway;
        let settle = (locoman_runtime::SETTLE_S / dt).round() as usize;
        let mut robot = TimedRobot {
            inner: &mut sim,
            physics: Duration::ZERO,
        };
        for _ in 0..settle {
            runtime.tick(&mut robot, &mut operator)?;
        }
        robot.physics = Duration::ZERO;
        let start = Instant::now();
        for _ in 0..ticks {
            runtime.tick(&mut robot, &mut operator)?;
        }
        let wall = start.elapsed().as_secs_f64();
        let physics = robot.physics.as_secs_f64();
        let controller = wall - physics;
        anyhow::ensure!(
            runtime.refused() == 0,
            "the controller refused {} ticks",
            runtime.refused()
        );
        let row = (wall, physics, controller, ticks as f64 * dt);
        if best.is_none_or(|b| row.0 < b.0) {
            best = Some(row);
        }
    }
    let (wall, physics, controller, simulated) = best.expect("one round");
    let steps = (ticks * substeps) as f64;
    if args.json {
        println!(
            "{}",
            serde_json::json!({
                "robot": model.name,
                "control_ticks": ticks,
                "physics_steps": steps,
                "control_dt_s": dt,
                "wall_s": wall,
                "physics_s": physics,
                "controller_s": controller,
                "physics_steps_per_s": steps / physics,
                "controller_ticks_per_s": ticks as f64 / controller,
                "loop_ticks_per_s": ticks as f64 / wall,
                "real_time_factor": simulated / wall,
            })
        );
        return Ok(());
    }
    println!(
        "closed loop on `{}`: {ticks} control ticks ({simulated:.1} s simulated, {substeps} physics steps each), best of {} rounds",
        model.name,
        args.rounds.max(1)
    );
    println!(
        "{:<22} {:>10} {:>14} {:>16} {:>14}",
        "part", "wall s", "per tick µs", "rate", "real time ×"
    );
    for (name, seconds, rate, unit) in [
        ("physics alone", physics, steps / physics, "steps/s"),
        (
            "controller alone",
            controller,
            ticks as f64 / controller,
            "ticks/s",
        ),
        ("whole loop", wall, ticks as f64 / wall, "ticks/s"),
    ] {
        println!(
            "{:<22} {:>10.3} {:>14.1} {:>8.0} {:<7} {:>14.1}",
            name,
            seconds,
            seconds / ticks as f64 * 1e6,
            rate,
            unit,
            simulated / seconds
        );
    }
    Ok(())
}
