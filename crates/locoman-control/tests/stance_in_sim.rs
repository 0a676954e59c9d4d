//! Closed loop in MuJoCo (ground-truth state): the WBIC holds four-foot stance while the torso
//! tracks a 6D trajectory, and refuses bad commands while the robot keeps standing.

use crate::common;

use common::Rig;
use locoman_control::wbic::{OrientationTarget, PointTarget, WbcError};
use locoman_model::spatial::{exp_so3, log_so3, Vec3};

#[test]
fn four_foot_stance_tracks_a_torso_trajectory() {
    let mut rig = Rig::standing();
    let (p0, r0) = rig.torso();
    let w = std::f64::consts::TAU / 4.0;
    let (amp_p, amp_r) = (Vec3::new(0.02, 0.02, 0.03), Vec3::new(0.08, 0.08, 0.1));
    let dt = rig.dt();
    let steps = (8.0 / dt).round() as usize;
    let (mut sum_p, mut sum_r) = (0.0, 0.0);
    let mut max_force_error = 0.0f64;
    let weight = rig.model.total_mass() * 9.81;
    for k in 0..steps {
        let t = k as f64 * dt;
        let (s, c) = (w * t).sin_cos();
        let mut cmd = rig.stance_command(p0, r0);
        cmd.torso_position = PointTarget {
            position: p0 + amp_p * s,
            velocity: amp_p * (w * c),
            acceleration: amp_p * (-w * w * s),
        };
        cmd.torso_orientation = OrientationTarget {
            rotation: exp_so3(&(amp_r * s)) * r0,
            angular_velocity: amp_r * (w * c),
            angular_acceleration: amp_r * (-w * w * s),
        };
        let out = rig.tick(&cmd).unwrap_or_else(|e| panic!("t = {t}: {e}"));
        let (p, r) = rig.torso();
        // Targets at the time the state is measured.
        let s1 = (w * (t + dt)).sin();
        sum_p += (p - (p0 + amp_p * s1)).norm();
        sum_r += log_so3(&(exp_so3(&(amp_r * s1)) * r0 * r.transpose())).norm();
        let total: f64 = out.contact_forces.iter().map(|f| f.z).sum();
        max_force_error = max_force_error.max((total - weight).abs());
    }
    let (mae_p, mae_r) = (sum_p / steps as f64, sum_r / steps as f64);
    println!("torso tracking over 8 s: MAE {:.2} mm, {:.4} rad; worst support-force error {max_force_error:.1} N", mae_p * 1e3, mae_r);
    assert!(mae_p <= 0.001, "position MAE {mae_p} m");
    assert!(mae_r <= 0.01, "orientation MAE {mae_r} rad");
}

#[test]
fn bad_commands_are_refused_and_the_last_safe_one_stands() {
    let mut rig = Rig::standing();
    let (p, r) = rig.torso();
    let good = rig.stance_command(p, r);
    let truth = rig.q();
    let v = vec![0.0; rig.model.nv];
    let first = rig.wbc.compute(&truth, &v, &good).unwrap().clone();
    // NaN target.
    let mut nan = good.clone();
    nan.torso_position.position.x = f64::NAN;
    assert!(matches!(
        rig.wbc.compute(&truth, &v, &nan),
        Err(WbcError::BadInput { .. })
    ));
    // A torso 40 cm away asks for Δq beyond the manipulation limit.
    let mut far = good.clone();
    far.torso_position.position.z += 0.4;
    assert!(matches!(
        rig.wbc.compute(&truth, &v, &far),
        Err(WbcError::Unsafe { .. })
    ));
    // A swing foot without a target.
    let mut lifted = good.clone();
    lifted.contacts[0] = false;
    assert!(matches!(
        rig.wbc.compute(&truth, &v, &lifted),
        Err(WbcError::BadInput { .. })
    ));
    assert_eq!(
        rig.wbc.last_safe(),
        Some(&first),
        "the last safe command stands"
    );
    // Holding still, the support forces carry the robot's weight within the friction pyramids.
    let weight = rig.model.total_mass() * 9.81;
    let total: f64 = first.contact_forces.iter().map(|f| f.z).sum();
    assert!(
        (total - weight).abs() < 0.02 * weight,
        "forces {total} N vs weight {weight} N"
    );
    for f in &first.contact_forces {
        assert!(
            f.z >= 0.0 && f.x.abs() <= 0.6 * f.z + 1e-9 && f.y.abs() <= 0.6 * f.z + 1e-9,
            "friction pyramid"
        );
    }
}
