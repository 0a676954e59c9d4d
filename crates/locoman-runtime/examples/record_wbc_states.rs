//! Records whole-body controller states and outputs, to pin the controller's results while its
//! implementation changes (`crates/locoman-control/tests/recorded_states.rs` checks them).
//!
//! The states come from the built-in `tour` mission on LocoMan in the flat scene (every mode
//! that runs the WBIC: stance, trot, single foot, single gripper, loco-manipulation): every
//! `--every`-th whole-body tick, the state and command the runtime gave the controller. Each is
//! also recorded with its torso target moved by up to ±15 cm (pushing joints onto their limits
//! and some ticks into a safety refusal), and the two-feet-two-grippers command is added on the
//! stance states. Outputs are those of the controller of the commit that ran this.
//!
//! ```text
//! cargo run --release -p locoman-runtime --example record_wbc_states -- tests/data/wbc/recorded_states.json
//! ```

use locoman_control::wbic::{
    OrientationTarget, PointTarget, WbcCommand, WbcConfig, WholeBodyController,
};
use locoman_runtime::testkit::MissionRig;
use serde_json::{json, Value};

fn point(p: &PointTarget) -> Value {
    json!([
        p.position.as_slice(),
        p.velocity.as_slice(),
        p.acceleration.as_slice()
    ]
    .concat())
}

fn orientation(o: &OrientationTarget) -> Value {
    // The rotation row by row.
    let r: Vec<f64> = (0..9).map(|k| o.rotation[(k / 3, k % 3)]).collect();
    json!([
        r.as_slice(),
        o.angular_velocity.as_slice(),
        o.angular_acceleration.as_slice()
    ]
    .concat())
}

fn command(c: &WbcCommand) -> Value {
    let g = &c.gains;
    let gains: Vec<[f64; 2]> = [
        g.torso_position,
        g.torso_orientation,
        g.foot_position,
        g.gripper_position,
        g.gripper_orientation,
    ]
    .iter()
    .map(|g| [g.kp, g.kd])
    .collect();
    let limits = [c.limits.max_delta_q, c.limits.max_dq, c.limits.max_ddq];
    json!({
        "torso_position": point(&c.torso_position),
        "torso_orientation": orientation(&c.torso_orientation),
        "contacts": c.contacts,
        "swing_feet": c.swing_feet.iter().map(|t| t.as_ref().map(point)).collect::<Vec<_>>(),
        "gripper_positions": c.gripper_positions.iter().map(|t| t.as_ref().map(point)).collect::<Vec<_>>(),
        "gripper_orientations": c.gripper_orientations.iter().map(orientation).collect::<Vec<_>>(),
        "gains": gains,
        "limits": limits,
        "torso_tasks": c.torso_tasks,
    })
}

fn case(wbc: &mut WholeBodyController, label: &str, q: &[f64], v: &[f64], c: &WbcCommand) -> Value {
    let result = match wbc.compute(q, v, c) {
        Ok(o) => json!({
            "q_des": o.q_des, "dq_des": o.dq_des, "tau_ff": o.tau_ff, "ddq": o.ddq,
            "contact_forces": o.contact_forces.iter().flat_map(|f| [f.x, f.y, f.z]).collect::<Vec<_>>(),
        }),
        Err(e) => json!({ "error": e.to_string() }),
    };
    json!({ "label": label, "q": q, "v": v, "command": command(c), "result": result })
}

/// A small deterministic generator (the example needs no `rand`).
struct Lcg(u64);
impl Lcg {
    fn uniform(&mut self, half_width: f64) -> f64 {
        self.0 = self
            .0
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        ((self.0 >> 11) as f64 / (1u64 << 53) as f64 * 2.0 - 1.0) * half_width
    }
}

fn main() {
    let out = std::env::args()
        .nth(1)
        .unwrap_or_else(|| "tests/data/wbc/recorded_states.json".into());
    let every: usize = std::env::args()
        .nth(2)
        .and_then(|s| s.parse().ok())
        .unwrap_or(200);
    let mission = include_str!("../../../assets/missions/tour.toml");
    let mut rig = MissionRig::new("flat", mission);
    let config = WbcConfig::default();
    let mut wbc = WholeBodyController::new(&rig.model, config.clone()).expect("the controller");
    let dt = locoman_robot::Robot::control_dt(&rig.robot);
    let mut rng = Lcg(17);
    let mut cases = Vec::new();
    let mut whole_body = 0usize;
    for _ in 0..(62.0 / dt) as usize {
        let record = rig.tick();
        let Some(cmd) = record.directive.as_ref().and_then(|d| d.whole_body()) else {
            continue;
        };
        whole_body += 1;
        if whole_body % every != 0 {
            continue;
        }
        let (q, v, cmd) = (
            record.estimate_q.clone(),
            record.estimate_v.clone(),
            cmd.clone(),
        );
        let label = format!("{:?}", record.state);
        cases.push(case(&mut wbc, &label, &q, &v, &cmd));
        let mut pushed = cmd.clone();
        for a in 0..3 {
            pushed.torso_position.position[a] += rng.uniform(0.15);
        }
        cases.push(case(
            &mut wbc,
            &format!("{label} torso pushed"),
            &q,
            &v,
            &pushed,
        ));
        if cmd.contacts == [true; 4] && cmd.gripper_positions == [None, None] {
            // Two feet and two grippers, the grippers held where they are.
            let mut bimanual = cmd.clone();
            bimanual.contacts = [false, false, true, true];
            let mut data = locoman_dynamics::Data::new(&rig.model);
            locoman_dynamics::algorithm::kinematics::forward_kinematics(&rig.model, &mut data, &q)
                .expect("a valid state");
            let layout = locoman_model::RobotLayout::from_model(&rig.model).expect("LocoMan");
            let grippers = layout.grippers().expect("grippers");
            for (k, g) in grippers.iter().enumerate() {
                let f = &rig.model.frames[*g];
                let p = (data.o_m_i[f.parent_joint] * f.placement).translation;
                bimanual.gripper_positions[k] = Some(PointTarget::hold(p));
            }
            cases.push(case(&mut wbc, "two feet two grippers", &q, &v, &bimanual));
        }
    }
    let doc = json!({
        "about": "States, commands and outputs of the LocoMan WBIC; written by crates/locoman-runtime/examples/record_wbc_states.rs",
        "joint_armature": config.joint_armature,
        "cases": cases,
    });
    std::fs::write(&out, serde_json::to_string(&doc).expect("JSON") + "\n")
        .expect("write the file");
    eprintln!(
        "{} cases from {whole_body} whole-body ticks written to {out}",
        cases.len()
    );
}
