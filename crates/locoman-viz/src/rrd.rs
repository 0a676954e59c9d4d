//! A Rerun recording (`.rrd`) of a run, beside the HTML report: the robot's collision shapes
//! moving with its links, the scene's geoms, foot forces as arrows, the controller's targets as
//! points, and time series of the base height, tilt and foot forces, with the mode changes as a
//! text log. Open it with the Rerun viewer (`rerun run.rrd`).
//!
//! Only with the `rerun` feature: the crate takes about nine minutes to build here, so the
//! default build leaves it out. The recorder is fed by [`crate::report::ReportRecorder`] at
//! the replay's frame rate, so both views show the same instants.

use locoman_model::multibody::Shape;
use locoman_model::spatial::{matrix_to_quat_xyzw, Mat3, Se3, Vec3};
use locoman_model::Model;
use locoman_sim::SceneShape;
use rerun::{
    Arrows3D, Boxes3D, Color, LineStrips3D, Points3D, Quaternion, RecordingStream,
    RecordingStreamBuilder, Scalars, TextLog, Transform3D,
};

/// Why the recording could not be written.
#[derive(Debug, thiserror::Error)]
pub enum RrdError {
    /// Rerun refused to create or write the recording.
    #[error("rerun recording: {0}")]
    Rerun(String),
}

fn err(e: impl std::fmt::Display) -> RrdError {
    RrdError::Rerun(e.to_string())
}

/// The robot's colour, as in the HTML replay.
fn robot_colour() -> Color {
    Color::from_rgb(31, 79, 191)
}

/// The scene's colour, as in the HTML replay.
fn scene_colour() -> Color {
    Color::from_rgb(138, 106, 58)
}

fn f3(v: &Vec3) -> [f32; 3] {
    [v.x as f32, v.y as f32, v.z as f32]
}

fn quat(r: &Mat3) -> Quaternion {
    let [x, y, z, w] = matrix_to_quat_xyzw(r);
    Quaternion::from_xyzw([x as f32, y as f32, z as f32, w as f32])
}

/// Logs one shape at `path`, placed by `at` in its entity's frame (static).
fn log_shape(
    rec: &RecordingStream,
    path: &str,
    at: &Se3,
    shape: Shape,
    colour: Color,
) -> Result<(), RrdError> {
    let c = f3(&at.translation);
    let axis = |half: f64| {
        let d = at.rotation * Vec3::new(0.0, 0.0, half);
        [f3(&(at.translation - d)), f3(&(at.translation + d))]
    };
    match shape {
        Shape::Box { size } => rec.log_static(
            path,
            &Boxes3D::from_centers_and_half_sizes(
                [c],
                [[
                    (size[0] / 2.0) as f32,
                    (size[1] / 2.0) as f32,
                    (size[2] / 2.0) as f32,
                ]],
            )
            .with_quaternions([quat(&at.rotation)])
            .with_colors([colour]),
        ),
        Shape::Sphere { radius } => rec.log_static(
            path,
            &Points3D::new([c])
                .with_radii([radius as f32])
                .with_colors([colour]),
        ),
        Shape::Cylinder { radius, length } | Shape::Capsule { radius, length } => rec.log_static(
            path,
            &LineStrips3D::new([axis(length / 2.0)])
                .with_radii([radius as f32])
                .with_colors([colour]),
        ),
        Shape::Mesh { .. } => Ok(()),
    }
    .map_err(err)
}

/// One recorded instant (see [`RrdRecorder::frame`]).
pub struct RrdFrame<'a> {
    /// Simulated time, s.
    pub time: f64,
    /// The commander's state label.
    pub mode: &'a str,
    /// World pose of every joint body, in joint order from 1.
    pub bodies: &'a [(Vec3, Mat3)],
    /// Foot positions (world, m) and normal forces (N), FR, FL, RR, RL.
    pub feet: [(Vec3, f64); 4],
    /// Controller targets in the true world, m.
    pub targets: &'a [Vec3],
    /// Scene geom poses, in [`RrdRecorder::set_scene`] order.
    pub scene_poses: &'a [(Vec3, Mat3)],
    /// Base height, m, and tilt, rad.
    pub height_tilt: (f64, f64),
}

/// A recording being written (see the module docs).
pub struct RrdRecorder {
    rec: RecordingStream,
    joint_names: Vec<String>,
    scene_len: usize,
    last_mode: String,
}

impl RrdRecorder {
    /// Starts `path` (an `.rrd` file) for runs of `model`, with its collision shapes logged once.
    pub fn create(model: &Model, path: &std::path::Path) -> Result<Self, RrdError> {
        let rec = RecordingStreamBuilder::new("locoman")
            .save(path)
            .map_err(err)?;
        let joint_names: Vec<String> = model.joints.iter().map(|j| j.name.clone()).collect();
        for (k, c) in model.collisions.iter().enumerate() {
            let Some(name) = c
                .parent_joint
                .checked_sub(1)
                .and_then(|i| joint_names.get(i))
            else {
                continue;
            };
            log_shape(
                &rec,
                &format!("world/robot/{name}/shape{k}"),
                &c.placement,
                c.shape.clone(),
                robot_colour(),
            )?;
        }
        Ok(Self {
            rec,
            joint_names,
            scene_len: 0,
            last_mode: String::new(),
        })
    }

    /// The scene's geoms (half sizes, as the simulator gives them), logged once.
    pub fn set_scene(&mut self, shapes: &[SceneShape]) -> Result<(), RrdError> {
        self.scene_len = shapes.len();
        for (k, s) in shapes.iter().enumerate() {
            let shape = match *s {
                SceneShape::Box(h) => Shape::Box {
                    size: [2.0 * h[0], 2.0 * h[1], 2.0 * h[2]],
                },
                SceneShape::Sphere(radius) => Shape::Sphere { radius },
                SceneShape::Cylinder(radius, half) => Shape::Cylinder {
                    radius,
                    length: 2.0 * half,
                },
            };
            log_shape(
                &self.rec,
                &format!("world/scene/geom{k}/shape"),
                &Se3::identity(),
                shape,
                scene_colour(),
            )?;
        }
        Ok(())
    }

    /// Logs one instant.
    pub fn frame(&mut self, f: &RrdFrame<'_>) -> Result<(), RrdError> {
        let rec = &self.rec;
        rec.set_duration_secs("time", f.time);
        for (name, (p, r)) in self.joint_names.iter().zip(f.bodies) {
            rec.log(
                format!("world/robot/{name}"),
                &Transform3D::from_translation_rotation(f3(p), quat(r)),
            )
            .map_err(err)?;
        }
        for (k, (p, r)) in f.scene_poses.iter().take(self.scene_len).enumerate() {
            rec.log(
                format!("world/scene/geom{k}"),
                &Transform3D::from_translation_rotation(f3(p), quat(r)),
            )
            .map_err(err)?;
        }
        // Foot forces at 1 mm/N, as in the HTML replay.
        rec.log(
            "world/foot_forces",
            &Arrows3D::from_vectors(f.feet.map(|(_, n)| [0.0, 0.0, (n * 1e-3) as f32]))
                .with_origins(f.feet.map(|(p, _)| f3(&p)))
                .with_colors([Color::from_rgb(220, 30, 30)]),
        )
        .map_err(err)?;
        rec.log(
            "world/targets",
            &Points3D::new(f.targets.iter().map(f3))
                .with_radii([0.008])
                .with_colors([Color::from_rgb(20, 150, 60)]),
        )
        .map_err(err)?;
        rec.log("plots/base_height_m", &Scalars::single(f.height_tilt.0))
            .map_err(err)?;
        rec.log("plots/tilt_rad", &Scalars::single(f.height_tilt.1))
            .map_err(err)?;
        for (name, (_, n)) in ["FR", "FL", "RR", "RL"].iter().zip(f.feet) {
            rec.log(format!("plots/foot_force_n/{name}"), &Scalars::single(n))
                .map_err(err)?;
        }
        if f.mode != self.last_mode {
            rec.log("mode", &TextLog::new(f.mode.to_string()))
                .map_err(err)?;
            self.last_mode = f.mode.to_string();
        }
        Ok(())
    }

    /// Flushes the recording to disk.
    pub fn finish(&self) -> Result<(), RrdError> {
        self.rec.flush_blocking().map_err(err)
    }
}
