//! End to end: a synthetic vision teleoperation run (the operator's right palm moving in 6D
//! and the thumb opening and closing, seen by the three cameras of the synthetic rig) replayed
//! through the tracker, the human-motion mapping and the command path into LocoMan in MuJoCo,
//! on the real robot's actuators. The right gripper's 6D error to the operator's mapped target
//! (as the commander tracks it, after its rate limits) stays within 5 mm / 0.05 rad, and the
//! thumb opens and closes its jaw (issue #16).

use locoman_commander::{Commander, Mode, Side};
use locoman_model::assets;
use locoman_model::spatial::{log_so3, rpy_to_matrix, Mat3, Vec3};
use locoman_robot::Robot;
use locoman_runtime::{Clock, Control, Operator, Runtime};
use locoman_sim::{Scene, SimRobot};
use locoman_teleop::human::{CurrentTargets, HumanMapper, HumanMapping};
use locoman_teleop::{Client, CommandPath, OperatorCommand, TeleopConfig};
use locoman_vision::input::{VisionFrame, VisionSource};
use locoman_vision::render::RenderSettings;
use locoman_vision::replay::Replay;
use locoman_vision::synthetic::{write_replay, OperatorMotion};
use locoman_vision::{Rig, ShellSet, Tracker, TrackerSettings};

/// Hands the processed frames to the command path at their times.
struct ReplayOperator {
    frames: Vec<VisionFrame>,
    next: usize,
    mapper: HumanMapper,
    path: CommandPath,
    refused: Vec<String>,
}

impl Operator for ReplayOperator {
    fn command(&mut self, clock: &Clock, commander: &mut Commander) -> Control {
        let Some(t) = clock.mission_time else {
            return Control::Run;
        };
        self.path.set_ready(true);
        while let Some(f) = self.frames.get(self.next).filter(|f| f.t <= t) {
            self.next += 1;
            let mut commands = Vec::new();
            if let Some(mode) = f.request {
                commands.push(OperatorCommand::Request { mode });
            }
            let current = CurrentTargets::of(commander);
            let mapped = self
                .mapper
                .commands(&f.human, commander.state(), &current)
                .expect("the tracked poses are well formed");
            if mapped.is_empty() {
                commands.push(OperatorCommand::Heartbeat);
            }
            commands.extend(mapped);
            for c in &commands {
                if let Err(e) = self.path.submit_from(c, Client::Local, t, commander) {
                    self.refused.push(format!("t = {t:.2}: {c:?}: {e}"));
                }
            }
        }
        self.path.tick(t, commander);
        Control::Run
    }
}

#[test]
fn a_replayed_vision_session_drives_the_right_gripper_within_5_mm_and_50_mrad() {
    let rig = Rig::builtin();
    let shells = ShellSet::builtin();
    let motion = OperatorMotion {
        request: Some(Mode::SingleGripper(Side::Right)),
        clutch_from_s: 4.5,
        ..OperatorMotion::default()
    };
    let fps = 15.0;
    let duration = motion.clutch_from_s + motion.period_s;
    let dir = std::env::temp_dir().join(format!("locoman-vision-e2e-{}", std::process::id()));
    let frames = (duration * fps) as usize;
    // Two rays a pixel a side, not three (the pipeline tests keep three): half the rendering.
    let settings = RenderSettings {
        supersample: 2,
        ..RenderSettings::default()
    };
    write_replay(
        &dir,
        &rig,
        &shells,
        &motion,
        frames,
        fps,
        &settings,
        &[],
        &mut |_| {},
    )
    .unwrap();
    let replay = Replay::open(&dir, &rig).unwrap();
    let tracker = Tracker::new(rig, shells, TrackerSettings::standard()).unwrap();
    let mut source = VisionSource::new(tracker, replay);
    let mut processed = Vec::new();
    while let Some(f) = source.next_frame() {
        processed.push(f.unwrap());
    }
    std::fs::remove_dir_all(&dir).ok();
    assert!(
        processed.iter().all(|f| f.tracked == 5),
        "every shell tracked in every frame"
    );

    let model = assets::locoman();
    let mut scene = Scene::default();
    scene.sim = scene.sim.realistic();
    let mut robot = SimRobot::new(&model, scene.sim.clone(), &scene).unwrap();
    let mut runtime =
        Runtime::new(&model, locoman_experiments::runtime_config(&model, &scene)).unwrap();
    let mut operator = ReplayOperator {
        frames: processed,
        next: 0,
        mapper: HumanMapper::new(HumanMapping::default()),
        path: CommandPath::new(TeleopConfig::default()).unwrap(),
        refused: Vec::new(),
    };
    let dt = robot.control_dt();
    let settle = locoman_runtime::SETTLE_S;
    let steps = ((settle + duration + 0.5) / dt) as usize;
    let mut home: Vec<(Vec3, Mat3)> = Vec::new();
    let (mut worst_p, mut worst_r, mut moved) = (0.0f64, 0.0f64, 0.0f64);
    let mut jaw = (f64::INFINITY, f64::NEG_INFINITY);
    for _ in 0..steps {
        runtime.tick(&mut robot, &mut operator).unwrap();
        let t = runtime.time() - settle;
        let g = robot.gripper_pose(Side::Right).unwrap();
        if (motion.clutch_from_s - 0.5..motion.clutch_from_s).contains(&t) {
            // Still, offset zero: the gripper at its home.
            assert_eq!(
                runtime.commander().manipulation_offset_tracked(),
                Default::default()
            );
            home.push((g.translation, g.rotation));
        }
        if t >= motion.clutch_from_s + 0.5 {
            let (hp, hr) = home[home.len() / 2];
            let o = runtime.commander().manipulation_offset_tracked();
            let target_p = hp + Vec3::new(o.x, o.y, o.z);
            let target_r = rpy_to_matrix(o.roll, o.pitch, o.yaw) * hr;
            worst_p = worst_p.max((g.translation - target_p).norm());
            worst_r = worst_r.max(log_so3(&(target_r.transpose() * g.rotation)).norm());
            moved = moved.max(Vec3::new(o.x, o.y, o.z).norm());
            let j = runtime.commander().jaws()[0];
            jaw = (jaw.0.min(j), jaw.1.max(j));
        }
    }
    println!(
        "gripper moved up to {:.1} mm by the operator; worst error {:.2} mm, {:.4} rad; right jaw {:.2}–{:.2} rad; refused: {:?}",
        moved * 1e3,
        worst_p * 1e3,
        worst_r,
        jaw.0,
        jaw.1,
        operator.refused
    );
    assert!(
        jaw.1 - jaw.0 > 0.3,
        "the thumb opened and closed the jaw: {jaw:?}"
    );
    assert!(runtime
        .commander()
        .state()
        .to_string()
        .contains("single_gripper"));
    assert!(
        moved > 0.04,
        "the operator's motion reached the gripper: {moved} m"
    );
    assert!(operator.refused.is_empty(), "{:?}", operator.refused);
    assert!(
        worst_p <= 0.005 && worst_r <= 0.05,
        "{worst_p} m, {worst_r} rad"
    );
}
