//! Random states for tests, benchmarks and `locoman dynamics --random`: configurations inside
//! the joint limits, uniformly random base orientation, bounded velocities and accelerations.

use locoman_model::{JointKind, Model};
use rand::{Rng, RngExt};

/// A configuration with base position in `[-1, 1]³` m, a uniformly random unit quaternion, and
/// each joint uniform within its position limits (`[-π, π]` or `[-1, 1]` m where unbounded).
pub fn random_configuration<R: Rng + ?Sized>(model: &Model, rng: &mut R) -> Vec<f64> {
    let mut q = vec![0.0; model.nq];
    for j in &model.joints {
        let s = &mut q[j.idx_q..j.idx_q + j.kind.nq()];
        match j.kind {
            JointKind::FreeFlyer => {
                for x in s.iter_mut().take(3) {
                    *x = rng.random_range(-1.0..=1.0);
                }
                // Uniform on S³ by normalising a 4-D Gaussian (Box–Muller).
                let mut quat = [0.0f64; 4];
                let mut norm = 0.0;
                while norm < 1e-6 {
                    for pair in quat.chunks_mut(2) {
                        let u1: f64 = rng.random_range(f64::EPSILON..1.0);
                        let u2: f64 = rng.random_range(0.0..std::f64::consts::TAU);
                        let r = (-2.0 * u1.ln()).sqrt();
                        pair[0] = r * u2.cos();
                        pair[1] = r * u2.sin();
                    }
                    norm = quat.iter().map(|x| x * x).sum::<f64>().sqrt();
                }
                for (k, x) in quat.iter().enumerate() {
                    s[3 + k] = x / norm;
                }
            }
            JointKind::Revolute { .. } | JointKind::Prismatic { .. } => {
                let fallback = if matches!(j.kind, JointKind::Revolute { .. }) {
                    std::f64::consts::PI
                } else {
                    1.0
                };
                let lo = if j.limits.lower.is_finite() {
                    j.limits.lower
                } else {
                    -fallback
                };
                let hi = if j.limits.upper.is_finite() {
                    j.limits.upper
                } else {
                    fallback
                };
                s[0] = if hi > lo {
                    rng.random_range(lo..=hi)
                } else {
                    lo
                };
            }
        }
    }
    q
}

/// A vector of `n` entries uniform in `[-bound, bound]`.
pub fn random_vector<R: Rng + ?Sized>(n: usize, bound: f64, rng: &mut R) -> Vec<f64> {
    (0..n).map(|_| rng.random_range(-bound..=bound)).collect()
}

/// A random state `(q, v, a)`: [`random_configuration`], `v` in `[-2, 2]`, `a` in `[-5, 5]`.
pub fn random_state<R: Rng + ?Sized>(model: &Model, rng: &mut R) -> (Vec<f64>, Vec<f64>, Vec<f64>) {
    let q = random_configuration(model, rng);
    let v = random_vector(model.nv, 2.0, rng);
    let a = random_vector(model.nv, 5.0, rng);
    (q, v, a)
}
