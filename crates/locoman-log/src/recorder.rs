//! [`RunRecorder`]: the control thread hands each tick over as a [`LogFrame`] (copied into a
//! recycled buffer, no allocation once the pool is full); the recorder's thread turns it into
//! messages ([`Publisher`]) on a Foxglove context whose sinks are the run's MCAP file
//! (zstd-compressed chunks) and, when asked, the Foxglove WebSocket live server.
//!
//! A recorder is lossless by default: when its queue is full the control thread waits, which
//! only a simulation can afford. On hardware ([`RecorderConfig::lossless`] off) a full queue
//! drops the tick from the log and counts it ([`RecorderStats::dropped`]); the control loop
//! never waits on the disk.

use crate::channels::{Publisher, PublisherConfig};
use crate::frame::LogFrame;
use foxglove::{Context, McapCompression, McapWriteOptions, WebSocketServer};
use locoman_model::multibody::Shape;
use locoman_model::spatial::{Mat3, Vec3};
use locoman_model::Model;
use locoman_robot::GroundTruth;
use locoman_runtime::TickRecord;
use std::net::SocketAddr;
use std::path::{Path, PathBuf};
use std::sync::mpsc::{Receiver, SyncSender, TrySendError};
use std::thread::JoinHandle;

/// Why the log failed.
#[derive(Debug, thiserror::Error)]
pub enum LogError {
    /// Creating or finishing the MCAP file failed.
    #[error("MCAP file {path}: {reason}")]
    Mcap {
        /// The file.
        path: PathBuf,
        /// What the writer said.
        reason: String,
    },
    /// The live server could not start.
    #[error("Foxglove live server on {addr}: {reason}")]
    Server {
        /// The address asked for.
        addr: SocketAddr,
        /// What the server said.
        reason: String,
    },
    /// The recorder's thread stopped before the run ended.
    #[error("the log thread stopped: {0}")]
    Thread(String),
}

/// Where a run's messages go and how.
#[derive(Debug, Clone)]
pub struct RecorderConfig {
    /// The MCAP file to write (`None`: none, e.g. a live view only).
    pub mcap: Option<PathBuf>,
    /// Serve the channels live over the Foxglove WebSocket protocol on this address (port 0
    /// picks a free one).
    pub foxglove: Option<SocketAddr>,
    /// Rates of the slower channels.
    pub publisher: PublisherConfig,
    /// Wait for the log rather than drop a tick when the queue is full (simulation: yes;
    /// hardware: no).
    pub lossless: bool,
    /// Ticks that may wait in the queue.
    pub queue: usize,
    /// Name of the live server (shown by Foxglove).
    pub name: String,
    /// The scene's objects (obstacles, objects, cabinet parts) drawn in `/scene`, their poses
    /// given each tick to [`RunRecorder::record_with_scene`].
    pub scene_objects: Vec<Shape>,
}

impl Default for RecorderConfig {
    fn default() -> Self {
        Self {
            mcap: None,
            foxglove: None,
            publisher: PublisherConfig::default(),
            lossless: true,
            queue: 2048,
            name: "locoman".into(),
            scene_objects: Vec::new(),
        }
    }
}

impl RecorderConfig {
    /// A lossless MCAP file at `path`.
    pub fn mcap(path: impl Into<PathBuf>) -> Self {
        Self {
            mcap: Some(path.into()),
            ..Self::default()
        }
    }
}

/// What the recorder wrote.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct RecorderStats {
    /// Ticks handed to the recorder and written.
    pub ticks: u64,
    /// Ticks dropped because the queue was full (only when not lossless).
    pub dropped: u64,
    /// Messages written over all channels.
    pub messages: u64,
}

/// The running recorder (see the module docs). [`RunRecorder::finish`] closes the file; a
/// recorder dropped without it still closes the file, on its thread.
pub struct RunRecorder {
    to_log: Option<SyncSender<Box<LogFrame>>>,
    pool: Receiver<Box<LogFrame>>,
    thread: Option<JoinHandle<Result<RecorderStats, LogError>>>,
    /// A frame the full queue did not take, reused next tick.
    spare: Option<Box<LogFrame>>,
    /// An empty frame sized for the model, cloned while the pool fills.
    blank: LogFrame,
    lossless: bool,
    dropped: u64,
    /// Log time of the runtime's time 0, ns since the Unix epoch.
    start_ns: u64,
    server_addr: Option<SocketAddr>,
}

impl RunRecorder {
    /// Starts recording runs of `model` as `config` says; the log's times are the runtime's
    /// times from now (wall clock) on.
    pub fn start(model: &Model, config: RecorderConfig) -> Result<Self, LogError> {
        let ctx = Context::new();
        let mcap = match &config.mcap {
            None => None,
            Some(path) => {
                let options = McapWriteOptions::default()
                    .compression(Some(McapCompression::Zstd))
                    .compression_threads(0)
                    .chunk_size(Some(4 << 20))
                    .compression_level(9)
                    .profile("locoman");
                let writer = ctx
                    .mcap_writer_with_options(options)
                    .create(std::io::BufWriter::new(
                        std::fs::File::create(path).map_err(|e| LogError::Mcap {
                            path: path.clone(),
                            reason: e.to_string(),
                        })?,
                    ))
                    .map_err(|e| LogError::Mcap {
                        path: path.clone(),
                        reason: e.to_string(),
                    })?;
                Some((writer, path.clone()))
            }
        };
        let server = match config.foxglove {
            None => None,
            Some(addr) => Some(
                WebSocketServer::new()
                    .name(config.name.clone())
                    .bind(addr.ip().to_string(), addr.port())
                    .context(&ctx)
                    .start_blocking()
                    .map_err(|e| LogError::Server {
                        addr,
                        reason: e.to_string(),
                    })?,
            ),
        };
        let server_addr = server.as_ref().zip(config.foxglove).map(|(s, a)| {
            let mut a = a;
            a.set_port(s.port());
            a
        });
        let start_ns = std::time::SystemTime::now()
            .duration_since(std::time::UNIX_EPOCH)
            .map(|d| d.as_nanos() as u64)
            .unwrap_or(0);
        let queue = config.queue.max(1);
        let (to_log, from_control) = std::sync::mpsc::sync_channel::<Box<LogFrame>>(queue);
        let (to_pool, pool) = std::sync::mpsc::sync_channel::<Box<LogFrame>>(queue + 2);
        let mut publisher = Publisher::new(model, &ctx, config.publisher, config.scene_objects);
        let thread = std::thread::Builder::new()
            .name("locoman-log".into())
            .spawn(move || {
                let mut ticks = 0u64;
                for frame in from_control {
                    let ns = start_ns.saturating_add((frame.record.time.max(0.0) * 1e9) as u64);
                    publisher.publish(&frame, ns);
                    ticks += 1;
                    let _ = to_pool.try_send(frame);
                }
                if let Some(s) = server {
                    s.stop().wait_blocking();
                }
                if let Some((writer, path)) = mcap {
                    writer.close().map_err(|e| LogError::Mcap {
                        path,
                        reason: e.to_string(),
                    })?;
                }
                drop(ctx);
                Ok(RecorderStats {
                    ticks,
                    dropped: 0,
                    messages: publisher.messages,
                })
            })
            .map_err(|e| LogError::Thread(e.to_string()))?;
        Ok(Self {
            to_log: Some(to_log),
            pool,
            thread: Some(thread),
            spare: None,
            blank: LogFrame::new(model),
            lossless: config.lossless,
            dropped: 0,
            start_ns,
            server_addr,
        })
    }

    /// The live server's address (its port resolved), if serving.
    pub fn server_addr(&self) -> Option<SocketAddr> {
        self.server_addr
    }

    /// The log time of the runtime's time 0, ns since the Unix epoch.
    pub fn start_ns(&self) -> u64 {
        self.start_ns
    }

    /// Hands one tick to the log: the runtime's `record` and the simulator's `truth` (`None`
    /// on hardware). Errors only when the log's thread has stopped.
    pub fn record(
        &mut self,
        record: &TickRecord,
        truth: Option<&GroundTruth>,
    ) -> Result<(), LogError> {
        self.record_with_scene(record, truth, &[])
    }

    /// [`RunRecorder::record`] with the poses of the scene's objects (world, m), in the order
    /// of [`RecorderConfig::scene_objects`].
    pub fn record_with_scene(
        &mut self,
        record: &TickRecord,
        truth: Option<&GroundTruth>,
        scene_poses: &[(Vec3, Mat3)],
    ) -> Result<(), LogError> {
        let Some(tx) = &self.to_log else {
            return Err(LogError::Thread("already finished".into()));
        };
        let mut frame = self
            .spare
            .take()
            .or_else(|| self.pool.try_recv().ok())
            .unwrap_or_else(|| Box::new(self.blank.clone()));
        frame.fill(record, truth, scene_poses);
        let sent = if self.lossless {
            tx.send(frame).map_err(|_| ())
        } else {
            match tx.try_send(frame) {
                Ok(()) => Ok(()),
                Err(TrySendError::Full(f)) => {
                    self.dropped += 1;
                    self.spare = Some(f);
                    Ok(())
                }
                Err(TrySendError::Disconnected(_)) => Err(()),
            }
        };
        if sent.is_err() {
            return Err(self.join_error());
        }
        Ok(())
    }

    fn join_error(&mut self) -> LogError {
        self.to_log = None;
        match self.thread.take().map(|t| t.join()) {
            Some(Ok(Err(e))) => e,
            Some(Err(_)) => LogError::Thread("it panicked".into()),
            _ => LogError::Thread("it ended early".into()),
        }
    }

    /// Waits for the queue to drain and closes the file (and the live server).
    pub fn finish(mut self) -> Result<RecorderStats, LogError> {
        self.to_log = None;
        let stats = match self.thread.take().map(|t| t.join()) {
            Some(Ok(r)) => r?,
            Some(Err(_)) => return Err(LogError::Thread("it panicked".into())),
            None => return Err(LogError::Thread("already finished".into())),
        };
        Ok(RecorderStats {
            dropped: self.dropped,
            ..stats
        })
    }
}

impl Drop for RunRecorder {
    fn drop(&mut self) {
        self.to_log = None;
        if let Some(t) = self.thread.take() {
            let _ = t.join();
        }
    }
}

/// The run folder's MCAP file name.
pub const MCAP_FILE: &str = "run.mcap";

/// `dir/run.mcap`.
pub fn mcap_path(dir: &Path) -> PathBuf {
    dir.join(MCAP_FILE)
}
