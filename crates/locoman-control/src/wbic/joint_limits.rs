//! The joint-limit task: a joint whose target `q + Δq` leaves its position range joins a task
//! ahead of all the others (`Δq = q_limit − q`, `q̇ = 0`; targets only, not `q̈`), and the
//! hierarchy is solved again (docs/controller.md).

use locoman_model::Model;
use nalgebra::DVector;

use super::tasks::{TaskStack, LIMIT_ROW};

/// Most hierarchy passes that add joints to the joint-limit task in one tick.
pub(super) const MAX_LIMIT_PASSES: usize = 3;

/// The joints held at a limit this tick.
#[derive(Debug, Clone)]
pub(super) struct JointLimitTask {
    /// Velocity index, configuration index and the limit (rad) of each held joint.
    joints: Vec<(usize, usize, f64)>,
}

impl JointLimitTask {
    /// Room for every joint of a model with `nv` velocity DoFs.
    pub fn new(nv: usize) -> Self {
        Self {
            joints: Vec::with_capacity(nv),
        }
    }

    /// Adds the joints whose target `q + delta_q` leaves their range to the task, keeping its
    /// first `held` rows, and writes their rows at [`LIMIT_ROW`] of `stack`; returns how many
    /// rows the task has now. A joint's row selects it and asks `Δq = q_limit − q` and
    /// `q̇ = 0`, so the other tasks work in what the held joints leave free.
    pub fn hold_joints_at_limits(
        &mut self,
        model: &Model,
        q: &[f64],
        delta_q: &DVector<f64>,
        held: usize,
        stack: &mut TaskStack,
    ) -> usize {
        self.joints.truncate(held);
        for j in model.actuated_joints() {
            let k = j.idx_v;
            let (lower, upper) = (j.limits.lower, j.limits.upper);
            let target = q[j.idx_q] + delta_q[k];
            let limit = if target < lower {
                lower
            } else if target > upper {
                upper
            } else {
                continue;
            };
            if !limit.is_finite() || self.joints.iter().any(|&(i, _, _)| i == k) {
                continue;
            }
            self.joints.push((k, j.idx_q, limit));
        }
        for (r, &(k, iq, limit)) in self.joints.iter().enumerate().skip(held) {
            let row = LIMIT_ROW + r;
            stack.j.row_mut(row).fill(0.0);
            stack.j[(row, k)] = 1.0;
            stack.dofs[row] = if k < 64 { 1 << k } else { u64::MAX };
            stack.err[row] = limit - q[iq];
            stack.vel[row] = 0.0;
        }
        self.joints.len()
    }
}
