//! `locoman sim`: runs the robot in the MuJoCo simulator with the PD stand (until the
//! whole-body controller lands) and writes a run folder: `log.csv` (ground truth and sensors
//! per control tick), `scene.mjcf` (the compiled model) and `summary.json`.

use crate::robot::RobotArgs;
use anyhow::{Context, Result};
use locoman_model::assets;
use locoman_robot::{GroundTruthSource, Robot};
use locoman_sim::stand::stand_command;
use locoman_sim::{Scene, SimRobot};
use serde::Serialize;
use std::io::Write;
use std::path::PathBuf;

/// Arguments of `locoman sim`.
#[derive(clap::Args, Debug)]
pub struct Args {
    #[command(flatten)]
    robot: RobotArgs,
    /// A built-in scene (flat, bed, cabinet, objects) or a scene TOML file.
    #[arg(long, default_value = "flat")]
    scene: String,
    /// Simulated time, s.
    #[arg(long, default_value_t = 5.0)]
    duration: f64,
    /// Run folder (default: runs/sim-<unix time>).
    #[arg(long, value_name = "DIR")]
    out: Option<PathBuf>,
}

/// Loads a scene by built-in name or path.
pub fn load_scene(arg: &str) -> Result<Scene> {
    if locoman_sim::scene::BUILTIN_SCENES
        .iter()
        .any(|(n, _)| *n == arg)
    {
        return Ok(Scene::builtin(arg)?);
    }
    Ok(Scene::from_file(arg)?)
}

#[derive(Serialize)]
struct Summary {
    robot: String,
    scene: String,
    simulated_s: f64,
    control_steps: usize,
    physics_steps: usize,
    wall_s: f64,
    real_time_factor: f64,
    min_base_height_m: f64,
    max_base_drift_m: f64,
    body_contact: bool,
}

/// Runs the subcommand.
pub fn run(args: Args) -> Result<()> {
    anyhow::ensure!(
        args.duration.is_finite() && args.duration > 0.0 && args.duration <= 3600.0,
        "--duration must be in (0, 3600] s"
    );
    let model = args.robot.load()?;
    let scene = load_scene(&args.scene)?;
    let mut robot = SimRobot::new(&model, scene.sim.clone(), &scene)?;
    let out = args.out.unwrap_or_else(|| {
        let secs = std::time::SystemTime::now()
            .duration_since(std::time::UNIX_EPOCH)
            .map(|d| d.as_secs())
            .unwrap_or(0);
        PathBuf::from(format!("runs/sim-{secs}"))
    });
    std::fs::create_dir_all(&out).with_context(|| format!("creating {}", out.display()))?;
    std::fs::write(out.join("scene.mjcf"), &robot.mujoco().mjcf)?;
    let target = assets::standing_configuration(&model, scene.sim.initial_height);
    let cmd = stand_command(&model, &target);
    let steps = (args.duration / robot.control_dt()).round() as usize;

    let names: Vec<String> = model.actuated_joints().map(|j| j.name.clone()).collect();
    let mut log = std::io::BufWriter::new(std::fs::File::create(out.join("log.csv"))?);
    let mut header = vec!["time".to_string()];
    for c in [
        "x", "y", "z", "qx", "qy", "qz", "qw", "vx_b", "vy_b", "vz_b", "wx_b", "wy_b", "wz_b",
    ] {
        header.push(format!("true_base_{c}"));
    }
    header.extend(names.iter().map(|n| format!("true_q_{n}")));
    header.extend(names.iter().map(|n| format!("q_{n}")));
    header.extend(names.iter().map(|n| format!("dq_{n}")));
    header.extend(names.iter().map(|n| format!("tau_{n}")));
    for c in [
        "imu_qx", "imu_qy", "imu_qz", "imu_qw", "gyro_x", "gyro_y", "gyro_z", "acc_x", "acc_y",
        "acc_z",
    ] {
        header.push(c.to_string());
    }
    for leg in locoman_robot::LEGS {
        header.push(format!("foot_force_{leg}"));
    }
    for leg in locoman_robot::LEGS {
        header.push(format!("true_foot_force_{leg}"));
    }
    header.push("jaw_right".into());
    header.push("jaw_left".into());
    header.push("body_contact".into());
    writeln!(log, "{}", header.join(","))?;

    let bar = indicatif::ProgressBar::new(steps as u64).with_style(
        indicatif::ProgressStyle::with_template("{bar:30} {pos}/{len} ticks ({eta})")
            .expect("static template"),
    );
    let start = std::time::Instant::now();
    let p0 = robot.ground_truth().q[..3].to_vec();
    let (mut min_h, mut max_drift, mut touched) = (f64::INFINITY, 0.0f64, false);
    let mut row = String::new();
    for k in 0..steps {
        robot.write(&cmd)?;
        if let Err(e) = robot.step() {
            log.flush()?;
            return Err(e).context(format!(
                "simulation stopped at tick {k}; the log so far is in {}",
                out.display()
            ));
        }
        let (t, s) = (robot.ground_truth(), robot.read());
        row.clear();
        let mut push = |x: f64| {
            use std::fmt::Write as _;
            let _ = write!(row, "{x},");
        };
        push(t.time);
        let nq_base = if model.free_flyers.is_empty() { 0 } else { 7 };
        let nv_base = if model.free_flyers.is_empty() { 0 } else { 6 };
        for x in t.q.iter().take(nq_base).chain(t.v.iter().take(nv_base)) {
            push(*x);
        }
        if nq_base == 0 {
            for _ in 0..13 {
                push(0.0);
            }
        }
        for j in model.actuated_joints() {
            push(t.q[j.idx_q]);
        }
        for x in s.q.iter().chain(&s.dq).chain(&s.tau) {
            push(*x);
        }
        for x in s
            .imu
            .orientation_xyzw
            .iter()
            .chain(&s.imu.gyro_b)
            .chain(&s.imu.accelerometer_b)
        {
            push(*x);
        }
        for x in s
            .foot_forces
            .iter()
            .chain(&t.foot_forces)
            .chain(&s.gripper_jaws)
        {
            push(*x);
        }
        row.push_str(if t.body_contact { "1" } else { "0" });
        writeln!(log, "{row}")?;
        if nq_base > 0 {
            min_h = min_h.min(t.q[2]);
            let d =
                ((t.q[0] - p0[0]).powi(2) + (t.q[1] - p0[1]).powi(2) + (t.q[2] - p0[2]).powi(2))
                    .sqrt();
            max_drift = max_drift.max(d);
        }
        touched |= t.body_contact;
        if k % 400 == 0 {
            log.flush()?;
            bar.set_position(k as u64);
        }
    }
    log.flush()?;
    bar.finish_and_clear();
    let wall = start.elapsed().as_secs_f64();
    let simulated = steps as f64 * robot.control_dt();
    let summary = Summary {
        robot: model.name.clone(),
        scene: args.scene.clone(),
        simulated_s: simulated,
        control_steps: steps,
        physics_steps: steps * robot.substeps(),
        wall_s: wall,
        real_time_factor: simulated / wall,
        min_base_height_m: min_h,
        max_base_drift_m: max_drift,
        body_contact: touched,
    };
    std::fs::write(
        out.join("summary.json"),
        serde_json::to_string_pretty(&summary)? + "\n",
    )?;
    println!(
        "simulated {:.2} s of `{}` in scene `{}` ({:.1}× real time): base height ≥ {:.4} m, drift ≤ {:.2e} m, body contact: {}",
        simulated, model.name, args.scene, summary.real_time_factor, min_h, max_drift, touched
    );
    println!(
        "run folder: {} (log.csv, scene.mjcf, summary.json)",
        out.display()
    );
    Ok(())
}
