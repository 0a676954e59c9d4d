//! The robot's layout: which joints and frames are the legs, feet, arms and grippers, resolved
//! once from a [`Model`] into typed handles.
//!
//! Everything downstream of the model (controller, commander, estimator, backends, logs)
//! addresses limbs through a [`RobotLayout`] — `layout.leg(Leg::FrontRight).foot`,
//! `layout.arm(Side::Left)?.gripper` — instead of frame and joint names. Names appear in this
//! file only: the Go1 / LocoMan URDF convention `{n}_{XX}_…` with `n_XX` one of `1_FR`,
//! `2_FL`, `3_RR`, `4_RL`; leg joints `…_hip_joint`, `…_thigh_joint`, `…_calf_joint` and the
//! foot link `…_foot`; on the front legs the loco-manipulator joints `…_joint_1` … `…_joint_3`
//! and the gripper link `…_eef`.
//!
//! A model with four legs and no arms (plain Go1) has a layout without arms; features that need
//! grippers get a [`LayoutError::NoGrippers`] from [`RobotLayout::arms`].
//!
//! ```
//! use locoman_model::assets;
//! use locoman_model::layout::{Leg, LegJoint, RobotLayout, Side};
//!
//! let model = assets::locoman();
//! let layout = RobotLayout::from_model(&model).unwrap();
//! let fr = layout.leg(Leg::FrontRight);
//! assert_eq!(model.frames[fr.foot].name, "1_FR_foot");
//! assert_eq!(model.joint(fr.joint(LegJoint::Calf)).name, "1_FR_calf_joint");
//! let left = layout.arm(Side::Left).unwrap();
//! assert_eq!(model.frames[left.gripper].name, "2_FL_eef");
//! ```

use crate::{FrameIndex, FrameKind, JointIndex, Model};

/// Which side of the robot, looking forward: a front leg and its loco-manipulator.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Side {
    /// FR leg, right gripper.
    Right,
    /// FL leg, left gripper.
    Left,
}

impl Side {
    /// Both sides, right first (the order of every `[_; 2]` per-side array).
    pub const BOTH: [Side; 2] = [Side::Right, Side::Left];

    /// Position in per-side arrays: right 0, left 1.
    pub fn index(self) -> usize {
        match self {
            Side::Right => 0,
            Side::Left => 1,
        }
    }

    /// The other side.
    pub fn other(self) -> Side {
        match self {
            Side::Right => Side::Left,
            Side::Left => Side::Right,
        }
    }

    /// The front leg on this side.
    pub fn front_leg(self) -> Leg {
        match self {
            Side::Right => Leg::FrontRight,
            Side::Left => Leg::FrontLeft,
        }
    }
}

impl std::fmt::Display for Side {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            Side::Right => "right",
            Side::Left => "left",
        })
    }
}

/// One of the four legs.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Leg {
    /// Front right (`1_FR`).
    FrontRight,
    /// Front left (`2_FL`).
    FrontLeft,
    /// Rear right (`3_RR`).
    RearRight,
    /// Rear left (`4_RL`).
    RearLeft,
}

impl Leg {
    /// All legs in the order of every `[_; 4]` per-leg array: FR, FL, RR, RL.
    pub const ALL: [Leg; 4] = [
        Leg::FrontRight,
        Leg::FrontLeft,
        Leg::RearRight,
        Leg::RearLeft,
    ];

    /// Position in per-leg arrays (FR 0, FL 1, RR 2, RL 3).
    pub fn index(self) -> usize {
        self as usize
    }

    /// The URDF name prefix (`1_FR` …), the one place names are spelled.
    fn prefix(self) -> &'static str {
        ["1_FR", "2_FL", "3_RR", "4_RL"][self.index()]
    }

    /// Short label: `FR`, `FL`, `RR`, `RL`.
    pub fn label(self) -> &'static str {
        ["FR", "FL", "RR", "RL"][self.index()]
    }
}

impl std::fmt::Display for Leg {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.label())
    }
}

/// A leg's joints, hip to foot.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum LegJoint {
    /// Hip abduction / adduction.
    Hip,
    /// Hip flexion.
    Thigh,
    /// Knee.
    Calf,
}

impl LegJoint {
    /// Hip, thigh, calf.
    pub const ALL: [LegJoint; 3] = [LegJoint::Hip, LegJoint::Thigh, LegJoint::Calf];

    /// Position in per-joint arrays, hip 0 to calf 2.
    pub fn index(self) -> usize {
        self as usize
    }

    fn suffix(self) -> &'static str {
        ["hip_joint", "thigh_joint", "calf_joint"][self as usize]
    }
}

/// A loco-manipulator's joints, from the calf out (the URDF's `joint_1` … `joint_3`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum ArmJoint {
    /// `joint_1`: unfolds the arm from the calf.
    First,
    /// `joint_2`.
    Second,
    /// `joint_3`: turns the gripper about its own axis.
    Third,
}

impl ArmJoint {
    /// First, second, third.
    pub const ALL: [ArmJoint; 3] = [ArmJoint::First, ArmJoint::Second, ArmJoint::Third];

    /// Position in per-joint arrays, first 0 to third 2.
    pub fn index(self) -> usize {
        self as usize
    }

    fn suffix(self) -> &'static str {
        ["joint_1", "joint_2", "joint_3"][self as usize]
    }
}

/// What a joint of the model is for.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum JointRole {
    /// A leg joint.
    Leg(Leg, LegJoint),
    /// A loco-manipulator joint.
    Arm(Side, ArmJoint),
}

/// Handles of one leg.
#[derive(Debug, Clone, PartialEq)]
pub struct LegLayout {
    /// Which leg.
    pub leg: Leg,
    /// Hip, thigh, calf joints.
    pub joints: [JointIndex; 3],
    /// Their slots in `q` (configuration vector).
    pub q: [usize; 3],
    /// Their slots in `v` (velocity vector).
    pub v: [usize; 3],
    /// The foot frame, at the centre of the foot's sphere.
    pub foot: FrameIndex,
    /// Radius of the foot's collision sphere, m (0 for a foot without one: a point foot). A
    /// stance foot rolls on it: its contact point is this far below the centre.
    pub foot_radius: f64,
}

impl LegLayout {
    /// The joint `which` of this leg.
    pub fn joint(&self, which: LegJoint) -> JointIndex {
        self.joints[which as usize]
    }
}

/// Handles of one loco-manipulator.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct ArmLayout {
    /// Which side.
    pub side: Side,
    /// `joint_1` … `joint_3`.
    pub joints: [JointIndex; 3],
    /// Their slots in `q`.
    pub q: [usize; 3],
    /// Their slots in `v`.
    pub v: [usize; 3],
    /// The gripper frame (`*_eef`, at the jaws' base).
    pub gripper: FrameIndex,
    /// Every link frame of the arm, from its mount on the calf (`*_link_1`, welded to the calf)
    /// out to the gripper: the links that may touch what the gripper holds.
    pub links: Vec<FrameIndex>,
}

impl ArmLayout {
    /// The joint `which` of this arm.
    pub fn joint(&self, which: ArmJoint) -> JointIndex {
        self.joints[which as usize]
    }
}

/// What a model lacks for a layout or for a feature that needs part of it.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum LayoutError {
    /// A leg's joint or foot is missing.
    #[error("robot `{robot}` has no {part} on leg {leg} (expected `{name}`)")]
    MissingLegPart {
        /// Robot name.
        robot: String,
        /// The leg.
        leg: Leg,
        /// What is missing (`foot frame`, `thigh joint` …).
        part: &'static str,
        /// The name looked for.
        name: String,
    },
    /// One arm is complete, the other is not.
    #[error("robot `{robot}` has an incomplete {side} arm: no `{name}`")]
    IncompleteArm {
        /// Robot name.
        robot: String,
        /// The side.
        side: Side,
        /// The name looked for.
        name: String,
    },
    /// A feature needs grippers and this robot has none.
    #[error("robot `{robot}` has no grippers (no loco-manipulator joints or `*_eef` frames)")]
    NoGrippers {
        /// Robot name.
        robot: String,
    },
}

/// Legs, feet, arms and grippers of a model as typed handles (see the module doc).
#[derive(Debug, Clone, PartialEq)]
pub struct RobotLayout {
    robot: String,
    legs: [LegLayout; 4],
    arms: Option<[ArmLayout; 2]>,
    /// Role of each joint index (0 = universe, 1 = free flyer: `None`).
    roles: Vec<Option<JointRole>>,
    /// Role of each actuated joint, in actuated order.
    actuated_roles: Vec<Option<JointRole>>,
    /// Position in the actuated order of each joint index (`None` for the free flyer).
    actuated_of: Vec<Option<usize>>,
}

impl RobotLayout {
    /// Resolves the layout of `model` (floating or fixed base): four legs are required, the two
    /// arms are optional (both or neither).
    pub fn from_model(model: &Model) -> Result<Self, LayoutError> {
        let robot = model.name.clone();
        let mut roles = vec![None; model.njoints()];
        let frame = |name: &str| {
            model.frame_id(name).filter(|&f| {
                // A link (not a joint of the same name).
                model.frames[f].kind == FrameKind::Body
            })
        };
        let slots = |joints: &[JointIndex; 3]| {
            (
                joints.map(|j| model.joint(j).idx_q),
                joints.map(|j| model.joint(j).idx_v),
            )
        };
        let mut legs = Vec::with_capacity(4);
        for leg in Leg::ALL {
            let missing = |part, name: String| LayoutError::MissingLegPart {
                robot: robot.clone(),
                leg,
                part,
                name,
            };
            let mut joints = [0; 3];
            for (slot, which) in joints.iter_mut().zip(LegJoint::ALL) {
                let name = format!("{}_{}", leg.prefix(), which.suffix());
                *slot = model.joint_id(&name).ok_or_else(|| {
                    missing(
                        ["hip joint", "thigh joint", "calf joint"][which as usize],
                        name,
                    )
                })?;
                roles[*slot] = Some(JointRole::Leg(leg, which));
            }
            let foot_name = format!("{}_foot", leg.prefix());
            let foot = frame(&foot_name).ok_or_else(|| missing("foot frame", foot_name))?;
            let (q, v) = slots(&joints);
            let foot_link = &model.frames[foot].name;
            let foot_radius = model
                .collisions
                .iter()
                .find_map(|c| match c.shape {
                    crate::Shape::Sphere { radius } if &c.link == foot_link => Some(radius),
                    _ => None,
                })
                .unwrap_or(0.0);
            legs.push(LegLayout {
                leg,
                joints,
                q,
                v,
                foot,
                foot_radius,
            });
        }
        let arm = |side: Side| -> Result<Option<ArmLayout>, String> {
            let prefix = side.front_leg().prefix();
            let mut joints = [0; 3];
            let mut found = 0;
            let mut first_missing = None;
            for (slot, which) in joints.iter_mut().zip(ArmJoint::ALL) {
                let name = format!("{prefix}_{}", which.suffix());
                match model.joint_id(&name) {
                    Some(j) => {
                        *slot = j;
                        found += 1;
                    }
                    None => {
                        first_missing.get_or_insert(name);
                    }
                }
            }
            let gripper_name = format!("{prefix}_eef");
            let gripper = frame(&gripper_name);
            match (found, gripper, first_missing) {
                (0, None, _) => Ok(None),
                (3, Some(gripper), _) => {
                    let (q, v) = slots(&joints);
                    let mount = frame(&format!("{prefix}_link_1"));
                    let links = model
                        .frames
                        .iter()
                        .enumerate()
                        .filter(|(k, f)| {
                            f.kind == FrameKind::Body
                                && (joints.contains(&f.parent_joint) || Some(*k) == mount)
                        })
                        .map(|(k, _)| k)
                        .collect();
                    Ok(Some(ArmLayout {
                        side,
                        joints,
                        q,
                        v,
                        gripper,
                        links,
                    }))
                }
                (_, _, Some(name)) => Err(name),
                (_, None, None) => Err(gripper_name),
                (_, Some(_), None) => unreachable!("three joints found means none missing"),
            }
        };
        let incomplete = |side, name| LayoutError::IncompleteArm {
            robot: robot.clone(),
            side,
            name,
        };
        let right = arm(Side::Right).map_err(|n| incomplete(Side::Right, n))?;
        let left = arm(Side::Left).map_err(|n| incomplete(Side::Left, n))?;
        let arms = match (right, left) {
            (Some(r), Some(l)) => Some([r, l]),
            (None, None) => None,
            (Some(_), None) => {
                return Err(incomplete(Side::Left, "2_FL_joint_1".into()));
            }
            (None, Some(_)) => {
                return Err(incomplete(Side::Right, "1_FR_joint_1".into()));
            }
        };
        if let Some(arms) = &arms {
            for a in arms {
                for (j, which) in a.joints.iter().zip(ArmJoint::ALL) {
                    roles[*j] = Some(JointRole::Arm(a.side, which));
                }
            }
        }
        let legs: [LegLayout; 4] = legs.try_into().expect("four legs pushed");
        let mut actuated_of = vec![None; model.njoints()];
        let mut actuated_roles = Vec::new();
        for (k, j) in model.joints.iter().enumerate() {
            if j.kind != crate::JointKind::FreeFlyer {
                actuated_of[k + 1] = Some(actuated_roles.len());
                actuated_roles.push(roles[k + 1]);
            }
        }
        Ok(Self {
            robot,
            legs,
            arms,
            roles,
            actuated_roles,
            actuated_of,
        })
    }

    /// The robot's name (the model's).
    pub fn robot(&self) -> &str {
        &self.robot
    }

    /// The four legs, FR, FL, RR, RL.
    pub fn legs(&self) -> &[LegLayout; 4] {
        &self.legs
    }

    /// One leg.
    pub fn leg(&self, leg: Leg) -> &LegLayout {
        &self.legs[leg.index()]
    }

    /// The four foot frames, FR, FL, RR, RL.
    pub fn feet(&self) -> [FrameIndex; 4] {
        self.legs.each_ref().map(|l| l.foot)
    }

    /// True when the robot carries the two loco-manipulators.
    pub fn has_grippers(&self) -> bool {
        self.arms.is_some()
    }

    /// Both arms, right then left, or [`LayoutError::NoGrippers`].
    pub fn arms(&self) -> Result<&[ArmLayout; 2], LayoutError> {
        self.arms.as_ref().ok_or_else(|| LayoutError::NoGrippers {
            robot: self.robot.clone(),
        })
    }

    /// One arm, or [`LayoutError::NoGrippers`].
    pub fn arm(&self, side: Side) -> Result<&ArmLayout, LayoutError> {
        Ok(&self.arms()?[side.index()])
    }

    /// The two gripper frames (right, left), or [`LayoutError::NoGrippers`].
    pub fn grippers(&self) -> Result<[FrameIndex; 2], LayoutError> {
        Ok(self.arms()?.each_ref().map(|a| a.gripper))
    }

    /// The leg whose foot frame `frame` is.
    pub fn foot_of(&self, frame: FrameIndex) -> Option<Leg> {
        self.legs.iter().find(|l| l.foot == frame).map(|l| l.leg)
    }

    /// The arm that link frame `frame` belongs to (see [`ArmLayout::links`]).
    pub fn arm_of(&self, frame: FrameIndex) -> Option<Side> {
        self.arms
            .as_ref()?
            .iter()
            .find(|a| a.links.contains(&frame))
            .map(|a| a.side)
    }

    /// What joint `joint` is for (`None` for the universe, the free flyer and joints that are
    /// neither leg nor arm).
    pub fn joint_role(&self, joint: JointIndex) -> Option<JointRole> {
        self.roles.get(joint).copied().flatten()
    }

    /// The role of every actuated joint, in the actuated order of commands and readings
    /// (`model.actuated_joints()`).
    pub fn actuated_roles(&self) -> &[Option<JointRole>] {
        &self.actuated_roles
    }

    /// Position of joint `joint` in the actuated order (`None` for the universe and the free
    /// flyer).
    pub fn actuated_index(&self, joint: JointIndex) -> Option<usize> {
        self.actuated_of.get(joint).copied().flatten()
    }

    /// True when actuated joint number `k` (actuated order) is a loco-manipulator joint, driven
    /// by an arm servo (a Dynamixel XC330 on the robot) rather than a Go1 motor.
    pub fn is_arm_actuator(&self, k: usize) -> bool {
        matches!(self.actuated_roles.get(k), Some(Some(JointRole::Arm(..))))
    }

    /// The leg or arm a frame hangs on (its parent joint's role), e.g. to tell a foot's
    /// collision sphere from the trunk's.
    pub fn frame_role(&self, model: &Model, frame: FrameIndex) -> Option<JointRole> {
        self.joint_role(model.frames.get(frame)?.parent_joint)
    }
}

/// The actuated joints' roles of `model` (actuated order), all `None` for a model without a
/// layout: for code that also serves models that are not legged robots.
pub fn actuated_roles(model: &Model) -> Vec<Option<JointRole>> {
    match RobotLayout::from_model(model) {
        Ok(layout) => layout.actuated_roles,
        Err(_) => vec![None; model.actuated_joints().count()],
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::assets::{go1, locoman};

    #[test]
    fn locoman_has_legs_and_arms_with_their_names() {
        let model = locoman();
        let layout = RobotLayout::from_model(&model).unwrap();
        for leg in Leg::ALL {
            let l = layout.leg(leg);
            assert_eq!(l.leg, leg);
            for which in LegJoint::ALL {
                let j = l.joint(which);
                assert_eq!(layout.joint_role(j), Some(JointRole::Leg(leg, which)));
                assert!(model.joint(j).name.ends_with(which.suffix()));
                assert!(model.joint(j).name.starts_with(leg.prefix()));
            }
            assert_eq!(model.frames[l.foot].name, format!("{}_foot", leg.prefix()));
            assert_eq!(layout.foot_of(l.foot), Some(leg));
            assert_eq!(l.foot_radius, 0.02, "Go1's foot sphere");
            assert_eq!(layout.arm_of(l.foot), None);
        }
        for side in Side::BOTH {
            let a = layout.arm(side).unwrap();
            for which in ArmJoint::ALL {
                assert_eq!(
                    layout.joint_role(a.joint(which)),
                    Some(JointRole::Arm(side, which))
                );
            }
            assert!(model.frames[a.gripper].name.ends_with("_eef"));
            let names: Vec<&str> = a
                .links
                .iter()
                .map(|&f| model.frames[f].name.as_str())
                .collect();
            let p = side.front_leg().prefix();
            assert_eq!(
                names,
                ["link_1", "link_2", "link_3", "eef"].map(|l| format!("{p}_{l}")),
                "the arm's links, mount first"
            );
            assert_eq!(layout.arm_of(a.gripper), Some(side));
            assert_eq!(
                layout.frame_role(&model, a.gripper),
                Some(JointRole::Arm(side, ArmJoint::Third))
            );
        }
        // 6 base + 12 leg + 6 arm velocity DoFs, each joint with exactly one role.
        let roles = (1..model.njoints())
            .filter(|&j| layout.joint_role(j).is_some())
            .count();
        assert_eq!(roles, 18);
        assert_eq!(layout.joint_role(1), None, "the free flyer has no role");
    }

    #[test]
    fn go1_has_legs_and_no_grippers() {
        let model = go1();
        let layout = RobotLayout::from_model(&model).unwrap();
        assert!(!layout.has_grippers());
        let err = layout.grippers().unwrap_err();
        assert!(matches!(err, LayoutError::NoGrippers { .. }));
        assert!(err.to_string().contains("has no grippers"), "{err}");
    }

    #[test]
    fn a_model_without_legs_is_refused_by_name() {
        let model = Model::new("stick", crate::BaseKind::Floating);
        let err = RobotLayout::from_model(&model).unwrap_err();
        assert!(
            err.to_string().contains("1_FR_hip_joint"),
            "the error names what it looked for: {err}"
        );
        let fixed =
            crate::load_urdf_str(crate::assets::LOCOMAN_URDF, crate::BaseKind::Fixed).unwrap();
        let layout = RobotLayout::from_model(&fixed).unwrap();
        assert!(
            layout.has_grippers(),
            "a fixed-base LocoMan still has its limbs"
        );
    }

    #[test]
    fn slots_and_actuated_indices_map_back_to_roles() {
        let model = locoman();
        let layout = RobotLayout::from_model(&model).unwrap();
        let calf = layout.leg(Leg::RearLeft);
        let calf_joint = calf.joint(LegJoint::Calf);
        assert_eq!(model.joint(calf_joint).idx_q, calf.q[2]);
        assert_eq!(
            layout.actuated_roles()[layout.actuated_index(calf_joint).unwrap()],
            Some(JointRole::Leg(Leg::RearLeft, LegJoint::Calf))
        );
        let arm = layout.arm(Side::Right).unwrap().joint(ArmJoint::Second);
        let k = layout.actuated_index(arm).unwrap();
        assert_eq!(model.actuated_joints().nth(k).unwrap().name, "1_FR_joint_2");
        assert!(layout.is_arm_actuator(k));
        assert_eq!(layout.actuated_roles().len(), 18);
        assert_eq!(
            (0..18).filter(|&k| layout.is_arm_actuator(k)).count(),
            6,
            "six arm servos"
        );
    }
}
