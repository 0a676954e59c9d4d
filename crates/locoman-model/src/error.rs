use std::path::PathBuf;

/// Why a robot description could not be turned into a [`crate::Model`]. Every variant names the
/// link or joint at fault where there is one.
#[derive(Debug, thiserror::Error)]
pub enum ModelError {
    /// The file could not be read.
    #[error("cannot read URDF file `{path}`: {source}")]
    Io {
        /// The path that was opened.
        path: PathBuf,
        /// The I/O error.
        source: std::io::Error,
    },
    /// The text is not URDF XML (syntax error, missing required element or attribute).
    #[error("malformed URDF: {message}")]
    Parse {
        /// What the parser said.
        message: String,
    },
    /// The XML nests deeper than any URDF does (a hostile or broken file; a parser recursing
    /// into it could overflow its stack).
    #[error("the URDF nests elements {depth} deep; at most {limit} is accepted")]
    TooDeep {
        /// Depth reached (stops counting at the first excess).
        depth: usize,
        /// The accepted depth.
        limit: usize,
    },
    /// More links than we model (the model's support tables grow with links × depth).
    #[error("the URDF has {links} links; at most {limit} are accepted")]
    TooManyLinks {
        /// Links counted.
        links: usize,
        /// The accepted number.
        limit: usize,
    },
    /// The description holds no link.
    #[error("the URDF has no link")]
    NoLinks,
    /// Two links share a name.
    #[error("link name `{link}` is used twice")]
    DuplicateLink {
        /// The repeated name.
        link: String,
    },
    /// Two joints share a name.
    #[error("joint name `{joint}` is used twice")]
    DuplicateJoint {
        /// The repeated name.
        joint: String,
    },
    /// A joint type this loader does not know at all.
    #[error("joint `{joint}` has unknown type `{kind}` (expected revolute, continuous, prismatic or fixed)")]
    UnknownJointType {
        /// The joint.
        joint: String,
        /// The type attribute as written.
        kind: String,
    },
    /// A valid URDF joint type that tree dynamics here does not model.
    #[error("joint `{joint}` has type `{kind}`, which is not supported (use revolute, continuous, prismatic or fixed)")]
    UnsupportedJointType {
        /// The joint.
        joint: String,
        /// The URDF type.
        kind: String,
    },
    /// A joint names a parent link that does not exist.
    #[error("joint `{joint}` names parent link `{link}`, which does not exist")]
    MissingParentLink {
        /// The joint.
        joint: String,
        /// The missing link.
        link: String,
    },
    /// A joint names a child link that does not exist.
    #[error("joint `{joint}` names child link `{link}`, which does not exist")]
    MissingChildLink {
        /// The joint.
        joint: String,
        /// The missing link.
        link: String,
    },
    /// A link is the child of more than one joint (not a tree).
    #[error("link `{link}` is the child of two joints, `{first}` and `{second}` (not a tree)")]
    TwoParentJoints {
        /// The link.
        link: String,
        /// One parent joint.
        first: String,
        /// Another parent joint.
        second: String,
    },
    /// More than one link has no parent joint.
    #[error("the URDF has {} root links ({}); a tree has exactly one", roots.len(), roots.join(", "))]
    MultipleRoots {
        /// The links without a parent joint.
        roots: Vec<String>,
    },
    /// The joints form a closed loop.
    #[error("the joints form a cycle through link `{link}`")]
    Cycle {
        /// A link on the cycle.
        link: String,
    },
    /// A number of a link is NaN or infinite.
    #[error("link `{link}`: {field} is not a finite number ({value})")]
    NonFiniteLink {
        /// The link.
        link: String,
        /// Which field.
        field: &'static str,
        /// The value read.
        value: f64,
    },
    /// A number of a joint is NaN (or infinite where a finite value is needed).
    #[error("joint `{joint}`: {field} is not a finite number ({value})")]
    NonFiniteJoint {
        /// The joint.
        joint: String,
        /// Which field.
        field: &'static str,
        /// The value read.
        value: f64,
    },
    /// A link with negative mass.
    #[error("link `{link}` has negative mass {mass} kg")]
    NegativeMass {
        /// The link.
        link: String,
        /// The mass read, kg.
        mass: f64,
    },
    /// A link whose rotational inertia has a clearly negative eigenvalue (not positive
    /// semi-definite; point masses with zero inertia are accepted).
    #[error("link `{link}` has a rotational inertia that is not positive (semi-)definite (smallest eigenvalue {min_eigenvalue:e} kg·m²)")]
    InertiaNotPositiveDefinite {
        /// The link.
        link: String,
        /// The smallest eigenvalue, kg·m².
        min_eigenvalue: f64,
    },
    /// A moving joint with a zero axis.
    #[error("joint `{joint}` has a zero-length axis")]
    ZeroAxis {
        /// The joint.
        joint: String,
    },
    /// Lower position limit above the upper one.
    #[error("joint `{joint}`: lower limit {lower} is above upper limit {upper}")]
    InvertedLimits {
        /// The joint.
        joint: String,
        /// Lower limit.
        lower: f64,
        /// Upper limit.
        upper: f64,
    },
    /// A negative effort or velocity limit.
    #[error("joint `{joint}`: {field} limit {value} is negative")]
    NegativeLimit {
        /// The joint.
        joint: String,
        /// `effort` or `velocity`.
        field: &'static str,
        /// The value read.
        value: f64,
    },
}
