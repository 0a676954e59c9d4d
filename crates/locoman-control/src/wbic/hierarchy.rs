//! Stage 4 of the tick: the prioritised hierarchy (Eq. 1, 5, 6) inside the contact null space.
//!
//! `Δq` and `q̇_cmd` come from the kinematic levels (SVD pseudo-inverses, projectors
//! `N_i = N_{i−1} − J_pre⁺ J_pre`), `q̈_cmd` from the dynamic levels (dynamically consistent
//! inverses with the Cholesky factor of `M`, projectors `N_i = N_{i−1} − J̄_pre J_pre`). The
//! contact level is solved once per tick and every pass of the joint-limit task starts from it.

use locoman_dynamics::Data;
use locoman_model::Model;
use nalgebra::{DMatrix, DVector};

use super::contact_set::ContactSet;
use super::pinv::{dynamically_consistent_pinv_into, pinv_into, PinvWorkspace};
use super::small_gemm::gemm;
use super::tasks::{TaskStack, LIMIT_ROW, MAX_TASK_ROWS};

/// The hierarchy's buffers and its results.
#[derive(Debug, Clone)]
pub(super) struct Hierarchy {
    n_kin: DMatrix<f64>,
    n_dyn: DMatrix<f64>,
    contact_n_kin: DMatrix<f64>,
    contact_n_dyn: DMatrix<f64>,
    contact_ddq: DVector<f64>,
    j_pre: DMatrix<f64>,
    j_pre_pinv: DMatrix<f64>,
    j_dyn: DMatrix<f64>,
    j_dyn_bar: DMatrix<f64>,
    task_vec: DVector<f64>,
    ws: PinvWorkspace,
    /// The joint position step `Δq`, rad (velocity indexing).
    pub delta_q: DVector<f64>,
    /// The commanded velocity `q̇_cmd`.
    pub qdot: DVector<f64>,
    /// The commanded acceleration `q̈_cmd` (base in the base frame).
    pub ddq: DVector<f64>,
}

impl Hierarchy {
    /// Buffers for a model with `nv` velocity DoFs.
    pub fn new(nv: usize) -> Self {
        // The largest level: a task level, the contacts (12) or the joint-limit task (nv − 6).
        let k = MAX_TASK_ROWS.max(12).max(nv);
        let n = nv;
        Self {
            n_kin: DMatrix::zeros(n, n),
            n_dyn: DMatrix::zeros(n, n),
            contact_n_kin: DMatrix::zeros(n, n),
            contact_n_dyn: DMatrix::zeros(n, n),
            contact_ddq: DVector::zeros(n),
            j_pre: DMatrix::zeros(k, n),
            j_pre_pinv: DMatrix::zeros(n, k),
            j_dyn: DMatrix::zeros(k, n),
            j_dyn_bar: DMatrix::zeros(n, k),
            task_vec: DVector::zeros(k),
            ws: PinvWorkspace::new(k, n),
            delta_q: DVector::zeros(n),
            qdot: DVector::zeros(n),
            ddq: DVector::zeros(n),
        }
    }

    /// The contact level, once per tick: the null-space projectors of the stance feet's
    /// Jacobian and the acceleration that keeps the feet still (each pass of
    /// [`Self::solve`] starts from them).
    pub fn solve_contacts(&mut self, model: &Model, data: &Data, contacts: &ContactSet) {
        self.n_kin.fill_with_identity();
        self.n_dyn.fill_with_identity();
        self.ddq.fill(0.0);
        let nc = contacts.count;
        if nc > 0 {
            let (jc, k) = (&contacts.jc, 3 * nc);
            pinv_into(jc, k, &mut self.ws, &mut self.j_pre_pinv);
            gemm(
                &mut self.n_kin,
                -1.0,
                &self.j_pre_pinv.columns(0, k),
                &jc.rows(0, k),
                1.0,
            );
            dynamically_consistent_pinv_into(model, data, jc, k, &mut self.ws, &mut self.j_dyn_bar);
            gemm(
                &mut self.n_dyn,
                -1.0,
                &self.j_dyn_bar.columns(0, k),
                &jc.rows(0, k),
                1.0,
            );
            self.ddq.gemv(
                -1.0,
                &self.j_dyn_bar.columns(0, k),
                &contacts.drift.rows(0, k),
                0.0,
            );
        }
        self.contact_n_kin.copy_from(&self.n_kin);
        self.contact_n_dyn.copy_from(&self.n_dyn);
        self.contact_ddq.copy_from(&self.ddq);
    }

    /// `Δq`, `q̇_cmd` and `q̈_cmd` from the regular tasks of `stack`, inside the contact null
    /// space of [`Self::solve_contacts`], led by the joint-limit task's first `limited` rows
    /// (at [`LIMIT_ROW`]) if any.
    pub fn solve(&mut self, model: &Model, data: &Data, stack: &TaskStack, limited: usize) {
        self.n_kin.copy_from(&self.contact_n_kin);
        self.n_dyn.copy_from(&self.contact_n_dyn);
        self.ddq.copy_from(&self.contact_ddq);
        self.delta_q.fill(0.0);
        self.qdot.fill(0.0);
        // The joint-limit task (rows from LIMIT_ROW) leads, when joints are held at limits.
        let levels = stack.count + usize::from(limited > 0);
        for level in 0..levels {
            let (start, k) = match (limited > 0, level) {
                (true, 0) => (LIMIT_ROW, limited),
                (true, l) => stack.rows[l - 1],
                (false, l) => stack.rows[l],
            };
            let limit_level = limited > 0 && level == 0;
            let j = stack.j.rows(start, k);
            // Kinematic levels: J_pre = J N, Δq += J_pre⁺ (e − J Δq), q̇ += J_pre⁺ (ẋ − J q̇).
            gemm(&mut self.j_pre.rows_mut(0, k), 1.0, &j, &self.n_kin, 0.0);
            pinv_into(&self.j_pre, k, &mut self.ws, &mut self.j_pre_pinv);
            let pinv_k = self.j_pre_pinv.columns(0, k);
            let mut t = self.task_vec.rows_mut(0, k);
            t.copy_from(&stack.err.rows(start, k));
            t.gemv(-1.0, &j, &self.delta_q, 1.0);
            self.delta_q.gemv(1.0, &pinv_k, &t, 1.0);
            t.copy_from(&stack.vel.rows(start, k));
            t.gemv(-1.0, &j, &self.qdot, 1.0);
            self.qdot.gemv(1.0, &pinv_k, &t, 1.0);
            gemm(&mut self.n_kin, -1.0, &pinv_k, &self.j_pre.rows(0, k), 1.0);
            if limit_level {
                // The joint-limit task shapes the joint targets only: q̈ and the torques
                // stay those of the tasks (a held joint's PD does the holding), so a joint
                // that touches its limit and leaves it again does not jolt the torques.
                continue;
            }
            // Dynamic level: q̈ += J̄_pre (ẍ − J̇q̇ − J q̈).
            gemm(&mut self.j_dyn.rows_mut(0, k), 1.0, &j, &self.n_dyn, 0.0);
            dynamically_consistent_pinv_into(
                model,
                data,
                &self.j_dyn,
                k,
                &mut self.ws,
                &mut self.j_dyn_bar,
            );
            t.copy_from(&stack.acc.rows(start, k));
            t -= &stack.drift.rows(start, k);
            t.gemv(-1.0, &j, &self.ddq, 1.0);
            self.ddq.gemv(1.0, &self.j_dyn_bar.columns(0, k), &t, 1.0);
            // N_i = N_{i−1}(I − J_pre⁺ J_pre) = N_{i−1} − J_pre⁺ J_pre, because N_{i−1} is a
            // symmetric idempotent projector and J_pre = J N_{i−1} (so N_{i−1} J_pre⁺ = J_pre⁺);
            // likewise for the dynamically consistent projector, which is idempotent and
            // M⁻¹-symmetric. This costs O(k n²) per task instead of O(n³).
            gemm(
                &mut self.n_dyn,
                -1.0,
                &self.j_dyn_bar.columns(0, k),
                &self.j_dyn.rows(0, k),
                1.0,
            );
        }
    }
}
