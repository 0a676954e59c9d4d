//! What the controller is asked each tick: the typed [`WbcCommand`] (targets per task, the
//! contact set, gains and the mode's safety limits) and its validation.

use locoman_model::spatial::{Mat3, Vec3};
use locoman_model::Side;

use super::WbcError;

/// Desired position, velocity and acceleration of a point, world frame (m, m/s, m/s²).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PointTarget {
    /// Position, m.
    pub position: Vec3,
    /// Velocity, m/s.
    pub velocity: Vec3,
    /// Acceleration, m/s².
    pub acceleration: Vec3,
}

impl PointTarget {
    /// A point held still.
    pub fn hold(position: Vec3) -> Self {
        Self {
            position,
            velocity: Vec3::zeros(),
            acceleration: Vec3::zeros(),
        }
    }
}

/// Desired orientation world←frame, angular velocity and acceleration (world axes).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct OrientationTarget {
    /// Rotation world←frame.
    pub rotation: Mat3,
    /// Angular velocity, rad/s.
    pub angular_velocity: Vec3,
    /// Angular acceleration, rad/s².
    pub angular_acceleration: Vec3,
}

impl OrientationTarget {
    /// An orientation held still.
    pub fn hold(rotation: Mat3) -> Self {
        Self {
            rotation,
            angular_velocity: Vec3::zeros(),
            angular_acceleration: Vec3::zeros(),
        }
    }
}

/// Kp/Kd of one task (same gain on each axis).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Gains {
    /// Stiffness, 1/s².
    pub kp: f64,
    /// Damping, 1/s.
    pub kd: f64,
}

/// Task gains (paper Table V; docs/reference-notes.md §3).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TaskGains {
    /// Torso position.
    pub torso_position: Gains,
    /// Torso orientation.
    pub torso_orientation: Gains,
    /// Swing-foot position.
    pub foot_position: Gains,
    /// Gripper position.
    pub gripper_position: Gains,
    /// Gripper orientation.
    pub gripper_orientation: Gains,
}

impl TaskGains {
    /// The manipulation-mode gains (stance, single foot, single gripper, bimanual).
    pub fn manipulation() -> Self {
        Self {
            torso_position: Gains { kp: 100.0, kd: 1.0 },
            torso_orientation: Gains { kp: 100.0, kd: 1.0 },
            foot_position: Gains {
                kp: 100.0,
                kd: 10.0,
            },
            gripper_position: Gains {
                kp: 100.0,
                kd: 10.0,
            },
            gripper_orientation: Gains {
                kp: 100.0,
                kd: 10.0,
            },
        }
    }

    /// The locomotion-mode gains.
    pub fn locomotion() -> Self {
        Self {
            torso_position: Gains {
                kp: 100.0,
                kd: 10.0,
            },
            torso_orientation: Gains {
                kp: 100.0,
                kd: 10.0,
            },
            ..Self::manipulation()
        }
    }
}

/// Limits checked before anything reaches the actuators (docs/reference-notes.md §11; per mode). A Δq up to
/// [`DELTA_Q_CLAMP_BAND`](super::DELTA_Q_CLAMP_BAND) times its limit is clamped to it; anything beyond a limit refuses the
/// tick. Joint position limits are not among them: the joint-limit task holds a joint whose
/// target leaves its range at the limit, in every mode (see [`WholeBodyController::compute`](super::WholeBodyController::compute)).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SafetyLimits {
    /// Largest |Δq| of a joint, rad.
    pub max_delta_q: f64,
    /// Largest |q̇_des| of a joint, rad/s.
    pub max_dq: f64,
    /// Largest |q̈_cmd| of a joint (before clipping), rad/s².
    pub max_ddq: f64,
}

impl SafetyLimits {
    /// Manipulation modes: 0.5 rad, 100 rad/s, 60 rad/s².
    pub fn manipulation() -> Self {
        Self {
            max_delta_q: 0.5,
            max_dq: 100.0,
            max_ddq: 60.0,
        }
    }

    /// Locomotion modes: 3 rad, 1000 rad/s, 1000 rad/s².
    pub fn locomotion() -> Self {
        Self {
            max_delta_q: 3.0,
            max_dq: 1000.0,
            max_ddq: 1000.0,
        }
    }
}

/// What the controller should do this tick.
#[derive(Debug, Clone, PartialEq)]
pub struct WbcCommand {
    /// Torso (base frame) position target.
    pub torso_position: PointTarget,
    /// Torso orientation target.
    pub torso_orientation: OrientationTarget,
    /// Which feet are in contact (FR, FL, RR, RL).
    pub contacts: [bool; 4],
    /// Targets of the feet not in contact (ignored for stance feet; a swing foot without a
    /// target is an error).
    pub swing_feet: [Option<PointTarget>; 4],
    /// Position targets of manipulated grippers (right, left); `None` = not manipulating.
    pub gripper_positions: [Option<PointTarget>; 2],
    /// Orientation targets of both grippers (they hold the arms in every mode).
    pub gripper_orientations: [OrientationTarget; 2],
    /// Task gains.
    pub gains: TaskGains,
    /// Safety limits of the current mode.
    pub limits: SafetyLimits,
    /// Track the torso tasks (first in every mode but bimanual, where the paper's Table III
    /// leads with the grippers and leaves the torso to the null space).
    pub torso_tasks: bool,
}

/// A 6D target of a frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PoseTarget {
    /// Position part.
    pub position: PointTarget,
    /// Orientation part.
    pub orientation: OrientationTarget,
}

impl WbcCommand {
    fn base(locomotion: bool, torso: &PoseTarget, grippers: [OrientationTarget; 2]) -> Self {
        Self {
            torso_position: torso.position,
            torso_orientation: torso.orientation,
            contacts: [true; 4],
            swing_feet: [None; 4],
            gripper_positions: [None, None],
            gripper_orientations: grippers,
            gains: if locomotion {
                TaskGains::locomotion()
            } else {
                TaskGains::manipulation()
            },
            limits: if locomotion {
                SafetyLimits::locomotion()
            } else {
                SafetyLimits::manipulation()
            },
            torso_tasks: true,
        }
    }

    /// Stance: torso 6D on four feet; `arms` hold the grippers (e.g. at folded joint angles,
    /// see [`WholeBodyController::gripper_rotation_for_arm_angles`](super::WholeBodyController::gripper_rotation_for_arm_angles)).
    pub fn stance(torso: &PoseTarget, arms: [OrientationTarget; 2]) -> Self {
        Self::base(false, torso, arms)
    }

    /// Single-foot manipulation (Table III): torso 6D, then the front leg on `side` lifted to
    /// `foot`.
    pub fn single_foot(
        torso: &PoseTarget,
        side: Side,
        foot: PointTarget,
        arms: [OrientationTarget; 2],
    ) -> Self {
        let leg = side.front_leg().index();
        let mut c = Self::base(false, torso, arms);
        c.contacts[leg] = false;
        c.swing_feet[leg] = Some(foot);
        c
    }

    /// Single-gripper manipulation (Table III): torso 6D, then the gripper on `side` in 6D
    /// (its front leg lifted); the other arm holds.
    pub fn single_gripper(
        torso: &PoseTarget,
        side: Side,
        gripper: &PoseTarget,
        other_arm: OrientationTarget,
    ) -> Self {
        let mut arms = [other_arm; 2];
        arms[side.index()] = gripper.orientation;
        let mut c = Self::base(false, torso, arms);
        c.contacts[side.front_leg().index()] = false;
        c.gripper_positions[side.index()] = Some(gripper.position);
        c
    }

    /// Bimanual manipulation on the rear feet (Table III): gripper positions, then gripper
    /// orientations; no torso task (set `torso_tasks` to add the reference code's).
    pub fn bimanual(torso: &PoseTarget, grippers: [PoseTarget; 2]) -> Self {
        let mut c = Self::base(
            false,
            torso,
            [grippers[0].orientation, grippers[1].orientation],
        );
        c.contacts = [false, false, true, true];
        c.gripper_positions = [Some(grippers[0].position), Some(grippers[1].position)];
        c.torso_tasks = false;
        c
    }

    /// Locomotion (Table III): torso 6D (integrated from the velocity command), the gait's
    /// contacts and the swing feet; the arms hold.
    pub fn locomotion(
        torso: &PoseTarget,
        contacts: [bool; 4],
        swing_feet: [Option<PointTarget>; 4],
        arms: [OrientationTarget; 2],
    ) -> Self {
        let mut c = Self::base(true, torso, arms);
        c.contacts = contacts;
        c.swing_feet = swing_feet;
        c
    }

    /// Loco-manipulation (Table III): locomotion with the gripper orientations given in the
    /// world.
    pub fn loco_manipulation(
        torso: &PoseTarget,
        contacts: [bool; 4],
        swing_feet: [Option<PointTarget>; 4],
        grippers_world: [OrientationTarget; 2],
    ) -> Self {
        Self::locomotion(torso, contacts, swing_feet, grippers_world)
    }
}

pub(super) fn validate_command(cmd: &WbcCommand) -> Result<(), WbcError> {
    let finite3 = |v: &Vec3| v.iter().all(|x| x.is_finite());
    let point =
        |p: &PointTarget| finite3(&p.position) && finite3(&p.velocity) && finite3(&p.acceleration);
    let orient = |o: &OrientationTarget| {
        o.rotation.iter().all(|x| x.is_finite())
            && finite3(&o.angular_velocity)
            && finite3(&o.angular_acceleration)
            && (o.rotation.transpose() * o.rotation - Mat3::identity()).amax() < 1e-6
    };
    let ok = point(&cmd.torso_position)
        && orient(&cmd.torso_orientation)
        && cmd.swing_feet.iter().flatten().all(point)
        && cmd.gripper_positions.iter().flatten().all(point)
        && cmd.gripper_orientations.iter().all(orient);
    if !ok {
        return Err(WbcError::BadInput {
            reason: "a target is not finite or a rotation is not orthonormal".into(),
        });
    }
    if !cmd.contacts.iter().any(|c| *c) {
        return Err(WbcError::BadInput {
            reason: "no foot in contact".into(),
        });
    }
    Ok(())
}
