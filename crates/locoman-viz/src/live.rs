//! A live view of a run in a browser: a tiny HTTP server on loopback that serves the report's
//! replay page and the frames recorded so far, which the page polls and follows.
//!
//! Written on `std::net` rather than with a web framework: it answers two GET routes on
//! 127.0.0.1, one request per connection, and a dependency would add more than it saves.
//! Routes: `/` (the page) and `/frames?from=N` (JSON: mode names, frames from N, the next index).

use crate::report::ReportRecorder;
use std::io::{Read, Write};
use std::net::{SocketAddr, TcpListener, TcpStream};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex};
use std::time::Duration;

/// Frames sent per poll at most.
const FRAMES_PER_POLL: usize = 600;

/// The running server; it stops when dropped.
pub struct LiveView {
    addr: SocketAddr,
    stop: Arc<AtomicBool>,
    thread: Option<std::thread::JoinHandle<()>>,
}

impl LiveView {
    /// Serves `recorder`'s frames on `addr` (use port 0 for any free port) with page `title`.
    pub fn serve(
        addr: SocketAddr,
        recorder: Arc<Mutex<ReportRecorder>>,
        title: String,
    ) -> std::io::Result<Self> {
        let listener = TcpListener::bind(addr)?;
        listener.set_nonblocking(true)?;
        let addr = listener.local_addr()?;
        let stop = Arc::new(AtomicBool::new(false));
        let flag = stop.clone();
        let thread = std::thread::spawn(move || {
            while !flag.load(Ordering::Relaxed) {
                match listener.accept() {
                    Ok((stream, _)) => {
                        if let Err(e) = answer(stream, &recorder, &title) {
                            tracing::debug!("live view: {e}");
                        }
                    }
                    Err(e) if e.kind() == std::io::ErrorKind::WouldBlock => {
                        std::thread::sleep(Duration::from_millis(10));
                    }
                    Err(e) => {
                        tracing::warn!("live view: {e}");
                        std::thread::sleep(Duration::from_millis(100));
                    }
                }
            }
        });
        Ok(Self {
            addr,
            stop,
            thread: Some(thread),
        })
    }

    /// The address it listens on.
    pub fn addr(&self) -> SocketAddr {
        self.addr
    }
}

impl Drop for LiveView {
    fn drop(&mut self) {
        self.stop.store(true, Ordering::Relaxed);
        if let Some(t) = self.thread.take() {
            let _ = t.join();
        }
    }
}

fn answer(
    mut stream: TcpStream,
    recorder: &Mutex<ReportRecorder>,
    title: &str,
) -> std::io::Result<()> {
    stream.set_nonblocking(false)?;
    stream.set_read_timeout(Some(Duration::from_millis(500)))?;
    let mut buf = [0u8; 2048];
    let n = stream.read(&mut buf)?;
    let request = String::from_utf8_lossy(&buf[..n]);
    let path = request
        .lines()
        .next()
        .and_then(|l| l.strip_prefix("GET "))
        .and_then(|l| l.split_whitespace().next())
        .unwrap_or("");
    let lock = || recorder.lock().unwrap_or_else(|p| p.into_inner());
    let (status, kind, body) = if path == "/" || path == "/index.html" {
        (
            "200 OK",
            "text/html; charset=utf-8",
            lock().live_page(title),
        )
    } else if let Some(query) = path.strip_prefix("/frames") {
        let from = query
            .trim_start_matches('?')
            .split('&')
            .find_map(|kv| kv.strip_prefix("from="))
            .and_then(|v| v.parse().ok())
            .unwrap_or(0);
        (
            "200 OK",
            "application/json",
            lock().frames_json(from, FRAMES_PER_POLL),
        )
    } else {
        ("404 Not Found", "text/plain", "not found".to_string())
    };
    write!(
        stream,
        "HTTP/1.1 {status}\r\nContent-Type: {kind}\r\nContent-Length: {}\r\nCache-Control: no-store\r\nConnection: close\r\n\r\n",
        body.len()
    )?;
    stream.write_all(body.as_bytes())
}
