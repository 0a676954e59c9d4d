//! Human-motion teleoperation (paper §V-D): the 6D poses of the operator's torso, palms and
//! thumbs, as a tracker (AprilTag shells, motion capture) streams them, mapped to the robot's
//! torso offset, gripper offsets and jaw openings.
//!
//! * **Clutch.** Nothing moves until the frame's `clutch` is set. On engaging, the operator's
//!   poses and the robot's current targets are latched; while engaged, the robot's targets are
//!   the latched targets plus the operator's motion since then, scaled. Releasing freezes the
//!   targets where they are, so the operator can re-centre and engage again (like lifting a
//!   mouse).
//! * **Torso** → torso offset (stance and single-arm modes): `Δp · torso_scale` and the rpy of
//!   `R R₀ᵀ · torso_rotation_scale`.
//! * **Palm** (right palm → right gripper, left palm → left) → gripper offset in the single-gripper
//!   mode of that side: `Δp · hand_scale`, rpy of `R R₀ᵀ`; in loco-manipulation only the right
//!   palm's turn is used (the carried gripper's orientation); in bimanual mode each palm moves
//!   its own gripper in 6D (`Δp · hand_scale`, rpy of `R R₀ᵀ`), sent as one `bimanual` command.
//! * **Palm–thumb angle** → jaw: the angle of `R_palmᵀ R_thumb`, mapped linearly from
//!   [`HumanMapping::jaw_angles`] (closed, open) to the jaw range, whenever the clutch is engaged.
//!
//! Offsets are clamped to the commander's limits, so a long reach saturates instead of being
//! refused. All poses are in the tracker's frame, z up, metres; quaternions `x y z w`.

use crate::command::OperatorCommand;
use locoman_commander::commander::{MAX_BIMANUAL_OFFSET, MAX_MANIPULATION_OFFSET};
use locoman_commander::mission::{JAW_RANGE, MAX_TORSO_OFFSET};
use locoman_commander::{FsmState, Mode, Side, TorsoOffset};
use locoman_model::spatial::{log_so3, matrix_to_rpy, quat_xyzw_to_matrix, Mat3, Vec3};
use serde::{Deserialize, Serialize};

/// A tracked pose: position (m) and unit quaternion `x y z w`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TrackedPose {
    /// Position, m.
    pub p: [f64; 3],
    /// Orientation quaternion `x y z w`.
    pub q: [f64; 4],
}

impl TrackedPose {
    fn split(&self) -> Result<(Vec3, Mat3), String> {
        if self.p.iter().chain(&self.q).any(|x| !x.is_finite()) {
            return Err("a tracked pose holds a non-finite number".into());
        }
        let n = self.q.iter().map(|x| x * x).sum::<f64>().sqrt();
        if (n - 1.0).abs() > 1e-3 {
            return Err(format!("a tracked quaternion has norm {n:.4}, not 1"));
        }
        let [x, y, z, w] = self.q.map(|c| c / n);
        Ok((Vec3::from(self.p), quat_xyzw_to_matrix(x, y, z, w)))
    }
}

/// One frame of the operator's tracked body (any part may be missing).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, Default)]
#[serde(deny_unknown_fields)]
pub struct HumanFrame {
    /// The clutch: targets follow the operator only while it is set.
    #[serde(default)]
    pub clutch: bool,
    /// Torso.
    #[serde(default)]
    pub torso: Option<TrackedPose>,
    /// Right palm.
    #[serde(default)]
    pub right_palm: Option<TrackedPose>,
    /// Right thumb.
    #[serde(default)]
    pub right_thumb: Option<TrackedPose>,
    /// Left palm.
    #[serde(default)]
    pub left_palm: Option<TrackedPose>,
    /// Left thumb.
    #[serde(default)]
    pub left_thumb: Option<TrackedPose>,
}

/// Scales and jaw angles of the mapping.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct HumanMapping {
    /// Robot torso metres per operator torso metre.
    pub torso_scale: f64,
    /// Robot torso radians per operator torso radian.
    pub torso_rotation_scale: f64,
    /// Gripper metres per palm metre.
    pub hand_scale: f64,
    /// Palm–thumb angles (rad) read as a closed and a fully open jaw.
    pub jaw_angles: (f64, f64),
}

impl Default for HumanMapping {
    fn default() -> Self {
        Self {
            torso_scale: 0.5,
            torso_rotation_scale: 1.0,
            hand_scale: 1.0,
            jaw_angles: (0.2, 1.0),
        }
    }
}

/// The commander's targets the mapping starts from.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct CurrentTargets {
    /// Torso offset target.
    pub torso: TorsoOffset,
    /// Manipulation offset target.
    pub manipulation: TorsoOffset,
    /// Bimanual offset targets (right, left).
    pub bimanual: [TorsoOffset; 2],
    /// Jaw targets `[right, left]`, rad.
    pub jaws: [f64; 2],
}

impl CurrentTargets {
    /// The targets of `commander` now.
    pub fn of(commander: &locoman_commander::Commander) -> Self {
        Self {
            torso: commander.torso_offset(),
            manipulation: commander.manipulation_offset(),
            bimanual: commander.bimanual_offsets(),
            jaws: commander.jaws(),
        }
    }
}

/// What was latched when the clutch engaged.
#[derive(Debug, Clone, Copy)]
struct Latch {
    torso: Option<(Vec3, Mat3)>,
    palms: [Option<(Vec3, Mat3)>; 2],
    torso_target: TorsoOffset,
    manipulation_target: TorsoOffset,
    bimanual_targets: [TorsoOffset; 2],
}

/// Maps [`HumanFrame`]s to operator commands (see the module docs).
#[derive(Debug, Clone, Default)]
pub struct HumanMapper {
    /// The scales.
    pub mapping: HumanMapping,
    latch: Option<Latch>,
}

/// `base` moved by `dp` (m) and turned by `rpy` (rad), field by field.
fn add(base: TorsoOffset, dp: Vec3, rpy: Vec3) -> TorsoOffset {
    base + TorsoOffset::new(dp.into(), rpy.into())
}

/// The angle of `R_aᵀ R_b`, rad.
fn relative_angle(a: &Mat3, b: &Mat3) -> f64 {
    log_so3(&(a.transpose() * b)).norm()
}

impl HumanMapper {
    /// A mapper with `mapping`.
    pub fn new(mapping: HumanMapping) -> Self {
        Self {
            mapping,
            latch: None,
        }
    }

    /// True while the clutch is engaged (and latched).
    pub fn engaged(&self) -> bool {
        self.latch.is_some()
    }

    /// The commands for `frame` with the commander in `state` and its `current` targets; a
    /// malformed pose is an error and nothing is sent.
    pub fn commands(
        &mut self,
        frame: &HumanFrame,
        state: FsmState,
        current: &CurrentTargets,
    ) -> Result<Vec<OperatorCommand>, String> {
        let (torso_target, manipulation_target) = (current.torso, current.manipulation);
        let torso = frame.torso.map(|p| p.split()).transpose()?;
        let palms = [
            frame.right_palm.map(|p| p.split()).transpose()?,
            frame.left_palm.map(|p| p.split()).transpose()?,
        ];
        let thumbs = [
            frame.right_thumb.map(|p| p.split()).transpose()?,
            frame.left_thumb.map(|p| p.split()).transpose()?,
        ];
        if !frame.clutch {
            self.latch = None;
            return Ok(Vec::new());
        }
        let latch = *self.latch.get_or_insert(Latch {
            torso,
            palms,
            torso_target,
            manipulation_target,
            bimanual_targets: current.bimanual,
        });
        let m = &self.mapping;
        let mode = state.settled();
        let mut out = Vec::new();
        let delta = |now: Option<(Vec3, Mat3)>, then: Option<(Vec3, Mat3)>| {
            now.zip(then)
                .map(|((p, r), (p0, r0))| (p - p0, matrix_to_rpy(&(r * r0.transpose()))))
        };
        if matches!(
            mode,
            Some(Mode::Stance | Mode::SingleFoot(_) | Mode::SingleGripper(_))
        ) {
            if let Some((dp, rpy)) = delta(torso, latch.torso) {
                let o = add(
                    latch.torso_target,
                    dp * m.torso_scale,
                    rpy * m.torso_rotation_scale,
                );
                out.push(OperatorCommand::Torso {
                    offset: o.clamped(MAX_TORSO_OFFSET),
                });
            }
        }
        let hand = match mode {
            Some(Mode::SingleGripper(Side::Right)) | Some(Mode::LocoManipulation) => Some(0),
            Some(Mode::SingleGripper(Side::Left)) => Some(1),
            _ => None,
        };
        if let Some(k) = hand {
            if let Some((dp, rpy)) = delta(palms[k], latch.palms[k]) {
                let dp = if mode == Some(Mode::LocoManipulation) {
                    Vec3::zeros()
                } else {
                    dp * m.hand_scale
                };
                out.push(OperatorCommand::Manipulation {
                    offset: add(latch.manipulation_target, dp, rpy)
                        .clamped(MAX_MANIPULATION_OFFSET),
                });
            }
        }
        if mode == Some(Mode::Bimanual) {
            let moved = [0, 1].map(|k| {
                delta(palms[k], latch.palms[k]).map(|(dp, rpy)| {
                    add(latch.bimanual_targets[k], dp * m.hand_scale, rpy)
                        .clamped(MAX_BIMANUAL_OFFSET)
                })
            });
            if moved.iter().any(Option::is_some) {
                out.push(OperatorCommand::Bimanual {
                    right: moved[0].unwrap_or(current.bimanual[0]),
                    left: moved[1].unwrap_or(current.bimanual[1]),
                });
            }
        }
        let mut jaws = [None, None];
        for k in 0..2 {
            if let (Some((_, rp)), Some((_, rt))) = (palms[k], thumbs[k]) {
                let (closed, open) = m.jaw_angles;
                let f = ((relative_angle(&rp, &rt) - closed) / (open - closed)).clamp(0.0, 1.0);
                jaws[k] = Some(JAW_RANGE.0 + f * (JAW_RANGE.1 - JAW_RANGE.0));
            }
        }
        if jaws.iter().any(Option::is_some) {
            out.push(OperatorCommand::Jaws {
                jaws: [
                    jaws[0].unwrap_or(current.jaws[0]),
                    jaws[1].unwrap_or(current.jaws[1]),
                ],
            });
        }
        Ok(out)
    }
}
