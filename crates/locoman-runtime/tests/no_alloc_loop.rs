//! The closed loop of `locoman sim` allocates nothing per tick once running: the runtime's
//! pipeline (Kalman filter, commander, WBIC, joint PD) and the simulated backend's physics,
//! counted by dhat over 2 s of the default sway after a 1 s warm-up.

use locoman_runtime::testkit::MissionRig;

#[global_allocator]
static ALLOC: dhat::Alloc = dhat::Alloc;

#[test]
fn a_closed_loop_tick_does_not_allocate() {
    // A sway of the torso in stance, as `locoman sim` runs by default.
    let mission = r#"
[[step]]
at = 0.5
torso = { z = -0.02, pitch = 0.1 }
[[step]]
at = 1.5
torso = { y = 0.02, roll = -0.1, yaw = 0.15 }
"#;
    let mut rig = MissionRig::new("flat", mission);
    let dt = locoman_robot::Robot::control_dt(&rig.robot);
    for _ in 0..(1.0 / dt) as usize {
        rig.tick();
    }
    let _profiler = dhat::Profiler::builder().testing().build();
    let before = dhat::HeapStats::get();
    let ticks = (2.0 / dt) as usize;
    for _ in 0..ticks {
        rig.tick();
    }
    let after = dhat::HeapStats::get();
    let allocations = after.total_blocks - before.total_blocks;
    assert_eq!(
        allocations,
        0,
        "{allocations} allocations in {ticks} ticks ({} bytes)",
        after.total_bytes - before.total_bytes
    );
}
