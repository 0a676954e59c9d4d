//! Synthetic teleoperation runs: an operator's motion, rendered by the synthetic rig into a
//! replay folder ([`crate::replay`]) with the true poses beside the images.

use crate::render::{render, Occluder, Patterns, RenderSettings};
use crate::replay::{image_path, FrameInfo};
use crate::rig::Rig;
use crate::shell::{BodyPart, ShellSet};
use crate::VisionError;
use locoman_model::spatial::{matrix_to_quat_xyzw, rpy_to_matrix, Mat3, Se3, Vec3};
use locoman_teleop::human::TrackedPose;
use std::collections::BTreeMap;
use std::f64::consts::TAU;
use std::path::Path;

/// The operator's motion: standing at the origin facing +x, the left hand still, the right
/// palm moving in 6D from its start over `period_s` (forwards and back along x, out to the left
/// and back along y, up and down along z twice, never below its start; turning about all three
/// axes) and the right thumb opening and closing; the clutch held from `clutch_from_s`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct OperatorMotion {
    /// One loop of the palm's path, s.
    pub period_s: f64,
    /// The palm's position amplitudes along x, y, z, m.
    pub reach_m: [f64; 3],
    /// Its turn amplitudes about x, y, z, rad.
    pub turn_rad: [f64; 3],
    /// The right thumb's angle to the palm swings between these, rad.
    pub thumb_rad: (f64, f64),
    /// The clutch is engaged from this time on, s (the palm starts moving then).
    pub clutch_from_s: f64,
    /// A mode the operator asks for at the first frame.
    pub request: Option<locoman_commander::Mode>,
}

impl Default for OperatorMotion {
    fn default() -> Self {
        Self {
            period_s: 8.0,
            reach_m: [0.05, 0.04, 0.04],
            turn_rad: [0.2, 0.15, 0.25],
            thumb_rad: (0.3, 0.9),
            clutch_from_s: 0.5,
            request: None,
        }
    }
}

/// A thumb's shell relative to its palm's at palm–thumb angle `angle`: beside the palm, turned
/// about the palm's z (`side` +1 right hand, −1 left).
fn thumb_on(palm: &Se3, angle: f64, side: f64) -> Se3 {
    *palm
        * Se3::new(
            rpy_to_matrix(0.0, 0.0, side * angle),
            Vec3::new(0.02, side * 0.085, -0.01),
        )
}

impl OperatorMotion {
    /// The world pose of the shell on `part` at time `t`, s.
    pub fn pose(&self, part: BodyPart, t: f64) -> Se3 {
        let right_palm0 = Se3::new(rpy_to_matrix(0.0, -0.5, 0.0), Vec3::new(0.35, -0.2, 1.05));
        let left_palm = Se3::new(rpy_to_matrix(0.0, -0.5, 0.0), Vec3::new(0.35, 0.2, 1.05));
        let moving = (t - self.clutch_from_s).max(0.0);
        let phase = TAU * moving / self.period_s;
        let s = phase.sin();
        let offset = Vec3::new(
            self.reach_m[0] * s,
            self.reach_m[1] * (1.0 - phase.cos()),
            // Up only: the gripper's home on the robot is near the floor.
            self.reach_m[2] * (1.0 - (2.0 * phase).cos()) / 2.0,
        );
        let turn = rpy_to_matrix(
            self.turn_rad[0] * s,
            self.turn_rad[1] * s,
            self.turn_rad[2] * (1.0 - phase.cos()) / 2.0,
        );
        let right_palm = Se3::new(
            turn * right_palm0.rotation,
            right_palm0.translation + offset,
        );
        let (lo, hi) = self.thumb_rad;
        let thumb = lo + (hi - lo) * 0.5 * (1.0 - (2.0 * phase).cos());
        match part {
            BodyPart::Torso => Se3::new(rpy_to_matrix(0.0, 0.0, 0.0), Vec3::new(0.0, 0.0, 1.25)),
            BodyPart::RightPalm => right_palm,
            BodyPart::RightThumb => thumb_on(&right_palm, thumb, 1.0),
            BodyPart::LeftPalm => left_palm,
            BodyPart::LeftThumb => thumb_on(&left_palm, lo, -1.0),
        }
    }
}

/// The body part's name in the replay's `truth` and the JSON outputs.
pub fn part_name(part: BodyPart) -> &'static str {
    match part {
        BodyPart::Torso => "torso",
        BodyPart::RightPalm => "right_palm",
        BodyPart::RightThumb => "right_thumb",
        BodyPart::LeftPalm => "left_palm",
        BodyPart::LeftThumb => "left_thumb",
    }
}

/// A pose in the human-motion stream's format.
pub fn tracked(p: &Se3) -> TrackedPose {
    TrackedPose {
        p: p.translation.into(),
        q: matrix_to_quat_xyzw(&p.rotation),
    }
}

/// Renders `frames` frames at `fps` of `motion` into the replay folder `dir` (created), every
/// camera of `rig`, `occluders[k]` in front of camera `k`; `progress` hears each frame done.
#[allow(clippy::too_many_arguments)]
pub fn write_replay(
    dir: &Path,
    rig: &Rig,
    shells: &ShellSet,
    motion: &OperatorMotion,
    frames: usize,
    fps: f64,
    settings: &RenderSettings,
    occluders: &[Vec<Occluder>],
    progress: &mut dyn FnMut(usize),
) -> Result<(), VisionError> {
    let io = |path: &Path, e: std::io::Error| VisionError::Io {
        path: path.into(),
        reason: e.to_string(),
    };
    for c in &rig.cameras {
        let folder = dir.join(&c.name);
        std::fs::create_dir_all(&folder).map_err(|e| io(&folder, e))?;
    }
    let patterns = Patterns::of(shells)?;
    let mut index = String::new();
    for k in 0..frames {
        let t = k as f64 / fps;
        let poses: Vec<Option<Se3>> = shells
            .shells
            .iter()
            .map(|s| Some(motion.pose(s.part, t)))
            .collect();
        for (c, cam) in rig.cameras.iter().enumerate() {
            let blocked = occluders.get(c).map_or(&[][..], |o| o.as_slice());
            let image = render(cam, shells, &poses, &patterns, settings, blocked, k as u64);
            image.write(&image_path(dir, &cam.name, k))?;
        }
        let truth: BTreeMap<String, TrackedPose> = shells
            .shells
            .iter()
            .zip(&poses)
            .filter_map(|(s, p)| p.map(|p| (part_name(s.part).to_string(), tracked(&p))))
            .collect();
        let line = FrameInfo {
            t,
            clutch: t >= motion.clutch_from_s,
            request: if k == 0 { motion.request } else { None },
            truth,
        };
        index.push_str(&serde_json::to_string(&line).expect("plain data"));
        index.push('\n');
        progress(k);
    }
    let path = dir.join("frames.jsonl");
    std::fs::write(&path, index).map_err(|e| io(&path, e))
}

/// The board poses of a synthetic calibration session: frame 0 the board flat, face up, on a
/// table `table_m` up at (0.3, 0, table) (the world frame's), then `held` frames of it held up
/// facing the cameras (+x), moved over ±0.2 / ±0.45 / ±0.3 m and turned by up to 0.4 / 0.35 /
/// 0.6 rad.
pub fn board_session(table_m: f64, held: usize) -> Vec<Se3> {
    let mut poses = vec![Se3::new(Mat3::identity(), Vec3::new(0.3, 0.0, table_m))];
    // Facing +x: the board's z along world x, its y up.
    let facing = rpy_to_matrix(0.0, std::f64::consts::FRAC_PI_2, 0.0)
        * rpy_to_matrix(0.0, 0.0, std::f64::consts::FRAC_PI_2);
    for k in 0..held {
        let a = k as f64;
        let turn = rpy_to_matrix(
            0.4 * (1.3 * a).sin(),
            0.35 * (0.9 * a).cos(),
            0.6 * (0.7 * a).sin(),
        );
        let at = Vec3::new(
            0.3 + 0.2 * (0.5 * a).sin(),
            0.45 * (1.1 * a).sin(),
            1.0 + 0.3 * (0.8 * a).cos(),
        );
        poses.push(Se3::new(turn * facing, at));
    }
    poses
}

/// Renders `board` at `poses` into every camera of `rig` as `dir/<camera>/<frame>.pgm` (the
/// input of `locoman calibrate`).
pub fn write_board_images(
    dir: &Path,
    rig: &Rig,
    board: &crate::calibrate::Board,
    poses: &[Se3],
    settings: &RenderSettings,
) -> Result<(), VisionError> {
    let shells = ShellSet::new(vec![board.shell()?])?;
    let patterns = Patterns::of(&shells)?;
    for cam in &rig.cameras {
        let folder = dir.join(&cam.name);
        std::fs::create_dir_all(&folder).map_err(|e| VisionError::Io {
            path: folder.clone(),
            reason: e.to_string(),
        })?;
        for (k, p) in poses.iter().enumerate() {
            render(
                cam,
                &shells,
                &[Some(*p)],
                &patterns,
                settings,
                &[],
                k as u64,
            )
            .write(&image_path(dir, &cam.name, k))?;
        }
    }
    Ok(())
}
