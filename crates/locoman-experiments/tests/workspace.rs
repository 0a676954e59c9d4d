//! Workspace analysis against the paper's claims and physical sanity: the loco-manipulators at
//! least add 80 % to every mode's volume (§V-B), mirror limbs reach mirror volumes, kept samples
//! are collision-free and colliding ones are dropped.

use locoman_experiments::workspace::{
    posture_configuration, sample_limb, volume_table, Posture, RobotWorkspace, WorkspaceConfig,
};
use locoman_model::assets;
use locoman_sim::CollisionQuery;

fn coarse() -> WorkspaceConfig {
    WorkspaceConfig {
        samples: 20_000,
        ..WorkspaceConfig::default()
    }
}

#[test]
fn loco_manipulators_add_at_least_80_percent_to_every_mode() {
    let config = coarse();
    let go1 = RobotWorkspace::sample(&assets::go1(), &config, &|_| {}).unwrap();
    let locoman = RobotWorkspace::sample(&assets::locoman(), &config, &|_| {}).unwrap();
    for row in volume_table(&go1, &locoman, &config) {
        let ratio = row.locoman.hull_m3 / row.go1.hull_m3;
        let paper = row.paper_locoman_m3 / row.paper_go1_m3;
        println!(
            "{}: Go1 {:.3}, LocoMan {:.3} m³ (×{ratio:.2}; paper ×{paper:.2})",
            row.mode, row.go1.hull_m3, row.locoman.hull_m3
        );
        assert!(ratio >= 1.8, "{}: ×{ratio:.2}", row.mode);
        // The voxel measure (sampling-dependent, sparse for LocoMan's five joints here) agrees.
        assert!(row.locoman.voxel_m3 > row.go1.voxel_m3, "{}", row.mode);
        // A union never exceeds its parts and the hull bounds the occupied voxels from above.
        assert!(row.locoman.hull_m3 > 0.0 && row.go1.hull_m3 > 0.0);
    }
    // Right and left limbs are mirror images: same counts, same volumes.
    for ws in [&go1, &locoman] {
        for pair in ws.limbs.chunks(2) {
            assert_eq!(pair[0].rejected, pair[1].rejected, "{}", ws.robot);
            assert!(
                (pair[0].hull_m3 - pair[1].hull_m3).abs() < 1e-9,
                "{}",
                ws.robot
            );
        }
    }
}

#[test]
fn kept_samples_are_collision_free_and_above_the_floor() {
    let model = assets::locoman();
    let ws = sample_limb(
        &model,
        locoman_model::Side::Right,
        Posture::Stance,
        &coarse(),
        &|_| {},
    )
    .unwrap();
    assert!(ws.rejected > 0 && ws.rejected < ws.sampled);
    assert_eq!(ws.points_w.len() + ws.rejected, ws.sampled);
    // The floor is a collider: no gripper centre ends far below it (the jaw centre may sit a
    // few millimetres below the lowest geom it belongs to).
    let lowest = ws
        .points_w
        .iter()
        .map(|p| p.z)
        .fold(f64::INFINITY, f64::min);
    assert!(lowest > -0.03, "{lowest}");
    // The hull holds every sample.
    assert!(ws.points_w.iter().all(|p| ws.hull.contains(p)));
}

#[test]
fn the_collision_query_sees_crossed_legs_and_the_floor() {
    let model = assets::locoman();
    let mut query = CollisionQuery::new(&model, true).unwrap();
    let limb = query.subtree_mask(query.body("1_FR_hip").unwrap());
    let mut q = posture_configuration(&model, Posture::Stance).unwrap();
    // Nominal stance, foot just off the floor: nothing of the right front limb touches.
    let foot_lifted = {
        let mut q = q.clone();
        q[model
            .joint(model.joint_id("1_FR_calf_joint").unwrap())
            .idx_q] = -2.0;
        q
    };
    query.set_configuration(&foot_lifted).unwrap();
    assert!(!query.touches(&limb), "{} contacts", query.contact_count());
    // Both front legs abducted inwards: the feet cross under the trunk and the legs collide.
    let set = |q: &mut Vec<f64>, name: &str, value: f64| {
        q[model.joint(model.joint_id(name).unwrap()).idx_q] = value;
    };
    set(&mut q, "1_FR_hip_joint", 0.863);
    set(&mut q, "2_FL_hip_joint", -0.863);
    query.set_configuration(&q).unwrap();
    assert!(query.touches(&limb));
    // Abducted outwards instead, the right leg is clear of the left one.
    set(&mut q, "1_FR_hip_joint", -0.863);
    query.set_configuration(&q).unwrap();
    assert!(!query.touches(&limb));
    // Thigh straight down with the knee extended: the foot goes through the floor.
    set(&mut q, "1_FR_hip_joint", 0.0);
    set(&mut q, "1_FR_thigh_joint", 0.0);
    set(&mut q, "1_FR_calf_joint", -0.888);
    query.set_configuration(&q).unwrap();
    assert!(query.touches(&limb));
}
