//! Physical checks of the simulation: a free-falling LocoMan conserves energy (and MuJoCo's
//! energy agrees with ours), and a box squeezed by the gripper jaws does not slip while held.

use locoman_control::joint_pd::stand_command;
use locoman_dynamics::algorithm::{com, crba};
use locoman_dynamics::Data;
use locoman_model::assets;
use locoman_model::spatial::{matrix_to_quat_xyzw, Vec3};
use locoman_robot::{GroundTruthSource, Robot};
use locoman_sim::mjcf::{jaw_joint_names, JAW_CENTRE_Z};
use locoman_sim::{Integrator, MjcfOptions, MujocoModel, Scene, SimConfig, SimRobot};
use nalgebra::DVector;

fn our_energy(model: &locoman_model::Model, q: &[f64], v: &[f64]) -> f64 {
    let mut data = Data::new(model);
    let m = crba::crba(model, &mut data, q).unwrap().clone();
    let vd = DVector::from_column_slice(v);
    let kinetic = 0.5 * vd.dot(&(&m * &vd));
    let c = com::center_of_mass(model, &mut data, q).unwrap();
    kinetic - data.mass * model.gravity.dot(&c)
}

#[test]
fn free_fall_conserves_energy() {
    let model = assets::locoman();
    let options = MjcfOptions {
        integrator: Integrator::Rk4,
        timestep: 0.0005,
        energy: true,
        ..MjcfOptions::rigid_body_only()
    };
    let mut sim = MujocoModel::new(&model, &options).unwrap();
    // Tumbling and flailing a little, far from joint limits, 5 m above nothing.
    let mut q = assets::standing_configuration(&model, 5.0);
    for j in model
        .actuated_joints()
        .filter(|j| j.name.ends_with("joint_1"))
    {
        q[j.idx_q] = -1.5;
    }
    let mut v = vec![0.0; model.nv];
    v[..6].copy_from_slice(&[0.3, -0.2, 0.5, 0.8, -0.5, 0.3]);
    for (k, j) in model.actuated_joints().enumerate() {
        v[j.idx_v] = if k % 2 == 0 { 0.3 } else { -0.3 };
    }
    sim.set_state(&q, &v).unwrap();
    let e0 = our_energy(&model, &q, &v);
    let mj0 = sim.data.energy()[0] + sim.data.energy()[1];
    let (mut qs, mut vs) = (q.clone(), v.clone());
    let mut worst = 0.0f64;
    for _ in 0..600 {
        sim.data.step();
        sim.read_state(&mut qs, &mut vs);
        let e = our_energy(&model, &qs, &vs);
        worst = worst.max((e - e0).abs());
        // MuJoCo's own bookkeeping of the same energy (up to its constant offset).
        let mj = sim.data.energy()[0] + sim.data.energy()[1];
        assert!(
            ((mj - mj0) - (e - e0)).abs() < 1e-6,
            "MuJoCo energy change {} vs ours {}",
            mj - mj0,
            e - e0
        );
    }
    println!("energy drift over 0.3 s of free fall: {worst:.2e} J (of {e0:.3} J)");
    assert!(
        worst < 1e-6 * e0.abs().max(1.0),
        "energy drifted by {worst} J"
    );
    assert!(qs[2] < 5.0 - 0.25, "it fell: z = {}", qs[2]);
}

#[test]
fn grasped_box_does_not_slip() {
    let model = assets::locoman();
    let scene = Scene::from_toml(
        r#"
        [[object]]
        name = "cube"
        shape = "box"
        size = [0.02, 0.02, 0.02]
        mass = 0.03
        pos = [1.0, 1.0, 0.01]
        friction = 1.0
        "#,
    )
    .unwrap();
    let config = SimConfig::default();
    let mut robot = SimRobot::new(&model, config.clone(), &scene).unwrap();
    // Stand with the right arm reaching forward.
    let mut target = assets::standing_configuration(&model, config.initial_height);
    let j1 = model.joint(model.joint_id("1_FR_joint_1").unwrap());
    target[j1.idx_q] = -1.2;
    robot.reset(&target).unwrap();
    let mut cmd = stand_command(&model, &target);
    cmd.gripper_jaws = [0.0, 0.02];
    let steps_per_s = (1.0 / robot.control_dt()).round() as usize;
    for _ in 0..steps_per_s / 2 {
        robot.write(&cmd).unwrap();
        robot.step().unwrap();
    }
    // Put the cube between the jaws, fingers touching it, and squeeze.
    let (jaws_pos, jaws_rot) = robot.mujoco().body_pose("1_FR_eef_jaws").unwrap();
    let centre = jaws_pos + jaws_rot * Vec3::new(0.0, 0.0, JAW_CENTRE_Z);
    let quat = matrix_to_quat_xyzw(&jaws_rot);
    {
        let sim = robot.mujoco_mut();
        sim.set_free_body_pose("cube", [centre.x, centre.y, centre.z], quat)
            .unwrap();
        for name in jaw_joint_names("1_FR_eef") {
            sim.set_joint_position(&name, 0.004).unwrap();
        }
    }
    for _ in 0..steps_per_s / 5 {
        robot.write(&cmd).unwrap();
        robot.step().unwrap();
    }
    let in_jaws = |robot: &SimRobot| {
        let (p, r) = robot.mujoco().body_pose("1_FR_eef_jaws").unwrap();
        let (c, _) = robot.mujoco().body_pose("cube").unwrap();
        r.transpose() * (c - p)
    };
    let start = in_jaws(&robot);
    let mut worst = 0.0f64;
    for _ in 0..2 * steps_per_s {
        robot.write(&cmd).unwrap();
        robot.step().unwrap();
        worst = worst.max((in_jaws(&robot) - start).norm());
    }
    println!(
        "cube slip in the jaws over 2 s: {worst:.2e} m; cube at {:?} in the jaw frame",
        start
    );
    assert!(
        (start - Vec3::new(0.0, 0.0, JAW_CENTRE_Z)).norm() < 0.005,
        "the cube sits between the jaws: {start}"
    );
    assert!(worst < 0.001, "the cube slipped {worst} m");
    assert!(robot.ground_truth().q[2] > 0.2, "the robot still stands");
}
