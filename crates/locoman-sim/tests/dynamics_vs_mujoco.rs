//! Our rigid-body dynamics against MuJoCo's at the same states: mass matrix and bias forces
//! (Coriolis, centrifugal, gravity) agree to 1e-8 relative, for LocoMan and Go1 (floating base)
//! and the rail arm test tree (fixed and floating base: prismatic, continuous and unaligned axes).

use locoman_dynamics::algorithm::{crba, rnea};
use locoman_dynamics::sampling::random_state;
use locoman_dynamics::Data;
use locoman_model::{assets, load_urdf_file, BaseKind, Model};
use locoman_sim::{MjcfOptions, MujocoModel};
use rand::SeedableRng;

fn compare(model: &Model, label: &str) {
    let mut sim = MujocoModel::new(model, &MjcfOptions::rigid_body_only())
        .unwrap_or_else(|e| panic!("{label}: {e}"));
    let mut data = Data::new(model);
    let mut rng = rand::rngs::Xoshiro256PlusPlus::seed_from_u64(21);
    let n = model.nv;
    for s in 0..50 {
        let (q, v, _) = random_state(model, &mut rng);
        sim.set_state(&q, &v).unwrap();
        let m = crba::crba(model, &mut data, &q).unwrap().clone();
        let h = rnea::nonlinear_effects(model, &mut data, &q, &v)
            .unwrap()
            .clone();
        let m_mj = sim.mass_matrix();
        let h_mj = sim.bias_forces();
        let m_scale = m.amax();
        for r in 0..n {
            for c in 0..n {
                let (a, b) = (m[(r, c)], m_mj[r * n + c]);
                assert!(
                    (a - b).abs() <= 1e-8 * m_scale,
                    "{label} state {s}: M[{r},{c}] ours {a} vs MuJoCo {b}"
                );
            }
        }
        let h_scale = h.amax().max(1e-3);
        for r in 0..n {
            assert!(
                (h[r] - h_mj[r]).abs() <= 1e-8 * h_scale,
                "{label} state {s}: h[{r}] ours {} vs MuJoCo {}",
                h[r],
                h_mj[r]
            );
        }
    }
}

#[test]
fn locoman_matches_mujoco() {
    compare(&assets::locoman(), "locoman");
}

#[test]
fn go1_matches_mujoco() {
    compare(&assets::go1(), "go1");
}

#[test]
fn rail_arm_matches_mujoco() {
    let arm = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../../tests/data/urdf/rail_arm.urdf"
    );
    compare(
        &load_urdf_file(arm, BaseKind::Fixed).unwrap(),
        "rail arm (fixed)",
    );
    compare(
        &load_urdf_file(arm, BaseKind::Floating).unwrap(),
        "rail arm (floating)",
    );
}

#[test]
fn full_scene_with_geoms_compiles() {
    let sim = MujocoModel::new(&assets::locoman(), &MjcfOptions::default()).unwrap();
    assert!(
        sim.mjcf.contains("1_FR_foot_collision"),
        "foot spheres become geoms"
    );
    assert!(sim.mjcf.contains(r#"type="plane""#));
}

#[test]
fn armature_adds_to_the_joint_diagonal() {
    use locoman_dynamics::algorithm::crba;
    let model = assets::locoman();
    let options = MjcfOptions {
        armature: 0.01,
        ..MjcfOptions::rigid_body_only()
    };
    let mut sim = MujocoModel::new(&model, &options).unwrap();
    let q = assets::standing_configuration(&model, 0.3);
    sim.set_state(&q, &vec![0.0; model.nv]).unwrap();
    let mut data = Data::new(&model);
    let m = crba::crba(&model, &mut data, &q).unwrap().clone();
    let m_mj = sim.mass_matrix();
    let n = model.nv;
    for k in 0..n {
        let expected = m[(k, k)] + if k >= 6 { 0.01 } else { 0.0 };
        assert!(
            (m_mj[k * n + k] - expected).abs() < 1e-10,
            "dof {k}: {} vs {expected}",
            m_mj[k * n + k]
        );
    }
}
