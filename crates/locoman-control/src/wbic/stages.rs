//! The stages of one tick and their optional wall-time record (`locoman bench wbc --stages`).

use std::time::Instant;

/// A stage of [`super::WholeBodyController::compute`], in the order they run.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum WbcStage {
    /// `M` (CRBA and armature), its tree-sparse factor, `h`, the zero-acceleration kinematics.
    RigidBody,
    /// The stance feet's Jacobians and drifts.
    ContactSet,
    /// The task stack: Jacobians, errors, PD accelerations and drifts of every task.
    Tasks,
    /// The prioritised hierarchy (contact level, task levels, joint-limit passes).
    Hierarchy,
    /// The safety checks, the range clamp and the acceleration clips.
    Safety,
    /// The contact QP.
    ContactQp,
    /// The torques and the output.
    Torques,
}

impl WbcStage {
    /// How many stages a tick has.
    pub const COUNT: usize = 7;
    /// Every stage, in order.
    pub const ALL: [WbcStage; Self::COUNT] = [
        WbcStage::RigidBody,
        WbcStage::ContactSet,
        WbcStage::Tasks,
        WbcStage::Hierarchy,
        WbcStage::Safety,
        WbcStage::ContactQp,
        WbcStage::Torques,
    ];

    /// A short name (benchmark rows).
    pub fn name(self) -> &'static str {
        match self {
            WbcStage::RigidBody => "rigid_body",
            WbcStage::ContactSet => "contact_set",
            WbcStage::Tasks => "tasks",
            WbcStage::Hierarchy => "hierarchy",
            WbcStage::Safety => "safety",
            WbcStage::ContactQp => "contact_qp",
            WbcStage::Torques => "torques",
        }
    }
}

/// Each stage's wall time in the last tick, when enabled.
#[derive(Debug, Clone, Default)]
pub(super) struct StageClock {
    pub enabled: bool,
    pub seconds: [f64; WbcStage::COUNT],
    last: Option<Instant>,
}

impl StageClock {
    /// Turns the record on or off.
    pub fn set_enabled(&mut self, on: bool) {
        self.enabled = on;
        self.last = None;
    }

    /// A tick starts: every stage reads 0 until it ends.
    pub fn start(&mut self) {
        if self.enabled {
            self.seconds = [0.0; WbcStage::COUNT];
            self.last = Some(Instant::now());
        }
    }

    /// `stage` ended now.
    pub fn lap(&mut self, stage: WbcStage) {
        if let Some(last) = self.last.as_mut() {
            let now = Instant::now();
            self.seconds[stage as usize] = (now - *last).as_secs_f64();
            *last = now;
        }
    }
}
