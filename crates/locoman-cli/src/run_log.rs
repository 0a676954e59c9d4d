//! The figures of `summary.json` that come from every tick (lowest base, drift, contacts) and,
//! with `--csv`, the run folder's `log.csv`, one row per control tick (ground truth, sensors,
//! the estimate the controllers ran on) for spreadsheets: the same for `locoman sim` and for
//! `locoman real` on the hardware-in-the-loop bench, whose ground truth is the bench's
//! simulator. The run's full log is `run.mcap` (`locoman_log`).

use anyhow::Result;
use locoman_model::Model;
use locoman_robot::{GroundTruth, SensorReadings};
use std::io::Write;
use std::path::Path;

/// The run folder `out`, or `runs/<prefix>-<unix time>`, created.
pub fn run_folder(out: Option<std::path::PathBuf>, prefix: &str) -> Result<std::path::PathBuf> {
    use anyhow::Context as _;
    let out = out.unwrap_or_else(|| {
        let secs = std::time::SystemTime::now()
            .duration_since(std::time::UNIX_EPOCH)
            .map(|d| d.as_secs())
            .unwrap_or(0);
        std::path::PathBuf::from(format!("runs/{prefix}-{secs}"))
    });
    std::fs::create_dir_all(&out).with_context(|| format!("creating {}", out.display()))?;
    Ok(out)
}

/// A simulator's scene shape as the model's (full sizes).
pub fn scene_shape(s: &locoman_sim::SceneShape) -> locoman_model::multibody::Shape {
    use locoman_model::multibody::Shape;
    match *s {
        locoman_sim::SceneShape::Box(h) => Shape::Box {
            size: h.map(|x| 2.0 * x),
        },
        locoman_sim::SceneShape::Sphere(radius) => Shape::Sphere { radius },
        locoman_sim::SceneShape::Cylinder(radius, half) => Shape::Cylinder {
            radius,
            length: 2.0 * half,
        },
    }
}

/// Starts the run's log: `dir/run.mcap` when `dir` is given (created if missing), also served
/// live on `foxglove` when given (its address handed to `announce`), with the scene's `objects`
/// drawn; `lossless` waits for the log rather than dropping ticks (simulation).
pub fn start_recorder(
    model: &Model,
    dir: Option<&Path>,
    foxglove: Option<std::net::SocketAddr>,
    lossless: bool,
    objects: &[locoman_sim::SceneShape],
    announce: impl FnOnce(&str),
) -> Result<locoman_log::RunRecorder> {
    use anyhow::Context as _;
    if let Some(d) = dir {
        std::fs::create_dir_all(d).with_context(|| format!("creating {}", d.display()))?;
    }
    let recorder = locoman_log::RunRecorder::start(
        model,
        locoman_log::RecorderConfig {
            mcap: dir.map(locoman_log::mcap_path),
            foxglove,
            lossless,
            scene_objects: objects.iter().map(scene_shape).collect(),
            ..locoman_log::RecorderConfig::default()
        },
    )
    .context("starting the run's log")?;
    if let Some(addr) = recorder.server_addr() {
        announce(&format!(
            "Foxglove live view: ws://{addr} (Foxglove: Open connection → Foxglove WebSocket)"
        ));
    }
    Ok(recorder)
}

/// The files of a run folder to list: `run.mcap`, `log.csv` with `csv`, then `others`.
pub fn folder_files<'a>(csv: bool, others: &[&'a str]) -> Vec<&'a str> {
    let mut files = vec![locoman_log::MCAP_FILE];
    if csv {
        files.push("log.csv");
    }
    files.extend_from_slice(others);
    files
}

/// The log being written and its running figures.
pub struct RunLog {
    /// `log.csv`, when asked for.
    log: Option<std::io::BufWriter<std::fs::File>>,
    row: String,
    /// Actuated joints' configuration indices.
    joints: Vec<usize>,
    /// Whether the model has a floating base (base height and drift are tracked).
    floating: bool,
    /// Where the base started, m.
    p0: [f64; 3],
    /// Lowest true base height so far, m.
    min_base_height: f64,
    /// Farthest true base distance from the start so far, m.
    max_base_drift: f64,
    /// Whether the body touched anything (the bimanual seat's thighs on the floor included).
    pub body_contact: bool,
    /// Whether the body touched anything but legs resting on the floor: a collision in every
    /// posture (`GroundTruth::other_body_contact`).
    pub other_body_contact: bool,
    /// Whether the trunk touched anything.
    pub torso_contact: bool,
}

impl RunLog {
    /// The lowest true base height so far, m (`None` for a fixed base).
    pub fn min_base_height(&self) -> Option<f64> {
        self.floating.then_some(self.min_base_height)
    }

    /// The largest true base displacement from the start so far, m (`None` for a fixed base).
    pub fn max_base_drift(&self) -> Option<f64> {
        self.floating.then_some(self.max_base_drift)
    }

    /// The figures of a run of `model` starting at the true state `start`, and with `csv`
    /// `dir/log.csv` created with its header.
    pub fn create(dir: &Path, model: &Model, start: &GroundTruth, csv: bool) -> Result<Self> {
        let log = if csv {
            Some(Self::create_csv(dir, model)?)
        } else {
            None
        };
        let floating = !model.free_flyers.is_empty();
        let p0 = if floating && start.q.len() >= 3 {
            [start.q[0], start.q[1], start.q[2]]
        } else {
            [0.0; 3]
        };
        Ok(Self {
            log,
            row: String::new(),
            joints: model.actuated_joints().map(|j| j.idx_q).collect(),
            floating,
            p0,
            min_base_height: f64::INFINITY,
            max_base_drift: 0.0,
            body_contact: false,
            other_body_contact: false,
            torso_contact: false,
        })
    }

    /// `dir/log.csv` with its header.
    fn create_csv(dir: &Path, model: &Model) -> Result<std::io::BufWriter<std::fs::File>> {
        let names: Vec<String> = model.actuated_joints().map(|j| j.name.clone()).collect();
        let mut log = std::io::BufWriter::new(std::fs::File::create(dir.join("log.csv"))?);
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
        for c in ["x", "y", "z", "qx", "qy", "qz", "qw"] {
            header.push(format!("est_base_{c}"));
        }
        writeln!(log, "{}", header.join(","))?;
        Ok(log)
    }

    /// Takes in one tick: the true state `truth` (`None` on hardware: its columns are NaN),
    /// the readings `s` and the estimate the controllers ran on (`None` while settling); with
    /// a CSV, appends its row.
    pub fn record(
        &mut self,
        truth: Option<&GroundTruth>,
        s: &SensorReadings,
        estimate: Option<&[f64]>,
    ) -> Result<()> {
        use std::fmt::Write as _;
        let truth = truth.filter(|t| !t.q.is_empty());
        if let (Some(t), true) = (truth, self.floating) {
            self.min_base_height = self.min_base_height.min(t.q[2]);
            let d = (0..3)
                .map(|k| (t.q[k] - self.p0[k]).powi(2))
                .sum::<f64>()
                .sqrt();
            self.max_base_drift = self.max_base_drift.max(d);
        }
        if let Some(t) = truth {
            self.body_contact |= t.body_contact;
            self.other_body_contact |= t.other_body_contact;
            self.torso_contact |= t.touching("trunk");
        }
        if self.log.is_none() {
            return Ok(());
        }
        let Some(t) = truth else {
            let row = &mut self.row;
            row.clear();
            let _ = write!(row, "{},", s.time);
            for _ in 0..13 + self.joints.len() {
                row.push_str("NaN,");
            }
            return self.finish_row(s, [f64::NAN; 4], "NaN", estimate);
        };
        let row = &mut self.row;
        row.clear();
        let mut push = |x: f64| {
            let _ = write!(row, "{x},");
        };
        push(t.time);
        if self.floating {
            for x in t.q.iter().take(7).chain(t.v.iter().take(6)) {
                push(*x);
            }
        } else {
            for _ in 0..13 {
                push(0.0);
            }
        }
        for &i in &self.joints {
            push(t.q[i]);
        }
        let contact = if t.body_contact { "1" } else { "0" };
        self.finish_row(s, t.foot_forces, contact, estimate)
    }

    /// The sensor, contact and estimate columns of a row, and the row written.
    fn finish_row(
        &mut self,
        s: &SensorReadings,
        true_foot_forces: [f64; 4],
        contact: &str,
        estimate: Option<&[f64]>,
    ) -> Result<()> {
        use std::fmt::Write as _;
        let row = &mut self.row;
        let mut push = |x: f64| {
            let _ = write!(row, "{x},");
        };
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
            .chain(&true_foot_forces)
            .chain(&s.gripper_jaws)
        {
            push(*x);
        }
        row.push_str(contact);
        match estimate {
            Some(q) => {
                for x in &q[..7.min(q.len())] {
                    let _ = write!(row, ",{x}");
                }
            }
            None => row.push_str(",0,0,0,0,0,0,1"),
        }
        if let Some(log) = &mut self.log {
            writeln!(log, "{}", self.row)?;
        }
        Ok(())
    }

    /// Writes out what is buffered.
    pub fn flush(&mut self) -> Result<()> {
        if let Some(log) = &mut self.log {
            log.flush()?;
        }
        Ok(())
    }
}

/// `summary.json` of a run folder.
#[derive(serde::Serialize)]
pub struct Summary {
    pub robot: String,
    pub scene: String,
    pub simulated_s: f64,
    pub control_steps: usize,
    pub physics_steps: usize,
    pub wall_s: f64,
    pub real_time_factor: f64,
    /// Lowest true base height, m (`None`, and left out, for a fixed base).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub min_base_height_m: Option<f64>,
    /// Largest true base displacement from the start, m (`None` for a fixed base).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub max_base_drift_m: Option<f64>,
    pub body_contact: bool,
    /// Body contact other than legs resting on the floor (the bimanual seat's support): a
    /// collision whatever the mode.
    pub other_body_contact: bool,
    pub torso_contact: bool,
    pub controller: String,
    pub refused_ticks: usize,
    /// Ticks without a fresh reading (on a real link: states lost or late).
    pub stale_ticks: usize,
    /// Ticks of the controlled sit-down because the controller kept refusing (the robot sat
    /// down and stayed down).
    pub sat_down_ticks: usize,
}

impl Summary {
    /// The base's lowest height and largest drift, for a line of text.
    pub fn base_text(&self) -> String {
        match (self.min_base_height_m, self.max_base_drift_m) {
            (Some(h), Some(d)) => format!("base height ≥ {h:.4} m, drift ≤ {d:.2e} m"),
            _ => "fixed base".into(),
        }
    }

    /// Writes `dir/summary.json`.
    pub fn write(&self, dir: &Path) -> Result<()> {
        std::fs::write(
            dir.join("summary.json"),
            serde_json::to_string_pretty(self)? + "\n",
        )?;
        Ok(())
    }
}
