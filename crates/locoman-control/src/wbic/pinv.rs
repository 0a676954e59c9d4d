//! Pseudo-inverses used by the task hierarchy.
//!
//! * [`pinv`]: Moore–Penrose inverse by SVD; singular values below
//!   `PINV_TOLERANCE · max(1, σ_max)` count as zero (an absolute floor of 1e-6 for well-scaled
//!   Jacobians of metres and radians, relative for large ones).
//! * [`dynamically_consistent_pinv`]: `J̄ = M⁻¹ Jᵀ (J M⁻¹ Jᵀ)⁺`, with `M⁻¹ Jᵀ` from the
//!   tree-sparse factor of `M` (never an explicit inverse) and the small `Λ⁻¹ = J M⁻¹ Jᵀ`
//!   inverted by [`pinv`], so rank-deficient tasks do not blow up.

use locoman_dynamics::algorithm::cholesky;
use locoman_dynamics::Data;
use locoman_model::Model;
use nalgebra::DMatrix;

/// Relative/absolute singular-value threshold of [`pinv`].
pub const PINV_TOLERANCE: f64 = 1e-6;

/// Moore–Penrose pseudo-inverse of `a` (k × n → n × k).
pub fn pinv(a: &DMatrix<f64>) -> DMatrix<f64> {
    let svd = a.clone().svd(true, true);
    let smax = svd.singular_values.iter().fold(0.0f64, |m, s| m.max(*s));
    let tol = PINV_TOLERANCE * smax.max(1.0);
    let u = svd.u.as_ref().expect("computed");
    let vt = svd.v_t.as_ref().expect("computed");
    let mut out = DMatrix::zeros(a.ncols(), a.nrows());
    for (k, s) in svd.singular_values.iter().enumerate() {
        if *s > tol {
            out += (vt.row(k).transpose() / *s) * u.column(k).transpose();
        }
    }
    out
}

/// `J̄ = M⁻¹ Jᵀ (J M⁻¹ Jᵀ)⁺` with `M` already factorised in `data` (`cholesky::decompose`).
pub fn dynamically_consistent_pinv(model: &Model, data: &Data, j: &DMatrix<f64>) -> DMatrix<f64> {
    let mut minv_jt = j.transpose();
    cholesky::solve_matrix(model, data, &mut minv_jt).expect("sizes agree");
    let lambda_inv = j * &minv_jt;
    minv_jt * pinv(&lambda_inv)
}
