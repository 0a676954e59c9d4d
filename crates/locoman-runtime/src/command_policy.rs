//! What is sent when: the joint commands built from the controllers' outputs, and the one
//! policy for a tick the controller refused — the last safe command stands (the PD stand before
//! any) for up to [`MAX_REFUSING_S`] of refused ticks in a row, then damping until the
//! controller takes a tick again. Refusals are logged once in a while, not every tick.

use locoman_commander::JointTargets;
use locoman_control::joint_pd::{is_leg_joint, pd_command, GainSet};
use locoman_control::wbic::WbcError;
use locoman_model::Model;
use locoman_robot::{JointCommand, RobotCommand};

/// How long the controller may refuse tick after tick before the last safe command is no longer
/// repeated and the joints go to damping, s (100 ticks at 400 Hz, 125 at 500 Hz): a controller
/// that keeps refusing has lost the robot, and holding stale position targets could drive it
/// somewhere bad.
pub const MAX_REFUSING_S: f64 = 0.25;

/// Damping gain of the fallback, N·m·s/rad.
pub const DAMPING_KD: f64 = 2.0;

/// A controller's joint targets: positions (rad), velocities (rad/s), feed-forward torques
/// (N·m), each in actuated-joint order.
pub type Targets<'a> = (&'a [f64], &'a [f64], &'a [f64]);

/// How a tick's command came about.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum CommandSource {
    /// The PD stand (settling, before the controller runs).
    Stand,
    /// The controller's output, through the joint PD.
    Controller,
    /// The controller refused; the last safe command (or the stand) was repeated.
    LastSafe,
    /// The joints are damped (a controller that kept refusing, or an operator's e-stop).
    Damping,
    /// No fresh reading this tick: the last command stood, the pipeline did not run.
    Stale,
}

/// The command policy (see the module docs).
#[derive(Debug, Default)]
pub struct CommandPolicy {
    last: Option<RobotCommand>,
    /// Time of the first refusal of the current run of refusals, s.
    refusing_since: Option<f64>,
    /// Ticks on which the controller refused (the last safe command or damping was sent).
    pub refused: usize,
    /// Ticks sent as damping because the controller kept refusing.
    pub damped: usize,
    last_damped_at: f64,
}

impl CommandPolicy {
    /// The command for joint-level targets `j` (the bimanual stand-up and sit-down, or the
    /// seated stance): the leg joints take `j.leg_gains`, the arm joints their gains in `set`.
    pub fn joints(
        &mut self,
        model: &Model,
        j: &JointTargets,
        set: GainSet,
        jaws: [f64; 2],
    ) -> (RobotCommand, CommandSource) {
        let mut c = pd_command(model, &j.q_des, &j.dq_des, &j.tau_ff, set);
        for (joint, cmd) in model.actuated_joints().zip(c.joints.iter_mut()) {
            if is_leg_joint(&joint.name) {
                (cmd.kp, cmd.kd) = j.leg_gains;
            }
        }
        c.gripper_jaws = jaws;
        self.last = Some(c.clone());
        self.refusing_since = None;
        (c, CommandSource::Controller)
    }

    /// The command for a controller's joint targets (rad, rad/s, N·m, actuated order) with the
    /// gain set `set` and jaw targets `jaws` (rad), or, for a refusal `Err(e)` at `time` (s),
    /// the fallback of the module docs (`stand` before any safe command).
    pub fn next(
        &mut self,
        model: &Model,
        result: Result<Targets<'_>, WbcError>,
        set: GainSet,
        jaws: [f64; 2],
        stand: &RobotCommand,
        time: f64,
    ) -> (RobotCommand, CommandSource) {
        match result {
            Ok((q_des, dq_des, tau_ff)) => {
                let mut c = pd_command(model, q_des, dq_des, tau_ff, set);
                c.gripper_jaws = jaws;
                self.last = Some(c.clone());
                self.refusing_since = None;
                (c, CommandSource::Controller)
            }
            Err(e) => {
                self.refused += 1;
                let since = *self.refusing_since.get_or_insert(time);
                // Half a microsecond of slack for the rounding of tick times.
                if time - since >= MAX_REFUSING_S - 5e-7 {
                    if self.damped == 0 || self.last_damped_at < since {
                        tracing::error!(
                            "the controller refused every tick for {MAX_REFUSING_S} s (since t = {since:.3} s; at t = {time:.3} s: {e}): damping"
                        );
                    }
                    self.damped += 1;
                    self.last_damped_at = time;
                    return (damping(stand.joints.len(), jaws), CommandSource::Damping);
                }
                if self.refused % 400 == 1 {
                    tracing::warn!("whole-body controller refused a tick at t = {time:.3} s: {e}");
                }
                (
                    self.last.clone().unwrap_or_else(|| stand.clone()),
                    CommandSource::LastSafe,
                )
            }
        }
    }
}

/// Every joint to pure damping ([`DAMPING_KD`]), jaws at `jaws`.
pub fn damping(joints: usize, jaws: [f64; 2]) -> RobotCommand {
    RobotCommand {
        joints: vec![JointCommand::damping(DAMPING_KD); joints],
        gripper_jaws: jaws,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use locoman_control::joint_pd::stand_command_at;

    #[test]
    fn a_controller_that_keeps_refusing_ends_in_damping_until_it_recovers() {
        let model = locoman_model::assets::locoman();
        let stand = stand_command_at(&model, 0.28);
        let n = stand.joints.len();
        let (q, z) = (vec![0.1; n], vec![0.0; n]);
        let good = || Ok((q.as_slice(), z.as_slice(), z.as_slice()));
        let set = GainSet::Manipulation;
        // At 400 and 500 Hz alike: damping after 0.25 s of refusals, not after a tick count.
        for dt in [0.0025, 0.002] {
            let mut policy = CommandPolicy::default();
            let (first, source) = policy.next(&model, good(), set, [0.02; 2], &stand, 0.0);
            assert_eq!(source, CommandSource::Controller);
            let refusal = || {
                Err(WbcError::BadInput {
                    reason: "test".into(),
                })
            };
            let ticks = (MAX_REFUSING_S / dt).round() as usize;
            for k in 1..=ticks {
                let (c, source) =
                    policy.next(&model, refusal(), set, [0.02; 2], &stand, k as f64 * dt);
                assert_eq!(c, first, "the last safe command stands at first");
                assert_eq!(source, CommandSource::LastSafe);
            }
            let t = (ticks + 1) as f64 * dt;
            let (c, source) = policy.next(&model, refusal(), set, [0.02; 2], &stand, t);
            assert!(
                c.joints.iter().all(|j| j.kp == 0.0 && j.kd > 0.0)
                    && source == CommandSource::Damping,
                "then damping"
            );
            assert_eq!((policy.refused, policy.damped), (ticks + 1, 1));
            let (back, _) = policy.next(&model, good(), set, [0.02; 2], &stand, t + dt);
            assert_eq!(back, first);
            // A new run of refusals starts the clock again.
            let (_, source) = policy.next(&model, refusal(), set, [0.02; 2], &stand, t + 2.0 * dt);
            assert_eq!(source, CommandSource::LastSafe);
        }
    }

    #[test]
    fn before_any_safe_command_a_refusal_sends_the_stand() {
        let model = locoman_model::assets::locoman();
        let stand = stand_command_at(&model, 0.28);
        let mut policy = CommandPolicy::default();
        let (c, source) = policy.next(
            &model,
            Err(WbcError::BadInput {
                reason: "test".into(),
            }),
            GainSet::Manipulation,
            [0.02; 2],
            &stand,
            0.0,
        );
        assert_eq!((c, source), (stand, CommandSource::LastSafe));
    }
}
