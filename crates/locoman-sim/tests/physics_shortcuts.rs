//! The shortcuts the simulator takes on MuJoCo's step change nothing, bit for bit: skipping
//! the sensor stages on physics steps whose readings nobody reads, skipping constraint-island
//! discovery when the scene holds one kinematic tree, and testing geom pairs without the
//! midphase when every body has few geoms. Checked against plain `mj_step` on the same MJCF
//! compiled as it is (islands and midphase on), over runs that fall, roll and close the jaws
//! (floor contacts, self-contacts, joint limits), in the flat scene and among free objects.

use locoman_sim::mujoco::MujocoModel;
use locoman_sim::MjcfOptions;
use mujoco_rs::wrappers::mj_model::{MjtBias, MjtDisableBit};
use mujoco_rs::wrappers::{MjData, MjModel};
use std::sync::Arc;

const ISLAND: i32 = MjtDisableBit::mjDSBL_ISLAND as i32;
const MIDPHASE: i32 = MjtDisableBit::mjDSBL_MIDPHASE as i32;

/// Steps `ours` (sensors only on every fifth step) and a fresh compile of its MJCF (plain
/// `mj_step`) side by side from the robot standing at 0.3 m, under a joint PD about a stand
/// that sways far enough to fall, jaws opening and closing; asserts every state and every
/// reading equal. Returns the most contacts seen and the final base height.
fn same_run_as_mj_step(ours: &mut MujocoModel, steps: usize) -> (i32, f64) {
    let model = ours.model().clone();
    let reference_model = Arc::new(MjModel::from_xml_string(&ours.mjcf).unwrap());
    assert_eq!(reference_model.opt().disableflags & (ISLAND | MIDPHASE), 0);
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
    for k in 0..steps {
        if k % substeps == 0 {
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
    assert_eq!(compared, steps / substeps);
    (max_contacts, reference.qpos()[2])
}

#[test]
fn the_flat_scene_runs_the_same_without_sensor_stages_islands_or_midphase() {
    let model = locoman_model::assets::locoman();
    let mut ours = MujocoModel::new(&model, &MjcfOptions::default()).unwrap();
    let flags = ours.mj.opt().disableflags;
    assert_ne!(flags & ISLAND, 0, "one tree: no islands");
    assert_ne!(
        flags & MIDPHASE,
        0,
        "at most three geoms a body: no midphase"
    );
    let (contacts, height) = same_run_as_mj_step(&mut ours, 6000);
    // The run touched: the feet, then the trunk and the legs on the floor.
    assert!(contacts >= 6, "at most {contacts} contacts");
    assert!(height < 0.2, "it fell: base at {height}");
}

/// The simulated robot in built-in scene `name` (more than one kinematic tree, islands kept)
/// runs the same as plain `mj_step`, with MuJoCo's midphase off exactly when `no_midphase`.
fn scene_runs_the_same(name: &str, no_midphase: bool) {
    let model = locoman_model::assets::locoman();
    let scene = locoman_sim::Scene::builtin(name).unwrap();
    let mut robot = locoman_sim::SimRobot::new(&model, scene.sim.clone(), &scene).unwrap();
    let ours = robot.mujoco_mut();
    assert!(ours.mj.ntree() > 1, "{} trees", ours.mj.ntree());
    let expected = if no_midphase { MIDPHASE } else { 0 };
    assert_eq!(ours.mj.opt().disableflags & (ISLAND | MIDPHASE), expected);
    assert_eq!(ours.mj.body_geomnum().iter().any(|&n| n >= 4), !no_midphase);
    let (contacts, _) = same_run_as_mj_step(ours, 4000);
    assert!(contacts >= 6, "at most {contacts} contacts");
}

/// Among free objects MuJoCo keeps its islands; where a body holds many geoms (the cups'
/// walls) it keeps the midphase too.
#[test]
fn a_scene_with_objects_keeps_islands_and_runs_the_same() {
    scene_runs_the_same("objects", false);
}

/// The cabinet's bodies (its frame, door and drawer) hold few geoms each: no midphase, and
/// the run is the same.
#[test]
fn the_cabinet_runs_the_same_without_midphase() {
    scene_runs_the_same("cabinet", true);
}
