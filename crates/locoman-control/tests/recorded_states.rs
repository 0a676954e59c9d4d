//! The controller's results pinned on recorded states: 142 ticks of the `tour` mission (stance,
//! trot, single foot, single gripper, loco-manipulation and the switches between them), each
//! also with its torso target pushed by up to 15 cm (joints at their limits, and safety
//! refusals), and two feet with two grippers on the stance states
//! (`tests/data/wbc/recorded_states.json`, written by
//! `crates/locoman-runtime/examples/record_wbc_states.rs` with the controller as it was before
//! its tick was split into stages and made cheaper). Every output vector (joint targets, torques,
//! `q̈`, contact forces) must match within 1e-9 of its largest entry (at least 1), and a refused
//! tick must be refused for the same joint and quantity.

use locoman_control::wbic::{
    Gains, OrientationTarget, PointTarget, SafetyLimits, TaskGains, WbcCommand, WbcConfig,
    WholeBodyController,
};
use locoman_model::spatial::{Mat3, Vec3};
use serde_json::Value;

const TOLERANCE: f64 = 1e-9;

fn numbers(v: &Value) -> Vec<f64> {
    v.as_array()
        .expect("an array")
        .iter()
        .map(|x| x.as_f64().expect("a number"))
        .collect()
}

fn point(v: &Value) -> PointTarget {
    let x = numbers(v);
    PointTarget {
        position: Vec3::new(x[0], x[1], x[2]),
        velocity: Vec3::new(x[3], x[4], x[5]),
        acceleration: Vec3::new(x[6], x[7], x[8]),
    }
}

fn orientation(v: &Value) -> OrientationTarget {
    let x = numbers(v);
    OrientationTarget {
        rotation: Mat3::from_row_slice(&x[..9]),
        angular_velocity: Vec3::new(x[9], x[10], x[11]),
        angular_acceleration: Vec3::new(x[12], x[13], x[14]),
    }
}

fn command(v: &Value) -> WbcCommand {
    let gains: Vec<Gains> = v["gains"]
        .as_array()
        .unwrap()
        .iter()
        .map(|g| {
            let g = numbers(g);
            Gains { kp: g[0], kd: g[1] }
        })
        .collect();
    let limits = numbers(&v["limits"]);
    let flags = |key: &str| -> [bool; 4] {
        let a = v[key].as_array().unwrap();
        std::array::from_fn(|k| a[k].as_bool().unwrap())
    };
    let optional_points = |key: &str| -> Vec<Option<PointTarget>> {
        v[key]
            .as_array()
            .unwrap()
            .iter()
            .map(|t| (!t.is_null()).then(|| point(t)))
            .collect()
    };
    let feet = optional_points("swing_feet");
    let grippers = optional_points("gripper_positions");
    let arms = v["gripper_orientations"].as_array().unwrap();
    WbcCommand {
        torso_position: point(&v["torso_position"]),
        torso_orientation: orientation(&v["torso_orientation"]),
        contacts: flags("contacts"),
        swing_feet: [feet[0], feet[1], feet[2], feet[3]],
        gripper_positions: [grippers[0], grippers[1]],
        gripper_orientations: [orientation(&arms[0]), orientation(&arms[1])],
        gains: TaskGains {
            torso_position: gains[0],
            torso_orientation: gains[1],
            foot_position: gains[2],
            gripper_position: gains[3],
            gripper_orientation: gains[4],
        },
        limits: SafetyLimits {
            max_delta_q: limits[0],
            max_dq: limits[1],
            max_ddq: limits[2],
        },
        torso_tasks: v["torso_tasks"].as_bool().unwrap(),
    }
}

/// "safety: joint `X` |Δq| = …": the part before the value.
fn refusal_kind(message: &str) -> &str {
    message.split(" = ").next().unwrap_or(message)
}

#[test]
fn the_controller_reproduces_its_recorded_outputs() {
    let path = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../../tests/data/wbc/recorded_states.json"
    );
    let doc: Value = serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap();
    let model = locoman_model::assets::locoman();
    let config = WbcConfig {
        joint_armature: numbers(&doc["joint_armature"]),
        ..WbcConfig::default()
    };
    let mut wbc = WholeBodyController::new(&model, config).unwrap();
    let cases = doc["cases"].as_array().unwrap();
    assert!(cases.len() > 100, "{} cases", cases.len());
    let (mut worst, mut refused) = (0.0f64, 0usize);
    for (k, case) in cases.iter().enumerate() {
        let label = case["label"].as_str().unwrap();
        let (q, v) = (numbers(&case["q"]), numbers(&case["v"]));
        let cmd = command(&case["command"]);
        let expected = &case["result"];
        match (wbc.compute(&q, &v, &cmd), expected.get("error")) {
            (Ok(out), None) => {
                let contact_forces: Vec<f64> = out
                    .contact_forces
                    .iter()
                    .flat_map(|f| [f.x, f.y, f.z])
                    .collect();
                for (name, got) in [
                    ("q_des", &out.q_des),
                    ("dq_des", &out.dq_des),
                    ("tau_ff", &out.tau_ff),
                    ("ddq", &out.ddq),
                    ("contact_forces", &contact_forces),
                ] {
                    let want = numbers(&expected[name]);
                    assert_eq!(got.len(), want.len(), "case {k} ({label}): {name} length");
                    // Relative to the vector's largest entry (at least 1): the forces' tangential
                    // parts of a few mN are compared at the scale of the normal ones.
                    let scale = want.iter().fold(1.0f64, |m, w| m.max(w.abs()));
                    for (i, (g, w)) in got.iter().zip(&want).enumerate() {
                        let error = (g - w).abs() / scale;
                        worst = worst.max(error);
                        assert!(
                            error <= TOLERANCE,
                            "case {k} ({label}): {name}[{i}] = {g}, recorded {w}"
                        );
                    }
                }
            }
            (Err(e), Some(want)) => {
                refused += 1;
                let want = want.as_str().unwrap();
                assert_eq!(
                    refusal_kind(&e.to_string()),
                    refusal_kind(want),
                    "case {k} ({label})"
                );
            }
            (got, want) => panic!("case {k} ({label}): got {got:?}, recorded {want:?}"),
        }
    }
    assert!(refused > 0, "the recording has refused ticks");
    eprintln!(
        "{} cases ({refused} refused) within {worst:.1e} of the recording",
        cases.len()
    );
}
