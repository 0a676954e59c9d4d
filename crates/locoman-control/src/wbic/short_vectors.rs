//! `axpy` and `dot` on the short slices of the hierarchy (at most `nv` entries, usually 3–18):
//! one plain loop each, where the blocked dot product of the dynamics crate's factorisation
//! costs more in set-up than it saves; and the same over a [`Support`], the set of
//! coordinates where a row may be nonzero.

/// `y += alpha x` (over the shorter of the two).
#[inline]
pub(super) fn axpy(alpha: f64, x: &[f64], y: &mut [f64]) {
    for (yi, xi) in y.iter_mut().zip(x) {
        *yi += alpha * xi;
    }
}

/// [`axpy`] on the first `lead` entries, unrolled where `lead` is the base's six
/// coordinates (the structured null space's leading block).
#[inline]
pub(super) fn axpy_lead(alpha: f64, x: &[f64], y: &mut [f64], lead: usize) {
    if lead == 6 {
        let (x, y): (&[f64; 6], &mut [f64; 6]) = (
            x[..6].try_into().expect("six entries"),
            (&mut y[..6]).try_into().expect("six entries"),
        );
        for (yi, xi) in y.iter_mut().zip(x) {
            *yi += alpha * xi;
        }
    } else {
        axpy(alpha, &x[..lead], &mut y[..lead]);
    }
}

/// [`dot`] on the first `lead` entries, unrolled where `lead` is six (see [`axpy_lead`]).
#[inline(always)]
pub(super) fn dot_lead(a: &[f64], b: &[f64], lead: usize) -> f64 {
    if lead == 6 {
        let (a, b): (&[f64; 6], &[f64; 6]) = (
            a[..6].try_into().expect("six entries"),
            b[..6].try_into().expect("six entries"),
        );
        a.iter().zip(b).map(|(x, y)| x * y).sum()
    } else {
        dot(&a[..lead], &b[..lead])
    }
}

/// `a · b` in one accumulator (over the shorter of the two).
#[inline]
pub(super) fn dot(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(x, y)| x * y).sum()
}

/// A set of coordinates: bit `i` for coordinate `i`. Past 64 coordinates every set is
/// "all" ([`ALL`]) and the products are dense.
pub(super) type Support = u64;
pub(super) const ALL: Support = u64::MAX;

/// The smallest range `[start, end)` that holds a support, clipped to `n` coordinates (a
/// frame's row after the base's coordinates have dropped out is one limb: one stretch; the
/// few zeros a range may hold cost less than walking the stretches).
#[inline(always)]
pub(super) fn span(support: Support, n: usize) -> (usize, usize) {
    if support == 0 {
        (0, 0)
    } else if support == ALL || n > 64 {
        (0, n)
    } else {
        let start = support.trailing_zeros() as usize;
        let end = 64 - support.leading_zeros() as usize;
        (start.min(n), end.min(n))
    }
}

/// The first six coordinates (the base's, in the contact null space's coordinates).
const LEAD6: Support = 0b11_1111;

/// `a · b` over `support`. A support that holds the first six coordinates and more (a task
/// row on the base and a limb) takes them apart, unrolled, and the span of the rest.
#[inline(always)]
pub(super) fn dot_on(a: &[f64], b: &[f64], support: Support, n: usize) -> f64 {
    if support & LEAD6 == LEAD6 && support != ALL && (6..=64).contains(&n) {
        let (s, e) = span(support & !LEAD6, n);
        dot_lead(a, b, 6) + dot(&a[s..e], &b[s..e])
    } else {
        let (s, e) = span(support, n);
        dot(&a[s..e], &b[s..e])
    }
}

/// `y += alpha x` over `support`.
#[inline]
pub(super) fn axpy_on(alpha: f64, x: &[f64], y: &mut [f64], support: Support, n: usize) {
    let (s, e) = span(support, n);
    axpy(alpha, &x[s..e], &mut y[s..e]);
}

/// The support of `x`'s nonzeros.
pub(super) fn support_of(x: &[f64]) -> Support {
    if x.len() > 64 {
        return if x.iter().any(|v| *v != 0.0) { ALL } else { 0 };
    }
    x.iter()
        .enumerate()
        .filter(|(_, v)| **v != 0.0)
        .fold(0, |m, (i, _)| m | (1 << i))
}

/// Coordinates `0..s`.
pub(super) fn below(s: usize) -> Support {
    if s >= 64 {
        ALL
    } else {
        (1 << s) - 1
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_span_holds_its_support() {
        assert_eq!(span(0b1110_0110, 64), (1, 8));
        assert_eq!(span(1 << 63, 24), (24, 24));
        assert_eq!(span(ALL, 24), (0, 24));
        assert_eq!(span(0, 24), (0, 0));
        assert_eq!(support_of(&[0.0, 2.0, 0.0, -1.0]), 0b1010);
        assert_eq!(below(3), 0b111);
    }
}
