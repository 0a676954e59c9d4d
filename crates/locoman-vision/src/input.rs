//! The vision platform as a teleoperation input: the frames of a replay folder or of the
//! cameras' streams ([`crate::stream`]) through the tracker into [`VisionFrame`]s, the operator's tracked body for the human-motion mapping of
//! `locoman-teleop`, with what else the operator did at that frame (the clutch, a mode request
//! recorded beside the images).
//!
//! Detection takes tens of milliseconds a frame, so a control loop must not run it on its own
//! thread: [`VisionSource::spawn_paced`] runs the source on a thread of its own, each frame at
//! its time, and hands the frames over through a channel that the loop polls.

use crate::replay::Replay;
use crate::stream::StreamSet;
use crate::tracker::Tracker;
use crate::VisionError;
use locoman_commander::Mode;
use locoman_teleop::human::HumanFrame;
use std::sync::mpsc;
use std::time::{Duration, Instant};

/// One processed frame.
#[derive(Debug, Clone, PartialEq)]
pub struct VisionFrame {
    /// Its time in the replay, s.
    pub t: f64,
    /// The operator's tracked body and clutch.
    pub human: HumanFrame,
    /// A mode the operator asked for at this frame.
    pub request: Option<Mode>,
    /// Shells tracked (seen, or held).
    pub tracked: usize,
    /// Each shell's tracked pose, in the order of the tracker's shells (`None`: not tracked).
    pub shells: Vec<Option<locoman_model::spatial::Se3>>,
    /// Time the tracker took, s.
    pub cost_s: f64,
}

/// Where a source's frames come from.
#[derive(Debug)]
enum Frames {
    /// A replay folder, frame by frame, each at its recorded time.
    Replay { replay: Replay, next: usize },
    /// Raw streams (live cameras, video files): frame sets as they come, timed by the wall
    /// clock; the clutch held throughout and one mode request with the first frame.
    Streams {
        set: StreamSet,
        start: Instant,
        /// A mode to ask for, and from when on, s.
        request: Option<(Mode, f64)>,
    },
}

/// A replay folder or the cameras' streams, read through the tracker, frame by frame.
#[derive(Debug)]
pub struct VisionSource {
    tracker: Tracker,
    frames: Frames,
}

impl VisionSource {
    /// The frames of `replay` through `tracker`.
    pub fn new(tracker: Tracker, replay: Replay) -> Self {
        Self {
            tracker,
            frames: Frames::Replay { replay, next: 0 },
        }
    }

    /// The frame sets of `streams` through `tracker`, as they come (times from now on). With no
    /// operator's clutch beside the cameras it is held engaged, so the robot follows the
    /// operator from the first frame in which the shells are seen; `request`, a mode to ask
    /// for with the first frame at or after its time (s: the robot must have stood up).
    pub fn from_streams(
        tracker: Tracker,
        streams: StreamSet,
        request: Option<(Mode, f64)>,
    ) -> Self {
        Self {
            tracker,
            frames: Frames::Streams {
                set: streams,
                start: Instant::now(),
                request,
            },
        }
    }

    /// The tracker.
    pub fn tracker(&self) -> &Tracker {
        &self.tracker
    }

    /// When frame `k` of a replay is due, s (`None` for streams, due as they come, or past the
    /// last frame).
    fn due(&self) -> Option<f64> {
        match &self.frames {
            Frames::Replay { replay, next } => replay.frames.get(*next).map(|f| f.t),
            Frames::Streams { .. } => None,
        }
    }

    /// Processes the next frame; `None` after the last.
    pub fn next_frame(&mut self) -> Option<Result<VisionFrame, VisionError>> {
        let started = Instant::now();
        let (t, clutch, request, images) = match &mut self.frames {
            Frames::Replay { replay, next } => {
                let k = *next;
                let info = replay.frames.get(k)?.clone();
                *next += 1;
                (info.t, info.clutch, info.request, replay.images(k))
            }
            Frames::Streams {
                set,
                start,
                request,
            } => {
                let images = set.next_set()?;
                let t = start.elapsed().as_secs_f64();
                let due = request.filter(|(_, at)| t >= *at).map(|(m, _)| m);
                if due.is_some() {
                    *request = None;
                }
                (t, true, due, images)
            }
        };
        let result = images.and_then(|images| {
            self.tracker.process(t, &images)?;
            Ok(VisionFrame {
                t,
                human: self.tracker.human_frame(clutch),
                request,
                tracked: self.tracker.tracks().iter().flatten().count(),
                shells: self
                    .tracker
                    .tracks()
                    .iter()
                    .map(|t| t.map(|t| t.world_from_shell))
                    .collect(),
                cost_s: started.elapsed().as_secs_f64(),
            })
        });
        Some(result)
    }

    /// Runs the source on a thread of its own (a replay's frame `k` no earlier than `start`
    /// plus its time; streams as their frames come); the frames (or the error that ended it)
    /// come through the channel, which closes after the last.
    pub fn spawn_paced(
        mut self,
        start: Instant,
    ) -> (
        mpsc::Receiver<Result<VisionFrame, VisionError>>,
        std::thread::JoinHandle<()>,
    ) {
        let (tx, rx) = mpsc::channel();
        let handle = std::thread::spawn(move || loop {
            if let Some(t) = self.due() {
                let due = start + Duration::from_secs_f64(t.max(0.0));
                if let Some(wait) = due.checked_duration_since(Instant::now()) {
                    std::thread::sleep(wait);
                }
            }
            let Some(frame) = self.next_frame() else {
                break;
            };
            let failed = frame.is_err();
            if tx.send(frame).is_err() || failed {
                break;
            }
        });
        (rx, handle)
    }
}
