//! Mode switchers between stance and the single-arm modes (docs/reference-notes.md §7), as
//! [`SwitchAction`] tables for the [`SwitchPlanner`](crate::planners::SwitchPlanner).
//!
//! Into single-foot / single-gripper (2.2 s / 3.2 s):
//! 1. on four feet, shift the torso 5 cm back, 3 cm away from the lifted leg and 2 cm up
//!    (1.0 s + 0.1 s hold);
//! 2. lift the foot 4 cm above where it stood; for the gripper mode unfold the arm at the same
//!    time (`joint_1` −π → −π/8, the others to 0; 2.0 s + 0.1 s; the foot mode takes 1.0 s).
//!
//! Back to stance (2.9 s / 4.8 s):
//! 1. fold the arm to its reset angles with the foot held (gripper mode 2.0 s, foot mode 0.1 s);
//! 2. bring the torso back to the mode's pose and the foot down on the point that mirrors the
//!    other front foot by the rear feet's lateral spacing (1.5 s);
//! 3. on four feet, centre the torso over the feet, level at the stance height it had before
//!    the switch (1.0 s).
//!
//! Where we differ from the reference: it redefines the world at each switch (estimator reset),
//! we keep one world frame and express the same offsets in the torso's heading frame; and step 3
//! returns to the pre-switch stance height instead of staying 2 cm up, so that repeated
//! switches do not ratchet the torso upwards.

use crate::fsm::Side;
use crate::planners::SwitchAction;
use locoman_model::assets::ARM_RESET_Q;
use locoman_model::spatial::{rpy_to_matrix, Vec3};

/// Torso shift before lifting a foot: back, away from the lifted leg, up (m, heading frame).
pub const TORSO_SHIFT: [f64; 3] = [-0.05, 0.03, 0.02];
/// Height the foot is lifted above where it stood, m.
pub const FOOT_LIFT: f64 = 0.04;
/// Arm angles of the manipulating arm once unfolded, rad.
pub const ARM_UNFOLDED_Q: [f64; 3] = [-std::f64::consts::PI / 8.0, 0.0, 0.0];
/// Hold after each row, s.
pub const STAY_S: f64 = 0.1;

/// What the single-arm mode manipulates.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Manipulated {
    /// The foot (the arm stays folded).
    Foot,
    /// The gripper (the arm unfolds).
    Gripper,
}

/// Leg index (0 = FR, 1 = FL) and arm index of a side.
pub fn leg_of(side: Side) -> usize {
    side.front_leg().index()
}

/// The table into a single-arm mode from torso pose `torso` (x y z roll pitch yaw, world) with
/// the manipulated foot at `foot` (world).
pub fn enter(what: Manipulated, side: Side, torso: [f64; 6], foot: Vec3) -> Vec<SwitchAction> {
    let away = match side {
        Side::Right => 1.0,
        Side::Left => -1.0,
    };
    let heading = rpy_to_matrix(0.0, 0.0, torso[5]);
    let shift = heading * Vec3::new(TORSO_SHIFT[0], away * TORSO_SHIFT[1], TORSO_SHIFT[2]);
    let shifted = [
        torso[0] + shift.x,
        torso[1] + shift.y,
        torso[2] + shift.z,
        0.0,
        0.0,
        torso[5],
    ];
    let mut arms = ARM_RESET_Q;
    if what == Manipulated::Gripper {
        arms[leg_of(side)] = ARM_UNFOLDED_Q;
    }
    vec![
        SwitchAction {
            torso: shifted,
            foot: None,
            foot_lifted: false,
            arm_q: ARM_RESET_Q,
            duration: 1.0,
            stay: STAY_S,
        },
        SwitchAction {
            torso: shifted,
            foot: Some(foot + Vec3::new(0.0, 0.0, FOOT_LIFT)),
            foot_lifted: true,
            arm_q: arms,
            duration: if what == Manipulated::Gripper {
                2.0
            } else {
                1.0
            },
            stay: STAY_S,
        },
    ]
}

/// The table back to stance from torso target `torso_now`, with `mode_torso` the pose the mode
/// was entered at, `stance_height` the torso height before the switch in, and `feet` the four
/// feet now (FR, FL, RR, RL; world).
pub fn leave(
    what: Manipulated,
    side: Side,
    torso_now: [f64; 6],
    mode_torso: [f64; 6],
    stance_height: f64,
    feet: [Vec3; 4],
) -> Vec<SwitchAction> {
    let m = leg_of(side);
    let other_front = 1 - m;
    let (rear_same, rear_other) = (2 + m, 3 - m);
    let mut landing = feet[other_front] + (feet[rear_same] - feet[rear_other]);
    landing.z = feet[other_front].z;
    let mut all = feet;
    all[m] = landing;
    let centre = all.iter().fold(Vec3::zeros(), |a, f| a + f) / 4.0;
    vec![
        SwitchAction {
            torso: torso_now,
            foot: None,
            foot_lifted: true,
            arm_q: ARM_RESET_Q,
            duration: if what == Manipulated::Gripper {
                2.0
            } else {
                0.1
            },
            stay: STAY_S,
        },
        SwitchAction {
            torso: mode_torso,
            foot: Some(landing),
            foot_lifted: true,
            arm_q: ARM_RESET_Q,
            duration: 1.5,
            stay: STAY_S,
        },
        SwitchAction {
            torso: [centre.x, centre.y, stance_height, 0.0, 0.0, mode_torso[5]],
            foot: None,
            foot_lifted: false,
            arm_q: ARM_RESET_Q,
            duration: 1.0,
            stay: STAY_S,
        },
    ]
}

#[cfg(test)]
mod tests {
    use super::*;

    fn feet() -> [Vec3; 4] {
        [
            Vec3::new(0.19, -0.13, 0.0),
            Vec3::new(0.19, 0.13, 0.0),
            Vec3::new(-0.19, -0.13, 0.0),
            Vec3::new(-0.19, 0.13, 0.0),
        ]
    }

    #[test]
    fn entry_matches_the_spec_timing_and_shifts_away_from_the_lifted_leg() {
        let torso = [0.0, 0.0, 0.28, 0.0, 0.0, 0.0];
        for (what, total) in [(Manipulated::Foot, 2.2), (Manipulated::Gripper, 3.2)] {
            let t = enter(what, Side::Right, torso, feet()[0]);
            let sum: f64 = t.iter().map(|a| a.duration + a.stay).sum();
            assert!((sum - total).abs() < 1e-12);
            assert!(
                t[0].torso[1] > 0.0 && t[0].torso[0] < 0.0,
                "back and to the left"
            );
            assert_eq!(t[1].foot.unwrap().z, FOOT_LIFT);
        }
        let left = enter(Manipulated::Gripper, Side::Left, torso, feet()[1]);
        assert!(left[0].torso[1] < 0.0);
        assert_eq!(left[1].arm_q[1], ARM_UNFOLDED_Q);
        assert_eq!(left[1].arm_q[0], ARM_RESET_Q[0]);
    }

    #[test]
    fn exit_lands_the_foot_on_the_mirrored_spot_and_centres_the_torso() {
        let mut f = feet();
        f[0] += Vec3::new(0.05, 0.02, 0.04); // lifted and moved
        for (what, total) in [(Manipulated::Foot, 2.9), (Manipulated::Gripper, 4.8)] {
            let t = leave(what, Side::Right, [0.0; 6], [0.0; 6], 0.28, f);
            let sum: f64 = t.iter().map(|a| a.duration + a.stay).sum();
            assert!((sum - total).abs() < 1e-12);
            let landing = t[1].foot.unwrap();
            assert!((landing - feet()[0]).norm() < 1e-12, "{landing}");
            assert!(t[2].torso[0].abs() < 1e-12 && t[2].torso[1].abs() < 1e-12);
            assert_eq!(t[2].torso[2], 0.28);
        }
    }
}
