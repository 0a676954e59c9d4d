//! The network protocol on loopback: commands answered, malformed and out-of-version messages
//! refused with a reason, subscriptions streamed at their rate, lapsing and capped.

use locoman_teleop::net::{
    parse_message, BasePose, Incoming, NetServer, Reply, StateMessage, MAX_SUBSCRIBERS,
};
use locoman_teleop::OperatorCommand;
use std::net::UdpSocket;
use std::time::Duration;

fn state(t: f64) -> StateMessage {
    StateMessage {
        v: 1,
        kind: "state".into(),
        t,
        mode: "stance".into(),
        estop: false,
        watchdog: locoman_teleop::Watchdog::Fresh,
        base: BasePose {
            p: [0.0, 0.0, 0.28],
            q: [0.0, 0.0, 0.0, 1.0],
        },
        velocity: [0.0; 3],
        jaws: [0.02; 2],
    }
}

#[test]
fn messages_parse_strictly() {
    let ok = parse_message(br#"{"v":1,"seq":3,"cmd":{"type":"request","mode":"locomotion"}}"#);
    assert_eq!(
        ok,
        Ok((
            3,
            Incoming::Command(OperatorCommand::Request {
                mode: locoman_commander::Mode::Locomotion
            })
        ))
    );
    let refused = |text: &str, needle: &str| {
        let (_, e) = parse_message(text.as_bytes()).unwrap_err();
        assert!(e.contains(needle), "{text}: {e}");
    };
    refused("{not json", "malformed");
    refused(r#"{"v":2,"seq":1,"cmd":{"type":"estop"}}"#, "version 2");
    refused(r#"{"v":1,"seq":1,"cmd":{"type":"fly"}}"#, "malformed");
    refused(
        r#"{"v":1,"seq":1,"cmd":{"type":"velocity","vx":0.1,"vy":0,"yaw_rate":0,"speed":3}}"#,
        "speed",
    );
    refused(r#"{"v":1,"seq":1}"#, "exactly one");
    refused(
        r#"{"v":1,"seq":1,"cmd":{"type":"estop"},"subscribe":{"rate_hz":5}}"#,
        "exactly one",
    );
    let big = format!(
        r#"{{"v":1,"seq":1,"cmd":{{"type":"heartbeat"}},"pad":"{}"}}"#,
        "x".repeat(9000)
    );
    refused(&big, "exceeds");
    // The seq of a refused message is echoed when it can be read.
    assert_eq!(
        parse_message(br#"{"v":1,"seq":42,"cmd":{"type":"fly"}}"#)
            .unwrap_err()
            .0,
        42
    );
}

#[test]
fn the_server_answers_and_streams_state_on_loopback() {
    let mut server = NetServer::bind("127.0.0.1:0".parse().unwrap()).unwrap();
    let addr = server.local_addr().unwrap();
    let client = UdpSocket::bind("127.0.0.1:0").unwrap();
    client
        .set_read_timeout(Some(Duration::from_millis(500)))
        .unwrap();
    let recv = |c: &UdpSocket| {
        let mut buf = [0u8; 4096];
        let n = c.recv(&mut buf).expect("a reply");
        serde_json::from_slice::<serde_json::Value>(&buf[..n]).unwrap()
    };
    client
        .send_to(br#"{"v":1,"seq":1,"cmd":{"type":"estop"}}"#, addr)
        .unwrap();
    client.send_to(b"garbage", addr).unwrap();
    client
        .send_to(br#"{"v":1,"seq":2,"subscribe":{"rate_hz":10}}"#, addr)
        .unwrap();
    std::thread::sleep(Duration::from_millis(50));
    let incoming = server.poll(0.0);
    assert_eq!(incoming.len(), 1);
    let (from, seq, cmd) = &incoming[0];
    assert_eq!((*seq, cmd), (1, &Incoming::Command(OperatorCommand::Estop)));
    server.reply(*from, *seq, Ok(()));
    // Replies: the garbage (refused), the subscription (accepted), then the command.
    let garbage: Reply = serde_json::from_value(recv(&client)).unwrap();
    assert!(!garbage.ok && garbage.error.unwrap().contains("malformed"));
    let sub: Reply = serde_json::from_value(recv(&client)).unwrap();
    assert!(sub.ok && sub.seq == 2);
    let cmd: Reply = serde_json::from_value(recv(&client)).unwrap();
    assert!(cmd.ok && cmd.seq == 1);
    // 10 Hz: over 1 s of 100 Hz publishing the client gets 10 states.
    assert_eq!(server.subscribers(), 1);
    for k in 0..100 {
        server.publish(k as f64 * 0.01, &state(k as f64 * 0.01));
    }
    let mut states = 0;
    client
        .set_read_timeout(Some(Duration::from_millis(100)))
        .unwrap();
    let mut buf = [0u8; 4096];
    while let Ok(n) = client.recv(&mut buf) {
        let s: StateMessage = serde_json::from_slice(&buf[..n]).unwrap();
        assert_eq!(s.kind, "state");
        states += 1;
    }
    assert_eq!(states, 10);
    // Silence for longer than a subscription lasts: it lapses.
    server.publish(20.0, &state(20.0));
    assert_eq!(server.subscribers(), 0);
}

#[test]
fn subscribers_are_capped() {
    let mut server = NetServer::bind("127.0.0.1:0".parse().unwrap()).unwrap();
    let addr = server.local_addr().unwrap();
    let clients: Vec<UdpSocket> = (0..MAX_SUBSCRIBERS + 1)
        .map(|_| UdpSocket::bind("127.0.0.1:0").unwrap())
        .collect();
    for c in &clients {
        c.send_to(br#"{"v":1,"seq":1,"subscribe":{"rate_hz":10}}"#, addr)
            .unwrap();
    }
    std::thread::sleep(Duration::from_millis(50));
    assert!(server.poll(0.0).is_empty());
    assert_eq!(server.subscribers(), MAX_SUBSCRIBERS);
    // The one beyond the cap is told so.
    let last = clients.last().unwrap();
    last.set_read_timeout(Some(Duration::from_millis(500)))
        .unwrap();
    let mut buf = [0u8; 4096];
    let n = last.recv(&mut buf).unwrap();
    let reply: Reply = serde_json::from_slice(&buf[..n]).unwrap();
    assert!(!reply.ok && reply.error.unwrap().contains("too many subscribers"));
    // Once the others lapse, a new subscription is taken again.
    last.send_to(br#"{"v":1,"seq":2,"subscribe":{"rate_hz":10}}"#, addr)
        .unwrap();
    std::thread::sleep(Duration::from_millis(50));
    server.poll(20.0);
    assert_eq!(server.subscribers(), 1);
}
