//! Loco-manipulation (docs/reference-notes.md §8): on entry the right gripper's world
//! orientation is slerped to
//! [`LOCO_MANIPULATION_GRIPPER_RPY`](crate::commander::LOCO_MANIPULATION_GRIPPER_RPY) (relative
//! to the heading) in 1.5 s on four feet, held 0.2 s, then the robot trots with the gripper
//! orientation held in the heading frame (turned by the manipulation offset); going back to
//! stance stops as locomotion does while the arm's joints blend to their reset angles in
//! [`LOCO_MANIPULATION_ARM_BLEND_S`](crate::commander::LOCO_MANIPULATION_ARM_BLEND_S).

use super::locomotion::{stop_trotting, Tick};
use super::shared::Shared;
use super::{ModeCommander, Step};
use crate::commander::{
    LOCO_MANIPULATION_ARM_BLEND_S, LOCO_MANIPULATION_ENTRY_S, LOCO_MANIPULATION_GRIPPER_RPY,
};
use crate::directive::Directive;
use crate::LocomotionCommander;
use locoman_control::wbic::OrientationTarget;
use locoman_model::assets::ARM_RESET_Q;
use locoman_model::spatial::{exp_so3, log_so3, rpy_to_matrix, Mat3, Vec3};

/// The entry's slerp of the right gripper.
enum Entry {
    /// Requested: the slerp starts from the gripper's pose at the next tick.
    Requested,
    /// Slerping from `start_w` (world) for `elapsed` seconds, at heading `heading_yaw` (rad).
    Slerping {
        elapsed: f64,
        start_w: Mat3,
        heading_yaw: f64,
    },
}

/// The loco-manipulation commander.
pub(crate) struct LocoManipulationMode {
    gait: LocomotionCommander,
    entry: Entry,
    /// The gripper's orientation target in the heading frame.
    target_h: Mat3,
    /// How long the robot has been stopping, s.
    stopping_for: f64,
    /// The arm joints when the stop began (the blend's start), rad.
    exit_arm_q: Option<[[f64; 3]; 2]>,
}

impl LocoManipulationMode {
    pub fn new(gait: LocomotionCommander) -> Self {
        let [r, p, y] = LOCO_MANIPULATION_GRIPPER_RPY;
        Self {
            gait,
            entry: Entry::Requested,
            target_h: rpy_to_matrix(r, p, y),
            stopping_for: 0.0,
            exit_arm_q: None,
        }
    }

    pub fn gait_mut(&mut self) -> &mut LocomotionCommander {
        &mut self.gait
    }

    /// The right gripper's target now (world), with the left arm as given.
    fn arms(
        &self,
        shared: &mut Shared,
        dt: f64,
        arms: [OrientationTarget; 2],
    ) -> [OrientationTarget; 2] {
        shared.approach_manipulation(dt);
        let (_, yaw) = self.gait.torso_target();
        let heading = rpy_to_matrix(0.0, 0.0, yaw);
        let o = shared.manip_offset;
        let r = shared.manip_rate;
        [
            OrientationTarget {
                rotation: heading * rpy_to_matrix(o.roll, o.pitch, o.yaw) * self.target_h,
                angular_velocity: Vec3::new(0.0, 0.0, shared.velocity.yaw_rate)
                    + heading * Vec3::new(r.roll, r.pitch, r.yaw),
                angular_acceleration: Vec3::zeros(),
            },
            arms[1],
        ]
    }
}

impl ModeCommander for LocoManipulationMode {
    /// Slerps the right gripper to its target on four feet, then starts the gait.
    fn enter(&mut self, shared: &mut Shared, q: &[f64], v: &[f64], dt: f64) -> Step {
        let arms = shared.folded_arms(q);
        if let Entry::Requested = self.entry {
            let Some((_, eefs, _)) = shared.limbs_at(q) else {
                return Step::Aborted(Directive::WholeBody(shared.stance_command(q, dt, arms)));
            };
            self.entry = Entry::Slerping {
                elapsed: 0.0,
                start_w: eefs[0].1,
                heading_yaw: shared.torso_pose6(q)[5],
            };
        }
        let Entry::Slerping {
            elapsed,
            start_w,
            heading_yaw,
        } = &mut self.entry
        else {
            unreachable!("the slerp started above");
        };
        let (move_s, hold_s) = LOCO_MANIPULATION_ENTRY_S;
        *elapsed += dt;
        let phi = (*elapsed / move_s).min(1.0);
        let target_w = rpy_to_matrix(0.0, 0.0, *heading_yaw) * self.target_h;
        let delta = log_so3(&(target_w * start_w.transpose()));
        let rate = if phi < 1.0 {
            delta / move_s
        } else {
            Vec3::zeros()
        };
        let gripper = OrientationTarget {
            rotation: exp_so3(&(delta * phi)) * *start_w,
            angular_velocity: rate,
            angular_acceleration: Vec3::zeros(),
        };
        let done = *elapsed >= move_s + hold_s;
        let cmd = shared.stance_command(q, dt, [gripper, arms[1]]);
        if done {
            shared.reset_manipulation_offset();
            shared.anchor = None;
            let arms = self.arms(shared, dt, arms);
            return Step::Finished(Directive::WholeBody(self.gait.command(
                q,
                v,
                dt,
                shared.velocity,
                arms,
            )));
        }
        Step::Running(Directive::WholeBody(cmd))
    }

    fn tick(&mut self, shared: &mut Shared, q: &[f64], v: &[f64], dt: f64) -> Directive {
        let arms = shared.folded_arms(q);
        let arms = self.arms(shared, dt, arms);
        Directive::WholeBody(self.gait.command(q, v, dt, shared.velocity, arms))
    }

    /// Stops as locomotion does, blending the right arm's joints to their reset angles.
    fn leave(&mut self, shared: &mut Shared, q: &[f64], v: &[f64], dt: f64) -> Step {
        let arms = shared.folded_arms(q);
        self.stopping_for += dt;
        let measured = shared.limbs_at(q).map(|(_, _, a)| a);
        let start = *self
            .exit_arm_q
            .get_or_insert(measured.unwrap_or(ARM_RESET_Q));
        let ratio = (self.stopping_for / LOCO_MANIPULATION_ARM_BLEND_S).min(1.0);
        let (smooth, _, _) = crate::planners::bezier_profile(ratio);
        let mut blended = ARM_RESET_Q;
        for (b, s) in blended[0].iter_mut().zip(start[0].iter()) {
            *b = s + smooth * (*b - s);
        }
        let held = shared.arms_at(q, blended, arms);
        stop_trotting(
            shared,
            &mut self.gait,
            self.stopping_for,
            Tick { q, v, dt },
            held,
            ratio >= 1.0,
            arms,
        )
    }
}
