use super::JointIndex;
use crate::spatial::Se3;

/// What a frame stands for in the source description.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum FrameKind {
    /// A URDF link (kept even when merged into its parent body through a fixed joint).
    Body,
    /// The frame of a moving joint (coincides with its child link frame).
    Joint,
    /// The frame of a URDF fixed joint (coincides with its child link frame).
    FixedJoint,
}

/// A named frame rigidly attached to a joint's body.
#[derive(Debug, Clone, PartialEq)]
pub struct Frame {
    /// Name (the URDF link or joint name; `root_joint` for the free flyer).
    pub name: String,
    /// The joint whose body carries this frame (0 = the fixed world/universe).
    pub parent_joint: JointIndex,
    /// Placement `joint_m_frame` of the frame in its joint frame.
    pub placement: Se3,
    /// What the frame stands for.
    pub kind: FrameKind,
}
