//! Pseudo-inverses used by the task hierarchy, allocation-free.
//!
//! `J⁺ = Jᵀ (J Jᵀ)⁺`, with `(J Jᵀ)⁺` from the eigen-decomposition of the small Gram matrix
//! (cyclic Jacobi, written here because it runs on preallocated buffers; nalgebra's SVD
//! allocates). The eigenvalues of `J Jᵀ` are the squared singular values of `J`, so this is the
//! SVD pseudo-inverse with singular values below `PINV_TOLERANCE · max(1, σ_max)` treated as
//! zero (an absolute floor of 1e-6 for Jacobians in metres and radians, relative for large ones).
//!
//! The dynamically consistent inverse `J̄ = M⁻¹ Jᵀ (J M⁻¹ Jᵀ)⁺` gets `M⁻¹ Jᵀ` from the
//! tree-sparse factor of `M` (never an explicit inverse) and inverts the small `J M⁻¹ Jᵀ` the same
//! way, so rank-deficient tasks do not blow up.

use super::small_gemm::{gemm, gemm_tr};
use locoman_dynamics::algorithm::cholesky;
use locoman_dynamics::Data;
use locoman_model::Model;
use nalgebra::{DMatrix, DVector};

/// Singular-value threshold of the pseudo-inverses (see the module doc).
pub const PINV_TOLERANCE: f64 = 1e-6;

/// Scratch space for pseudo-inverses of matrices with up to `k_max` rows and `n` columns.
#[derive(Debug, Clone)]
pub struct PinvWorkspace {
    gram: DMatrix<f64>,
    vecs: DMatrix<f64>,
    inv: DMatrix<f64>,
    tmp: DMatrix<f64>,
    values: DVector<f64>,
    /// `M⁻¹ Jᵀ`, n × k_max.
    minv_jt: DMatrix<f64>,
}

impl PinvWorkspace {
    /// Buffers for up to `k_max` rows of `n` columns.
    pub fn new(k_max: usize, n: usize) -> Self {
        Self {
            gram: DMatrix::zeros(k_max, k_max),
            vecs: DMatrix::zeros(k_max, k_max),
            inv: DMatrix::zeros(k_max, k_max),
            tmp: DMatrix::zeros(n, k_max),
            values: DVector::zeros(k_max),
            minv_jt: DMatrix::zeros(n, k_max),
        }
    }
}

/// Eigen-decomposition of the symmetric `k × k` top-left block of `a` by cyclic Jacobi
/// rotations: eigenvalues into `values`, eigenvectors into the columns of `vecs`. `a` is
/// overwritten.
fn symmetric_eigen(
    a: &mut DMatrix<f64>,
    k: usize,
    vecs: &mut DMatrix<f64>,
    values: &mut DVector<f64>,
) {
    for i in 0..k {
        for j in 0..k {
            vecs[(i, j)] = if i == j { 1.0 } else { 0.0 };
        }
    }
    let norm: f64 = (0..k)
        .flat_map(|i| (0..k).map(move |j| (i, j)))
        .map(|(i, j)| a[(i, j)] * a[(i, j)])
        .sum::<f64>()
        .sqrt();
    for _sweep in 0..50 {
        let off: f64 = (0..k)
            .flat_map(|i| (i + 1..k).map(move |j| (i, j)))
            .map(|(i, j)| a[(i, j)] * a[(i, j)])
            .sum::<f64>();
        if off.sqrt() <= 1e-15 * norm.max(f64::MIN_POSITIVE) {
            break;
        }
        for p in 0..k {
            for q in p + 1..k {
                let apq = a[(p, q)];
                if apq.abs() <= f64::MIN_POSITIVE {
                    continue;
                }
                let theta = (a[(q, q)] - a[(p, p)]) / (2.0 * apq);
                let t = theta.signum() / (theta.abs() + (theta * theta + 1.0).sqrt());
                let t = if theta == 0.0 { 1.0 } else { t };
                let c = 1.0 / (t * t + 1.0).sqrt();
                let s = t * c;
                for r in 0..k {
                    let (arp, arq) = (a[(r, p)], a[(r, q)]);
                    a[(r, p)] = c * arp - s * arq;
                    a[(r, q)] = s * arp + c * arq;
                }
                for r in 0..k {
                    let (apr, aqr) = (a[(p, r)], a[(q, r)]);
                    a[(p, r)] = c * apr - s * aqr;
                    a[(q, r)] = s * apr + c * aqr;
                }
                for r in 0..k {
                    let (vrp, vrq) = (vecs[(r, p)], vecs[(r, q)]);
                    vecs[(r, p)] = c * vrp - s * vrq;
                    vecs[(r, q)] = s * vrp + c * vrq;
                }
            }
        }
    }
    for i in 0..k {
        values[i] = a[(i, i)];
    }
}

/// Inverse of the symmetric positive definite `k × k` block of `ws.gram` into `ws.inv` by
/// Cholesky; `None` if a pivot is not positive. Returns the Frobenius norm of the inverse.
fn spd_inverse(ws: &mut PinvWorkspace, k: usize) -> Option<f64> {
    // L (lower) into `vecs`.
    let (a, l) = (&ws.gram, &mut ws.vecs);
    for i in 0..k {
        for j in 0..=i {
            let mut s = a[(i, j)];
            for t in 0..j {
                s -= l[(i, t)] * l[(j, t)];
            }
            if i == j {
                if s.is_nan() || s <= 0.0 {
                    return None;
                }
                l[(i, i)] = s.sqrt();
            } else {
                l[(i, j)] = s / l[(j, j)];
            }
        }
    }
    // inv = L⁻ᵀ L⁻¹, column by column: solve L y = e_c, then Lᵀ x = y.
    let mut frob = 0.0;
    for c in 0..k {
        for i in 0..k {
            let mut s = if i == c { 1.0 } else { 0.0 };
            for t in 0..i {
                s -= l[(i, t)] * ws.values[t];
            }
            ws.values[i] = s / l[(i, i)];
        }
        for i in (0..k).rev() {
            let mut s = ws.values[i];
            for t in i + 1..k {
                s -= l[(t, i)] * ws.inv[(t, c)];
            }
            let x = s / l[(i, i)];
            ws.inv[(i, c)] = x;
            frob += x * x;
        }
    }
    Some(frob.sqrt())
}

/// `ws.inv = (sym)⁺` for the symmetric positive semi-definite `k × k` block in `ws.gram`, with
/// eigenvalues below the threshold treated as zero. Fast path: when the Cholesky inverse exists
/// and `1 / ‖A⁻¹‖_F` (a lower bound of the smallest eigenvalue) clears the threshold, no
/// eigenvalue is cut and the inverse *is* the pseudo-inverse; otherwise the eigen-decomposition
/// decides.
fn psd_pinv(ws: &mut PinvWorkspace, k: usize, squared_singular: bool) {
    let lmax_bound = (0..k).map(|i| ws.gram[(i, i)]).sum::<f64>(); // trace ≥ λ_max
    let smax_bound = if squared_singular {
        lmax_bound.max(0.0).sqrt()
    } else {
        lmax_bound
    };
    let tol_fast = PINV_TOLERANCE * smax_bound.max(1.0);
    let cut_fast = if squared_singular {
        tol_fast * tol_fast
    } else {
        tol_fast
    };
    if let Some(frob) = spd_inverse(ws, k) {
        if frob.is_finite() && 1.0 / frob > cut_fast {
            return;
        }
    }
    symmetric_eigen(&mut ws.gram, k, &mut ws.vecs, &mut ws.values);
    let lmax = (0..k).fold(0.0f64, |m, i| m.max(ws.values[i]));
    // For a Gram matrix the eigenvalues are σ²: compare σ with the threshold.
    let smax = if squared_singular {
        lmax.max(0.0).sqrt()
    } else {
        lmax
    };
    let tol = PINV_TOLERANCE * smax.max(1.0);
    let cut = if squared_singular { tol * tol } else { tol };
    for i in 0..k {
        for j in 0..k {
            let mut s = 0.0;
            for e in 0..k {
                let l = ws.values[e];
                if l > cut {
                    s += ws.vecs[(i, e)] * ws.vecs[(j, e)] / l;
                }
            }
            ws.inv[(i, j)] = s;
        }
    }
}

/// `out (n × k) = J⁺` for the first `k` rows of `j` (k × n or taller).
pub fn pinv_into(j: &DMatrix<f64>, k: usize, ws: &mut PinvWorkspace, out: &mut DMatrix<f64>) {
    let n = j.ncols();
    let jk = j.rows(0, k);
    // Gram matrix J Jᵀ (symmetric: the upper triangle, mirrored).
    for r in 0..k {
        for c in r..k {
            let v = jk.row(r).dot(&jk.row(c));
            ws.gram[(r, c)] = v;
            ws.gram[(c, r)] = v;
        }
    }
    psd_pinv(ws, k, true);
    gemm_tr(
        &mut out.view_mut((0, 0), (n, k)),
        1.0,
        &jk,
        &ws.inv.view((0, 0), (k, k)),
        0.0,
    );
}

/// `out (n × k) = J̄ = M⁻¹ Jᵀ (J M⁻¹ Jᵀ)⁺` for the first `k` rows of `j`, with `M` already
/// factorised in `data`.
pub fn dynamically_consistent_pinv_into(
    model: &Model,
    data: &Data,
    j: &DMatrix<f64>,
    k: usize,
    ws: &mut PinvWorkspace,
    out: &mut DMatrix<f64>,
) {
    let n = j.ncols();
    for c in 0..k {
        for r in 0..n {
            ws.minv_jt[(r, c)] = j[(c, r)];
        }
        let col = &mut ws.minv_jt.as_mut_slice()[c * n..(c + 1) * n];
        cholesky::solve_in_place(model, data, col).expect("sizes agree");
    }
    let jk = j.rows(0, k);
    gemm(
        &mut ws.gram.view_mut((0, 0), (k, k)),
        1.0,
        &jk,
        &ws.minv_jt.columns(0, k),
        0.0,
    );
    // Symmetrise against round-off before the eigen-decomposition.
    for r in 0..k {
        for c in r + 1..k {
            let m = 0.5 * (ws.gram[(r, c)] + ws.gram[(c, r)]);
            ws.gram[(r, c)] = m;
            ws.gram[(c, r)] = m;
        }
    }
    psd_pinv(ws, k, false);
    gemm(
        &mut out.view_mut((0, 0), (n, k)),
        1.0,
        &ws.minv_jt.columns(0, k),
        &ws.inv.view((0, 0), (k, k)),
        0.0,
    );
    let _ = &ws.tmp;
}

/// Reference Moore–Penrose pseudo-inverse by nalgebra's SVD (allocates; for tests), same
/// threshold.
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
