//! Frame quantities: velocity, acceleration, classical acceleration (the drift `J̇q̇`) and
//! Jacobians, in the three reference frames of Pinocchio.

use crate::error::check_configuration;
use crate::{Data, DynamicsError, Model};
use locoman_model::spatial::{Motion, Se3};
use locoman_model::FrameIndex;
use nalgebra::DMatrix;

/// In which frame a frame quantity is expressed (Pinocchio's `ReferenceFrame`).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ReferenceFrame {
    /// The frame's own axes, at its origin.
    Local,
    /// World axes, at the world origin (spatial velocity).
    World,
    /// World axes, at the frame's origin: linear velocity of the frame origin and angular
    /// velocity, both in world coordinates.
    LocalWorldAligned,
}

fn frame_check(model: &Model, frame: FrameIndex) -> Result<(), DynamicsError> {
    if frame >= model.frames.len() {
        return Err(DynamicsError::NoSuchFrame {
            index: frame,
            count: model.frames.len(),
        });
    }
    Ok(())
}

/// World placement of a frame from the current joint placements.
fn world_placement(model: &Model, data: &Data, frame: FrameIndex) -> Se3 {
    let f = &model.frames[frame];
    data.o_m_i[f.parent_joint] * f.placement
}

/// Expresses a motion given in the frame's LOCAL coordinates in `rf`.
fn express(local: &Motion, o_m_f: &Se3, rf: ReferenceFrame) -> Motion {
    match rf {
        ReferenceFrame::Local => *local,
        ReferenceFrame::World => o_m_f.act_motion(local),
        ReferenceFrame::LocalWorldAligned => Motion::new(
            o_m_f.rotation * local.linear,
            o_m_f.rotation * local.angular,
        ),
    }
}

/// A per-joint motion (`data.v` or `data.a`) carried to `frame` and expressed in `rf`.
fn frame_motion(
    model: &Model,
    data: &Data,
    per_joint: &[Motion],
    frame: FrameIndex,
    rf: ReferenceFrame,
) -> Result<Motion, DynamicsError> {
    frame_check(model, frame)?;
    let f = &model.frames[frame];
    let local = f.placement.act_inv_motion(&per_joint[f.parent_joint]);
    Ok(express(&local, &world_placement(model, data, frame), rf))
}

/// Spatial velocity of a frame, after `forward_kinematics_velocity` (or `_acceleration`).
pub fn frame_velocity(
    model: &Model,
    data: &Data,
    frame: FrameIndex,
    rf: ReferenceFrame,
) -> Result<Motion, DynamicsError> {
    frame_motion(model, data, &data.v, frame, rf)
}

/// Spatial acceleration of a frame, after `forward_kinematics_acceleration`.
pub fn frame_acceleration(
    model: &Model,
    data: &Data,
    frame: FrameIndex,
    rf: ReferenceFrame,
) -> Result<Motion, DynamicsError> {
    frame_motion(model, data, &data.a, frame, rf)
}

/// Classical acceleration of a frame (linear part = second derivative of the origin's position,
/// in `rf` axes), after `forward_kinematics_acceleration`. With `a = 0` this is the drift
/// `J̇ q̇` of the frame Jacobian expressed in the same `rf`.
pub fn frame_classical_acceleration(
    model: &Model,
    data: &Data,
    frame: FrameIndex,
    rf: ReferenceFrame,
) -> Result<Motion, DynamicsError> {
    let vel = frame_velocity(model, data, frame, rf)?;
    let mut acc = frame_acceleration(model, data, frame, rf)?;
    acc.linear += vel.angular.cross(&vel.linear);
    Ok(acc)
}

/// Writes the 6×nv Jacobian of a frame in `rf` into `out` (rows: linear then angular), using the
/// joint placements of the last forward-kinematics call. Columns of joints that do not move the
/// frame are zero.
pub fn frame_jacobian(
    model: &Model,
    data: &Data,
    frame: FrameIndex,
    rf: ReferenceFrame,
    out: &mut DMatrix<f64>,
) -> Result<(), DynamicsError> {
    frame_check(model, frame)?;
    if out.nrows() != 6 || out.ncols() != model.nv {
        return Err(DynamicsError::WrongLength {
            what: "jacobian columns",
            expected: model.nv,
            got: if out.nrows() == 6 {
                out.ncols()
            } else {
                out.nrows() * out.ncols()
            },
        });
    }
    out.fill(0.0);
    let o_m_f = world_placement(model, data, frame);
    let mut i = model.frames[frame].parent_joint;
    while i > 0 {
        let j = model.joint(i);
        let o_m_i = &data.o_m_i[i];
        for k in 0..j.kind.nv() {
            let world = j.kind.world_subspace_column(o_m_i, k);
            let col = match rf {
                ReferenceFrame::World => world,
                ReferenceFrame::Local => o_m_f.act_inv_motion(&world),
                ReferenceFrame::LocalWorldAligned => Motion::new(
                    world.linear - o_m_f.translation.cross(&world.angular),
                    world.angular,
                ),
            };
            let mut dst = out.column_mut(j.idx_v + k);
            dst.fixed_rows_mut::<3>(0).copy_from(&col.linear);
            dst.fixed_rows_mut::<3>(3).copy_from(&col.angular);
        }
        i = j.parent;
    }
    Ok(())
}

/// Computes the placements of the joints that support `frame` (root to the frame's joint, and
/// nothing else) from `q`, then writes the frame's 6×nv Jacobian in `rf` into `out`. Cheaper
/// than a full forward kinematics when only one frame is needed; the placements of joints off
/// the support path in `data` are left as they were.
pub fn compute_frame_jacobian(
    model: &Model,
    data: &mut Data,
    q: &[f64],
    frame: FrameIndex,
    rf: ReferenceFrame,
    out: &mut DMatrix<f64>,
) -> Result<(), DynamicsError> {
    check_configuration(model, q)?;
    frame_check(model, frame)?;
    for &i in &model.supports[model.frames[frame].parent_joint] {
        super::kinematics::place_joint(data, i, model.joint(i), q);
    }
    frame_jacobian(model, data, frame, rf, out)
}
