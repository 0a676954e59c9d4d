//! The pseudo-inverses of the task hierarchy, allocation-free, through the small Gram matrix
//! of a task's rows: [`Whitener`] factors `G = J Jᵀ` (or `J M⁻¹ Jᵀ` in `M`-orthonormal
//! coordinates) so that `J⁺ = Jᵀ G⁺` is applied without being formed.
//!
//! `G⁺` comes from the Cholesky factor when no eigenvalue falls under the threshold, else from
//! the eigen-decomposition (cyclic Jacobi, written here because it runs on preallocated
//! buffers; nalgebra's SVD allocates). The eigenvalues of `J Jᵀ` are the squared singular
//! values of `J`, so this is the SVD pseudo-inverse with singular values below
//! `PINV_TOLERANCE · max(1, σ_max)` treated as zero (an absolute floor of 1e-6 for Jacobians in
//! metres and radians, relative for large ones); the dynamically consistent inverse applies
//! the threshold to the eigenvalues of `J M⁻¹ Jᵀ` themselves, so rank-deficient tasks do not
//! blow up.

use super::short_vectors::dot;
use nalgebra::{DMatrix, DVector};

/// Singular-value threshold of the pseudo-inverses (see the module doc).
pub const PINV_TOLERANCE: f64 = 1e-6;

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

/// Reference Moore–Penrose pseudo-inverse (allocates; for tests), same threshold, by
/// nalgebra's symmetric eigen-decomposition of the smaller Gram matrix: `A⁺ = Aᵀ (A Aᵀ)⁺` for a
/// wide `A`, `(Aᵀ A)⁺ Aᵀ` for a tall one, eigenvalues `σ²` at or under `tol²` dropped. Not
/// nalgebra's SVD: in 0.35 it mis-factors exactly rank-deficient matrices (a 2 × 24 matrix of
/// rank 1 came back 2.2 off its recomposition, and its transpose's pseudo-inverse 0.05 off).
pub fn pinv(a: &DMatrix<f64>) -> DMatrix<f64> {
    let wide = a.nrows() <= a.ncols();
    let gram = if wide {
        a * a.transpose()
    } else {
        a.transpose() * a
    };
    let eigen = nalgebra::SymmetricEigen::new(gram);
    let lmax = eigen.eigenvalues.iter().fold(0.0f64, |m, l| m.max(*l));
    let tol = PINV_TOLERANCE * lmax.max(0.0).sqrt().max(1.0);
    let mut inverse = DMatrix::zeros(eigen.eigenvalues.len(), eigen.eigenvalues.len());
    for (k, l) in eigen.eigenvalues.iter().enumerate() {
        if *l > tol * tol {
            let v = eigen.eigenvectors.column(k);
            inverse += (v * v.transpose()) / *l;
        }
    }
    if wide {
        a.transpose() * inverse
    } else {
        inverse * a.transpose()
    }
}

/// The eigenvalue of a Gram matrix at or under which [`Whitener::factor`] cuts, for a largest
/// eigenvalue `lmax` (or a bound over it, such as the trace); `squared_singular`: the
/// eigenvalues are squared singular values (the kinematic pseudo-inverse), else the threshold
/// applies to them directly (the dynamically consistent one).
pub(super) fn eigenvalue_cut(lmax: f64, squared_singular: bool) -> f64 {
    if squared_singular {
        let tol = PINV_TOLERANCE * lmax.max(0.0).sqrt().max(1.0);
        tol * tol
    } else {
        PINV_TOLERANCE * lmax.max(1.0)
    }
}

/// The whitener's fast-path test: a Gram matrix of trace `trace` whose Cholesky factor's
/// inverse has `‖L⁻¹‖_F² = inverse_norm2` keeps every eigenvalue. `‖G⁻¹‖_F = ‖L⁻ᵀ L⁻¹‖_F ≤
/// ‖L⁻¹‖_F²`, so `1 / ‖L⁻¹‖_F² ≤ λ_min`: when it clears the cut for the trace (≥ `λ_max`), no
/// eigenvalue is cut (a bound within `√k` of the one from `‖G⁻¹‖_F` itself). The stacked
/// solve certifies each level by the same test (`stacked.rs`).
pub(super) fn keeps_every_eigenvalue(
    trace: f64,
    inverse_norm2: f64,
    squared_singular: bool,
) -> bool {
    inverse_norm2.is_finite() && 1.0 / inverse_norm2 > eigenvalue_cut(trace, squared_singular)
}

/// Scratch space and result of [`Whitener::factor`] for Gram matrices up to `k_max × k_max`.
///
/// For a symmetric positive semi-definite `G` (a Gram matrix `J Jᵀ`) it finds `T` (`r × k`)
/// with `Tᵀ T = G⁺`, thresholded exactly as the pseudo-inverses above: then
/// `W = Jᵀ Tᵀ` (`n × r`) is an orthonormal basis of `J`'s row space, `W Wᵀ = J⁺ J`, and
/// `J⁺ t = W (T t)`. Fast path: the Cholesky factor `G = L Lᵀ`, `T = L⁻¹`, when
/// `1 / ‖L⁻¹‖_F²` (a lower bound of the smallest eigenvalue) clears the threshold, so no
/// eigenvalue is cut; otherwise the eigen-decomposition `G = V Λ Vᵀ` and
/// `T = Λ_r^{-1/2} V_rᵀ` over the eigenvalues kept.
#[derive(Debug, Clone)]
pub(super) struct Whitener {
    /// `G`, column-major `k_max × k_max`; overwritten by the factorisation.
    pub gram: DMatrix<f64>,
    /// `T`, row `c` at `t[(c, ..)]`, `k_max × k_max`; [`Whitener::factor`] says how many rows.
    pub t: DMatrix<f64>,
    l: DMatrix<f64>,
    vecs: DMatrix<f64>,
    values: DVector<f64>,
}

impl Whitener {
    /// Buffers for Gram matrices up to `k_max × k_max`.
    pub fn new(k_max: usize) -> Self {
        Self {
            gram: DMatrix::zeros(k_max, k_max),
            t: DMatrix::zeros(k_max, k_max),
            l: DMatrix::zeros(k_max, k_max),
            vecs: DMatrix::zeros(k_max, k_max),
            values: DVector::zeros(k_max),
        }
    }

    /// Factors the `k × k` block of `gram` (see the type's doc); `squared_singular`: its
    /// eigenvalues are squared singular values of `J` (the kinematic pseudo-inverse), else the
    /// threshold applies to the eigenvalues themselves (the dynamically consistent one).
    /// Returns the rank kept.
    pub fn factor(&mut self, k: usize, squared_singular: bool) -> usize {
        let trace = (0..k).map(|i| self.gram[(i, i)]).sum::<f64>(); // ≥ λ_max
        if self.cholesky_inverse(k) {
            // T = L⁻¹.
            let t = self.t.as_slice();
            let rows = self.t.nrows();
            let mut frob2 = 0.0;
            for c in 0..k {
                frob2 += t[c * rows + c..c * rows + k]
                    .iter()
                    .map(|x| x * x)
                    .sum::<f64>();
            }
            if keeps_every_eigenvalue(trace, frob2, squared_singular) {
                return k;
            }
        }
        symmetric_eigen(&mut self.gram, k, &mut self.vecs, &mut self.values);
        let lmax = (0..k).fold(0.0f64, |m, i| m.max(self.values[i]));
        let cut = eigenvalue_cut(lmax, squared_singular);
        let mut r = 0;
        for e in 0..k {
            let l = self.values[e];
            if l > cut {
                let s = 1.0 / l.sqrt();
                for a in 0..k {
                    self.t[(r, a)] = self.vecs[(a, e)] * s;
                }
                r += 1;
            }
        }
        r
    }

    /// `G = L Lᵀ` and `T = L⁻¹` (lower triangular, zero above); false if a pivot is not
    /// positive. `L` is kept row by row and `T` column by column, so both inner loops are dot
    /// products over contiguous slices.
    fn cholesky_inverse(&mut self, k: usize) -> bool {
        // The hierarchy's levels are mostly 3 or 6 rows: fixed sizes unroll.
        match k {
            1 => return self.cholesky_inverse_fixed::<1>(),
            2 => return self.cholesky_inverse_fixed::<2>(),
            3 => return self.cholesky_inverse_fixed::<3>(),
            4 => return self.cholesky_inverse_fixed::<4>(),
            5 => return self.cholesky_inverse_fixed::<5>(),
            6 => return self.cholesky_inverse_fixed::<6>(),
            _ => {}
        }
        let km = self.gram.nrows();
        let (a, l) = (self.gram.as_slice(), self.l.as_mut_slice());
        // 1 / L[i, i]: a multiplication in the inner loops instead of a division.
        let inv = self.values.as_mut_slice();
        for i in 0..k {
            for j in 0..=i {
                // l[i * km + t]: row i of L.
                let s = a[j * km + i] - dot(&l[i * km..i * km + j], &l[j * km..j * km + j]);
                if i == j {
                    if s.is_nan() || s <= 0.0 {
                        return false;
                    }
                    let d = s.sqrt();
                    l[i * km + i] = d;
                    inv[i] = 1.0 / d;
                } else {
                    l[i * km + j] = s * inv[j];
                }
            }
        }
        // L⁻¹ column by column (t[c * km + i] = T[i, c]): L x = e_c.
        let t = self.t.as_mut_slice();
        for c in 0..k {
            let col = &mut t[c * km..(c + 1) * km];
            col[..c].fill(0.0);
            col[c] = inv[c];
            for i in c + 1..k {
                col[i] = -dot(&l[i * km + c..i * km + i], &col[c..i]) * inv[i];
            }
        }
        true
    }

    /// [`Self::cholesky_inverse`] for `K × K`, on arrays (the same operations in the same
    /// order).
    fn cholesky_inverse_fixed<const K: usize>(&mut self) -> bool {
        let mut l = [[0.0f64; K]; K];
        let mut inv = [0.0f64; K];
        for i in 0..K {
            for j in 0..=i {
                let s = self.gram[(i, j)] - dot(&l[i][..j], &l[j][..j]);
                if i == j {
                    if s.is_nan() || s <= 0.0 {
                        return false;
                    }
                    let d = s.sqrt();
                    l[i][i] = d;
                    inv[i] = 1.0 / d;
                } else {
                    l[i][j] = s * inv[j];
                }
            }
        }
        for c in 0..K {
            let mut col = [0.0f64; K];
            col[c] = inv[c];
            for i in c + 1..K {
                col[i] = -dot(&l[i][c..i], &col[c..i]) * inv[i];
            }
            for (i, v) in col.iter().enumerate() {
                self.t[(i, c)] = *v;
            }
        }
        true
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    /// `Jᵀ Tᵀ T` (= `J⁺` by the whitener) and `W = Jᵀ Tᵀ`.
    fn whitened_pinv(j: &DMatrix<f64>) -> (DMatrix<f64>, DMatrix<f64>) {
        let k = j.nrows();
        let mut w = Whitener::new(k);
        w.gram
            .view_mut((0, 0), (k, k))
            .copy_from(&(j * j.transpose()));
        let r = w.factor(k, true);
        let t = w.t.view((0, 0), (r, k)).into_owned();
        let basis = j.transpose() * t.transpose();
        (&basis * &t, basis)
    }

    proptest! {
        /// Against the reference pseudo-inverse, full-rank and with repeated rows (rank deficient): the same
        /// pseudo-inverse, and an orthonormal basis of the row space.
        #[test]
        fn the_whitener_gives_the_svd_pseudo_inverse(
            entries in proptest::collection::vec(-1.0f64..1.0, 6 * 24),
            k in 1usize..=6,
            repeat in any::<bool>(),
        ) {
            let mut j = DMatrix::from_row_slice(6, 24, &entries).rows(0, k).into_owned();
            if repeat && k > 1 {
                let first = j.row(0).into_owned();
                j.row_mut(k - 1).copy_from(&(first * 2.0));
            }
            let (p, basis) = whitened_pinv(&j);
            let reference = pinv(&j);
            // Relative to the pseudo-inverse's size (near-singular draws make it large).
            let error = (&p - &reference).amax() / reference.amax().max(1.0);
            prop_assert!(error < 1e-9, "{error} (entries up to {})", reference.amax());
            let gram = basis.transpose() * &basis;
            let identity = DMatrix::<f64>::identity(gram.nrows(), gram.ncols());
            prop_assert!((gram - identity).amax() < 1e-9);
            // The rank the SVD sees with the same threshold (singular values from the
            // eigenvalues of J Jᵀ; see `pinv` on nalgebra's SVD).
            let values = nalgebra::SymmetricEigen::new(&j * j.transpose()).eigenvalues;
            let lmax = values.max();
            let tol = PINV_TOLERANCE * lmax.max(0.0).sqrt().max(1.0);
            let rank = values.iter().filter(|l| **l > tol * tol).count();
            prop_assert_eq!(basis.ncols(), rank);
        }
    }
}
