//! # locoman-model
//!
//! The first stage of the data flow: spatial algebra, the robot description (URDF) and the
//! immutable kinematic-tree [`Model`] that every algorithm of `locoman-dynamics` reads.
//!
//! ## Conventions (the whole project follows these)
//! * Units: metres, radians, seconds, kilograms, newtons, N·m.
//! * Frames: suffix `_w` = world, `_b` = base (trunk) body frame; `a_m_b` maps `b` to `a`.
//! * Spatial vectors are `[linear; angular]` ([`spatial`]).
//! * Configuration `q = [p_w (3), quaternion world←base (x, y, z, w), joint angles…]`,
//!   velocity `v = [base linear velocity in the base frame (3), base angular velocity in the
//!   base frame (3), joint rates…]` — Pinocchio's free flyer. A fixed-base model has only the
//!   joint coordinates.
//! * Roll-pitch-yaw: `R = Rz(yaw) Ry(pitch) Rx(roll)`.
//! * Joint order is depth-first with siblings in byte order of joint names (as Pinocchio).
//!   For LocoMan that is FR leg, right arm, FL leg, left arm, RR leg, RL leg.

#![forbid(unsafe_code)]
#![warn(missing_docs)]

pub mod assets;
mod error;
pub mod layout;
pub mod multibody;
pub mod spatial;
pub mod urdf;

pub use error::ModelError;
pub use multibody::{
    BaseKind, Collision, Frame, FrameIndex, FrameKind, Joint, JointIndex, JointKind, JointLimits,
    Model, Shape,
};

pub use layout::{JointRole, LayoutError, Leg, RobotLayout, Side};
pub use urdf::{load_urdf_file, load_urdf_str};
