//! The contact null space against its definition, on both paths.

use super::*;
use crate::wbic::levels::Levels;
use crate::wbic::rigid_body::rigid_body_terms;
use locoman_model::assets;
use locoman_model::layout::RobotLayout;
use nalgebra::{DMatrix, DVector};
use proptest::prelude::*;

type FrameIndexes = [locoman_model::FrameIndex; 4];

/// The rigid-body terms and the contact set of LocoMan near standing, joints and
/// velocities perturbed by `noise`, with `contacts` in stance.
fn setup(noise: &[f64], contacts: [bool; 4]) -> (Model, Data, ContactSet, FrameIndexes) {
    let model = assets::locoman();
    let feet = RobotLayout::from_model(&model).unwrap().feet();
    let mut q = assets::standing_configuration(&model, 0.28);
    for (x, e) in q[7..].iter_mut().zip(noise) {
        *x += 0.3 * e;
    }
    let v: Vec<f64> = (0..model.nv)
        .map(|i| noise[(i + 7) % noise.len()])
        .collect();
    let mut data = Data::new(&model);
    let zero = vec![0.0; model.nv];
    rigid_body_terms(&model, &mut data, &q, &v, &[], &[], &zero).unwrap();
    let mut set = ContactSet::new(model.nv);
    set.gather(&model, &data, &feet, &contacts).unwrap();
    (model, data, set, feet)
}

proptest! {
    /// Both paths give bases of `null(J_c)`, orthonormal in their metric, and the
    /// least-`M`-norm `q̈_c` that keeps the feet still; they span the same spaces.
    #[test]
    fn the_bases_span_the_contact_null_space(
        noise in proptest::collection::vec(-1.0f64..1.0, 24),
        contacts in proptest::array::uniform4(any::<bool>()),
    ) {
        let (model, data, set, feet) = setup(&noise, contacts);
        let n = model.nv;
        let k = 3 * set.count;
        let jc = set.jc.rows(0, k).into_owned();
        let mass = &data.mass_matrix;
        let mut results = Vec::new();
        for structured in [true, false] {
            let mut ns = ContactNullSpace::new(&model, &feet);
            prop_assert!(ns.limbs.is_some());
            if structured {
                // A leg perturbed near its singularity leaves the structured path.
                prop_assume!(ns.structured_path(&model, &data, &set));
            } else {
                let mut kin = Levels::new(n, 24, true);
                let mut dynamic = Levels::new(n, 24, false);
                ns.general_path(&model, &data, &set, &mut kin, &mut dynamic);
            }
            prop_assert_eq!(ns.kinematic.m, n - k);
            prop_assert_eq!(ns.dynamic.m, n - k);
            let zk = ns.kinematic.to_matrix(n);
            let zd = ns.dynamic.to_matrix(n);
            let eye = DMatrix::<f64>::identity(n - k, n - k);
            prop_assert!((zk.transpose() * &zk - &eye).amax() < 1e-10);
            prop_assert!((zd.transpose() * mass * &zd - &eye).amax() < 1e-10);
            prop_assert!((&jc * &zk).amax() < 1e-10);
            prop_assert!((&jc * &zd).amax() < 1e-10);
            let ddq_c = DVector::from_column_slice(&ns.ddq_c);
            let drift = set.drift.rows(0, k).into_owned();
            prop_assert!((&jc * &ddq_c + &drift).amax() < 1e-9);
            // Least M-norm: M-orthogonal to the null space.
            prop_assert!((zd.transpose() * mass * &ddq_c).amax() < 1e-9);
            results.push((&zk * zk.transpose(), &zd * zd.transpose(), ddq_c));
        }
        let (a, b) = (&results[0], &results[1]);
        prop_assert!((&a.0 - &b.0).amax() < 1e-10);
        prop_assert!((&a.1 - &b.1).amax() < 1e-9 * a.1.amax().max(1.0));
        prop_assert!((&a.2 - &b.2).amax() < 1e-9 * a.2.amax().max(1.0));
    }
}

proptest! {
    /// One null space reused tick after tick, through contact sets of every size and both
    /// paths, gives the bases a fresh one gives: nothing of an earlier tick's layout (its `m`,
    /// its path) leaks into a later one.
    #[test]
    fn a_reused_null_space_forgets_earlier_ticks(
        noise in proptest::collection::vec(-1.0f64..1.0, 24),
        sequence in proptest::collection::vec(
            (proptest::array::uniform4(any::<bool>()), any::<bool>()),
            2..6,
        ),
    ) {
        let model = assets::locoman();
        let n = model.nv;
        let feet = RobotLayout::from_model(&model).unwrap().feet();
        let mut reused = ContactNullSpace::new(&model, &feet);
        let mut kin = Levels::new(n, 24, true);
        let mut dynamic = Levels::new(n, 24, false);
        for (contacts, structured) in sequence {
            let (_, data, set, _) = setup(&noise, contacts);
            let run = |ns: &mut ContactNullSpace, kin: &mut Levels, dynamic: &mut Levels| {
                if !(structured && ns.structured_path(&model, &data, &set)) {
                    ns.general_path(&model, &data, &set, kin, dynamic);
                }
            };
            run(&mut reused, &mut kin, &mut dynamic);
            let mut fresh = ContactNullSpace::new(&model, &feet);
            run(&mut fresh, &mut kin, &mut dynamic);
            for (a, b) in [
                (reused.kinematic.to_matrix(n), fresh.kinematic.to_matrix(n)),
                (reused.dynamic.to_matrix(n), fresh.dynamic.to_matrix(n)),
            ] {
                prop_assert!((&a - &b).amax() < 1e-12, "{}", (&a - &b).amax());
            }
            let gap = reused
                .ddq_c
                .iter()
                .zip(&fresh.ddq_c)
                .fold(0.0f64, |m, (a, b)| m.max((a - b).abs()));
            prop_assert!(gap < 1e-9, "{gap}");
        }
    }
}
