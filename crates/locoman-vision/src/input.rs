//! The vision platform as a teleoperation input: the frames of a replay folder through the
//! tracker into [`VisionFrame`]s, the operator's tracked body for the human-motion mapping of
//! `locoman-teleop`, with what else the operator did at that frame (the clutch, a mode request
//! recorded beside the images).
//!
//! Detection takes tens of milliseconds a frame, so a control loop must not run it on its own
//! thread: [`VisionSource::spawn_paced`] runs the source on a thread of its own, each frame at
//! its time, and hands the frames over through a channel that the loop polls.

use crate::replay::Replay;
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

/// A replay folder read through the tracker, frame by frame.
#[derive(Debug)]
pub struct VisionSource {
    tracker: Tracker,
    replay: Replay,
    next: usize,
}

impl VisionSource {
    /// The frames of `replay` through `tracker`.
    pub fn new(tracker: Tracker, replay: Replay) -> Self {
        Self {
            tracker,
            replay,
            next: 0,
        }
    }

    /// The replay's frame times, s.
    pub fn times(&self) -> Vec<f64> {
        self.replay.frames.iter().map(|f| f.t).collect()
    }

    /// The tracker.
    pub fn tracker(&self) -> &Tracker {
        &self.tracker
    }

    /// Processes the next frame; `None` after the last.
    pub fn next_frame(&mut self) -> Option<Result<VisionFrame, VisionError>> {
        let k = self.next;
        let info = self.replay.frames.get(k)?.clone();
        self.next += 1;
        let started = Instant::now();
        let result = self.replay.images(k).and_then(|images| {
            self.tracker.process(info.t, &images)?;
            Ok(VisionFrame {
                t: info.t,
                human: self.tracker.human_frame(info.clutch),
                request: info.request,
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

    /// Runs the source on a thread of its own, frame `k` no earlier than `start` plus its time;
    /// the frames (or the error that ended it) come through the channel, which closes after the
    /// last.
    pub fn spawn_paced(
        mut self,
        start: Instant,
    ) -> (
        mpsc::Receiver<Result<VisionFrame, VisionError>>,
        std::thread::JoinHandle<()>,
    ) {
        let (tx, rx) = mpsc::channel();
        let handle = std::thread::spawn(move || {
            while let Some(t) = self.replay.frames.get(self.next).map(|f| f.t) {
                let due = start + Duration::from_secs_f64(t.max(0.0));
                if let Some(wait) = due.checked_duration_since(Instant::now()) {
                    std::thread::sleep(wait);
                }
                let Some(frame) = self.next_frame() else {
                    break;
                };
                let failed = frame.is_err();
                if tx.send(frame).is_err() || failed {
                    break;
                }
            }
        });
        (rx, handle)
    }
}
