//! Spatial algebra invariants (property tests).

use locoman_model::spatial::{
    exp_so3, log_so3, matrix_to_quat_xyzw, matrix_to_rpy, quat_xyzw_to_matrix, rpy_to_matrix,
    Force, Inertia, Mat3, Motion, Se3, Vec3,
};
use proptest::prelude::*;

fn vec3(b: f64) -> impl Strategy<Value = Vec3> {
    (-b..b, -b..b, -b..b).prop_map(|(x, y, z)| Vec3::new(x, y, z))
}

fn se3() -> impl Strategy<Value = Se3> {
    (vec3(3.0), vec3(2.0)).prop_map(|(w, p)| Se3::new(exp_so3(&w), p))
}

proptest! {
    #[test]
    fn rpy_round_trip(r in -3.1f64..3.1, p in -1.5f64..1.5, y in -3.1f64..3.1) {
        let m = rpy_to_matrix(r, p, y);
        let back = matrix_to_rpy(&m);
        prop_assert!((rpy_to_matrix(back.x, back.y, back.z) - m).amax() < 1e-12);
        // R = Rz(yaw) Ry(pitch) Rx(roll).
        let rz = exp_so3(&Vec3::new(0.0, 0.0, y));
        let ry = exp_so3(&Vec3::new(0.0, p, 0.0));
        let rx = exp_so3(&Vec3::new(r, 0.0, 0.0));
        prop_assert!((rz * ry * rx - m).amax() < 1e-12);
    }

    #[test]
    fn exp_log_round_trip(w in vec3(1.8)) {
        let r = exp_so3(&w);
        prop_assert!((r.transpose() * r - Mat3::identity()).amax() < 1e-12);
        prop_assert!((r.determinant() - 1.0).abs() < 1e-12);
        prop_assert!((log_so3(&r) - w).amax() < 1e-10);
    }

    #[test]
    fn quaternion_round_trip(w in vec3(1.8)) {
        let r = exp_so3(&w);
        let [x, y, z, qw] = matrix_to_quat_xyzw(&r);
        prop_assert!((quat_xyzw_to_matrix(x, y, z, qw) - r).amax() < 1e-12);
    }

    #[test]
    fn se3_inverse_and_actions(a in se3(), b in se3(), v in vec3(2.0), w in vec3(2.0), f in vec3(5.0), n in vec3(5.0)) {
        let id = a * a.inverse();
        prop_assert!((id.rotation - Mat3::identity()).amax() < 1e-12 && id.translation.amax() < 1e-12);
        let m = Motion::new(v, w);
        let back = a.act_inv_motion(&a.act_motion(&m));
        prop_assert!((back.to_vector() - m.to_vector()).amax() < 1e-12);
        // Composition acts as the product of the actions.
        let lhs = (a * b).act_motion(&m);
        let rhs = a.act_motion(&b.act_motion(&m));
        prop_assert!((lhs.to_vector() - rhs.to_vector()).amax() < 1e-10);
        // Power is frame-independent: ⟨X v, X* f⟩ = ⟨v, f⟩.
        let force = Force::new(f, n);
        prop_assert!((a.act_motion(&m).dot(&a.act_force(&force)) - m.dot(&force)).abs() < 1e-10);
        // The 6×6 matrices agree with the actions.
        prop_assert!((a.action_matrix() * m.to_vector() - a.act_motion(&m).to_vector()).amax() < 1e-10);
        prop_assert!((a.force_action_matrix() * force.to_vector() - a.act_force(&force).to_vector()).amax() < 1e-10);
    }

    #[test]
    fn inertia_transform_and_sum(a in se3(), c1 in vec3(0.3), c2 in vec3(0.3), v in vec3(2.0), w in vec3(2.0), m1 in 0.1f64..5.0, m2 in 0.1f64..5.0) {
        let i1 = Inertia::new(m1, c1, Mat3::from_diagonal(&Vec3::new(0.1, 0.2, 0.15)));
        let i2 = Inertia::new(m2, c2, Mat3::from_diagonal(&Vec3::new(0.05, 0.02, 0.04)));
        let twist = Motion::new(v, w);
        // Momentum of the union = sum of momenta; transforming commutes with the product.
        let sum = i1 + i2;
        let lhs = sum.mul_motion(&twist).to_vector();
        let rhs = i1.mul_motion(&twist).to_vector() + i2.mul_motion(&twist).to_vector();
        prop_assert!((lhs - rhs).amax() < 1e-10);
        let moved = i1.transformed(&a).mul_motion(&a.act_motion(&twist));
        prop_assert!((moved.to_vector() - a.act_force(&i1.mul_motion(&twist)).to_vector()).amax() < 1e-10);
        prop_assert!((sum.to_matrix() * twist.to_vector() - lhs).amax() < 1e-10);
    }
}
