//! `locoman bench wbc`: one whole-body controller tick per mode, timed on the state the public
//! Python reference's harness times (`../shared/tools/refwbc`): LocoMan standing at 0.28 m,
//! legs at (0, 0.9, −1.8) rad, arms folded, every velocity zero, each task's target where its
//! frame is. The five modes are the harness's: stance (four feet), trot (FL and RR in contact,
//! FR and RL lifted 2 cm), single foot (FR lifted), single gripper (right gripper 6D) and
//! bimanual (two rear feet, both grippers 6D).
//!
//! Beside each tick, in the same run and on the same state, the kernels it needs: CRBA, the
//! tree-sparse factorisation of `M`, the nonlinear effects, forward kinematics with zero
//! acceleration, and each frame's Jacobian, drift and velocity that the tick evaluates. Their
//! medians' sum is the floor a tick cannot go below; `tick / kernels` says how far above it
//! the controller's own work (hierarchy, QP, torques) puts the tick. `--stages` adds each
//! stage's median and p99 ([`WbcStage`]); `--reference FILE` reads a JSON printed by the
//! reference harness's `run.sh` and prints the speed-up per mode.

use crate::bench::{best_round, print_table, row_of, time, timer_overhead, Args, Report, Row};
use anyhow::{Context, Result};
use locoman_control::wbic::{
    OrientationTarget, PointTarget, QpSolver, SafetyLimits, TaskGains, WbcCommand, WbcConfig,
    WbcStage, WholeBodyController,
};
use locoman_dynamics::algorithm::{cholesky, crba, frames, kinematics, rnea};
use locoman_dynamics::{Data, ReferenceFrame};
use locoman_model::spatial::{quat_xyzw_to_matrix, Vec3};
use locoman_model::{FrameIndex, Model, RobotLayout, Side};
use nalgebra::DMatrix;
use std::collections::BTreeMap;
use std::hint::black_box;
use std::path::Path;

/// One mode's command and the frames its tick evaluates (for the kernels' sum).
struct Case {
    name: &'static str,
    cmd: WbcCommand,
    frames: Vec<FrameIndex>,
}

/// The reference harness's five modes on `q` (targets where the frames are).
fn cases(model: &Model, wbc: &mut WholeBodyController, q: &[f64]) -> Result<Vec<Case>> {
    let layout = RobotLayout::from_model(model)?;
    let feet = layout.feet();
    let grippers = layout
        .grippers()
        .context("the WBC bench needs a robot with grippers")?;
    let torso = model
        .frame_id("root_joint")
        .context("no root_joint frame")?;
    let mut data = Data::new(model);
    kinematics::forward_kinematics(model, &mut data, q)?;
    let position = |frame: FrameIndex| {
        let f = &model.frames[frame];
        (data.o_m_i[f.parent_joint] * f.placement).translation
    };
    let rotation = |frame: FrameIndex| {
        let f = &model.frames[frame];
        (data.o_m_i[f.parent_joint] * f.placement).rotation
    };
    let r = quat_xyzw_to_matrix(q[3], q[4], q[5], q[6]);
    let mut arms = [OrientationTarget::hold(r); 2];
    for side in Side::BOTH {
        let angles = locoman_model::assets::ARM_RESET_Q[side.index()];
        arms[side.index()] =
            OrientationTarget::hold(wbc.gripper_rotation_for_arm_angles(q, side, angles)?);
    }
    let stance = WbcCommand {
        torso_position: PointTarget::hold(Vec3::new(q[0], q[1], q[2])),
        torso_orientation: OrientationTarget::hold(r),
        contacts: [true; 4],
        swing_feet: [None; 4],
        gripper_positions: [None, None],
        gripper_orientations: arms,
        gains: TaskGains::manipulation(),
        limits: SafetyLimits::manipulation(),
        torso_tasks: true,
    };
    let mut trot = stance.clone();
    trot.gains = TaskGains::locomotion();
    trot.limits = SafetyLimits::locomotion();
    trot.contacts = [false, true, true, false];
    for leg in [0, 3] {
        trot.swing_feet[leg] = Some(PointTarget::hold(
            position(feet[leg]) + Vec3::new(0.0, 0.0, 0.02),
        ));
    }
    let mut single_foot = stance.clone();
    single_foot.contacts[0] = false;
    single_foot.swing_feet[0] = Some(PointTarget::hold(position(feet[0])));
    let mut single_gripper = stance.clone();
    single_gripper.contacts[0] = false;
    single_gripper.gripper_positions[0] = Some(PointTarget::hold(position(grippers[0])));
    single_gripper.gripper_orientations[0] = OrientationTarget::hold(rotation(grippers[0]));
    let mut bimanual = single_gripper.clone();
    bimanual.contacts[1] = false;
    bimanual.gripper_positions[1] = Some(PointTarget::hold(position(grippers[1])));
    bimanual.gripper_orientations[1] = OrientationTarget::hold(rotation(grippers[1]));
    bimanual.torso_tasks = false;
    let frames_of = |cmd: &WbcCommand| {
        let mut frames: Vec<FrameIndex> = (0..4)
            .filter(|&l| cmd.contacts[l])
            .map(|l| feet[l])
            .collect();
        if cmd.torso_tasks {
            frames.extend([torso, torso]);
        }
        frames.extend(
            (0..4)
                .filter(|&l| cmd.swing_feet[l].is_some())
                .map(|l| feet[l]),
        );
        frames.extend(
            (0..2)
                .filter(|&s| cmd.gripper_positions[s].is_some())
                .map(|s| grippers[s]),
        );
        frames.extend(grippers);
        frames
    };
    Ok([
        ("stance", stance),
        ("trot", trot),
        ("single_foot", single_foot),
        ("single_gripper", single_gripper),
        ("bimanual", bimanual),
    ]
    .into_iter()
    .map(|(name, cmd)| Case {
        name,
        frames: frames_of(&cmd),
        cmd,
    })
    .collect())
}

/// A reference harness run: per mode, median and p99, µs.
fn reference(path: &Path) -> Result<BTreeMap<String, (f64, f64)>> {
    let text =
        std::fs::read_to_string(path).with_context(|| format!("reading {}", path.display()))?;
    let doc: serde_json::Value =
        serde_json::from_str(&text).with_context(|| format!("{} is not JSON", path.display()))?;
    let modes = doc["modes"].as_object().with_context(|| {
        format!(
            "{} has no `modes` (not a refwbc run.sh output)",
            path.display()
        )
    })?;
    modes
        .iter()
        .map(|(name, m)| {
            let get = |key: &str| {
                m[key]
                    .as_f64()
                    .with_context(|| format!("{}: mode `{name}` has no `{key}`", path.display()))
            };
            Ok((name.clone(), (get("median_us")?, get("p99_us")?)))
        })
        .collect()
}

/// Runs `locoman bench wbc`.
pub(crate) fn run(args: &Args) -> Result<()> {
    let model = args.robot.load()?;
    let q = locoman_model::assets::standing_configuration(&model, 0.28);
    let v = vec![0.0; model.nv];
    let samples = args.samples.clamp(100, 5000);
    let overhead = timer_overhead();
    let mut wbc = WholeBodyController::new(&model, WbcConfig::default())?;
    let cases: Vec<Case> = cases(&model, &mut wbc, &q)?
        .into_iter()
        .filter(|c| args.only.is_empty() || args.only.iter().any(|o| o == c.name))
        .collect();
    if cases.is_empty() {
        anyhow::bail!(
            "--only {:?} names no mode (stance, trot, single_foot, single_gripper, bimanual)",
            args.only
        );
    }
    let reference = args.reference.as_deref().map(reference).transpose()?;

    // The kernels, on the same state.
    let mut data = Data::new(&model);
    let mut jac = DMatrix::zeros(6, model.nv);
    let zero = vec![0.0; model.nv];
    let mut kernels: Vec<Row> = Vec::new();
    kernels.push(best_round(args.rounds, || {
        time("kernel crba", samples, overhead, 1, |_| {
            black_box(crba::crba(&model, &mut data, &q)).expect("valid");
        })
    }));
    kernels.push(best_round(args.rounds, || {
        time("kernel factorise M", samples, overhead, 1, |_| {
            black_box(cholesky::decompose(&model, &mut data)).expect("valid");
        })
    }));
    kernels.push(best_round(args.rounds, || {
        time("kernel nonlinear effects", samples, overhead, 1, |_| {
            black_box(rnea::nonlinear_effects(&model, &mut data, &q, &v)).expect("valid");
        })
    }));
    kernels.push(best_round(args.rounds, || {
        time("kernel fk (a = 0)", samples, overhead, 1, |_| {
            black_box(kinematics::forward_kinematics_acceleration(
                &model, &mut data, &q, &v, &zero,
            ))
            .expect("valid");
        })
    }));
    let base_kernels: f64 = kernels.iter().map(|r| r.median_ns).sum();
    let mut frame_cost: BTreeMap<FrameIndex, f64> = BTreeMap::new();
    for case in &cases {
        for &frame in &case.frames {
            if frame_cost.contains_key(&frame) {
                continue;
            }
            let name = format!("kernel frame terms {}", model.frames[frame].name);
            let lwa = ReferenceFrame::LocalWorldAligned;
            let row = best_round(args.rounds, || {
                time(&name, samples, overhead, 1, |_| {
                    frames::frame_jacobian(&model, &data, frame, lwa, &mut jac).expect("valid");
                    black_box(frames::frame_classical_acceleration(
                        &model, &data, frame, lwa,
                    ))
                    .expect("valid");
                    black_box(frames::frame_velocity(&model, &data, frame, lwa)).expect("valid");
                })
            });
            frame_cost.insert(frame, row.median_ns);
            kernels.push(row);
        }
    }

    // The ticks.
    let mut ticks: Vec<Row> = Vec::new();
    let mut sums: Vec<f64> = Vec::new();
    for case in &cases {
        let mut failure = None;
        let row = best_round(args.rounds, || {
            time(case.name, samples, overhead, 1, |_| {
                if let Err(e) = black_box(wbc.compute(&q, &v, &case.cmd)) {
                    failure.get_or_insert(e);
                }
            })
        });
        if let Some(e) = failure {
            return Err(anyhow::Error::new(e).context(format!("the {} tick", case.name)));
        }
        ticks.push(row);
        sums.push(base_kernels + case.frames.iter().map(|f| frame_cost[f]).sum::<f64>());
    }

    // Stage times: a separate run with the clock on (eight clock reads per tick).
    let mut stage_rows: Vec<Row> = Vec::new();
    if args.stages {
        wbc.set_stage_timing(true);
        for case in &cases {
            let mut per_stage: Vec<Vec<f64>> = (0..WbcStage::COUNT)
                .map(|_| Vec::with_capacity(samples))
                .collect();
            for k in 0..samples + samples.min(2000) {
                wbc.compute(&q, &v, &case.cmd)?;
                if k >= samples.min(2000) {
                    let s = wbc.stage_seconds().expect("timing is on");
                    for (acc, t) in per_stage.iter_mut().zip(s) {
                        acc.push(t * 1e9);
                    }
                }
            }
            for (stage, s) in WbcStage::ALL.iter().zip(per_stage) {
                stage_rows.push(row_of(&format!("{} / {}", case.name, stage.name()), s));
            }
        }
        wbc.set_stage_timing(false);
    }

    // The seated bimanual controller (no QP), and clarabel in place of the dense QP.
    let mut others: Vec<Row> = Vec::new();
    if let Ok(mut seated) = locoman_control::seated::SeatedBimanual::new(&model) {
        others.push(seated_row(&model, &mut seated, args, samples, overhead)?);
    }
    if args.clarabel {
        let mut wbc = WholeBodyController::new(
            &model,
            WbcConfig {
                qp_solver: QpSolver::Clarabel,
                ..WbcConfig::default()
            },
        )?;
        for case in &cases {
            others.push(best_round(args.rounds, || {
                time(
                    &format!("{} (clarabel)", case.name),
                    samples,
                    overhead,
                    1,
                    |_| {
                        let _ = black_box(wbc.compute(&q, &v, &case.cmd));
                    },
                )
            }));
        }
    }

    let results: Vec<Row> = ticks
        .iter()
        .chain(&others)
        .chain(&kernels)
        .chain(&stage_rows)
        .cloned()
        .collect();
    let report = Report {
        implementation: "locoman-rs WBIC (Goldfarb–Idnani QP)".into(),
        robot: model.name.clone(),
        nv: model.nv,
        samples,
        rounds: args.rounds.max(1),
        timer_overhead_ns: overhead,
        results,
    };
    if let Some(path) = &args.save {
        std::fs::write(path, serde_json::to_string_pretty(&report)? + "\n")?;
    }
    if args.json {
        println!("{}", serde_json::to_string_pretty(&report)?);
        return Ok(());
    }
    if let Some(baseline) = crate::bench::merged(&args.baseline)? {
        print_table(&report, Some(&baseline));
        return Ok(());
    }
    println!(
        "{} on `{}` (nv = {}), the reference harness's standing state, {} calls per row, best of {} rounds, µs",
        report.implementation, report.robot, report.nv, report.samples, report.rounds
    );
    print!(
        "{:<16} {:>9} {:>9} {:>9} {:>9} {:>8}",
        "mode", "median", "p99", "p99/med", "kernels", "tick/ker"
    );
    if reference.is_some() {
        print!(" {:>11} {:>9}", "ref median", "speed-up");
    }
    println!();
    for ((row, case), sum) in ticks.iter().zip(&cases).zip(&sums) {
        print!(
            "{:<16} {:>9.2} {:>9.2} {:>9.2} {:>9.2} {:>8.2}",
            case.name,
            row.median_ns / 1e3,
            row.p99_ns / 1e3,
            row.p99_ns / row.median_ns,
            sum / 1e3,
            row.median_ns / sum
        );
        if let Some(reference) = &reference {
            match reference.get(case.name) {
                Some((median, _)) => {
                    print!(" {:>11.1} {:>8.0}×", median, median * 1e3 / row.median_ns)
                }
                None => print!(" {:>11} {:>9}", "-", "-"),
            }
        }
        println!();
    }
    println!(
        "kernels = sum of the medians of the kernels the tick runs (below), measured in this run"
    );
    for row in others.iter().chain(&kernels) {
        println!(
            "{:<40} {:>9.2} {:>9.2}",
            row.name,
            row.median_ns / 1e3,
            row.p99_ns / 1e3
        );
    }
    if args.stages {
        println!("stages (clock on), median / p99:");
        print!("{:<16}", "mode");
        for stage in WbcStage::ALL {
            print!(" {:>17}", stage.name());
        }
        println!();
        for (case, rows) in cases.iter().zip(stage_rows.chunks(WbcStage::COUNT)) {
            print!("{:<16}", case.name);
            for r in rows {
                print!(
                    " {:>17}",
                    format!("{:.2} / {:.2}", r.median_ns / 1e3, r.p99_ns / 1e3)
                );
            }
            println!();
        }
    }
    Ok(())
}

/// The seated bimanual controller, both grippers held near their seated poses.
fn seated_row(
    model: &Model,
    seated: &mut locoman_control::seated::SeatedBimanual,
    args: &Args,
    samples: usize,
    overhead: f64,
) -> Result<Row> {
    let mut q = locoman_model::assets::standing_configuration(model, 0.37);
    let half = -1.75f64 / 2.0;
    q[3..7].copy_from_slice(&[0.0, half.sin(), 0.0, half.cos()]);
    let v = vec![0.01; model.nv];
    let target = |y: f64| locoman_control::wbic::PoseTarget {
        position: PointTarget::hold(Vec3::new(0.3, y, 0.6)),
        orientation: OrientationTarget::hold(quat_xyzw_to_matrix(0.0, 0.0, 0.0, 1.0)),
    };
    let targets = [target(-0.16), target(0.16)];
    let n = model.actuated_joints().count();
    let (hold_q, zeros): (Vec<f64>, Vec<f64>) = (
        model.actuated_joints().map(|j| q[j.idx_q]).collect(),
        vec![0.0; n],
    );
    let hold = locoman_control::seated::HoldTargets {
        q_des: &hold_q,
        dq_des: &zeros,
        tau_ff: &zeros,
    };
    seated.compute(&q, &v, &targets, hold)?;
    Ok(best_round(args.rounds, || {
        time("seated_bimanual (no QP)", samples, overhead, 1, |_| {
            let _ = black_box(seated.compute(&q, &v, &targets, hold));
        })
    }))
}
