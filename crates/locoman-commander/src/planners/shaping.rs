//! Jerk- and acceleration-limited shaping of a commanded value (one axis): the tracked value
//! follows a goal that may jump, with its rate of change at most `A` and that rate's own rate
//! at most `J`, and comes to rest on the goal without overshoot.
//!
//! Each step aims the acceleration at `sign(ẽ)·min(A, √(2J|ẽ|))`, where
//! `ẽ = e − a|a|/(2J)` is the error left once the present acceleration `a` is brought to zero at
//! the jerk limit, and moves the acceleration towards it by at most `J·dt`. Near the goal the
//! aim shrinks with the square root of the error (the time-optimal braking curve), so the value
//! settles instead of chattering; within a hair of the goal at near-zero acceleration it lands
//! on it exactly.

/// One shaped axis: its value and rate of change.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct JerkLimited {
    /// The tracked value.
    pub value: f64,
    /// Its rate of change, per s.
    pub rate: f64,
}

impl JerkLimited {
    /// Advances `dt` (s) towards `goal` with rate limit `max_rate` (> 0, per s) and jerk limit
    /// `max_jerk` (> 0, per s²); returns the rate taken over the step.
    pub fn step(&mut self, goal: f64, max_rate: f64, max_jerk: f64, dt: f64) -> f64 {
        if dt <= 0.0 || !goal.is_finite() {
            return self.rate;
        }
        let e = goal - self.value;
        let a = self.rate;
        // Landing: within what one step at the jerk limit can resolve, and nearly at rest.
        if e.abs() <= max_jerk * dt * dt && a.abs() <= max_jerk * dt {
            self.value = goal;
            self.rate = 0.0;
            return 0.0;
        }
        let left = e - a * a.abs() / (2.0 * max_jerk);
        let aim = left.signum() * (2.0 * max_jerk * left.abs()).sqrt().min(max_rate);
        let next = a + (aim - a).clamp(-max_jerk * dt, max_jerk * dt);
        let next = next.clamp(-max_rate, max_rate);
        self.value += 0.5 * (a + next) * dt;
        self.rate = next;
        next
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    proptest! {
        /// From any start at rest to any goal: the rate stays within its limit, the jerk within
        /// its, the value never passes the goal by more than a step's worth, and it lands on the
        /// goal within the time a trapezoid with jerk ramps needs (plus a margin).
        #[test]
        fn it_respects_both_limits_and_lands_on_the_goal(
            start in -1.0f64..1.0,
            goal in -1.0f64..1.0,
            max_rate in 0.1f64..2.0,
            max_jerk in 0.5f64..10.0,
        ) {
            let dt = 0.0025;
            let mut s = JerkLimited { value: start, rate: 0.0 };
            let span = (goal - start).abs();
            let bound = span / max_rate + 2.0 * max_rate / max_jerk + 4.0 * (span / max_jerk).cbrt() + 0.5;
            let mut landed = None;
            let mut last = 0.0;
            for k in 0..((bound + 1.0) / dt) as usize {
                let a = s.step(goal, max_rate, max_jerk, dt);
                prop_assert!(a.abs() <= max_rate + 1e-9);
                prop_assert!((a - last).abs() <= max_jerk * dt + 1e-9, "jerk {}", (a - last) / dt);
                last = a;
                let past = (s.value - goal) * (goal - start).signum();
                prop_assert!(past <= 1e-3 * span.max(1e-3) + max_jerk * dt * dt, "overshoot {past}");
                if landed.is_none() && s.value == goal && s.rate == 0.0 {
                    landed = Some(k as f64 * dt);
                }
            }
            let t = landed.expect("landed on the goal");
            prop_assert!(t <= bound, "landed after {t} s (bound {bound})");
            prop_assert_eq!(s.value, goal);
        }
    }
}
