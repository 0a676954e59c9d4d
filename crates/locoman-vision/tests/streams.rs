//! Raw grey frame streams (what `ffmpeg -f rawvideo -pix_fmt gray` writes from a camera or a
//! video file) through the tracker: from a file every frame in order, live only each camera's
//! newest.

use locoman_model::spatial::log_so3;
use locoman_vision::input::VisionSource;
use locoman_vision::render::{render, Patterns, RenderSettings};
use locoman_vision::stream::{append_raw, StreamSet};
use locoman_vision::synthetic::OperatorMotion;
use locoman_vision::{GrayImage, Rig, ShellSet, Tracker, TrackerSettings};

fn temp_dir(name: &str) -> std::path::PathBuf {
    let dir = std::env::temp_dir().join(format!("locoman-streams-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

/// Ten frames of the operator's motion written as three raw streams (a recorded video, as it
/// were) come back in order, every shell tracked in every frame, the median error within
/// 2 mm / 0.01 rad of the truth.
#[test]
fn raw_streams_from_files_are_tracked_frame_by_frame() {
    let rig = Rig::builtin();
    let shells = ShellSet::builtin();
    let patterns = Patterns::of(&shells).unwrap();
    let motion = OperatorMotion {
        clutch_from_s: 0.0,
        ..OperatorMotion::default()
    };
    let dir = temp_dir("files");
    let frames = 10;
    for k in 0..frames {
        let t = k as f64 / 15.0;
        let poses: Vec<_> = shells
            .shells
            .iter()
            .map(|s| Some(motion.pose(s.part, t)))
            .collect();
        let images: Vec<GrayImage> = rig
            .cameras
            .iter()
            .map(|c| {
                render(
                    c,
                    &shells,
                    &poses,
                    &patterns,
                    &RenderSettings::default(),
                    &[],
                    k,
                )
            })
            .collect();
        append_raw(&dir, &rig, &images).unwrap();
    }
    // A torn last frame (a capture cut short) is not a frame.
    std::fs::OpenOptions::new()
        .append(true)
        .open(dir.join("front.gray"))
        .and_then(|mut f| std::io::Write::write_all(&mut f, &[0u8; 1000]))
        .unwrap();
    let paths: Vec<_> = rig
        .cameras
        .iter()
        .map(|c| dir.join(format!("{}.gray", c.name)))
        .collect();
    let set = StreamSet::open(&rig, &paths, false).unwrap();
    let tracker = Tracker::new(
        rig.clone(),
        shells.clone(),
        TrackerSettings {
            smoothing_s: 0.0,
            ..TrackerSettings::standard()
        },
    )
    .unwrap();
    let mut source = VisionSource::from_streams(tracker, set, None);
    let mut k = 0;
    let (mut dp, mut dr) = (Vec::new(), Vec::new());
    while let Some(frame) = source.next_frame() {
        let frame = frame.unwrap();
        assert!(frame.human.clutch, "held engaged");
        assert_eq!(frame.tracked, 5, "frame {k}");
        for (shell, pose) in shells.shells.iter().zip(&frame.shells) {
            let truth = motion.pose(shell.part, k as f64 / 15.0);
            let p = pose.unwrap();
            dp.push((p.translation - truth.translation).norm());
            dr.push(log_so3(&(truth.rotation.transpose() * p.rotation)).norm());
        }
        k += 1;
    }
    std::fs::remove_dir_all(&dir).ok();
    dp.sort_by(f64::total_cmp);
    dr.sort_by(f64::total_cmp);
    let (mp, mr) = (dp[dp.len() / 2], dr[dr.len() / 2]);
    let worst = (dp[dp.len() - 1], dr[dr.len() - 1]);
    println!(
        "{k} frames; median error {:.2} mm, {:.4} rad; worst {:.2} mm, {:.4} rad",
        mp * 1e3,
        mr,
        worst.0 * 1e3,
        worst.1
    );
    assert_eq!(k, frames as usize, "every whole frame, the torn one not");
    assert!(mp < 0.002 && mr < 0.01, "median {mp} m, {mr} rad");
    assert!(worst.0 < 0.005 && worst.1 < 0.1, "worst {worst:?}");
}

/// Live, a camera's reader keeps only its newest frame: five frames written before the first
/// is taken give the fifth, and the stream's end ends the set.
#[test]
fn a_live_stream_hands_over_its_newest_frame() {
    let rig = Rig::from_toml("[[camera]]\nname = \"a\"\nresolution = [64, 48]\nfocal = [50.0, 50.0]\nprincipal = [32.0, 24.0]\nposition = [1.0, 0.0, 1.0]\nlook_at = [0.0, 0.0, 1.0]\n").unwrap();
    let dir = temp_dir("live");
    for level in 1..=5u8 {
        append_raw(&dir, &rig, &[GrayImage::filled(64, 48, level)]).unwrap();
    }
    let mut set = StreamSet::open(&rig, &[dir.join("a.gray")], true).unwrap();
    std::thread::sleep(std::time::Duration::from_millis(200));
    let frame = set.next_set().unwrap().unwrap();
    assert_eq!(frame[0].data[0], 5, "the newest frame");
    assert!(set.next_set().is_none(), "the stream has ended");
    let e = StreamSet::open(&rig, &[dir.join("missing.gray")], true)
        .unwrap_err()
        .to_string();
    assert!(e.contains("missing.gray"), "{e}");
    let e = StreamSet::open_named(&rig, &[("b".into(), dir.join("a.gray"))], true)
        .unwrap_err()
        .to_string();
    assert!(e.contains("`b`"), "{e}");
    std::fs::remove_dir_all(&dir).ok();
}
