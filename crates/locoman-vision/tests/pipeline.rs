//! The vision pipeline on the synthetic rig: tags drawn by our renderer at known poses are found
//! by the AprilTag detector where the camera model puts them, and the shells' multi-view poses
//! come back within the bounds.

use locoman_model::spatial::{rpy_to_matrix, Se3, Vec3};
use locoman_vision::render::{render, Occluder, Patterns, RenderSettings};
use locoman_vision::shell::BodyPart;
use locoman_vision::{DetectorSettings, Rig, ShellSet, TagDetector};

/// Poses of the five shells in front of the rig: torso at the origin facing +x, palms and
/// thumbs where hands work.
fn operator(jitter: [f64; 6]) -> Vec<Option<Se3>> {
    let shells = ShellSet::builtin();
    let [dx, dy, dz, r, p, y] = jitter;
    shells
        .shells
        .iter()
        .map(|s| {
            let (pos, rpy) = match s.part {
                BodyPart::Torso => ([0.0, 0.0, 1.25], [0.0, 0.0, 0.0]),
                BodyPart::RightPalm => ([0.35, -0.2, 1.05], [0.0, -0.5, 0.0]),
                BodyPart::LeftPalm => ([0.35, 0.2, 1.05], [0.0, -0.5, 0.0]),
                BodyPart::RightThumb => ([0.36, -0.11, 1.03], [0.4, -0.6, 0.3]),
                BodyPart::LeftThumb => ([0.36, 0.11, 1.03], [-0.4, -0.6, -0.3]),
            };
            Some(Se3::new(
                rpy_to_matrix(rpy[0] + r, rpy[1] + p, rpy[2] + y),
                Vec3::new(pos[0] + dx, pos[1] + dy, pos[2] + dz),
            ))
        })
        .collect()
}

#[test]
fn detected_corners_are_where_the_camera_model_puts_them() {
    let rig = Rig::builtin();
    let shells = ShellSet::builtin();
    let patterns = Patterns::of(&shells).unwrap();
    let poses = operator([0.0; 6]);
    let clean = RenderSettings {
        blur_px: 0.0,
        noise: 0.0,
        ..RenderSettings::default()
    };
    let mut detector = TagDetector::new(shells.family, DetectorSettings::default()).unwrap();
    let mut worst: f64 = 0.0;
    let mut found = 0;
    let mut bias = nalgebra::Vector2::zeros();
    let mut errs = Vec::new();
    for cam in &rig.cameras {
        let image = render(cam, &shells, &poses, &patterns, &clean, &[], 0);
        let detections = detector.detect(&image).unwrap();
        for d in &detections {
            let (s, tag) = shells.tag(d.id).expect("only the shells' tags");
            let pose = poses[s].unwrap();
            for k in 0..4 {
                let truth = cam.project(&pose.act_point(&tag.corners[k])).unwrap();
                worst = worst.max((truth - d.corners[k]).norm());
                bias += d.corners[k] - truth;
                errs.push((truth - d.corners[k]).norm());
            }
            found += 1;
        }
        println!("{}: {} tags", cam.name, detections.len());
    }
    errs.sort_by(f64::total_cmp);
    println!(
        "{found} tags, worst corner {worst:.3} px, mean offset {:?}, median {:.3}",
        bias / (4.0 * found as f64),
        errs[errs.len() / 2]
    );
    assert!(found >= 40, "{found}");
    let bias = bias / (4.0 * found as f64);
    assert!(
        bias.norm() < 0.05,
        "corners offset by {bias:?} px on average"
    );
    assert!(
        errs[errs.len() / 2] < 0.2 && worst < 0.75,
        "median {} px, worst {worst} px",
        errs[errs.len() / 2]
    );
}

/// Per shell, the position (m) and rotation (rad) errors of its multi-view pose over `frames`
/// operator poses; how many shell-frames were not tracked; the reported position deviations.
type Errors = (Vec<(Vec<f64>, Vec<f64>)>, usize, Vec<f64>);

/// `occluders[k]`: what covers camera `k`'s view (none past the list's end).
fn pose_errors(settings: &RenderSettings, frames: usize, occluders: &[Vec<Occluder>]) -> Errors {
    use locoman_model::spatial::log_so3;
    use locoman_vision::{Tracker, TrackerSettings};
    let rig = Rig::builtin();
    let shells = ShellSet::builtin();
    let patterns = Patterns::of(&shells).unwrap();
    let mut tracker = Tracker::new(
        rig.clone(),
        shells.clone(),
        TrackerSettings {
            smoothing_s: 0.0,
            hold_s: 0.0,
            ..TrackerSettings::standard()
        },
    )
    .unwrap();
    let mut errors = vec![(Vec::new(), Vec::new()); shells.shells.len()];
    let (mut lost, mut stds) = (0, Vec::new());
    for f in 0..frames {
        let a = f as f64;
        let jitter = [
            0.05 * (0.7 * a).sin(),
            0.05 * (1.1 * a).cos(),
            0.04 * (0.9 * a).sin(),
            0.3 * (0.5 * a).sin(),
            0.3 * (0.8 * a).cos(),
            0.4 * (0.6 * a).sin(),
        ];
        let poses = operator(jitter);
        let images: Vec<_> = rig
            .cameras
            .iter()
            .enumerate()
            .map(|(k, cam)| {
                let blocked = occluders.get(k).map_or(&[][..], |o| o.as_slice());
                render(cam, &shells, &poses, &patterns, settings, blocked, f as u64)
            })
            .collect();
        tracker.process(f as f64 / 30.0, &images).unwrap();
        for (s, truth) in poses.iter().enumerate() {
            let truth = truth.unwrap();
            match tracker.tracks()[s] {
                Some(t) => {
                    let e = t.world_from_shell;
                    errors[s].0.push((e.translation - truth.translation).norm());
                    errors[s]
                        .1
                        .push(log_so3(&(truth.rotation.transpose() * e.rotation)).norm());
                    if let Some(m) = t.measured {
                        stds.push(m.std_position_m);
                    }
                }
                None => lost += 1,
            }
        }
    }
    (errors, lost, stds)
}

/// Each shell's median position and rotation error, printed, and the worst position error.
fn medians(label: &str, errors: &[(Vec<f64>, Vec<f64>)]) -> Vec<(f64, f64)> {
    let shells = ShellSet::builtin();
    errors
        .iter()
        .zip(&shells.shells)
        .map(|((p, r), s)| {
            let worst = p.iter().copied().fold(0.0, f64::max);
            let m = (median(p.clone()), median(r.clone()));
            println!(
                "{label}: {:>11}: {:.2} mm (worst {:.2}), {:.4} rad",
                s.name,
                m.0 * 1e3,
                worst * 1e3,
                m.1
            );
            m
        })
        .collect()
}

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

/// Three 1280 × 720 cameras 1.5 m away, blur, sensor noise and uneven lighting: every shell
/// tracked in every frame, each shell's median pose error ≤ 2 mm and ≤ 0.01 rad (issue #16).
#[test]
fn three_cameras_give_every_shell_within_2_mm_and_10_mrad() {
    let settings = RenderSettings {
        blur_px: 0.7,
        noise: 3.0,
        gain: 0.8,
        ramp: 0.4,
        ..RenderSettings::default()
    };
    let (errors, lost, stds) = pose_errors(&settings, 12, &[]);
    println!(
        "lost {lost}, reported position std median {:.2} mm",
        median(stds) * 1e3
    );
    assert_eq!(lost, 0);
    for (mp, mr) in medians("three cameras", &errors) {
        assert!(mp <= 0.002 && mr <= 0.01, "{mp} m, {mr} rad");
    }
}

/// One of the three cameras covered (the front one, which sees the most): every shell is still
/// tracked from the other two, within the same bounds.
#[test]
fn with_one_camera_covered_every_shell_is_still_tracked() {
    tracked_within_bounds_behind(
        "front covered",
        Occluder {
            rect: [0.0, 0.0, 1280.0, 720.0],
            level: 60.0,
        },
    );
}

/// Six frames with `occluder` in front of the front camera (blur 0.7 px, noise 3): every shell
/// tracked in every frame, each one's median error within 2 mm / 0.01 rad.
fn tracked_within_bounds_behind(label: &str, occluder: Occluder) {
    let settings = RenderSettings {
        blur_px: 0.7,
        noise: 3.0,
        ..RenderSettings::default()
    };
    let (errors, lost, _) = pose_errors(&settings, 6, &[vec![occluder]]);
    assert_eq!(lost, 0);
    for (mp, mr) in medians(label, &errors) {
        assert!(mp <= 0.002 && mr <= 0.01, "{mp} m, {mr} rad");
    }
}

/// Every camera covered: each shell holds its last pose for the hold time (marked as not seen),
/// then is dropped, and the human-motion frame then has no pose for it (so the teleop watchdog
/// takes over, as for a silent network client).
#[test]
fn lost_shells_hold_their_last_pose_then_drop_out() {
    use locoman_vision::{Tracker, TrackerSettings};
    let rig = Rig::builtin();
    let shells = ShellSet::builtin();
    let patterns = Patterns::of(&shells).unwrap();
    let settings = TrackerSettings::standard();
    let mut tracker = Tracker::new(rig.clone(), shells.clone(), settings).unwrap();
    let poses = operator([0.0; 6]);
    let cover = [Occluder {
        rect: [0.0, 0.0, 1280.0, 720.0],
        level: 60.0,
    }];
    let fps = 30.0;
    let mut last_seen = None;
    for k in 0..16 {
        let t = k as f64 / fps;
        let blind = k >= 4;
        let images: Vec<_> = rig
            .cameras
            .iter()
            .map(|c| {
                let o: &[Occluder] = if blind { &cover } else { &[] };
                render(
                    c,
                    &shells,
                    &poses,
                    &patterns,
                    &RenderSettings::default(),
                    o,
                    k,
                )
            })
            .collect();
        tracker.process(t, &images).unwrap();
        let frame = tracker.human_frame(true);
        if !blind {
            assert!(tracker
                .tracks()
                .iter()
                .all(|t| t.is_some_and(|t| t.measured.is_some())));
            last_seen = Some((t, tracker.pose_of(BodyPart::RightPalm).unwrap()));
        } else if t - last_seen.unwrap().0 <= settings.hold_s {
            for track in tracker.tracks() {
                let track = track.expect("held");
                assert!(track.measured.is_none(), "held, not seen");
            }
            let held = tracker.pose_of(BodyPart::RightPalm).unwrap();
            assert_eq!(held, last_seen.unwrap().1, "the last pose, unchanged");
            assert!(frame.right_palm.is_some());
        } else {
            assert!(
                tracker.tracks().iter().all(|t| t.is_none()),
                "dropped at {t}"
            );
            assert!(frame.right_palm.is_none() && frame.torso.is_none());
        }
    }
}

/// Partial occlusion: an arm across the front camera's view, over the hands (a grey bar over
/// some of their tags): every shell is still tracked within the same bounds. (With the left
/// camera's middle covered too, so that the thumbs are seen by one camera only, their median
/// error grew to 3.2 and 6.2 mm: a lone small tag gives depth poorly; docs/teleop.md.)
#[test]
fn with_part_of_a_view_covered_every_shell_is_still_tracked() {
    tracked_within_bounds_behind(
        "partly covered",
        Occluder {
            rect: [0.0, 400.0, 1280.0, 560.0],
            level: 80.0,
        },
    );
}
