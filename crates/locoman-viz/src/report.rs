//! The run report: one self-contained HTML page a person opens offline in a browser, with a 3D
//! replay of the robot and the plots of a run.
//!
//! * **3D replay** — the robot's URDF collision shapes drawn as wireframes (boxes as boxes,
//!   cylinders as their axis, spheres as points) from the ground-truth body poses, the scene's
//!   obstacles, objects and cabinet parts the same way, the foot
//!   contact forces as arrows (1 mm per newton), the controller's targets (torso, swing feet,
//!   grippers) as markers, a ground grid, a time slider, play/pause and an orbiting camera (drag
//!   to turn, wheel to zoom). The page's JavaScript is ours, in this file; it draws on a 2D
//!   canvas with its own perspective projection, so it needs no library and no network.
//! * **Plots** — velocity (true vs commanded), height and tilt, gripper tracking error, foot
//!   forces, and a mode timeline, drawn by plotters into inline SVG.
//!
//! Frames are recorded at [`REPLAY_HZ`]; the plots use every recorded frame too. Positions are
//! in the simulator's world (z up, m); targets are in the controller's (estimated) world, which
//! differs from it by the estimator's error (millimetres).

use crate::plot::register_font;
use locoman_commander::Directive;
use locoman_dynamics::algorithm::kinematics::forward_kinematics;
use locoman_dynamics::Data;
use locoman_model::multibody::Shape;
use locoman_model::spatial::{matrix_to_quat_xyzw, quat_xyzw_to_matrix, tilt, Mat3, Vec3};
use locoman_model::Model;
use locoman_robot::GroundTruthSource;
use locoman_runtime::TickRecord;
use locoman_sim::{SceneShape, SimRobot};
use plotters::prelude::*;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

/// Replay frames per second of simulated time.
pub const REPLAY_HZ: f64 = 30.0;

/// Why the report was not written.
#[derive(Debug, thiserror::Error)]
pub enum ReportError {
    /// Writing the file failed.
    #[error("writing {path}: {source}")]
    Io {
        /// The file.
        path: String,
        /// The I/O error.
        source: std::io::Error,
    },
    /// A plot failed to render.
    #[error("plot `{plot}`: {reason}")]
    Plot {
        /// Which plot.
        plot: &'static str,
        /// What plotters said.
        reason: String,
    },
    /// Nothing was recorded.
    #[error("no frames were recorded")]
    Empty,
    /// The Rerun recording (`rerun` feature) failed.
    #[error("{0}")]
    Rrd(String),
    /// A configuration of the wrong size or with NaN.
    #[error("bad state at t = {time} s: {reason}")]
    BadState {
        /// Simulated time, s.
        time: f64,
        /// What is wrong.
        reason: String,
    },
}

/// What the run was doing at one instant, for the report.
#[derive(Debug, Clone, Default)]
pub struct ReportSample<'a> {
    /// Simulated time, s.
    pub time: f64,
    /// True configuration (model convention).
    pub q: &'a [f64],
    /// True velocity (model convention: base twist in the base frame).
    pub v: &'a [f64],
    /// True foot normal forces FR, FL, RR, RL, N.
    pub foot_forces: [f64; 4],
    /// The commander's state, as a short label (`stance`, `single_gripper_right`, `stance → locomotion`…).
    pub mode: &'a str,
    /// Commanded velocity `(vx, vy, yaw rate)` in the heading frame, m/s and rad/s.
    pub velocity_command: [f64; 3],
    /// Controller targets as points in the controller's world: torso, swing feet, gripper
    /// positions.
    pub targets: Vec<Vec3>,
    /// Gripper position targets (right, left) if manipulating, controller's world, m.
    pub gripper_targets: [Option<Vec3>; 2],
    /// The configuration the controller ran on (its estimate), if not the true one: targets are
    /// carried into the true world by the base's offset between the two, so that they sit where
    /// the controller wanted them relative to the robot.
    pub estimate_q: Option<&'a [f64]>,
    /// Poses of the scene geoms of [`ReportRecorder::set_scene`], in its order (world, m).
    pub scene_poses: &'a [(Vec3, Mat3)],
}

/// Per-frame series kept for the plots.
#[derive(Debug, Default, Clone)]
struct Series {
    t: Vec<f64>,
    v_true: Vec<[f64; 3]>,
    v_cmd: Vec<[f64; 3]>,
    height: Vec<f64>,
    tilt: Vec<f64>,
    forces: Vec<[f64; 4]>,
    gripper_error_mm: Vec<[Option<f64>; 2]>,
    mode: Vec<usize>,
}

/// Collects replay frames during a run and writes the report.
pub struct ReportRecorder {
    model: Model,
    data: Data,
    gripper_frames: [Option<usize>; 2],
    foot_frames: Vec<usize>,
    next_time: f64,
    /// Frame records, one JSON array each (layout in `record`).
    frames: Vec<String>,
    modes: Vec<String>,
    series: Series,
    scene: Vec<SceneShape>,
    scene_geoms: Vec<usize>,
    scene_poses: Vec<(Vec3, Mat3)>,
    /// Shapes drawn after the simulator's scene geoms ([`Self::set_extras`]) and their latest
    /// poses.
    extras: Vec<SceneShape>,
    extra_poses: Vec<(Vec3, Mat3)>,
    /// The Rerun recording written beside the report, and whether its scene is logged.
    #[cfg(feature = "rerun")]
    rrd: Option<(crate::rrd::RrdRecorder, bool)>,
}

impl ReportRecorder {
    /// A recorder for runs of `model`.
    ///
    /// ```
    /// use locoman_control::joint_pd::stand_command_at;
    /// use locoman_robot::Robot;
    /// use locoman_sim::{Scene, SimRobot};
    /// use locoman_viz::report::ReportRecorder;
    ///
    /// let model = locoman_model::assets::locoman();
    /// let scene = Scene::builtin("flat")?;
    /// let mut robot = SimRobot::new(&model, scene.sim.clone(), &scene)?;
    /// let stand = stand_command_at(&model, scene.sim.initial_height);
    /// let mut report = ReportRecorder::new(&model);
    /// for _ in 0..100 {
    ///     robot.write(&stand)?;
    ///     robot.step()?;
    ///     report.record_tick(&robot, None)?;
    /// }
    /// let dir = std::env::temp_dir().join(format!("locoman-doc-{}", std::process::id()));
    /// std::fs::create_dir_all(&dir)?;
    /// let page = report.write_report(&dir, "standing", &serde_json::json!({"ticks": 100}), &[])?;
    /// assert!(std::fs::read_to_string(&page)?.contains("standing"));
    /// # std::fs::remove_dir_all(&dir)?;
    /// # Ok::<(), Box<dyn std::error::Error>>(())
    /// ```
    pub fn new(model: &Model) -> Self {
        let layout = locoman_model::RobotLayout::from_model(model).ok();
        let gripper_frames = match layout.as_ref().map(|l| l.grippers()) {
            Some(Ok(g)) => g.map(Some),
            _ => [None; 2],
        };
        let foot_frames = layout.map(|l| l.feet().to_vec()).unwrap_or_default();
        Self {
            model: model.clone(),
            data: Data::new(model),
            gripper_frames,
            foot_frames,
            next_time: 0.0,
            frames: Vec::new(),
            modes: Vec::new(),
            series: Series::default(),
            scene: Vec::new(),
            scene_geoms: Vec::new(),
            scene_poses: Vec::new(),
            extras: Vec::new(),
            extra_poses: Vec::new(),
            #[cfg(feature = "rerun")]
            rrd: None,
        }
    }

    /// Also writes every replay frame to the Rerun recording `path` (`.rrd`).
    #[cfg(feature = "rerun")]
    pub fn record_rrd(&mut self, path: &Path) -> Result<(), ReportError> {
        let rrd = crate::rrd::RrdRecorder::create(&self.model, path)
            .map_err(|e| ReportError::Rrd(e.to_string()))?;
        self.rrd = Some((rrd, false));
        Ok(())
    }

    /// Flushes the Rerun recording, if one is written.
    #[cfg(feature = "rerun")]
    pub fn finish_rrd(&self) -> Result<(), ReportError> {
        match &self.rrd {
            Some((rrd, _)) => rrd.finish().map_err(|e| ReportError::Rrd(e.to_string())),
            None => Ok(()),
        }
    }

    /// The scene's shapes drawn beside the robot (obstacles, objects, cabinet parts), in the
    /// order of [`ReportSample::scene_poses`]. Set it before the first frame.
    pub fn set_scene(&mut self, shapes: Vec<SceneShape>) {
        self.scene = shapes;
    }

    /// Shapes drawn beside the simulator's scene by [`Self::record_tick`] (the vision
    /// platform's shells, say), posed by [`Self::set_extra_poses`]. Set them before the first
    /// frame.
    pub fn set_extras(&mut self, shapes: Vec<SceneShape>) {
        self.extra_poses = vec![(Vec3::repeat(1e3), Mat3::identity()); shapes.len()];
        self.extras = shapes;
    }

    /// The poses of the shapes of [`Self::set_extras`] from now on, in their order (world, m); a
    /// missing one is not drawn.
    pub fn set_extra_poses(&mut self, poses: &[Option<(Vec3, Mat3)>]) {
        for (slot, pose) in self.extra_poses.iter_mut().zip(poses) {
            *slot = pose.unwrap_or((Vec3::repeat(1e3), Mat3::identity()));
        }
    }

    /// Records `sample` if a replay frame is due (every `1 / REPLAY_HZ` s); cheap otherwise.
    pub fn record(&mut self, sample: &ReportSample<'_>) -> Result<(), ReportError> {
        if sample.time + 1e-9 < self.next_time {
            return Ok(());
        }
        self.next_time = sample.time + 1.0 / REPLAY_HZ;
        let bad = |reason: String| ReportError::BadState {
            time: sample.time,
            reason,
        };
        if sample.q.len() != self.model.nq || sample.v.len() != self.model.nv {
            return Err(bad("state of the wrong length".into()));
        }
        if sample.q.iter().chain(sample.v).any(|x| !x.is_finite()) {
            return Err(bad("non-finite state".into()));
        }
        forward_kinematics(&self.model, &mut self.data, sample.q)
            .map_err(|e| bad(e.to_string()))?;
        let mode = match self.modes.iter().position(|m| m == sample.mode) {
            Some(i) => i,
            None => {
                self.modes.push(sample.mode.to_string());
                self.modes.len() - 1
            }
        };
        // Controller world → true world: T_true · T_est⁻¹ of the base.
        let (r_true, p_true) = (
            quat_xyzw_to_matrix(sample.q[3], sample.q[4], sample.q[5], sample.q[6]),
            Vec3::new(sample.q[0], sample.q[1], sample.q[2]),
        );
        let to_true = |x: Vec3| match sample.estimate_q {
            Some(e) if e.len() >= 7 && e.iter().take(7).all(|v| v.is_finite()) => {
                let r_est = quat_xyzw_to_matrix(e[3], e[4], e[5], e[6]);
                let p_est = Vec3::new(e[0], e[1], e[2]);
                p_true + r_true * (r_est.transpose() * (x - p_est))
            }
            _ => x,
        };
        let frame_point = |data: &Data, f: usize| {
            let fr = &self.model.frames[f];
            data.o_m_i[fr.parent_joint].act_point(&fr.placement.translation)
        };
        // Frame record: [t, mode, poses (7 per joint body), feet (3 × 4), forces (4), targets…].
        let r = |x: f64| (x * 1e4).round() / 1e4;
        let mut rec = format!("[{},{}", r(sample.time), mode);
        for j in 1..self.model.njoints() {
            let m = &self.data.o_m_i[j];
            let quat = matrix_to_quat_xyzw(&m.rotation);
            for x in m.translation.iter().chain(quat.iter()) {
                let _ = write!(rec, ",{}", r(*x));
            }
        }
        let mut feet = [Vec3::zeros(); 4];
        for (k, f) in self.foot_frames.iter().enumerate().take(4) {
            feet[k] = frame_point(&self.data, *f);
        }
        for p in &feet {
            let _ = write!(rec, ",{},{},{}", r(p.x), r(p.y), r(p.z));
        }
        for f in sample.foot_forces {
            let _ = write!(rec, ",{}", r(f));
        }
        for k in 0..self.scene.len() {
            let (p, rot) = sample
                .scene_poses
                .get(k)
                .copied()
                .unwrap_or((Vec3::repeat(1e3), Mat3::identity()));
            let quat = matrix_to_quat_xyzw(&rot);
            for x in p.iter().chain(quat.iter()) {
                let _ = write!(rec, ",{}", r(*x));
            }
        }
        let targets: Vec<Vec3> = sample.targets.iter().map(|p| to_true(*p)).collect();
        for p in &targets {
            let _ = write!(rec, ",{},{},{}", r(p.x), r(p.y), r(p.z));
        }
        rec.push(']');
        self.frames.push(rec);
        #[cfg(feature = "rerun")]
        if let Some((rrd, scene_logged)) = self.rrd.as_mut() {
            if !*scene_logged {
                rrd.set_scene(&self.scene)
                    .map_err(|e| ReportError::Rrd(e.to_string()))?;
                *scene_logged = true;
            }
            let bodies: Vec<(Vec3, Mat3)> = (1..self.model.njoints())
                .map(|j| (self.data.o_m_i[j].translation, self.data.o_m_i[j].rotation))
                .collect();
            let mut feet_forces = [(Vec3::zeros(), 0.0); 4];
            for k in 0..4 {
                feet_forces[k] = (feet[k], sample.foot_forces[k]);
            }
            rrd.frame(&crate::rrd::RrdFrame {
                time: sample.time,
                mode: sample.mode,
                bodies: &bodies,
                feet: feet_forces,
                targets: &targets,
                scene_poses: sample.scene_poses,
                height_tilt: (sample.q[2], tilt(&r_true)),
            })
            .map_err(|e| ReportError::Rrd(e.to_string()))?;
        }
        // Plot series.
        let s = &mut self.series;
        s.t.push(sample.time);
        let base_r = r_true;
        // Velocity in the heading frame (yaw only), comparable with the command.
        let yaw = base_r[(1, 0)].atan2(base_r[(0, 0)]);
        let v_w = base_r * Vec3::new(sample.v[0], sample.v[1], sample.v[2]);
        let w_w = base_r * Vec3::new(sample.v[3], sample.v[4], sample.v[5]);
        let (c, sn) = (yaw.cos(), yaw.sin());
        s.v_true
            .push([c * v_w.x + sn * v_w.y, -sn * v_w.x + c * v_w.y, w_w.z]);
        s.v_cmd.push(sample.velocity_command);
        s.height.push(sample.q[2]);
        s.tilt.push(tilt(&base_r));
        s.forces.push(sample.foot_forces);
        let mut errors = [None, None];
        for (error, (target, frame)) in errors
            .iter_mut()
            .zip(sample.gripper_targets.iter().zip(&self.gripper_frames))
        {
            if let (Some(target), Some(f)) = (target, frame) {
                *error = Some((frame_point(&self.data, *f) - to_true(*target)).norm() * 1e3);
            }
        }
        s.gripper_error_mm.push(errors);
        s.mode.push(mode);
        Ok(())
    }

    /// Records the simulator's state after a tick, with the runtime's record of it (commander
    /// state, commanded velocity, controller targets, estimate) when the runtime drives the
    /// robot (stance and no targets otherwise).
    pub fn record_tick(
        &mut self,
        robot: &SimRobot,
        tick: Option<&TickRecord>,
    ) -> Result<(), ReportError> {
        let truth = robot.ground_truth();
        if truth.time + 1e-9 < self.next_time {
            return Ok(());
        }
        if self.frames.is_empty() {
            let geoms = robot.mujoco().scene_geoms();
            self.scene = geoms.iter().map(|g| g.shape).collect();
            self.scene.extend(self.extras.iter().copied());
            self.scene_geoms = geoms.iter().map(|g| g.id).collect();
        }
        let mut poses = std::mem::take(&mut self.scene_poses);
        robot
            .mujoco()
            .geom_poses_into(self.scene_geoms.iter().copied(), &mut poses);
        poses.extend(self.extra_poses.iter().copied());
        let result = self.record_state(truth, &poses, tick);
        self.scene_poses = poses;
        result
    }

    /// Records a true state `truth` (from any simulator: MuJoCo here, or the
    /// hardware-in-the-loop bench behind the real backend) with the poses of the scene's shapes
    /// of [`ReportRecorder::set_scene`] and the runtime's record of the tick.
    pub fn record_state(
        &mut self,
        truth: &locoman_robot::GroundTruth,
        scene_poses: &[(Vec3, Mat3)],
        tick: Option<&TickRecord>,
    ) -> Result<(), ReportError> {
        if truth.time + 1e-9 < self.next_time {
            return Ok(());
        }
        let (mode, velocity_command, targets, gripper_targets) = match tick {
            Some(m) => {
                let v = m.velocity;
                let (targets, grippers) = match &m.directive {
                    Some(Directive::WholeBody(c)) => {
                        let mut points = vec![c.torso_position.position];
                        points.extend(c.swing_feet.iter().flatten().map(|f| f.position));
                        points.extend(c.gripper_positions.iter().flatten().map(|g| g.position));
                        (points, c.gripper_positions.map(|g| g.map(|g| g.position)))
                    }
                    Some(Directive::Seated(s)) => {
                        let grippers = s.grippers.map(|g| g.position.position);
                        (grippers.to_vec(), grippers.map(Some))
                    }
                    Some(Directive::Joints(_)) | None => (Vec::new(), [None; 2]),
                };
                (
                    m.state.to_string(),
                    [v.vx, v.vy, v.yaw_rate],
                    targets,
                    grippers,
                )
            }
            None => ("stance".to_string(), [0.0; 3], Vec::new(), [None; 2]),
        };
        self.record(&ReportSample {
            time: truth.time,
            q: &truth.q,
            v: &truth.v,
            foot_forces: truth.foot_forces,
            mode: &mode,
            velocity_command,
            targets,
            gripper_targets,
            estimate_q: tick.and_then(|m| m.estimate()),
            scene_poses,
        })
    }

    /// The replay's data: title, robot and scene shapes, mode names and the given frame
    /// records, as the page's JSON.
    fn data_json(&self, title: &str, frames: &[String]) -> String {
        let bodies = self.model.njoints() - 1;
        let scene: Vec<String> = self
            .scene
            .iter()
            .map(|s| match s {
                SceneShape::Box(h) => format!("[\"box\",{},{},{}]", h[0], h[1], h[2]),
                SceneShape::Sphere(r) => format!("[\"sph\",{r},0,0]"),
                SceneShape::Cylinder(r, h) => format!("[\"cyl\",{r},{h},0]"),
            })
            .collect();
        format!(
            "{{\"title\":{},\"bodies\":{bodies},\"modes\":{},\"shapes\":{},\"scene\":[{}],\"frames\":[\n{}\n]}}",
            serde_json::Value::String(title.to_string()),
            serde_json::to_string(&self.modes).unwrap_or_else(|_| "[]".into()),
            self.shapes_json(),
            scene.join(","),
            frames.join(",\n")
        )
    }

    /// A live page for a run in progress: the replay (no plots) that fetches new frames from
    /// `/frames?from=N` and follows the latest one (see [`crate::live::LiveView`]).
    pub fn live_page(&self, title: &str) -> String {
        let data = self.data_json(title, &[]);
        PAGE.replace("{{LINKS}}", "live view: frames arrive as the robot runs")
            .replace("{{TITLE}}", &html_escape(title))
            .replace("{{SUMMARY}}", "")
            .replace("{{PLOTS}}", "")
            .replace("{{DATA}}", &data.replace("</", "<\\/"))
            .replace("{{SCRIPT}}", &format!("{LIVE_SCRIPT}\n{SCRIPT}"))
    }

    /// Frame records from index `from` on, with the mode names, as the JSON the live page
    /// polls: `{"modes": [...], "frames": [...]}` (at most `max` frames).
    pub fn frames_json(&self, from: usize, max: usize) -> String {
        let end = self.frames.len().min(from.saturating_add(max));
        let slice = self.frames.get(from.min(end)..end).unwrap_or(&[]);
        format!(
            "{{\"modes\":{},\"next\":{end},\"frames\":[{}]}}",
            serde_json::to_string(&self.modes).unwrap_or_else(|_| "[]".into()),
            slice.join(",")
        )
    }

    /// Frames recorded so far.
    pub fn frames(&self) -> usize {
        self.frames.len()
    }

    /// The shapes drawn in the replay, as JSON: `[body, kind, placement (3 + 9), size (3)]`.
    fn shapes_json(&self) -> String {
        let mut out = String::from("[");
        let mut first = true;
        for c in &self.model.collisions {
            let (kind, size) = match &c.shape {
                Shape::Box { size } => ("box", *size),
                Shape::Cylinder { radius, length } | Shape::Capsule { radius, length } => {
                    ("cyl", [*radius, *length, 0.0])
                }
                Shape::Sphere { radius } => ("sph", [*radius, 0.0, 0.0]),
                Shape::Mesh { .. } => continue,
            };
            if c.parent_joint == 0 {
                continue;
            }
            if !first {
                out.push(',');
            }
            first = false;
            let p = &c.placement;
            let rot: &Mat3 = &p.rotation;
            let _ = write!(
                out,
                "[{},\"{kind}\",[{},{},{}],[{}],[{},{},{}]]",
                c.parent_joint - 1,
                p.translation.x,
                p.translation.y,
                p.translation.z,
                // Row-major rotation.
                (0..3)
                    .flat_map(|i| (0..3).map(move |j| (i, j)))
                    .map(|(i, j)| rot[(i, j)].to_string())
                    .collect::<Vec<_>>()
                    .join(","),
                size[0],
                size[1],
                size[2]
            );
        }
        out.push(']');
        out
    }

    /// Writes `report.html` into `dir`, with `title`, the run's `summary` (shown as a table)
    /// and links to the run's other files in `dir` (`links`: file names, e.g. `log.csv`).
    /// Returns the file's path.
    pub fn write_report(
        &self,
        dir: &Path,
        title: &str,
        summary: &serde_json::Value,
        links: &[&str],
    ) -> Result<PathBuf, ReportError> {
        if self.frames.is_empty() {
            return Err(ReportError::Empty);
        }
        let plots = self.plots()?;
        let data = self.data_json(title, &self.frames);
        let mut rows = String::new();
        if let Some(map) = summary.as_object() {
            for (k, v) in map {
                let value = match v {
                    serde_json::Value::Number(n) => n
                        .as_f64()
                        .map(|x| {
                            if x.fract() == 0.0 {
                                format!("{x}")
                            } else {
                                format!("{x:.4}")
                            }
                        })
                        .unwrap_or_default(),
                    serde_json::Value::String(s) => s.clone(),
                    other => other.to_string(),
                };
                let _ = write!(
                    rows,
                    "<tr><th>{}</th><td>{}</td></tr>",
                    html_escape(k),
                    html_escape(&value)
                );
            }
        }
        let links = links
            .iter()
            .map(|f| format!("<a href=\"{0}\">{0}</a>", html_escape(f)))
            .collect::<Vec<_>>()
            .join(" · ");
        let html = PAGE
            .replace("{{LINKS}}", &links)
            .replace("{{TITLE}}", &html_escape(title))
            .replace("{{SUMMARY}}", &rows)
            .replace(
                "{{PLOTS}}",
                &format!("<h2 style=\"font-size:18px\">Plots</h2>\n{plots}"),
            )
            .replace("{{DATA}}", &data.replace("</", "<\\/"))
            .replace("{{SCRIPT}}", SCRIPT);
        let path = dir.join("report.html");
        std::fs::write(&path, html).map_err(|source| ReportError::Io {
            path: path.display().to_string(),
            source,
        })?;
        Ok(path)
    }

    /// The plots as inline SVG sections.
    fn plots(&self) -> Result<String, ReportError> {
        register_font();
        let s = &self.series;
        let t_end = s.t.last().copied().unwrap_or(1.0).max(1e-3);
        let mut out = String::from("<div class=\"legend\">");
        for (k, m) in self.modes.iter().enumerate() {
            let c = Palette99::pick(k).to_rgba();
            let _ = write!(
                out,
                "<span><b style=\"color:rgb({},{},{})\">■</b> {}</span>",
                c.0,
                c.1,
                c.2,
                html_escape(m)
            );
        }
        out.push_str("</div>\n");
        // Mode timeline.
        out.push_str(&svg("mode timeline", 1100, 150, |root| {
            let mut chart = ChartBuilder::on(&root)
                .margin(10)
                .x_label_area_size(28)
                .build_cartesian_2d(0.0..t_end, 0.0..1.0)?;
            chart
                .configure_mesh()
                .disable_y_mesh()
                .disable_y_axis()
                .x_desc("t, s")
                .draw()?;
            let mut start = 0;
            for k in 1..=s.t.len() {
                if k == s.t.len() || s.mode[k] != s.mode[start] {
                    let (t0, t1) = (s.t[start], s.t.get(k).copied().unwrap_or(t_end));
                    let colour = Palette99::pick(s.mode[start]).mix(0.6);
                    chart.draw_series(std::iter::once(Rectangle::new(
                        [(t0, 0.0), (t1, 1.0)],
                        colour.filled(),
                    )))?;
                    // Label the band when the text (about 7.5 px a character) fits in it.
                    let label = &self.modes[s.mode[start]];
                    if (t1 - t0) / t_end * 1060.0 > 7.5 * label.chars().count() as f64 + 6.0 {
                        chart.draw_series(std::iter::once(Text::new(
                            label.clone(),
                            (t0 + 0.005 * t_end, 0.55),
                            ("sans-serif", 13),
                        )))?;
                    }
                    start = k;
                }
            }
            Ok(())
        })?);
        let lines = |name: &'static str,
                     y_desc: &'static str,
                     curves: Vec<Curve>|
         -> Result<String, ReportError> {
            svg(name, 1100, 300, |root| {
                let (lo, hi) = curves
                    .iter()
                    .flat_map(|c| c.2.iter().map(|p| p.1))
                    .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), y| {
                        (a.min(y), b.max(y))
                    });
                let (lo, hi) = if lo.is_finite() { (lo, hi) } else { (0.0, 1.0) };
                let pad = ((hi - lo) * 0.08).max(1e-3);
                let mut chart = ChartBuilder::on(&root)
                    .caption(name, ("sans-serif", 18))
                    .margin(10)
                    .x_label_area_size(30)
                    .y_label_area_size(60)
                    .build_cartesian_2d(0.0..t_end, (lo - pad)..(hi + pad))?;
                chart
                    .configure_mesh()
                    .x_desc("t, s")
                    .y_desc(y_desc)
                    .draw()?;
                for (label, colour, points) in curves {
                    chart
                        .draw_series(LineSeries::new(points, colour.stroke_width(2)))?
                        .label(label)
                        .legend(move |(x, y)| {
                            PathElement::new(vec![(x, y), (x + 18, y)], colour.stroke_width(2))
                        });
                }
                chart
                    .configure_series_labels()
                    .background_style(WHITE.mix(0.85))
                    .border_style(BLACK)
                    .position(SeriesLabelPosition::UpperRight)
                    .draw()?;
                Ok(())
            })
        };
        let col = |k: usize| Palette99::pick(k).to_rgba();
        let rgb = |c: RGBAColor| RGBColor(c.0, c.1, c.2);
        let series = |f: &dyn Fn(usize) -> f64| -> Vec<(f64, f64)> {
            (0..s.t.len()).map(|i| (s.t[i], f(i))).collect()
        };
        out.push_str(&lines(
            "velocity: true (heading frame) vs commanded",
            "m/s, rad/s",
            vec![
                ("vx".into(), rgb(col(0)), series(&|i| s.v_true[i][0])),
                ("vx command".into(), BLACK, series(&|i| s.v_cmd[i][0])),
                ("vy".into(), rgb(col(1)), series(&|i| s.v_true[i][1])),
                (
                    "vy command".into(),
                    RGBColor(90, 90, 90),
                    series(&|i| s.v_cmd[i][1]),
                ),
                ("yaw rate".into(), rgb(col(2)), series(&|i| s.v_true[i][2])),
                (
                    "yaw rate command".into(),
                    RGBColor(160, 160, 160),
                    series(&|i| s.v_cmd[i][2]),
                ),
            ],
        )?);
        out.push_str(&lines(
            "base height and tilt",
            "m, rad",
            vec![
                ("height, m".into(), rgb(col(3)), series(&|i| s.height[i])),
                ("tilt, rad".into(), rgb(col(4)), series(&|i| s.tilt[i])),
            ],
        )?);
        let gripper: Vec<Curve> = ["right", "left"]
            .iter()
            .enumerate()
            .filter(|(k, _)| s.gripper_error_mm.iter().any(|e| e[*k].is_some()))
            .map(|(k, side)| {
                (
                    format!("{side} gripper"),
                    rgb(col(5 + k)),
                    (0..s.t.len())
                        .filter_map(|i| s.gripper_error_mm[i][k].map(|e| (s.t[i], e)))
                        .collect(),
                )
            })
            .collect();
        if !gripper.is_empty() {
            out.push_str(&lines(
                "gripper position error |target − actual| while manipulating",
                "mm",
                gripper,
            )?);
        }
        out.push_str(&lines(
            "foot normal forces",
            "N",
            ["FR", "FL", "RR", "RL"]
                .iter()
                .enumerate()
                .map(|(k, leg)| {
                    (
                        leg.to_string(),
                        rgb(col(7 + k)),
                        series(&|i| s.forces[i][k]),
                    )
                })
                .collect(),
        )?);
        Ok(out)
    }
}

type DrawResult = Result<(), Box<dyn std::error::Error>>;

/// A named, coloured curve of `(t, y)` points.
type Curve = (String, RGBColor, Vec<(f64, f64)>);

/// Renders one SVG figure with `draw` into a `<figure>` section.
fn svg(
    name: &'static str,
    width: u32,
    height: u32,
    draw: impl FnOnce(DrawingArea<SVGBackend<'_>, plotters::coord::Shift>) -> DrawResult,
) -> Result<String, ReportError> {
    let mut text = String::new();
    {
        let root = SVGBackend::with_string(&mut text, (width, height)).into_drawing_area();
        let fail = |e: &dyn std::fmt::Display| ReportError::Plot {
            plot: name,
            reason: e.to_string(),
        };
        root.fill(&WHITE).map_err(|e| fail(&e))?;
        draw(root.clone()).map_err(|e| fail(&e))?;
        root.present().map_err(|e| fail(&e))?;
    }
    Ok(format!("<figure>{text}</figure>\n"))
}

fn html_escape(s: &str) -> String {
    s.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
        .replace('"', "&quot;")
}

const PAGE: &str = r##"<!DOCTYPE html>
<html lang="en"><head><meta charset="utf-8">
<title>{{TITLE}}</title>
<style>
body { font-family: sans-serif; margin: 16px; color: #222; background: #fafafa; }
h1 { font-size: 22px; margin: 0 0 8px; }
#viewer { display: flex; gap: 16px; align-items: flex-start; flex-wrap: wrap; }
canvas { background: #fff; border: 1px solid #bbb; cursor: grab; }
#controls { margin: 6px 0; display: flex; gap: 10px; align-items: center; }
#slider { width: 640px; }
table { border-collapse: collapse; font-size: 13px; background: #fff; }
th, td { border: 1px solid #ccc; padding: 3px 8px; text-align: left; }
figure { margin: 10px 0; background: #fff; border: 1px solid #ddd; display: inline-block; }
.legend span { display: inline-block; margin-right: 12px; font-size: 13px; }
</style></head><body>
<h1>{{TITLE}}</h1>
<div id="viewer">
 <div>
  <canvas id="scene" width="900" height="560"></canvas>
  <div id="controls">
   <button id="play">pause</button>
   <input id="slider" type="range" min="0" max="0" value="0">
   <span id="clock"></span>
  </div>
  <div class="legend"><span style="color:#1f4fbf">■ robot (collision shapes)</span><span style="color:#d0202a">↑ foot force (1 mm/N)</span><span style="color:#0a8a2a">● targets</span><span style="color:#8a6a3a">■ scene</span><span>drag: turn · wheel: zoom</span></div>
 </div>
 <div><table>{{SUMMARY}}</table><p>{{LINKS}}</p></div>
</div>
{{PLOTS}}
<script id="data" type="application/json">{{DATA}}</script>
<script>{{SCRIPT}}</script>
</body></html>
"##;

/// The live page's addition: poll the run for new frames (the replay then follows the latest).
const LIVE_SCRIPT: &str = r##"
var LIVE = true;
let nextFrame = 0;
async function pollFrames() {
  try {
    const r = await fetch(`/frames?from=${nextFrame}`);
    const j = await r.json();
    D.modes = j.modes;
    for (const f of j.frames) D.frames.push(f);
    nextFrame = j.next;
    document.getElementById("slider").max = Math.max(0, D.frames.length - 1);
  } catch (e) { /* the run ended or the server is busy: try again */ }
  setTimeout(pollFrames, 150);
}
setTimeout(pollFrames, 0);
"##;

/// The replay viewer (ours): perspective projection onto a 2D canvas.
const SCRIPT: &str = r##"
"use strict";
const D = JSON.parse(document.getElementById("data").textContent);
if (typeof LIVE === "undefined") { var LIVE = false; }
const canvas = document.getElementById("scene"), ctx = canvas.getContext("2d");
const slider = document.getElementById("slider"), clock = document.getElementById("clock");
const playButton = document.getElementById("play");
slider.max = D.frames.length - 1;
let frame = 0, playing = true, azimuth = -0.9, elevation = 0.45, distance = 1.8, last = null;
function quatRotate(q, v) {
  const [x, y, z, w] = q;
  const tx = 2 * (y * v[2] - z * v[1]), ty = 2 * (z * v[0] - x * v[2]), tz = 2 * (x * v[1] - y * v[0]);
  return [v[0] + w * tx + (y * tz - z * ty), v[1] + w * ty + (z * tx - x * tz), v[2] + w * tz + (x * ty - y * tx)];
}
function bodyPose(f, b) { const o = 2 + 7 * b; return [f.slice(o, o + 3), f.slice(o + 3, o + 7)]; }
function toWorld(pose, p) { const r = quatRotate(pose[1], p); return [r[0] + pose[0][0], r[1] + pose[0][1], r[2] + pose[0][2]]; }
function local(shape, p) {
  const t = shape[2], R = shape[3];
  return [t[0] + R[0] * p[0] + R[1] * p[1] + R[2] * p[2], t[1] + R[3] * p[0] + R[4] * p[1] + R[5] * p[2], t[2] + R[6] * p[0] + R[7] * p[1] + R[8] * p[2]];
}
function camera(centre) {
  const ce = Math.cos(elevation), se = Math.sin(elevation), ca = Math.cos(azimuth), sa = Math.sin(azimuth);
  const eye = [centre[0] + distance * ce * ca, centre[1] + distance * ce * sa, centre[2] + distance * se];
  return p => {
    const d = [p[0] - eye[0], p[1] - eye[1], p[2] - eye[2]];
    // Camera axes: forward towards the centre, right, up.
    const fwd = [-ce * ca, -ce * sa, -se], right = [-sa, ca, 0], up = [-se * ca, -se * sa, ce];
    const z = d[0] * fwd[0] + d[1] * fwd[1] + d[2] * fwd[2];
    if (z < 0.05) return null;
    const s = 700 / z;
    return [canvas.width / 2 + s * (d[0] * right[0] + d[1] * right[1]), canvas.height / 2 - s * (d[0] * up[0] + d[1] * up[1] + d[2] * up[2])];
  };
}
function line(project, a, b, colour, width) {
  const p = project(a), q = project(b);
  if (!p || !q) return;
  ctx.strokeStyle = colour; ctx.lineWidth = width;
  ctx.beginPath(); ctx.moveTo(p[0], p[1]); ctx.lineTo(q[0], q[1]); ctx.stroke();
}
const BOX_EDGES = [[0,1],[1,3],[3,2],[2,0],[4,5],[5,7],[7,6],[6,4],[0,4],[1,5],[2,6],[3,7]];
function draw() {
  if (!D.frames.length) { clock.textContent = "waiting for the robot…"; return; }
  const f = D.frames[frame];
  const base = bodyPose(f, 0)[0];
  // Look at the robot's middle: a little above the ground when standing, higher when it sits
  // up with its arms raised.
  let top = 0;
  for (const s of D.shapes) top = Math.max(top, bodyPose(f, s[0])[0][2]);
  const project = camera([base[0], base[1], Math.max(0.2, 0.45 * top)]);
  ctx.clearRect(0, 0, canvas.width, canvas.height);
  // Ground grid, 0.25 m, around the robot.
  const gx = Math.round(base[0] * 4) / 4, gy = Math.round(base[1] * 4) / 4;
  for (let k = -8; k <= 8; k++) {
    line(project, [gx + k / 4, gy - 2, 0], [gx + k / 4, gy + 2, 0], "#e3e3e3", 1);
    line(project, [gx - 2, gy + k / 4, 0], [gx + 2, gy + k / 4, 0], "#e3e3e3", 1);
  }
  for (const s of D.shapes) {
    const pose = bodyPose(f, s[0]);
    if (s[1] === "box") {
      const h = s[4].map(x => x / 2), corners = [];
      for (let i = 0; i < 8; i++) corners.push(toWorld(pose, local(s, [i & 4 ? h[0] : -h[0], i & 2 ? h[1] : -h[1], i & 1 ? h[2] : -h[2]])));
      for (const [a, b] of BOX_EDGES) line(project, corners[a], corners[b], "#1f4fbf", 1.5);
    } else if (s[1] === "cyl") {
      const a = toWorld(pose, local(s, [0, 0, -s[4][1] / 2])), b = toWorld(pose, local(s, [0, 0, s[4][1] / 2]));
      line(project, a, b, "#1f4fbf", Math.max(2, 300 * s[4][0] / distance));
    } else {
      const c = project(toWorld(pose, local(s, [0, 0, 0])));
      if (c) { ctx.fillStyle = "#1f4fbf"; ctx.beginPath(); ctx.arc(c[0], c[1], Math.max(2, 500 * s[4][0] / distance), 0, 7); ctx.fill(); }
    }
  }
  const o = 2 + 7 * D.bodies;
  for (let k = 0; k < 4; k++) {
    const foot = f.slice(o + 3 * k, o + 3 * k + 3), force = f[o + 12 + k];
    if (force > 1) line(project, foot, [foot[0], foot[1], foot[2] + 0.001 * force], "#d0202a", 3);
  }
  const sceneAt = o + 16;
  D.scene.forEach((g, k) => {
    const b = sceneAt + 7 * k, pose = [f.slice(b, b + 3), f.slice(b + 3, b + 7)];
    if (g[0] === "box") {
      const corners = [];
      for (let i = 0; i < 8; i++) corners.push(toWorld(pose, [i & 4 ? g[1] : -g[1], i & 2 ? g[2] : -g[2], i & 1 ? g[3] : -g[3]]));
      for (const [a, c] of BOX_EDGES) line(project, corners[a], corners[c], "#8a6a3a", 1.2);
    } else if (g[0] === "cyl") {
      line(project, toWorld(pose, [0, 0, -g[2]]), toWorld(pose, [0, 0, g[2]]), "#8a6a3a", Math.max(2, 300 * g[1] / distance));
    } else {
      const c = project(pose[0]);
      if (c) { ctx.fillStyle = "#8a6a3a"; ctx.beginPath(); ctx.arc(c[0], c[1], Math.max(2, 500 * g[1] / distance), 0, 7); ctx.fill(); }
    }
  });
  ctx.fillStyle = "#0a8a2a";
  for (let i = sceneAt + 7 * D.scene.length; i + 2 < f.length; i += 3) {
    const c = project(f.slice(i, i + 3));
    if (c) { ctx.beginPath(); ctx.arc(c[0], c[1], 4, 0, 7); ctx.fill(); }
  }
  clock.textContent = `t = ${f[0].toFixed(2)} s · ${D.modes[f[1]]}`;
  slider.value = frame;
}
function tick(now) {
  if (LIVE) {
    if (playing && D.frames.length) { frame = D.frames.length - 1; draw(); }
  } else if (playing && last !== null && now - last >= 1000 / 30 && D.frames.length) {
    frame = (frame + 1) % D.frames.length; last = now; draw();
  } else if (last === null) { last = now; }
  requestAnimationFrame(tick);
}
slider.addEventListener("input", () => { frame = +slider.value; draw(); });
playButton.addEventListener("click", () => { playing = !playing; playButton.textContent = playing ? "pause" : "play"; });
let drag = null;
canvas.addEventListener("mousedown", e => { drag = [e.clientX, e.clientY]; });
window.addEventListener("mouseup", () => { drag = null; });
window.addEventListener("mousemove", e => {
  if (!drag) return;
  azimuth -= (e.clientX - drag[0]) * 0.01;
  elevation = Math.min(1.5, Math.max(-0.2, elevation + (e.clientY - drag[1]) * 0.01));
  drag = [e.clientX, e.clientY]; draw();
});
canvas.addEventListener("wheel", e => { e.preventDefault(); distance = Math.min(8, Math.max(0.4, distance * (e.deltaY > 0 ? 1.1 : 0.9))); draw(); }, { passive: false });
const start = new URLSearchParams(location.search).get("frame");
if (start !== null) { frame = Math.min(D.frames.length - 1, Math.max(0, +start)); playing = false; playButton.textContent = "play"; }
draw();
requestAnimationFrame(tick);
"##;
