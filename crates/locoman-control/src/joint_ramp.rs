//! A slow joint-space move from where the joints are to a pose: the controlled sit-down of a
//! controller that keeps refusing, and the slow stand-up that recovers a robot from lying.
//!
//! Every joint follows the same smooth quintic `s(τ) = 10τ³ − 15τ⁴ + 6τ⁵` from its start angle
//! to its goal over `duration` (zero velocity and acceleration at both ends), then holds the
//! goal. The command is a joint PD on that path with the manipulation gains of
//! [`joint_gains`](crate::joint_pd::joint_gains) and a weight-holding feed-forward blended along
//! the same `s` from that of the start pose to that of the goal (both computed when the move is
//! made, so a tick allocates nothing), so a robot standing on its feet folds down (or a lying
//! one unfolds) without a jolt, on any backend.

use crate::joint_pd::{actuated_roles, pd_command, standing_feedforward, GainSet};
use locoman_model::layout::JointRole;
use locoman_model::{assets, Model};
use locoman_robot::RobotCommand;

/// How long the controlled sit-down takes, s.
pub const SIT_DOWN_S: f64 = 2.0;
/// How long the slow stand-up from lying takes, s.
pub const STAND_UP_S: f64 = 3.0;

/// A joint-space move (see the module docs). Allocates when made, not per tick.
#[derive(Debug, Clone, PartialEq)]
pub struct JointRamp {
    from: Vec<f64>,
    to: Vec<f64>,
    started_at: f64,
    duration: f64,
    tau_from: Vec<f64>,
    tau_to: Vec<f64>,
    q: Vec<f64>,
    dq: Vec<f64>,
    tau: Vec<f64>,
    roles: Vec<Option<JointRole>>,
}

/// The quintic blend and its time derivative (per unit τ).
fn quintic(tau: f64) -> (f64, f64) {
    let t = tau.clamp(0.0, 1.0);
    let s = t * t * t * (10.0 + t * (-15.0 + 6.0 * t));
    let ds = 30.0 * t * t * (1.0 - t) * (1.0 - t);
    (s, ds)
}

impl JointRamp {
    /// A move of `model`'s actuated joints (model order) from `from` to `to` (rad), starting
    /// at `started_at` (s) and lasting `duration` (s, at least one microsecond). Angles that
    /// are not finite in `from` start at the goal (nothing to move from).
    pub fn new(model: &Model, from: &[f64], to: &[f64], started_at: f64, duration: f64) -> Self {
        let from: Vec<f64> = from
            .iter()
            .zip(to)
            .map(|(a, b)| if a.is_finite() { *a } else { *b })
            .collect();
        let weight = |angles: &[f64]| {
            let mut q = assets::standing_configuration(model, 0.28);
            for (j, a) in model.actuated_joints().zip(angles) {
                q[j.idx_q] = *a;
            }
            standing_feedforward(model, &q)
        };
        Self {
            tau_from: weight(&from),
            tau_to: weight(to),
            from,
            to: to.to_vec(),
            started_at,
            duration: duration.max(1e-6),
            q: to.to_vec(),
            dq: vec![0.0; to.len()],
            tau: vec![0.0; to.len()],
            roles: actuated_roles(model),
        }
    }

    /// The controlled sit-down of `model` from joint angles `from`: to the lying pose of
    /// [`assets::lying_joint_angles`] in [`SIT_DOWN_S`].
    ///
    /// ```
    /// use locoman_control::joint_ramp::{JointRamp, SIT_DOWN_S};
    /// use locoman_model::assets;
    ///
    /// let model = assets::locoman();
    /// let standing = assets::standing_joint_angles(&model);
    /// let mut ramp = JointRamp::sit_down(&model, &standing, 10.0);
    /// let (q, dq, _) = ramp.sample(10.0);
    /// assert_eq!((q[1], dq[1]), (standing[1], 0.0)); // starts where the joints are, at rest
    /// assert!(ramp.done(10.0 + SIT_DOWN_S));
    /// assert_eq!(ramp.sample(20.0).0, &assets::lying_joint_angles(&model)[..]);
    /// ```
    pub fn sit_down(model: &Model, from: &[f64], started_at: f64) -> Self {
        Self::new(
            model,
            from,
            &assets::lying_joint_angles(model),
            started_at,
            SIT_DOWN_S,
        )
    }

    /// The slow stand-up of `model` from joint angles `from` (lying): to the standing pose of
    /// [`assets::standing_joint_angles`] in [`STAND_UP_S`].
    pub fn stand_up(model: &Model, from: &[f64], started_at: f64) -> Self {
        Self::new(
            model,
            from,
            &assets::standing_joint_angles(model),
            started_at,
            STAND_UP_S,
        )
    }

    /// Whether the move is over at `time` (s): the goal is being held.
    pub fn done(&self, time: f64) -> bool {
        time - self.started_at >= self.duration
    }

    /// The goal angles, rad.
    pub fn goal(&self) -> &[f64] {
        &self.to
    }

    /// The path's angles (rad), rates (rad/s) and feed-forward torques (N·m) at `time` (s).
    pub fn sample(&mut self, time: f64) -> (&[f64], &[f64], &[f64]) {
        let (s, ds) = quintic((time - self.started_at) / self.duration);
        for k in 0..self.to.len() {
            let span = self.to[k] - self.from[k];
            self.q[k] = self.from[k] + span * s;
            self.dq[k] = span * ds / self.duration;
            self.tau[k] = self.tau_from[k] + (self.tau_to[k] - self.tau_from[k]) * s;
        }
        (&self.q, &self.dq, &self.tau)
    }

    /// The joint command at `time` (s), jaws at `jaws` (rad).
    pub fn command(&mut self, time: f64, jaws: [f64; 2]) -> RobotCommand {
        self.sample(time);
        let mut c = pd_command(
            &self.roles,
            &self.q,
            &self.dq,
            &self.tau,
            GainSet::Manipulation,
        );
        c.gripper_jaws = jaws;
        c
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_ramp_starts_and_ends_at_rest_and_holds_the_goal() {
        let model = assets::locoman();
        let n = model.actuated_joints().count();
        let mut from = vec![0.0; n];
        let mut to = vec![1.0; n];
        (from[1], to[1], from[2], to[2]) = (1.0, -1.0, f64::NAN, 0.5);
        let mut r = JointRamp::new(&model, &from, &to, 2.0, 2.0);
        let (q, dq, _) = r.sample(2.0);
        assert_eq!((&q[..3], &dq[..3]), (&[0.0, 1.0, 0.5][..], &[0.0; 3][..]));
        let (q, dq, _) = r.sample(3.0);
        assert!((q[0] - 0.5).abs() < 1e-12 && (q[1] - 0.0).abs() < 1e-12);
        // Peak rate of the quintic: 15/8 of the mean.
        assert!((dq[0] - 15.0 / 8.0 * 0.5).abs() < 1e-12);
        assert!(!r.done(3.9) && r.done(4.0));
        let (q, dq, _) = r.sample(10.0);
        assert_eq!((&q[..3], &dq[..3]), (&[1.0, -1.0, 0.5][..], &[0.0; 3][..]));
    }
}
