//! Stage 7 of the tick: the torques of Eq. 8, `τ = M q̈ + h − J_cᵀ f`, clipped to the
//! actuator limits, and the joint PD targets `q_des = q + Δq`, `q̇_des = q̇_cmd` of Eq. 9.

use locoman_model::spatial::Vec3;
use locoman_model::Model;
use nalgebra::{DMatrix, DVector};

use super::contact_set::ContactSet;
use super::hierarchy::Hierarchy;
use crate::output::ControllerOutput;

/// `tau = M ddq + h − J_cᵀ f` for the `contacts.count` stance feet.
pub(super) fn inverse_dynamics(
    mass: &DMatrix<f64>,
    nle: &DVector<f64>,
    contacts: &ContactSet,
    ddq: &DVector<f64>,
    forces: &DVector<f64>,
    tau: &mut DVector<f64>,
) {
    let nc = contacts.count;
    tau.copy_from(nle);
    tau.gemv(1.0, mass, ddq, 1.0);
    if nc > 0 {
        tau.gemv_tr(
            -1.0,
            &contacts.jc.rows(0, 3 * nc),
            &forces.rows(0, 3 * nc),
            1.0,
        );
    }
}

/// Writes the tick's output: per actuated joint `q + Δq`, `q̇_cmd` and the torque clipped to
/// its effort limit; the stance forces; `q̈`. Reuses `out`'s buffers.
pub(super) fn write_output(
    model: &Model,
    q: &[f64],
    hierarchy: &Hierarchy,
    tau: &DVector<f64>,
    forces: &DVector<f64>,
    nc: usize,
    out: &mut ControllerOutput,
) {
    out.q_des.clear();
    out.dq_des.clear();
    out.tau_ff.clear();
    out.contact_forces.clear();
    out.ddq.clear();
    for j in model.actuated_joints() {
        let k = j.idx_v;
        out.q_des.push(q[j.idx_q] + hierarchy.delta_q[k]);
        out.dq_des.push(hierarchy.qdot[k]);
        let limit = if j.limits.effort.is_finite() && j.limits.effort > 0.0 {
            j.limits.effort
        } else {
            f64::INFINITY
        };
        out.tau_ff.push(tau[k].clamp(-limit, limit));
    }
    for c in 0..nc {
        out.contact_forces.push(Vec3::new(
            forces[3 * c],
            forces[3 * c + 1],
            forces[3 * c + 2],
        ));
    }
    out.ddq.extend_from_slice(hierarchy.ddq.as_slice());
}
