//! Running a mission in simulation: the commander and the whole-body controller on the estimated
//! state, the joint PD gains of the mode, and the policy for a refused tick (the last safe
//! command stands). `locoman sim --mission`, `locoman demo`, `locoman teleop` and the scenario
//! tests all drive the robot through this one loop.
//!
//! **Estimator switching** (paper Table III): the Kalman filter runs all the time and drives the
//! controller in stance and while trotting. Once a single-foot or single-gripper mode is
//! entered, the kinematics-based estimator is reset on the three stance feet and drives the
//! controller until the mode is left. Its world is carried into the Kalman filter's through the
//! filter's base pose at the reset, so the estimate does not jump on entry. On leaving, the
//! controller returns to the Kalman filter; the difference is the two estimators' disagreement,
//! typically below a millimetre. Seated in bimanual mode, the seated estimator (IMU attitude,
//! rear feet) takes over from the filter's pose the same way. The bimanual stand-up and
//! sit-down are joint-level trajectories: they need no estimate, and the filter keeps running
//! through them (its position drifts by centimetres in the stand-up's short flight).

use locoman_commander::{Commander, Directive, FsmState, JointTargets, Mission, Mode, Side};
use locoman_control::seated::SeatedBimanual;
use locoman_control::wbic::{WbcCommand, WbcConfig, WbcError, WbcOutput, WholeBodyController};
use locoman_estimation::{
    EstimatorError, ImuLegReadings, KalmanConfig, KalmanEstimator, KinematicEstimator,
    SeatedEstimator,
};
use locoman_model::spatial::{quat_xyzw_to_matrix, Mat3, Vec3};
use locoman_model::Model;
use locoman_robot::{Robot, RobotCommand};
use locoman_sim::stand::{is_leg_joint, pd_command, GainSet};
use locoman_sim::SimRobot;

/// Time on the PD stand before the mission clock starts, s.
pub const SETTLE_S: f64 = 0.5;

/// Why the run could not go on.
#[derive(Debug, thiserror::Error)]
pub enum RunError {
    /// The controller could not be built.
    #[error("whole-body controller: {0}")]
    Controller(#[from] WbcError),
    /// The estimator refused its readings.
    #[error("estimator: {0}")]
    Estimator(#[from] EstimatorError),
}

/// Refused ticks in a row after which the last safe command is no longer repeated and the joints
/// go to damping (0.25 s at 400 Hz): a controller that keeps refusing has lost the robot, and
/// holding stale position targets could drive it somewhere bad.
pub const MAX_REFUSED_IN_A_ROW: usize = 100;

/// The joint commands sent from controller outputs, with the policy for refused ticks: the last
/// safe command stands (the PD stand before any) for up to [`MAX_REFUSED_IN_A_ROW`] ticks, then
/// damping until the controller takes a tick again; refusals are logged once in a while.
#[derive(Debug, Default)]
pub struct SafeCommands {
    last: Option<RobotCommand>,
    in_a_row: usize,
    /// Ticks on which the controller refused (the last safe command or damping was sent).
    pub refused: usize,
    /// Ticks sent as damping because the controller kept refusing.
    pub damped: usize,
}

impl SafeCommands {
    /// The command for joint-level targets `j` (the bimanual stand-up and sit-down, or the
    /// seated stance): the leg joints take `j.leg_gains`, the arm joints their gains in `set`.
    pub fn joints(
        &mut self,
        model: &Model,
        j: &JointTargets,
        set: GainSet,
        jaws: [f64; 2],
    ) -> RobotCommand {
        let mut c = pd_command(model, &j.q_des, &j.dq_des, &j.tau_ff, set);
        for (joint, cmd) in model.actuated_joints().zip(c.joints.iter_mut()) {
            if is_leg_joint(&joint.name) {
                (cmd.kp, cmd.kd) = j.leg_gains;
            }
        }
        c.gripper_jaws = jaws;
        self.last = Some(c.clone());
        self.in_a_row = 0;
        c
    }

    /// The command for this tick's controller result at `time` (s), with the gain set `set`
    /// (spec §3.2) and jaw targets `jaws` (rad).
    pub fn next(
        &mut self,
        model: &Model,
        result: Result<&WbcOutput, WbcError>,
        set: GainSet,
        jaws: [f64; 2],
        stand: &RobotCommand,
        time: f64,
    ) -> RobotCommand {
        match result {
            Ok(out) => {
                let mut c = pd_command(model, &out.q_des, &out.dq_des, &out.tau_ff, set);
                c.gripper_jaws = jaws;
                self.last = Some(c.clone());
                self.in_a_row = 0;
                c
            }
            Err(e) => {
                self.refused += 1;
                self.in_a_row += 1;
                if self.in_a_row > MAX_REFUSED_IN_A_ROW {
                    if self.in_a_row == MAX_REFUSED_IN_A_ROW + 1 {
                        tracing::error!(
                            "the controller refused {MAX_REFUSED_IN_A_ROW} ticks in a row (last at t = {time:.3} s: {e}): damping"
                        );
                    }
                    self.damped += 1;
                    return RobotCommand {
                        joints: vec![locoman_robot::JointCommand::damping(2.0); stand.joints.len()],
                        gripper_jaws: jaws,
                    };
                }
                if self.refused % 400 == 1 {
                    tracing::warn!("whole-body controller refused a tick at t = {time:.3} s: {e}");
                }
                self.last.clone().unwrap_or_else(|| stand.clone())
            }
        }
    }
}

/// A mission being run: its steps fed to the commander on time, and the commander's output
/// turned into joint commands every tick.
pub struct MissionRunner {
    mission: Mission,
    next: usize,
    commander: Commander,
    wbc: WholeBodyController,
    seated: Option<SeatedBimanual>,
    seated_joints: Option<JointTargets>,
    kf: KalmanEstimator,
    ke: KinematicEstimator,
    /// The kinematic estimator's world in the Kalman filter's, while it drives the controller.
    ke_world: Option<(Vec3, Mat3)>,
    seated_estimator: SeatedEstimator,
    /// True while the seated estimator drives the controller (bimanual mode).
    on_seated: bool,
    q_ctrl: Vec<f64>,
    v_ctrl: Vec<f64>,
    started: bool,
    sent: SafeCommands,
    last: Option<Directive>,
}

impl MissionRunner {
    /// A runner for `mission` on `model`.
    pub fn new(model: &Model, mission: Mission) -> Result<Self, RunError> {
        Ok(Self {
            mission,
            next: 0,
            commander: Commander::new(model),
            wbc: WholeBodyController::new(model, WbcConfig::default())?,
            seated: SeatedBimanual::new(model).ok(),
            seated_joints: None,
            kf: KalmanEstimator::new(model, KalmanConfig::default())?,
            ke: KinematicEstimator::new(model)?,
            ke_world: None,
            seated_estimator: SeatedEstimator::new(model)?,
            on_seated: false,
            q_ctrl: model.neutral_configuration(),
            v_ctrl: vec![0.0; model.nv],
            started: false,
            sent: SafeCommands::default(),
            last: None,
        })
    }

    /// The commander (its mode, velocity, jaw targets…).
    pub fn commander(&self) -> &Commander {
        &self.commander
    }

    /// The commander, to command it directly (teleoperation).
    pub fn commander_mut(&mut self) -> &mut Commander {
        &mut self.commander
    }

    /// The estimated configuration the controller runs on, once the mission has started.
    pub fn estimate(&self) -> Option<&[f64]> {
        self.started.then_some(self.q_ctrl.as_slice())
    }

    /// True while the kinematics-based estimator drives the controller (single-arm modes).
    pub fn on_kinematic_estimate(&self) -> bool {
        self.ke_world.is_some()
    }

    /// True while the seated estimator drives the controller (bimanual mode).
    pub fn on_seated_estimate(&self) -> bool {
        self.on_seated
    }

    /// Picks the estimate for this tick (see the module docs) into `q_ctrl`, `v_ctrl`.
    fn choose_estimate(
        &mut self,
        readings: &locoman_robot::SensorReadings,
        dt: f64,
    ) -> Result<(), RunError> {
        let single_arm = match self.commander.state() {
            FsmState::In(Mode::SingleFoot(side) | Mode::SingleGripper(side)) => Some(side),
            _ => None,
        };
        if self.commander.state() == FsmState::In(Mode::Bimanual) {
            let imu = ImuLegReadings::from(readings);
            if !self.on_seated {
                let q = &self.kf.q;
                let pose = (
                    Vec3::new(q[0], q[1], q[2]),
                    quat_xyzw_to_matrix(q[3], q[4], q[5], q[6]),
                );
                self.seated_estimator.reset(&imu, pose)?;
                self.on_seated = true;
            } else {
                self.seated_estimator.update(&imu, dt)?;
            }
            self.q_ctrl.copy_from_slice(&self.seated_estimator.q);
            self.v_ctrl.copy_from_slice(&self.seated_estimator.v);
            return Ok(());
        }
        self.on_seated = false;
        match (single_arm, self.ke_world) {
            (Some(side), None) => {
                let mut stance = [true; 4];
                stance[if side == Side::Right { 0 } else { 1 }] = false;
                let q = &self.kf.q;
                let r = quat_xyzw_to_matrix(q[3], q[4], q[5], q[6]);
                self.ke
                    .reset(&readings.q, stance, Some(r.transpose() * Vec3::z()))?;
                self.ke_world = Some((Vec3::new(q[0], q[1], q[2]), r));
            }
            (Some(_), Some(_)) => {}
            (None, Some(_)) => self.ke_world = None,
            (None, None) => {}
        }
        match self.ke_world {
            Some((p0, r0)) => {
                self.ke.update(&readings.q, &readings.dq)?;
                self.ke.q_in((p0, r0), &mut self.q_ctrl);
                self.v_ctrl.copy_from_slice(&self.ke.v);
            }
            None => {
                self.q_ctrl.copy_from_slice(&self.kf.q);
                self.v_ctrl.copy_from_slice(&self.kf.v);
            }
        }
        Ok(())
    }

    /// The whole-body controller command of the last tick (targets), if it ran.
    pub fn last_command(&self) -> Option<&WbcCommand> {
        self.last.as_ref().and_then(Directive::whole_body)
    }

    /// The commander's directive of the last tick, if any.
    pub fn last_directive(&self) -> Option<&Directive> {
        self.last.as_ref()
    }

    /// Ticks the controller refused so far.
    pub fn refused(&self) -> usize {
        self.sent.refused
    }

    /// True when every step has been handed to the commander.
    pub fn finished(&self) -> bool {
        self.next >= self.mission.steps.len()
    }

    /// Feeds the steps due at mission time `t` (s) to the commander; a refused step is logged
    /// and skipped (the robot keeps what it was doing).
    fn feed(&mut self, t: f64) {
        while self.next < self.mission.steps.len() && self.mission.steps[self.next].at <= t {
            let step = self.mission.steps[self.next].clone();
            self.next += 1;
            let c = &mut self.commander;
            let results = [
                step.velocity.map(|v| c.set_velocity(v.into())),
                step.torso.map(|o| c.set_torso_offset(o)),
                step.height.map(|h| c.set_locomotion_height(Some(h))),
                step.manipulation.map(|o| c.set_manipulation_offset(o)),
                step.jaws.map(|j| c.set_jaws(j)),
                step.bimanual
                    .map(|b| c.set_bimanual_offsets([b.right, b.left])),
            ];
            for e in results.into_iter().flatten().filter_map(Result::err) {
                tracing::warn!("t = {t:.2} s: {e}");
            }
            if let Some(mode) = step.request {
                match self.commander.request(mode) {
                    Ok(()) => tracing::info!("t = {t:.2} s: {mode:?} requested"),
                    Err(e) => tracing::warn!("t = {t:.2} s: request {mode:?} refused: {e}"),
                }
            }
        }
    }

    /// The joint command for the tick at simulated `time` (s): the PD `stand` while settling,
    /// then the mission.
    pub fn command(
        &mut self,
        model: &Model,
        robot: &SimRobot,
        stand: &RobotCommand,
        time: f64,
    ) -> Result<RobotCommand, RunError> {
        if time < SETTLE_S {
            return Ok(stand.clone());
        }
        let readings = ImuLegReadings::from(robot.read());
        if !self.started {
            self.kf.reset(&readings)?;
            self.started = true;
        } else {
            self.kf.update(&readings, robot.control_dt())?;
        }
        self.feed(time - SETTLE_S);
        self.choose_estimate(robot.read(), robot.control_dt())?;
        let (q, v) = (&self.q_ctrl, &self.v_ctrl);
        let directive = self.commander.tick(q, v, robot.control_dt());
        let trotting = |m: Mode| matches!(m, Mode::Locomotion | Mode::LocoManipulation);
        let locomotion = match self.commander.state() {
            FsmState::In(m) => trotting(m),
            FsmState::Switching { from, to } => trotting(from) || trotting(to),
        };
        let set = if locomotion {
            GainSet::Locomotion
        } else {
            GainSet::Manipulation
        };
        let jaws = self.commander.jaws();
        let out = match &directive {
            Directive::WholeBody(cmd) => {
                let result = self.wbc.compute(q, v, cmd);
                self.sent.next(model, result, set, jaws, stand, time)
            }
            Directive::Joints(j) => self.sent.joints(model, j, set, jaws),
            Directive::Seated(s) => {
                let seated = self.seated.as_mut().ok_or(WbcError::BadInput {
                    reason: "seated bimanual needs a LocoMan model".into(),
                });
                match seated.and_then(|c| c.compute(q, v, &s.grippers)) {
                    Ok(o) => {
                        let j = self.seated_joints.get_or_insert_with(|| s.hold.clone());
                        j.clone_from(&s.hold);
                        for (i, x) in o.q_des.iter().enumerate() {
                            if !x.is_nan() {
                                j.q_des[i] = *x;
                                j.dq_des[i] = o.dq_des[i];
                                j.tau_ff[i] = o.tau_ff[i];
                            }
                        }
                        self.sent.joints(model, j, set, jaws)
                    }
                    Err(e) => self.sent.next(model, Err(e), set, jaws, stand, time),
                }
            }
        };
        self.last = Some(directive);
        Ok(out)
    }
}

/// A short label of the commander's state for logs and the report: `stance`,
/// `single_gripper_right`, `stance → locomotion`…
pub fn mode_label(state: FsmState) -> String {
    let name = |m: Mode| match m {
        Mode::Stance => "stance".to_string(),
        Mode::Locomotion => "locomotion".into(),
        Mode::LocoManipulation => "loco_manipulation".into(),
        Mode::Bimanual => "bimanual".into(),
        Mode::SingleFoot(s) | Mode::SingleGripper(s) => format!(
            "single_{}_{}",
            if matches!(m, Mode::SingleFoot(_)) {
                "foot"
            } else {
                "gripper"
            },
            if s == Side::Right { "right" } else { "left" }
        ),
    };
    match state {
        FsmState::In(m) => name(m),
        FsmState::Switching { from, to } => format!("{} → {}", name(from), name(to)),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_controller_that_keeps_refusing_ends_in_damping_until_it_recovers() {
        let model = locoman_model::assets::locoman();
        let q = locoman_model::assets::standing_configuration(&model, 0.28);
        let stand = locoman_sim::stand::stand_command(&model, &q);
        let n = stand.joints.len();
        let good = WbcOutput {
            q_des: vec![0.1; n],
            dq_des: vec![0.0; n],
            tau_ff: vec![0.0; n],
            ..WbcOutput::default()
        };
        let mut safe = SafeCommands::default();
        let first = safe.next(
            &model,
            Ok(&good),
            GainSet::Manipulation,
            [0.02; 2],
            &stand,
            0.0,
        );
        let refusal = || {
            Err(WbcError::BadInput {
                reason: "test".into(),
            })
        };
        for k in 0..MAX_REFUSED_IN_A_ROW {
            let c = safe.next(
                &model,
                refusal(),
                GainSet::Manipulation,
                [0.02; 2],
                &stand,
                k as f64,
            );
            assert_eq!(c, first, "the last safe command stands at first");
        }
        let c = safe.next(
            &model,
            refusal(),
            GainSet::Manipulation,
            [0.02; 2],
            &stand,
            1.0,
        );
        assert!(
            c.joints.iter().all(|j| j.kp == 0.0 && j.kd > 0.0),
            "then damping"
        );
        assert_eq!((safe.refused, safe.damped), (MAX_REFUSED_IN_A_ROW + 1, 1));
        let back = safe.next(
            &model,
            Ok(&good),
            GainSet::Manipulation,
            [0.02; 2],
            &stand,
            2.0,
        );
        assert_eq!(back, first);
    }
}
