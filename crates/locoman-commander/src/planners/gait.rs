//! Phase-based gait scheduler (docs/reference-notes.md §13): each leg's phase advances at the gait frequency with
//! a fixed offset; a leg swings during the last `swing_fraction` of its cycle.

/// Gait parameters. Default: the reference trot, 2 Hz, offsets (FR, FL, RR, RL) = (0, π, π, 0),
/// swing 45 % of the cycle (stance 0.275 s, swing 0.225 s).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GaitParams {
    /// Cycle frequency, Hz.
    pub frequency: f64,
    /// Phase offsets of FR, FL, RR, RL, rad.
    pub offsets: [f64; 4],
    /// Fraction of the cycle in swing.
    pub swing_fraction: f64,
}

impl Default for GaitParams {
    fn default() -> Self {
        Self {
            frequency: 2.0,
            offsets: [0.0, std::f64::consts::PI, std::f64::consts::PI, 0.0],
            swing_fraction: 0.45,
        }
    }
}

/// Where a leg is in its cycle.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum LegPhase {
    /// On the ground; progress through stance in [0, 1).
    Stance(f64),
    /// In the air; progress through swing in [0, 1).
    Swing(f64),
}

impl LegPhase {
    /// True in stance.
    pub fn in_contact(&self) -> bool {
        matches!(self, LegPhase::Stance(_))
    }
}

/// The gait clock.
#[derive(Debug, Clone)]
pub struct TrotGait {
    params: GaitParams,
    phase: f64,
}

impl TrotGait {
    /// A gait at phase zero (the first diagonal pair, FL+RR, starts in late stance).
    pub fn new(params: GaitParams) -> Self {
        Self { params, phase: 0.0 }
    }

    /// The parameters.
    pub fn params(&self) -> &GaitParams {
        &self.params
    }

    /// Stance duration, s.
    pub fn stance_duration(&self) -> f64 {
        (1.0 - self.params.swing_fraction) / self.params.frequency
    }

    /// Swing duration, s.
    pub fn swing_duration(&self) -> f64 {
        self.params.swing_fraction / self.params.frequency
    }

    /// Sets the cycle frequency, Hz (positive and finite, else unchanged); the phase goes on
    /// from where it is, so each leg's progress through stance or swing stays continuous.
    pub fn set_frequency(&mut self, frequency: f64) {
        if frequency.is_finite() && frequency > 0.0 {
            self.params.frequency = frequency;
        }
    }

    /// Advances the clock by `dt` seconds.
    pub fn advance(&mut self, dt: f64) {
        self.phase = (self.phase + std::f64::consts::TAU * self.params.frequency * dt)
            .rem_euclid(std::f64::consts::TAU);
    }

    /// Each leg's phase (FR, FL, RR, RL).
    pub fn legs(&self) -> [LegPhase; 4] {
        let cutoff = std::f64::consts::TAU * (1.0 - self.params.swing_fraction);
        self.params.offsets.map(|o| {
            let p = (self.phase + o).rem_euclid(std::f64::consts::TAU);
            if p > cutoff {
                LegPhase::Swing((p - cutoff) / (std::f64::consts::TAU - cutoff))
            } else {
                LegPhase::Stance(p / cutoff)
            }
        })
    }
}
