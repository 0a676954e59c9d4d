//! Planning the bimanual stand-up on the model: a search over leg keyframes, each candidate
//! judged by simulating the whole robot in MuJoCo (`locoman plan-standup`).
//!
//! The reference replays a recording of Unitree's controller that was never published
//! (docs/reference-notes.md §9). The seat it reaches (rear legs `(0, 2.35, −2.17)`, trunk at about 100° of
//! pitch, resting on the rear thighs and feet) cannot be reached quasi-statically: the front
//! legs lose the ground near 30° of pitch while the centre of mass is still ahead of the rear
//! support, so the trunk must be thrown. A throw within the motors' torque limits is a narrow
//! target, and we find it by search rather than by hand:
//! * **parameters** ([`PARAMETERS`]): three keyframes of the commander's stand-up —
//!   *crouch* (rear legs fold, front legs take the weight), *push* (the front legs throw the
//!   trunk up and back), *catch* (rear legs to the seat, front legs reach) — with their
//!   durations and the stiffness of the leg joints;
//! * **rollout** ([`rollout`]): the robot stands on the PD stand, then the real
//!   [`BimanualCommander`] runs the candidate (the same code the mission loop runs), through
//!   the arm unfold, and holds the seat for a second;
//! * **cost**: squared distance of the final pitch from the seat's (1.75 rad) plus angular
//!   speed, a shaping term for pitch reached, and penalties for a trunk contact, a roll, a
//!   pitch past the seat or below level, and each second with no contact at all (a jump);
//! * **robustness**: each candidate is scored on [`robustness_cases`] (nominal, one control
//!   tick of actuation delay, motor armature), by the mean of its mean and worst cost;
//! * **search**: the cross-entropy method ([`cem`]) from the current plan.
//!
//! The committed plan (`assets/bimanual/transitions.toml`) leaves the ground for about a
//! quarter of a second: the push is a short hop into the seat. A test checks it reaches the
//! seat in every robustness case.

pub mod cem;

use cem::{CemSettings, Scored};
use locoman_commander::bimanual::STANDING_LEG;
use locoman_commander::planners::{LegKeyframe, LegKeyframes};
use locoman_commander::{BimanualCommander, BimanualTransitions, Directive, Progress};

use locoman_model::assets;
use locoman_model::spatial::quat_xyzw_to_matrix;
use locoman_model::Model;
use locoman_robot::{GroundTruthSource, Robot, RobotError};
use locoman_runtime::{GroundTruthState, Runtime, RuntimeConfig, RuntimeError, Scripted};
use locoman_sim::{Scene, SimConfig, SimError, SimRobot};

/// The searched parameters: name and range. Angles in rad, durations in s, `kp` in N·m/rad.
pub const PARAMETERS: [(&str, f64, f64); 14] = [
    ("crouch.duration", 0.3, 1.5),
    ("crouch.rear_thigh", 0.6, 3.5),
    ("crouch.rear_calf", -2.7, -0.9),
    ("crouch.front_thigh", 0.0, 1.5),
    ("crouch.front_calf", -2.6, -0.9),
    ("push.duration", 0.05, 0.6),
    ("push.rear_thigh", 0.0, 3.5),
    ("push.rear_calf", -2.7, -0.9),
    ("push.front_thigh", -0.6, 1.5),
    ("push.front_calf", -2.6, -0.9),
    ("catch.duration", 0.2, 1.2),
    ("catch.front_thigh", 0.0, 2.0),
    ("catch.front_calf", -2.7, -0.9),
    ("kp", 100.0, 400.0),
];

/// Damping of the leg joints during the stand-up, N·m·s/rad (the reference's stand-up value).
pub const STAND_UP_KD: f64 = 2.0;
/// The seat's trunk pitch the cost aims at, rad (nose up).
pub const SEAT_PITCH: f64 = 1.75;
/// Time on the PD stand before the stand-up starts, s.
pub const STAND_S: f64 = 0.3;
/// Time held in the seat after the arm unfold, s.
pub const HOLD_S: f64 = 1.0;

/// Why planning or a rollout could not run.
#[derive(Debug, thiserror::Error)]
pub enum PlanError {
    /// The simulator failed.
    #[error("simulator: {0}")]
    Sim(#[from] SimError),
    /// The robot backend refused a command.
    #[error("robot: {0}")]
    Robot(#[from] RobotError),
    /// The runtime stopped.
    #[error("runtime: {0}")]
    Runtime(#[from] RuntimeError),
    /// The model cannot do the bimanual mode.
    #[error("the model has no bimanual stand-up (legs, arms or grippers missing)")]
    NoBimanual,
    /// The plan to start from is not of the searched shape.
    #[error("the stand-up must have exactly 3 keyframes with the catch's rear legs at the seat")]
    Shape,
}

/// The stand-up keyframes for parameters `x` (see [`PARAMETERS`]), rear legs caught at `seat_rear`.
pub fn keyframes_of(x: &[f64], seat_rear: [f64; 2]) -> LegKeyframes {
    LegKeyframes {
        kp: x[13],
        kd: STAND_UP_KD,
        keyframes: vec![
            LegKeyframe {
                duration: x[0],
                front: [x[3], x[4]],
                rear: [x[1], x[2]],
            },
            LegKeyframe {
                duration: x[5],
                front: [x[8], x[9]],
                rear: [x[6], x[7]],
            },
            LegKeyframe {
                duration: x[10],
                front: [x[11], x[12]],
                rear: seat_rear,
            },
        ],
    }
}

/// The parameters of stand-up keyframes of the searched shape.
pub fn parameters_of(k: &LegKeyframes) -> Result<Vec<f64>, PlanError> {
    let [c, p, h] = k.keyframes.as_slice() else {
        return Err(PlanError::Shape);
    };
    Ok(vec![
        c.duration, c.rear[0], c.rear[1], c.front[0], c.front[1], p.duration, p.rear[0], p.rear[1],
        p.front[0], p.front[1], h.duration, h.front[0], h.front[1], k.kp,
    ])
}

/// The middle of every parameter's range (a search from nothing starts here).
pub fn middle() -> Vec<f64> {
    PARAMETERS
        .iter()
        .map(|(_, lo, hi)| 0.5 * (lo + hi))
        .collect()
}

/// What one simulated stand-up did.
#[derive(Debug, Clone, PartialEq)]
pub struct RolloutOutcome {
    /// The cost (see the module docs; lower is better).
    pub cost: f64,
    /// The commander found the trunk seated at the end of the stand-up.
    pub seated: bool,
    /// Time with no contact at all, s.
    pub flight_s: f64,
    /// Highest and final trunk pitch, rad (nose up, unwrapped from the start).
    pub max_pitch: f64,
    /// Final trunk pitch, rad.
    pub final_pitch: f64,
    /// The trunk touched something.
    pub trunk_contact: bool,
    /// With the sit-down simulated after the seat: it ended on four feet, level (tilt below
    /// 0.1 rad) with every foot carrying weight (`None` when not simulated).
    pub back_on_feet: Option<bool>,
}

/// The simulator settings each candidate is scored on: `base`, one control tick of actuation
/// delay, and the real robot's actuators and latencies ([`SimConfig::realistic`]: the Go1
/// motors' torque–speed curve, friction and rotor inertia).
pub fn robustness_cases(base: &SimConfig) -> Vec<(&'static str, SimConfig)> {
    let mut delayed = base.clone();
    delayed.actuation_delay = base.control_dt;
    vec![
        ("nominal", base.clone()),
        ("one-tick delay", delayed),
        ("realistic", base.clone().realistic()),
    ]
}

/// Simulates the stand-up of `transitions` on `robot` from the standing pose with the base at
/// `initial_height` (m; see the module docs), and with `sit_down` the sit-down after the seat.
pub fn rollout(
    robot: &mut SimRobot,
    model: &Model,
    transitions: &BimanualTransitions,
    initial_height: f64,
    sit_down: bool,
) -> Result<RolloutOutcome, PlanError> {
    let q0 = assets::standing_configuration(model, initial_height);
    robot.reset(&q0)?;
    let dt = robot.control_dt();
    // The runtime, on the true state, holds the PD stand for STAND_S, then runs the joint
    // targets this loop hands it from the bimanual commander.
    let mut runtime = Runtime::with_state_source(
        model,
        RuntimeConfig {
            settle_s: STAND_S,
            friction_compensation: crate::friction_compensation(robot.config().actuators.model),
            ..RuntimeConfig::standing_at(initial_height)
        },
        Box::new(GroundTruthState::new(model)),
    )?;
    let mut script = Scripted::default();
    for _ in 0..(STAND_S / dt).round() as usize {
        runtime.tick(robot, &mut script)?;
    }
    let mut commander =
        BimanualCommander::new(model, transitions.clone()).ok_or(PlanError::NoBimanual)?;
    commander.start_stand_up(&robot.ground_truth().q);
    let seat = &transitions.seat;
    let limit = transitions.stand_up.duration() + seat.settle_s + seat.unfold_s + 2.0;
    let (mut pitch, mut max_pitch, mut min_pitch) = (0.0f64, 0.0f64, 0.0f64);
    let (mut flight_s, mut roll, mut trunk_contact) = (0.0, 0.0f64, false);
    let mut seated_at: Option<f64> = None;
    let mut seated = false;
    let mut t = 0.0;
    while t < limit {
        let q = robot.ground_truth().q.clone();
        let directive = match seated_at {
            Some(_) => commander.seated(dt, |_, _, _, _| {}),
            None => {
                let (d, progress) = commander.tick(&q, dt);
                match progress {
                    Progress::Seated => {
                        seated = true;
                        seated_at = Some(t);
                    }
                    Progress::Failed => break,
                    Progress::Running | Progress::Down => {}
                }
                d
            }
        };
        let joints = match &directive {
            Directive::Joints(j) => j,
            Directive::Seated(s) => &s.hold,
            Directive::WholeBody(_) => break,
        };
        script.next = Some(Directive::Joints(joints.clone()));
        runtime.tick(robot, &mut script)?;
        t += dt;
        let g = robot.ground_truth();
        let r = quat_xyzw_to_matrix(g.q[3], g.q[4], g.q[5], g.q[6]);
        let raw = r[(2, 0)].atan2(r[(0, 0)]);
        pitch += locoman_model::spatial::wrap_angle(raw - pitch);
        max_pitch = max_pitch.max(pitch);
        min_pitch = min_pitch.min(pitch);
        roll = roll.max(r[(2, 1)].abs());
        if g.contacts.is_empty() {
            flight_s += dt;
        }
        trunk_contact |= g.touching("trunk");
        if seated_at.is_some_and(|s| t - s >= HOLD_S) {
            break;
        }
    }
    let g = robot.ground_truth().clone();
    let back_on_feet = if sit_down && seated {
        commander.start_sit_down(&g.q);
        let mut down = false;
        let mut elapsed = 0.0;
        while elapsed < transitions.sit_down.duration() + 1.0 {
            let q = robot.ground_truth().q.clone();
            // After the sit-down the commander holds the standing angles.
            let (directive, progress) = commander.tick(&q, dt);
            down |= progress == Progress::Down;
            let Directive::Joints(_) = &directive else {
                break;
            };
            script.next = Some(directive);
            runtime.tick(robot, &mut script)?;
            elapsed += dt;
            trunk_contact |= robot.ground_truth().touching("trunk");
        }
        let end = robot.ground_truth();
        let r = quat_xyzw_to_matrix(end.q[3], end.q[4], end.q[5], end.q[6]);
        Some(
            down && locoman_model::spatial::tilt(&r) < 0.1
                && end.foot_forces.iter().all(|f| *f > 5.0),
        )
    } else {
        None
    };
    let spin: f64 = g.v[3..6].iter().map(|w| w * w).sum();
    let mut cost = (pitch - SEAT_PITCH).powi(2)
        + 0.05 * spin
        + 0.5 * (SEAT_PITCH - max_pitch.min(SEAT_PITCH))
        + 3.0 * roll
        + flight_s;
    if trunk_contact {
        cost += 1.0;
    }
    if min_pitch < -0.15 || max_pitch > SEAT_PITCH + 0.55 {
        cost += 5.0;
    }
    if !seated {
        cost += 1.0;
    }
    Ok(RolloutOutcome {
        cost,
        seated,
        flight_s,
        max_pitch,
        final_pitch: pitch,
        trunk_contact,
        back_on_feet,
    })
}

/// Rolls `transitions` out in every robustness case of `scene` (flat ground): the stand-up, a
/// second in the seat, and the sit-down.
pub fn verify(
    model: &Model,
    transitions: &BimanualTransitions,
    scene: &Scene,
) -> Result<Vec<(&'static str, RolloutOutcome)>, PlanError> {
    robustness_cases(&scene.sim)
        .into_iter()
        .map(|(name, config)| {
            let height = config.initial_height;
            let mut robot = SimRobot::new(model, config, scene)?;
            Ok((name, rollout(&mut robot, model, transitions, height, true)?))
        })
        .collect()
}

/// A candidate's score over the robustness cases: the mean of its mean and worst cost (a
/// failed simulation costs 100).
fn robust_cost(outcomes: &[Result<RolloutOutcome, PlanError>]) -> f64 {
    let costs: Vec<f64> = outcomes
        .iter()
        .map(|o| o.as_ref().map_or(100.0, |o| o.cost))
        .collect();
    let worst = costs.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    let mean = costs.iter().sum::<f64>() / costs.len().max(1) as f64;
    0.5 * (worst + mean)
}

/// Searches stand-up keyframes from those of `start` (seat and sit-down kept) on `scene`
/// with `threads` simulator threads; `progress` hears each generation's best. Returns the
/// best transitions and their score.
pub fn plan(
    model: &Model,
    start: &BimanualTransitions,
    scene: &Scene,
    settings: &CemSettings,
    threads: usize,
    mut progress: impl FnMut(usize, &Scored),
) -> Result<(BimanualTransitions, Scored), PlanError> {
    let x0 = parameters_of(&start.stand_up)?;
    let lower: Vec<f64> = PARAMETERS.iter().map(|p| p.1).collect();
    let upper: Vec<f64> = PARAMETERS.iter().map(|p| p.2).collect();
    let x0: Vec<f64> = x0
        .iter()
        .zip(lower.iter().zip(&upper))
        .map(|(x, (lo, hi))| x.clamp(*lo, *hi))
        .collect();
    let cases = robustness_cases(&scene.sim);
    let with = |x: &[f64]| {
        let mut t = start.clone();
        t.stand_up = keyframes_of(x, start.seat.rear);
        t
    };
    let threads = threads.max(1);
    let evaluate = |candidates: &[Vec<f64>]| -> Vec<f64> {
        let chunk = candidates.len().div_ceil(threads).max(1);
        std::thread::scope(|s| {
            let workers: Vec<_> = candidates
                .chunks(chunk)
                .map(|part| {
                    let cases = &cases;
                    let with = &with;
                    s.spawn(move || {
                        let robots: Result<Vec<(SimRobot, f64)>, SimError> = cases
                            .iter()
                            .map(|(_, c)| {
                                Ok((SimRobot::new(model, c.clone(), scene)?, c.initial_height))
                            })
                            .collect();
                        let Ok(mut robots) = robots else {
                            return vec![100.0; part.len()];
                        };
                        part.iter()
                            .map(|x| {
                                let t = with(x);
                                let outcomes: Vec<_> = robots
                                    .iter_mut()
                                    .map(|(robot, h)| rollout(robot, model, &t, *h, false))
                                    .collect();
                                robust_cost(&outcomes)
                            })
                            .collect::<Vec<f64>>()
                    })
                })
                .collect();
            workers
                .into_iter()
                .flat_map(|w| w.join().unwrap_or_else(|_| vec![100.0; chunk]))
                .collect()
        })
    };
    let best = cem::minimise(&x0, &lower, &upper, settings, evaluate, &mut progress);
    Ok((with(&best.x), best))
}

/// The transitions as the TOML file the commander embeds, with a header saying how they were
/// made (`how`, one line) and each stand-up keyframe's phase named.
pub fn to_toml(t: &BimanualTransitions, how: &str) -> String {
    let body = toml::to_string(t).unwrap_or_default();
    let mut phases = [
        "crouch: the rear legs fold, the front legs take the weight",
        "push: the front legs throw the trunk up and back",
        "catch: the rear legs go to the seat, the front legs reach",
    ]
    .into_iter();
    let mut out = String::new();
    for line in body.lines() {
        if line == "[[stand_up.keyframe]]" {
            if let Some(p) = phases.next() {
                out.push_str(&format!("# {p}\n"));
            }
        }
        out.push_str(line);
        out.push('\n');
    }
    format!(
        "# LocoMan's bimanual stand-up, seat and sit-down, read by locoman_commander::bimanual:\n\
         # leg keyframes (rad, s), each reached at the end of its `duration` along a smoothstep\n\
         # from the previous one; `front` and `rear` are (thigh, calf) of both legs of the pair,\n\
         # hips at 0 (standing: {STANDING_LEG:?}).\n\
         #\n\
         # stand_up: {how}\n\
         # seat and sit_down: designed by hand (docs/commander.md).\n\n{out}"
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn parameters_and_keyframes_round_trip() {
        let model = assets::locoman();
        let t = BimanualTransitions::embedded(&model).unwrap();
        let x = parameters_of(&t.stand_up).unwrap();
        assert_eq!(keyframes_of(&x, t.seat.rear), t.stand_up);
        for (value, (name, lo, hi)) in x.iter().zip(PARAMETERS) {
            assert!(
                (lo..=hi).contains(value),
                "{name} = {value} outside [{lo}, {hi}]"
            );
        }
    }

    #[test]
    fn the_written_file_reads_back_the_same() {
        let model = assets::locoman();
        let t = BimanualTransitions::embedded(&model).unwrap();
        let text = to_toml(&t, "tested");
        assert_eq!(BimanualTransitions::from_toml(&text, &model).unwrap(), t);
    }
}
