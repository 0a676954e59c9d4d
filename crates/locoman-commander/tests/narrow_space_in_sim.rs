//! The paper's narrow-space task in MuJoCo: trot under a "bed" whose underside is 0.25 m above
//! the floor (lower than the standing torso) by lowering the locomotion height, without touching
//! it, on ground-truth state.

use locoman_commander::{FsmState, Mode, VelocityCommand};
use locoman_robot::GroundTruthSource;
use locoman_runtime::testkit::Rig;
use locoman_sim::Scene;

#[test]
fn trots_under_a_bed_with_0_25_m_clearance_without_touching_it() {
    let scene = Scene::builtin("bed").unwrap();
    let mut rig = Rig::on_ground_truth(&scene);
    let dt = rig.dt();
    let (mut lowest_top, mut touched): (f64, Vec<(f64, [String; 2])>) = (f64::INFINITY, Vec::new());
    let (mut passed_at, mut stance_requested) = (None, false);
    let mut refused = 0usize;
    let bed_end = 1.3 + 0.19 + 0.19; // bed's far edge + trunk half-length + margin
    for k in 0..(22.0 / dt) as usize {
        let t = k as f64 * dt;
        let commander = rig.runtime.commander_mut();
        if k == (0.5 / dt) as usize {
            commander.request(Mode::Locomotion).unwrap();
            commander.set_locomotion_height(Some(0.18)).unwrap();
        }
        if k == (3.0 / dt) as usize {
            commander
                .set_velocity(VelocityCommand {
                    vx: 0.15,
                    vy: 0.0,
                    yaw_rate: 0.0,
                })
                .unwrap();
        }
        let x = rig.robot.ground_truth().q[0];
        if passed_at.is_none() && x > bed_end {
            passed_at = Some(t);
            commander.set_velocity(VelocityCommand::default()).unwrap();
        }
        if let Some(tp) = passed_at {
            if !stance_requested && t > tp + 1.0 {
                commander.request(Mode::Stance).unwrap();
                stance_requested = true;
            }
        }
        // As every run does: a tick the controller refuses (a safety limit) repeats the last
        // safe command, and is counted.
        if rig.try_tick().is_err() {
            refused += 1;
        }
        assert!(
            rig.runtime.record().directive.is_some(),
            "whole-body control at t = {t}"
        );
        let g = rig.robot.ground_truth();
        for c in &g.contacts {
            if c.involves("bed") {
                touched.push((t, c.shapes.clone()));
            }
        }
        let under = (0.5..1.3).contains(&g.q[0]);
        if under {
            lowest_top = lowest_top.min(0.25 - (g.q[2] + 0.057));
        }
        assert!(g.q[2] > 0.12, "fell at t = {t}");
    }
    let passed = passed_at.expect("came out the far side of the bed");
    let ticks = (22.0 / dt) as usize;
    println!(
        "under the bed: out the far side at t = {passed:.1} s, smallest gap between the trunk's top \
         and the bed {:.1} mm, bed contacts: {}, refused ticks {refused} of {ticks}",
        lowest_top * 1e3,
        touched.len()
    );
    assert!(refused * 100 < ticks, "at most 1 % of the ticks refused");
    assert!(
        touched.is_empty(),
        "touched the bed: {:?}",
        &touched[..touched.len().min(3)]
    );
    assert_eq!(
        rig.runtime.commander().state(),
        FsmState::In(Mode::Stance),
        "stopped"
    );
    let g = rig.robot.ground_truth();
    assert!(g.foot_forces.iter().all(|f| *f > 5.0), "on four feet");
}
