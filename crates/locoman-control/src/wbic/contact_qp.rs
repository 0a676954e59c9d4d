//! Stage 6 of the tick: the contact QP of Eq. 7 over the base-acceleration relaxation `δ` and
//! the stance forces `f`: minimise `½ δᵀWδ + ½ w_f |f|²` subject to the full floating-base rows
//! `M_bb δ − J_c,bᵀ f = −(M_b q̈_cmd + h_b)` (the coupling `M_bj q̈_j` included, the equality
//! exact), friction pyramids and normal-force bounds.

use nalgebra::{DMatrix, DVector};

use super::contact_set::ContactSet;
use super::{QpSolver, WbcConfig, WbcError};
use crate::qp::{GoldfarbIdnani, QpProblem};

/// Preallocated buffers of the contact QP for one number of stance feet.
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
    fn new(nc: usize) -> Self {
        let nx = 6 + 3 * nc;
        Self {
            hessian: DMatrix::zeros(nx, nx),
            gradient: DVector::zeros(nx),
            eq_matrix: DMatrix::zeros(6, nx),
            eq_rhs: DVector::zeros(6),
            ineq_matrix: DMatrix::zeros(6 * nc, nx),
            ineq_rhs: DVector::zeros(6 * nc),
        }
    }
}

/// The solver and its buffers for every number of stance feet.
#[derive(Debug, Clone)]
pub(super) struct ContactQp {
    solver: GoldfarbIdnani,
    buffers: Vec<QpBuffers>,
    #[cfg(feature = "clarabel")]
    clarabel_x: Vec<f64>,
}

impl ContactQp {
    /// Buffers for up to four stance feet.
    pub fn new() -> Self {
        Self {
            solver: GoldfarbIdnani::new(18, 36),
            buffers: (0..=4).map(QpBuffers::new).collect(),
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
        let b = &mut self.buffers[nc];
        let nx = 6 + 3 * nc;
        b.hessian.fill(0.0);
        for k in 0..6 {
            b.hessian[(k, k)] = config.base_weights[k];
        }
        for k in 6..nx {
            b.hessian[(k, k)] = config.force_weight;
        }
        b.eq_matrix
            .view_mut((0, 0), (6, 6))
            .copy_from(&mass.view((0, 0), (6, 6)));
        for r in 0..6 {
            for c in 0..3 * nc {
                b.eq_matrix[(r, 6 + c)] = -contacts.jc[(c, r)];
            }
        }
        b.eq_rhs.gemv(-1.0, &mass.rows(0, 6), ddq, 0.0);
        b.eq_rhs -= &nle.rows(0, 6);
        let mu = config.friction;
        let (fmin, fmax) = config.normal_force;
        b.ineq_matrix.fill(0.0);
        for c in 0..nc {
            let (x, y, z) = (6 + 3 * c, 7 + 3 * c, 8 + 3 * c);
            let r = 6 * c;
            b.ineq_matrix[(r, z)] = 1.0;
            b.ineq_rhs[r] = fmin;
            b.ineq_matrix[(r + 1, z)] = -1.0;
            b.ineq_rhs[r + 1] = -fmax;
            for (k, (col, sign)) in [(x, 1.0), (x, -1.0), (y, 1.0), (y, -1.0)]
                .iter()
                .enumerate()
            {
                b.ineq_matrix[(r + 2 + k, *col)] = *sign;
                b.ineq_matrix[(r + 2 + k, z)] = mu;
                b.ineq_rhs[r + 2 + k] = 0.0;
            }
        }
        let problem = QpProblem {
            hessian: &b.hessian,
            gradient: &b.gradient,
            eq_matrix: &b.eq_matrix,
            eq_rhs: &b.eq_rhs,
            ineq_matrix: &b.ineq_matrix,
            ineq_rhs: &b.ineq_rhs,
        };
        let sol: &[f64] = match config.qp_solver {
            QpSolver::GoldfarbIdnani => self.solver.solve(&problem)?,
            #[cfg(feature = "clarabel")]
            QpSolver::Clarabel => {
                crate::qp::clarabel_backend::solve(&problem, &mut self.clarabel_x)?;
                &self.clarabel_x
            }
        };
        for (a, s) in ddq.iter_mut().zip(&sol[..6]) {
            *a += s;
        }
        forces
            .rows_mut(0, 3 * nc)
            .copy_from_slice(&sol[6..6 + 3 * nc]);
        Ok(())
    }
}
