//! The two shortcuts the simulator takes on MuJoCo's step change nothing, bit for bit:
//! skipping the sensor stages on physics steps whose readings nobody reads, and skipping
//! constraint-island discovery when the scene holds one kinematic tree. Checked against plain
//! `mj_step` on a model compiled with islands on, over a run that falls, rolls and closes its
//! jaws (floor contacts, self-contacts, joint limits).

use locoman_sim::mujoco::MujocoModel;
use locoman_sim::MjcfOptions;
use mujoco_rs::wrappers::mj_model::{MjtBias, MjtDisableBit};
use mujoco_rs::wrappers::{MjData, MjModel};
use std::sync::Arc;

#[test]
fn skipped_sensor_stages_and_islands_change_no_state() {
    let model = locoman_model::assets::locoman();
    let mut ours = MujocoModel::new(&model, &MjcfOptions::default()).unwrap();
    let island = MjtDisableBit::mjDSBL_ISLAND as i32;
    assert_ne!(
        ours.mj.opt().disableflags & island,
        0,
        "one tree: no islands"
    );
    // The reference: the same MJCF, compiled as it is (islands on), stepped by mj_step.
    let reference_model = Arc::new(MjModel::from_xml_string(&ours.mjcf).unwrap());
    assert_eq!(reference_model.opt().disableflags & island, 0);
    let mut reference = MjData::new(reference_model.clone());
    let stand = locoman_model::assets::standing_configuration(&model, 0.3);
    ours.set_state(&stand, &vec![0.0; model.nv]).unwrap();
    reference.qpos_mut().copy_from_slice(ours.data.qpos());
    let mj = reference_model.clone();
    let (trn, bias) = (mj.actuator_trnid(), mj.actuator_biastype());
    let (qadr, dadr) = (mj.jnt_qposadr(), mj.jnt_dofadr());
    let q0 = ours.data.qpos().to_vec();
    let substeps = 5;
    let (mut max_contacts, mut compared) = (0, 0);
    for k in 0..6000 {
        if k % substeps == 0 {
            // Joint PD about a stand that sways far enough to fall; jaws open and close.
            let (qpos, qvel) = (reference.qpos().to_vec(), reference.qvel().to_vec());
            let t = k as f64 * 5e-4;
            for i in 0..mj.nu() as usize {
                let j = trn[i][0] as usize;
                let (iq, iv) = (qadr[j] as usize, dadr[j] as usize);
                reference.ctrl_mut()[i] = if bias[i] == MjtBias::mjBIAS_NONE {
                    let target = q0[iq] + 0.6 * (1.3 * t + i as f64).sin();
                    40.0 * (target - qpos[iq]) - qvel[iv]
                } else {
                    0.015 * (1.0 + (2.0 * t + i as f64).sin())
                };
            }
            ours.data.ctrl_mut().copy_from_slice(reference.ctrl());
        }
        let read_now = k % substeps == substeps - 1;
        reference.step();
        if read_now {
            ours.data.step();
        } else {
            ours.step_without_sensors();
        }
        assert_eq!(ours.data.qpos(), reference.qpos(), "qpos at step {k}");
        assert_eq!(ours.data.qvel(), reference.qvel(), "qvel at step {k}");
        if read_now {
            assert_eq!(
                ours.data.sensordata(),
                reference.sensordata(),
                "sensors at {k}"
            );
            compared += 1;
        }
        max_contacts = max_contacts.max(reference.ncon());
    }
    assert_eq!(compared, 1200);
    // The run touched: the feet, then the trunk and the legs on the floor.
    assert!(max_contacts >= 6, "at most {max_contacts} contacts");
    assert!(
        reference.qpos()[2] < 0.2,
        "it fell: base at {}",
        reference.qpos()[2]
    );
}

/// A scene with a second tree (a free object) keeps MuJoCo's islands.
#[test]
fn a_scene_with_objects_keeps_islands() {
    let model = locoman_model::assets::locoman();
    let scene = locoman_sim::Scene::builtin("objects").unwrap();
    let robot = locoman_sim::SimRobot::new(&model, scene.sim.clone(), &scene).unwrap();
    let mj = &robot.mujoco().mj;
    assert!(mj.ntree() > 1, "{} trees", mj.ntree());
    assert_eq!(
        mj.opt().disableflags & MjtDisableBit::mjDSBL_ISLAND as i32,
        0
    );
}
