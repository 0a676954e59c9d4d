//! The robustness sweep (`locoman robustness`): every mode of the commander under each fault of
//! [`locoman_sim::faults`] (and the floor's friction and the actuation delay), from each
//! direction, over noise seeds, in MuJoCo through the runtime. Each case reports whether the
//! robot survived, its worst tilt, how long it took to recover and how far its tracking was off
//! during the fault; [`summarise`] folds the cases into one row per mode and fault, against the
//! goals of issue #15.
//!
//! A case: the `flat` scene (Go1-like sensor noise, seeded), the mode entered by a mission, the
//! fault at [`Mode::fault_at`] s of mission time, the run [`AFTER_FAULT_S`] longer. Survival: no
//! fall (base above 0.15 m, tilt under 0.5 rad; seated: the trunk off the floor, tilt under
//! 2 rad), no trunk, hip or thigh on the floor, and no controlled sit-down. A knee (calf) that
//! touches the floor is a stumble: counted, not a fall. Recovery is timed for the faults that
//! end (pushes, IMU dropouts); a standing condition (friction, masses, latency) has none.

use locoman_commander::Mission;
use locoman_model::assets;
use locoman_model::spatial::{quat_xyzw_to_matrix, tilt};
use locoman_robot::{GroundTruthSource, Robot};
use locoman_runtime::SETTLE_S;
use locoman_runtime::{MissionOperator, Runtime};
use locoman_sim::{Fault, Scene, SimRobot};
use serde::Serialize;

/// How long a case runs after its fault starts, s.
pub const AFTER_FAULT_S: f64 = 3.0;

/// A mode of the sweep.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Mode {
    /// Four feet down.
    Stance,
    /// Trotting at 0.3 m/s forward.
    Trot,
    /// The right gripper manipulating, the right front leg lifted.
    SingleGripper,
    /// The right front foot lifted.
    SingleFoot,
    /// Trotting at 0.15 m/s with the right gripper's orientation held.
    LocoManipulation,
    /// Seated on the rear legs, both grippers out.
    Bimanual,
}

impl Mode {
    /// Every mode.
    pub const ALL: [Mode; 6] = [
        Mode::Stance,
        Mode::Trot,
        Mode::SingleGripper,
        Mode::SingleFoot,
        Mode::LocoManipulation,
        Mode::Bimanual,
    ];

    /// The name in tables and on the command line.
    pub fn name(self) -> &'static str {
        match self {
            Mode::Stance => "stance",
            Mode::Trot => "trot 0.3 m/s",
            Mode::SingleGripper => "single gripper",
            Mode::SingleFoot => "single foot",
            Mode::LocoManipulation => "loco-manipulation",
            Mode::Bimanual => "bimanual seated",
        }
    }

    /// The mission that enters the mode (times after the settle).
    fn mission(self) -> &'static str {
        match self {
            Mode::Stance => "",
            Mode::Trot => {
                "[[step]]\nat = 0.0\nrequest = \"locomotion\"\n\n[[step]]\nat = 0.5\nvelocity = { vx = 0.3 }\n"
            }
            Mode::SingleGripper => "[[step]]\nat = 0.0\nrequest = \"single_gripper_right\"\n",
            Mode::SingleFoot => "[[step]]\nat = 0.0\nrequest = \"single_foot_right\"\n",
            Mode::LocoManipulation => {
                "[[step]]\nat = 0.0\nrequest = \"loco_manipulation\"\n\n[[step]]\nat = 2.5\nvelocity = { vx = 0.15 }\n"
            }
            Mode::Bimanual => "[[step]]\nat = 0.0\nrequest = \"bimanual\"\n",
        }
    }

    /// When the fault starts, s of mission time: once the mode is entered and settled.
    pub fn fault_at(self) -> f64 {
        match self {
            Mode::Stance => 1.0,
            Mode::Trot => 3.0,
            Mode::SingleGripper => 5.0,
            Mode::SingleFoot => 4.0,
            Mode::LocoManipulation => 5.0,
            Mode::Bimanual => 8.0,
        }
    }

    /// The commanded forward speed, m/s (trotting modes).
    fn speed(self) -> Option<f64> {
        match self {
            Mode::Trot => Some(0.3),
            Mode::LocoManipulation => Some(0.15),
            _ => None,
        }
    }

    fn seated(self) -> bool {
        self == Mode::Bimanual
    }
}

/// A fault of the sweep.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum SweepFault {
    /// A push on the trunk: `impulse` N·s over 0.1 s, horizontally at `heading` rad (0 = the
    /// robot's forward, π/2 = its left).
    Push {
        /// N·s.
        impulse: f64,
        /// rad.
        heading: f64,
    },
    /// The floor's friction.
    Friction(f64),
    /// Every link's mass (and inertia) scaled.
    Mass(f64),
    /// Actuation latency, s.
    Latency(f64),
    /// The IMU frozen for this long, s.
    ImuDropout(f64),
}

impl SweepFault {
    /// The column of the summary (directions folded together).
    pub fn label(&self) -> String {
        match self {
            SweepFault::Push { impulse, .. } => format!("push {impulse} N·s"),
            SweepFault::Friction(mu) => format!("friction {mu}"),
            SweepFault::Mass(s) => format!("mass ×{s}"),
            SweepFault::Latency(d) => format!("latency {} ms", d * 1e3),
            SweepFault::ImuDropout(d) => format!("IMU dropout {} ms", d * 1e3),
        }
    }

    /// The direction of a push, for a case's row.
    pub fn direction(&self) -> Option<&'static str> {
        match self {
            SweepFault::Push { heading, .. } => Some(
                match (heading / std::f64::consts::FRAC_PI_2).round() as i64 {
                    0 => "front",
                    1 => "left",
                    2 | -2 => "back",
                    _ => "right",
                },
            ),
            _ => None,
        }
    }

    /// How long the fault itself lasts, s (0 for a standing condition).
    fn duration(&self) -> f64 {
        match self {
            SweepFault::Push { .. } => 0.1,
            SweepFault::ImuDropout(d) => *d,
            _ => 0.0,
        }
    }

    /// Whether the fault ends (a push, a dropout): only those have a recovery time.
    fn ends(&self) -> bool {
        self.duration() > 0.0
    }
}

/// The faults of issue #15's goals: 5 N·s pushes from four directions, friction 0.3, ±20 % link
/// masses, 10 ms latency, 100 ms IMU dropout.
pub fn standard_faults() -> Vec<SweepFault> {
    let mut f: Vec<SweepFault> = (0..4)
        .map(|k| SweepFault::Push {
            impulse: 5.0,
            heading: k as f64 * std::f64::consts::FRAC_PI_2,
        })
        .collect();
    f.extend([
        SweepFault::Friction(0.3),
        SweepFault::Mass(1.2),
        SweepFault::Mass(0.8),
        SweepFault::Latency(0.01),
        SweepFault::ImuDropout(0.1),
    ]);
    f
}

/// One case of the sweep.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Case {
    /// The mode.
    pub mode: Mode,
    /// The fault.
    pub fault: SweepFault,
    /// The sensor-noise seed.
    pub seed: u64,
}

/// What one case did.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct CaseResult {
    /// The case.
    pub case: Case,
    /// The robot stayed up (see the module docs).
    pub survived: bool,
    /// Why not, if not.
    pub failure: Option<String>,
    /// A knee (calf) touched the floor (a stumble, not a fall).
    pub stumbled: bool,
    /// Largest tilt after the fault started (seated: change from the seat's tilt), rad.
    pub worst_tilt_rad: f64,
    /// From the fault's start until the trunk was still again (|ω| < 0.3 rad/s and the tilt
    /// within 0.05 rad of before, for 0.3 s), s; `None` if it never was.
    pub recovery_s: Option<f64>,
    /// Trotting modes: mean forward-speed error over 2 s from the fault, m/s; others: the
    /// trunk's largest horizontal drift from where it was, m.
    pub tracking_error: f64,
    /// Controller ticks refused.
    pub refused_ticks: usize,
}

/// Why a case could not run.
#[derive(Debug, thiserror::Error)]
pub enum RobustnessError {
    /// The scene or simulator refused the set-up.
    #[error("simulation: {0}")]
    Sim(#[from] locoman_sim::SimError),
    /// The mission did not parse.
    #[error("mission: {0}")]
    Mission(#[from] locoman_commander::MissionError),
    /// The runtime failed.
    #[error("runtime: {0}")]
    Runtime(#[from] locoman_runtime::RuntimeError),
}

/// The scene of a case: `flat` with its noise seeded by `seed`, the fault set up at its time.
pub fn scene_for(case: &Case) -> Result<Scene, RobustnessError> {
    let mut scene = Scene::builtin("flat")?;
    scene.sim.noise.seed = case.seed;
    let at = SETTLE_S + case.mode.fault_at();
    match case.fault {
        SweepFault::Push { impulse, heading } => {
            let d = case.fault.duration();
            let f = impulse / d;
            scene.faults.push(Fault::Push {
                body: "base".into(),
                at,
                duration: d,
                // The robot faces +x at the start and the modes do not turn it.
                force: [f * heading.cos(), f * heading.sin(), 0.0],
            });
        }
        SweepFault::Friction(mu) => scene.floor.friction = mu,
        SweepFault::Mass(s) => scene.faults.push(Fault::Mass {
            scale: s,
            base_com_offset: [0.0; 3],
        }),
        SweepFault::Latency(d) => scene.sim.actuation_delay = d,
        SweepFault::ImuDropout(d) => scene.faults.push(Fault::ImuDropout { at, duration: d }),
    }
    Ok(scene)
}

/// Runs one case.
pub fn run_case(case: &Case) -> Result<CaseResult, RobustnessError> {
    let model = assets::locoman();
    let scene = scene_for(case)?;
    let mission = Mission::from_toml(case.mode.mission())?;
    let mut robot = SimRobot::new(&model, scene.sim.clone(), &scene)?;
    let mut runtime = Runtime::new(&model, crate::runtime_config(&model, &scene))?;
    let mut operator = MissionOperator::new(mission);
    let dt = robot.control_dt();
    let fault_at = SETTLE_S + case.mode.fault_at();
    let end = fault_at + AFTER_FAULT_S;
    let seated = case.mode.seated();
    let (mut failure, mut worst_tilt, mut stumbled) = (None::<String>, 0.0f64, false);
    let timed = case.fault.ends();
    let (mut tilt_before, mut xy_before) = (0.0, [0.0; 2]);
    let (mut still_since, mut recovered) = (None::<f64>, None::<f64>);
    let (mut drift, mut speed_error, mut speed_samples) = (0.0f64, 0.0, 0usize);
    let steps = (end / dt).round() as usize;
    for _ in 0..steps {
        runtime.tick(&mut robot, &mut operator)?;
        let g = robot.ground_truth();
        let t = g.time;
        let r = quat_xyzw_to_matrix(g.q[3], g.q[4], g.q[5], g.q[6]);
        let tl = tilt(&r);
        if t < fault_at {
            (tilt_before, xy_before) = (tl, [g.q[0], g.q[1]]);
        } else {
            worst_tilt = worst_tilt.max(if seated { (tl - tilt_before).abs() } else { tl });
            let w = (g.v[3].powi(2) + g.v[4].powi(2) + g.v[5].powi(2)).sqrt();
            let still = w < 0.3 && (tl - tilt_before).abs() < 0.05;
            if timed && t >= fault_at + case.fault.duration() && recovered.is_none() {
                match (still, still_since) {
                    (true, None) => still_since = Some(t),
                    (true, Some(s)) if t - s >= 0.3 => recovered = Some(s - fault_at),
                    (false, _) => still_since = None,
                    _ => {}
                }
            }
            match case.mode.speed() {
                Some(v) if t < fault_at + 2.0 => {
                    speed_error += (g.v[0] - v).abs();
                    speed_samples += 1;
                }
                Some(_) => {}
                None => {
                    drift = drift.max(
                        ((g.q[0] - xy_before[0]).powi(2) + (g.q[1] - xy_before[1]).powi(2)).sqrt(),
                    );
                }
            }
        }
        let on_floor = |parts: &[&str]| {
            g.contacts.iter().find(|c| {
                c.involves("floor")
                    && c.shapes
                        .iter()
                        .any(|s| parts.iter().any(|p| s.contains(p)) && !s.contains("foot"))
            })
        };
        // Seated, the rear legs rest on the floor by design.
        stumbled |= !seated && on_floor(&["_calf_"]).is_some();
        if failure.is_none() {
            let on_floor = on_floor(&["trunk", "_hip_", "_thigh_"]);
            failure = if seated {
                if g.touching("trunk") {
                    Some(format!("the trunk touched at t = {t:.2} s"))
                } else if tl > 2.0 {
                    Some(format!("tipped over ({tl:.2} rad) at t = {t:.2} s"))
                } else {
                    None
                }
            } else if g.q[2] < 0.15 || tl > 0.5 {
                Some(format!(
                    "fell (base {:.3} m, tilt {tl:.2} rad) at t = {t:.2} s",
                    g.q[2]
                ))
            } else {
                on_floor.map(|c| format!("{} on the floor at t = {t:.2} s", c.shapes.join("/")))
            };
            if failure.is_none() && runtime.sitting_down() {
                failure = Some(format!(
                    "the controller kept refusing: sat down at t = {t:.2} s"
                ));
            }
        }
    }
    Ok(CaseResult {
        case: *case,
        survived: failure.is_none(),
        failure,
        stumbled,
        worst_tilt_rad: worst_tilt,
        recovery_s: recovered,
        tracking_error: match case.mode.speed() {
            Some(_) => speed_error / speed_samples.max(1) as f64,
            None => drift,
        },
        refused_ticks: runtime.refused(),
    })
}

/// Every case of `modes` × `faults` × seeds `1..=seeds`.
pub fn cases(modes: &[Mode], faults: &[SweepFault], seeds: u64) -> Vec<Case> {
    let mut out = Vec::new();
    for &mode in modes {
        for &fault in faults {
            for seed in 1..=seeds {
                out.push(Case { mode, fault, seed });
            }
        }
    }
    out
}

/// Runs `cases` on `threads` threads (at least one), without the runtime's log lines; `done` is
/// called after each with the number finished. Results come back in the order of `cases`.
pub fn run_all(
    cases: &[Case],
    threads: usize,
    done: &(dyn Fn(usize) + Sync),
) -> Vec<Result<CaseResult, RobustnessError>> {
    crate::parallel::map_in_order(cases, threads, done, |_, case| {
        // The runtime's warnings of every case would bury the progress; what went wrong is in
        // each result.
        let _quiet = tracing::subscriber::set_default(tracing::subscriber::NoSubscriber::default());
        run_case(case)
    })
}

/// One row of the summary: a mode under a fault, over its directions and seeds.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct SummaryRow {
    /// The mode.
    pub mode: Mode,
    /// The fault's label.
    pub fault: String,
    /// Cases survived, of all.
    pub survived: usize,
    /// Cases run.
    pub cases: usize,
    /// Cases in which a knee touched the floor.
    pub stumbled: usize,
    /// Worst tilt over the cases, rad.
    pub worst_tilt_rad: f64,
    /// Longest recovery over the cases that recovered, s, and how many never did.
    pub recovery_s: Option<f64>,
    /// Cases that never recovered within the run.
    pub not_recovered: usize,
    /// Largest tracking error (m/s for the trotting modes, m otherwise).
    pub tracking_error: f64,
    /// Whether issue #15 sets this as a goal, and then whether it is met (every case survived).
    pub goal: Option<bool>,
    /// The first failure, for the reader.
    pub first_failure: Option<String>,
}

/// Whether issue #15 sets `mode` under `fault` as a goal: pushes of 5 N·s, ±20 % masses, 10 ms
/// latency and 100 ms IMU dropout in every mode; friction 0.3 for the trot.
pub fn is_goal(mode: Mode, fault: &SweepFault) -> bool {
    match fault {
        SweepFault::Push { impulse, .. } => *impulse <= 5.0,
        SweepFault::Friction(mu) => mode == Mode::Trot && *mu >= 0.3,
        SweepFault::Mass(s) => (0.8..=1.2).contains(s),
        SweepFault::Latency(d) => *d <= 0.01,
        SweepFault::ImuDropout(d) => *d <= 0.1,
    }
}

/// Folds the results into one row per mode and fault label, in the order they first appear.
pub fn summarise(results: &[CaseResult]) -> Vec<SummaryRow> {
    let mut rows: Vec<SummaryRow> = Vec::new();
    for r in results {
        let label = r.case.fault.label();
        let k = match rows
            .iter()
            .position(|row| row.mode == r.case.mode && row.fault == label)
        {
            Some(k) => k,
            None => {
                rows.push(SummaryRow {
                    mode: r.case.mode,
                    fault: label,
                    survived: 0,
                    cases: 0,
                    stumbled: 0,
                    worst_tilt_rad: 0.0,
                    recovery_s: None,
                    not_recovered: 0,
                    tracking_error: 0.0,
                    goal: is_goal(r.case.mode, &r.case.fault).then_some(true),
                    first_failure: None,
                });
                rows.len() - 1
            }
        };
        let row = &mut rows[k];
        row.cases += 1;
        row.survived += usize::from(r.survived);
        row.stumbled += usize::from(r.stumbled);
        let timed = r.case.fault.ends();
        row.worst_tilt_rad = row.worst_tilt_rad.max(r.worst_tilt_rad);
        match r.recovery_s {
            Some(s) => row.recovery_s = Some(row.recovery_s.map_or(s, |x: f64| x.max(s))),
            None if timed => row.not_recovered += 1,
            None => {}
        }
        row.tracking_error = row.tracking_error.max(r.tracking_error);
        if let Some(g) = row.goal.as_mut() {
            *g &= r.survived;
        }
        if row.first_failure.is_none() {
            row.first_failure = r.failure.as_ref().map(|f| {
                let dir = r
                    .case
                    .fault
                    .direction()
                    .map(|d| format!(" ({d})"))
                    .unwrap_or_default();
                format!("seed {}{dir}: {f}", r.case.seed)
            });
        }
    }
    rows
}

/// The summary as a markdown table.
pub fn markdown(rows: &[SummaryRow]) -> String {
    let mut out = String::from(
        "| mode | fault | survived | worst tilt (rad) | recovery (s) | tracking error | goal | first failure |\n|---|---|---|---|---|---|---|---|\n",
    );
    for r in rows {
        let unit = if r.mode.speed().is_some() { "m/s" } else { "m" };
        let recovery = match (r.recovery_s, r.not_recovered) {
            (Some(s), 0) => format!("{s:.2}"),
            (Some(s), n) => format!("{s:.2} ({n} not within {AFTER_FAULT_S} s)"),
            (None, 0) => "–".to_string(),
            (None, _) => format!("not within {AFTER_FAULT_S} s"),
        };
        let stumbles = match r.stumbled {
            0 => String::new(),
            n => format!(" ({n} stumbled)"),
        };
        let goal = match r.goal {
            Some(true) => "met",
            Some(false) => "**missed**",
            None => "–",
        };
        out.push_str(&format!(
            "| {} | {} | {}/{}{stumbles} | {:.3} | {recovery} | {:.3} {unit} | {goal} | {} |\n",
            r.mode.name(),
            r.fault,
            r.survived,
            r.cases,
            r.worst_tilt_rad,
            r.tracking_error,
            r.first_failure.as_deref().unwrap_or("")
        ));
    }
    out
}
