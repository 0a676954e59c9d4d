//! Bimanual manipulation seated on the rear legs (issue #5, the upright stance once reached):
//! started in the seat (trunk at 100° of pitch, rear legs at the reference's hold), the seated
//! controller drives both grippers along 6D paths for 10 s while the seat stays put and the
//! trunk touches nothing.

use locoman_commander::{Directive, JointTargets, SeatedTargets};
use locoman_control::joint_pd::GainSet;
use locoman_control::wbic::{OrientationTarget, PointTarget, PoseTarget};
use locoman_experiments::workspace::{posture_configuration, Posture};
use locoman_model::assets;
use locoman_model::spatial::{log_so3, quat_xyzw_to_matrix, rpy_to_matrix, Vec3};
use locoman_robot::{GroundTruthSource, Robot};
use locoman_runtime::{GroundTruthState, Runtime, RuntimeConfig, Scripted};
use locoman_sim::{Scene, SimRobot};

fn pitch_of(q: &[f64]) -> f64 {
    let r = quat_xyzw_to_matrix(q[3], q[4], q[5], q[6]);
    let up = r[(2, 0)].clamp(-1.0, 1.0).asin();
    if r[(0, 0)] < 0.0 {
        std::f64::consts::PI - up
    } else {
        up
    }
}

#[test]
fn both_grippers_track_6d_paths_for_10_s_while_seated() {
    let model = assets::locoman();
    let scene = Scene::default();
    let mut robot = SimRobot::new(&model, scene.sim.clone(), &scene).unwrap();
    // The seat: the upright posture of the workspace analysis pitched to 100°, front limbs raised.
    let mut q = posture_configuration(&model, Posture::Upright).unwrap();
    let half = -1.75f64 / 2.0;
    q[3..7].copy_from_slice(&[0.0, half.sin(), 0.0, half.cos()]);
    for j in model.actuated_joints() {
        let front = j.name.contains("1_FR") || j.name.contains("2_FL");
        if front && j.name.ends_with("thigh_joint") {
            q[j.idx_q] = 1.4;
        }
        if front && j.name.ends_with("calf_joint") {
            q[j.idx_q] = -2.0;
        }
        if j.name.ends_with("joint_1") {
            q[j.idx_q] = -1.5;
        }
    }
    q[2] += 0.05;
    robot.reset(&q).unwrap();
    let hold: Vec<f64> = model.actuated_joints().map(|j| q[j.idx_q]).collect();
    let zeros = vec![0.0; hold.len()];
    // Every joint on the reset gains (legs 200 / 2), through the runtime on the true state.
    let hold = JointTargets {
        q_des: hold,
        dq_des: zeros.clone(),
        tau_ff: zeros,
        leg_gains: (200.0, 2.0),
    };
    let mut runtime = Runtime::with_state_source(
        &model,
        RuntimeConfig {
            settle_s: 0.0,
            ..RuntimeConfig::default()
        },
        Box::new(GroundTruthState::new(&model)),
    )
    .unwrap();
    let mut script = Scripted {
        gains: Some(GainSet::Reset),
        ..Scripted::default()
    };
    let dt = robot.control_dt();
    for _ in 0..(2.0 / dt) as usize {
        script.next = Some(Directive::Joints(hold.clone()));
        runtime.tick(&mut robot, &mut script).unwrap();
    }
    let seat_pitch = pitch_of(&robot.ground_truth().q);
    assert!(
        (1.6..1.9).contains(&seat_pitch),
        "seated at {seat_pitch} rad"
    );
    let names = locoman_model::Side::BOTH;
    let homes: Vec<_> = names
        .iter()
        .map(|n| {
            let p = robot.gripper_pose(*n).unwrap();
            (p.translation, p.rotation)
        })
        .collect();
    let (mut sum_p, mut sum_r, mut n) = (0.0, 0.0, 0usize);
    let mut worst_pitch: f64 = 0.0;
    let w = std::f64::consts::TAU / 4.0;
    for k in 0..(10.0 / dt) as usize {
        let t = k as f64 * dt;
        // Both grippers: 3 cm sideways and up to 6 cm up, turning ±0.1 rad about world x.
        let (sn, cs) = (w * t).sin_cos();
        let targets = [0, 1].map(|i| PoseTarget {
            position: PointTarget {
                position: homes[i].0 + Vec3::new(0.0, 0.03 * sn, 0.03 * (1.0 - cs)),
                velocity: Vec3::new(0.0, 0.03 * w * cs, 0.03 * w * sn),
                acceleration: Vec3::zeros(),
            },
            orientation: OrientationTarget {
                rotation: rpy_to_matrix(0.1 * sn, 0.0, 0.0) * homes[i].1,
                angular_velocity: Vec3::new(0.1 * w * cs, 0.0, 0.0),
                angular_acceleration: Vec3::zeros(),
            },
        });
        // The seated controller drives the front limbs; the other joints hold.
        script.next = Some(Directive::Seated(SeatedTargets {
            grippers: targets,
            hold: hold.clone(),
        }));
        runtime.tick(&mut robot, &mut script).unwrap();
        assert!(
            runtime.record().refusal.is_none(),
            "{:?}",
            runtime.record().refusal
        );
        let g = robot.ground_truth();
        worst_pitch = worst_pitch.max((pitch_of(&g.q) - seat_pitch).abs());
        assert!(
            !g.touching("trunk"),
            "the trunk touched something at {t:.2} s"
        );
        if t >= 1.0 {
            for i in 0..2 {
                let p = robot.gripper_pose(names[i]).unwrap();
                sum_p += (p.translation - targets[i].position.position).norm();
                sum_r +=
                    log_so3(&(targets[i].orientation.rotation * p.rotation.transpose())).norm();
                n += 1;
            }
        }
    }
    let (mae_p, mae_r) = (sum_p / n as f64, sum_r / n as f64);
    println!(
        "seated bimanual: gripper MAE {:.2} mm / {:.4} rad over 9 s; seat pitch within {worst_pitch:.3} rad",
        mae_p * 1e3,
        mae_r
    );
    assert!(mae_p <= 0.002 && mae_r <= 0.02, "{mae_p} m, {mae_r} rad");
    assert!(worst_pitch < 0.05, "{worst_pitch}");
}
