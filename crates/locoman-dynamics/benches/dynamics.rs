//! Criterion benchmarks of the dynamics algorithms on LocoMan (nv = 24). Run with
//! `cargo bench -p locoman-dynamics`; `locoman bench dynamics` prints the same algorithms as a
//! table with p99 and a side-by-side baseline.

use criterion::{criterion_group, criterion_main, BatchSize, Criterion};
use locoman_dynamics::algorithm::{aba, cholesky, com, crba, frames, kinematics, rnea};
use locoman_dynamics::sampling::{random_state, random_vector};
use locoman_dynamics::{Data, ReferenceFrame};
use locoman_model::assets;
use nalgebra::{DMatrix, DVector};
use rand::SeedableRng;
use std::hint::black_box;

fn dynamics(c: &mut Criterion) {
    let model = assets::locoman();
    let mut data = Data::new(&model);
    let mut rng = rand::rngs::Xoshiro256PlusPlus::seed_from_u64(1);
    let (q, v, a) = random_state(&model, &mut rng);
    let tau = random_vector(model.nv, 1.0, &mut rng);
    let zero = vec![0.0; model.nv];
    let eef = locoman_model::RobotLayout::from_model(&model)
        .and_then(|l| l.grippers())
        .expect("LocoMan has grippers")[0];
    let mut jac = DMatrix::zeros(6, model.nv);
    let mut g = c.benchmark_group("locoman");
    g.bench_function("forward_kinematics", |b| {
        b.iter(|| kinematics::forward_kinematics(&model, &mut data, black_box(&q)))
    });
    g.bench_function("forward_kinematics_acc", |b| {
        b.iter(|| {
            kinematics::forward_kinematics_acceleration(&model, &mut data, black_box(&q), &v, &a)
        })
    });
    g.bench_function("frame_jacobian", |b| {
        b.iter(|| {
            frames::compute_frame_jacobian(
                &model,
                &mut data,
                black_box(&q),
                eef,
                ReferenceFrame::LocalWorldAligned,
                &mut jac,
            )
        })
    });
    g.bench_function("jdot_qdot", |b| {
        b.iter(|| {
            kinematics::forward_kinematics_acceleration(
                &model,
                &mut data,
                black_box(&q),
                &v,
                &zero,
            )
            .unwrap();
            frames::frame_classical_acceleration(
                &model,
                &data,
                eef,
                ReferenceFrame::LocalWorldAligned,
            )
        })
    });
    g.bench_function("crba", |b| {
        b.iter(|| crba::crba(&model, &mut data, black_box(&q)).map(|_| ()))
    });
    g.bench_function("rnea", |b| {
        b.iter(|| rnea::rnea(&model, &mut data, black_box(&q), &v, &a).map(|_| ()))
    });
    g.bench_function("nonlinear_effects", |b| {
        b.iter(|| rnea::nonlinear_effects(&model, &mut data, black_box(&q), &v).map(|_| ()))
    });
    g.bench_function("gravity", |b| {
        b.iter(|| rnea::gravity(&model, &mut data, black_box(&q)).map(|_| ()))
    });
    g.bench_function("aba", |b| {
        b.iter(|| aba::aba(&model, &mut data, black_box(&q), &v, &tau).map(|_| ()))
    });
    g.bench_function("center_of_mass", |b| {
        b.iter(|| com::center_of_mass(&model, &mut data, black_box(&q)))
    });
    crba::crba(&model, &mut data, &q).unwrap();
    g.bench_function("cholesky_decompose", |b| {
        b.iter(|| cholesky::decompose(&model, &mut data))
    });
    cholesky::decompose(&model, &mut data).unwrap();
    g.bench_function("cholesky_solve", |b| {
        b.iter_batched_ref(
            || DVector::from_column_slice(&tau),
            |x| cholesky::solve_vector(&model, &data, x),
            BatchSize::SmallInput,
        )
    });
    g.finish();
}

criterion_group!(benches, dynamics);
criterion_main!(benches);
