//! The bimanual mode (paper §IV-C, Table III; docs/reference-notes.md §9, §10): the stand-up onto the rear legs,
//! the seated stance with both grippers in 6D, and the sit-down back onto four feet.
//!
//! The reference replays joint recordings of Unitree's controller that were never published.
//! Ours, in [`BIMANUAL_TRANSITIONS_TOML`] (`assets/bimanual/transitions.toml`):
//! * **stand-up**: leg keyframes found by a search over MuJoCo rollouts of the whole robot
//!   (`locoman plan-standup`; docs/commander.md). The rear legs crouch, the front legs push the
//!   trunk up and back, and the rear legs catch it in the seat. After the last keyframe the seat
//!   is held for `seat.settle_s`, then the arms unfold (`joint_1` from −π to
//!   `seat.arm_joint_1`) while the front legs rise to `seat.front`, in `seat.unfold_s`.
//! * **seat**: the rear legs hold the reference's `(0, 2.35, −2.17)`, the trunk rests on the
//!   rear thighs and feet at about 100° of pitch. The grippers' targets are their poses on
//!   arrival plus two 6D offsets (world frame), approached at [`crate::commander::OFFSET_RATES`].
//! * **sit-down**, designed by hand and quasi-static: the front limbs reach forward and the
//!   arms fold, the rear legs tip the trunk forward onto the front feet, then every leg goes
//!   to the standing angles.
//!
//! If the trunk is not seated when the stand-up ends (its tilt outside `seat.pitch_range`, or
//! its nose not up), the rise failed: every leg goes back to the standing angles and the mode
//! stays stance.

use crate::directive::{Directive, JointTargets, SeatedTargets};
use crate::mission::TorsoOffset;
use crate::modes::shared::offset_pose;
use crate::planners::bezier_profile;
use crate::planners::keyframes::{KeyframeError, LegAngles, LegKeyframe, LegKeyframes};
use locoman_model::assets::ARM_RESET_Q;
use locoman_model::layout::{Leg, LegJoint, RobotLayout};
use locoman_model::spatial::{quat_xyzw_to_matrix, tilt, Mat3, Vec3};
use locoman_model::{LayoutError, Model};
use serde::{Deserialize, Serialize};

/// The embedded stand-up, seat and sit-down (`assets/bimanual/transitions.toml`).
pub const BIMANUAL_TRANSITIONS_TOML: &str =
    include_str!("../../../assets/bimanual/transitions.toml");

/// Leg angles `(thigh, calf)` of the standing pose (docs/reference-notes.md §1), rad.
pub const STANDING_LEG: [f64; 2] = [0.9, -1.8];

/// The seat and the arm unfold after the stand-up.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Seat {
    /// Rear legs `(thigh, calf)` while seated, rad.
    pub rear: [f64; 2],
    /// Front legs `(thigh, calf)` once the arms are unfolded, rad.
    pub front: [f64; 2],
    /// Arm `joint_1` once unfolded, rad (−π is folded).
    pub arm_joint_1: f64,
    /// Hold at the stand-up's last keyframe before unfolding, s.
    pub settle_s: f64,
    /// Arm unfold and front-leg raise, s.
    pub unfold_s: f64,
    /// Trunk tilt (angle of its z axis from the vertical) that counts as seated, `[low, high]`
    /// rad.
    pub pitch_range: [f64; 2],
    /// Leg joint gains while seated, `(kp, kd)`.
    pub gains: [f64; 2],
}

/// The stand-up, the seat and the sit-down.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BimanualTransitions {
    /// Stance → seat.
    pub stand_up: LegKeyframes,
    /// The seat.
    pub seat: Seat,
    /// Seat → stance.
    pub sit_down: LegKeyframes,
}

/// Why a transitions file was refused.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum TransitionsError {
    /// Not valid TOML for the transitions (the message names the line and key).
    #[error("bimanual transitions: {0}")]
    Parse(String),
    /// A keyframe is invalid.
    #[error("bimanual transitions: {0}")]
    Keyframe(#[from] KeyframeError),
    /// A seat value is invalid.
    #[error("bimanual transitions: seat.{field}: {reason}")]
    Seat {
        /// The field.
        field: &'static str,
        /// What is wrong.
        reason: String,
    },
    /// The model lacks the legs the transitions drive.
    #[error("bimanual transitions: {0}")]
    Layout(#[from] LayoutError),
}

impl BimanualTransitions {
    /// Parses and checks transitions against the joint limits of `model`.
    pub fn from_toml(text: &str, model: &Model) -> Result<Self, TransitionsError> {
        let t: Self = toml::from_str(text).map_err(|e| TransitionsError::Parse(e.to_string()))?;
        t.validate(model)?;
        Ok(t)
    }

    /// The embedded transitions, checked against `model`.
    pub fn embedded(model: &Model) -> Result<Self, TransitionsError> {
        Self::from_toml(BIMANUAL_TRANSITIONS_TOML, model)
    }

    /// Checks every keyframe and the seat against the thigh and calf limits of `model`.
    pub fn validate(&self, model: &Model) -> Result<(), TransitionsError> {
        let layout = RobotLayout::from_model(model)?;
        let front_right = layout.leg(Leg::FrontRight);
        let limits = |which: LegJoint| {
            let l = &model.joint(front_right.joint(which)).limits;
            (l.lower, l.upper)
        };
        let thigh = limits(LegJoint::Thigh);
        let calf = limits(LegJoint::Calf);
        self.stand_up.validate("stand_up", thigh, calf)?;
        self.sit_down.validate("sit_down", thigh, calf)?;
        let s = &self.seat;
        let as_keyframe = LegKeyframes {
            kp: s.gains[0],
            kd: s.gains[1],
            keyframes: vec![LegKeyframe {
                duration: s.unfold_s,
                front: s.front,
                rear: s.rear,
            }],
        };
        as_keyframe
            .validate("seat", thigh, calf)
            .map_err(|e| TransitionsError::Seat {
                field: "front/rear/gains/unfold_s",
                reason: e.to_string(),
            })?;
        let seat = |field: &'static str, ok: bool, value: String| {
            if ok {
                Ok(())
            } else {
                Err(TransitionsError::Seat {
                    field,
                    reason: value,
                })
            }
        };
        seat(
            "settle_s",
            s.settle_s.is_finite() && s.settle_s >= 0.0,
            format!("{} s must be ≥ 0", s.settle_s),
        )?;
        seat(
            "arm_joint_1",
            s.arm_joint_1.is_finite() && (-3.2..=0.0).contains(&s.arm_joint_1),
            format!("{} rad is outside [−3.2, 0]", s.arm_joint_1),
        )?;
        let [lo, hi] = s.pitch_range;
        seat(
            "pitch_range",
            lo.is_finite() && hi.is_finite() && 0.0 < lo && lo < hi && hi <= std::f64::consts::PI,
            format!("[{lo}, {hi}] must be an interval within (0, π] rad"),
        )
    }
}

/// Where a bimanual transition is.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Progress {
    /// Still moving.
    Running,
    /// The stand-up ended in the seat: the mode is bimanual.
    Seated,
    /// The stand-up did not reach the seat and the legs are back at the standing angles.
    Failed,
    /// The sit-down ended on four feet.
    Down,
}

#[derive(Debug, Clone, Copy)]
enum Phase {
    Idle,
    Rise {
        t: f64,
        start: LegAngles,
    },
    Unfold {
        t: f64,
    },
    Recover {
        t: f64,
        start: LegAngles,
    },
    Seated,
    SitDown {
        t: f64,
        start: LegAngles,
        arms: [[f64; 3]; 2],
    },
}

/// The bimanual mode commander (see the module docs).
#[derive(Debug, Clone)]
pub struct BimanualCommander {
    transitions: BimanualTransitions,
    /// Back to the standing angles after a failed rise.
    recover: LegKeyframes,
    /// Actuated index of each leg's `[hip, thigh, calf]`, legs FR, FL, RR, RL.
    legs: [[usize; 3]; 4],
    /// Actuated index of each arm's `[joint_1, joint_2, joint_3]`, right then left.
    arms: [[usize; 3]; 2],
    /// `q` index of each actuated joint.
    q_idx: Vec<usize>,
    phase: Phase,
    out: JointTargets,
    homes: [(Vec3, Mat3); 2],
    offsets_now: [TorsoOffset; 2],
    rates: [TorsoOffset; 2],
    offset_targets: [TorsoOffset; 2],
}

impl BimanualCommander {
    /// A commander for `model` with `transitions`; `None` if the model's [`RobotLayout`] lacks
    /// the four legs or the two arms.
    pub fn new(model: &Model, transitions: BimanualTransitions) -> Option<Self> {
        let layout = RobotLayout::from_model(model).ok()?;
        let actuated = |j| layout.actuated_index(j);
        let mut legs = [[0; 3]; 4];
        for (slots, leg) in legs.iter_mut().zip(layout.legs()) {
            for (slot, &j) in slots.iter_mut().zip(&leg.joints) {
                *slot = actuated(j)?;
            }
        }
        let mut arms = [[0; 3]; 2];
        for (slots, arm) in arms.iter_mut().zip(layout.arms().ok()?) {
            for (slot, &j) in slots.iter_mut().zip(&arm.joints) {
                *slot = actuated(j)?;
            }
        }
        let n = model.actuated_joints().count();
        Some(Self {
            transitions,
            recover: recover(),
            legs,
            arms,
            q_idx: model.actuated_joints().map(|j| j.idx_q).collect(),
            phase: Phase::Idle,
            out: JointTargets {
                q_des: vec![0.0; n],
                dq_des: vec![0.0; n],
                tau_ff: vec![0.0; n],
                leg_gains: (0.0, 0.0),
            },
            homes: [(Vec3::zeros(), Mat3::identity()); 2],
            offsets_now: [TorsoOffset::default(); 2],
            rates: [TorsoOffset::default(); 2],
            offset_targets: [TorsoOffset::default(); 2],
        })
    }

    /// True when no transition runs and the robot is not seated.
    pub fn is_idle(&self) -> bool {
        matches!(self.phase, Phase::Idle)
    }

    /// True in the seated stance (not during a transition).
    pub fn is_in_seat(&self) -> bool {
        matches!(self.phase, Phase::Seated)
    }

    /// The transitions in use.
    pub fn transitions(&self) -> &BimanualTransitions {
        &self.transitions
    }

    /// The measured leg angles in `q`.
    fn legs_of(&self, q: &[f64]) -> LegAngles {
        self.legs.map(|l| l.map(|i| q[self.q_idx[i]]))
    }

    /// The measured arm angles in `q`.
    fn arms_of(&self, q: &[f64]) -> [[f64; 3]; 2] {
        self.arms.map(|a| a.map(|i| q[self.q_idx[i]]))
    }

    /// Starts the stand-up from the measured configuration `q`.
    pub fn start_stand_up(&mut self, q: &[f64]) {
        self.phase = Phase::Rise {
            t: 0.0,
            start: self.legs_of(q),
        };
    }

    /// Starts the sit-down from the measured configuration `q`.
    pub fn start_sit_down(&mut self, q: &[f64]) {
        self.phase = Phase::SitDown {
            t: 0.0,
            start: self.legs_of(q),
            arms: self.arms_of(q),
        };
    }

    /// Enters the seated stance with the grippers' current world poses `homes` (right, left)
    /// as their targets; the offsets start at zero and approach the offset targets (set
    /// during the stand-up or later).
    pub fn seat(&mut self, homes: [(Vec3, Mat3); 2]) {
        self.phase = Phase::Seated;
        self.homes = homes;
        self.offsets_now = [TorsoOffset::default(); 2];
        self.rates = [TorsoOffset::default(); 2];
    }

    /// Sets the two gripper offset targets (right, left), already checked and clamped by the
    /// caller.
    pub fn set_offsets(&mut self, o: [TorsoOffset; 2]) {
        self.offset_targets = o;
    }

    /// The gripper offset targets (right, left).
    pub fn offset_targets(&self) -> [TorsoOffset; 2] {
        self.offset_targets
    }

    /// Fills the joint targets: legs from `legs` / `dlegs`, arms at `arms`.
    fn fill(
        &mut self,
        legs: &LegAngles,
        dlegs: &LegAngles,
        arms: &[[f64; 3]; 2],
        darms: &[[f64; 3]; 2],
        gains: (f64, f64),
    ) -> Directive {
        for (leg, idx) in self.legs.iter().enumerate() {
            for (j, &i) in idx.iter().enumerate() {
                self.out.q_des[i] = legs[leg][j];
                self.out.dq_des[i] = dlegs[leg][j];
                self.out.tau_ff[i] = 0.0;
            }
        }
        for (arm, idx) in self.arms.iter().enumerate() {
            for (j, &i) in idx.iter().enumerate() {
                self.out.q_des[i] = arms[arm][j];
                self.out.dq_des[i] = darms[arm][j];
                self.out.tau_ff[i] = 0.0;
            }
        }
        self.out.leg_gains = gains;
        Directive::Joints(self.out.clone())
    }

    /// The seat pose with the arms unfolded by `s` ∈ [0, 1] (and its rate `ds`, 1/s).
    fn unfolded(&self, s: f64, ds: f64) -> (LegAngles, LegAngles, [[f64; 3]; 2], [[f64; 3]; 2]) {
        let seat = &self.transitions.seat;
        let last = self
            .transitions
            .stand_up
            .last()
            .map_or(seat.front, |k| k.front);
        let front = [0, 1].map(|j| last[j] + s * (seat.front[j] - last[j]));
        let dfront = [0, 1].map(|j| ds * (seat.front[j] - last[j]));
        let legs = [
            [0.0, front[0], front[1]],
            [0.0, front[0], front[1]],
            [0.0, seat.rear[0], seat.rear[1]],
            [0.0, seat.rear[0], seat.rear[1]],
        ];
        let dlegs = [
            [0.0, dfront[0], dfront[1]],
            [0.0, dfront[0], dfront[1]],
            [0.0; 3],
            [0.0; 3],
        ];
        let mut arms = ARM_RESET_Q;
        let mut darms = [[0.0; 3]; 2];
        for (a, d) in arms.iter_mut().zip(darms.iter_mut()) {
            let j1 = a[0];
            a[0] = j1 + s * (seat.arm_joint_1 - j1);
            d[0] = ds * (seat.arm_joint_1 - j1);
        }
        (legs, dlegs, arms, darms)
    }

    /// Whether the trunk of `q` is in the seat (see the module docs).
    pub fn is_seated(&self, q: &[f64]) -> bool {
        let r = quat_xyzw_to_matrix(q[3], q[4], q[5], q[6]);
        let [lo, hi] = self.transitions.seat.pitch_range;
        (lo..=hi).contains(&tilt(&r)) && r[(2, 0)] > 0.5
    }

    /// This tick's directive at the measured configuration `q`, `dt` (s) after the last, and
    /// where the transition is. Outside a transition and the seat it holds the standing pose.
    pub fn tick(&mut self, q: &[f64], dt: f64) -> (Directive, Progress) {
        let tr = &self.transitions;
        let stand_gains = (tr.stand_up.kp, tr.stand_up.kd);
        let seat_gains = (tr.seat.gains[0], tr.seat.gains[1]);
        let (settle, unfold) = (tr.seat.settle_s, tr.seat.unfold_s);
        let rise = tr.stand_up.duration();
        let zero_arms = [[0.0; 3]; 2];
        match self.phase {
            Phase::Idle => {
                let stand = standing();
                let d = self.fill(
                    &stand,
                    &[[0.0; 3]; 4],
                    &ARM_RESET_Q,
                    &zero_arms,
                    stand_gains,
                );
                (d, Progress::Running)
            }
            Phase::Rise { t, start } => {
                let t = t + dt;
                let (legs, dlegs) = self.transitions.stand_up.sample(&start, t);
                if t >= rise + settle {
                    if self.is_seated(q) {
                        self.phase = Phase::Unfold { t: 0.0 };
                    } else {
                        self.phase = Phase::Recover {
                            t: 0.0,
                            start: self.legs_of(q),
                        };
                    }
                } else {
                    self.phase = Phase::Rise { t, start };
                }
                let d = self.fill(&legs, &dlegs, &ARM_RESET_Q, &zero_arms, stand_gains);
                (d, Progress::Running)
            }
            Phase::Unfold { t } => {
                let t = t + dt;
                let u = (t / unfold).clamp(0.0, 1.0);
                let (s, ds, _) = bezier_profile(u);
                let ds = ds / unfold;
                let (legs, dlegs, arms, darms) = self.unfolded(s, ds);
                self.phase = Phase::Unfold { t };
                let d = self.fill(&legs, &dlegs, &arms, &darms, seat_gains);
                (
                    d,
                    if u >= 1.0 {
                        Progress::Seated
                    } else {
                        Progress::Running
                    },
                )
            }
            Phase::Recover { t, start } => {
                let t = t + dt;
                let (legs, dlegs) = self.recover.sample(&start, t);
                self.phase = Phase::Recover { t, start };
                let gains = (self.recover.kp, self.recover.kd);
                let d = self.fill(&legs, &dlegs, &ARM_RESET_Q, &zero_arms, gains);
                let done = t >= self.recover.duration();
                if done {
                    self.phase = Phase::Idle;
                }
                (
                    d,
                    if done {
                        Progress::Failed
                    } else {
                        Progress::Running
                    },
                )
            }
            Phase::Seated => {
                let (legs, dlegs, arms, darms) = self.unfolded(1.0, 0.0);
                (
                    self.fill(&legs, &dlegs, &arms, &darms, seat_gains),
                    Progress::Running,
                )
            }
            Phase::SitDown { t, start, arms } => {
                let t = t + dt;
                let down = &self.transitions.sit_down;
                let (legs, dlegs) = down.sample(&start, t);
                // The arms fold during the first keyframe.
                let first = down.keyframes.first().map_or(1.0, |k| k.duration);
                let (s, ds, _) = bezier_profile(t / first);
                let ds = ds / first;
                let mut a = ARM_RESET_Q;
                let mut da = [[0.0; 3]; 2];
                for k in 0..2 {
                    for j in 0..3 {
                        a[k][j] = arms[k][j] + s * (ARM_RESET_Q[k][j] - arms[k][j]);
                        da[k][j] = ds * (ARM_RESET_Q[k][j] - arms[k][j]);
                    }
                }
                let gains = (down.kp, down.kd);
                let done = t >= down.duration();
                self.phase = if done {
                    Phase::Idle
                } else {
                    Phase::SitDown { t, start, arms }
                };
                let d = self.fill(&legs, &dlegs, &a, &da, gains);
                (
                    d,
                    if done {
                        Progress::Down
                    } else {
                        Progress::Running
                    },
                )
            }
        }
    }

    /// The seated directive: both grippers at home plus their offsets (approached by
    /// `approach`, which moves offsets towards targets and records their rates), rear legs and
    /// arms' `joint_3`-free parts held.
    pub fn seated(
        &mut self,
        dt: f64,
        approach: impl Fn(&mut TorsoOffset, &mut TorsoOffset, TorsoOffset, f64),
    ) -> Directive {
        for k in 0..2 {
            approach(
                &mut self.offsets_now[k],
                &mut self.rates[k],
                self.offset_targets[k],
                dt,
            );
        }
        let grippers =
            [0, 1].map(|k| offset_pose(self.homes[k], self.offsets_now[k], self.rates[k]));
        let (legs, dlegs, arms, darms) = self.unfolded(1.0, 0.0);
        let seat_gains = (
            self.transitions.seat.gains[0],
            self.transitions.seat.gains[1],
        );
        let Directive::Joints(hold) = self.fill(&legs, &dlegs, &arms, &darms, seat_gains) else {
            unreachable!("fill returns joint targets")
        };
        Directive::Seated(SeatedTargets { grippers, hold })
    }
}

/// The standing leg angles, all legs.
fn standing() -> LegAngles {
    let [t, c] = STANDING_LEG;
    [[0.0, t, c]; 4]
}

/// Back to the standing angles in 1.5 s at the stand-up gains of docs/reference-notes.md §2 (200 / 2).
fn recover() -> LegKeyframes {
    LegKeyframes {
        kp: 200.0,
        kd: 2.0,
        keyframes: vec![LegKeyframe {
            duration: 1.5,
            front: STANDING_LEG,
            rear: STANDING_LEG,
        }],
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_embedded_transitions_are_valid_and_end_where_they_should() {
        let model = locoman_model::assets::locoman();
        let t = BimanualTransitions::embedded(&model).unwrap();
        assert_eq!(t.stand_up.last().unwrap().rear, t.seat.rear);
        assert_eq!(t.sit_down.last().unwrap().front, STANDING_LEG);
        assert_eq!(t.sit_down.last().unwrap().rear, STANDING_LEG);
    }

    #[test]
    fn bad_transitions_name_what_is_wrong() {
        let model = locoman_model::assets::locoman();
        let bad = BIMANUAL_TRANSITIONS_TOML.replace("settle_s = ", "settle_s = -");
        let e = BimanualTransitions::from_toml(&bad, &model).unwrap_err();
        assert!(e.to_string().contains("seat.settle_s"), "{e}");
        let e = BimanualTransitions::from_toml("[stand_up]\nkp = 1", &model).unwrap_err();
        assert!(matches!(e, TransitionsError::Parse(_)), "{e}");
    }

    #[test]
    fn a_rise_that_does_not_reach_the_seat_goes_back_to_standing() {
        let model = locoman_model::assets::locoman();
        let t = BimanualTransitions::embedded(&model).unwrap();
        let mut b = BimanualCommander::new(&model, t.clone()).unwrap();
        let q = locoman_model::assets::standing_configuration(&model, 0.28);
        b.start_stand_up(&q);
        let dt = 0.0025;
        let mut last = Progress::Running;
        let mut ticks = 0;
        // The trunk never leaves level: the rise "fails" and recovers.
        while last == Progress::Running && ticks < 10_000 {
            last = b.tick(&q, dt).1;
            ticks += 1;
        }
        assert_eq!(last, Progress::Failed);
        let expected = t.stand_up.duration() + t.seat.settle_s + 1.5;
        assert!((ticks as f64 * dt - expected).abs() < 2.0 * dt);
        let (Directive::Joints(j), _) = b.tick(&q, dt) else {
            panic!("joint targets")
        };
        let layout = RobotLayout::from_model(&model).unwrap();
        for (i, role) in layout.actuated_roles().iter().enumerate() {
            if let Some(locoman_model::JointRole::Leg(_, LegJoint::Thigh)) = role {
                assert_eq!(j.q_des[i], STANDING_LEG[0]);
            }
        }
    }
}
