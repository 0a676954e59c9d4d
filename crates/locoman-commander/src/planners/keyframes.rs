//! Joint-space keyframe trajectories for the legs: the bimanual stand-up and sit-down.
//!
//! The reference replays joint recordings of Unitree's own controller that were never
//! published (docs/reference-notes.md §9). Ours are keyframes: a list of symmetric leg poses `(thigh, calf)` for
//! the front and the rear pair, each reached at the end of its `duration` along the Bézier
//! profile `s = 3u² − 2u³` (the switch tables' one) from the previous one, so every leg starts and stops each segment at rest.
//! The hips hold abduction 0. The first segment starts from each leg's own measured angles, so
//! the trajectory begins where the robot is. The stand-up's keyframes come from a search over
//! simulated rollouts (`locoman plan-standup`, docs/commander.md); the sit-down's are designed
//! by hand and quasi-static.

use serde::{Deserialize, Serialize};

/// One keyframe: the leg angles reached `duration` seconds after the previous keyframe.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LegKeyframe {
    /// Time to reach this keyframe from the previous one, s (> 0).
    pub duration: f64,
    /// Front legs `(thigh, calf)`, rad.
    pub front: [f64; 2],
    /// Rear legs `(thigh, calf)`, rad.
    pub rear: [f64; 2],
}

/// A keyframe trajectory of the four legs with the joint PD gains it is tracked with.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LegKeyframes {
    /// Joint stiffness of every leg joint while this trajectory runs, N·m/rad.
    pub kp: f64,
    /// Joint damping, N·m·s/rad.
    pub kd: f64,
    /// The keyframes, in order.
    #[serde(rename = "keyframe")]
    pub keyframes: Vec<LegKeyframe>,
}

/// Per-leg joint values `[hip, thigh, calf]` in leg order FR, FL, RR, RL.
pub type LegAngles = [[f64; 3]; 4];

/// Why a keyframe trajectory was refused.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum KeyframeError {
    /// No keyframe at all.
    #[error("{what}: no keyframe")]
    Empty {
        /// Which trajectory.
        what: String,
    },
    /// A value is not finite, a duration not positive, or a gain negative.
    #[error("{what}: keyframe {index}: {reason}")]
    Bad {
        /// Which trajectory.
        what: String,
        /// Keyframe number, from 1 (0 for the gains).
        index: usize,
        /// What is wrong.
        reason: String,
    },
    /// An angle outside the joint's limits.
    #[error("{what}: keyframe {index}: {joint} = {value} rad is outside [{lower}, {upper}]")]
    OutOfLimits {
        /// Which trajectory.
        what: String,
        /// Keyframe number, from 1.
        index: usize,
        /// `front thigh`, `rear calf`…
        joint: &'static str,
        /// The angle.
        value: f64,
        /// Lower limit, rad.
        lower: f64,
        /// Upper limit, rad.
        upper: f64,
    },
}

impl LegKeyframes {
    /// Total duration, s.
    pub fn duration(&self) -> f64 {
        self.keyframes.iter().map(|k| k.duration).sum()
    }

    /// The last keyframe's pose (where the trajectory ends).
    pub fn last(&self) -> Option<&LegKeyframe> {
        self.keyframes.last()
    }

    /// Checks durations, gains and angles (`thigh` and `calf` are the joints' `(lower, upper)`
    /// limits, rad); `what` names the trajectory in errors.
    pub fn validate(
        &self,
        what: &str,
        thigh: (f64, f64),
        calf: (f64, f64),
    ) -> Result<(), KeyframeError> {
        let bad = |index: usize, reason: String| KeyframeError::Bad {
            what: what.into(),
            index,
            reason,
        };
        if self.keyframes.is_empty() {
            return Err(KeyframeError::Empty { what: what.into() });
        }
        if !(self.kp.is_finite() && self.kp >= 0.0 && self.kd.is_finite() && self.kd >= 0.0) {
            return Err(bad(
                0,
                format!(
                    "gains kp = {}, kd = {} must be finite and ≥ 0",
                    self.kp, self.kd
                ),
            ));
        }
        for (i, k) in self.keyframes.iter().enumerate() {
            if !(k.duration.is_finite() && k.duration > 0.0) {
                return Err(bad(
                    i + 1,
                    format!("duration = {} s must be positive", k.duration),
                ));
            }
            let angles = [
                ("front thigh", k.front[0], thigh),
                ("front calf", k.front[1], calf),
                ("rear thigh", k.rear[0], thigh),
                ("rear calf", k.rear[1], calf),
            ];
            for (joint, value, (lower, upper)) in angles {
                if !(value.is_finite() && (lower..=upper).contains(&value)) {
                    return Err(KeyframeError::OutOfLimits {
                        what: what.into(),
                        index: i + 1,
                        joint,
                        value,
                        lower,
                        upper,
                    });
                }
            }
        }
        Ok(())
    }

    /// Leg angles and rates `(q, q̇)` at time `t` (s) after the start, starting from `start`;
    /// before 0 the start, after the end the last keyframe (at rest).
    pub fn sample(&self, start: &LegAngles, t: f64) -> (LegAngles, LegAngles) {
        let mut from = *start;
        let mut elapsed = 0.0;
        for k in &self.keyframes {
            let to = pose_of(k);
            if t < elapsed + k.duration {
                let (s, ds, _) = super::bezier_profile((t - elapsed) / k.duration);
                let ds = ds / k.duration;
                let mut q = [[0.0; 3]; 4];
                let mut dq = [[0.0; 3]; 4];
                for leg in 0..4 {
                    for j in 0..3 {
                        q[leg][j] = from[leg][j] + s * (to[leg][j] - from[leg][j]);
                        dq[leg][j] = ds * (to[leg][j] - from[leg][j]);
                    }
                }
                return (q, dq);
            }
            elapsed += k.duration;
            from = to;
        }
        (from, [[0.0; 3]; 4])
    }
}

/// A keyframe as per-leg angles (hips at 0).
pub fn pose_of(k: &LegKeyframe) -> LegAngles {
    let [ft, fc] = k.front;
    let [rt, rc] = k.rear;
    [[0.0, ft, fc], [0.0, ft, fc], [0.0, rt, rc], [0.0, rt, rc]]
}

#[cfg(test)]
mod tests {
    use super::*;

    fn two() -> LegKeyframes {
        LegKeyframes {
            kp: 100.0,
            kd: 1.0,
            keyframes: vec![
                LegKeyframe {
                    duration: 1.0,
                    front: [1.0, -2.0],
                    rear: [2.0, -2.0],
                },
                LegKeyframe {
                    duration: 0.5,
                    front: [0.5, -1.0],
                    rear: [2.0, -2.5],
                },
            ],
        }
    }

    #[test]
    fn starts_at_the_measured_angles_passes_each_keyframe_at_rest_and_holds_the_last() {
        let k = two();
        let start = [
            [0.1, 0.9, -1.8],
            [-0.1, 0.8, -1.7],
            [0.0, 0.9, -1.8],
            [0.0, 0.9, -1.8],
        ];
        let (q, dq) = k.sample(&start, 0.0);
        assert_eq!(q, start);
        assert!(dq.iter().flatten().all(|x| x.abs() < 1e-12));
        let (q, dq) = k.sample(&start, 1.0);
        assert_eq!(q, pose_of(&k.keyframes[0]));
        assert!(dq.iter().flatten().all(|x| x.abs() < 1e-12));
        let (q, dq) = k.sample(&start, 7.0);
        assert_eq!(q, pose_of(&k.keyframes[1]));
        assert!(dq.iter().flatten().all(|x| *x == 0.0));
        assert_eq!(k.duration(), 1.5);
    }

    #[test]
    fn rates_are_the_derivative_of_the_angles() {
        let k = two();
        let start = [[0.0, 0.9, -1.8]; 4];
        for t in [0.1, 0.4, 0.77, 1.2, 1.41] {
            let h = 1e-6;
            let (qp, _) = k.sample(&start, t + h);
            let (qm, _) = k.sample(&start, t - h);
            let (_, dq) = k.sample(&start, t);
            for leg in 0..4 {
                for j in 0..3 {
                    let fd = (qp[leg][j] - qm[leg][j]) / (2.0 * h);
                    assert!(
                        (fd - dq[leg][j]).abs() < 1e-6,
                        "t {t}: {fd} vs {}",
                        dq[leg][j]
                    );
                }
            }
        }
    }

    #[test]
    fn bad_trajectories_are_refused_with_the_keyframe_named() {
        let limits = ((-0.686, 4.501), (-2.818, -0.888));
        assert!(two().validate("t", limits.0, limits.1).is_ok());
        let mut k = two();
        k.keyframes[1].rear[1] = -3.0;
        let e = k.validate("stand_up", limits.0, limits.1).unwrap_err();
        assert!(e.to_string().contains("keyframe 2: rear calf"), "{e}");
        let mut k = two();
        k.keyframes[0].duration = 0.0;
        assert!(matches!(
            k.validate("t", limits.0, limits.1),
            Err(KeyframeError::Bad { index: 1, .. })
        ));
        let mut k = two();
        k.kp = f64::NAN;
        assert!(k.validate("t", limits.0, limits.1).is_err());
        k.keyframes.clear();
        assert!(matches!(
            k.validate("t", limits.0, limits.1),
            Err(KeyframeError::Empty { .. })
        ));
    }
}
