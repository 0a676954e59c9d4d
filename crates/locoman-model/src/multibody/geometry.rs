use super::JointIndex;
use crate::spatial::Se3;

/// A collision shape of the robot description, in its own frame (URDF conventions: boxes by
/// full side lengths, cylinders and capsules along their local z axis), metres.
#[derive(Debug, Clone, PartialEq)]
pub enum Shape {
    /// Box with full side lengths `[x, y, z]`.
    Box {
        /// Full side lengths, m.
        size: [f64; 3],
    },
    /// Cylinder along z.
    Cylinder {
        /// Radius, m.
        radius: f64,
        /// Full length, m.
        length: f64,
    },
    /// Capsule along z (`length` between the cap centres).
    Capsule {
        /// Radius, m.
        radius: f64,
        /// Length of the cylindrical part, m.
        length: f64,
    },
    /// Sphere.
    Sphere {
        /// Radius, m.
        radius: f64,
    },
    /// A mesh file (kept for reference; simulators here skip meshes).
    Mesh {
        /// File name as written in the URDF.
        filename: String,
    },
}

/// One collision element of a link, attached to the joint body that carries the link.
#[derive(Debug, Clone, PartialEq)]
pub struct Collision {
    /// The link it belongs to.
    pub link: String,
    /// The joint whose body carries it (0 = the world).
    pub parent_joint: JointIndex,
    /// Placement `joint_m_geom` of the shape in the joint frame.
    pub placement: Se3,
    /// The shape.
    pub shape: Shape,
}
