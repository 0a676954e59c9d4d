//! Where the state the controllers run on comes from: the estimator policy (the default, and
//! the only one on hardware), the simulator's ground truth (tests and experiments that measure
//! the controller alone), or a source of the caller's own (an estimator under test).

use crate::runtime::RuntimeError;
use locoman_estimation::{ActiveEstimator, EstimatorPolicy, Support};
use locoman_model::Model;
use locoman_robot::{GroundTruth, SensorReadings};

/// A source of the configuration `q` and velocity `v` (model convention) for the controllers.
pub trait StateSource {
    /// Updates the state from this tick's readings (and the backend's ground truth, where it
    /// has one), for a robot on `support`, `dt` (s) after the last update.
    fn update(
        &mut self,
        readings: &SensorReadings,
        truth: Option<&GroundTruth>,
        dt: f64,
        support: Support,
    ) -> Result<(), RuntimeError>;
    /// The configuration, once updated.
    fn q(&self) -> &[f64];
    /// The velocity.
    fn v(&self) -> &[f64];
    /// Which estimator produced it, when it is an estimate of the policy.
    fn estimator(&self) -> Option<ActiveEstimator> {
        None
    }
    /// Forgets the state: the next update starts afresh (after an e-stop).
    fn restart(&mut self) {}
}

impl StateSource for EstimatorPolicy {
    fn update(
        &mut self,
        readings: &SensorReadings,
        _truth: Option<&GroundTruth>,
        dt: f64,
        support: Support,
    ) -> Result<(), RuntimeError> {
        Ok(EstimatorPolicy::update(self, readings, dt, support)?)
    }
    fn q(&self) -> &[f64] {
        EstimatorPolicy::q(self)
    }
    fn v(&self) -> &[f64] {
        EstimatorPolicy::v(self)
    }
    fn estimator(&self) -> Option<ActiveEstimator> {
        self.active()
    }
    fn restart(&mut self) {
        self.stop();
    }
}

/// The simulator's true state (a backend without ground truth is an error).
#[derive(Debug, Clone)]
pub struct GroundTruthState {
    q: Vec<f64>,
    v: Vec<f64>,
}

impl GroundTruthState {
    /// For `model`.
    pub fn new(model: &Model) -> Self {
        Self {
            q: model.neutral_configuration(),
            v: vec![0.0; model.nv],
        }
    }
}

impl StateSource for GroundTruthState {
    fn update(
        &mut self,
        _readings: &SensorReadings,
        truth: Option<&GroundTruth>,
        _dt: f64,
        _support: Support,
    ) -> Result<(), RuntimeError> {
        let t = truth.ok_or(RuntimeError::NoGroundTruth)?;
        if t.q.len() != self.q.len() || t.v.len() != self.v.len() {
            return Err(RuntimeError::Config(format!(
                "ground truth of {} / {} coordinates for a model of {} / {}",
                t.q.len(),
                t.v.len(),
                self.q.len(),
                self.v.len()
            )));
        }
        self.q.copy_from_slice(&t.q);
        self.v.copy_from_slice(&t.v);
        Ok(())
    }
    fn q(&self) -> &[f64] {
        &self.q
    }
    fn v(&self) -> &[f64] {
        &self.v
    }
}
