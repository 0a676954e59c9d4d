//! The Unitree Go1 over its low-level UDP interface (unitree_legged_sdk v3.8 wire format): the
//! packet codec ([`codec`], offsets in [`layout`]), the backend implementing
//! [`locoman_robot::Robot`] ([`backend`]) and a robot-side emulator for tests ([`emulator`]).
//!
//! Motor order on the wire: FR, FL, RR, RL × hip, thigh, calf (slots 0–11 of 20). Joints are
//! matched to slots through the model's [`RobotLayout`](locoman_model::RobotLayout) (FR hip
//! → 0 … RL calf → 11).

pub mod backend;
pub mod codec;
pub mod emulator;
pub mod layout;

/// The Go1 motor slot of a joint with role `role` (from the model's layout); `None` for
/// joints that are not leg joints (the arms).
pub fn motor_slot(role: Option<locoman_model::JointRole>) -> Option<usize> {
    match role? {
        locoman_model::JointRole::Leg(leg, joint) => Some(3 * leg.index() + joint.index()),
        locoman_model::JointRole::Arm(..) => None,
    }
}
