//! Kalman-filter estimator for locomotion and loco-manipulation (paper appendix C; the
//! linear filter of Bledt et al., "MIT Cheetah 3", 2018).
//!
//! Orientation comes from the IMU, expressed in a **zero-yaw world**: the world's z axis is up
//! (gravity) and its x axis the base heading at [`KalmanEstimator::reset`]; the origin is below
//! the base on the ground at reset. A linear Kalman filter estimates
//! `x = [p_w (3), v_w (3), foot_1 … foot_4 (3 each)]` (base position and velocity, foot-sphere
//! centres, world frame):
//! * predict with the accelerometer: `a_w = R a_b + g`, `p += v dt + ½ a dt²`, `v += a dt`;
//!   a foot in contact rolls on its sphere, its centre advancing `w ω_foot × r ẑ dt` (`w` its
//!   contact weight), a swing foot stays;
//! * correct with, per foot, its position relative to the base from leg kinematics
//!   (`foot_i − p = R b_i`), the velocity it implies for a foot that stays (rolling) on the
//!   ground (`v = −R(ω × b_i + ḃ_i) + ω_foot × r ẑ`), and its height (`foot_i,z = r`).
//!
//! Trust follows contact: each foot's measurement and process noises are scaled by its contact
//! weight `w ∈ [0, 1]` (from the foot force, see [`KalmanConfig::contact_force_range`]), so a
//! swing foot's velocity and height say nothing and its position simply follows the leg.
//!
//! Differences from the public reference (docs/reference-notes.md §15), where the orientation quaternion and the
//! x, y position were never updated in locomotion: here both come out every tick.
//! Everything is fixed-size (stack) storage: an update allocates nothing.

use locoman_model::spatial::{
    matrix_to_quat_xyzw, matrix_to_rpy, quat_xyzw_to_matrix, rpy_to_matrix, Mat3, Vec3,
};
use locoman_model::Model;
use nalgebra::{SMatrix, SVector};

use crate::legs::Legs;
use crate::EstimatorError;

const NX: usize = 18;
/// Measurement rows: 12 relative foot positions, 3 base velocities (the four feet's velocity
/// measurements fused into one, see [`KalmanEstimator::update`]), 4 foot heights.
const NZ: usize = 19;

/// Noise parameters (standard deviations) of the filter.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct KalmanConfig {
    /// Base position process noise, m/√s.
    pub position_process: f64,
    /// Accelerometer noise as velocity process noise, m/s/√s.
    pub acceleration_process: f64,
    /// Stance-foot position process noise (slip, rolling), m/√s.
    pub foot_process: f64,
    /// Leg-kinematics foot position noise, m.
    pub foot_position_measurement: f64,
    /// Foot-velocity measurement noise, m/s.
    pub foot_velocity_measurement: f64,
    /// Foot height measurement noise, m.
    pub foot_height_measurement: f64,
    /// Foot normal force (N) below which a foot has no weight and above which full weight.
    pub contact_force_range: (f64, f64),
}

impl Default for KalmanConfig {
    fn default() -> Self {
        Self {
            position_process: 0.002,
            acceleration_process: 0.1,
            foot_process: 0.001,
            foot_position_measurement: 0.002,
            foot_velocity_measurement: 0.05,
            foot_height_measurement: 0.005,
            contact_force_range: (5.0, 20.0),
        }
    }
}

/// Foot positions, velocities and angular velocities relative to the base (base frame).
type LegKinematics = ([Vec3; 4], [Vec3; 4], [Vec3; 4]);

/// The Kalman-filter estimator (see the module doc).
pub struct KalmanEstimator {
    legs: Legs,
    config: KalmanConfig,
    x: SVector<f64, NX>,
    p: SMatrix<f64, NX, NX>,
    yaw0: Mat3,
    ready: bool,
    /// Estimated configuration (model convention, zero-yaw world).
    pub q: Vec<f64>,
    /// Estimated velocity (model convention: base twist in the base frame).
    pub v: Vec<f64>,
}

/// One tick's measurements.
#[derive(Debug, Clone, Copy)]
pub struct ImuLegReadings<'a> {
    /// Joint positions, rad (actuated order).
    pub joints_q: &'a [f64],
    /// Joint velocities, rad/s.
    pub joints_dq: &'a [f64],
    /// IMU orientation world←base `(x, y, z, w)` (any yaw; removed at reset).
    pub orientation_xyzw: [f64; 4],
    /// Gyro, base frame, rad/s.
    pub gyro_b: [f64; 3],
    /// Accelerometer (specific force), base frame, m/s².
    pub accelerometer_b: [f64; 3],
    /// Foot normal forces (FR, FL, RR, RL), N.
    pub foot_forces: [f64; 4],
}

impl<'a> From<&'a locoman_robot::SensorReadings> for ImuLegReadings<'a> {
    /// The filter's view of a robot backend's sensor readings.
    fn from(s: &'a locoman_robot::SensorReadings) -> Self {
        Self {
            joints_q: &s.q,
            joints_dq: &s.dq,
            orientation_xyzw: s.imu.orientation_xyzw,
            gyro_b: s.imu.gyro_b,
            accelerometer_b: s.imu.accelerometer_b,
            foot_forces: s.foot_forces,
        }
    }
}

impl KalmanEstimator {
    /// A filter for a floating-base quadruped model with `*_foot` frames.
    pub fn new(model: &Model, config: KalmanConfig) -> Result<Self, EstimatorError> {
        Ok(Self {
            legs: Legs::new(model)?,
            config,
            x: SVector::zeros(),
            p: SMatrix::identity(),
            yaw0: Mat3::identity(),
            ready: false,
            q: model.neutral_configuration(),
            v: vec![0.0; model.nv],
        })
    }

    /// Leg kinematics (base frame), after checking every reading of the tick.
    fn legs(&mut self, r: &ImuLegReadings<'_>) -> Result<LegKinematics, EstimatorError> {
        let imu = r
            .orientation_xyzw
            .iter()
            .chain(&r.gyro_b)
            .chain(&r.accelerometer_b)
            .chain(&r.foot_forces);
        if imu.into_iter().any(|x| !x.is_finite()) {
            return Err(EstimatorError::BadMeasurement {
                reason: "an IMU or foot-force reading is not finite".into(),
            });
        }
        let f = self.legs.measure(r.joints_q, r.joints_dq)?;
        Ok((f.pos, f.vel, f.omega))
    }

    fn rotation(&self, r: &ImuLegReadings<'_>) -> Mat3 {
        let [x, y, z, w] = r.orientation_xyzw;
        let n = (x * x + y * y + z * z + w * w).sqrt();
        self.yaw0.transpose() * quat_xyzw_to_matrix(x / n, y / n, z / n, w / n)
    }

    /// Starts the filter with the robot at rest: the zero-yaw world is set from the IMU heading,
    /// the base above the origin at the height the stance legs give.
    pub fn reset(&mut self, r: &ImuLegReadings<'_>) -> Result<(), EstimatorError> {
        let (b, _, _) = self.legs(r)?;
        let [x, y, z, w] = r.orientation_xyzw;
        let rpy = matrix_to_rpy(&quat_xyzw_to_matrix(x, y, z, w));
        self.yaw0 = rpy_to_matrix(0.0, 0.0, rpy.z);
        let rot = self.rotation(r);
        let weights = self.contact_weights(r);
        let total: f64 = weights.iter().sum();
        // Height: the weighted feet rest on the ground (centres one radius up).
        let height = if total > 0.0 {
            (0..4)
                .map(|k| weights[k] * (self.legs.radius - (rot * b[k]).z))
                .sum::<f64>()
                / total
        } else {
            self.legs.radius - (0..4).map(|k| (rot * b[k]).z).sum::<f64>() / 4.0
        };
        self.x.fill(0.0);
        self.x[2] = height;
        for (k, bk) in b.iter().enumerate() {
            let f = Vec3::new(0.0, 0.0, height) + rot * bk;
            self.x.fixed_rows_mut::<3>(6 + 3 * k).copy_from(&f);
        }
        self.p = SMatrix::identity() * 1e-4;
        self.ready = true;
        self.write_state(r, &rot);
        Ok(())
    }

    fn contact_weights(&self, r: &ImuLegReadings<'_>) -> [f64; 4] {
        let (lo, hi) = self.config.contact_force_range;
        r.foot_forces
            .map(|f| ((f - lo) / (hi - lo)).clamp(0.0, 1.0))
    }

    /// One filter step of `dt` seconds with this tick's readings; the estimate is in
    /// [`Self::q`] and [`Self::v`].
    pub fn update(&mut self, r: &ImuLegReadings<'_>, dt: f64) -> Result<(), EstimatorError> {
        if !self.ready {
            return Err(EstimatorError::NotReset);
        }
        if !(dt > 0.0 && dt < 0.1) {
            return Err(EstimatorError::BadMeasurement {
                reason: format!("dt = {dt} s"),
            });
        }
        let (b, bdot, omega_f) = self.legs(r)?;
        let rot = self.rotation(r);
        let weights = self.contact_weights(r);
        let c = self.config;
        // Predict.
        let acc = rot * Vec3::from(r.accelerometer_b) + self.legs.model.gravity;
        // A = I + N with N[i, 3 + i] = dt (position integrates velocity): A x and A P Aᵀ by
        // that structure, O(n²) instead of two dense 18 × 18 products.
        let mut u = SVector::<f64, NX>::zeros();
        u.fixed_rows_mut::<3>(0).copy_from(&(acc * (0.5 * dt * dt)));
        u.fixed_rows_mut::<3>(3).copy_from(&(acc * dt));
        // A stance foot rolls: its centre moves with the foot's world angular velocity.
        let omega_b = Vec3::from(r.gyro_b);
        for k in 0..4 {
            let roll = (rot * (omega_b + omega_f[k])).cross(&Vec3::z()) * self.legs.radius;
            u.fixed_rows_mut::<3>(6 + 3 * k)
                .copy_from(&(roll * (weights[k] * dt)));
        }
        for i in 0..3 {
            self.x[i] += dt * self.x[3 + i];
        }
        self.x += u;
        let mut q = SMatrix::<f64, NX, NX>::zeros();
        for i in 0..3 {
            q[(i, i)] = c.position_process.powi(2) * dt;
            q[(3 + i, 3 + i)] = c.acceleration_process.powi(2) * dt;
        }
        for k in 0..4 {
            // A swing foot may move anywhere: large process noise.
            let s = c.foot_process.powi(2) * dt + (1.0 - weights[k]) * 1e2 * dt;
            for i in 0..3 {
                q[(6 + 3 * k + i, 6 + 3 * k + i)] = s;
            }
        }
        // A P Aᵀ = P + N P + P Nᵀ + N P Nᵀ.
        let old = self.p;
        for i in 0..3 {
            for c in 0..NX {
                self.p[(i, c)] += dt * old[(3 + i, c)];
                self.p[(c, i)] += dt * old[(c, 3 + i)];
            }
            for j in 0..3 {
                self.p[(i, j)] += dt * dt * old[(3 + i, 3 + j)];
            }
        }
        self.p += q;
        // Correct (see `correct`), on the rows of `measurements`.
        let mut rel = [Vec3::zeros(); 4];
        let mut vel = [Vec3::zeros(); 4];
        let mut w = [0.0; 4];
        for k in 0..4 {
            rel[k] = rot * b[k];
            vel[k] = -(rot * (omega_b.cross(&b[k]) + bdot[k]))
                + (rot * (omega_b + omega_f[k])).cross(&Vec3::z()) * self.legs.radius;
            w[k] = weights[k].max(1e-3);
        }
        let (rows, z, rn) = measurements(&rel, &vel, &w, self.legs.radius, &c);
        correct(&mut self.x, &mut self.p, &rows, z, &rn)?;
        self.write_state(r, &rot);
        Ok(())
    }

    fn write_state(&mut self, r: &ImuLegReadings<'_>, rot: &Mat3) {
        self.q.copy_from_slice(&self.legs.q);
        self.q[..3].copy_from_slice(self.x.fixed_rows::<3>(0).as_slice());
        self.q[3..7].copy_from_slice(&matrix_to_quat_xyzw(rot));
        self.v.copy_from_slice(&self.legs.v);
        let vb = rot.transpose() * Vec3::new(self.x[3], self.x[4], self.x[5]);
        self.v[..3].copy_from_slice(vb.as_slice());
        self.v[3..6].copy_from_slice(&r.gyro_b);
    }

    /// Estimated foot-sphere centres, world frame.
    pub fn feet(&self) -> [Vec3; 4] {
        [0, 1, 2, 3].map(|k| Vec3::new(self.x[6 + 3 * k], self.x[7 + 3 * k], self.x[8 + 3 * k]))
    }
}

/// The feet's base-velocity measurements fused into one: foot `k` measures the base velocity
/// `v_k` with variance `σ² / w_k`, independently of the others, so the four carry exactly the
/// information of their weighted mean `Σ w_k v_k / Σ w_k` with variance `σ² / Σ w_k` (the
/// posterior is the same; the correction has 19 rows instead of 28). Returns the mean and
/// `Σ w_k`.
fn fused_velocity(v: &[Vec3; 4], w: &[f64; 4]) -> (Vec3, f64) {
    let sum: f64 = w.iter().sum();
    let mean = v
        .iter()
        .zip(w)
        .fold(Vec3::zeros(), |acc, (v, w)| acc + v * *w)
        / sum;
    (mean, sum)
}

/// The correction's measurement rows, targets and noise variances from each foot's position
/// relative to the base `rel` (world frame, m), the base velocity it implies `vel` (m/s), its
/// contact weight `w` (at least 1e-3) and the foot radius `radius` (its centre's height, m).
/// Rows 0..12: relative positions; 12..15: the base velocity, the feet's four measurements
/// fused ([`fused_velocity`]); 15..19: heights. Noise of velocity and height scales with
/// `1 / w`.
fn measurements(
    rel: &[Vec3; 4],
    vel: &[Vec3; 4],
    w: &[f64; 4],
    radius: f64,
    c: &KalmanConfig,
) -> ([SelectorRow; NZ], SVector<f64, NZ>, [f64; NZ]) {
    let mut z = SVector::<f64, NZ>::zeros();
    let mut rn = [0.0; NZ];
    let mut rows: [SelectorRow; NZ] = [[(0, 0.0); 2]; NZ];
    for (k, rel) in rel.iter().enumerate() {
        for (i, &r) in rel.iter().enumerate() {
            let row = 3 * k + i;
            rows[row] = [(i, -1.0), (6 + 3 * k + i, 1.0)];
            z[row] = r;
            rn[row] = c.foot_position_measurement.powi(2);
        }
        let row = 15 + k;
        rows[row] = [(6 + 3 * k + 2, 1.0), (0, 0.0)];
        z[row] = radius;
        rn[row] = c.foot_height_measurement.powi(2) / w[k];
    }
    let (v_mean, w_sum) = fused_velocity(vel, w);
    for i in 0..3 {
        let row = 12 + i;
        rows[row] = [(3 + i, 1.0), (0, 0.0)];
        z[row] = v_mean[i];
        rn[row] = c.foot_velocity_measurement.powi(2) / w_sum;
    }
    (rows, z, rn)
}

/// One measurement row of the correction: up to two `(state index, coefficient)` terms (a
/// coefficient of 0 marks an unused term).
type SelectorRow = [(usize, f64); 2];

/// The Kalman correction for `M` measurements `z` of selector rows `rows` with independent
/// noise variances `rn`. H is a selector (each row: one or two ±1 entries), so H P and H P Hᵀ
/// are sums of rows and columns of P; with S = H P Hᵀ + R = L Lᵀ and V = L⁻¹ H P,
/// K S Kᵀ = Vᵀ V and K (z − H x) = Vᵀ L⁻¹ (z − H x): one triangular solve, no gain matrix, and
/// P stays exactly symmetric.
fn correct<const M: usize>(
    x: &mut SVector<f64, NX>,
    p: &mut SMatrix<f64, NX, NX>,
    rows: &[SelectorRow; M],
    z: SVector<f64, M>,
    rn: &[f64; M],
) -> Result<(), EstimatorError> {
    let mut hp = SMatrix::<f64, M, NX>::zeros();
    let mut innovation = z;
    for (m, terms) in rows.iter().enumerate() {
        for &(j, coef) in terms.iter().filter(|t| t.1 != 0.0) {
            for col in 0..NX {
                hp[(m, col)] += coef * p[(j, col)];
            }
            innovation[m] -= coef * x[j];
        }
    }
    let mut s = SMatrix::<f64, M, M>::zeros();
    for (m2, terms) in rows.iter().enumerate() {
        for &(j, coef) in terms.iter().filter(|t| t.1 != 0.0) {
            for m1 in 0..M {
                s[(m1, m2)] += coef * hp[(m1, j)];
            }
        }
        s[(m2, m2)] += rn[m2];
    }
    let not_pd = || EstimatorError::BadMeasurement {
        reason: "innovation covariance not positive definite".into(),
    };
    let chol = s.cholesky().ok_or_else(not_pd)?;
    let l = chol.l_dirty();
    if !(l.solve_lower_triangular_mut(&mut hp) && l.solve_lower_triangular_mut(&mut innovation)) {
        return Err(not_pd());
    }
    // x += K (z − H x) = Vᵀ L⁻¹ (z − H x); P −= K S Kᵀ = Vᵀ V.
    *x += hp.tr_mul(&innovation);
    // Vᵀ V, symmetric: the lower triangle, mirrored.
    for i in 0..NX {
        for j in 0..=i {
            let d = hp.column(i).dot(&hp.column(j));
            p[(i, j)] -= d;
            if i != j {
                p[(j, i)] -= d;
            }
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::{DMatrix, DVector};
    use rand::{RngExt, SeedableRng};

    /// The 19-row correction, with the feet's velocities fused, gives the posterior of the
    /// textbook 28-row update (K = P Hᵀ S⁻¹ on the dense H, one velocity row per foot and
    /// axis), for random covariances, states, measurements and contact weights.
    #[test]
    fn fused_velocity_rows_give_the_unfused_posterior() {
        let mut rng = rand::rngs::Xoshiro256PlusPlus::seed_from_u64(7);
        for _ in 0..50 {
            let a = SMatrix::<f64, NX, NX>::from_fn(|_, _| rng.random_range(-1.0..1.0));
            let p0 = a * a.transpose() * 0.01 + SMatrix::<f64, NX, NX>::identity() * 1e-4;
            let x0 = SVector::<f64, NX>::from_fn(|_, _| rng.random_range(-1.0..1.0));
            let rel: [Vec3; 4] = std::array::from_fn(|_| Vec3::from_fn(|_, _| rng.random()));
            let vel: [Vec3; 4] = std::array::from_fn(|_| Vec3::from_fn(|_, _| rng.random()));
            // Weights from a lifted foot (1e-3) to full contact.
            let w: [f64; 4] = std::array::from_fn(|_| rng.random_range(1e-3..1.0));
            let c = KalmanConfig {
                foot_position_measurement: 0.01,
                foot_velocity_measurement: 0.06,
                foot_height_measurement: 0.01,
                ..KalmanConfig::default()
            };
            let (sp, sv, sh) = (
                c.foot_position_measurement.powi(2),
                c.foot_velocity_measurement.powi(2),
                c.foot_height_measurement.powi(2),
            );
            let radius = 0.02;
            // Textbook: 12 position rows, 12 velocity rows, 4 height rows.
            let mut h = DMatrix::<f64>::zeros(28, NX);
            let mut z = DVector::<f64>::zeros(28);
            let mut r = DVector::<f64>::zeros(28);
            for k in 0..4 {
                for i in 0..3 {
                    h[(3 * k + i, i)] = -1.0;
                    h[(3 * k + i, 6 + 3 * k + i)] = 1.0;
                    z[3 * k + i] = rel[k][i];
                    r[3 * k + i] = sp;
                    h[(12 + 3 * k + i, 3 + i)] = 1.0;
                    z[12 + 3 * k + i] = vel[k][i];
                    r[12 + 3 * k + i] = sv / w[k];
                }
                h[(24 + k, 6 + 3 * k + 2)] = 1.0;
                z[24 + k] = radius;
                r[24 + k] = sh / w[k];
            }
            let pd = DMatrix::from_column_slice(NX, NX, p0.as_slice());
            let s = &h * &pd * h.transpose() + DMatrix::from_diagonal(&r);
            let k_gain = &pd * h.transpose() * s.clone().try_inverse().unwrap();
            let xd = DVector::from_column_slice(x0.as_slice());
            let x_ref = &xd + &k_gain * (&z - &h * &xd);
            let p_ref = &pd - &k_gain * &s * k_gain.transpose();
            // Ours: 19 rows.
            let (rows, zf, rf) = measurements(&rel, &vel, &w, radius, &c);
            let (mut x, mut p) = (x0, p0);
            correct(&mut x, &mut p, &rows, zf, &rf).unwrap();
            let dx = (DVector::from_column_slice(x.as_slice()) - &x_ref).amax();
            let dp = (DMatrix::from_column_slice(NX, NX, p.as_slice()) - &p_ref).amax();
            assert!(dx < 1e-10 * x_ref.amax().max(1.0), "state differs by {dx}");
            assert!(dp < 1e-10 * p_ref.amax(), "covariance differs by {dp}");
        }
    }
}
