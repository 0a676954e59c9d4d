//! The kinematic estimator's refusals and its exact answer on a static robot.

use locoman_estimation::{EstimatorError, KinematicEstimator};
use locoman_model::assets;

#[test]
fn refusals_are_typed() {
    let model = assets::locoman();
    let mut est = KinematicEstimator::new(&model).unwrap();
    let q = assets::standing_configuration(&model, 0.3);
    let joints: Vec<f64> = model.actuated_joints().map(|j| q[j.idx_q]).collect();
    let rates = vec![0.0; joints.len()];
    assert!(matches!(
        est.update(&joints, &rates),
        Err(EstimatorError::NotReset)
    ));
    assert!(matches!(
        est.reset(&joints, [true, true, false, false], None),
        Err(EstimatorError::TooFewFeet { count: 2 })
    ));
    let mut nan = joints.clone();
    nan[4] = f64::NAN;
    assert!(matches!(
        est.reset(&nan, [true; 4], None),
        Err(EstimatorError::BadMeasurement { .. })
    ));
    assert!(matches!(
        est.reset(&joints[..5], [true; 4], None),
        Err(EstimatorError::BadMeasurement { .. })
    ));
    assert!(est
        .reset(
            &joints,
            [true; 4],
            Some(locoman_model::spatial::Vec3::zeros())
        )
        .is_err());
    // Static: the base stays at the identity of the estimator's world, at rest.
    est.reset(&joints, [true; 4], None).unwrap();
    est.update(&joints, &rates).unwrap();
    assert!(est.q[..3].iter().all(|x| x.abs() < 1e-12) && (est.q[6] - 1.0).abs() < 1e-12);
    assert!(est.v[..6].iter().all(|x| x.abs() < 1e-12));
}
