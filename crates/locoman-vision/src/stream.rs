//! Live cameras and video files as raw grey frame streams: each camera's frames are
//! `width × height` bytes, one after another, read from a file, a FIFO or a program's output.
//! Any capture tool writes that, so one reader covers a V4L2 camera, a video file and a
//! network camera:
//!
//! ```sh
//! mkfifo /tmp/front
//! ffmpeg -f v4l2 -video_size 1280x720 -i /dev/video0 -f rawvideo -pix_fmt gray -y /tmp/front &
//! ffmpeg -i front.mp4 -f rawvideo -pix_fmt gray -y /tmp/front &     # or a recorded video
//! ```
//!
//! Each stream is read on a thread of its own. Live, a camera's reader keeps only its newest
//! frame, so that a slow frame set never makes the next one older; from a file, every frame is
//! kept, in order. A frame set is one frame of every camera.
//!
//! Why not a V4L2 crate: the well-kept one (`v4l` 0.14) generates its kernel bindings with
//! bindgen at build time, which needs a libclang that this project's machines do not have
//! (docs/teleop.md); a raw stream needs no binding at all.

use crate::image::GrayImage;
use crate::rig::Rig;
use crate::VisionError;
use std::io::Read;
use std::path::{Path, PathBuf};
use std::sync::{mpsc, Arc, Condvar, Mutex};

/// A live camera's newest frame, replaced by its reader as frames arrive.
#[derive(Debug, Default)]
struct Slot {
    /// The newest frame not yet taken, and whether the stream has ended.
    state: Mutex<(Option<Result<GrayImage, VisionError>>, bool)>,
    arrived: Condvar,
}

/// One camera's stream.
#[derive(Debug)]
enum CameraStream {
    /// From a file: every frame, in order.
    File(mpsc::Receiver<Result<GrayImage, VisionError>>),
    /// Live: the newest frame only.
    Live(Arc<Slot>),
}

/// The streams of every camera of a rig.
#[derive(Debug)]
pub struct StreamSet {
    streams: Vec<CameraStream>,
}

/// Reads the next `w × h` frame of `reader`; `None` at its end.
fn read_frame(
    reader: &mut impl Read,
    path: &Path,
    [w, h]: [usize; 2],
) -> Option<Result<GrayImage, VisionError>> {
    let mut frame = GrayImage::filled(w, h, 0);
    match reader.read_exact(&mut frame.data) {
        Ok(()) => Some(Ok(frame)),
        Err(e) if e.kind() == std::io::ErrorKind::UnexpectedEof => None,
        Err(e) => Some(Err(VisionError::Io {
            path: path.into(),
            reason: e.to_string(),
        })),
    }
}

impl StreamSet {
    /// Opens `paths` (one per camera of `rig`, in its order) as raw grey streams at the rig's
    /// resolutions; `live`: keep only each camera's newest frame.
    pub fn open(rig: &Rig, paths: &[PathBuf], live: bool) -> Result<Self, VisionError> {
        if paths.len() != rig.cameras.len() {
            return Err(crate::config_error(
                "streams",
                format!(
                    "{} streams for the rig's {} cameras",
                    paths.len(),
                    rig.cameras.len()
                ),
            ));
        }
        let mut streams = Vec::new();
        for (cam, path) in rig.cameras.iter().zip(paths) {
            let file = std::fs::File::open(path).map_err(|e| VisionError::Io {
                path: path.clone(),
                reason: e.to_string(),
            })?;
            let mut reader = std::io::BufReader::new(file);
            let size = cam.resolution.map(|n| n as usize);
            let path = path.clone();
            if live {
                let slot = Arc::new(Slot::default());
                let writer = slot.clone();
                std::thread::spawn(move || loop {
                    let frame = read_frame(&mut reader, &path, size);
                    let Ok(mut state) = writer.state.lock() else {
                        return;
                    };
                    let end = !matches!(frame, Some(Ok(_)));
                    if frame.is_some() {
                        state.0 = frame;
                    }
                    state.1 = end;
                    writer.arrived.notify_all();
                    if end {
                        return;
                    }
                });
                streams.push(CameraStream::Live(slot));
            } else {
                // A few frames read ahead.
                let (tx, rx) = mpsc::sync_channel(4);
                std::thread::spawn(move || {
                    while let Some(frame) = read_frame(&mut reader, &path, size) {
                        let failed = frame.is_err();
                        if tx.send(frame).is_err() || failed {
                            return;
                        }
                    }
                });
                streams.push(CameraStream::File(rx));
            }
        }
        Ok(Self { streams })
    }

    /// Opens `camera=path` pairs (each camera of `rig` once).
    pub fn open_named(
        rig: &Rig,
        specs: &[(String, PathBuf)],
        live: bool,
    ) -> Result<Self, VisionError> {
        if let Some((name, _)) = specs
            .iter()
            .find(|(n, _)| !rig.cameras.iter().any(|c| &c.name == n))
        {
            return Err(crate::config_error(
                "streams",
                format!("camera `{name}` is not in the rig"),
            ));
        }
        let paths = rig
            .cameras
            .iter()
            .map(|cam| {
                specs
                    .iter()
                    .find(|(name, _)| name == &cam.name)
                    .map(|(_, p)| p.clone())
                    .ok_or_else(|| {
                        crate::config_error(
                            "streams",
                            format!("no stream for camera `{}`", cam.name),
                        )
                    })
            })
            .collect::<Result<Vec<_>, _>>()?;
        Self::open(rig, &paths, live)
    }

    /// The next frame set, one image per camera: from files each camera's next frame, live
    /// each camera's newest one not yet taken (waiting for it). `None` once a stream has
    /// ended.
    pub fn next_set(&mut self) -> Option<Result<Vec<GrayImage>, VisionError>> {
        let mut out = Vec::with_capacity(self.streams.len());
        for s in &self.streams {
            let frame = match s {
                CameraStream::File(rx) => rx.recv().ok()?,
                CameraStream::Live(slot) => {
                    let mut state = slot.state.lock().ok()?;
                    while state.0.is_none() && !state.1 {
                        state = slot.arrived.wait(state).ok()?;
                    }
                    state.0.take()?
                }
            };
            match frame {
                Ok(image) => out.push(image),
                Err(e) => return Some(Err(e)),
            }
        }
        Some(Ok(out))
    }
}

/// Writes `images` (one frame) to raw stream files `dir/<camera>.gray`, appending.
pub fn append_raw(dir: &Path, rig: &Rig, images: &[GrayImage]) -> Result<(), VisionError> {
    use std::io::Write;
    for (cam, image) in rig.cameras.iter().zip(images) {
        let path = dir.join(format!("{}.gray", cam.name));
        let mut f = std::fs::OpenOptions::new()
            .create(true)
            .append(true)
            .open(&path)
            .map_err(|e| VisionError::Io {
                path: path.clone(),
                reason: e.to_string(),
            })?;
        f.write_all(&image.data).map_err(|e| VisionError::Io {
            path,
            reason: e.to_string(),
        })?;
    }
    Ok(())
}
