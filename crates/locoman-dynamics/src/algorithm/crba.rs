//! Composite rigid-body algorithm: the joint-space mass matrix `M(q)`.
//!
//! Written in the world frame (as Pinocchio's WORLD-convention CRBA): composite inertias are
//! accumulated in world coordinates as moments about the world origin, so adding a child to
//! its parent is a component-wise sum and no inertia is moved between joint frames, and each entry
//! `M[r, c] = S_rᵀ Ic_c S_c` is a 6-vector dot product of world Jacobian columns.

use crate::error::check_configuration;
use crate::{Data, DynamicsError, Model};
use locoman_model::spatial::InertiaMoments;
use nalgebra::DMatrix;

/// Computes the full symmetric mass matrix into `data.mass_matrix` and returns it. Also updates
/// the joint placements (`data.li_m_i`, `data.o_m_i`).
pub fn crba<'d>(
    model: &Model,
    data: &'d mut Data,
    q: &[f64],
) -> Result<&'d DMatrix<f64>, DynamicsError> {
    check_configuration(model, q)?;
    super::kinematics::placements(model, data, q);
    for (k, j) in model.joints.iter().enumerate() {
        let i = k + 1;
        data.ycrb[i] = InertiaMoments::from_inertia(&j.inertia, &data.o_m_i[i]);
        for d in 0..j.kind.nv() {
            data.o_s[j.idx_v + d] = j.kind.world_subspace_column(&data.o_m_i[i], d);
        }
    }
    let n = model.nv;
    let m = data.mass_matrix.as_mut_slice();
    for (k, j) in model.joints.iter().enumerate().rev() {
        let i = k + 1;
        let ycrb = data.ycrb[i];
        for col in j.idx_v..j.idx_v + j.kind.nv() {
            let force = ycrb.mul_motion(&data.o_s[col]);
            m[col * n + col] = data.o_s[col].dot(&force);
            for &row in &model.dof_ancestors[col] {
                let val = data.o_s[row].dot(&force);
                m[col * n + row] = val;
                m[row * n + col] = val;
            }
        }
        if j.parent > 0 {
            data.ycrb[j.parent] += ycrb;
        }
    }
    Ok(&data.mass_matrix)
}
