//! A closed-loop run (LocoMan's tour mission in MuJoCo, through the runtime) recorded to MCAP,
//! read back with the `mcap` crate's summary and `locoman_log::read` (whose decoder a property
//! test holds to the SDK's encoder): the channels and their schemas, one message per tick on
//! the per-tick channels, log times from the runtime's clock, and values equal to what the
//! robot reported at that tick.
//! (`cargo xtask test` also reads a run with PyPI's `mcap`, an independent implementation.)

use locoman_log::read::{Message, RunReader};
use locoman_log::{channels::resolution, topics, RecorderConfig, RunRecorder};
use locoman_robot::GroundTruthSource;
use locoman_runtime::testkit::MissionRig;
use std::collections::BTreeMap;

const TOUR: &str = include_str!("../../../assets/missions/tour.toml");

#[test]
fn a_recorded_run_reads_back_tick_by_tick() {
    let dir = std::env::temp_dir().join(format!("locoman-log-mcap-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("run.mcap");
    let mut rig = MissionRig::new("flat", TOUR);
    let mut log = RunRecorder::start(&rig.model, RecorderConfig::mcap(&path)).unwrap();
    // 0.5 s of PD stand, then 4 s of the tour: the stance sway, and the request of locomotion
    // at 3.5 s of mission time.
    let ticks = 1800;
    let probe = 1000;
    let mut expected_q = Vec::new();
    let mut expected_z = 0.0;
    let mut times = Vec::new();
    for k in 0..ticks {
        let record = rig.tick().clone();
        let truth = rig.robot.ground_truth().clone();
        log.record(&record, Some(&truth)).unwrap();
        times.push(record.time);
        if k == probe {
            expected_q = record.readings.q.clone();
            expected_z = truth.q[2];
        }
    }
    let stats = log.finish().unwrap();
    assert_eq!(stats.ticks, ticks as u64);
    assert_eq!(stats.dropped, 0);

    let bytes = std::fs::read(&path).unwrap();
    let summary = mcap::Summary::read(&bytes)
        .unwrap()
        .expect("a summary section");
    let schemas: BTreeMap<String, (String, String)> = summary
        .channels
        .values()
        .map(|c| {
            let s = c.schema.as_ref().expect("every channel has a schema");
            (
                c.topic.clone(),
                (
                    s.name.clone(),
                    format!("{}/{}", c.message_encoding, s.encoding),
                ),
            )
        })
        .collect();
    for (topic, schema) in [
        (topics::CONTROLLER, "Controller"),
        (topics::JOINTS, "Joints"),
        (topics::SENSORS, "Sensors"),
        (topics::BASE, "BaseStates"),
        (topics::TF, "foxglove.FrameTransforms"),
        (topics::ROBOT, "foxglove.SceneUpdate"),
        (topics::LOG, "foxglove.Log"),
    ] {
        let (name, encoding) = &schemas[topic];
        assert!(name.ends_with(schema), "{topic}: schema {name}");
        assert_eq!(encoding, "protobuf/protobuf", "{topic}");
    }

    let mut counts: BTreeMap<String, usize> = BTreeMap::new();
    let mut start_ns = None;
    let mut seen = 0u64;
    let mut requests = Vec::new();
    for message in RunReader::new(&bytes).unwrap() {
        let (log_time, m) = message.unwrap();
        seen += 1;
        let topic = match &m {
            Message::Controller(_) => topics::CONTROLLER,
            Message::Joints(_) => topics::JOINTS,
            Message::Sensors(_) => topics::SENSORS,
            Message::Base(_) => topics::BASE,
            Message::Other(topic, _) => topic.as_str(),
        }
        .to_string();
        let k = *counts.get(&topic).unwrap_or(&0);
        *counts.entry(topic).or_default() += 1;
        match m {
            Message::Controller(c) => {
                assert_eq!(c.tick, k as u64);
                assert_eq!(c.time, times[k]);
                if !c.request.is_empty() {
                    requests.push((c.time, c.request));
                }
                let start = *start_ns.get_or_insert(log_time - (c.time * 1e9) as u64);
                assert!(log_time.abs_diff(start + (c.time * 1e9) as u64) <= 1);
            }
            Message::Joints(j) if k == probe => {
                assert_eq!(j.position.len(), expected_q.len());
                let step = (-resolution::POSITION as f64).exp2();
                for (got, want) in j.position.iter().zip(&expected_q) {
                    assert!(
                        (*got as f64 - want).abs() <= 0.5 * step + 1e-7,
                        "{got} vs {want}"
                    );
                }
            }
            Message::Base(b) if k == probe => {
                assert!(b.truth.valid);
                let p = b.truth.position;
                assert!(
                    (p[2] as f64 - expected_z).abs() < 1e-4,
                    "{p:?} vs {expected_z}"
                );
            }
            _ => {}
        }
    }
    for topic in topics::PER_TICK {
        assert_eq!(counts[topic], ticks, "{topic}");
    }
    assert_eq!(requests.len(), 1, "{requests:?}");
    assert_eq!(requests[0].1, "locomotion");
    assert!((requests[0].0 - 4.0).abs() < 0.01, "{requests:?}");
    // /tf at 30 Hz and the scene once a second over 4.5 s.
    assert!((134..=136).contains(&counts[topics::TF]), "{counts:?}");
    assert_eq!(counts[topics::ROBOT], 5, "{counts:?}");
    assert!(
        counts[topics::LOG] >= 2,
        "mode switches are logged: {counts:?}"
    );
    assert_eq!(seen, stats.messages);
    std::fs::remove_dir_all(&dir).ok();
}
