//! Tree-sparse factorisation `M = U D Uᵀ` of the mass matrix and solves with it, so callers
//! never form `M⁻¹`.
//!
//! `U` is unit upper-triangular with `U[i, k] ≠ 0` only where DoF `i` is an ancestor of DoF
//! `k` (the sparsity of `M` itself, so nothing fills in). With depth-first numbering the
//! descendants of a DoF are one contiguous range (`Model::dof_subtree_end`), so every inner
//! loop is a dense dot product or axpy over a slice. This is the factorisation Featherstone
//! calls LTDL (`L = Uᵀ`) and Pinocchio's `cholesky` module uses.

use crate::{Data, DynamicsError, Model};
use nalgebra::{DMatrix, DVector};

#[inline]
fn dot(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(x, y)| x * y).sum()
}

/// Dot product with four independent accumulators: the long descendant ranges of the base DoFs
/// would otherwise be one serial chain of dependent floating-point additions (the compiler may
/// not reorder a plain sum). Also the controller's dense kernel.
#[inline]
pub fn dot4(a: &[f64], b: &[f64]) -> f64 {
    let n = a.len().min(b.len());
    let (a, b) = (&a[..n], &b[..n]);
    let mut acc = [0.0f64; 4];
    let (ca, cb) = (a.chunks_exact(4), b.chunks_exact(4));
    let (ra, rb) = (ca.remainder(), cb.remainder());
    for (x, y) in ca.zip(cb) {
        acc[0] += x[0] * y[0];
        acc[1] += x[1] * y[1];
        acc[2] += x[2] * y[2];
        acc[3] += x[3] * y[3];
    }
    let tail: f64 = ra.iter().zip(rb).map(|(x, y)| x * y).sum();
    (acc[0] + acc[1]) + (acc[2] + acc[3]) + tail
}

/// Factorises `data.mass_matrix` (computed by [`super::crba::crba`]) into `U` and
/// `data.chol_d`.
pub fn decompose(model: &Model, data: &mut Data) -> Result<(), DynamicsError> {
    let n = model.nv;
    // M is symmetric, so its column-major storage is also its row-major storage.
    data.chol_u.copy_from_slice(data.mass_matrix.as_slice());
    let u = &mut data.chol_u;
    let d = data.chol_d.as_mut_slice();
    let tmp = &mut data.chol_tmp;
    for j in (0..n).rev() {
        let end = model.dof_subtree_end[j];
        let (lo, hi) = (j + 1, end);
        let mut dj = u[j * n + j];
        for k in lo..hi {
            let ujk = u[j * n + k];
            let t = ujk * d[k];
            tmp[k] = t;
            dj -= ujk * t;
        }
        if dj.is_nan() || dj <= 0.0 || dj.is_infinite() {
            return Err(DynamicsError::NotPositiveDefinite { dof: j, pivot: dj });
        }
        d[j] = dj;
        let inv = 1.0 / dj;
        let anc = &model.dof_ancestors[j];
        match hi - lo {
            // Leaves and short chains are most of a legged tree: skip the general dot product.
            0 => {
                for &i in anc {
                    u[i * n + j] *= inv;
                }
            }
            1 => {
                let t = tmp[lo];
                for &i in anc {
                    u[i * n + j] = (u[i * n + j] - u[i * n + lo] * t) * inv;
                }
            }
            _ => {
                let t = &tmp[lo..hi];
                for &i in anc {
                    let s = dot4(&u[i * n + lo..i * n + hi], t);
                    u[i * n + j] = (u[i * n + j] - s) * inv;
                }
            }
        }
    }
    Ok(())
}

/// Solves `M x = b` in place (`b` becomes `x`) with the factor of [`decompose`].
pub fn solve_in_place(model: &Model, data: &Data, b: &mut [f64]) -> Result<(), DynamicsError> {
    solve_unit_upper_in_place(model, data, b)?;
    for (x, dk) in b.iter_mut().zip(data.chol_d.iter()) {
        *x /= dk;
    }
    solve_unit_upper_transposed_in_place(model, data, b)
}

fn check_length(model: &Model, b: &[f64]) -> Result<(), DynamicsError> {
    if b.len() != model.nv {
        return Err(DynamicsError::WrongLength {
            what: "b",
            expected: model.nv,
            got: b.len(),
        });
    }
    Ok(())
}

/// Solves `U y = b` in place with the unit upper-triangular factor of [`decompose`] (the first
/// half of [`solve_in_place`]): with `D` this gives `M⁻¹ = U⁻ᵀ D⁻¹ U⁻¹` in halves, e.g. the
/// `M`-orthonormal coordinates `D^{-1/2} U⁻¹ Jᵀ` of a Jacobian. A `b` that is zero on a DoF and
/// all its descendants stays exactly zero there.
pub fn solve_unit_upper_in_place(
    model: &Model,
    data: &Data,
    b: &mut [f64],
) -> Result<(), DynamicsError> {
    check_length(model, b)?;
    let (n, u) = (model.nv, &data.chol_u);
    // From the last row up.
    for i in (0..n).rev() {
        let end = model.dof_subtree_end[i];
        if end > i + 1 {
            b[i] -= dot(&u[i * n + i + 1..i * n + end], &b[i + 1..end]);
        }
    }
    Ok(())
}

/// [`solve_unit_upper_in_place`] for a sparse `b` (a frame Jacobian's row: the base and one
/// limb): only the DoFs that are nonzero or ancestors of a nonzero are touched, each with a dot
/// product over its nonzero descendants alone. Same result; models with more than 64 DoFs take
/// the dense path.
pub fn solve_unit_upper_sparse_in_place(
    model: &Model,
    data: &Data,
    b: &mut [f64],
) -> Result<(), DynamicsError> {
    check_length(model, b)?;
    let n = model.nv;
    if n > 64 {
        return solve_unit_upper_in_place(model, data, b);
    }
    // The nonzeros and their ancestors, as a bit set.
    let mut set = 0u64;
    for (k, x) in b.iter().enumerate() {
        if *x != 0.0 && set & (1 << k) == 0 {
            set |= 1 << k;
            for &a in &model.dof_ancestors[k] {
                set |= 1 << a;
            }
        }
    }
    // The set's runs of consecutive DoFs (a frame's chain: the base and one limb).
    let mut runs = [(0usize, 0usize); 32];
    let mut count = 0;
    let mut rest = set;
    while rest != 0 {
        let first = rest.trailing_zeros() as usize;
        let len = (!(rest >> first)).trailing_zeros() as usize;
        runs[count] = (first, first + len);
        count += 1;
        rest &= !((((1u128 << len) - 1) as u64) << first);
    }
    let u = &data.chol_u;
    // From the last row up, over the set's rows; each row's dot product over the set's DoFs
    // among its descendants i+1..end, one slice per run.
    for r in (0..count).rev() {
        let (first, stop) = runs[r];
        for i in (first..stop).rev() {
            let end = model.dof_subtree_end[i];
            let mut s = 0.0;
            for &(lo, hi) in &runs[r..count] {
                let (lo, hi) = (lo.max(i + 1), hi.min(end));
                if lo < hi {
                    s += dot4(&u[i * n + lo..i * n + hi], &b[lo..hi]);
                }
            }
            b[i] -= s;
        }
    }
    Ok(())
}

/// Solves `Uᵀ x = z` in place with the factor of [`decompose`] (the last half of
/// [`solve_in_place`]).
pub fn solve_unit_upper_transposed_in_place(
    model: &Model,
    data: &Data,
    b: &mut [f64],
) -> Result<(), DynamicsError> {
    check_length(model, b)?;
    let (n, u) = (model.nv, &data.chol_u);
    // From the first row down: once x_i is final, remove it from its descendants.
    for i in 0..n {
        let end = model.dof_subtree_end[i];
        let xi = b[i];
        for (bk, uik) in b[i + 1..end].iter_mut().zip(&u[i * n + i + 1..i * n + end]) {
            *bk -= uik * xi;
        }
    }
    Ok(())
}

/// Solves `M x = b` for a vector, in place.
pub fn solve_vector(model: &Model, data: &Data, b: &mut DVector<f64>) -> Result<(), DynamicsError> {
    solve_in_place(model, data, b.as_mut_slice())
}

/// Solves `M X = B` column by column, in place (`B` has `nv` rows).
pub fn solve_matrix(model: &Model, data: &Data, b: &mut DMatrix<f64>) -> Result<(), DynamicsError> {
    if b.nrows() != model.nv {
        return Err(DynamicsError::WrongLength {
            what: "B rows",
            expected: model.nv,
            got: b.nrows(),
        });
    }
    for mut col in b.column_iter_mut() {
        solve_in_place(model, data, col.as_mut_slice())?;
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::algorithm::crba;
    use crate::sampling::random_state;
    use rand::SeedableRng;

    /// The halves give `M`-orthonormal coordinates: the columns of `Z = U⁻ᵀ D^{-1/2}` satisfy
    /// `Zᵀ M Z = I`, and `U⁻¹` keeps a right-hand side's zeros on a DoF and its subtree.
    #[test]
    fn the_half_solves_give_m_orthonormal_coordinates() {
        let model = locoman_model::assets::locoman();
        let mut data = Data::new(&model);
        let mut rng = rand::rngs::Xoshiro256PlusPlus::seed_from_u64(5);
        let (q, _, _) = random_state(&model, &mut rng);
        crba::crba(&model, &mut data, &q).unwrap();
        decompose(&model, &mut data).unwrap();
        let n = model.nv;
        let mut z = DMatrix::zeros(n, n);
        for c in 0..n {
            let mut col = vec![0.0; n];
            col[c] = 1.0 / data.chol_d[c].sqrt();
            solve_unit_upper_transposed_in_place(&model, &data, &mut col).unwrap();
            z.column_mut(c).copy_from_slice(&col);
        }
        let identity = z.transpose() * &data.mass_matrix * &z;
        assert!((identity - DMatrix::<f64>::identity(n, n)).amax() < 1e-9);
        // The sparse solve agrees with the dense one on a Jacobian-like right-hand side.
        let mut dense = vec![0.0; n];
        for k in [0, 3, 5, n - 4, n - 2] {
            dense[k] = 1.0 + k as f64;
        }
        let mut sparse = dense.clone();
        solve_unit_upper_in_place(&model, &data, &mut dense).unwrap();
        solve_unit_upper_sparse_in_place(&model, &data, &mut sparse).unwrap();
        for (d, s) in dense.iter().zip(&sparse) {
            assert!((d - s).abs() < 1e-12, "{d} vs {s}");
        }
        // A right-hand side on the last DoF alone: U⁻¹ touches only its ancestors.
        let mut b = vec![0.0; n];
        b[n - 1] = 1.0;
        solve_unit_upper_in_place(&model, &data, &mut b).unwrap();
        for (i, x) in b.iter().enumerate() {
            let ancestor = i == n - 1 || model.dof_ancestors[n - 1].contains(&i);
            assert!(ancestor || *x == 0.0, "DoF {i}: {x}");
        }
    }
}
