//! Forward kinematics: joint placements, and optionally body velocities and accelerations.

use crate::error::{check_configuration, check_vector};
use crate::{Data, DynamicsError, Model};
use locoman_model::spatial::Motion;

/// Computes `data.li_m_i` and `data.o_m_i` for configuration `q`.
pub fn forward_kinematics(model: &Model, data: &mut Data, q: &[f64]) -> Result<(), DynamicsError> {
    check_configuration(model, q)?;
    placements(model, data, q);
    Ok(())
}

/// Computes placements and body velocities `data.v` (each in its joint frame).
pub fn forward_kinematics_velocity(
    model: &Model,
    data: &mut Data,
    q: &[f64],
    v: &[f64],
) -> Result<(), DynamicsError> {
    check_configuration(model, q)?;
    check_vector("v", v, model.nv)?;
    placements(model, data, q);
    for (k, j) in model.joints.iter().enumerate() {
        let i = k + 1;
        let vj = j.kind.motion(&v[j.idx_v..]);
        data.v[i] = data.li_m_i[i].act_inv_motion(&data.v[j.parent]) + vj;
    }
    Ok(())
}

/// Computes placements, velocities `data.v` and accelerations `data.a` (without gravity)
/// of every body for `(q, v, a)`.
pub fn forward_kinematics_acceleration(
    model: &Model,
    data: &mut Data,
    q: &[f64],
    v: &[f64],
    a: &[f64],
) -> Result<(), DynamicsError> {
    check_vector("a", a, model.nv)?;
    forward_kinematics_velocity(model, data, q, v)?;
    data.a[0] = Motion::zero();
    for (k, j) in model.joints.iter().enumerate() {
        let i = k + 1;
        let vj = j.kind.motion(&v[j.idx_v..]);
        let aj = j.kind.motion(&a[j.idx_v..]);
        data.a[i] =
            data.li_m_i[i].act_inv_motion(&data.a[j.parent]) + aj + data.v[i].cross_motion(&vj);
    }
    Ok(())
}

/// Updates `data.o_m_f` (every frame's world placement) from `data.o_m_i`; call it after one of
/// the forward-kinematics functions.
pub fn update_frame_placements(model: &Model, data: &mut Data) {
    for (f, frame) in model.frames.iter().enumerate() {
        data.o_m_f[f] = data.o_m_i[frame.parent_joint] * frame.placement;
    }
}

/// Placements only, inputs already checked.
pub(crate) fn placements(model: &Model, data: &mut Data, q: &[f64]) {
    for (k, j) in model.joints.iter().enumerate() {
        place_joint(data, k + 1, j, q);
    }
}

/// Sets `li_m_i` and `o_m_i` of joint `i` (whose parent is already placed).
#[inline]
pub(crate) fn place_joint(data: &mut Data, i: usize, j: &locoman_model::Joint, q: &[f64]) {
    data.li_m_i[i] = j.kind.compose(&j.placement, &q[j.idx_q..]);
    data.o_m_i[i] = data.o_m_i[j.parent] * data.li_m_i[i];
}
