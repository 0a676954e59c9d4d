//! Stage 5 of the tick: the safety checks on the raw commands (docs/reference-notes.md §11),
//! the clamp of what the joint-limit task leaves outside a joint's range, and the acceleration
//! clips (§3).

use locoman_model::Model;
use nalgebra::DVector;

use super::{SafetyLimits, SafetyQuantity, WbcConfig, WbcError};

/// How far past [`SafetyLimits::max_delta_q`] a joint's Δq is clamped to the limit instead of
/// refusing the tick (a factor of the limit).
pub const DELTA_Q_CLAMP_BAND: f64 = 1.5;

/// Checks every actuated joint's `Δq`, `q̇_cmd` and `q̈_cmd` against `limits` (a `Δq` up to
/// [`DELTA_Q_CLAMP_BAND`] times its limit is clamped to it) and clamps each target `q + Δq`
/// into the joint's range. Refuses the tick at the first joint past a limit.
pub(super) fn check_commands(
    model: &Model,
    q: &[f64],
    limits: &SafetyLimits,
    delta_q: &mut DVector<f64>,
    qdot: &DVector<f64>,
    ddq: &DVector<f64>,
) -> Result<(), WbcError> {
    for j in model.actuated_joints() {
        let k = j.idx_v;
        // A Δq just past its limit (up to DELTA_Q_CLAMP_BAND times it, e.g. a lagging arm on a
        // lossy link) is clamped to the limit rather than refusing the whole tick: the target
        // then lies as far from the joint as the limit allows, and a refused tick would only
        // repeat an older target that lies further behind. Beyond the band the command is wild
        // and the tick is refused.
        let step = delta_q[k];
        if step.is_finite()
            && step.abs() > limits.max_delta_q
            && step.abs() <= DELTA_Q_CLAMP_BAND * limits.max_delta_q
        {
            delta_q[k] = step.signum() * limits.max_delta_q;
        }
        for (quantity, value, limit) in [
            (SafetyQuantity::DeltaQ, delta_q[k], limits.max_delta_q),
            (SafetyQuantity::DesiredVelocity, qdot[k], limits.max_dq),
            (
                SafetyQuantity::CommandedAcceleration,
                ddq[k],
                limits.max_ddq,
            ),
        ] {
            if !value.is_finite() || value.abs() > limit {
                return Err(WbcError::Unsafe {
                    joint: j.name.clone(),
                    quantity,
                    value,
                    limit,
                });
            }
        }
        // What the joint-limit task leaves outside the range (where it conflicts with the
        // contacts) is clamped: the joint PD then pulls the joint to the limit.
        let (lower, upper) = (j.limits.lower, j.limits.upper);
        if lower <= upper {
            let target = q[j.idx_q] + delta_q[k];
            delta_q[k] = target.clamp(lower, upper) - q[j.idx_q];
        }
    }
    Ok(())
}

/// Clips the base acceleration (body frame, `[lin; ang]`) and the joint accelerations to the
/// configured bounds.
pub(super) fn clip_accelerations(config: &WbcConfig, ddq: &mut DVector<f64>) {
    let (lo, hi) = config.base_acc_limits;
    for k in 0..6 {
        ddq[k] = ddq[k].clamp(lo[k], hi[k]);
    }
    let limit = config.joint_acc_limit;
    for k in 6..ddq.len() {
        ddq[k] = ddq[k].clamp(-limit, limit);
    }
}
