//! Physical and mathematical invariants of the dynamics, on random states (proptest drives the
//! seeds; the states come from `sampling`): M symmetric positive definite, ABA inverts RNEA,
//! RNEA = M a + h, the skew-symmetry of Ṁ − 2C, kinetic energy, Jacobians and drift against
//! finite differences, and the factorisation solves.

use locoman_dynamics::algorithm::{aba, cholesky, configuration, crba, frames, kinematics, rnea};
use locoman_dynamics::sampling::{random_state, random_vector};
use locoman_dynamics::{Data, ReferenceFrame};
use locoman_model::spatial::log_so3;
use locoman_model::{assets, load_urdf_file, BaseKind, Model};
use nalgebra::{DMatrix, DVector};
use proptest::prelude::*;
use rand::SeedableRng;

fn models() -> Vec<Model> {
    let arm = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../../tests/data/urdf/rail_arm.urdf"
    );
    vec![
        assets::locoman(),
        load_urdf_file(arm, BaseKind::Fixed).unwrap(),
        load_urdf_file(arm, BaseKind::Floating).unwrap(),
    ]
}

fn rng(seed: u64) -> rand::rngs::Xoshiro256PlusPlus {
    rand::rngs::Xoshiro256PlusPlus::seed_from_u64(seed)
}

fn mass_matrix(model: &Model, data: &mut Data, q: &[f64]) -> DMatrix<f64> {
    crba::crba(model, data, q).unwrap().clone()
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(64))]

    #[test]
    fn mass_matrix_is_symmetric_positive_definite(seed in any::<u64>()) {
        for model in models() {
            let mut data = Data::new(&model);
            let (q, _, _) = random_state(&model, &mut rng(seed));
            let m = mass_matrix(&model, &mut data, &q);
            prop_assert!((&m - m.transpose()).abs().max() < 1e-12);
            let eig = m.clone().symmetric_eigen().eigenvalues;
            prop_assert!(eig.min() > 0.0, "smallest eigenvalue {}", eig.min());
        }
    }

    #[test]
    fn aba_inverts_rnea_and_rnea_is_m_a_plus_h(seed in any::<u64>()) {
        for model in models() {
            let mut data = Data::new(&model);
            let (q, v, a) = random_state(&model, &mut rng(seed));
            let tau = rnea::rnea(&model, &mut data, &q, &v, &a).unwrap().clone();
            let ddq = aba::aba(&model, &mut data, &q, &v, tau.as_slice()).unwrap().clone();
            let scale = 1.0 + DVector::from_column_slice(&a).amax();
            prop_assert!((ddq - DVector::from_column_slice(&a)).amax() < 1e-8 * scale);
            let m = mass_matrix(&model, &mut data, &q);
            let h = rnea::nonlinear_effects(&model, &mut data, &q, &v).unwrap().clone();
            let expected = &m * DVector::from_column_slice(&a) + h;
            prop_assert!((expected - tau).amax() < 1e-9 * (1.0 + m.amax()));
        }
    }

    #[test]
    fn mdot_minus_two_c_is_skew_along_the_motion(seed in any::<u64>()) {
        // q̇ᵀ (Ṁ − 2C) q̇ = 0 with Ṁ from a five-point central difference along q̇ (error
        // ~1e-12, so the check is tight) and C q̇ = h − g.
        for model in models() {
            let mut data = Data::new(&model);
            let (q, v, _) = random_state(&model, &mut rng(seed));
            let step = 1e-3;
            let at = |t: f64, data: &mut Data| {
                let mut qt = vec![0.0; model.nq];
                configuration::integrate(&model, &q, &v, t, &mut qt).unwrap();
                mass_matrix(&model, data, &qt)
            };
            let mdot = (at(-2.0 * step, &mut data) - at(-step, &mut data) * 8.0 + at(step, &mut data) * 8.0
                - at(2.0 * step, &mut data))
                / (12.0 * step);
            let h = rnea::nonlinear_effects(&model, &mut data, &q, &v).unwrap().clone();
            let g = rnea::gravity(&model, &mut data, &q).unwrap().clone();
            let vd = DVector::from_column_slice(&v);
            let c_v = h - g;
            let value = vd.dot(&(&mdot * &vd)) - 2.0 * vd.dot(&c_v);
            let scale = vd.dot(&(&mdot * &vd)).abs() + 2.0 * vd.dot(&c_v).abs() + 1e-3;
            prop_assert!(value.abs() < 1e-6 * scale + 1e-9, "q̇ᵀ(Ṁ−2C)q̇ = {value} (scale {scale})");
        }
    }

    #[test]
    fn kinetic_energy_is_half_v_m_v(seed in any::<u64>()) {
        for model in models() {
            let mut data = Data::new(&model);
            let (q, v, _) = random_state(&model, &mut rng(seed));
            let m = mass_matrix(&model, &mut data, &q);
            let vd = DVector::from_column_slice(&v);
            let from_m = 0.5 * vd.dot(&(&m * &vd));
            kinematics::forward_kinematics_velocity(&model, &mut data, &q, &v).unwrap();
            let from_bodies: f64 = model.joints.iter().enumerate().map(|(k, j)| j.inertia.kinetic_energy(&data.v[k + 1])).sum();
            prop_assert!((from_m - from_bodies).abs() < 1e-10 * (1.0 + from_m));
        }
    }

    #[test]
    fn jacobians_and_drift_match_finite_differences(seed in any::<u64>()) {
        for model in models() {
            let mut data = Data::new(&model);
            let (q, v, _) = random_state(&model, &mut rng(seed));
            let eps = 1e-6;
            let mut qp = vec![0.0; model.nq];
            let mut qm = vec![0.0; model.nq];
            configuration::integrate(&model, &q, &v, eps, &mut qp).unwrap();
            configuration::integrate(&model, &q, &v, -eps, &mut qm).unwrap();
            let place = |data: &mut Data, q: &[f64]| {
                kinematics::forward_kinematics(&model, data, q).unwrap();
                kinematics::update_frame_placements(&model, data);
                data.o_m_f.clone()
            };
            let plus = place(&mut data, &qp);
            let minus = place(&mut data, &qm);
            let mut jac = DMatrix::zeros(6, model.nv);
            // Velocity of each frame origin by differences, against J(q) v and J(q±ε) v.
            let mut jv_plus = Vec::new();
            let mut jv_minus = Vec::new();
            for (qs, store) in [(&qp, &mut jv_plus), (&qm, &mut jv_minus)] {
                kinematics::forward_kinematics(&model, &mut data, qs).unwrap();
                for f in 0..model.frames.len() {
                    frames::frame_jacobian(&model, &data, f, ReferenceFrame::LocalWorldAligned, &mut jac).unwrap();
                    store.push(&jac * DVector::from_column_slice(&v));
                }
            }
            kinematics::forward_kinematics_acceleration(&model, &mut data, &q, &v, &vec![0.0; model.nv]).unwrap();
            for f in 0..model.frames.len() {
                frames::frame_jacobian(&model, &data, f, ReferenceFrame::LocalWorldAligned, &mut jac).unwrap();
                let jv = &jac * DVector::from_column_slice(&v);
                let lin = (plus[f].translation - minus[f].translation) / (2.0 * eps);
                let ang = log_so3(&(plus[f].rotation * minus[f].rotation.transpose())) / (2.0 * eps);
                for r in 0..3 {
                    prop_assert!((jv[r] - lin[r]).abs() < 1e-6, "frame {} linear", model.frames[f].name);
                    prop_assert!((jv[r + 3] - ang[r]).abs() < 1e-6, "frame {} angular", model.frames[f].name);
                }
                // J̇q̇ (classical, LWA) = d/dt (J v) along the motion.
                let drift = frames::frame_classical_acceleration(&model, &data, f, ReferenceFrame::LocalWorldAligned).unwrap();
                let fd = (&jv_plus[f] - &jv_minus[f]) / (2.0 * eps);
                for r in 0..6 {
                    prop_assert!((drift.to_vector()[r] - fd[r]).abs() < 1e-5 * (1.0 + fd[r].abs()), "frame {} drift", model.frames[f].name);
                }
            }
        }
    }

    #[test]
    fn factorisation_solves_m_x_equals_b(seed in any::<u64>()) {
        for model in models() {
            let mut data = Data::new(&model);
            let mut r = rng(seed);
            let (q, _, _) = random_state(&model, &mut r);
            let m = mass_matrix(&model, &mut data, &q);
            cholesky::decompose(&model, &mut data).unwrap();
            let b = DVector::from_vec(random_vector(model.nv, 1.0, &mut r));
            let mut x = b.clone();
            cholesky::solve_vector(&model, &data, &mut x).unwrap();
            let residual = (&m * &x - &b).amax();
            prop_assert!(residual < 1e-9 * (1.0 + x.amax() * m.amax()), "residual {residual}");
            // U D Uᵀ reproduces M.
            let n = model.nv;
            let mut u = DMatrix::zeros(n, n);
            for i in 0..n {
                for k in 0..n {
                    u[(i, k)] = data.cholesky_u(&model, i, k);
                }
            }
            let rebuilt = &u * DMatrix::from_diagonal(&data.chol_d) * u.transpose();
            prop_assert!((rebuilt - &m).amax() < 1e-12 * (1.0 + m.amax()));
        }
    }

    #[test]
    fn integrate_keeps_unit_quaternions_and_inverts(seed in any::<u64>()) {
        let model = assets::locoman();
        let (q, v, _) = random_state(&model, &mut rng(seed));
        let mut fwd = vec![0.0; model.nq];
        let mut back = vec![0.0; model.nq];
        configuration::integrate(&model, &q, &v, 0.3, &mut fwd).unwrap();
        let norm: f64 = fwd[3..7].iter().map(|x| x * x).sum::<f64>().sqrt();
        prop_assert!((norm - 1.0).abs() < 1e-12);
        // Constant body twist: integrating -v from the end returns to the start.
        configuration::integrate(&model, &fwd, &v, -0.3, &mut back).unwrap();
        for (a, b) in back.iter().zip(&q).take(3) {
            prop_assert!((a - b).abs() < 1e-12);
        }
        let dot: f64 = back[3..7].iter().zip(&q[3..7]).map(|(a, b)| a * b).sum();
        prop_assert!(dot.abs() > 1.0 - 1e-12);
    }
}

#[test]
fn bad_inputs_are_typed_errors() {
    use locoman_dynamics::DynamicsError;
    let model = assets::locoman();
    let mut data = Data::new(&model);
    let q = model.neutral_configuration();
    let short = vec![0.0; 3];
    assert!(matches!(
        rnea::gravity(&model, &mut data, &short),
        Err(DynamicsError::WrongLength { what: "q", .. })
    ));
    let mut nan = q.clone();
    nan[10] = f64::NAN;
    assert!(matches!(
        crba::crba(&model, &mut data, &nan),
        Err(DynamicsError::NonFinite {
            what: "q",
            index: 10,
            ..
        })
    ));
    let mut bad_quat = q.clone();
    bad_quat[6] = 2.0;
    assert!(matches!(
        crba::crba(&model, &mut data, &bad_quat),
        Err(DynamicsError::NotUnitQuaternion { .. })
    ));
    let v = vec![f64::INFINITY; model.nv];
    assert!(matches!(
        rnea::nonlinear_effects(&model, &mut data, &q, &v),
        Err(DynamicsError::NonFinite { what: "v", .. })
    ));
    let mut jac = DMatrix::zeros(6, model.nv);
    assert!(matches!(
        frames::frame_jacobian(&model, &data, 10_000, ReferenceFrame::World, &mut jac),
        Err(DynamicsError::NoSuchFrame { .. })
    ));
}
