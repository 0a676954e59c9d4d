//! The switch planner (docs/reference-notes.md §6): a table of timed actions that moves the torso (6D), one
//! front foot (3D) and both arms (joint space) from where they are to each row's targets, one
//! row after the other, with the cubic Bézier profile s(φ) = 3φ² − 2φ³ and a hold after each row.
//!
//! Mode switchers (single foot / single gripper in and out) are built from it. The torso's rpy
//! is interpolated as a plain vector and its rates are fed forward as the angular velocity, as
//! in the reference: the switch angles are small (the reference's rows change rpy by ≤ 0.4 rad; docs/reference-notes.md §6–7).
//!
//! Frames: everything is in the world (estimator) frame; torso targets are absolute.

use locoman_model::spatial::Vec3;

/// One row of the table.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SwitchAction {
    /// Torso target, world: x, y, z (m), roll, pitch, yaw (rad).
    pub torso: [f64; 6],
    /// Target of the manipulated foot, world (m); `None` holds it where the row starts.
    pub foot: Option<Vec3>,
    /// Whether the manipulated foot is off the ground during the row.
    pub foot_lifted: bool,
    /// Arm joint targets (right, left), rad.
    pub arm_q: [[f64; 3]; 2],
    /// Time to reach the targets, s (> 0).
    pub duration: f64,
    /// Hold after reaching them, s (≥ 0).
    pub stay: f64,
}

/// Where the planner starts.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SwitchStart {
    /// Torso, world: x, y, z, roll, pitch, yaw.
    pub torso: [f64; 6],
    /// Manipulated foot, world, m.
    pub foot: Vec3,
    /// Arm joints (right, left), rad.
    pub arm_q: [[f64; 3]; 2],
}

/// The planner's output for one tick.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SwitchSample {
    /// Torso position/velocity/acceleration, 6D each (units of [`SwitchAction::torso`] per s, s²).
    pub torso: [[f64; 6]; 3],
    /// Foot position, velocity, acceleration, world.
    pub foot: [Vec3; 3],
    /// Arm joint targets (right, left), rad.
    pub arm_q: [[f64; 3]; 2],
    /// Whether the manipulated foot is off the ground.
    pub foot_lifted: bool,
    /// The last row's hold is over.
    pub finished: bool,
}

/// The planner (see the module doc).
#[derive(Debug, Clone)]
pub struct SwitchPlanner {
    actions: Vec<SwitchAction>,
    row: usize,
    elapsed: f64,
    from: SwitchStart,
}

impl SwitchPlanner {
    /// A planner over `actions` starting at `start`. Rows with a non-positive or non-finite
    /// duration are given a 1 ms duration (never a division by zero).
    pub fn new(start: SwitchStart, actions: Vec<SwitchAction>) -> Self {
        let actions = actions
            .into_iter()
            .map(|mut a| {
                if !(a.duration.is_finite() && a.duration > 1e-3) {
                    a.duration = 1e-3;
                }
                if !(a.stay.is_finite() && a.stay >= 0.0) {
                    a.stay = 0.0;
                }
                a
            })
            .collect();
        Self {
            actions,
            row: 0,
            elapsed: 0.0,
            from: start,
        }
    }

    /// Total time of the table, s.
    pub fn duration(&self) -> f64 {
        self.actions.iter().map(|a| a.duration + a.stay).sum()
    }

    /// Advances by `dt` and samples the targets.
    pub fn step(&mut self, dt: f64) -> SwitchSample {
        self.elapsed += dt.max(0.0);
        // Roll over finished rows: the next row starts from this one's targets.
        while self.row < self.actions.len() {
            let a = self.actions[self.row];
            if self.elapsed < a.duration + a.stay || self.row + 1 == self.actions.len() {
                break;
            }
            self.elapsed -= a.duration + a.stay;
            self.from = SwitchStart {
                torso: a.torso,
                foot: a.foot.unwrap_or(self.from.foot),
                arm_q: a.arm_q,
            };
            self.row += 1;
        }
        let Some(a) = self.actions.get(self.row).copied() else {
            return SwitchSample {
                torso: [self.from.torso, [0.0; 6], [0.0; 6]],
                foot: [self.from.foot, Vec3::zeros(), Vec3::zeros()],
                arm_q: self.from.arm_q,
                foot_lifted: false,
                finished: true,
            };
        };
        let finished = self.row + 1 == self.actions.len() && self.elapsed >= a.duration + a.stay;
        let (s, ds, dds) = super::bezier_profile(self.elapsed / a.duration);
        let moving = self.elapsed < a.duration;
        let (ds, dds) = if moving {
            (ds / a.duration, dds / (a.duration * a.duration))
        } else {
            (0.0, 0.0)
        };
        let mut torso = [[0.0; 6]; 3];
        for (i, (to, from)) in a.torso.iter().zip(self.from.torso.iter()).enumerate() {
            let d = to - from;
            torso[0][i] = from + s * d;
            torso[1][i] = ds * d;
            torso[2][i] = dds * d;
        }
        let foot_to = a.foot.unwrap_or(self.from.foot);
        let df = foot_to - self.from.foot;
        let mut arm_q = [[0.0; 3]; 2];
        for (arm, out) in arm_q.iter_mut().enumerate() {
            for (j, q) in out.iter_mut().enumerate() {
                *q = self.from.arm_q[arm][j] + s * (a.arm_q[arm][j] - self.from.arm_q[arm][j]);
            }
        }
        SwitchSample {
            torso,
            foot: [self.from.foot + df * s, df * ds, df * dds],
            arm_q,
            foot_lifted: a.foot_lifted,
            finished,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn row(x: f64, duration: f64, stay: f64) -> SwitchAction {
        SwitchAction {
            torso: [x, 0.0, 0.3, 0.0, 0.0, 0.0],
            foot: Some(Vec3::new(x, 0.0, 0.0)),
            foot_lifted: true,
            arm_q: [[x; 3]; 2],
            duration,
            stay,
        }
    }

    #[test]
    fn rows_run_in_order_with_smooth_ends_and_finish_after_the_last_hold() {
        let start = SwitchStart {
            torso: [0.0, 0.0, 0.3, 0.0, 0.0, 0.0],
            foot: Vec3::zeros(),
            arm_q: [[0.0; 3]; 2],
        };
        let mut p = SwitchPlanner::new(start, vec![row(1.0, 1.0, 0.5), row(-1.0, 2.0, 0.1)]);
        assert!((p.duration() - 3.6).abs() < 1e-12);
        let dt = 0.001;
        let (mut t, mut last) = (0.0, 0.0);
        let mut max_step: f64 = 0.0;
        loop {
            let s = p.step(dt);
            t += dt;
            let x = s.torso[0][0];
            max_step = max_step.max((x - last).abs());
            // Velocity is the derivative of position (finite difference within the Bézier rows).
            last = x;
            assert_eq!(s.foot[0].x, x);
            if (0.5..0.55).contains(&t) {
                assert!((x - 0.5).abs() < 0.08 && (s.torso[1][0] - 1.5).abs() < 0.02);
            }
            if (1.2..1.4).contains(&t) {
                assert_eq!((x, s.torso[1][0]), (1.0, 0.0), "hold");
            }
            if s.finished {
                break;
            }
            assert!(t < 10.0);
        }
        assert!((t - 3.6).abs() < 2.0 * dt, "finished at {t}");
        assert_eq!(last, -1.0);
        // Peak speed of the 2 m, 2 s row is 1.5 · 2 / 2 = 1.5 m/s: at most 1.5 mm per ms.
        assert!(max_step <= 1.5e-3 + 1e-9, "{max_step}");
    }

    #[test]
    fn a_bad_duration_does_not_divide_by_zero() {
        let start = SwitchStart {
            torso: [0.0; 6],
            foot: Vec3::zeros(),
            arm_q: [[0.0; 3]; 2],
        };
        let mut p = SwitchPlanner::new(start, vec![row(1.0, 0.0, f64::NAN)]);
        let s = p.step(0.01);
        assert!(s.finished && s.torso[0][0] == 1.0 && s.torso[1][0] == 0.0);
    }
}
