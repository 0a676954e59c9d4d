//! Cubic B-spline interpolation of 6D targets (paper §V-B: "an 8-second trajectory with total
//! 3200 target 6D poses using cubic B-spline interpolation" through four intermediate poses).
//!
//! An interpolating cubic B-spline is the C² piecewise cubic through the waypoints; we build it
//! in its second-derivative (moment) form with clamped ends (given end velocities, zero by
//! default: the trajectory starts and ends at rest), solving the tridiagonal system with the
//! Thomas algorithm. Orientation is splined in the rotation-vector chart around the first
//! orientation, `R(t) = R₀ · exp(φ(t))`, so that every waypoint is hit exactly; the world angular
//! velocity is `R(t) · J_r(φ) · φ̇` (right Jacobian of SO(3)), the angular acceleration its
//! central difference. Waypoints must stay within π of the first orientation.
//!
//! Written here (not a crate) because the few spline crates on crates.io either lack clamped
//! ends and derivatives or pull in a generic-geometry stack for ~100 lines of arithmetic.

use locoman_control::wbic::{OrientationTarget, PointTarget, PoseTarget};
use locoman_model::spatial::{exp_so3, log_so3, skew, Mat3, Vec3};

/// Why a spline could not be built.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum SplineError {
    /// Fewer than two waypoints, or a different number of times and values.
    #[error("a spline needs at least two waypoints with one time each (got {times} times, {values} values)")]
    TooFew {
        /// Times given.
        times: usize,
        /// Values given.
        values: usize,
    },
    /// Times must be finite and strictly increasing.
    #[error("waypoint times must be finite and strictly increasing (waypoint {index})")]
    BadTime {
        /// The first offending waypoint.
        index: usize,
    },
    /// A value is NaN or infinite.
    #[error("waypoint {index} is not finite")]
    NotFinite {
        /// The offending waypoint.
        index: usize,
    },
}

/// A clamped interpolating cubic spline of one scalar.
#[derive(Debug, Clone, PartialEq)]
pub struct CubicSpline {
    times: Vec<f64>,
    values: Vec<f64>,
    moments: Vec<f64>,
}

fn check_times(times: &[f64], n_values: usize) -> Result<(), SplineError> {
    if times.len() < 2 || times.len() != n_values {
        return Err(SplineError::TooFew {
            times: times.len(),
            values: n_values,
        });
    }
    for (i, t) in times.iter().enumerate() {
        if !t.is_finite() || (i > 0 && *t <= times[i - 1]) {
            return Err(SplineError::BadTime { index: i });
        }
    }
    Ok(())
}

impl CubicSpline {
    /// The spline through `(times[i], values[i])` with end velocities `v_start`, `v_end`.
    pub fn clamped(
        times: &[f64],
        values: &[f64],
        v_start: f64,
        v_end: f64,
    ) -> Result<Self, SplineError> {
        check_times(times, values.len())?;
        if let Some(index) = values.iter().position(|v| !v.is_finite()) {
            return Err(SplineError::NotFinite { index });
        }
        if !(v_start.is_finite() && v_end.is_finite()) {
            return Err(SplineError::NotFinite { index: 0 });
        }
        let n = times.len();
        let h: Vec<f64> = times.windows(2).map(|w| w[1] - w[0]).collect();
        let slope: Vec<f64> = (0..n - 1)
            .map(|i| (values[i + 1] - values[i]) / h[i])
            .collect();
        // Tridiagonal system a_i M_{i-1} + b_i M_i + c_i M_{i+1} = d_i.
        let (mut a, mut b, mut c, mut d) = (vec![0.0; n], vec![0.0; n], vec![0.0; n], vec![0.0; n]);
        b[0] = 2.0 * h[0];
        c[0] = h[0];
        d[0] = 6.0 * (slope[0] - v_start);
        for i in 1..n - 1 {
            a[i] = h[i - 1];
            b[i] = 2.0 * (h[i - 1] + h[i]);
            c[i] = h[i];
            d[i] = 6.0 * (slope[i] - slope[i - 1]);
        }
        a[n - 1] = h[n - 2];
        b[n - 1] = 2.0 * h[n - 2];
        d[n - 1] = 6.0 * (v_end - slope[n - 2]);
        // Thomas algorithm (the matrix is strictly diagonally dominant: no pivoting needed).
        for i in 1..n {
            let m = a[i] / b[i - 1];
            b[i] -= m * c[i - 1];
            d[i] -= m * d[i - 1];
        }
        let mut moments = vec![0.0; n];
        moments[n - 1] = d[n - 1] / b[n - 1];
        for i in (0..n - 1).rev() {
            moments[i] = (d[i] - c[i] * moments[i + 1]) / b[i];
        }
        Ok(Self {
            times: times.to_vec(),
            values: values.to_vec(),
            moments,
        })
    }

    /// First and last waypoint times, s.
    pub fn span(&self) -> (f64, f64) {
        (self.times[0], self.times[self.times.len() - 1])
    }

    /// Value, first and second derivative at `t` (held at the ends outside the span, with
    /// zero derivatives).
    pub fn eval(&self, t: f64) -> (f64, f64, f64) {
        let (t0, tn) = self.span();
        if t < t0 {
            return (self.values[0], 0.0, 0.0);
        }
        if t > tn {
            return (self.values[self.values.len() - 1], 0.0, 0.0);
        }
        let i = self.times.partition_point(|x| *x <= t).saturating_sub(1);
        let i = i.min(self.times.len() - 2);
        let h = self.times[i + 1] - self.times[i];
        let (a, b) = (self.times[i + 1] - t, t - self.times[i]);
        let (m0, m1) = (self.moments[i], self.moments[i + 1]);
        let (y0, y1) = (self.values[i], self.values[i + 1]);
        let c0 = y0 - m0 * h * h / 6.0;
        let c1 = y1 - m1 * h * h / 6.0;
        let value = m0 * a * a * a / (6.0 * h) + m1 * b * b * b / (6.0 * h) + (c0 * a + c1 * b) / h;
        let velocity = -m0 * a * a / (2.0 * h) + m1 * b * b / (2.0 * h) + (c1 - c0) / h;
        let acceleration = (m0 * a + m1 * b) / h;
        (value, velocity, acceleration)
    }
}

/// Right Jacobian of SO(3) at rotation vector `phi`: `d exp(φ) = exp(φ) [J_r(φ) dφ]^`.
pub fn right_jacobian_so3(phi: &Vec3) -> Mat3 {
    let theta = phi.norm();
    let k = skew(phi);
    if theta < 1e-6 {
        return Mat3::identity() - 0.5 * k + k * k / 6.0;
    }
    let t2 = theta * theta;
    Mat3::identity() - (1.0 - theta.cos()) / t2 * k + (theta - theta.sin()) / (t2 * theta) * k * k
}

/// A 6D trajectory through timed poses (world frame), starting and ending at rest.
#[derive(Debug, Clone, PartialEq)]
pub struct PoseSpline {
    position: [CubicSpline; 3],
    rotation_vector: [CubicSpline; 3],
    start_rotation: Mat3,
}

impl PoseSpline {
    /// The spline through `poses` (position m, rotation) at `times` (s).
    pub fn new(times: &[f64], poses: &[(Vec3, Mat3)]) -> Result<Self, SplineError> {
        check_times(times, poses.len())?;
        if let Some(index) = poses.iter().position(|(p, r)| {
            !(p.iter().all(|x| x.is_finite()) && r.iter().all(|x| x.is_finite()))
        }) {
            return Err(SplineError::NotFinite { index });
        }
        let r0 = poses[0].1;
        let phis: Vec<Vec3> = poses
            .iter()
            .map(|(_, r)| log_so3(&(r0.transpose() * r)))
            .collect();
        let axis = |values: Vec<f64>| CubicSpline::clamped(times, &values, 0.0, 0.0);
        let position = [
            axis(poses.iter().map(|(p, _)| p.x).collect())?,
            axis(poses.iter().map(|(p, _)| p.y).collect())?,
            axis(poses.iter().map(|(p, _)| p.z).collect())?,
        ];
        let rotation_vector = [
            axis(phis.iter().map(|p| p.x).collect())?,
            axis(phis.iter().map(|p| p.y).collect())?,
            axis(phis.iter().map(|p| p.z).collect())?,
        ];
        Ok(Self {
            position,
            rotation_vector,
            start_rotation: r0,
        })
    }

    /// First and last waypoint times, s.
    pub fn span(&self) -> (f64, f64) {
        self.position[0].span()
    }

    fn rotation_and_rate(&self, t: f64) -> (Mat3, Vec3) {
        let e = self.rotation_vector.each_ref().map(|s| s.eval(t));
        let phi = Vec3::new(e[0].0, e[1].0, e[2].0);
        let dphi = Vec3::new(e[0].1, e[1].1, e[2].1);
        let r = self.start_rotation * exp_so3(&phi);
        (r, r * (right_jacobian_so3(&phi) * dphi))
    }

    /// The target at `t`: position, velocity and acceleration; rotation, world angular velocity
    /// (rad/s) and angular acceleration (rad/s², central difference over 1 ms). Allocation-free
    /// (it runs in the control loop).
    pub fn sample(&self, t: f64) -> PoseTarget {
        let p = self.position.each_ref().map(|s| s.eval(t));
        let (rotation, angular_velocity) = self.rotation_and_rate(t);
        let h = 5e-4;
        let angular_acceleration =
            (self.rotation_and_rate(t + h).1 - self.rotation_and_rate(t - h).1) / (2.0 * h);
        PoseTarget {
            position: PointTarget {
                position: Vec3::new(p[0].0, p[1].0, p[2].0),
                velocity: Vec3::new(p[0].1, p[1].1, p[2].1),
                acceleration: Vec3::new(p[0].2, p[1].2, p[2].2),
            },
            orientation: OrientationTarget {
                rotation,
                angular_velocity,
                angular_acceleration,
            },
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use locoman_model::spatial::rpy_to_matrix;

    #[test]
    fn a_clamped_spline_reproduces_a_cubic_exactly() {
        let f = |t: f64| {
            (
                t * t * t - 2.0 * t * t + 0.5 * t + 1.0,
                3.0 * t * t - 4.0 * t + 0.5,
            )
        };
        let times = [0.0, 0.4, 1.1, 1.5, 2.3];
        let values: Vec<f64> = times.iter().map(|t| f(*t).0).collect();
        let s = CubicSpline::clamped(&times, &values, f(0.0).1, f(2.3).1).unwrap();
        for k in 0..230 {
            let t = k as f64 * 0.01;
            let (y, dy, ddy) = s.eval(t);
            assert!((y - f(t).0).abs() < 1e-12, "t = {t}");
            assert!((dy - f(t).1).abs() < 1e-11, "t = {t}");
            assert!((ddy - (6.0 * t - 4.0)).abs() < 1e-10, "t = {t}");
        }
    }

    #[test]
    fn the_spline_hits_every_waypoint_is_c2_and_starts_and_ends_at_rest() {
        let times = [0.0, 1.5, 3.0, 5.0, 6.5, 8.0];
        let values = [0.0, 0.03, -0.02, 0.05, 0.01, 0.0];
        let s = CubicSpline::clamped(&times, &values, 0.0, 0.0).unwrap();
        for (t, y) in times.iter().zip(values.iter()) {
            assert!((s.eval(*t).0 - y).abs() < 1e-14);
        }
        assert_eq!(s.eval(0.0).1, 0.0);
        assert!(s.eval(8.0 - 1e-9).1.abs() < 1e-8);
        // Continuity of the first and second derivatives across each interior knot.
        for t in &times[1..times.len() - 1] {
            let (l, r) = (s.eval(t - 1e-9), s.eval(t + 1e-9));
            assert!(
                (l.1 - r.1).abs() < 1e-7 && (l.2 - r.2).abs() < 1e-6,
                "knot {t}"
            );
        }
    }

    #[test]
    fn bad_waypoints_are_errors() {
        assert!(matches!(
            CubicSpline::clamped(&[0.0], &[1.0], 0.0, 0.0),
            Err(SplineError::TooFew { .. })
        ));
        assert!(matches!(
            CubicSpline::clamped(&[0.0, 1.0, 1.0], &[1.0, 2.0, 3.0], 0.0, 0.0),
            Err(SplineError::BadTime { index: 2 })
        ));
        assert!(matches!(
            CubicSpline::clamped(&[0.0, 1.0], &[1.0, f64::NAN], 0.0, 0.0),
            Err(SplineError::NotFinite { index: 1 })
        ));
        let p = (Vec3::zeros(), Mat3::identity());
        let bad = (Vec3::new(f64::INFINITY, 0.0, 0.0), Mat3::identity());
        assert!(PoseSpline::new(&[0.0, 1.0], &[p, bad]).is_err());
    }

    #[test]
    fn pose_spline_hits_the_poses_and_its_angular_velocity_is_the_derivative_of_rotation() {
        let times = [0.0, 2.0, 4.0, 6.0, 8.0];
        let poses: Vec<(Vec3, Mat3)> = [
            (0.0, 0.0, 0.0),
            (0.2, -0.1, 0.3),
            (-0.3, 0.2, 0.1),
            (0.1, 0.3, -0.4),
            (0.0, 0.1, 0.2),
        ]
        .iter()
        .enumerate()
        .map(|(k, (r, p, y))| {
            (
                Vec3::new(0.3 + 0.01 * k as f64, -0.1, 0.2),
                rpy_to_matrix(*r, *p, *y) * rpy_to_matrix(0.0, 1.0, 0.0),
            )
        })
        .collect();
        let s = PoseSpline::new(&times, &poses).unwrap();
        for (t, (p, r)) in times.iter().zip(poses.iter()) {
            let x = s.sample(*t);
            assert!((x.position.position - p).norm() < 1e-12);
            assert!(log_so3(&(x.orientation.rotation * r.transpose())).norm() < 1e-12);
        }
        for k in 1..80 {
            let t = k as f64 * 0.1 + 0.03;
            let h = 1e-6;
            let (r0, r1) = (
                s.sample(t - h).orientation.rotation,
                s.sample(t + h).orientation.rotation,
            );
            let w_fd = log_so3(&(r1 * r0.transpose())) / (2.0 * h);
            let w = s.sample(t).orientation.angular_velocity;
            assert!((w - w_fd).norm() < 1e-6, "t = {t}: {w} vs {w_fd}");
            let a_fd = (s.sample(t + 1e-4).orientation.angular_velocity
                - s.sample(t - 1e-4).orientation.angular_velocity)
                / 2e-4;
            assert!((s.sample(t).orientation.angular_acceleration - a_fd).norm() < 1e-4);
        }
        assert!(
            s.sample(0.0).orientation.angular_velocity.norm() < 1e-12,
            "starts at rest"
        );
    }
}
