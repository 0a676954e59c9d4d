//! Tree-sparse factorisation `M = Lᵀ D L` of the mass matrix (Featherstone's LTDL) and solves
//! with it, so callers never form `M⁻¹`.
//!
//! `L` is unit lower-triangular and has non-zeros only where a DoF is an ancestor of another
//! (`Model::dof_parent`), so the factorisation costs far less than a dense Cholesky on a
//! branched tree, and it fills no entry outside the sparsity of `M`.

use crate::{Data, DynamicsError, Model};
use nalgebra::{DMatrix, DVector};

/// Factorises `data.mass_matrix` (computed by [`super::crba::crba`]) into `data.chol_l` and
/// `data.chol_d`.
pub fn decompose(model: &Model, data: &mut Data) -> Result<(), DynamicsError> {
    let n = model.nv;
    let h = &mut data.chol_l;
    h.copy_from(&data.mass_matrix);
    for k in (0..n).rev() {
        let dk = h[(k, k)];
        if !(dk > 0.0) || !dk.is_finite() {
            return Err(DynamicsError::NotPositiveDefinite { dof: k, pivot: dk });
        }
        let mut i = model.dof_parent[k];
        while let Some(ii) = i {
            let a = h[(k, ii)] / dk;
            let mut j = Some(ii);
            while let Some(jj) = j {
                h[(ii, jj)] -= a * h[(k, jj)];
                j = model.dof_parent[jj];
            }
            h[(k, ii)] = a;
            i = model.dof_parent[ii];
        }
    }
    for k in 0..n {
        data.chol_d[k] = h[(k, k)];
        h[(k, k)] = 1.0;
    }
    Ok(())
}

/// Solves `M x = b` in place (`b` becomes `x`) with the factor of [`decompose`].
pub fn solve_in_place(model: &Model, data: &Data, b: &mut [f64]) -> Result<(), DynamicsError> {
    if b.len() != model.nv {
        return Err(DynamicsError::WrongLength {
            what: "b",
            expected: model.nv,
            got: b.len(),
        });
    }
    let l = &data.chol_l;
    let n = model.nv;
    // Lᵀ y = b: L is lower, so Lᵀ is upper; solve from the last row up.
    for k in (0..n).rev() {
        let yk = b[k];
        let mut i = model.dof_parent[k];
        while let Some(ii) = i {
            b[ii] -= l[(k, ii)] * yk;
            i = model.dof_parent[ii];
        }
    }
    for k in 0..n {
        b[k] /= data.chol_d[k];
    }
    // L x = z: forward.
    for k in 0..n {
        let mut s = b[k];
        let mut i = model.dof_parent[k];
        while let Some(ii) = i {
            s -= l[(k, ii)] * b[ii];
            i = model.dof_parent[ii];
        }
        b[k] = s;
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
