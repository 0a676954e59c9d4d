//! The algorithms allocate nothing on the heap once `Data` exists (the control loop's
//! requirement), counted by dhat's testing allocator over every algorithm.

use locoman_dynamics::algorithm::{
    aba, cholesky, com, configuration, crba, frames, kinematics, rnea,
};
use locoman_dynamics::sampling::{random_state, random_vector};
use locoman_dynamics::{Data, ReferenceFrame};
use locoman_model::assets;
use nalgebra::{DMatrix, DVector};
use rand::SeedableRng;

#[global_allocator]
static ALLOC: dhat::Alloc = dhat::Alloc;

#[test]
fn no_algorithm_allocates() {
    let model = assets::locoman();
    let mut data = Data::new(&model);
    let mut rng = rand::rngs::Xoshiro256PlusPlus::seed_from_u64(11);
    let (q, v, a) = random_state(&model, &mut rng);
    let tau = random_vector(model.nv, 1.0, &mut rng);
    let zero = vec![0.0; model.nv];
    let mut jac = DMatrix::zeros(6, model.nv);
    let mut x = DVector::zeros(model.nv);
    let mut q_next = vec![0.0; model.nq];
    let eef = model.frame_id("1_FR_eef").unwrap();

    let _profiler = dhat::Profiler::builder().testing().build();
    let before = dhat::HeapStats::get();
    for _ in 0..10 {
        kinematics::forward_kinematics(&model, &mut data, &q).unwrap();
        kinematics::update_frame_placements(&model, &mut data);
        kinematics::forward_kinematics_acceleration(&model, &mut data, &q, &v, &a).unwrap();
        for rf in [
            ReferenceFrame::Local,
            ReferenceFrame::World,
            ReferenceFrame::LocalWorldAligned,
        ] {
            frames::frame_jacobian(&model, &data, eef, rf, &mut jac).unwrap();
            frames::frame_velocity(&model, &data, eef, rf).unwrap();
            frames::frame_classical_acceleration(&model, &data, eef, rf).unwrap();
        }
        frames::compute_frame_jacobian(
            &model,
            &mut data,
            &q,
            eef,
            ReferenceFrame::LocalWorldAligned,
            &mut jac,
        )
        .unwrap();
        kinematics::forward_kinematics_acceleration(&model, &mut data, &q, &v, &zero).unwrap();
        crba::crba(&model, &mut data, &q).unwrap();
        cholesky::decompose(&model, &mut data).unwrap();
        x.copy_from_slice(&tau);
        cholesky::solve_vector(&model, &data, &mut x).unwrap();
        rnea::rnea(&model, &mut data, &q, &v, &a).unwrap();
        rnea::nonlinear_effects(&model, &mut data, &q, &v).unwrap();
        rnea::gravity(&model, &mut data, &q).unwrap();
        aba::aba(&model, &mut data, &q, &v, &tau).unwrap();
        com::center_of_mass(&model, &mut data, &q).unwrap();
        configuration::integrate(&model, &q, &v, 0.001, &mut q_next).unwrap();
    }
    let after = dhat::HeapStats::get();
    assert_eq!(
        after.total_blocks, before.total_blocks,
        "heap allocations in the algorithms"
    );
}
