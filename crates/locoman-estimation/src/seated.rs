//! The bimanual mode's estimator: seated on the rear legs, the base pose from the two rear
//! feet and the IMU's attitude.
//!
//! With only the rear feet on the ground the kinematic fit of [`crate::kinematic`] is
//! degenerate: the rotation about the line through the two feet (the seat's pitch) is not
//! observable from them. The reference gives up and fixes the torso in a constant frame
//! (docs/reference-notes.md §15). Ours combines what each sensor observes:
//! * **roll and pitch** from the IMU's attitude, which is referenced to gravity, smoothed by a
//!   complementary filter: the gyro is integrated and the result pulled towards the IMU's
//!   attitude with time constant [`SeatedEstimator::attitude_time_constant`] (the seat is
//!   nearly still, so the attitude's jitter averages out while a gyro bias `b` leaves only
//!   `b·τ` of error);
//! * **yaw** from the rear feet: the horizontal direction of the line from the right to the
//!   left rear foot is kept where it was at [`SeatedEstimator::reset`], so the IMU's yaw drift
//!   does not move the estimate;
//! * **position**: the midpoint of the rear feet stays where it was at reset;
//! * **twist**: the gyro for `ω_b`, and `v_b = −mean_k(ḃ_k + ω_b × b_k)` over the rear feet
//!   (they stay still), with `b_k`, `ḃ_k` the feet relative to the base from the joints.
//!
//! The world is the caller's: at reset it passes the base pose in its world (e.g. the Kalman
//! filter's estimate at that instant), and the estimate continues from it without a jump.

use crate::kalman::ImuLegReadings;
use crate::legs::Legs;
use crate::EstimatorError;
use locoman_model::spatial::{
    exp_so3, log_so3, matrix_to_quat_xyzw, quat_xyzw_to_matrix, rpy_to_matrix, Mat3, Vec3,
};
use locoman_model::Model;

/// Rear feet, in the leg order FR, FL, RR, RL.
const REAR: [usize; 2] = [2, 3];

/// The seated estimator (see the module doc).
pub struct SeatedEstimator {
    legs: Legs,
    /// World position of the rear feet's midpoint, fixed at reset.
    mid_w: Vec3,
    /// Horizontal heading of the right→left rear foot line in the world at reset, rad.
    line_yaw_w: f64,
    /// World ← IMU-frame rotation about z taken at reset (removes the IMU's yaw offset).
    imu_to_world: Mat3,
    /// Filtered attitude (world ← base, before the feet's yaw correction).
    attitude: Mat3,
    ready: bool,
    /// Time constant of the attitude's complementary filter, s (default 0.5; 0 takes the IMU
    /// attitude as it is).
    pub attitude_time_constant: f64,
    /// Estimated configuration (model convention, in the caller's world).
    pub q: Vec<f64>,
    /// Estimated velocity (model convention: base twist in the base frame).
    pub v: Vec<f64>,
}

impl SeatedEstimator {
    /// An estimator for a floating-base quadruped model with `*_foot` frames.
    pub fn new(model: &Model) -> Result<Self, EstimatorError> {
        Ok(Self {
            legs: Legs::new(model)?,
            mid_w: Vec3::zeros(),
            line_yaw_w: 0.0,
            imu_to_world: Mat3::identity(),
            attitude: Mat3::identity(),
            ready: false,
            attitude_time_constant: 0.5,
            q: model.neutral_configuration(),
            v: vec![0.0; model.nv],
        })
    }

    /// Starts an episode seated: the base is at `(p, R)` in the caller's world now; the rear
    /// feet are recorded where that pose puts them, and the IMU's heading is aligned with
    /// `R`'s (its roll and pitch are kept: they are referenced to gravity).
    pub fn reset(
        &mut self,
        readings: &ImuLegReadings,
        (p, r): (Vec3, Mat3),
    ) -> Result<(), EstimatorError> {
        if !(p.iter().chain(r.iter()).all(|x| x.is_finite())) {
            return Err(EstimatorError::BadMeasurement {
                reason: "the reset pose is not finite".into(),
            });
        }
        let imu = imu_rotation(readings)?;
        let zeros = vec![0.0; readings.joints_q.len()];
        let feet = self.legs.measure(readings.joints_q, &zeros)?;
        let [a, b] = REAR.map(|k| p + r * feet.pos[k]);
        self.mid_w = 0.5 * (a + b);
        self.line_yaw_w = heading(&(b - a))?;
        // Only the IMU's heading is arbitrary; its roll and pitch are referenced to gravity.
        let m = r * imu.transpose();
        self.imu_to_world = rpy_to_matrix(
            0.0,
            0.0,
            (m[(1, 0)] - m[(0, 1)]).atan2(m[(0, 0)] + m[(1, 1)]),
        );
        self.attitude = self.imu_to_world * imu;
        self.ready = true;
        self.update(readings, 0.0)
    }

    /// Estimates the base pose and twist `dt` seconds after the last update; the result is in
    /// [`Self::q`] and [`Self::v`] (joints copied from the measurement).
    pub fn update(&mut self, readings: &ImuLegReadings, dt: f64) -> Result<(), EstimatorError> {
        if !self.ready {
            return Err(EstimatorError::NotReset);
        }
        let imu = imu_rotation(readings)?;
        if readings.gyro_b.iter().any(|x| !x.is_finite()) {
            return Err(EstimatorError::BadMeasurement {
                reason: "the gyro reading is not finite".into(),
            });
        }
        if !(dt.is_finite() && dt >= 0.0) {
            return Err(EstimatorError::BadMeasurement {
                reason: format!("dt = {dt} s"),
            });
        }
        let feet = self.legs.measure(readings.joints_q, readings.joints_dq)?;
        let omega = Vec3::from(readings.gyro_b);
        let measured = self.imu_to_world * imu;
        let tau = self.attitude_time_constant;
        let predicted = self.attitude * exp_so3(&(omega * dt));
        let pull = if tau > 0.0 { (dt / tau).min(1.0) } else { 1.0 };
        let correction = log_so3(&(predicted.transpose() * measured)) * pull;
        self.attitude = orthonormalised(&(predicted * exp_so3(&correction)));
        let tilted = self.attitude;
        let [a, b] = REAR.map(|k| feet.pos[k]);
        let yaw_error = self.line_yaw_w - heading(&(tilted * (b - a)))?;
        let r = rpy_to_matrix(0.0, 0.0, yaw_error) * tilted;
        let mid_b = 0.5 * (a + b);
        let p = self.mid_w - r * mid_b;
        let v = -REAR
            .iter()
            .map(|&k| feet.vel[k] + omega.cross(&feet.pos[k]))
            .sum::<Vec3>()
            / REAR.len() as f64;
        self.q.copy_from_slice(&self.legs.q);
        self.q[..3].copy_from_slice(p.as_slice());
        self.q[3..7].copy_from_slice(&matrix_to_quat_xyzw(&r));
        self.v.copy_from_slice(&self.legs.v);
        self.v[..3].copy_from_slice(v.as_slice());
        self.v[3..6].copy_from_slice(omega.as_slice());
        Ok(())
    }
}

/// The nearest rotation to `m` (keeps a filtered attitude on SO(3)).
fn orthonormalised(m: &Mat3) -> Mat3 {
    let r = nalgebra::Rotation3::from_matrix(m);
    *r.matrix()
}

/// The IMU's world ← base rotation, checked.
fn imu_rotation(readings: &ImuLegReadings) -> Result<Mat3, EstimatorError> {
    let [x, y, z, w] = readings.orientation_xyzw;
    let n = (x * x + y * y + z * z + w * w).sqrt();
    if !(n.is_finite() && (n - 1.0).abs() < 1e-3) {
        return Err(EstimatorError::BadMeasurement {
            reason: format!("the IMU quaternion has norm {n}"),
        });
    }
    Ok(quat_xyzw_to_matrix(x / n, y / n, z / n, w / n))
}

/// Heading (rad) of a world vector's horizontal part; an error if it is nearly vertical.
fn heading(d: &Vec3) -> Result<f64, EstimatorError> {
    let h = d.x.hypot(d.y);
    if h < 0.5 * d.norm().max(1e-9) {
        return Err(EstimatorError::Degenerate { spread: h });
    }
    Ok(d.y.atan2(d.x))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Joints of a seated robot and its IMU quaternion at base rotation `r` with IMU yaw
    /// offset `imu_yaw`.
    fn seated(model: &Model, r: Mat3, imu_yaw: f64) -> (Vec<f64>, [f64; 4]) {
        let q = locoman_model::assets::standing_configuration(model, 0.3);
        let joints: Vec<f64> = model
            .actuated_joints()
            .map(|j| {
                if j.name.starts_with("3_") || j.name.starts_with("4_") {
                    if j.name.ends_with("thigh_joint") {
                        return 2.35;
                    }
                    if j.name.ends_with("calf_joint") {
                        return -2.17;
                    }
                }
                q[j.idx_q]
            })
            .collect();
        let imu = rpy_to_matrix(0.0, 0.0, imu_yaw) * r;
        (joints, matrix_to_quat_xyzw(&imu))
    }

    #[test]
    fn a_still_seated_base_is_found_from_the_rear_feet_and_the_imu_despite_yaw_drift() {
        let model = locoman_model::assets::locoman();
        let mut est = SeatedEstimator::new(&model).unwrap();
        let r0 = rpy_to_matrix(0.01, -1.75, 0.3);
        let p0 = Vec3::new(0.2, -0.1, 0.37);
        let (joints, quat) = seated(&model, r0, 0.7);
        let zeros = vec![0.0; joints.len()];
        let readings = |quat| ImuLegReadings {
            joints_q: &joints,
            joints_dq: &zeros,
            orientation_xyzw: quat,
            gyro_b: [0.0; 3],
            accelerometer_b: [0.0, 0.0, 9.81],
            foot_forces: [0.0, 0.0, 20.0, 20.0],
        };
        est.reset(&readings(quat), (p0, r0)).unwrap();
        let p = Vec3::new(est.q[0], est.q[1], est.q[2]);
        assert!((p - p0).norm() < 1e-12, "{p} vs {p0}");
        // The IMU's yaw drifts by 0.05 rad: the feet keep the heading.
        let (_, drifted) = seated(&model, r0, 0.75);
        est.update(&readings(drifted), 0.0025).unwrap();
        let r = quat_xyzw_to_matrix(est.q[3], est.q[4], est.q[5], est.q[6]);
        let p = Vec3::new(est.q[0], est.q[1], est.q[2]);
        assert!((r - r0).norm() < 1e-9, "{r}");
        assert!((p - p0).norm() < 1e-9, "{p} vs {p0}");
        assert!(est.v[..6].iter().all(|x| x.abs() < 1e-12));
    }

    #[test]
    fn the_attitude_jitter_of_the_imu_averages_out() {
        let model = locoman_model::assets::locoman();
        let mut est = SeatedEstimator::new(&model).unwrap();
        let r0 = rpy_to_matrix(0.0, -1.75, 0.0);
        let (joints, _) = seated(&model, r0, 0.0);
        let zeros = vec![0.0; joints.len()];
        let mut seed = 7u64;
        let mut jitter = || {
            seed = seed
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            ((seed >> 11) as f64 / (1u64 << 53) as f64 - 0.5) * 0.01
        };
        let mut worst: f64 = 0.0;
        for k in 0..800 {
            let noisy = r0 * exp_so3(&Vec3::new(jitter(), jitter(), jitter()));
            let readings = ImuLegReadings {
                joints_q: &joints,
                joints_dq: &zeros,
                orientation_xyzw: matrix_to_quat_xyzw(&noisy),
                gyro_b: [0.0; 3],
                accelerometer_b: [0.0; 3],
                foot_forces: [0.0; 4],
            };
            if k == 0 {
                est.reset(&readings, (Vec3::zeros(), r0)).unwrap();
            } else {
                est.update(&readings, 0.0025).unwrap();
            }
            let r = quat_xyzw_to_matrix(est.q[3], est.q[4], est.q[5], est.q[6]);
            if k > 400 {
                worst = worst.max(log_so3(&(r * r0.transpose())).norm());
            }
        }
        // The jitter is up to 5 mrad per axis; filtered, the error stays well below.
        assert!(worst < 1e-3, "{worst}");
    }

    #[test]
    fn the_base_velocity_keeps_the_rear_feet_still() {
        let model = locoman_model::assets::locoman();
        let mut est = SeatedEstimator::new(&model).unwrap();
        let r0 = rpy_to_matrix(0.0, -1.75, 0.0);
        let (joints, quat) = seated(&model, r0, 0.0);
        // The rear thighs open at 0.1 rad/s: the base turns about the rear hips.
        let dq: Vec<f64> = model
            .actuated_joints()
            .map(|j| {
                let rear = j.name.starts_with("3_") || j.name.starts_with("4_");
                if rear && j.name.ends_with("thigh_joint") {
                    0.1
                } else {
                    0.0
                }
            })
            .collect();
        let readings = ImuLegReadings {
            joints_q: &joints,
            joints_dq: &dq,
            orientation_xyzw: quat,
            gyro_b: [0.0, -0.1, 0.0],
            accelerometer_b: [0.0, 0.0, 9.81],
            foot_forces: [0.0; 4],
        };
        est.reset(&readings, (Vec3::zeros(), r0)).unwrap();
        // Velocity of each rear foot in the world: R (v_b + ω × b + ḃ) = 0.
        let mut legs = Legs::new(&model).unwrap();
        let feet = legs.measure(&joints, &dq).unwrap();
        let v = Vec3::new(est.v[0], est.v[1], est.v[2]);
        let w = Vec3::new(est.v[3], est.v[4], est.v[5]);
        for k in REAR {
            let foot = v + w.cross(&feet.pos[k]) + feet.vel[k];
            assert!(foot.norm() < 1e-9, "rear foot {k} moves at {foot}");
        }
    }

    #[test]
    fn bad_readings_are_errors() {
        let model = locoman_model::assets::locoman();
        let mut est = SeatedEstimator::new(&model).unwrap();
        let (joints, quat) = seated(&model, Mat3::identity(), 0.0);
        let zeros = vec![0.0; joints.len()];
        let mut readings = ImuLegReadings {
            joints_q: &joints,
            joints_dq: &zeros,
            orientation_xyzw: quat,
            gyro_b: [0.0; 3],
            accelerometer_b: [0.0; 3],
            foot_forces: [0.0; 4],
        };
        assert!(matches!(
            est.update(&readings, 0.0025),
            Err(EstimatorError::NotReset)
        ));
        readings.orientation_xyzw = [0.0, 0.0, 0.0, 2.0];
        assert!(est
            .reset(&readings, (Vec3::zeros(), Mat3::identity()))
            .is_err());
        readings.orientation_xyzw = quat;
        est.reset(&readings, (Vec3::zeros(), Mat3::identity()))
            .unwrap();
        readings.gyro_b = [f64::NAN, 0.0, 0.0];
        assert!(est.update(&readings, 0.0025).is_err());
    }
}
