//! Shared scaffolding of the commander's closed-loop tests: a LocoMan standing in MuJoCo, the
//! folded-arm targets and the gain set per mode.

#![allow(dead_code)]

use locoman_commander::{FsmState, Mode};
use locoman_control::joint_pd::{pd_command, GainSet};
use locoman_control::wbic::{OrientationTarget, WbcOutput, WholeBodyController};
use locoman_model::{assets, Model};
use locoman_robot::Robot;
use locoman_sim::{Scene, SimRobot};

/// LocoMan in `scene`, after 0.5 s (200 control ticks) of the PD stand.
pub fn standing_robot(scene: &Scene) -> (Model, SimRobot) {
    let model = assets::locoman();
    let mut robot = SimRobot::new(&model, scene.sim.clone(), scene).unwrap();
    locoman_runtime::testkit::hold_stand(&mut robot, &model, scene.sim.initial_height, 200)
        .unwrap();
    (model, robot)
}

/// Orientation targets holding both arms folded (reset angles) at configuration `q`.
pub fn folded_arms(wbc: &mut WholeBodyController, q: &[f64]) -> [OrientationTarget; 2] {
    [0, 1].map(|k| {
        OrientationTarget::hold(
            wbc.gripper_rotation_for_arm_angles(q, k, assets::ARM_RESET_Q[k])
                .unwrap(),
        )
    })
}

/// Sends a controller output through the joint PD with gain set `set` and steps the physics
/// one control tick.
pub fn send(model: &Model, robot: &mut SimRobot, out: &WbcOutput, set: GainSet) {
    robot
        .write(&pd_command(
            model,
            &out.q_des,
            &out.dq_des,
            &out.tau_ff,
            set,
        ))
        .unwrap();
    robot.step().unwrap();
}

/// The joint gains for the commander's state: stance gains in stance, locomotion gains
/// otherwise (as the tests of the trot have always run).
pub fn gains_for(state: FsmState) -> GainSet {
    if matches!(state, FsmState::In(Mode::Stance)) {
        GainSet::Manipulation
    } else {
        GainSet::Locomotion
    }
}
