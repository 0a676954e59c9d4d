//! Recursive Newton–Euler: inverse dynamics `τ = M(q) q̈ + C(q, q̇) q̇ + g(q)`, the nonlinear
//! effects `h = C q̇ + g` and the generalized gravity `g`.

use crate::error::{check_configuration, check_vector};
use crate::{Data, DynamicsError, Model};
use locoman_model::spatial::Motion;
use nalgebra::DVector;

/// Joint torques (generalized forces) that realise accelerations `a` at `(q, v)`; written to
/// `data.tau` and returned.
pub fn rnea<'d>(
    model: &Model,
    data: &'d mut Data,
    q: &[f64],
    v: &[f64],
    a: &[f64],
) -> Result<&'d DVector<f64>, DynamicsError> {
    check_configuration(model, q)?;
    check_vector("v", v, model.nv)?;
    check_vector("a", a, model.nv)?;
    pass(model, data, q, Some(v), Some(a));
    Ok(&data.tau)
}

/// Nonlinear effects `h(q, v) = C(q, v) v + g(q)` (RNEA with zero acceleration); written to
/// `data.nle` and returned.
pub fn nonlinear_effects<'d>(
    model: &Model,
    data: &'d mut Data,
    q: &[f64],
    v: &[f64],
) -> Result<&'d DVector<f64>, DynamicsError> {
    check_configuration(model, q)?;
    check_vector("v", v, model.nv)?;
    pass(model, data, q, Some(v), None);
    data.nle.copy_from(&data.tau);
    Ok(&data.nle)
}

/// Generalized gravity `g(q)` (RNEA with zero velocity and acceleration); written to `data.g`
/// and returned.
pub fn gravity<'d>(
    model: &Model,
    data: &'d mut Data,
    q: &[f64],
) -> Result<&'d DVector<f64>, DynamicsError> {
    check_configuration(model, q)?;
    pass(model, data, q, None, None);
    data.g.copy_from(&data.tau);
    Ok(&data.g)
}

/// One RNEA sweep with checked inputs; missing `v` or `a` count as zero.
pub(crate) fn pass(
    model: &Model,
    data: &mut Data,
    q: &[f64],
    v: Option<&[f64]>,
    a: Option<&[f64]>,
) {
    data.v[0] = Motion::zero();
    data.a_gf[0] = Motion::new(-model.gravity, nalgebra::Vector3::zeros());
    for (k, j) in model.joints.iter().enumerate() {
        let i = k + 1;
        let p = j.parent;
        super::kinematics::place_joint(data, i, j, q);
        let mut acc = data.li_m_i[i].act_inv_motion(&data.a_gf[p]);
        if let Some(v) = v {
            let vj = j.kind.motion(&v[j.idx_v..]);
            data.v[i] = data.li_m_i[i].act_inv_motion(&data.v[p]) + vj;
            acc += data.v[i].cross_motion(&vj);
        } else {
            data.v[i] = Motion::zero();
        }
        if let Some(a) = a {
            acc += j.kind.motion(&a[j.idx_v..]);
        }
        data.a_gf[i] = acc;
        let inertia = &j.inertia;
        let mut f = inertia.mul_motion(&acc);
        if v.is_some() {
            f += data.v[i].cross_force(&inertia.mul_motion(&data.v[i]));
        }
        data.f[i] = f;
    }
    for (k, j) in model.joints.iter().enumerate().rev() {
        let i = k + 1;
        for d in 0..j.kind.nv() {
            data.tau[j.idx_v + d] = j.kind.project_force(&data.f[i], d);
        }
        if j.parent > 0 {
            let fp = data.li_m_i[i].act_force(&data.f[i]);
            data.f[j.parent] += fp;
        }
    }
}
