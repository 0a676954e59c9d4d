//! `axpy` and `dot` on the short slices of the hierarchy (at most `nv` entries, usually 3–18):
//! one plain loop each, where the blocked dot product of the dynamics crate's factorisation
//! costs more in set-up than it saves.

/// `y += alpha x` (over the shorter of the two).
#[inline]
pub(super) fn axpy(alpha: f64, x: &[f64], y: &mut [f64]) {
    for (yi, xi) in y.iter_mut().zip(x) {
        *yi += alpha * xi;
    }
}

/// `a · b` in one accumulator (over the shorter of the two).
#[inline]
pub(super) fn dot(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(x, y)| x * y).sum()
}
