//! # locoman-estimation
//!
//! State estimation, between the robot backends and the controller: on hardware there is no
//! ground truth, so the controller runs on estimated `(q, v)` (paper appendix C, Table III's last
//! column).
//!
//! * [`kinematic`]: the manipulation modes' estimator. At mode entry the world frame is set to
//!   the base frame and the stance feet are recorded; each tick the base pose is the proper
//!   rigid fit (Kabsch / orthogonal Procrustes) of the current foot positions onto the recorded
//!   ones, and the base twist the least-squares solution that keeps the stance feet still.
//! * [`kalman`]: the locomotion modes' estimator: IMU orientation in a zero-yaw world and a
//!   linear Kalman filter over base position, base velocity and foot positions, trusting each
//!   foot's measurements by its contact force.
//! * [`policy`]: which of them drives the controller, switched by the robot's support (paper
//!   Table III), as one typed state.
//! * [`seated`]: the bimanual mode's estimator, seated on the rear legs: roll and pitch from
//!   the IMU, yaw and position from the two rear feet, which stay put.

#![forbid(unsafe_code)]
#![warn(missing_docs)]

pub mod kalman;
pub mod kinematic;
mod legs;
pub mod policy;
pub mod seated;

pub use kalman::{ImuLegReadings, KalmanConfig, KalmanEstimator};
pub use kinematic::{EstimatorError, KinematicEstimator};
pub use policy::{ActiveEstimator, EstimatorPolicy, Support};
pub use seated::SeatedEstimator;
