//! A controller that keeps refusing ends in a controlled sit-down, not a collapse: in MuJoCo,
//! a standing robot whose every whole-body command is refused (a swing foot without a target,
//! which the controller rejects as bad input) repeats its last safe command for 0.25 s, then
//! folds its legs to the lying pose in 2 s and stays down, even when the commands turn good
//! again, until the run restarts; the restart stands it up slowly (3 s) and the commander takes
//! over in stance. Measured: down to 0.110 m at no more than 0.17 m/s, level
//! within 0.006 rad. With damping instead (the policy before), the trunk dropped onto the
//! floor (base at 0.065 m) at 0.68 m/s.

use locoman_commander::Directive;
use locoman_control::wbic::WbcCommand;
use locoman_model::spatial::{quat_xyzw_to_matrix, tilt};
use locoman_robot::GroundTruthSource;
use locoman_runtime::testkit::Rig;
use locoman_runtime::CommandSource;
use locoman_sim::Scene;

#[test]
fn a_controller_that_keeps_refusing_sits_the_robot_down_slowly() {
    let mut rig = Rig::on_ground_truth(&Scene::builtin("flat").unwrap());
    let dt = rig.dt();
    // One good stance tick first (its output is the last safe command).
    rig.tick();
    let good = rig
        .runtime
        .record()
        .directive
        .clone()
        .expect("the commander's stance");
    let Directive::WholeBody(stance) = &good else {
        panic!("stance is a whole-body directive")
    };
    let bad = WbcCommand {
        contacts: [false, true, true, true],
        swing_feet: [None; 4],
        ..stance.clone()
    };
    let (mut lowest, mut fastest_down, mut worst_tilt) = (f64::INFINITY, 0.0f64, 0.0f64);
    let mut sources = Vec::new();
    for k in 0..(4.0 / dt) as usize {
        // Refused for 3 s, then good commands again.
        rig.script.next = Some(if k < (3.0 / dt) as usize {
            Directive::WholeBody(bad.clone())
        } else {
            good.clone()
        });
        let _ = rig.try_tick();
        sources.push(rig.runtime.record().source);
        let g = rig.robot.ground_truth();
        let r = quat_xyzw_to_matrix(g.q[3], g.q[4], g.q[5], g.q[6]);
        lowest = lowest.min(g.q[2]);
        // The base twist is in the base frame; its z is (nearly) world z for a level trunk.
        fastest_down = fastest_down.max(-g.v[2]);
        worst_tilt = worst_tilt.max(tilt(&r));
    }
    let first_sit = sources
        .iter()
        .position(|s| *s == CommandSource::SitDown)
        .expect("the robot sat down");
    println!(
        "sat down after {:.3} s of refusals; lowest base {lowest:.3} m, fastest descent \
         {fastest_down:.3} m/s, worst tilt {worst_tilt:.3} rad",
        first_sit as f64 * dt
    );
    assert!(
        (first_sit as f64 * dt - 0.25).abs() < 2.0 * dt,
        "after 0.25 s of refusals"
    );
    assert!(
        sources[..first_sit]
            .iter()
            .all(|s| *s == CommandSource::LastSafe),
        "the last safe command stood until then"
    );
    assert!(
        sources[first_sit..]
            .iter()
            .all(|s| *s == CommandSource::SitDown),
        "and the robot stayed down, good commands or not"
    );
    assert!(rig.runtime.sat_down() > 0);
    let g = rig.robot.ground_truth();
    assert!(
        g.q[2] < 0.16,
        "down at the lying pose's height: {:.3} m",
        g.q[2]
    );
    assert!(
        fastest_down < 0.3,
        "a slow descent, not a fall: {fastest_down:.3} m/s"
    );
    assert!(worst_tilt < 0.15, "level all the way: {worst_tilt:.3} rad");
    // The operator's restart ends it: the robot stands up slowly from where it lies (never a
    // jump onto the PD stand) and the commander takes over in stance.
    rig.runtime.restart();
    assert!(!rig.runtime.sitting_down());
    rig.script.next = None;
    let mut fastest_up = 0.0f64;
    for _ in 0..(5.0 / dt) as usize {
        rig.tick();
        let g = rig.robot.ground_truth();
        fastest_up = fastest_up.max(g.v[2]);
        assert!(
            g.q[2] < 0.32,
            "no jump on the stand-up: base at {:.3} m",
            g.q[2]
        );
    }
    let g = rig.robot.ground_truth();
    println!(
        "stood up: base {:.3} m, fastest rise {fastest_up:.3} m/s, mode {}",
        g.q[2],
        rig.runtime.commander().state()
    );
    assert!(fastest_up < 0.3, "a slow rise: {fastest_up:.3} m/s");
    assert!(g.q[2] > 0.25, "standing again: {:.3} m", g.q[2]);
    assert_eq!(
        rig.runtime.commander().state(),
        locoman_commander::FsmState::In(locoman_commander::Mode::Stance)
    );
}
