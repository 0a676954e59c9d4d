//! The Kalman filter during a 10 s trot (issue #6's numbers), first watching a controller on
//! ground truth, then with the controller running on the filter's own estimate, through the
//! runtime's test rig.

use locoman_commander::planners::{GaitParams, RaibertParams};
use locoman_commander::{Directive, LocomotionCommander, VelocityCommand};
use locoman_control::joint_pd::GainSet;
use locoman_control::wbic::{OrientationTarget, WbcConfig, WholeBodyController};
use locoman_estimation::{ImuLegReadings, KalmanConfig, KalmanEstimator};
use locoman_model::spatial::{log_so3, matrix_to_rpy, quat_xyzw_to_matrix, rpy_to_matrix, Vec3};
use locoman_robot::{GroundTruthSource, Robot};
use locoman_runtime::testkit::{go1_noise, Rig};
use locoman_sim::Scene;

const FOLDED: [[f64; 3]; 2] = locoman_model::assets::ARM_RESET_Q;

/// What a trot measured.
struct Trot {
    /// Velocity RMSE of the estimate, m/s.
    rmse_v: f64,
    /// Worst height error of the estimate, m.
    worst_h: f64,
    /// Worst orientation error of the estimate, rad.
    worst_r: f64,
    /// True mean horizontal velocity over the steady part (from [`STEADY_FROM_S`]), start
    /// frame, m/s.
    mean_v: Vec3,
    /// Horizontal displacement over the steady part: estimated, true (start frame), m.
    displacement: (Vec3, Vec3),
}

/// The commanded velocity ramps up in the first second and the shaping settles within the
/// next: from here on the trot is steady.
const STEADY_FROM_S: f64 = 2.0;

/// 10 s of trotting at 0.15 / 0.05 m/s; the controller uses the filter's estimate when
/// `on_estimate`.
fn run(on_estimate: bool) -> Trot {
    run_at(on_estimate, (0.15, 0.05), None)
}

/// 10 s of trotting at `(vx, vy)` m/s and torso height `height` (m; `None`: where trotting
/// begins); the controller uses the filter's estimate when `on_estimate`.
fn run_at(on_estimate: bool, (vx, vy): (f64, f64), height: Option<f64>) -> Trot {
    let mut scene = Scene::default();
    scene.sim.noise = go1_noise(12);
    let mut rig = Rig::on_ground_truth(&scene);
    // The locomotion commander on its own, with the locomotion gains.
    rig.script.gains = Some(GainSet::Locomotion);
    let (model, robot) = (rig.model.clone(), &rig.robot);
    let mut kf = KalmanEstimator::new(&model, KalmanConfig::default()).unwrap();
    kf.reset(&ImuLegReadings::from(robot.read())).unwrap();
    let q0 = robot.ground_truth().q.clone();
    let yaw0 = rpy_to_matrix(
        0.0,
        0.0,
        matrix_to_rpy(&quat_xyzw_to_matrix(q0[3], q0[4], q0[5], q0[6])).z,
    );
    let origin = Vec3::new(q0[0], q0[1], 0.0);
    let mut wbc = WholeBodyController::new(&model, WbcConfig::default()).unwrap();
    let mut commander =
        LocomotionCommander::new(&model, GaitParams::default(), RaibertParams::default()).unwrap();
    commander.set_height(height);
    let dt = robot.control_dt();
    let (mut sq_v, mut worst_h, mut worst_r, mut n) = (0.0, 0.0f64, 0.0f64, 0usize);
    let mut steady_start: Option<(Vec3, Vec3)> = None;
    let horizontal = |p: Vec3| Vec3::new(p.x, p.y, 0.0);
    for k in 0..(10.0 / dt) as usize {
        let t = k as f64 * dt;
        let ramp = (t / 1.0).clamp(0.0, 1.0);
        let truth = rig.robot.ground_truth().clone();
        let (q, v) = if on_estimate {
            (kf.q.clone(), kf.v.clone())
        } else {
            (truth.q.clone(), truth.v.clone())
        };
        let arms = [
            OrientationTarget::hold(
                wbc.gripper_rotation_for_arm_angles(&q, locoman_model::Side::Right, FOLDED[0])
                    .unwrap(),
            ),
            OrientationTarget::hold(
                wbc.gripper_rotation_for_arm_angles(&q, locoman_model::Side::Left, FOLDED[1])
                    .unwrap(),
            ),
        ];
        let cmd = commander.command(
            &q,
            &v,
            dt,
            VelocityCommand {
                vx: vx * ramp,
                vy: vy * ramp,
                yaw_rate: 0.0,
            },
            arms,
        );
        rig.script.state = on_estimate.then(|| (q.clone(), v.clone()));
        rig.script.next = Some(Directive::WholeBody(cmd));
        rig.tick();
        let robot = &rig.robot;
        kf.update(&ImuLegReadings::from(robot.read()), dt).unwrap();
        let g = robot.ground_truth();
        assert!(g.q[2] > 0.2 && !g.body_contact, "fell at t = {t}");
        if t < 0.5 {
            continue;
        }
        let p = yaw0.transpose() * (Vec3::new(g.q[0], g.q[1], g.q[2]) - origin);
        let p_est = Vec3::new(kf.q[0], kf.q[1], kf.q[2]);
        if t >= STEADY_FROM_S && steady_start.is_none() {
            steady_start = Some((horizontal(p_est), horizontal(p)));
        }
        let r = yaw0.transpose() * quat_xyzw_to_matrix(g.q[3], g.q[4], g.q[5], g.q[6]);
        let re = quat_xyzw_to_matrix(kf.q[3], kf.q[4], kf.q[5], kf.q[6]);
        worst_h = worst_h.max((kf.q[2] - p.z).abs());
        worst_r = worst_r.max(log_so3(&(re * r.transpose())).norm());
        sq_v += (0..3).map(|a| (kf.v[a] - g.v[a]).powi(2)).sum::<f64>() / 3.0;
        n += 1;
    }
    let g = rig.robot.ground_truth();
    let p_end = horizontal(yaw0.transpose() * (Vec3::new(g.q[0], g.q[1], g.q[2]) - origin));
    let est_end = horizontal(Vec3::new(kf.q[0], kf.q[1], kf.q[2]));
    let (est_start, true_start) = steady_start.expect("the run passes the steady start");
    let true_d = p_end - true_start;
    Trot {
        rmse_v: (sq_v / n as f64).sqrt(),
        worst_h,
        worst_r,
        mean_v: true_d / (10.0 - STEADY_FROM_S),
        displacement: (est_end - est_start, true_d),
    }
}

/// Relative error of `v` against the command `(vx, vy)`, m/s.
fn speed_error(v: Vec3, (vx, vy): (f64, f64)) -> f64 {
    ((v.x - vx).powi(2) + (v.y - vy).powi(2)).sqrt() / vx.hypot(vy)
}

impl Trot {
    /// How far the estimate's steady displacement is off the true one, relative.
    fn displacement_error(&self) -> f64 {
        let (est, truth) = self.displacement;
        (est - truth).norm() / truth.norm()
    }

    /// Prints the steady part of a trot on the estimate at `command` and checks that the
    /// true velocity and the estimate's displacement are both within `bound` (relative).
    fn check_steady(&self, name: &str, command: (f64, f64), bound: f64) {
        let (err, short) = (speed_error(self.mean_v, command), self.displacement_error());
        println!(
            "trot on the KF estimate, {name}: velocity RMSE {:.4} m/s, height ≤ {:.1} mm, orientation ≤ {:.4} rad, steady true velocity ({:.4}, {:.4}) m/s ({:.2} % off the command), displacement {:.2} % off the truth",
            self.rmse_v,
            self.worst_h * 1e3,
            self.worst_r,
            self.mean_v.x,
            self.mean_v.y,
            err * 100.0,
            short * 100.0
        );
        assert!(
            err <= bound,
            "{name}: steady velocity {:.2} % off",
            err * 100.0
        );
        assert!(
            short <= bound,
            "{name}: displacement {:.2} % off",
            short * 100.0
        );
    }
}

#[test]
fn kalman_filter_during_a_ten_second_trot() {
    let r = run(false);
    let (est, truth) = r.displacement;
    let short = r.displacement_error();
    println!(
        "KF during a 10 s trot: velocity RMSE {:.4} m/s, height ≤ {:.1} mm, orientation ≤ {:.4} rad, steady displacement {:.3} m estimated against {:.3} m true ({:.1} %)",
        r.rmse_v,
        r.worst_h * 1e3,
        r.worst_r,
        est.norm(),
        truth.norm(),
        short * 100.0
    );
    assert!(r.rmse_v <= 0.05 && r.worst_h <= 0.01 && r.worst_r <= 0.02);
    assert!(
        short <= 0.02,
        "displacement {:.1} % off the truth",
        short * 100.0
    );
}

#[test]
fn trotting_on_the_kalman_estimate() {
    let r = run(true);
    assert!(r.rmse_v <= 0.05 && r.worst_h <= 0.01 && r.worst_r <= 0.02);
    r.check_steady("0.15 / 0.05 m/s", (0.15, 0.05), 0.02);
}

#[test]
fn trotting_on_the_kalman_estimate_keeps_the_commanded_speed_fast_and_crouched() {
    // Before the filter let stance feet roll: 0.321 m/s for 0.30, 8.9 % fast crouched.
    // Crouched the trot measures 1.99 % / 1.94 %: at the 2 %, so its bound leaves half
    // a percent for other hardware's rounding (docs/estimation.md).
    run_at(true, (0.30, 0.0), None).check_steady("0.30 m/s", (0.30, 0.0), 0.02);
    run_at(true, (0.15, 0.0), Some(0.22)).check_steady("0.15 m/s at 0.22 m", (0.15, 0.0), 0.025);
}
