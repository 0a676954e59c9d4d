//! The `locoman` binary end to end: model summary, dynamics JSON (checked against the committed
//! Pinocchio reference), benchmarks, and clear errors with a non-zero exit on bad input.

use std::io::{Read, Write};
use std::process::{Command, Stdio};

fn locoman(args: &[&str], stdin: Option<&str>) -> (bool, String, String) {
    let mut child = Command::new(env!("CARGO_BIN_EXE_locoman"))
        .args(args)
        .env("RUST_BACKTRACE", "0")
        .stdin(Stdio::piped())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("locoman starts");
    if let Some(text) = stdin {
        child
            .stdin
            .take()
            .unwrap()
            .write_all(text.as_bytes())
            .unwrap();
    } else {
        drop(child.stdin.take());
    }
    let out = child.wait_with_output().unwrap();
    (
        out.status.success(),
        String::from_utf8(out.stdout).unwrap(),
        String::from_utf8(out.stderr).unwrap(),
    )
}

fn repo(path: &str) -> String {
    format!("{}/../../{path}", env!("CARGO_MANIFEST_DIR"))
}

#[test]
fn model_summary_lists_joints_limits_frames_and_mass() {
    let (ok, out, err) = locoman(&["model"], None);
    assert!(ok, "{err}");
    assert!(out.contains("total mass 13.2779 kg"), "{out}");
    assert!(out.contains("nq = 25, nv = 24"));
    for needle in [
        "1_FR_joint_3",
        "4_RL_calf_joint",
        "-2.818",
        "35.550",
        "1_FR_eef",
        "4_RL_foot",
    ] {
        assert!(out.contains(needle), "missing {needle}");
    }
    let (ok, out, _) = locoman(&["model", "--robot", "go1"], None);
    assert!(ok && out.contains("total mass 13.0994 kg"), "{out}");
}

#[test]
fn dynamics_random_states_are_self_consistent() {
    let (ok, out, err) = locoman(&["dynamics", "--random", "3", "--seed", "5"], None);
    assert!(ok, "{err}");
    let lines: Vec<serde_json::Value> = out
        .lines()
        .map(|l| serde_json::from_str(l).unwrap())
        .collect();
    assert_eq!(lines.len(), 3);
    for s in &lines {
        let a: Vec<f64> = serde_json::from_value(s["a"].clone()).unwrap();
        let ddq: Vec<f64> = serde_json::from_value(s["ddq"].clone()).unwrap();
        for (x, y) in a.iter().zip(&ddq) {
            assert!((x - y).abs() < 1e-7, "aba(rnea(a)) = a");
        }
        let m: Vec<Vec<f64>> = serde_json::from_value(s["M"].clone()).unwrap();
        assert_eq!(m.len(), 24);
        let frames = s["frames"].as_array().unwrap();
        let eef = frames.iter().find(|f| f["name"] == "1_FR_eef").unwrap();
        assert_eq!(eef["jacobian"].as_array().unwrap().len(), 6);
        assert_eq!(eef["jacobian"][0].as_array().unwrap().len(), 24);
        assert_eq!(eef["jdot_qdot"].as_array().unwrap().len(), 6);
        assert!((s["mass"].as_f64().unwrap() - 13.27793).abs() < 1e-4);
    }
    // Same seed, same states.
    let (_, again, _) = locoman(&["dynamics", "--random", "3", "--seed", "5"], None);
    assert_eq!(out, again);
}

#[test]
fn dynamics_from_stdin_matches_the_pinocchio_reference() {
    // First state of the committed reference for the rail arm (fixed base).
    let header: serde_json::Value = serde_json::from_str(
        &std::fs::read_to_string(repo("tests/data/pinocchio/rail_arm_fixed.json")).unwrap(),
    )
    .unwrap();
    let (nq, nv) = (
        header["nq"].as_u64().unwrap() as usize,
        header["nv"].as_u64().unwrap() as usize,
    );
    let mut bytes = Vec::new();
    flate2::read::GzDecoder::new(
        std::fs::File::open(repo("tests/data/pinocchio/rail_arm_fixed.f64.gz")).unwrap(),
    )
    .read_to_end(&mut bytes)
    .unwrap();
    let rec: Vec<f64> = bytes
        .chunks_exact(8)
        .take(nq + 3 * nv + nv * nv + 3 * nv)
        .map(|c| f64::from_le_bytes(c.try_into().unwrap()))
        .collect();
    let (q, rest) = rec.split_at(nq);
    let (v, rest) = rest.split_at(nv);
    let (a, rest) = rest.split_at(nv);
    let (_tau_in, rest) = rest.split_at(nv);
    let (m_ref, rest) = rest.split_at(nv * nv);
    let (h_ref, rest) = rest.split_at(nv);
    let (g_ref, rest) = rest.split_at(nv);
    let tau_ref = &rest[..nv];
    let input = serde_json::json!([{ "q": q, "v": v, "a": a }]).to_string();
    let urdf = repo("tests/data/urdf/rail_arm.urdf");
    let (ok, out, err) = locoman(
        &["dynamics", "--urdf", &urdf, "--base", "fixed"],
        Some(&input),
    );
    assert!(ok, "{err}");
    let s: serde_json::Value = serde_json::from_str(out.lines().next().unwrap()).unwrap();
    let m: Vec<Vec<f64>> = serde_json::from_value(s["M"].clone()).unwrap();
    let flat: Vec<f64> = m.into_iter().flatten().collect();
    for (name, ours, theirs) in [
        ("M", flat, m_ref.to_vec()),
        (
            "h",
            serde_json::from_value(s["h"].clone()).unwrap(),
            h_ref.to_vec(),
        ),
        (
            "g",
            serde_json::from_value(s["g"].clone()).unwrap(),
            g_ref.to_vec(),
        ),
        (
            "tau",
            serde_json::from_value(s["tau"].clone()).unwrap(),
            tau_ref.to_vec(),
        ),
    ] {
        for (x, y) in ours.iter().zip(&theirs) {
            assert!((x - y).abs() <= 1e-9, "{name}: {x} vs Pinocchio {y}");
        }
    }
}

#[test]
fn random_states_stream_line_by_line() {
    // Ten million states would take hours and gigabytes if built before printing: the first
    // line arrives while the command is still running.
    use std::io::BufRead;
    let mut child = std::process::Command::new(env!("CARGO_BIN_EXE_locoman"))
        .args(["dynamics", "--random", "10000000"])
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::null())
        .spawn()
        .unwrap();
    let mut line = String::new();
    std::io::BufReader::new(child.stdout.take().unwrap())
        .read_line(&mut line)
        .unwrap();
    let still_running = child.try_wait().unwrap().is_none();
    child.kill().ok();
    child.wait().ok();
    let first: serde_json::Value = serde_json::from_str(&line).unwrap();
    assert!(first["M"].is_array(), "{line}");
    assert!(
        still_running,
        "the first state printed before the others were made"
    );
}

#[test]
fn bad_input_is_a_clear_error() {
    let (ok, _, err) = locoman(&["dynamics"], Some(r#"{"q": [0, 0, 0]}"#));
    assert!(
        !ok && err.contains("state 0") && err.contains("q has length 3"),
        "{err}"
    );
    let (ok, _, err) = locoman(&["dynamics"], Some("{not json"));
    assert!(!ok && err.contains("malformed"), "{err}");
    let (ok, _, err) = locoman(&["dynamics"], Some(r#"{"q": [], "w": 1}"#));
    assert!(!ok && err.contains("state 0"), "{err}");
    let (ok, _, err) = locoman(&["dynamics"], Some(""));
    assert!(!ok && err.contains("no state"), "{err}");
    // A base 1e155 m away: the squares overflow, so the dynamics are not finite. An error, not
    // `null`s in the JSON.
    let mut far = vec![0.0; 25];
    far[0] = 1e155;
    far[6] = 1.0;
    let state = format!(r#"{{"q": {far:?}}}"#);
    let (ok, out, err) = locoman(&["dynamics"], Some(&state));
    assert!(
        !ok && err.contains("state 0") && err.contains("not finite"),
        "{err}"
    );
    assert!(!out.contains("null"), "{out}");
    let bad = std::env::temp_dir().join(format!("locoman-bad-{}.urdf", std::process::id()));
    std::fs::write(&bad, r#"<robot name="r"><link name="a"/><link name="b"/><joint name="j" type="revolute"><parent link="a"/><child link="zzz"/><limit lower="0" upper="1" effort="1" velocity="1"/></joint></robot>"#).unwrap();
    let (ok, _, err) = locoman(&["model", "--urdf", bad.to_str().unwrap()], None);
    std::fs::remove_file(&bad).ok();
    assert!(!ok && err.contains("`j`") && err.contains("`zzz`"), "{err}");
}

#[test]
fn bench_prints_json_and_compares_with_a_baseline() {
    let dir = std::env::temp_dir().join(format!("locoman-bench-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let saved = dir.join("base.json");
    let (ok, out, err) = locoman(
        &[
            "bench",
            "dynamics",
            "--samples",
            "200",
            "--only",
            "rnea,crba",
            "--json",
            "--save",
            saved.to_str().unwrap(),
        ],
        None,
    );
    assert!(ok, "{err}");
    let report: serde_json::Value = serde_json::from_str(&out).unwrap();
    assert_eq!(report["results"].as_array().unwrap().len(), 2);
    assert!(report["results"][0]["median_ns"].as_f64().unwrap() > 0.0);
    let (ok, out, err) = locoman(
        &[
            "bench",
            "dynamics",
            "--samples",
            "200",
            "--only",
            "rnea",
            "--baseline",
            saved.to_str().unwrap(),
        ],
        None,
    );
    assert!(ok, "{err}");
    assert!(out.contains("ratio"), "{out}");
    let (ok, _, err) = locoman(&["bench", "dynamics", "--only", "warp_drive"], None);
    assert!(!ok && err.contains("unknown algorithm"), "{err}");
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn sim_writes_a_run_folder_and_refuses_bad_scenes() {
    let dir = std::env::temp_dir().join(format!("locoman-sim-{}", std::process::id()));
    let (ok, out, err) = locoman(
        &[
            "sim",
            "--duration",
            "0.5",
            "--csv",
            "--out",
            dir.to_str().unwrap(),
        ],
        None,
    );
    assert!(ok, "{err}");
    assert!(out.contains("body contact: false"), "{out}");
    assert!(out.contains("200 ticks"), "{out}");
    assert!(std::fs::metadata(dir.join("run.mcap")).unwrap().len() > 10_000);
    let log = std::fs::read_to_string(dir.join("log.csv")).unwrap();
    let lines: Vec<&str> = log.lines().collect();
    assert_eq!(lines.len(), 1 + 200, "header and one row per 2.5 ms tick");
    let cols = lines[0].split(',').count();
    assert!(lines[1..].iter().all(|l| l.split(',').count() == cols));
    assert!(
        lines[0].contains("true_base_z")
            && lines[0].contains("foot_force_FR")
            && lines[0].contains("tau_1_FR_calf_joint")
    );
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("summary.json")).unwrap()).unwrap();
    // The default controller is the commander and WBIC on the estimate, swaying the torso ±2.5 cm.
    assert!(summary["min_base_height_m"].as_f64().unwrap() > 0.24);
    assert_eq!(summary["controller"], "wbc");
    assert_eq!(summary["refused_ticks"], 0);
    assert!(lines[0].contains("est_base_qw"));
    assert!(std::fs::read_to_string(dir.join("scene.mjcf"))
        .unwrap()
        .contains("<mujoco"));
    std::fs::remove_dir_all(&dir).ok();

    let (ok, _, err) = locoman(&["sim", "--scene", "moon", "--duration", "0.1"], None);
    assert!(!ok && err.contains("moon"), "{err}");
    let bad = std::env::temp_dir().join(format!("locoman-bad-scene-{}.toml", std::process::id()));
    std::fs::write(&bad, "[floor]\nfriction = 0.8\nbounciness = 2\n").unwrap();
    let (ok, _, err) = locoman(
        &["sim", "--scene", bad.to_str().unwrap(), "--duration", "0.1"],
        None,
    );
    std::fs::remove_file(&bad).ok();
    assert!(!ok && err.contains("bounciness"), "{err}");
    let (ok, _, err) = locoman(&["sim", "--duration", "NaN"], None);
    assert!(!ok && err.contains("duration"), "{err}");
}

/// The README's table of subcommands stays true: every subcommand of `locoman --help` has a
/// row, and every row names a subcommand that exists.
#[test]
fn every_subcommand_has_a_readme_row_and_every_row_a_subcommand() {
    let (ok, help, err) = locoman(&["--help"], None);
    assert!(ok, "{err}");
    let listed: std::collections::BTreeSet<String> = help
        .split("Commands:")
        .nth(1)
        .expect("a Commands section")
        .split("Options:")
        .next()
        .unwrap()
        .lines()
        .filter_map(|l| l.split_whitespace().next())
        .filter(|c| *c != "help")
        .map(str::to_string)
        .collect();
    let readme = std::fs::read_to_string(repo("README.md")).unwrap();
    let rows: std::collections::BTreeSet<String> = readme
        .lines()
        .filter_map(|l| l.strip_prefix("| `locoman "))
        .filter_map(|l| {
            l.split(|c: char| !(c.is_ascii_alphanumeric() || c == '-'))
                .next()
        })
        .map(str::to_string)
        .collect();
    assert!(listed.len() >= 12, "{listed:?}");
    assert_eq!(
        listed, rows,
        "subcommands of `locoman --help` vs rows of README.md"
    );
}

/// Comments cite documents that exist: every `docs/<name>.md` named in the sources is in the
/// repository, every section cited of the reference notes is one of theirs, and nothing cites
/// the reference spec that is not in the repository.
#[test]
fn comments_cite_documents_that_exist() {
    fn sources(dir: &std::path::Path, out: &mut Vec<std::path::PathBuf>) {
        for entry in std::fs::read_dir(dir).unwrap().flatten() {
            let path = entry.path();
            if path.is_dir() {
                sources(&path, out);
            } else if path.extension().is_some_and(|e| e == "rs") {
                out.push(path);
            }
        }
    }
    let mut files = Vec::new();
    sources(std::path::Path::new(&repo("crates")), &mut files);
    sources(std::path::Path::new(&repo("xtask")), &mut files);
    let notes = std::fs::read_to_string(repo("docs/reference-notes.md")).unwrap();
    let mut cited = 0;
    for file in &files {
        let text = std::fs::read_to_string(file).unwrap();
        let spec = concat!("spec", " §");
        assert!(!text.contains(spec), "{} cites the spec", file.display());
        for (at, _) in text.match_indices("docs/") {
            let name: String = text[at + 5..]
                .chars()
                .take_while(|c| c.is_ascii_alphanumeric() || *c == '-' || *c == '_' || *c == '.')
                .collect();
            let Some(doc) = name
                .strip_suffix('.')
                .or(Some(&name))
                .filter(|n| n.ends_with(".md"))
            else {
                continue;
            };
            assert!(
                std::path::Path::new(&repo(&format!("docs/{doc}"))).is_file(),
                "{} cites docs/{doc}",
                file.display()
            );
            cited += 1;
            if doc == "reference-notes.md" {
                let rest = &text[at + 5 + doc.len()..];
                for section in rest
                    .trim_start()
                    .split([')', ':', ';'])
                    .next()
                    .unwrap_or("")
                    .split(',')
                    .filter_map(|p| p.trim().strip_prefix('§'))
                {
                    let n: String = section.chars().take_while(|c| c.is_ascii_digit()).collect();
                    assert!(
                        notes.contains(&format!("## §{n} ")),
                        "{} cites reference-notes §{n}",
                        file.display()
                    );
                }
            }
        }
    }
    assert!(cited > 30, "{cited} citations");
}

/// The run's MCAP log against the text log it replaces, on the 62 s demo tour: at most a fifth
/// of its size (compressed protobuf, values rounded to steps far below the sensors'), with
/// every tick in it.
#[test]
fn the_tour_log_is_at_most_a_fifth_of_the_csv() {
    let dir = std::env::temp_dir().join(format!("locoman-mcap-size-{}", std::process::id()));
    let (ok, out, err) = locoman(
        &[
            "sim",
            "--mission",
            "tour",
            "--duration",
            "62",
            "--csv",
            "--out",
            dir.to_str().unwrap(),
        ],
        None,
    );
    assert!(ok, "{err}");
    let mcap = std::fs::metadata(dir.join("run.mcap")).unwrap().len();
    let csv = std::fs::metadata(dir.join("log.csv")).unwrap().len();
    println!(
        "62 s tour: run.mcap {mcap} bytes, log.csv {csv} bytes ({:.2}×)",
        csv as f64 / mcap as f64
    );
    assert!(out.contains("24800 ticks"), "{out}");
    assert!(
        5 * mcap <= csv,
        "run.mcap {mcap} bytes against log.csv {csv}"
    );
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn sim_holds_any_model_on_the_pd_stand_and_says_what_the_wbc_needs() {
    // A fixed-base LocoMan and a two-link arm: held on the PD stand (these panicked in an SVD
    // of an empty matrix once, then were refused).
    let arm = std::env::temp_dir().join(format!("locoman-arm-{}.urdf", std::process::id()));
    let inertial = r#"<inertial><mass value="1"/><inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"/></inertial>"#;
    std::fs::write(&arm, format!(r#"<robot name="arm"><link name="a">{inertial}</link><link name="b">{inertial}</link><joint name="j" type="revolute"><parent link="a"/><child link="b"/><origin xyz="0 0 0.5"/><axis xyz="0 1 0"/><limit lower="-1" upper="1" effort="10" velocity="5"/></joint></robot>"#)).unwrap();
    let arm_path = arm.to_str().unwrap().to_string();
    for args in [
        vec!["--base", "fixed"],
        vec!["--urdf", arm_path.as_str(), "--base", "fixed"],
    ] {
        let dir = std::env::temp_dir().join(format!("locoman-sim-stand-{}", std::process::id()));
        let mut all = vec!["sim", "--controller", "stand", "--duration", "0.2", "--out"];
        all.push(dir.to_str().unwrap());
        all.extend(args.iter().copied());
        let (ok, out, err) = locoman(&all, None);
        assert!(ok, "{args:?}: {err}");
        assert!(out.contains("stand controller"), "{args:?}: {out}");
        let summary: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(dir.join("summary.json")).unwrap())
                .unwrap();
        assert_eq!(summary["control_steps"], 80, "{args:?}");
        std::fs::remove_dir_all(&dir).ok();
    }
    let (ok, _, err) = locoman(&["sim", "--base", "fixed", "--duration", "0.1"], None);
    assert!(
        !ok && err.contains("floating-base") && err.contains("--controller stand"),
        "{err}"
    );
    std::fs::remove_file(&arm).ok();
}

#[test]
fn sim_runs_a_mission_and_refuses_a_bad_one() {
    let dir = std::env::temp_dir().join(format!("locoman-mission-{}", std::process::id()));
    let (ok, out, err) = locoman(
        &[
            "sim",
            "--mission",
            "tour",
            "--duration",
            "6",
            "--out",
            dir.to_str().unwrap(),
        ],
        None,
    );
    assert!(ok, "{err}");
    assert!(
        out.contains("mission tour")
            && out.contains("body contact: false")
            && out.contains("refused ticks: 0"),
        "{out}"
    );
    std::fs::remove_dir_all(&dir).ok();
    let bad = std::env::temp_dir().join(format!("locoman-bad-mission-{}.toml", std::process::id()));
    std::fs::write(&bad, "[[step]]\nat = 1.0\nrequest = \"moonwalk\"\n").unwrap();
    let bad_out = std::env::temp_dir().join(format!("locoman-bad-run-{}", std::process::id()));
    let (ok, _, err) = locoman(
        &[
            "sim",
            "--mission",
            bad.to_str().unwrap(),
            "--duration",
            "1",
            "--out",
            bad_out.to_str().unwrap(),
        ],
        None,
    );
    std::fs::remove_file(&bad).ok();
    assert!(
        !ok && err.contains("moonwalk") && err.contains("line 3"),
        "{err}"
    );
    assert!(
        !bad_out.exists(),
        "a refused mission must not write a run folder"
    );
}

#[test]
fn a_missions_faults_act_on_the_simulation_and_bad_ones_are_refused() {
    // A 5 N·s sideways push 1 s into the mission: the stance holds but the trunk drifts.
    let tmp = std::env::temp_dir();
    let pid = std::process::id();
    let mission = tmp.join(format!("locoman-fault-mission-{pid}.toml"));
    std::fs::write(
        &mission,
        "[[fault]]\nkind = \"push\"\nbody = \"base\"\nat = 1.0\nduration = 0.1\nforce = [0.0, 50.0, 0.0]\n",
    )
    .unwrap();
    let drift = |mission: &str, tag: &str| {
        let dir = tmp.join(format!("locoman-fault-run-{tag}-{pid}"));
        let (ok, _, err) = locoman(
            &[
                "sim",
                "--mission",
                mission,
                "--duration",
                "2.5",
                "--out",
                dir.to_str().unwrap(),
            ],
            None,
        );
        assert!(ok, "{err}");
        let summary: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(dir.join("summary.json")).unwrap())
                .unwrap();
        std::fs::remove_dir_all(&dir).ok();
        summary["max_base_drift_m"].as_f64().unwrap()
    };
    let pushed = drift(mission.to_str().unwrap(), "pushed");
    let calm_file = tmp.join(format!("locoman-calm-mission-{pid}.toml"));
    std::fs::write(&calm_file, "").unwrap();
    let calm = drift(calm_file.to_str().unwrap(), "calm");
    println!("drift pushed {pushed:.4} m, calm {calm:.4} m");
    assert!(
        pushed > calm + 0.005,
        "pushed: {pushed:.4} m, calm: {calm:.4} m"
    );
    std::fs::write(&mission, "[[fault]]\nkind = \"quake\"\n").unwrap();
    let (ok, _, err) = locoman(
        &[
            "sim",
            "--mission",
            mission.to_str().unwrap(),
            "--duration",
            "1",
        ],
        None,
    );
    std::fs::remove_file(&mission).ok();
    std::fs::remove_file(&calm_file).ok();
    assert!(
        !ok && err.contains("mission fault 1") && err.contains("quake"),
        "{err}"
    );
}

#[cfg(not(feature = "rerun"))]
#[test]
fn a_rerun_recording_without_the_feature_is_a_clear_error_and_writes_nothing() {
    let dir = std::env::temp_dir().join(format!("locoman-rrd-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    let (ok, _, err) = locoman(
        &[
            "sim",
            "--duration",
            "0.1",
            "--rrd",
            "--out",
            dir.to_str().unwrap(),
        ],
        None,
    );
    assert!(!ok && err.contains("--features rerun"), "{err}");
    assert!(!dir.exists(), "a run folder was written");
}

/// The vision commands refuse what they cannot use, naming it, before anything runs.
#[test]
fn vision_inputs_that_do_not_exist_are_clear_errors() {
    let missing = std::env::temp_dir().join(format!("locoman-no-replay-{}", std::process::id()));
    let m = missing.to_str().unwrap();
    let (ok, _, err) = locoman(&["vision", "poses", "--replay", m], None);
    assert!(!ok && err.contains("frames.jsonl"), "{err}");
    let (ok, _, err) = locoman(&["vision", "poses", "--streams", "front"], None);
    assert!(!ok && err.contains("CAMERA=PATH"), "{err}");
    let (ok, _, err) = locoman(
        &[
            "teleop",
            "--input",
            "vision",
            "--no-view",
            "--duration",
            "1",
        ],
        None,
    );
    assert!(!ok && err.contains("--replay"), "{err}");
    let (ok, _, err) = locoman(&["calibrate", "--images", m], None);
    assert!(!ok && err.contains(m), "{err}");
    let (ok, _, err) = locoman(
        &[
            "real",
            "--dry-run",
            "--input",
            "vision",
            "--streams",
            &format!("front={m}"),
        ],
        None,
    );
    assert!(!ok && err.contains("does not exist"), "{err}");
}
