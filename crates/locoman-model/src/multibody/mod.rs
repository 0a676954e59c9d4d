//! The kinematic tree: joints, bodies and frames (Pinocchio's `Model`).

mod frame;
mod joint;
mod model;

pub use frame::{Frame, FrameKind};
pub use joint::{JointKind, JointLimits};
pub use model::{BaseKind, FrameIndex, Joint, JointIndex, Model};
