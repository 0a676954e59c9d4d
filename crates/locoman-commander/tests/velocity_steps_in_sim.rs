//! Legal velocity commands keep the robot up: steps from rest to the documented maximum
//! (`MAX_SPEED`: 0.5 m/s forward, 0.3 m/s sideways, 1 rad/s yaw) and straight back to a stop,
//! through the commander and the WBIC on the Kalman filter with Go1-like sensor noise. Before
//! the commander shaped the velocity, a step to 0.5 m/s or 0.3 m/s sideways fell every time.

use locoman_commander::{FsmState, Mode, VelocityCommand};
use locoman_model::spatial::{quat_xyzw_to_matrix, tilt};
use locoman_robot::GroundTruthSource;
use locoman_runtime::testkit::Rig;
use locoman_sim::Scene;

/// Trots with `command` stepped on at once for `seconds`, then requests stance; returns the
/// body-frame speed over the last second of the trot and the ticks with a self-contact. Panics
/// if the robot falls, touches the ground with anything but its feet, or the controller
/// refuses a tick.
fn step_and_stop(command: VelocityCommand, seconds: f64) -> ([f64; 3], usize) {
    let mut rig = Rig::on_kalman_filter(&Scene::builtin("flat").unwrap());
    let dt = rig.dt();
    rig.commander().request(Mode::Locomotion).unwrap();
    while rig.runtime.commander().state() != FsmState::In(Mode::Locomotion) {
        rig.tick();
    }
    rig.commander().set_velocity(command).unwrap();
    let mut grazes = 0;
    let check = |rig: &Rig, t: f64| -> bool {
        let g = rig.robot.ground_truth();
        let rot = quat_xyzw_to_matrix(g.q[3], g.q[4], g.q[5], g.q[6]);
        assert!(
            g.q[2] > 0.2 && tilt(&rot) < 0.35,
            "{command:?}: fell at t = {t:.2} s (height {:.3} m, tilt {:.3} rad)",
            g.q[2],
            tilt(&rot)
        );
        let on_floor = g
            .contacts
            .iter()
            .any(|c| c.involves("floor") && !c.shapes.iter().any(|s| s.contains("_foot")));
        assert!(
            !on_floor,
            "{command:?}: the body touched the floor at t = {t:.2} s"
        );
        // A jaw may graze its own thigh when the knee folds deep in a swing at the combined
        // maximum (a few ms on a floor of friction 0.8); count it, bounded below.
        g.contacts.iter().any(|c| !c.involves("floor"))
    };
    let n = (seconds / dt) as usize;
    let mut mean = [0.0; 3];
    let last = (1.0 / dt) as usize;
    for k in 0..n {
        rig.tick();
        grazes += usize::from(check(&rig, k as f64 * dt));
        if k >= n - last {
            let g = rig.robot.ground_truth();
            // v is the base twist in the base frame: forward, leftward, yaw rate.
            for (m, x) in mean.iter_mut().zip([g.v[0], g.v[1], g.v[5]]) {
                *m += x / last as f64;
            }
        }
    }
    rig.commander().request(Mode::Stance).unwrap();
    let mut k = 0;
    while rig.runtime.commander().state() != FsmState::In(Mode::Stance) {
        rig.tick();
        grazes += usize::from(check(&rig, seconds + k as f64 * dt));
        k += 1;
        assert!(
            k < (4.0 / dt) as usize,
            "{command:?}: still stopping after 4 s"
        );
    }
    for _ in 0..(1.0 / dt) as usize {
        rig.tick();
        grazes += usize::from(check(&rig, seconds + k as f64 * dt));
    }
    (mean, grazes)
}

#[test]
fn velocity_steps_to_the_maximum_keep_the_robot_up() {
    let cases = [
        (0.5, 0.0, 0.0),
        (0.0, 0.3, 0.0),
        (0.0, -0.3, 0.0),
        (0.0, 0.0, 1.0),
        (-0.5, 0.0, 0.0),
        (0.5, 0.3, 1.0),
    ];
    for (vx, vy, yaw_rate) in cases {
        let command = VelocityCommand { vx, vy, yaw_rate };
        let ([fx, fy, fw], grazes) = step_and_stop(command, 4.0);
        println!(
            "{command:?}: last second at ({fx:.3}, {fy:.3}) m/s, {fw:.3} rad/s; \
             {grazes} ticks with a self-contact"
        );
        assert!(
            grazes <= 20,
            "{command:?}: {grazes} ticks with a self-contact"
        );
        // The ramp is over after about 1.5 s: the last second trots at about the command.
        assert!(
            (fx - vx).abs() < 0.1 + 0.25 * vx.abs(),
            "{command:?}: vx {fx}"
        );
        assert!(
            (fy - vy).abs() < 0.1 + 0.25 * vy.abs(),
            "{command:?}: vy {fy}"
        );
        assert!(
            (fw - yaw_rate).abs() < 0.15 + 0.25 * yaw_rate.abs(),
            "{command:?}: yaw rate {fw}"
        );
    }
}
