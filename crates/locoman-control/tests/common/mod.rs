//! Shared set-up of the closed-loop tests: LocoMan standing in MuJoCo, the WBIC in the loop on
//! ground-truth state through the runtime's test rig, and smooth target profiles.
#![allow(dead_code)]

use locoman_control::wbic::{
    ControllerOutput, OrientationTarget, PointTarget, SafetyLimits, TaskGains, WbcCommand,
    WbcConfig, WbcError, WholeBodyController,
};
use locoman_model::spatial::{quat_xyzw_to_matrix, Mat3, Vec3};
use locoman_robot::{GroundTruthSource, Robot};
use locoman_sim::Scene;

/// Folded arm angles (docs/reference-notes.md §1), right and left.
pub const FOLDED: [[f64; 3]; 2] = locoman_model::assets::ARM_RESET_Q;

/// Quintic smooth step from 0 to 1 over `duration`: (s, ṡ, s̈) at time `t`.
pub fn smooth(t: f64, duration: f64) -> (f64, f64, f64) {
    let x = (t / duration).clamp(0.0, 1.0);
    let s = x * x * x * (10.0 - 15.0 * x + 6.0 * x * x);
    if !(0.0..=duration).contains(&t) {
        return (s, 0.0, 0.0);
    }
    let ds = 30.0 * x * x * (1.0 - x) * (1.0 - x) / duration;
    let dds = 60.0 * x * (1.0 - x) * (1.0 - 2.0 * x) / (duration * duration);
    (s, ds, dds)
}

/// A point moving smoothly from `a` to `b` over `duration`, at time `t`.
pub fn blend(a: Vec3, b: Vec3, t: f64, duration: f64) -> PointTarget {
    let (s, ds, dds) = smooth(t, duration);
    PointTarget {
        position: a + (b - a) * s,
        velocity: (b - a) * ds,
        acceleration: (b - a) * dds,
    }
}

/// The runtime's test rig on ground truth, standing after half a second of PD stand, and a
/// controller of the test's own for direct calls (the loop runs the runtime's).
pub struct Rig {
    pub inner: locoman_runtime::testkit::Rig,
    pub wbc: WholeBodyController,
}

impl std::ops::Deref for Rig {
    type Target = locoman_runtime::testkit::Rig;
    fn deref(&self) -> &Self::Target {
        &self.inner
    }
}

impl std::ops::DerefMut for Rig {
    fn deref_mut(&mut self) -> &mut Self::Target {
        &mut self.inner
    }
}

impl Rig {
    pub fn standing() -> Self {
        let inner = locoman_runtime::testkit::Rig::on_ground_truth(&Scene::default());
        let wbc = WholeBodyController::new(&inner.model, WbcConfig::default()).unwrap();
        Self { inner, wbc }
    }

    pub fn q(&self) -> Vec<f64> {
        self.robot.ground_truth().q.clone()
    }

    pub fn torso(&self) -> (Vec3, Mat3) {
        let q = self.q();
        (
            Vec3::new(q[0], q[1], q[2]),
            quat_xyzw_to_matrix(q[3], q[4], q[5], q[6]),
        )
    }

    pub fn foot_position(&self, leg: locoman_model::Leg) -> Vec3 {
        self.robot.foot_pose(leg).unwrap().translation
    }

    /// Orientation targets that hold both arms folded.
    pub fn folded_grippers(&mut self) -> [OrientationTarget; 2] {
        let q = self.q();
        [
            OrientationTarget::hold(
                self.wbc
                    .gripper_rotation_for_arm_angles(&q, locoman_model::Side::Right, FOLDED[0])
                    .unwrap(),
            ),
            OrientationTarget::hold(
                self.wbc
                    .gripper_rotation_for_arm_angles(&q, locoman_model::Side::Left, FOLDED[1])
                    .unwrap(),
            ),
        ]
    }

    /// A command holding the torso at `(p, r)` on four feet with folded arms.
    pub fn stance_command(&mut self, p: Vec3, r: Mat3) -> WbcCommand {
        WbcCommand {
            torso_position: PointTarget::hold(p),
            torso_orientation: OrientationTarget::hold(r),
            contacts: [true; 4],
            swing_feet: [None; 4],
            gripper_positions: [None, None],
            gripper_orientations: self.folded_grippers(),
            gains: TaskGains::manipulation(),
            limits: SafetyLimits::manipulation(),
            torso_tasks: true,
        }
    }

    /// One control tick through the runtime: the WBIC on the true state, its output through
    /// the joint PD; the output, or the controller's refusal (the last safe command then went
    /// out).
    pub fn tick(&mut self, cmd: &WbcCommand) -> Result<ControllerOutput, WbcError> {
        self.inner.script.next = Some(locoman_commander::Directive::WholeBody(cmd.clone()));
        let refused = self.inner.try_tick().is_err();
        assert!(
            !self.inner.robot.ground_truth().body_contact,
            "only feet touch at t = {}",
            self.inner.robot.ground_truth().time
        );
        let runtime = &self.inner.runtime;
        match (refused, runtime.wbc_output()) {
            (false, Some(out)) => Ok(out.clone()),
            _ => Err(runtime
                .record()
                .refusal
                .clone()
                .unwrap_or(WbcError::BadInput {
                    reason: "the runtime did not run the whole-body controller".into(),
                })),
        }
    }

    pub fn dt(&self) -> f64 {
        self.robot.control_dt()
    }
}

/// A clamped cubic spline (zero end slopes) through `(t_k, y_k)`: the interpolating C² curve
/// the paper's tracking experiments use between their poses. Test scaffolding until the
/// commander's planners land.
pub struct Spline {
    t: Vec<f64>,
    y: Vec<f64>,
    /// Second derivatives at the knots.
    m: Vec<f64>,
}

impl Spline {
    pub fn new(t: &[f64], y: &[f64]) -> Self {
        let n = t.len();
        // Tridiagonal system for the knot second derivatives, clamped ends (y' = 0).
        let h: Vec<f64> = (0..n - 1).map(|i| t[i + 1] - t[i]).collect();
        let mut a = vec![0.0; n];
        let mut b = vec![0.0; n];
        let mut c = vec![0.0; n];
        let mut d = vec![0.0; n];
        b[0] = 2.0 * h[0];
        c[0] = h[0];
        d[0] = 6.0 * ((y[1] - y[0]) / h[0]);
        for i in 1..n - 1 {
            a[i] = h[i - 1];
            b[i] = 2.0 * (h[i - 1] + h[i]);
            c[i] = h[i];
            d[i] = 6.0 * ((y[i + 1] - y[i]) / h[i] - (y[i] - y[i - 1]) / h[i - 1]);
        }
        a[n - 1] = h[n - 2];
        b[n - 1] = 2.0 * h[n - 2];
        d[n - 1] = -6.0 * ((y[n - 1] - y[n - 2]) / h[n - 2]);
        for i in 1..n {
            let w = a[i] / b[i - 1];
            b[i] -= w * c[i - 1];
            d[i] -= w * d[i - 1];
        }
        let mut m = vec![0.0; n];
        m[n - 1] = d[n - 1] / b[n - 1];
        for i in (0..n - 1).rev() {
            m[i] = (d[i] - c[i] * m[i + 1]) / b[i];
        }
        Self {
            t: t.to_vec(),
            y: y.to_vec(),
            m,
        }
    }

    /// Value, first and second derivative at `s` (held constant outside the knots).
    pub fn eval(&self, s: f64) -> (f64, f64, f64) {
        let n = self.t.len();
        if s <= self.t[0] {
            return (self.y[0], 0.0, 0.0);
        }
        if s >= self.t[n - 1] {
            return (self.y[n - 1], 0.0, 0.0);
        }
        let i = (0..n - 1).find(|&i| s <= self.t[i + 1]).unwrap_or(n - 2);
        let (t0, t1) = (self.t[i], self.t[i + 1]);
        let h = t1 - t0;
        let (a, b) = ((t1 - s) / h, (s - t0) / h);
        let (m0, m1) = (self.m[i], self.m[i + 1]);
        let (y0, y1) = (self.y[i], self.y[i + 1]);
        let y = a * y0 + b * y1 + ((a * a * a - a) * m0 + (b * b * b - b) * m1) * h * h / 6.0;
        let dy = (y1 - y0) / h + (-(3.0 * a * a - 1.0) * m0 + (3.0 * b * b - 1.0) * m1) * h / 6.0;
        let ddy = a * m0 + b * m1;
        (y, dy, ddy)
    }
}

/// Splines for a 3-vector, one per axis.
pub struct Spline3([Spline; 3]);

impl Spline3 {
    pub fn new(t: &[f64], points: &[Vec3]) -> Self {
        let axis = |a: usize| Spline::new(t, &points.iter().map(|p| p[a]).collect::<Vec<_>>());
        Self([axis(0), axis(1), axis(2)])
    }

    /// Value, velocity and acceleration at `s`.
    pub fn eval(&self, s: f64) -> (Vec3, Vec3, Vec3) {
        let e: Vec<(f64, f64, f64)> = self.0.iter().map(|sp| sp.eval(s)).collect();
        (
            Vec3::new(e[0].0, e[1].0, e[2].0),
            Vec3::new(e[0].1, e[1].1, e[2].1),
            Vec3::new(e[0].2, e[1].2, e[2].2),
        )
    }
}
