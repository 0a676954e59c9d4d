//! Shared scaffolding of the estimators' closed-loop tests.

#![allow(dead_code)]

use locoman_control::joint_pd::{pd_command, GainSet};
use locoman_control::wbic::WbcOutput;
use locoman_model::Model;
use locoman_robot::Robot;
use locoman_sim::{SensorNoise, SimRobot};

/// Sends a controller output through the joint PD (stance gains) and steps one control tick.
pub fn send(model: &Model, robot: &mut SimRobot, out: &WbcOutput) {
    robot
        .write(&pd_command(
            model,
            &out.q_des,
            &out.dq_des,
            &out.tau_ff,
            GainSet::Manipulation,
        ))
        .unwrap();
    robot.step().unwrap();
}

/// Go1-like sensor imperfections (the built-in scenes' `[sim.noise]`) with random seed `seed`.
pub fn go1_noise(seed: u64) -> SensorNoise {
    SensorNoise {
        gyro_std: 0.005,
        gyro_bias: [0.002, -0.002, 0.001],
        accel_std: 0.05,
        accel_bias: [0.02, -0.02, 0.03],
        encoder_resolution: 2e-4,
        joint_velocity_std: 0.02,
        foot_force_std: 1.0,
        orientation_std: 0.002,
        yaw_drift: 0.001,
        seed,
    }
}
