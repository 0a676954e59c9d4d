//! The e-stop's own path on loopback: an e-stop raises the flag within milliseconds even while
//! another client floods the port with junk, and refusals are answered with a reason. (Through
//! the command stream, behind a flood, an e-stop took 152 ms instead of 4 ms.)

use locoman_teleop::estop::EstopListener;
use std::net::UdpSocket;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::{Duration, Instant};

#[test]
fn an_estop_is_raised_at_once_even_under_a_flood() {
    let flag = Arc::new(AtomicBool::new(false));
    let listener =
        EstopListener::start("127.0.0.1:0".parse().unwrap(), flag.clone(), false).unwrap();
    let addr = listener.local_addr();
    // A refusal is answered with a reason.
    let client = UdpSocket::bind("127.0.0.1:0").unwrap();
    client
        .set_read_timeout(Some(Duration::from_millis(500)))
        .unwrap();
    client
        .send_to(
            br#"{"v":1,"seq":4,"cmd":{"type":"request","mode":"locomotion"}}"#,
            addr,
        )
        .unwrap();
    let mut buf = [0u8; 1024];
    let n = client.recv(&mut buf).unwrap();
    let reply: serde_json::Value = serde_json::from_slice(&buf[..n]).unwrap();
    assert_eq!(reply["ok"], false);
    assert!(reply["error"].as_str().unwrap().contains("only estop"));
    assert!(!flag.load(Ordering::SeqCst));
    // A flood of junk from another client, then the e-stop.
    let stop = Arc::new(AtomicBool::new(false));
    let flooding = stop.clone();
    let flood = std::thread::spawn(move || {
        let s = UdpSocket::bind("127.0.0.1:0").unwrap();
        let junk = [b'x'; 1400];
        let mut sent = 0u64;
        while !flooding.load(Ordering::Relaxed) {
            let _ = s.send_to(&junk, addr);
            sent += 1;
        }
        sent
    });
    std::thread::sleep(Duration::from_millis(200));
    // An e-stop button repeats its datagram until it is acknowledged (UDP may drop one when
    // the socket's buffer is full of junk); here every 5 ms until the flag is up.
    let t0 = Instant::now();
    let mut last_sent: Option<Instant> = None;
    while !flag.load(Ordering::SeqCst) {
        if last_sent.is_none_or(|t| t.elapsed() >= Duration::from_millis(5)) {
            client
                .send_to(br#"{"v":1,"seq":5,"cmd":{"type":"estop"}}"#, addr)
                .unwrap();
            last_sent = Some(Instant::now());
        }
        assert!(
            t0.elapsed() < Duration::from_secs(2),
            "the e-stop was not raised"
        );
        std::thread::yield_now();
    }
    let latency = t0.elapsed();
    stop.store(true, Ordering::Relaxed);
    let sent = flood.join().unwrap();
    println!("e-stop raised {latency:?} after sending, among {sent} junk datagrams");
    assert!(
        latency < Duration::from_millis(50),
        "raised after {latency:?}"
    );
}
