//! A whole-body controller tick allocates nothing on the heap (every mode), counted by dhat's
//! testing allocator.

use locoman_control::wbic::{
    OrientationTarget, PointTarget, SafetyLimits, TaskGains, WbcCommand, WbcConfig,
    WholeBodyController,
};
use locoman_model::assets;
use locoman_model::spatial::{quat_xyzw_to_matrix, Vec3};

#[global_allocator]
static ALLOC: dhat::Alloc = dhat::Alloc;

#[test]
fn a_tick_does_not_allocate() {
    let model = assets::locoman();
    let mut wbc = WholeBodyController::new(&model, WbcConfig::default()).unwrap();
    let q = assets::standing_configuration(&model, 0.28);
    let v = vec![0.01; model.nv];
    let r = quat_xyzw_to_matrix(q[3], q[4], q[5], q[6]);
    let grip = [
        OrientationTarget::hold(
            wbc.gripper_rotation_for_arm_angles(&q, locoman_model::Side::Right, [-1.6, -0.05, 0.0])
                .unwrap(),
        ),
        OrientationTarget::hold(
            wbc.gripper_rotation_for_arm_angles(&q, locoman_model::Side::Left, [-1.6, 0.05, 0.0])
                .unwrap(),
        ),
    ];
    let stance = WbcCommand {
        torso_position: PointTarget::hold(Vec3::new(q[0], q[1], q[2] + 0.01)),
        torso_orientation: OrientationTarget::hold(r),
        contacts: [true; 4],
        swing_feet: [None; 4],
        gripper_positions: [None, None],
        gripper_orientations: grip,
        gains: TaskGains::manipulation(),
        limits: SafetyLimits::locomotion(),
        torso_tasks: true,
    };
    let mut three_feet = stance.clone();
    three_feet.contacts[0] = false;
    three_feet.gripper_positions[0] = Some(PointTarget::hold(Vec3::new(0.3, -0.15, 0.1)));
    let mut two_feet = three_feet.clone();
    two_feet.contacts[1] = false;
    two_feet.gripper_positions[1] = Some(PointTarget::hold(Vec3::new(0.3, 0.15, 0.1)));
    let mut trot = stance.clone();
    trot.contacts = [false, true, true, false];
    trot.swing_feet[0] = Some(PointTarget::hold(Vec3::new(0.19, -0.13, 0.05)));
    trot.swing_feet[3] = Some(PointTarget::hold(Vec3::new(-0.19, 0.13, 0.05)));
    let commands = [stance, three_feet, two_feet, trot];
    // Warm-up (first ticks of each mode fill nothing new either, but keep the check strict).
    for cmd in &commands {
        wbc.compute(&q, &v, cmd).unwrap();
    }
    let _profiler = dhat::Profiler::builder().testing().build();
    let before = dhat::HeapStats::get();
    for _ in 0..10 {
        for cmd in &commands {
            wbc.compute(&q, &v, cmd).unwrap();
        }
    }
    let after = dhat::HeapStats::get();
    assert_eq!(
        after.total_blocks, before.total_blocks,
        "heap allocations during WBIC ticks"
    );
}
