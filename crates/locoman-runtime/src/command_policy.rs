//! What is sent when: the joint commands built from the controllers' outputs, and the one
//! policy for a tick the controller refused — the last safe command stands (the PD stand before
//! any) for up to [`MAX_REFUSING_S`] of refused ticks in a row; then the robot sits down under
//! control ([`JointRamp::sit_down`]: from the joint angles it has to the lying pose in
//! [`SIT_DOWN_S`](locoman_control::joint_ramp::SIT_DOWN_S), then held there) and stays down
//! whatever the controllers do, until the operator restarts the run. Refusals are logged once
//! in a while, not every tick.

use locoman_commander::JointTargets;
use locoman_control::joint_pd::{actuated_roles, pd_command_into, FrictionCompensation, GainSet};
use locoman_control::joint_ramp::JointRamp;
use locoman_control::wbic::WbcError;
use locoman_model::layout::JointRole;
use locoman_model::Model;
use locoman_robot::{JointCommand, RobotCommand};

/// How long the controller may refuse tick after tick before the last safe command is no longer
/// repeated and the robot sits down, s (100 ticks at 400 Hz, 125 at 500 Hz): a controller that
/// keeps refusing has lost the robot, and holding stale position targets could drive it
/// somewhere bad. (Damping instead lets a standing robot collapse.)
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
    /// The joints are damped (an operator's e-stop).
    Damping,
    /// The controlled sit-down (the controller kept refusing), or held down after it.
    SitDown,
    /// No fresh reading this tick: the last command stood, the pipeline did not run.
    Stale,
}

/// The command policy (see the module docs).
#[derive(Debug)]
pub struct CommandPolicy {
    /// Role of each actuated joint (from the model's layout), for the gains.
    roles: Vec<Option<JointRole>>,
    last: Option<RobotCommand>,
    /// Time of the first refusal of the current run of refusals, s.
    refusing_since: Option<f64>,
    /// Ticks on which the controller refused (the last safe command or the sit-down was sent).
    pub refused: usize,
    /// Ticks sent from the controlled sit-down (sitting down, then held down).
    pub sat_down: usize,
    sit_down: Option<JointRamp>,
    /// Friction fed forward on the leg motors of the controllers' commands.
    friction: FrictionCompensation,
    /// A used command's joint buffer, for the next command ([`Self::recycle`]): the loop
    /// allocates nothing per tick.
    spare: Vec<JointCommand>,
}

impl CommandPolicy {
    /// The policy for `model`'s joints, before any command.
    pub fn new(model: &Model) -> Self {
        Self {
            roles: actuated_roles(model),
            last: None,
            refusing_since: None,
            refused: 0,
            sat_down: 0,
            sit_down: None,
            friction: FrictionCompensation::OFF,
            spare: Vec::new(),
        }
    }

    /// This policy with `friction` fed forward on the leg motors of the controllers' commands
    /// (not the stand, the damping or the sit-down).
    pub fn with_friction_compensation(mut self, friction: FrictionCompensation) -> Self {
        self.friction = friction;
        self
    }

    /// Hands back a command this policy made once it has been sent, so that the next one reuses
    /// its buffer.
    pub fn recycle(&mut self, used: RobotCommand) {
        if used.joints.capacity() > self.spare.capacity() {
            self.spare = used.joints;
        }
    }

    /// A command on the spare buffer (empty until filled).
    fn fresh(&mut self) -> RobotCommand {
        RobotCommand {
            joints: std::mem::take(&mut self.spare),
            gripper_jaws: [0.0; 2],
        }
    }

    /// Remembers `c` as the last safe command, reusing the old one's buffer.
    fn remember(&mut self, c: &RobotCommand) {
        match self.last.as_mut() {
            Some(last) => last.copy_from(c),
            None => self.last = Some(c.clone()),
        }
        self.refusing_since = None;
    }

    /// Whether the robot is sitting down (or held down) after the controller kept refusing:
    /// every tick then sends [`Self::sit_down_command`] until the run restarts.
    pub fn sitting_down(&self) -> bool {
        self.sit_down.is_some()
    }

    /// The sit-down's command at `time` (s), jaws at `jaws`; `None` unless
    /// [`Self::sitting_down`].
    pub fn sit_down_command(
        &mut self,
        time: f64,
        jaws: [f64; 2],
    ) -> Option<(RobotCommand, CommandSource)> {
        let ramp = self.sit_down.as_mut()?;
        self.sat_down += 1;
        Some((ramp.command(time, jaws), CommandSource::SitDown))
    }

    /// The command for joint-level targets `j` (the bimanual stand-up and sit-down, or the
    /// seated stance): the leg joints take `j.leg_gains`, the arm joints their gains in `set`.
    pub fn joints(
        &mut self,
        j: &JointTargets,
        set: GainSet,
        jaws: [f64; 2],
    ) -> (RobotCommand, CommandSource) {
        let mut c = self.fresh();
        pd_command_into(&self.roles, &j.q_des, &j.dq_des, &j.tau_ff, set, &mut c);
        for (role, cmd) in self.roles.iter().zip(c.joints.iter_mut()) {
            if matches!(role, Some(JointRole::Leg(..)) | None) {
                (cmd.kp, cmd.kd) = j.leg_gains;
            }
        }
        self.friction.apply(&self.roles, &mut c);
        c.gripper_jaws = jaws;
        self.remember(&c);
        (c, CommandSource::Controller)
    }

    /// The command for a controller's joint targets (rad, rad/s, N·m, actuated order) with the
    /// gain set `set` and jaw targets `jaws` (rad), or, for a refusal `Err(e)` at `time` (s),
    /// the fallback of the module docs (`stand` before any safe command; the sit-down starts
    /// from the measured joint angles `measured`, rad, actuated order).
    #[allow(clippy::too_many_arguments)]
    pub fn next(
        &mut self,
        model: &Model,
        result: Result<Targets<'_>, WbcError>,
        set: GainSet,
        jaws: [f64; 2],
        stand: &RobotCommand,
        measured: &[f64],
        time: f64,
    ) -> (RobotCommand, CommandSource) {
        if let Some(c) = self.sit_down_command(time, jaws) {
            if result.is_err() {
                self.refused += 1;
            }
            return c;
        }
        match result {
            Ok((q_des, dq_des, tau_ff)) => {
                let mut c = self.fresh();
                pd_command_into(&self.roles, q_des, dq_des, tau_ff, set, &mut c);
                self.friction.apply(&self.roles, &mut c);
                c.gripper_jaws = jaws;
                self.remember(&c);
                (c, CommandSource::Controller)
            }
            Err(e) => {
                self.refused += 1;
                let since = *self.refusing_since.get_or_insert(time);
                // Half a microsecond of slack for the rounding of tick times.
                if time - since >= MAX_REFUSING_S - 5e-7 {
                    tracing::error!(
                        "the controller refused every tick for {MAX_REFUSING_S} s (since t = {since:.3} s; at t = {time:.3} s: {e}): sitting down; restart the run to stand again"
                    );
                    self.sit_down = Some(JointRamp::sit_down(model, measured, time));
                    if let Some(c) = self.sit_down_command(time, jaws) {
                        return c;
                    }
                }
                if self.refused % 400 == 1 {
                    tracing::warn!("whole-body controller refused a tick at t = {time:.3} s: {e}");
                }
                let mut c = self.fresh();
                c.copy_from(self.last.as_ref().unwrap_or(stand));
                (c, CommandSource::LastSafe)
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
    fn a_controller_that_keeps_refusing_ends_in_a_sit_down_that_only_a_restart_ends() {
        let model = locoman_model::assets::locoman();
        let stand = stand_command_at(&model, 0.28);
        let n = stand.joints.len();
        let (q, z) = (vec![0.1; n], vec![0.0; n]);
        let measured = locoman_model::assets::standing_joint_angles(&model);
        let lying = locoman_model::assets::lying_joint_angles(&model);
        let good = || Ok((q.as_slice(), z.as_slice(), z.as_slice()));
        let set = GainSet::Manipulation;
        // At 400 and 500 Hz alike: the sit-down after 0.25 s of refusals, not a tick count.
        for dt in [0.0025, 0.002] {
            let mut policy = CommandPolicy::new(&model);
            let next = |p: &mut CommandPolicy, r, t| {
                p.next(&model, r, set, [0.02; 2], &stand, &measured, t)
            };
            let (first, source) = next(&mut policy, good(), 0.0);
            assert_eq!(source, CommandSource::Controller);
            let refusal = || {
                Err(WbcError::BadInput {
                    reason: "test".into(),
                })
            };
            let ticks = (MAX_REFUSING_S / dt).round() as usize;
            for k in 1..=ticks {
                let (c, source) = next(&mut policy, refusal(), k as f64 * dt);
                assert_eq!(c, first, "the last safe command stands at first");
                assert_eq!(source, CommandSource::LastSafe);
            }
            // The sit-down starts where the joints are, at rest, and ends at the lying pose.
            let t = (ticks + 1) as f64 * dt;
            let (c, source) = next(&mut policy, refusal(), t);
            assert_eq!(source, CommandSource::SitDown);
            for (j, m) in c.joints.iter().zip(&measured) {
                assert!((j.q_des - m).abs() < 1e-12 && j.dq_des == 0.0 && j.kp > 0.0);
            }
            assert_eq!((policy.refused, policy.sat_down), (ticks + 1, 1));
            // A controller that takes ticks again does not end it (the robot is down).
            let (c, source) = next(&mut policy, good(), t + 5.0);
            assert_eq!(source, CommandSource::SitDown);
            for (j, l) in c.joints.iter().zip(&lying) {
                assert!((j.q_des - l).abs() < 1e-12 && j.dq_des == 0.0);
            }
            assert!(policy.sitting_down());
        }
    }

    #[test]
    fn before_any_safe_command_a_refusal_sends_the_stand() {
        let model = locoman_model::assets::locoman();
        let stand = stand_command_at(&model, 0.28);
        let mut policy = CommandPolicy::new(&model);
        let measured = locoman_model::assets::standing_joint_angles(&model);
        let (c, source) = policy.next(
            &model,
            Err(WbcError::BadInput {
                reason: "test".into(),
            }),
            GainSet::Manipulation,
            [0.02; 2],
            &stand,
            &measured,
            0.0,
        );
        assert_eq!((c, source), (stand, CommandSource::LastSafe));
    }
}
