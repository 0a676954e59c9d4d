//! Shared set-up of the closed-loop tests: LocoMan standing in MuJoCo, the WBIC in the loop on
//! ground-truth state, and smooth target profiles.
#![allow(dead_code)]

use locoman_control::wbic::{
    OrientationTarget, PointTarget, SafetyLimits, TaskGains, WbcCommand, WbcConfig, WbcError,
    WbcOutput, WholeBodyController,
};
use locoman_model::assets;
use locoman_model::spatial::{quat_xyzw_to_matrix, Mat3, Vec3};
use locoman_model::Model;
use locoman_robot::{GroundTruthSource, JointCommand, Robot, RobotCommand};
use locoman_sim::stand::stand_command;
use locoman_sim::{Scene, SimConfig, SimRobot};

/// Folded arm angles (spec §2.9), right and left.
pub const FOLDED: [[f64; 3]; 2] = [
    [-std::f64::consts::PI, -0.05, 0.0],
    [-std::f64::consts::PI, 0.05, 0.0],
];

/// Joint PD gains of the manipulation modes (spec §3.2, `*_stance_mani`).
pub fn joint_gains(name: &str) -> (f64, f64) {
    if name.ends_with("joint_1") {
        (50.0, 0.1)
    } else if name.ends_with("joint_2") {
        (5.0, 0.01)
    } else if name.ends_with("joint_3") {
        (0.05, 0.0001)
    } else {
        (60.0, 2.0)
    }
}

/// Quintic smooth step from 0 to 1 over `duration`: (s, ṡ, s̈) at time `t`.
pub fn smooth(t: f64, duration: f64) -> (f64, f64, f64) {
    let x = (t / duration).clamp(0.0, 1.0);
    let s = x * x * x * (10.0 - 15.0 * x + 6.0 * x * x);
    if !(0.0..=duration).contains(&t) {
        return (s, 0.0, 0.0);
    }
    let ds = 30.0 * x * x * (1.0 - x) * (1.0 - x) / duration;
    let dds = 60.0 * x * (1.0 - x) * (1.0 - 2.0 * x) / (duration * duration);
    (s, ds, dds)
}

/// A point moving smoothly from `a` to `b` over `duration`, at time `t`.
pub fn blend(a: Vec3, b: Vec3, t: f64, duration: f64) -> PointTarget {
    let (s, ds, dds) = smooth(t, duration);
    PointTarget {
        position: a + (b - a) * s,
        velocity: (b - a) * ds,
        acceleration: (b - a) * dds,
    }
}

/// The simulation and controller, standing after half a second of PD stand.
pub struct Rig {
    pub model: Model,
    pub robot: SimRobot,
    pub wbc: WholeBodyController,
    names: Vec<String>,
}

impl Rig {
    pub fn standing() -> Self {
        let model = assets::locoman();
        let config = SimConfig::default();
        let mut robot = SimRobot::new(&model, config.clone(), &Scene::default()).unwrap();
        let stand = assets::standing_configuration(&model, config.initial_height);
        let hold = stand_command(&model, &stand);
        for _ in 0..200 {
            robot.write(&hold).unwrap();
            robot.step().unwrap();
        }
        let wbc = WholeBodyController::new(&model, WbcConfig::default()).unwrap();
        let names = model.actuated_joints().map(|j| j.name.clone()).collect();
        Self {
            model,
            robot,
            wbc,
            names,
        }
    }

    pub fn q(&self) -> Vec<f64> {
        self.robot.ground_truth().q.clone()
    }

    pub fn torso(&self) -> (Vec3, Mat3) {
        let q = self.q();
        (
            Vec3::new(q[0], q[1], q[2]),
            quat_xyzw_to_matrix(q[3], q[4], q[5], q[6]),
        )
    }

    pub fn frame_position(&self, name: &str) -> Vec3 {
        self.robot.frame_pose(name).unwrap().translation
    }

    /// Orientation targets that hold both arms folded.
    pub fn folded_grippers(&mut self) -> [OrientationTarget; 2] {
        let q = self.q();
        [
            OrientationTarget::hold(
                self.wbc
                    .gripper_rotation_for_arm_angles(&q, 0, FOLDED[0])
                    .unwrap(),
            ),
            OrientationTarget::hold(
                self.wbc
                    .gripper_rotation_for_arm_angles(&q, 1, FOLDED[1])
                    .unwrap(),
            ),
        ]
    }

    /// A command holding the torso at `(p, r)` on four feet with folded arms.
    pub fn stance_command(&mut self, p: Vec3, r: Mat3) -> WbcCommand {
        WbcCommand {
            torso_position: PointTarget::hold(p),
            torso_orientation: OrientationTarget::hold(r),
            contacts: [true; 4],
            swing_feet: [None; 4],
            gripper_positions: [None, None],
            gripper_orientations: self.folded_grippers(),
            gains: TaskGains::manipulation(),
            limits: SafetyLimits::manipulation(),
            torso_tasks: true,
        }
    }

    /// One control tick: WBIC on the true state, its output through the joint PD.
    pub fn tick(&mut self, cmd: &WbcCommand) -> Result<WbcOutput, WbcError> {
        let truth = self.robot.ground_truth().clone();
        let out = self.wbc.compute(&truth.q, &truth.v, cmd)?.clone();
        let joints = self
            .names
            .iter()
            .enumerate()
            .map(|(i, n)| {
                let (kp, kd) = joint_gains(n);
                JointCommand {
                    q_des: out.q_des[i],
                    dq_des: out.dq_des[i],
                    tau_ff: out.tau_ff[i],
                    kp,
                    kd,
                }
            })
            .collect();
        self.robot
            .write(&RobotCommand {
                joints,
                gripper_jaws: [0.02, 0.02],
            })
            .unwrap();
        self.robot.step().unwrap();
        assert!(
            !self.robot.ground_truth().body_contact,
            "only feet touch at t = {}",
            self.robot.ground_truth().time
        );
        Ok(out)
    }

    pub fn dt(&self) -> f64 {
        self.robot.control_dt()
    }
}
