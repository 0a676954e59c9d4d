//! What the commander asks of the control stage each tick.
//!
//! Most modes run the whole-body controller. The bimanual stand-up and sit-down are joint-level
//! trajectories sent straight to the joint PD (the reference does the same, docs/reference-notes.md §9), and the
//! seated bimanual stance runs the seated controller
//! ([`locoman_control::seated::SeatedBimanual`]) on two gripper targets.

use locoman_control::wbic::{PoseTarget, WbcCommand};

/// The commander's output for one tick.
// Returned by value once per tick, as the whole-body command was before; boxing the large
// variant would allocate every tick.
#[allow(clippy::large_enum_variant)]
#[derive(Debug, Clone, PartialEq)]
pub enum Directive {
    /// Run the whole-body controller on this command.
    WholeBody(WbcCommand),
    /// Send these joint targets to the joint PD (bimanual stand-up and sit-down).
    Joints(JointTargets),
    /// Seated bimanual: the seated controller drives the front limbs to the two gripper targets;
    /// the other joints take `hold`.
    Seated(SeatedTargets),
}

impl Directive {
    /// The whole-body command, if this is one.
    pub fn whole_body(&self) -> Option<&WbcCommand> {
        match self {
            Directive::WholeBody(c) => Some(c),
            _ => None,
        }
    }
}

/// Joint-level targets, per actuated joint in model order.
#[derive(Debug, Clone, PartialEq)]
pub struct JointTargets {
    /// Position targets, rad.
    pub q_des: Vec<f64>,
    /// Velocity targets, rad/s.
    pub dq_des: Vec<f64>,
    /// Feed-forward torques, N·m.
    pub tau_ff: Vec<f64>,
    /// `(kp, kd)` of the twelve leg joints this tick (N·m/rad, N·m·s/rad); the arm joints keep
    /// their usual gains (docs/reference-notes.md §2).
    pub leg_gains: (f64, f64),
}

/// Targets of the seated bimanual stance.
#[derive(Debug, Clone, PartialEq)]
pub struct SeatedTargets {
    /// Right and left gripper 6D targets, world frame.
    pub grippers: [PoseTarget; 2],
    /// Targets of every joint; the seated controller overrides the front limbs'.
    pub hold: JointTargets,
}
