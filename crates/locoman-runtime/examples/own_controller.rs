//! Your own controller in the runtime's pipeline: an `Operator` whose `directive` hands the
//! runtime joint targets of its own each tick, here a slow squat (the base between 0.22 and
//! 0.30 m) computed from the state the runtime estimates. The runtime still reads the robot,
//! runs the estimator, applies the command policy (limits, the last safe command) and writes
//! the joint PD commands; the commander only supplies the clock and the mode.
//!
//! `cargo run --release -p locoman-runtime --example own_controller`

use locoman_commander::{Commander, Directive, JointTargets};
use locoman_control::joint_pd::standing_feedforward;
use locoman_model::assets::standing_configuration;
use locoman_model::layout::{LegJoint, RobotLayout};
use locoman_robot::GroundTruthSource;
use locoman_runtime::{Clock, Control, Operator, Runtime, RuntimeConfig};
use locoman_sim::{Scene, SimRobot};

/// A squat between two standing poses (joint targets and weight feed-forward), 0.25 Hz.
struct Squat {
    low: (Vec<f64>, Vec<f64>),
    high: (Vec<f64>, Vec<f64>),
    targets: JointTargets,
}

impl Squat {
    fn new(model: &locoman_model::Model) -> Self {
        // A leg of two equal links l with its foot under the hip at depth d: thigh
        // acos(d / 2l), calf twice that backwards. The standing pose (0.9, -1.8) rad puts the
        // base at 0.283 m on the flat floor, which fixes the rest of the height.
        const L: f64 = 0.213;
        let layout = RobotLayout::from_model(model).expect("a legged robot");
        let rest = 0.283 - 2.0 * L * 0.9f64.cos();
        let pose = |h: f64| {
            let thigh = ((h - rest) / (2.0 * L)).acos();
            let mut q = standing_configuration(model, h);
            for leg in layout.legs() {
                q[leg.q[LegJoint::Thigh.index()]] = thigh;
                q[leg.q[LegJoint::Calf.index()]] = -2.0 * thigh;
            }
            let tau = standing_feedforward(model, &q);
            let q = model.actuated_joints().map(|j| q[j.idx_q]).collect();
            (q, tau)
        };
        let n = model.actuated_joints().count();
        Self {
            low: pose(0.22),
            high: pose(0.30),
            targets: JointTargets {
                q_des: vec![0.0; n],
                dq_des: vec![0.0; n],
                tau_ff: vec![0.0; n],
                leg_gains: (60.0, 2.0),
            },
        }
    }
}

impl Operator for Squat {
    fn command(&mut self, _clock: &Clock, _commander: &mut Commander) -> Control {
        Control::Run
    }

    /// Our controller: joint targets interpolated between the two poses (no allocation: the
    /// targets' buffers are reused every tick).
    fn directive(&mut self, clock: &Clock, _q: &[f64], _v: &[f64]) -> Option<Directive> {
        let t = clock.mission_time?;
        let s = 0.5 - 0.5 * (std::f64::consts::TAU * 0.25 * t).cos();
        let ds = 0.5 * std::f64::consts::TAU * 0.25 * (std::f64::consts::TAU * 0.25 * t).sin();
        for k in 0..self.targets.q_des.len() {
            let (a, b) = (self.high.0[k], self.low.0[k]);
            self.targets.q_des[k] = a + s * (b - a);
            self.targets.dq_des[k] = ds * (b - a);
            self.targets.tau_ff[k] = self.high.1[k] + s * (self.low.1[k] - self.high.1[k]);
        }
        Some(Directive::Joints(self.targets.clone()))
    }
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let model = locoman_model::assets::locoman();
    let scene = Scene::builtin("flat")?;
    let mut robot = SimRobot::new(&model, scene.sim.clone(), &scene)?;
    let mut runtime = Runtime::new(&model, RuntimeConfig::standing_at(0.30))?;
    let mut squat = Squat::new(&model);
    let (mut low, mut high) = (f64::INFINITY, 0.0f64);
    let ticks = (8.5 / locoman_robot::Robot::control_dt(&robot)).round() as usize;
    runtime.run(&mut robot, &mut squat, Some(ticks), |robot, record| {
        if record.mission_time.is_some_and(|t| t > 1.0) {
            let z = robot.ground_truth().q[2];
            (low, high) = (low.min(z), high.max(z));
        }
        Ok::<(), locoman_runtime::RuntimeError>(())
    })?;
    println!(
        "the base squatted between {low:.3} and {high:.3} m ({} ticks refused)",
        runtime.refused()
    );
    if !(low < 0.25 && high > 0.27) {
        return Err("the squat did not happen".into());
    }
    Ok(())
}
