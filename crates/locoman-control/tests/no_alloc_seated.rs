//! A seated bimanual controller tick allocates nothing on the heap, counted by dhat's testing
//! allocator (its own test binary: dhat allows one profiler per process).

use locoman_control::wbic::{OrientationTarget, PointTarget};
use locoman_model::assets;
use locoman_model::spatial::{quat_xyzw_to_matrix, Vec3};

#[global_allocator]
static ALLOC: dhat::Alloc = dhat::Alloc;

#[test]
fn a_seated_bimanual_tick_does_not_allocate() {
    use locoman_control::seated::SeatedBimanual;
    use locoman_control::wbic::PoseTarget;
    let model = assets::locoman();
    let mut ctrl = SeatedBimanual::new(&model).unwrap();
    let mut q = assets::standing_configuration(&model, 0.37);
    let half = -1.75f64 / 2.0;
    q[3..7].copy_from_slice(&[0.0, half.sin(), 0.0, half.cos()]);
    let v = vec![0.01; model.nv];
    let target = |y: f64| PoseTarget {
        position: PointTarget::hold(Vec3::new(0.3, y, 0.6)),
        orientation: OrientationTarget::hold(quat_xyzw_to_matrix(0.0, 0.0, 0.0, 1.0)),
    };
    let targets = [target(-0.16), target(0.16)];
    let hold_q: Vec<f64> = model.actuated_joints().map(|j| q[j.idx_q]).collect();
    let zeros = vec![0.0; hold_q.len()];
    let hold = locoman_control::seated::HoldTargets {
        q_des: &hold_q,
        dq_des: &zeros,
        tau_ff: &zeros,
    };
    ctrl.compute(&q, &v, &targets, hold).unwrap();
    let _profiler = dhat::Profiler::builder().testing().build();
    let before = dhat::HeapStats::get();
    for _ in 0..10 {
        ctrl.compute(&q, &v, &targets, hold).unwrap();
    }
    let after = dhat::HeapStats::get();
    assert_eq!(
        after.total_blocks, before.total_blocks,
        "heap allocations during seated ticks"
    );
}
