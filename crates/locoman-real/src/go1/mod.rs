//! The Unitree Go1 over its low-level UDP interface (unitree_legged_sdk v3.8 wire format): the
//! packet codec ([`codec`], offsets in [`layout`]), the backend implementing
//! [`locoman_robot::Robot`] ([`backend`]) and a robot-side emulator for tests ([`emulator`]).
//!
//! Motor order on the wire: FR, FL, RR, RL × hip, thigh, calf (slots 0–11 of 20). Joints are
//! matched to slots by name (`1_FR_hip_joint` → 0 … `4_RL_calf_joint` → 11).

pub mod backend;
pub mod codec;
pub mod emulator;
pub mod layout;

/// The Go1 motor slot of a model joint, by name; `None` for non-leg joints (the arms).
pub fn motor_slot(joint: &str) -> Option<usize> {
    let leg = ["FR", "FL", "RR", "RL"]
        .iter()
        .position(|l| joint.contains(&format!("_{l}_")))?;
    let part = ["hip_joint", "thigh_joint", "calf_joint"]
        .iter()
        .position(|p| joint.ends_with(p))?;
    Some(3 * leg + part)
}
