//! Stage 1 of the tick: the rigid-body terms at `(q, v)`, into the dynamics [`Data`]: the mass
//! matrix `M` (CRBA, plus the actuators' armature on the diagonal) and its tree-sparse factor,
//! the nonlinear effects `h = C v + g`, and forward kinematics with zero acceleration, so that
//! frame accelerations read afterwards are the drifts `J̇ q̇`.

use locoman_dynamics::algorithm::{cholesky, crba, kinematics, rnea};
use locoman_dynamics::Data;
use locoman_model::Model;

use super::WbcError;

/// Fills `data` with `M` (factorised), `h` and the zero-acceleration kinematics at `(q, v)`.
/// `armature[i]` (kg·m²) is added at velocity index `armature_dofs[i]`; `zero_v` is `nv`
/// zeros.
pub(super) fn rigid_body_terms(
    model: &Model,
    data: &mut Data,
    q: &[f64],
    v: &[f64],
    armature_dofs: &[usize],
    armature: &[f64],
    zero_v: &[f64],
) -> Result<(), WbcError> {
    crba::crba(model, data, q)?;
    for (&k, &a) in armature_dofs.iter().zip(armature) {
        data.mass_matrix[(k, k)] += a;
    }
    cholesky::decompose(model, data)?;
    rnea::nonlinear_effects(model, data, q, v)?;
    kinematics::forward_kinematics_acceleration(model, data, q, v, zero_v)?;
    Ok(())
}
