//! `C ← α A B + β C` for the controller's small dynamic matrices (≤ 24 × 24), written here
//! because nalgebra's dynamic `gemm` goes through `matrixmultiply`, which allocates packing
//! buffers on every call; the control tick must not allocate.

use nalgebra::{Dim, Matrix, Storage, StorageMut, U1};

/// `c ← alpha · a · b + beta · c` (`a`: m × k, `b`: k × n, `c`: m × n).
pub fn gemm<R1, C1, R2, C2, R3, C3, SA, SB, SC>(
    c: &mut Matrix<f64, R3, C3, SC>,
    alpha: f64,
    a: &Matrix<f64, R1, C1, SA>,
    b: &Matrix<f64, R2, C2, SB>,
    beta: f64,
) where
    R1: Dim,
    C1: Dim,
    R2: Dim,
    C2: Dim,
    R3: Dim,
    C3: Dim,
    SA: Storage<f64, R1, C1, RStride = U1>,
    SB: Storage<f64, R2, C2>,
    SC: StorageMut<f64, R3, C3, RStride = U1>,
{
    let (m, k) = a.shape();
    let n = b.ncols();
    debug_assert_eq!(b.nrows(), k);
    debug_assert_eq!(c.shape(), (m, n));
    // Task Jacobians have many all-zero columns (joints that do not move the frame): skip them.
    let mut nonzero = [true; 64];
    if k <= 64 {
        for (p, flag) in nonzero.iter_mut().enumerate().take(k) {
            *flag = (0..m).any(|i| a[(i, p)] != 0.0);
        }
    }
    for j in 0..n {
        let mut cj = c.column_mut(j);
        let cj = cj.as_mut_slice();
        if beta != 1.0 {
            cj.iter_mut().for_each(|x| *x *= beta);
        }
        for p in 0..k {
            if k <= 64 && !nonzero[p] {
                continue;
            }
            let bpj = alpha * b[(p, j)];
            if bpj == 0.0 {
                continue;
            }
            let ap = a.column(p);
            for (ci, ai) in cj.iter_mut().zip(ap.as_slice()) {
                *ci += ai * bpj;
            }
        }
    }
}

/// `c ← alpha · aᵀ · b + beta · c` (`a`: k × m, `b`: k × n, `c`: m × n).
pub fn gemm_tr<R1, C1, R2, C2, R3, C3, SA, SB, SC>(
    c: &mut Matrix<f64, R3, C3, SC>,
    alpha: f64,
    a: &Matrix<f64, R1, C1, SA>,
    b: &Matrix<f64, R2, C2, SB>,
    beta: f64,
) where
    R1: Dim,
    C1: Dim,
    R2: Dim,
    C2: Dim,
    R3: Dim,
    C3: Dim,
    SA: Storage<f64, R1, C1>,
    SB: Storage<f64, R2, C2>,
    SC: StorageMut<f64, R3, C3>,
{
    let (k, m) = a.shape();
    let n = b.ncols();
    for j in 0..n {
        for i in 0..m {
            let mut s = 0.0;
            for p in 0..k {
                s += a[(p, i)] * b[(p, j)];
            }
            c[(i, j)] = beta * c[(i, j)] + alpha * s;
        }
    }
}
