//! `locoman demo` writes a report that a real browser renders: headless Chromium (Debian's
//! `chromium`, which `cargo xtask setup` installs) loads `report.html` from disk, with no
//! network, and the screenshot must show the 3D replay (robot-blue pixels in the canvas) and the
//! plots (many colours), not a blank page.

use std::path::{Path, PathBuf};
use std::process::Command;

fn chromium() -> PathBuf {
    let candidates = [
        std::env::var("CHROMIUM").unwrap_or_default(),
        "/usr/bin/chromium".into(),
        "/usr/bin/chromium-browser".into(),
    ];
    candidates
        .iter()
        .map(PathBuf::from)
        .find(|p| p.is_file())
        .expect("headless Chromium is needed: `cargo xtask setup` installs Debian's chromium, or set CHROMIUM")
}

/// Screenshot of `page` (with `query`) at 1400 × 1000, as RGBA rows.
fn screenshot(page: &Path, query: &str, out: &Path) -> (usize, usize, Vec<u8>) {
    let profile = out.with_extension("profile");
    let status = Command::new(chromium())
        .args([
            "--headless",
            "--no-sandbox",
            "--disable-gpu",
            "--disable-quic",
            "--no-first-run",
            "--disable-background-networking",
            "--disable-component-update",
            "--disable-sync",
            "--window-size=1400,1000",
            "--virtual-time-budget=5000",
        ])
        .arg(format!("--user-data-dir={}", profile.display()))
        .arg(format!("--screenshot={}", out.display()))
        .arg(format!("file://{}{query}", page.display()))
        .output()
        .expect("chromium runs");
    assert!(
        status.status.success(),
        "{}",
        String::from_utf8_lossy(&status.stderr)
    );
    std::fs::remove_dir_all(&profile).ok();
    let decoder = png::Decoder::new(std::io::BufReader::new(std::fs::File::open(out).unwrap()));
    let mut reader = decoder.read_info().unwrap();
    let mut buf = vec![0; reader.output_buffer_size()];
    let info = reader.next_frame(&mut buf).unwrap();
    let channels = info.color_type.samples();
    let rgba = buf[..info.buffer_size()]
        .chunks(channels)
        .flat_map(|p| [p[0], p[1], p[2], 255])
        .collect();
    (info.width as usize, info.height as usize, rgba)
}

#[test]
fn the_demo_report_renders_in_headless_chromium() {
    let dir = std::env::temp_dir().join(format!("locoman-report-{}", std::process::id()));
    let out = Command::new(env!("CARGO_BIN_EXE_locoman"))
        .args(["demo", "--duration", "6", "--out"])
        .arg(&dir)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let page = dir.join("report.html");
    let html = std::fs::read_to_string(&page).unwrap();
    // Self-contained: no script or style is fetched from anywhere.
    assert!(!html.contains("src=\"http") && !html.contains("href=\"http"));
    assert!(html.contains("<svg") && html.contains("\"frames\":["));
    let shot = dir.join("shot.png");
    let (w, h, rgba) = screenshot(&page.canonicalize().unwrap(), "?frame=100", &shot);
    assert!(w >= 1000 && h >= 800, "{w}×{h}");
    let pixel = |x: usize, y: usize| &rgba[4 * (y * w + x)..4 * (y * w + x) + 3];
    // The canvas (top left, 900 × 560 from about (16, 50)) shows the robot in its blue.
    let mut blue = 0;
    for y in 60..600 {
        for x in 20..910 {
            let p = pixel(x, y);
            if p[2] > 150 && p[0] < 90 && p[1] < 130 {
                blue += 1;
            }
        }
    }
    assert!(blue > 2000, "only {blue} robot pixels in the replay canvas");
    let mut colours = std::collections::HashSet::new();
    for y in (0..h).step_by(3) {
        for x in (0..w).step_by(3) {
            colours.insert(pixel(x, y).to_vec());
        }
    }
    assert!(
        colours.len() > 100,
        "{} colours: a blank page?",
        colours.len()
    );
    std::fs::remove_dir_all(&dir).ok();
}
