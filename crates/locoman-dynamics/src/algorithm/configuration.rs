//! Configuration-space arithmetic: integrating a velocity over a time step on the manifold
//! (free flyer on SE(3), other joints additively).

use crate::error::{check_configuration, check_vector};
use crate::{DynamicsError, Model};
use locoman_model::spatial::{quat_xyzw_to_matrix, Vec3};
use locoman_model::JointKind;

/// Writes `q ⊕ v·dt` into `out`: the configuration reached from `q` by moving with constant
/// velocity `v` for `dt` seconds. The free flyer follows the exponential map of its body twist
/// (exact for constant body-frame velocity), so the quaternion stays unit.
pub fn integrate(
    model: &Model,
    q: &[f64],
    v: &[f64],
    dt: f64,
    out: &mut [f64],
) -> Result<(), DynamicsError> {
    check_configuration(model, q)?;
    check_vector("v", v, model.nv)?;
    if out.len() != model.nq {
        return Err(DynamicsError::WrongLength {
            what: "out",
            expected: model.nq,
            got: out.len(),
        });
    }
    for j in &model.joints {
        let (iq, iv) = (j.idx_q, j.idx_v);
        match j.kind {
            JointKind::FreeFlyer => {
                let nu = Vec3::new(v[iv], v[iv + 1], v[iv + 2]) * dt;
                let w = Vec3::new(v[iv + 3], v[iv + 4], v[iv + 5]) * dt;
                let (x, y, z, qw) = (q[iq + 3], q[iq + 4], q[iq + 5], q[iq + 6]);
                let r0 = quat_xyzw_to_matrix(x, y, z, qw);
                // Translation of exp(twist): V(w) nu with V = I + b [w]x + c [w]x².
                let theta2 = w.norm_squared();
                let theta = theta2.sqrt();
                let (b, c) = if theta < 1e-6 {
                    (0.5 - theta2 / 24.0, 1.0 / 6.0 - theta2 / 120.0)
                } else {
                    (
                        (1.0 - theta.cos()) / theta2,
                        (theta - theta.sin()) / (theta2 * theta),
                    )
                };
                let wx_nu = w.cross(&nu);
                let p = nu + wx_nu * b + w.cross(&wx_nu) * c;
                let p_new = Vec3::new(q[iq], q[iq + 1], q[iq + 2]) + r0 * p;
                // Quaternion: q ⊗ exp(w / 2).
                let half = 0.5 * theta;
                let (s, cw) = half.sin_cos();
                let k = if theta < 1e-9 {
                    0.5 - theta2 / 48.0
                } else {
                    s / theta
                };
                let (ex, ey, ez, ew) = (w.x * k, w.y * k, w.z * k, cw);
                let nx = qw * ex + x * ew + y * ez - z * ey;
                let ny = qw * ey - x * ez + y * ew + z * ex;
                let nz = qw * ez + x * ey - y * ex + z * ew;
                let nw = qw * ew - x * ex - y * ey - z * ez;
                let norm = (nx * nx + ny * ny + nz * nz + nw * nw).sqrt();
                out[iq..iq + 3].copy_from_slice(p_new.as_slice());
                out[iq + 3] = nx / norm;
                out[iq + 4] = ny / norm;
                out[iq + 5] = nz / norm;
                out[iq + 6] = nw / norm;
            }
            JointKind::Revolute { .. } | JointKind::Prismatic { .. } => {
                out[iq] = q[iq] + v[iv] * dt;
            }
        }
    }
    Ok(())
}
