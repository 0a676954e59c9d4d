//! Stage 6 of the tick: the contact QP of Eq. 7 over the base-acceleration relaxation `δ` and
//! the stance forces `f`: minimise `½ δᵀWδ + ½ w_f |f|²` subject to the full floating-base rows
//! `M_bb δ − J_c,bᵀ f = r`, `r = −(M_b q̈_cmd + h_b)` (the coupling `M_bj q̈_j` included, the
//! equality exact), friction pyramids and normal-force bounds.
//!
//! The six equalities are eliminated before the solver sees the problem: they give
//! `δ = δ₀ + A f` with `δ₀ = M_bb⁻¹ r` and `A = M_bb⁻¹ J_c,bᵀ` (one 6 × 6 Cholesky), so the QP
//! is over the `3 n_c` forces alone, `½ fᵀ (AᵀWA + w_f I) f + (AᵀW δ₀)ᵀ f`, with inequality
//! rows only. Same minimiser (the problem is strictly convex), and in stance none of the
//! inequalities is active, so the dual solver stops at the unconstrained minimum. Where some
//! are (the friction of an upright stance on two feet), the last tick's active set is tried
//! first ([`GoldfarbIdnani::solve_from`]): kept if it meets the KKT conditions, else the dual
//! iterations run as before.

use nalgebra::{DMatrix, DVector, Matrix6, SMatrix, Vector6};

use super::contact_set::ContactSet;
use super::{QpSolver, WbcConfig, WbcError};
use crate::qp::{GoldfarbIdnani, QpProblem};

/// Preallocated buffers of the reduced QP for one number of stance feet.
#[derive(Debug, Clone)]
struct QpBuffers {
    hessian: DMatrix<f64>,
    gradient: DVector<f64>,
    eq_matrix: DMatrix<f64>,
    eq_rhs: DVector<f64>,
    ineq_matrix: DMatrix<f64>,
    ineq_rhs: DVector<f64>,
}

impl QpBuffers {
    /// The buffers for `nc` stance feet, with the friction pyramids and normal-force bounds of
    /// `config` (they do not change from tick to tick).
    fn new(nc: usize, config: &WbcConfig) -> Self {
        let nf = 3 * nc;
        let mut ineq_matrix = DMatrix::zeros(6 * nc, nf);
        let mut ineq_rhs = DVector::zeros(6 * nc);
        let mu = config.friction;
        let (fmin, fmax) = config.normal_force;
        for c in 0..nc {
            let (x, y, z) = (3 * c, 3 * c + 1, 3 * c + 2);
            let row = 6 * c;
            ineq_matrix[(row, z)] = 1.0;
            ineq_rhs[row] = fmin;
            ineq_matrix[(row + 1, z)] = -1.0;
            ineq_rhs[row + 1] = -fmax;
            for (k, (col, sign)) in [(x, 1.0), (x, -1.0), (y, 1.0), (y, -1.0)]
                .iter()
                .enumerate()
            {
                ineq_matrix[(row + 2 + k, *col)] = *sign;
                ineq_matrix[(row + 2 + k, z)] = mu;
            }
        }
        Self {
            hessian: DMatrix::zeros(nf, nf),
            gradient: DVector::zeros(nf),
            eq_matrix: DMatrix::zeros(0, nf),
            eq_rhs: DVector::zeros(0),
            ineq_matrix,
            ineq_rhs,
        }
    }
}

/// The solver and its buffers for every number of stance feet.
#[derive(Debug, Clone)]
pub(super) struct ContactQp {
    solver: GoldfarbIdnani,
    buffers: Vec<QpBuffers>,
    /// The last solve's stance-foot count and active set: the next solve's guess when the
    /// count is the same (the active friction and force bounds rarely change from one tick
    /// to the next).
    last_count: usize,
    last_active: Vec<usize>,
    #[cfg(feature = "clarabel")]
    clarabel_x: Vec<f64>,
}

impl ContactQp {
    /// Buffers for up to four stance feet, with `config`'s friction and force bounds.
    pub fn new(config: &WbcConfig) -> Self {
        Self {
            solver: GoldfarbIdnani::new(12, 24),
            buffers: (0..=4).map(|nc| QpBuffers::new(nc, config)).collect(),
            last_count: usize::MAX,
            last_active: Vec::with_capacity(24),
            #[cfg(feature = "clarabel")]
            clarabel_x: Vec::new(),
        }
    }

    /// Solves the QP for the commanded `ddq` (clipped) with `M` and `h` of this tick, then
    /// adds `δ` to the base rows of `ddq` and writes the stance forces (world frame, N) into
    /// the first `3 nc` entries of `forces`.
    pub fn solve(
        &mut self,
        config: &WbcConfig,
        mass: &DMatrix<f64>,
        nle: &DVector<f64>,
        contacts: &ContactSet,
        ddq: &mut DVector<f64>,
        forces: &mut DVector<f64>,
    ) -> Result<(), WbcError> {
        let nc = contacts.count;
        let nf = 3 * nc;
        // r = −(M_b q̈ + h_b); δ₀ = M_bb⁻¹ r; A = M_bb⁻¹ J_c,bᵀ.
        let mbb: Matrix6<f64> = mass.fixed_view::<6, 6>(0, 0).into_owned();
        let chol = mbb.cholesky().ok_or_else(|| WbcError::BadInput {
            reason: "the base block of the mass matrix is not positive definite".into(),
        })?;
        let mut r = Vector6::zeros();
        for (i, ri) in r.iter_mut().enumerate() {
            *ri = -nle[i] - (0..ddq.len()).map(|k| mass[(i, k)] * ddq[k]).sum::<f64>();
        }
        let delta0 = chol.solve(&r);
        // J_c,bᵀ (zero past the stance feet's columns), then A = M_bb⁻¹ J_c,bᵀ.
        let mut a = SMatrix::<f64, 6, 12>::zeros();
        for c in 0..nf {
            for i in 0..6 {
                a[(i, c)] = contacts.jc[(c, i)];
            }
        }
        chol.solve_mut(&mut a);
        // H = Aᵀ W A + w_f I and g = Aᵀ W δ₀, with W A by rows.
        let mut wa = a;
        for k in 0..6 {
            wa.row_mut(k).scale_mut(config.base_weights[k]);
        }
        let b = &mut self.buffers[nc];
        // Only the stance feet's columns: the upper triangle, mirrored.
        for j in 0..nf {
            for i in 0..=j {
                let h = a.column(i).dot(&wa.column(j));
                b.hessian[(i, j)] = h;
                b.hessian[(j, i)] = h;
            }
            b.hessian[(j, j)] += config.force_weight;
        }
        b.gradient.copy_from(&wa.tr_mul(&delta0).rows(0, nf));
        let f: &[f64] = if nf == 0 {
            &[]
        } else {
            let problem = QpProblem {
                hessian: &b.hessian,
                gradient: &b.gradient,
                eq_matrix: &b.eq_matrix,
                eq_rhs: &b.eq_rhs,
                ineq_matrix: &b.ineq_matrix,
                ineq_rhs: &b.ineq_rhs,
            };
            match config.qp_solver {
                QpSolver::GoldfarbIdnani => {
                    if self.last_count != nc {
                        self.last_active.clear();
                    }
                    // Forget the guess until this solve succeeds.
                    self.last_count = usize::MAX;
                    self.solver.solve_from(&problem, &self.last_active)?;
                    self.last_count = nc;
                    self.last_active.clear();
                    self.last_active.extend_from_slice(self.solver.active_set());
                    self.solver.solution()
                }
                #[cfg(feature = "clarabel")]
                QpSolver::Clarabel => {
                    crate::qp::clarabel_backend::solve(&problem, &mut self.clarabel_x)?;
                    &self.clarabel_x
                }
            }
        };
        // δ = δ₀ + A f.
        for k in 0..6 {
            let af: f64 = (0..nf).map(|c| a[(k, c)] * f[c]).sum();
            ddq[k] += delta0[k] + af;
        }
        forces.rows_mut(0, nf).copy_from_slice(&f[..nf]);
        Ok(())
    }
}
