//! Articulated-body algorithm: forward dynamics `q̈ = M(q)⁻¹ (τ − h(q, v))` in O(n).
//!
//! A tree whose mass matrix is singular (a joint that carries no mass, or a massless floating
//! base) has no defined `q̈`: that is the typed error `NotPositiveDefinite`, never NaN.

use crate::error::{check_configuration, check_vector};
use crate::{Data, DynamicsError, Model};
use locoman_model::spatial::{Force, Mat6, Motion, Vec6};
use locoman_model::JointKind;
use nalgebra::DVector;

/// Joint accelerations produced by generalized forces `tau` at `(q, v)`, written to
/// `data.ddq` and returned. Also updates placements and body velocities.
pub fn aba<'d>(
    model: &Model,
    data: &'d mut Data,
    q: &[f64],
    v: &[f64],
    tau: &[f64],
) -> Result<&'d DVector<f64>, DynamicsError> {
    check_configuration(model, q)?;
    check_vector("v", v, model.nv)?;
    check_vector("tau", tau, model.nv)?;

    // Pass 1 (root to leaves): placements, velocities, bias accelerations and forces.
    data.v[0] = Motion::zero();
    for (k, j) in model.joints.iter().enumerate() {
        let i = k + 1;
        let p = j.parent;
        super::kinematics::place_joint(data, i, j, q);
        let vj = j.kind.motion(&v[j.idx_v..]);
        data.v[i] = data.li_m_i[i].act_inv_motion(&data.v[p]) + vj;
        data.aba_c[i] = data.v[i].cross_motion(&vj);
        data.aba_ia[i] = j.inertia.to_matrix();
        let bias = data.v[i].cross_force(&j.inertia.mul_motion(&data.v[i]));
        data.aba_pa[i] = bias.to_vector();
    }

    // Pass 2 (leaves to root): articulated inertias and bias forces.
    for (k, j) in model.joints.iter().enumerate().rev() {
        let i = k + 1;
        let ia = data.aba_ia[i];
        let pa = data.aba_pa[i];
        let c = data.aba_c[i].to_vector();
        let (ia_child, pa_child) = match j.kind {
            JointKind::FreeFlyer => {
                let u = Vec6::from_column_slice(&tau[j.idx_v..j.idx_v + 6]) - pa;
                data.aba_ff_u[i] = u;
                data.aba_ff_chol[i] = nalgebra::Cholesky::new(ia);
                if data.aba_ff_chol[i].is_none() {
                    return Err(DynamicsError::NotPositiveDefinite {
                        dof: j.idx_v,
                        pivot: 0.0,
                    });
                }
                // Ia − U D⁻¹ Uᵀ vanishes for a 6-DoF joint: only the bias passes on.
                (Mat6::zeros(), pa + u)
            }
            _ => {
                let s = j.kind.subspace_column(0).to_vector();
                let u_vec = ia * s;
                let d = s.dot(&u_vec);
                if d.is_nan() || d <= 0.0 {
                    // A joint that moves no mass: M is singular and q̈ is not defined.
                    return Err(DynamicsError::NotPositiveDefinite {
                        dof: j.idx_v,
                        pivot: d,
                    });
                }
                let uu = tau[j.idx_v] - s.dot(&pa);
                data.aba_u[i] = u_vec;
                data.aba_dinv[i] = 1.0 / d;
                data.aba_uu[i] = uu;
                let ia_a = ia - u_vec * u_vec.transpose() / d;
                let pa_a = pa + ia_a * c + u_vec * (uu / d);
                (ia_a, pa_a)
            }
        };
        if j.parent > 0 {
            let x = data.li_m_i[i].force_action_matrix();
            data.aba_ia[j.parent] += x * ia_child * x.transpose();
            let fp = data.li_m_i[i].act_force(&Force::from_vector(&pa_child));
            data.aba_pa[j.parent] += fp.to_vector();
        }
    }

    // Pass 3 (root to leaves): accelerations.
    data.a_gf[0] = Motion::new(-model.gravity, nalgebra::Vector3::zeros());
    for (k, j) in model.joints.iter().enumerate() {
        let i = k + 1;
        let mut acc =
            (data.li_m_i[i].act_inv_motion(&data.a_gf[j.parent]) + data.aba_c[i]).to_vector();
        match j.kind {
            JointKind::FreeFlyer => {
                let rhs = data.aba_ff_u[i] - data.aba_ia[i] * acc;
                let qdd = match &data.aba_ff_chol[i] {
                    Some(chol) => chol.solve(&rhs),
                    None => {
                        return Err(DynamicsError::NotPositiveDefinite {
                            dof: j.idx_v,
                            pivot: 0.0,
                        })
                    }
                };
                data.ddq.rows_mut(j.idx_v, 6).copy_from(&qdd);
                acc += qdd;
            }
            _ => {
                let qdd = (data.aba_uu[i] - data.aba_u[i].dot(&acc)) * data.aba_dinv[i];
                data.ddq[j.idx_v] = qdd;
                acc += j.kind.subspace_column(0).to_vector() * qdd;
            }
        }
        data.a_gf[i] = Motion::from_vector(&acc);
    }
    Ok(&data.ddq)
}
