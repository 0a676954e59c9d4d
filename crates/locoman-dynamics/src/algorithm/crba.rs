//! Composite rigid-body algorithm: the joint-space mass matrix `M(q)`.

use crate::error::check_configuration;
use crate::{Data, DynamicsError, Model};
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
        data.ycrb[k + 1] = j.inertia;
    }
    let m = &mut data.mass_matrix;
    for (k, j) in model.joints.iter().enumerate().rev() {
        let i = k + 1;
        let ycrb = data.ycrb[i];
        for d in 0..j.kind.nv() {
            let col = j.idx_v + d;
            // Force F = Ic S_d, carried up the chain of ancestors: M[row, col] = S_rowᵀ F.
            let mut force = ycrb.mul_motion(&j.kind.subspace_column(d));
            for r in 0..=d {
                let val = j.kind.project_force(&force, r);
                m[(j.idx_v + r, col)] = val;
                m[(col, j.idx_v + r)] = val;
            }
            let mut a = i;
            while model.joint(a).parent > 0 {
                force = data.li_m_i[a].act_force(&force);
                a = model.joint(a).parent;
                let ja = model.joint(a);
                for r in 0..ja.kind.nv() {
                    let val = ja.kind.project_force(&force, r);
                    m[(ja.idx_v + r, col)] = val;
                    m[(col, ja.idx_v + r)] = val;
                }
            }
        }
        if j.parent > 0 {
            let up = ycrb.transformed(&data.li_m_i[i]);
            data.ycrb[j.parent] += up;
        }
    }
    Ok(&data.mass_matrix)
}
