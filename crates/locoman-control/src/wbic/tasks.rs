//! Stage 3 of the tick: the task stack in priority order (paper Table III). Every task's rows
//! hold its LOCAL_WORLD_ALIGNED Jacobian, position error, desired velocity, desired
//! acceleration (PD with the damping sign of Eq. 2, `+Kd (ẋ_des − ẋ)`; orientation errors by
//! the SO(3) log map) and drift `J̇ q̇`. The joint-limit task's rows, filled later by
//! `joint_limits.rs`, sit after the regular tasks' at [`LIMIT_ROW`].

use locoman_dynamics::algorithm::frames;
use locoman_dynamics::{Data, ReferenceFrame};
use locoman_model::layout::Leg;
use locoman_model::spatial::{log_so3, Mat3, Motion, Vec3};
use locoman_model::{FrameIndex, Model};
use nalgebra::{DMatrix, DVector};

use super::{Gains, OrientationTarget, PointTarget, WbcCommand, WbcError};

/// Most rows the regular tasks can have: torso 3 + 3, four swing feet or grippers 12, two
/// gripper orientations 3 + 3.
pub(super) const MAX_TASK_ROWS: usize = 24;
/// Most tasks: torso position, torso orientation, stacked points, two gripper orientations.
pub(super) const MAX_TASKS: usize = 5;
/// First row of the joint-limit task in the task stack (after the regular tasks' rows).
pub(super) const LIMIT_ROW: usize = MAX_TASK_ROWS;

/// Which half of a frame's 6D Jacobian a task uses.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(super) enum FramePart {
    /// Rows 0..3: linear velocity.
    Linear,
    /// Rows 3..6: angular velocity.
    Angular,
}

impl FramePart {
    /// The first of the part's three rows in a 6D Jacobian.
    fn first_row(self) -> usize {
        match self {
            FramePart::Linear => 0,
            FramePart::Angular => 3,
        }
    }

    /// The part of a 6D motion.
    fn of(self, m: &Motion) -> Vec3 {
        match self {
            FramePart::Linear => m.linear,
            FramePart::Angular => m.angular,
        }
    }
}

/// A frame's terms in LOCAL_WORLD_ALIGNED, for one [`FramePart`].
#[derive(Debug, Clone, Copy)]
pub(super) struct FrameTerms {
    /// Drift `J̇ q̇` (m/s² or rad/s²).
    pub drift: Vec3,
    /// Velocity (m/s or rad/s).
    pub velocity: Vec3,
}

impl FrameTerms {
    fn part(part: FramePart, drift: &Motion, velocity: &Motion) -> Self {
        Self {
            drift: part.of(drift),
            velocity: part.of(velocity),
        }
    }
}

/// The DoFs where a frame's Jacobian may be nonzero, bit `d` for DoF `d`: its parent joint's
/// and every ancestor's (the base's included). Every bit where the model has more than 64
/// DoFs.
pub(super) fn frame_dofs(model: &Model, frame: FrameIndex) -> u64 {
    if model.nv > 64 {
        return u64::MAX;
    }
    let joint = model.joint(model.frames[frame].parent_joint);
    match joint.kind.nv() {
        0 => 0,
        nv => {
            let last = joint.idx_v + nv - 1;
            model.dof_ancestors[last]
                .iter()
                .fold(1u64 << last, |mask, &d| mask | 1 << d)
        }
    }
}

/// The frame's full 6 × nv LWA Jacobian into `jac`, and its 6D drift and velocity. The
/// kinematics in `data` are those of `rigid_body.rs`.
fn frame_motion(
    model: &Model,
    data: &Data,
    frame: FrameIndex,
    jac: &mut DMatrix<f64>,
) -> Result<(Motion, Motion), WbcError> {
    let lwa = ReferenceFrame::LocalWorldAligned;
    frames::frame_jacobian(model, data, frame, lwa, jac)?;
    let drift = frames::frame_classical_acceleration(model, data, frame, lwa)?;
    let velocity = frames::frame_velocity(model, data, frame, lwa)?;
    Ok((drift, velocity))
}

/// [`frame_motion`], with the drift and velocity of the part asked for.
pub(super) fn frame_terms(
    model: &Model,
    data: &Data,
    frame: FrameIndex,
    part: FramePart,
    jac: &mut DMatrix<f64>,
) -> Result<FrameTerms, WbcError> {
    let (drift, velocity) = frame_motion(model, data, frame, jac)?;
    Ok(FrameTerms::part(part, &drift, &velocity))
}

/// World position and rotation of a frame.
pub(super) fn frame_pose(model: &Model, data: &Data, frame: FrameIndex) -> (Vec3, Mat3) {
    let f = &model.frames[frame];
    let m = data.o_m_i[f.parent_joint] * f.placement;
    (m.translation, m.rotation)
}

/// The frames the tasks act on.
#[derive(Debug, Clone, Copy)]
pub(super) struct TaskFrames {
    /// The torso (the free flyer's frame).
    pub torso: FrameIndex,
    /// The feet, FR, FL, RR, RL.
    pub feet: [FrameIndex; 4],
    /// The grippers, right and left (none on a Go1 without arms).
    pub grippers: Option<[FrameIndex; 2]>,
}

/// The rows of every task of one tick, and the row range of each task.
#[derive(Debug, Clone)]
pub(super) struct TaskStack {
    /// Jacobians, one row per task row ([`LIMIT_ROW`] + nv rows).
    pub j: DMatrix<f64>,
    /// Position errors (m, rad; the joint-limit task's `q_limit − q`).
    pub err: DVector<f64>,
    /// Desired velocities.
    pub vel: DVector<f64>,
    /// Desired accelerations (PD included).
    pub acc: DVector<f64>,
    /// Drifts `J̇ q̇`.
    pub drift: DVector<f64>,
    /// Per row, the DoFs where its Jacobian row may be nonzero ([`frame_dofs`]).
    pub dofs: Vec<u64>,
    /// `(first row, rows)` of each regular task, in priority order.
    pub rows: [(usize, usize); MAX_TASKS],
    /// How many regular tasks `rows` holds.
    pub count: usize,
    /// This tick's frame terms, each frame's computed once (the torso serves two tasks, a
    /// manipulated gripper two): `cached` of them.
    frames: Vec<CachedFrame>,
    cached: usize,
}

/// Most distinct frames one stack reads: the torso, four feet and two grippers.
const MAX_FRAMES: usize = 7;

/// One frame's terms this tick: its 6 × nv LOCAL_WORLD_ALIGNED Jacobian, drift `J̇ q̇` and
/// velocity.
#[derive(Debug, Clone)]
struct CachedFrame {
    frame: FrameIndex,
    dofs: u64,
    jac: DMatrix<f64>,
    drift: Motion,
    velocity: Motion,
}

impl TaskStack {
    /// Buffers for a model with `nv` velocity DoFs.
    pub fn new(nv: usize) -> Self {
        Self {
            j: DMatrix::zeros(LIMIT_ROW + nv, nv),
            err: DVector::zeros(LIMIT_ROW + nv),
            vel: DVector::zeros(LIMIT_ROW + nv),
            acc: DVector::zeros(LIMIT_ROW + nv),
            drift: DVector::zeros(LIMIT_ROW + nv),
            dofs: vec![0; LIMIT_ROW + nv],
            rows: [(0, 0); MAX_TASKS],
            count: 0,
            frames: (0..MAX_FRAMES)
                .map(|_| CachedFrame {
                    frame: 0,
                    dofs: 0,
                    jac: DMatrix::zeros(6, nv),
                    drift: Motion::default(),
                    velocity: Motion::default(),
                })
                .collect(),
            cached: 0,
        }
    }

    fn frame_rows(
        &mut self,
        model: &Model,
        data: &Data,
        frame: FrameIndex,
        part: FramePart,
        row: usize,
    ) -> Result<FrameTerms, WbcError> {
        let index = match self.frames[..self.cached]
            .iter()
            .position(|f| f.frame == frame)
        {
            Some(i) => i,
            None => {
                let slot = self
                    .frames
                    .get_mut(self.cached)
                    .ok_or_else(|| WbcError::BadInput {
                        reason: format!("a task stack reads at most {MAX_FRAMES} frames"),
                    })?;
                (slot.drift, slot.velocity) = frame_motion(model, data, frame, &mut slot.jac)?;
                slot.frame = frame;
                slot.dofs = frame_dofs(model, frame);
                self.cached += 1;
                self.cached - 1
            }
        };
        let cached = &self.frames[index];
        let terms = FrameTerms::part(part, &cached.drift, &cached.velocity);
        let first = part.first_row();
        self.j
            .rows_mut(row, 3)
            .copy_from(&cached.jac.rows(first, 3));
        self.dofs[row..row + 3].fill(cached.dofs);
        Ok(terms)
    }

    fn set_rows(&mut self, row: usize, err: Vec3, vel: Vec3, acc: Vec3, drift: Vec3) {
        for a in 0..3 {
            self.err[row + a] = err[a];
            self.vel[row + a] = vel[a];
            self.acc[row + a] = acc[a];
            self.drift[row + a] = drift[a];
        }
    }

    fn point_rows(
        &mut self,
        model: &Model,
        data: &Data,
        frame: FrameIndex,
        t: &PointTarget,
        g: Gains,
        row: usize,
    ) -> Result<(), WbcError> {
        let terms = self.frame_rows(model, data, frame, FramePart::Linear, row)?;
        let (p, _) = frame_pose(model, data, frame);
        let e = t.position - p;
        let acc = t.acceleration + e * g.kp + (t.velocity - terms.velocity) * g.kd;
        self.set_rows(row, e, t.velocity, acc, terms.drift);
        Ok(())
    }

    fn orientation_rows(
        &mut self,
        model: &Model,
        data: &Data,
        frame: FrameIndex,
        t: &OrientationTarget,
        g: Gains,
        row: usize,
    ) -> Result<(), WbcError> {
        let terms = self.frame_rows(model, data, frame, FramePart::Angular, row)?;
        let (_, r) = frame_pose(model, data, frame);
        let e = log_so3(&(t.rotation * r.transpose()));
        let acc = t.angular_acceleration + e * g.kp + (t.angular_velocity - terms.velocity) * g.kd;
        self.set_rows(row, e, t.angular_velocity, acc, terms.drift);
        Ok(())
    }

    /// Builds the regular tasks of `cmd` in priority order: torso position and orientation
    /// (unless `cmd.torso_tasks` is off), the swing feet and manipulated grippers as one level,
    /// then each gripper's orientation.
    pub fn build(
        &mut self,
        model: &Model,
        data: &Data,
        frames: &TaskFrames,
        cmd: &WbcCommand,
    ) -> Result<(), WbcError> {
        let mut row = 0;
        let mut count = 0;
        self.cached = 0;
        if cmd.torso_tasks {
            let g = cmd.gains.torso_position;
            self.point_rows(model, data, frames.torso, &cmd.torso_position, g, row)?;
            self.rows[count] = (row, 3);
            (row, count) = (row + 3, count + 1);
            let g = cmd.gains.torso_orientation;
            self.orientation_rows(model, data, frames.torso, &cmd.torso_orientation, g, row)?;
            self.rows[count] = (row, 3);
            (row, count) = (row + 3, count + 1);
        }
        // Swing feet and manipulated grippers share one priority level.
        let start = row;
        for (leg, name) in Leg::ALL.iter().enumerate() {
            if cmd.contacts[leg] {
                continue;
            }
            let manipulated_gripper = leg < 2 && cmd.gripper_positions[leg].is_some();
            match (&cmd.swing_feet[leg], manipulated_gripper) {
                (Some(t), _) => {
                    let g = cmd.gains.foot_position;
                    self.point_rows(model, data, frames.feet[leg], t, g, row)?;
                    row += 3;
                }
                (None, true) => {}
                (None, false) => {
                    return Err(WbcError::BadInput {
                        reason: format!("the {name} foot is in swing without a target"),
                    });
                }
            }
        }
        if let Some(grippers) = frames.grippers {
            for (k, target) in cmd.gripper_positions.iter().enumerate() {
                if let Some(t) = target {
                    let g = cmd.gains.gripper_position;
                    self.point_rows(model, data, grippers[k], t, g, row)?;
                    row += 3;
                }
            }
        }
        if row > start {
            self.rows[count] = (start, row - start);
            count += 1;
        }
        if let Some(grippers) = frames.grippers {
            for (k, target) in cmd.gripper_orientations.iter().enumerate() {
                let g = cmd.gains.gripper_orientation;
                self.orientation_rows(model, data, grippers[k], target, g, row)?;
                self.rows[count] = (row, 3);
                (row, count) = (row + 3, count + 1);
            }
        }
        self.count = count;
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::wbic::rigid_body::rigid_body_terms;
    use locoman_model::assets;

    /// Every frame's Jacobian is zero outside [`frame_dofs`], at a configuration away from
    /// the symmetric standing one (the hierarchy reads a task row on those DoFs only).
    #[test]
    fn a_frame_jacobian_lives_on_the_frame_dofs() {
        let model = assets::locoman();
        let mut q = assets::standing_configuration(&model, 0.28);
        for (i, x) in q[7..].iter_mut().enumerate() {
            *x += 0.1 + 0.05 * i as f64;
        }
        let v = vec![0.0; model.nv];
        let mut data = Data::new(&model);
        rigid_body_terms(&model, &mut data, &q, &v, &[], &[], &v).unwrap();
        let mut jac = DMatrix::zeros(6, model.nv);
        for frame in 0..model.frames.len() {
            let mask = frame_dofs(&model, frame);
            frame_motion(&model, &data, frame, &mut jac).unwrap();
            for d in 0..model.nv {
                let column = jac.column(d).amax();
                if mask & (1 << d) == 0 {
                    assert_eq!(column, 0.0, "frame {frame}, DoF {d} outside its mask");
                }
            }
            assert!(mask.count_ones() as usize <= model.nv);
        }
    }
}
