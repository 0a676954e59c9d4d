//! `locoman dynamics`: evaluate every dynamics quantity at given or random states and print
//! one JSON object per state (JSON Lines), for inspecting a model or comparing with another
//! library.
//!
//! Input (stdin, when `--random` is not given): JSON objects `{"q": [...], "v": [...],
//! "a": [...]}` (`v` and `a` default to zeros), one after another or inside arrays. Each output
//! line holds `q, v, a, M, h, g, tau = rnea(q, v, a), ddq = aba(q, v, tau), com, mass` and,
//! for every frame of the model, its world placement, its 6×nv Jacobian and its classical drift
//! `J̇q̇`, both LOCAL_WORLD_ALIGNED (rows linear then angular).

use crate::robot::RobotArgs;
use anyhow::{bail, Context, Result};
use locoman_dynamics::algorithm::{aba, com, crba, frames, kinematics, rnea};
use locoman_dynamics::sampling::random_state;
use locoman_dynamics::{Data, ReferenceFrame};
use locoman_model::{FrameKind, Model};
use nalgebra::DMatrix;
use rand::SeedableRng;
use serde::{Deserialize, Serialize};
use std::io::{Read, Write};

/// Arguments of `locoman dynamics`.
#[derive(clap::Args, Debug)]
pub struct Args {
    #[command(flatten)]
    robot: RobotArgs,
    /// Evaluate N random states instead of reading states from stdin.
    #[arg(long, value_name = "N")]
    random: Option<usize>,
    /// Seed of the random states.
    #[arg(long, default_value_t = 0)]
    seed: u64,
}

/// One state `(q, v, a)`.
type State = (Vec<f64>, Vec<f64>, Vec<f64>);

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct StateIn {
    q: Vec<f64>,
    #[serde(default)]
    v: Option<Vec<f64>>,
    #[serde(default)]
    a: Option<Vec<f64>>,
}

#[derive(Serialize)]
struct FrameOut<'a> {
    name: &'a str,
    kind: &'static str,
    position: [f64; 3],
    rotation: [[f64; 3]; 3],
    jacobian: Vec<Vec<f64>>,
    jdot_qdot: [f64; 6],
}

#[derive(Serialize)]
struct StateOut<'a> {
    q: &'a [f64],
    v: &'a [f64],
    a: &'a [f64],
    #[serde(rename = "M")]
    mass_matrix: Vec<Vec<f64>>,
    h: Vec<f64>,
    g: Vec<f64>,
    tau: Vec<f64>,
    /// `null` when the mass matrix is singular (see `warning`).
    ddq: Option<Vec<f64>>,
    #[serde(skip_serializing_if = "Option::is_none")]
    warning: Option<String>,
    com: [f64; 3],
    mass: f64,
    frames: Vec<FrameOut<'a>>,
}

fn rows(m: &DMatrix<f64>) -> Vec<Vec<f64>> {
    (0..m.nrows())
        .map(|r| m.row(r).iter().copied().collect())
        .collect()
}

/// Evaluates one state.
fn evaluate<'a>(
    model: &'a Model,
    data: &mut Data,
    q: &'a [f64],
    v: &'a [f64],
    a: &'a [f64],
) -> Result<StateOut<'a>> {
    let mass_matrix = rows(crba::crba(model, data, q)?);
    let h = rnea::nonlinear_effects(model, data, q, v)?
        .as_slice()
        .to_vec();
    let g = rnea::gravity(model, data, q)?.as_slice().to_vec();
    let tau = rnea::rnea(model, data, q, v, a)?.as_slice().to_vec();
    let (ddq, warning) = match aba::aba(model, data, q, v, &tau) {
        Ok(ddq) => (Some(ddq.as_slice().to_vec()), None),
        Err(e @ locoman_dynamics::DynamicsError::NotPositiveDefinite { .. }) => {
            tracing::warn!("forward dynamics undefined: {e}");
            (None, Some(format!("ddq undefined: {e}")))
        }
        Err(e) => return Err(e.into()),
    };
    let c = com::center_of_mass(model, data, q)?;
    let zero = vec![0.0; model.nv];
    kinematics::forward_kinematics_acceleration(model, data, q, v, &zero)?;
    kinematics::update_frame_placements(model, data);
    let mut jac = DMatrix::zeros(6, model.nv);
    let mut frames_out = Vec::with_capacity(model.frames.len());
    for (f, frame) in model.frames.iter().enumerate() {
        let o_m_f = data.o_m_f[f];
        frames::frame_jacobian(model, data, f, ReferenceFrame::LocalWorldAligned, &mut jac)?;
        let drift = frames::frame_classical_acceleration(
            model,
            data,
            f,
            ReferenceFrame::LocalWorldAligned,
        )?;
        let r = o_m_f.rotation;
        frames_out.push(FrameOut {
            name: &frame.name,
            kind: match frame.kind {
                FrameKind::Body => "body",
                FrameKind::Joint => "joint",
                FrameKind::FixedJoint => "fixed_joint",
            },
            position: [
                o_m_f.translation.x,
                o_m_f.translation.y,
                o_m_f.translation.z,
            ],
            rotation: [
                [r[(0, 0)], r[(0, 1)], r[(0, 2)]],
                [r[(1, 0)], r[(1, 1)], r[(1, 2)]],
                [r[(2, 0)], r[(2, 1)], r[(2, 2)]],
            ],
            jacobian: rows(&jac),
            jdot_qdot: drift.to_vector().into(),
        });
    }
    Ok(StateOut {
        q,
        v,
        a,
        mass_matrix,
        h,
        g,
        tau,
        ddq,
        warning,
        com: [c.x, c.y, c.z],
        mass: data.mass,
        frames: frames_out,
    })
}

/// The states given on `input` (JSON values, objects or arrays of them), one at a time as
/// they are parsed: a long stream is never held whole.
fn read_states<'m>(
    input: impl Read + 'm,
    model: &'m Model,
) -> impl Iterator<Item = Result<State>> + 'm {
    let mut n = 0usize;
    serde_json::Deserializer::from_reader(input)
        .into_iter::<serde_json::Value>()
        .enumerate()
        .flat_map(move |(k, value)| -> Vec<Result<serde_json::Value>> {
            match value {
                Ok(serde_json::Value::Array(items)) => items.into_iter().map(Ok).collect(),
                Ok(other) => vec![Ok(other)],
                Err(e) => vec![Err(anyhow::Error::new(e)
                    .context(format!("stdin: JSON value {} is malformed", k + 1)))],
            }
        })
        .map(move |item| {
            let k = n;
            n += 1;
            let s: StateIn = serde_json::from_value(item?).with_context(|| {
                format!(
                    "state {k}: expected {{\"q\": [...], \"v\": [...], \"a\": [...]}} with numbers"
                )
            })?;
            let v = s.v.unwrap_or_else(|| vec![0.0; model.nv]);
            let a = s.a.unwrap_or_else(|| vec![0.0; model.nv]);
            Ok((s.q, v, a))
        })
}

/// The first non-finite number of an evaluated state, by quantity name.
fn non_finite(r: &StateOut) -> Option<&'static str> {
    let bad = |v: &[f64]| v.iter().any(|x| !x.is_finite());
    let quantities: [(&str, bool); 6] = [
        ("M", r.mass_matrix.iter().any(|row| bad(row))),
        ("h", bad(&r.h)),
        ("g", bad(&r.g)),
        ("tau", bad(&r.tau)),
        ("ddq", r.ddq.as_deref().is_some_and(bad)),
        ("com", bad(&r.com)),
    ];
    let frames = r
        .frames
        .iter()
        .any(|f| bad(&f.position) || bad(&f.jdot_qdot) || f.jacobian.iter().any(|row| bad(row)));
    quantities
        .into_iter()
        .find(|(_, b)| *b)
        .map(|(name, _)| name)
        .or(frames.then_some("a frame's placement, Jacobian or drift"))
}

/// Runs the subcommand.
pub fn run(args: Args) -> Result<()> {
    let model = args.robot.load()?;
    let stdin = std::io::stdin();
    let states: Box<dyn Iterator<Item = Result<State>>> = match args.random {
        Some(n) => {
            let mut rng = rand::rngs::Xoshiro256PlusPlus::seed_from_u64(args.seed);
            let model = &model;
            Box::new((0..n).map(move |_| Ok(random_state(model, &mut rng))))
        }
        None => Box::new(read_states(stdin.lock(), &model)),
    };
    let mut data = Data::new(&model);
    let stdout = std::io::stdout();
    let mut out = std::io::BufWriter::new(stdout.lock());
    let mut count = 0usize;
    for (k, state) in states.enumerate() {
        let (q, v, a) = state?;
        if let Some(x) = q.iter().chain(&v).chain(&a).find(|x| !x.is_finite()) {
            bail!("state {k}: {x} in q, v or a: every value must be finite");
        }
        let report =
            evaluate(&model, &mut data, &q, &v, &a).with_context(|| format!("state {k}"))?;
        if let Some(what) = non_finite(&report) {
            bail!(
                "state {k}: {what} is not finite at this state (values too large for \
                 floating point, e.g. a base position of 1e155 m)"
            );
        }
        serde_json::to_writer(&mut out, &report)?;
        out.write_all(b"\n")?;
        // Each state's line goes out as it is done: a long run shows its first lines at once.
        out.flush()?;
        count += 1;
    }
    if count == 0 && args.random.is_none() {
        bail!("no state on stdin: give JSON objects {{\"q\": [...], \"v\": [...], \"a\": [...]}} or use --random N");
    }
    out.flush()?;
    Ok(())
}
