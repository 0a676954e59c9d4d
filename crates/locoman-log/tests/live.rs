//! The Foxglove live view on loopback: a WebSocket client of our own (tungstenite) speaks the
//! Foxglove WebSocket protocol (subprotocol `foxglove.sdk.v1`) to the recorder's server: it is
//! advertised the log's channels with their protobuf schemas, subscribes to the controller's,
//! and receives the ticks of a closed-loop run as they happen.

use locoman_log::messages::Controller;
use locoman_log::{topics, RecorderConfig, RunRecorder};
use locoman_robot::GroundTruthSource;
use locoman_runtime::testkit::MissionRig;
use std::time::{Duration, Instant};
use tungstenite::client::IntoClientRequest;
use tungstenite::stream::MaybeTlsStream;
use tungstenite::Message;

const TOUR: &str = include_str!("../../../assets/missions/tour.toml");

#[test]
fn a_foxglove_client_on_loopback_receives_the_ticks() {
    let mut rig = MissionRig::new("flat", TOUR);
    let mut log = RunRecorder::start(
        &rig.model,
        RecorderConfig {
            foxglove: Some("127.0.0.1:0".parse().unwrap()),
            ..RecorderConfig::default()
        },
    )
    .unwrap();
    let addr = log.server_addr().expect("serving");
    assert_ne!(addr.port(), 0);

    let mut request = format!("ws://{addr}").into_client_request().unwrap();
    request
        .headers_mut()
        .insert("Sec-WebSocket-Protocol", "foxglove.sdk.v1".parse().unwrap());
    let (mut socket, response) = tungstenite::connect(request).expect("the server accepts");
    assert_eq!(
        response.headers()["Sec-WebSocket-Protocol"],
        "foxglove.sdk.v1"
    );
    if let MaybeTlsStream::Plain(s) = socket.get_mut() {
        s.set_read_timeout(Some(Duration::from_millis(200)))
            .unwrap();
    }

    // The server's info, then the channels it advertises.
    let deadline = Instant::now() + Duration::from_secs(10);
    let mut controller_id = None;
    let mut saw_info = false;
    while controller_id.is_none() {
        assert!(
            Instant::now() < deadline,
            "no advertisement of the controller channel"
        );
        let Ok(Message::Text(text)) = socket.read() else {
            continue;
        };
        let json: serde_json::Value = serde_json::from_str(&text).unwrap();
        match json["op"].as_str() {
            Some("serverInfo") => saw_info = true,
            Some("advertise") => {
                for ch in json["channels"].as_array().unwrap() {
                    assert_eq!(ch["encoding"], "protobuf", "{ch}");
                    assert_eq!(ch["schemaEncoding"], "protobuf", "{ch}");
                    if ch["topic"] == topics::CONTROLLER {
                        controller_id = ch["id"].as_u64();
                    }
                }
            }
            _ => {}
        }
    }
    assert!(saw_info);
    let subscribe = serde_json::json!({
        "op": "subscribe",
        "subscriptions": [{"id": 7, "channelId": controller_id.unwrap()}],
    });
    socket
        .send(Message::Text(subscribe.to_string().into()))
        .unwrap();
    // Give the server the subscription before the run starts logging.
    std::thread::sleep(Duration::from_millis(300));
    if let MaybeTlsStream::Plain(s) = socket.get_mut() {
        s.set_read_timeout(Some(Duration::from_millis(2))).unwrap();
    }

    let mut received = Vec::new();
    for _ in 0..400 {
        let record = rig.tick().clone();
        log.record(&record, Some(rig.robot.ground_truth())).unwrap();
        while let Ok(Message::Binary(data)) = socket.read() {
            received.push(data);
        }
        if received.len() >= 50 {
            break;
        }
    }
    let deadline = Instant::now() + Duration::from_secs(5);
    while received.len() < 50 && Instant::now() < deadline {
        if let Ok(Message::Binary(data)) = socket.read() {
            received.push(data);
        }
    }
    assert!(received.len() >= 50, "{} messages", received.len());
    let mut last_tick = None;
    for data in &received {
        // Opcode 1 (message data), the subscription id, the log time, the payload.
        assert_eq!(data[0], 1);
        assert_eq!(u32::from_le_bytes(data[1..5].try_into().unwrap()), 7);
        let tick = Controller::decode(&data[13..])
            .expect("a controller message")
            .tick;
        if let Some(last) = last_tick {
            assert!(tick > last, "ticks in order: {last} then {tick}");
        }
        last_tick = Some(tick);
    }
    let _ = socket.close(None);
    let stats = log.finish().unwrap();
    assert!(stats.ticks >= 50);
}
