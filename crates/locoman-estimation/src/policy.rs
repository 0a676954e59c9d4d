//! Which estimator drives the controller, switched by what the robot is doing (paper
//! Table III): one typed state instead of flags spread over the caller.
//!
//! The Kalman filter runs all the time and drives the controller on four feet and while
//! trotting ([`ActiveEstimator::Kalman`]). When one front limb lifts (single-foot and
//! single-gripper modes), the kinematics-based estimator is reset on the three stance feet and
//! drives the controller until the limb is down again ([`ActiveEstimator::Kinematic`]; a caller
//! may ask for it on any set of still feet, e.g. four while the torso alone moves); its
//! world is carried into the filter's through the filter's base pose at the reset, so the
//! estimate does not jump on entry. Seated on the rear legs (bimanual mode), the seated
//! estimator (IMU attitude, rear feet) takes over from the filter's pose the same way
//! ([`ActiveEstimator::Seated`]). On leaving either, the controller returns to the filter; the
//! difference is the two estimators' disagreement, typically below a millimetre.

use crate::{
    EstimatorError, ImuLegReadings, KalmanConfig, KalmanEstimator, KinematicEstimator,
    SeatedEstimator,
};
use locoman_model::spatial::{quat_xyzw_to_matrix, Mat3, Vec3};
use locoman_model::Model;
use locoman_robot::SensorReadings;

/// What the robot's support asks of the estimation this tick (the caller maps its mode to it).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Support {
    /// Four feet, or trotting: the Kalman filter.
    Legs,
    /// The feet of `stance` (FR, FL, RR, RL) down and still, as in the manipulation modes
    /// (three feet, one front limb lifted): the kinematic estimator, reset when the set changes.
    Kinematic {
        /// Which feet are down.
        stance: [bool; 4],
    },
    /// Seated on the rear legs: the seated estimator.
    Seated,
}

/// The estimator whose estimate drives the controller.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum ActiveEstimator {
    /// The Kalman filter.
    Kalman,
    /// The kinematics-based estimator, its world placed in the filter's at its reset.
    Kinematic {
        /// The feet it stands on.
        stance: [bool; 4],
        /// Its world's origin in the filter's world, m.
        origin_w: Vec3,
        /// Its world's orientation in the filter's world.
        rotation_w: Mat3,
    },
    /// The seated estimator.
    Seated,
}

impl ActiveEstimator {
    /// A short name (`kalman`, `kinematic`, `seated`) for logs.
    pub fn name(&self) -> &'static str {
        match self {
            Self::Kalman => "kalman",
            Self::Kinematic { .. } => "kinematic",
            Self::Seated => "seated",
        }
    }
}

/// The three estimators and the switching between them.
pub struct EstimatorPolicy {
    kalman: KalmanEstimator,
    kinematic: KinematicEstimator,
    seated: SeatedEstimator,
    active: Option<ActiveEstimator>,
    q: Vec<f64>,
    v: Vec<f64>,
}

impl EstimatorPolicy {
    /// The estimators of `model`; nothing is estimated before [`EstimatorPolicy::start`].
    pub fn new(model: &Model, kalman: KalmanConfig) -> Result<Self, EstimatorError> {
        Ok(Self {
            kalman: KalmanEstimator::new(model, kalman)?,
            kinematic: KinematicEstimator::new(model)?,
            seated: SeatedEstimator::new(model)?,
            active: None,
            q: model.neutral_configuration(),
            v: vec![0.0; model.nv],
        })
    }

    /// Starts the Kalman filter on `readings` (the robot standing on four feet).
    pub fn start(&mut self, readings: &SensorReadings) -> Result<(), EstimatorError> {
        self.kalman.reset(&ImuLegReadings::from(readings))?;
        self.q.copy_from_slice(&self.kalman.q);
        self.v.copy_from_slice(&self.kalman.v);
        self.active = Some(ActiveEstimator::Kalman);
        Ok(())
    }

    /// Forgets the estimate: the next [`EstimatorPolicy::update`] starts the filter afresh.
    pub fn stop(&mut self) {
        self.active = None;
    }

    /// Whether [`EstimatorPolicy::start`] has run.
    pub fn started(&self) -> bool {
        self.active.is_some()
    }

    /// The estimator driving the controller, once started.
    pub fn active(&self) -> Option<ActiveEstimator> {
        self.active
    }

    /// Advances the filter by `dt` (s) on `readings`, switches estimator for `support` (see the
    /// module docs) and updates the estimate. Starts the filter if it has not been.
    pub fn update(
        &mut self,
        readings: &SensorReadings,
        dt: f64,
        support: Support,
    ) -> Result<(), EstimatorError> {
        let imu = ImuLegReadings::from(readings);
        if self.active.is_none() {
            return self.start(readings);
        }
        self.kalman.update(&imu, dt)?;
        let filter_pose = || {
            let q = &self.kalman.q;
            (
                Vec3::new(q[0], q[1], q[2]),
                quat_xyzw_to_matrix(q[3], q[4], q[5], q[6]),
            )
        };
        let next = match (support, self.active.expect("started")) {
            (Support::Seated, ActiveEstimator::Seated) => {
                self.seated.update(&imu, dt)?;
                ActiveEstimator::Seated
            }
            (Support::Seated, _) => {
                self.seated.reset(&imu, filter_pose())?;
                ActiveEstimator::Seated
            }
            (Support::Kinematic { stance }, a @ ActiveEstimator::Kinematic { stance: s, .. })
                if s == stance =>
            {
                a
            }
            (Support::Kinematic { stance }, _) => {
                let (origin_w, rotation_w) = filter_pose();
                self.kinematic.reset(
                    &readings.q,
                    stance,
                    Some(rotation_w.transpose() * Vec3::z()),
                )?;
                ActiveEstimator::Kinematic {
                    stance,
                    origin_w,
                    rotation_w,
                }
            }
            (Support::Legs, _) => ActiveEstimator::Kalman,
        };
        match next {
            ActiveEstimator::Kalman => {
                self.q.copy_from_slice(&self.kalman.q);
                self.v.copy_from_slice(&self.kalman.v);
            }
            ActiveEstimator::Kinematic {
                origin_w,
                rotation_w,
                ..
            } => {
                self.kinematic.update(&readings.q, &readings.dq)?;
                self.kinematic.q_in((origin_w, rotation_w), &mut self.q);
                self.v.copy_from_slice(&self.kinematic.v);
            }
            ActiveEstimator::Seated => {
                self.q.copy_from_slice(&self.seated.q);
                self.v.copy_from_slice(&self.seated.v);
            }
        }
        self.active = Some(next);
        Ok(())
    }

    /// The estimated configuration (model convention), in the filter's world.
    pub fn q(&self) -> &[f64] {
        &self.q
    }

    /// The estimated velocity (model convention).
    pub fn v(&self) -> &[f64] {
        &self.v
    }

    /// The Kalman filter (it runs in every mode).
    pub fn kalman(&self) -> &KalmanEstimator {
        &self.kalman
    }
}
