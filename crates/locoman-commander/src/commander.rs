//! The robot commander: the FSM with the mode commanders it has so far (stance and
//! locomotion), turning requests, velocities and torso offsets into whole-body controller
//! commands every tick.
//!
//! Switchers: stance → locomotion starts the gait at once; locomotion → stance commands zero
//! velocity, waits at least `STOP_SETTLE_S`, and ends at the first instant the gait has all four
//! feet down, anchoring the stance pose at the locomotion torso target (no jump). Other modes are
//! refused as not yet available.

use crate::fsm::{Fsm, FsmState, Mode, Refusal};
use crate::mission::{MissionMode, TorsoOffset};
use crate::planners::{GaitParams, RaibertParams};
use crate::{LocomotionCommander, VelocityCommand};
use locoman_control::wbic::{OrientationTarget, PointTarget, PoseTarget, WbcCommand};
use locoman_model::spatial::{matrix_to_rpy, quat_xyzw_to_matrix, rpy_to_matrix, Mat3, Vec3};
use locoman_model::Model;

/// Shortest time the robot trots on the spot before stopping, s.
pub const STOP_SETTLE_S: f64 = 0.5;
/// Rates at which stance torso offsets are approached, m/s and rad/s.
pub const OFFSET_RATES: (f64, f64) = (0.05, 0.2);

/// The commander (see the module doc).
pub struct Commander {
    model: Model,
    fsm: Fsm,
    locomotion: Option<LocomotionCommander>,
    anchor: Option<(Vec3, f64)>,
    offset_target: TorsoOffset,
    offset: TorsoOffset,
    offset_rate: TorsoOffset,
    velocity: VelocityCommand,
    stopping_for: f64,
}

impl Commander {
    /// A commander in stance.
    pub fn new(model: &Model) -> Self {
        Self {
            model: model.clone(),
            fsm: Fsm::new(),
            locomotion: None,
            anchor: None,
            offset_target: TorsoOffset::default(),
            offset: TorsoOffset::default(),
            offset_rate: TorsoOffset::default(),
            velocity: VelocityCommand::default(),
            stopping_for: 0.0,
        }
    }

    /// Where the FSM is.
    pub fn state(&self) -> FsmState {
        self.fsm.state()
    }

    /// Requests a mode.
    pub fn request(&mut self, mode: MissionMode) -> Result<(), Refusal> {
        let to = match mode {
            MissionMode::Stance => Mode::Stance,
            MissionMode::Locomotion => Mode::Locomotion,
        };
        self.fsm.request(to)?;
        self.stopping_for = 0.0;
        Ok(())
    }

    /// Sets the locomotion velocity (used in locomotion).
    pub fn set_velocity(&mut self, v: VelocityCommand) {
        self.velocity = v;
    }

    /// Sets the stance torso offset target (approached at [`OFFSET_RATES`]).
    pub fn set_torso_offset(&mut self, o: TorsoOffset) {
        self.offset_target = o;
    }

    fn approach(&mut self, dt: f64) {
        let step = |cur: &mut f64, rate: &mut f64, target: f64, max: f64| {
            let d = (target - *cur).clamp(-max * dt, max * dt);
            *cur += d;
            *rate = d / dt;
        };
        let (lin, ang) = OFFSET_RATES;
        let (o, r, t) = (&mut self.offset, &mut self.offset_rate, self.offset_target);
        step(&mut o.x, &mut r.x, t.x, lin);
        step(&mut o.y, &mut r.y, t.y, lin);
        step(&mut o.z, &mut r.z, t.z, lin);
        step(&mut o.roll, &mut r.roll, t.roll, ang);
        step(&mut o.pitch, &mut r.pitch, t.pitch, ang);
        step(&mut o.yaw, &mut r.yaw, t.yaw, ang);
    }

    fn stance_command(&mut self, q: &[f64], dt: f64, arms: [OrientationTarget; 2]) -> WbcCommand {
        let (p0, yaw0) = *self.anchor.get_or_insert_with(|| {
            (
                Vec3::new(q[0], q[1], q[2]),
                matrix_to_rpy(&quat_xyzw_to_matrix(q[3], q[4], q[5], q[6])).z,
            )
        });
        self.approach(dt);
        let heading = rpy_to_matrix(0.0, 0.0, yaw0);
        let (o, r) = (self.offset, self.offset_rate);
        let rotation: Mat3 = heading * rpy_to_matrix(o.roll, o.pitch, o.yaw);
        let torso = PoseTarget {
            position: PointTarget {
                position: p0 + heading * Vec3::new(o.x, o.y, o.z),
                velocity: heading * Vec3::new(r.x, r.y, r.z),
                acceleration: Vec3::zeros(),
            },
            // Small-angle feed-forward of the offset rates.
            orientation: OrientationTarget {
                rotation,
                angular_velocity: heading * Vec3::new(r.roll, r.pitch, r.yaw),
                angular_acceleration: Vec3::zeros(),
            },
        };
        WbcCommand::stance(&torso, arms)
    }

    /// The controller command for this tick at state `(q, v)`, `dt` after the last; `arms` hold
    /// the grippers.
    pub fn tick(
        &mut self,
        q: &[f64],
        v: &[f64],
        dt: f64,
        arms: [OrientationTarget; 2],
    ) -> WbcCommand {
        match self.fsm.state() {
            FsmState::In(Mode::Stance) => self.stance_command(q, dt, arms),
            FsmState::Switching {
                from: Mode::Stance,
                to: Mode::Locomotion,
            } => {
                self.locomotion = LocomotionCommander::new(
                    &self.model,
                    GaitParams::default(),
                    RaibertParams::default(),
                );
                self.fsm.finish_transition();
                self.anchor = None;
                self.tick(q, v, dt, arms)
            }
            FsmState::In(Mode::Locomotion) => match self.locomotion.as_mut() {
                Some(l) => l.command(q, v, dt, self.velocity, arms),
                None => self.stance_command(q, dt, arms),
            },
            FsmState::Switching {
                from: Mode::Locomotion,
                to: Mode::Stance,
            } => {
                self.stopping_for += dt;
                let Some(l) = self.locomotion.as_mut() else {
                    self.fsm.finish_transition();
                    return self.stance_command(q, dt, arms);
                };
                let cmd = l.command(q, v, dt, VelocityCommand::default(), arms);
                if self.stopping_for >= STOP_SETTLE_S && l.all_feet_down() {
                    let (p, yaw) = l.torso_target();
                    self.anchor = Some((p, yaw));
                    self.offset = TorsoOffset::default();
                    self.offset_target = TorsoOffset::default();
                    self.locomotion = None;
                    self.fsm.finish_transition();
                    return self.stance_command(q, dt, arms);
                }
                cmd
            }
            // Modes without a commander yet are refused at request time; nothing reaches here.
            _ => {
                self.fsm.finish_transition();
                self.stance_command(q, dt, arms)
            }
        }
    }
}
