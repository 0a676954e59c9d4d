use super::{Collision, Frame, FrameKind, JointKind, JointLimits};
use crate::spatial::{Inertia, Se3, Vec3};
use std::collections::HashMap;

/// Index of a joint in [`Model`]; 0 is the fixed world ("universe").
pub type JointIndex = usize;
/// Index of a frame in [`Model::frames`].
pub type FrameIndex = usize;

/// How the tree is attached to the world.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum BaseKind {
    /// The root link hangs on a 6-DoF free flyer named `root_joint` (joint 1).
    Floating,
    /// The root link is welded to the world; its inertia plays no part in the dynamics.
    Fixed,
}

/// One moving joint of the tree together with the rigid body it carries.
#[derive(Debug, Clone, PartialEq)]
pub struct Joint {
    /// Joint name (URDF name, or `root_joint` for the free flyer).
    pub name: String,
    /// Kind and axis.
    pub kind: JointKind,
    /// Parent joint (always a smaller index: joints are in depth-first order).
    pub parent: JointIndex,
    /// Placement `parent_m_joint` of the joint frame in its parent's frame at `q = 0`.
    pub placement: Se3,
    /// First index of this joint in `q`.
    pub idx_q: usize,
    /// First index of this joint in `v`.
    pub idx_v: usize,
    /// Position, effort and velocity limits (unbounded for the free flyer).
    pub limits: JointLimits,
    /// Inertia of the body carried by the joint, in the joint frame (all links welded to it).
    pub inertia: Inertia,
}

/// An immutable description of a kinematic tree (Pinocchio's `Model`): joints in depth-first
/// order, the bodies they carry, and named frames. Create scratch space for the algorithms
/// with `locoman_dynamics::Data::new(&model)`.
///
/// Configuration `q` (length [`Model::nq`]): for a floating base `[x, y, z, qx, qy, qz, qw]`
/// (base position in the world, unit quaternion world←base), then one coordinate per 1-DoF
/// joint in joint order. Velocity `v` (length [`Model::nv`]): base linear and angular velocity
/// **in the base frame**, then joint rates.
#[derive(Debug, Clone)]
pub struct Model {
    /// Robot name (URDF `<robot name>`).
    pub name: String,
    /// Floating or fixed base.
    pub base: BaseKind,
    /// Moving joints; joint index `i ≥ 1` is `joints[i - 1]`.
    pub joints: Vec<Joint>,
    /// Named frames (links and joints of the source description).
    pub frames: Vec<Frame>,
    /// Collision shapes of the links (empty when the description's geometry was dropped).
    pub collisions: Vec<Collision>,
    /// Gravity acceleration in the world frame, m/s² (default `(0, 0, -9.81)`).
    pub gravity: Vec3,
    /// Length of the configuration vector.
    pub nq: usize,
    /// Length of the velocity vector (number of degrees of freedom).
    pub nv: usize,
    /// For each velocity index, the velocity index of its nearest ancestor DoF, or `None`
    /// (the tree structure of the mass matrix, used by the sparse factorisation).
    pub dof_parent: Vec<Option<usize>>,
    /// For each velocity index, the joint it belongs to.
    pub dof_joint: Vec<JointIndex>,
    /// For each velocity index, all its ancestor DoFs, nearest first (the non-zeros of its row
    /// of `M` left of the diagonal).
    pub dof_ancestors: Vec<Vec<usize>>,
    /// For each velocity index `j`, one past the last DoF of the subtree rooted at `j`: the
    /// descendants of `j` are exactly `j + 1 .. dof_subtree_end[j]` (depth-first numbering).
    pub dof_subtree_end: Vec<usize>,
    /// The free-flyer joints (whose quaternion must stay unit), usually just `[1]`.
    pub free_flyers: Vec<JointIndex>,
    /// For each joint index, the joints from the root down to it, itself included (empty for
    /// the universe).
    pub supports: Vec<Vec<JointIndex>>,
    frame_lookup: HashMap<String, FrameIndex>,
}

impl Model {
    /// An empty tree; for [`BaseKind::Floating`] the free flyer `root_joint` (joint 1) is
    /// created at once.
    pub fn new(name: impl Into<String>, base: BaseKind) -> Self {
        let mut m = Model {
            name: name.into(),
            base,
            joints: Vec::new(),
            frames: Vec::new(),
            collisions: Vec::new(),
            gravity: Vec3::new(0.0, 0.0, -9.81),
            nq: 0,
            nv: 0,
            dof_parent: Vec::new(),
            dof_joint: Vec::new(),
            dof_ancestors: Vec::new(),
            dof_subtree_end: Vec::new(),
            supports: vec![Vec::new()],
            free_flyers: Vec::new(),
            frame_lookup: HashMap::new(),
        };
        if base == BaseKind::Floating {
            let j = m.add_joint(
                0,
                "root_joint",
                JointKind::FreeFlyer,
                Se3::identity(),
                JointLimits::unbounded(),
            );
            m.add_frame(Frame {
                name: "root_joint".into(),
                parent_joint: j,
                placement: Se3::identity(),
                kind: FrameKind::Joint,
            });
        }
        m
    }

    /// Number of joints including the universe (Pinocchio's `njoints`).
    #[inline]
    pub fn njoints(&self) -> usize {
        self.joints.len() + 1
    }

    /// The moving joint with index `i ≥ 1`.
    #[inline]
    pub fn joint(&self, i: JointIndex) -> &Joint {
        &self.joints[i - 1]
    }

    /// Appends a joint under `parent` (which must already exist) and returns its index.
    ///
    /// # Panics
    /// If `parent` is not an existing joint index (a programming error, not an input error).
    pub fn add_joint(
        &mut self,
        parent: JointIndex,
        name: impl Into<String>,
        kind: JointKind,
        placement: Se3,
        limits: JointLimits,
    ) -> JointIndex {
        assert!(
            parent < self.njoints(),
            "parent joint {parent} does not exist"
        );
        let index = self.njoints();
        let idx_v = self.nv;
        for k in 0..kind.nv() {
            let ancestor = if k > 0 {
                Some(idx_v + k - 1)
            } else if parent > 0 {
                let p = self.joint(parent);
                Some(p.idx_v + p.kind.nv() - 1)
            } else {
                None
            };
            self.dof_parent.push(ancestor);
            self.dof_joint.push(index);
            let mut ancestors = Vec::new();
            if let Some(a) = ancestor {
                ancestors.push(a);
                ancestors.extend_from_slice(&self.dof_ancestors[a]);
            }
            self.dof_ancestors.push(ancestors);
        }
        if kind == JointKind::FreeFlyer {
            self.free_flyers.push(index);
        }
        let mut support = self.supports[parent].clone();
        support.push(index);
        self.supports.push(support);
        self.joints.push(Joint {
            name: name.into(),
            kind,
            parent,
            placement,
            idx_q: self.nq,
            idx_v,
            limits,
            inertia: Inertia::zero(),
        });
        self.nq += kind.nq();
        self.nv += kind.nv();
        // The new DoFs close the subtree of every ancestor DoF.
        self.dof_subtree_end.resize(self.nv, self.nv);
        if let Some(&first) = self.dof_ancestors[idx_v].first() {
            self.dof_subtree_end[first] = self.nv;
            let ancestors = self.dof_ancestors[first].clone();
            for a in ancestors {
                self.dof_subtree_end[a] = self.nv;
            }
        }
        index
    }

    /// Welds a body with inertia `inertia` (expressed in its own frame, placed at
    /// `joint_m_body` in the joint frame) onto joint `joint`. Bodies on the universe are ignored.
    pub fn append_body(&mut self, joint: JointIndex, inertia: &Inertia, joint_m_body: &Se3) {
        if joint == 0 {
            return;
        }
        let j = &mut self.joints[joint - 1];
        j.inertia += inertia.transformed(joint_m_body);
    }

    /// Adds a named frame and returns its index. Looking a name up returns its first frame.
    pub fn add_frame(&mut self, frame: Frame) -> FrameIndex {
        let index = self.frames.len();
        self.frame_lookup.entry(frame.name.clone()).or_insert(index);
        self.frames.push(frame);
        index
    }

    /// Index of the first frame with this name.
    pub fn frame_id(&self, name: &str) -> Option<FrameIndex> {
        self.frame_lookup.get(name).copied()
    }

    /// Index of the moving joint with this name.
    pub fn joint_id(&self, name: &str) -> Option<JointIndex> {
        self.joints
            .iter()
            .position(|j| j.name == name)
            .map(|k| k + 1)
    }

    /// Total mass of the moving bodies, kg.
    pub fn total_mass(&self) -> f64 {
        self.joints.iter().map(|j| j.inertia.mass).sum()
    }

    /// The neutral configuration: zero position, identity quaternion, zero joint coordinates.
    pub fn neutral_configuration(&self) -> Vec<f64> {
        let mut q = vec![0.0; self.nq];
        for j in &self.joints {
            if j.kind == JointKind::FreeFlyer {
                q[j.idx_q + 6] = 1.0;
            }
        }
        q
    }

    /// The 1-DoF joints (all but the free flyer), in configuration order.
    pub fn actuated_joints(&self) -> impl Iterator<Item = &Joint> {
        self.joints
            .iter()
            .filter(|j| j.kind != JointKind::FreeFlyer)
    }
}
