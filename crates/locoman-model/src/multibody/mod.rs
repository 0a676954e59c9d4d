//! The kinematic tree: joints, bodies and frames (Pinocchio's `Model`).

mod frame;
mod geometry;
mod joint;
mod model;

pub use frame::{Frame, FrameKind};
pub use geometry::{Collision, Shape};
pub use joint::{JointKind, JointLimits};
pub use model::{BaseKind, FrameIndex, Joint, JointIndex, Model};
