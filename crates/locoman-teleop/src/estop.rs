//! The e-stop's own path: a thread with a UDP socket of its own (protocol v1 of
//! [`crate::net`]: `{"v":1,"cmd":{"type":"estop"}}`), the keyboard's Space (when asked to, in
//! raw mode) and a gamepad's Start, raising a shared flag. It is never queued behind the command
//! stream's traffic, and a flood on its own port costs it little: a datagram that does not
//! mention `estop` is dropped after a byte search, unparsed, and refusals are answered at most
//! [`REFUSALS_HZ`] times a second. `heartbeat` is answered too, so that a client can check the
//! path is alive.

use crate::command::OperatorCommand;
use crate::gamepad::GilrsPad;
use crate::keyboard::TerminalKeys;
use crate::net::{parse_message, send_reply, Incoming, MAX_MESSAGE_BYTES};
use std::net::{SocketAddr, UdpSocket};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::{Duration, Instant};

/// Most refusals answered per second on the e-stop port (the rest are dropped unanswered).
pub const REFUSALS_HZ: f64 = 100.0;

/// The e-stop thread (see the module docs); stopped and joined on drop.
pub struct EstopListener {
    addr: SocketAddr,
    stop: Arc<AtomicBool>,
    heard: Arc<AtomicBool>,
    thread: Option<std::thread::JoinHandle<()>>,
}

impl EstopListener {
    /// Listens on `addr` (port 0: any free port) and raises `flag` on an e-stop from the
    /// network, from the keyboard's Space when `keyboard`, or from a gamepad's Start.
    pub fn start(addr: SocketAddr, flag: Arc<AtomicBool>, keyboard: bool) -> std::io::Result<Self> {
        let socket = UdpSocket::bind(addr)?;
        socket.set_read_timeout(Some(Duration::from_millis(1)))?;
        let addr = socket.local_addr()?;
        let stop = Arc::new(AtomicBool::new(false));
        let heard = Arc::new(AtomicBool::new(false));
        let (quit, got) = (stop.clone(), heard.clone());
        let thread = std::thread::spawn(move || {
            let mut keys = if keyboard {
                TerminalKeys::new().ok()
            } else {
                None
            };
            let mut pad = GilrsPad::new().ok();
            let raise = |why: &str| {
                if !flag.swap(true, Ordering::SeqCst) {
                    eprint!("\r\ne-stop ({why})\r\n");
                }
                got.store(true, Ordering::SeqCst);
            };
            let mut buffer = vec![0u8; MAX_MESSAGE_BYTES + 1];
            let mut last_refusal: Option<Instant> = None;
            let mut last_inputs = Instant::now();
            while !quit.load(Ordering::Relaxed) {
                // The local inputs every 20 ms; the socket in between (it blocks ≤ 1 ms).
                if last_inputs.elapsed() >= Duration::from_millis(20) {
                    last_inputs = Instant::now();
                    if let Some(k) = keys.as_mut() {
                        if k.poll().unwrap_or_default().iter().any(|(c, _)| *c == ' ') {
                            raise("keyboard");
                        }
                    }
                    if let Some(state) = pad.as_mut().and_then(|p| p.read()) {
                        if state.buttons.start {
                            raise("gamepad");
                        }
                    }
                }
                let Ok((n, from)) = socket.recv_from(&mut buffer) else {
                    continue;
                };
                let bytes = &buffer[..n];
                let mentions = |word: &[u8]| bytes.windows(word.len()).any(|w| w == word);
                let (seq, result) = if mentions(b"estop") || mentions(b"heartbeat") {
                    match parse_message(bytes) {
                        Ok((seq, Incoming::Command(OperatorCommand::Estop))) => {
                            raise("network");
                            (seq, Ok(()))
                        }
                        Ok((seq, Incoming::Command(OperatorCommand::Heartbeat))) => (seq, Ok(())),
                        Ok((seq, _)) => {
                            (seq, Err("this port takes only estop and heartbeat".into()))
                        }
                        Err((seq, e)) => (seq, Err(e)),
                    }
                } else {
                    (0, Err("this port takes only estop and heartbeat".into()))
                };
                if result.is_err() {
                    let due =
                        last_refusal.is_none_or(|t| t.elapsed().as_secs_f64() >= 1.0 / REFUSALS_HZ);
                    if !due {
                        continue;
                    }
                    last_refusal = Some(Instant::now());
                }
                send_reply(&socket, from, seq, result);
            }
        });
        Ok(Self {
            addr,
            stop,
            heard,
            thread: Some(thread),
        })
    }

    /// The bound address.
    pub fn local_addr(&self) -> SocketAddr {
        self.addr
    }

    /// What raised the flag, for a message: an operator input if this listener heard one,
    /// else a safety check elsewhere.
    pub fn source(&self) -> &'static str {
        if self.heard.load(Ordering::SeqCst) {
            "an operator input"
        } else {
            "a safety check"
        }
    }
}

impl Drop for EstopListener {
    fn drop(&mut self) {
        self.stop.store(true, Ordering::Relaxed);
        if let Some(t) = self.thread.take() {
            let _ = t.join();
        }
    }
}
