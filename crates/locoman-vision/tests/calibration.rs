//! Rig calibration on the synthetic rig: a tag board rendered at known poses into three cameras
//! with known (distorted) intrinsics; `calibrate_rig` recovers each camera's intrinsics and
//! distortion and every camera's pose in the world defined by the board lying on a table.

use locoman_model::spatial::{log_so3, rpy_to_matrix, Se3, Vec3};
use locoman_vision::calibrate::{calibrate_rig, rig_toml, Board};
use locoman_vision::render::{render, Patterns, RenderSettings};
use locoman_vision::shell::ShellSet;
use locoman_vision::synthetic::board_session;
use locoman_vision::{DetectorSettings, Rig, TagDetector};
use nalgebra::Vector2;

#[test]
fn a_tag_board_calibrates_the_rig_intrinsics_distortion_and_poses() {
    let board = Board::builtin();
    let shells = ShellSet::new(vec![board.shell().unwrap()]).unwrap();
    let patterns = Patterns::of(&shells).unwrap();
    let rig = Rig::calibration();
    // Frame 0: the board flat on a table 0.8 m up, face up: the world frame's. Then 24 frames
    // of it held up facing the cameras, moved and turned.
    let table = 0.8;
    let poses = board_session(table, 24);
    let mut detector = TagDetector::new(board.family, DetectorSettings::default()).unwrap();
    let views: Vec<Vec<_>> = rig
        .cameras
        .iter()
        .map(|cam| {
            poses
                .iter()
                .enumerate()
                .map(|(f, p)| {
                    let image = render(
                        cam,
                        &shells,
                        &[Some(*p)],
                        &patterns,
                        &RenderSettings::default(),
                        &[],
                        f as u64,
                    );
                    detector.detect(&image).unwrap()
                })
                .collect()
        })
        .collect();
    for (cam, v) in rig.cameras.iter().zip(&views) {
        let counts: Vec<usize> = v.iter().map(|d| d.len()).collect();
        println!("{}: tags seen per frame {counts:?}", cam.name);
    }
    let names: Vec<String> = rig.cameras.iter().map(|c| c.name.clone()).collect();
    let res: Vec<[u32; 2]> = rig.cameras.iter().map(|c| c.resolution).collect();
    let cal = calibrate_rig(&board, &names, &res, &views, 0, table).unwrap();
    println!(
        "intrinsics RMS {:?} px, rig RMS {:.3} px",
        cal.intrinsics_rms_px, cal.rig_rms_px
    );
    assert!(cal.rig_rms_px < 0.3, "{}", cal.rig_rms_px);
    // The calibrated world is the table board's frame raised by its height: its origin lies
    // under the board's centre, which is 0.3 m along x in the true world.
    let board_world = Se3::new(rpy_to_matrix(0.0, 0.0, 0.0), Vec3::new(-0.3, 0.0, 0.0));
    for (truth, got) in rig.cameras.iter().zip(&cal.cameras) {
        let (t, g) = (truth.intrinsics, got.intrinsics);
        // The camera as a whole, intrinsics and pose together (they trade off: a principal
        // point a pixel off is a milliradian of turn): points of the working volume through the
        // calibrated camera, against where the true one puts them.
        let (mut worst, mut sq, mut count) = (0.0f64, 0.0, 0);
        for i in -3..=3 {
            for j in -3..=3 {
                for k in -2..=2 {
                    let p = Vec3::new(0.3 + 0.1 * i as f64, 0.15 * j as f64, 1.05 + 0.1 * k as f64);
                    let (Some(a), Some(b)) =
                        (truth.project(&p), got.project(&board_world.act_point(&p)))
                    else {
                        continue;
                    };
                    if !truth.sees(&a, 0.0) {
                        continue;
                    }
                    let e = (a - b).norm();
                    worst = worst.max(e);
                    sq += e * e;
                    count += 1;
                }
            }
        }
        let rms = (sq / count as f64).sqrt();
        let expected = board_world * truth.world_from_camera;
        let dp = (got.world_from_camera.translation - expected.translation).norm();
        let dr = log_so3(&(expected.rotation.transpose() * got.world_from_camera.rotation)).norm();
        println!(
            "{}: focal {:.2?} (true {:?}), principal {:.2?} (true {:?}), the working volume's points {rms:.3} px RMS off, {worst:.3} px at most; pose off by {:.2} mm, {:.5} rad",
            got.name, g.focal, t.focal, g.principal, t.principal, dp * 1e3, dr
        );
        assert!(
            (g.focal[0] / t.focal[0] - 1.0).abs() < 0.005
                && (g.focal[1] / t.focal[1] - 1.0).abs() < 0.005
        );
        assert!((Vector2::from(g.principal) - Vector2::from(t.principal)).norm() < 3.0);
        assert!(rms < 0.5 && worst < 1.0, "{rms} px RMS, {worst} px at most");
        assert!(dp < 0.005 && dr < 0.005, "{dp} m, {dr} rad");
    }
    // The rig file written from it reads back as the same rig.
    let back = Rig::from_toml(&rig_toml(&cal.cameras)).unwrap();
    for (a, b) in back.cameras.iter().zip(&cal.cameras) {
        assert_eq!(a.intrinsics, b.intrinsics);
        assert!((a.world_from_camera.translation - b.world_from_camera.translation).norm() < 1e-12);
    }
}
