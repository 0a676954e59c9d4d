//! Why a tick produced no new command.

use locoman_dynamics::DynamicsError;

use super::QpError;

/// Why a tick produced no new command (the last safe one stands).
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum WbcError {
    /// The state or command is invalid.
    #[error("bad input: {reason}")]
    BadInput {
        /// What is wrong.
        reason: String,
    },
    /// The dynamics refused the state.
    #[error("dynamics: {0}")]
    Dynamics(#[from] DynamicsError),
    /// The contact QP failed.
    #[error("contact QP: {0}")]
    Qp(#[from] QpError),
    /// The model lacks a limb the controller needs.
    #[error("robot layout: {0}")]
    Layout(#[from] locoman_model::layout::LayoutError),
    /// A safety limit would be exceeded.
    #[error("safety: joint `{joint}` {quantity} = {value} exceeds {limit} {}", quantity.unit())]
    Unsafe {
        /// The joint.
        joint: String,
        /// Which limit.
        quantity: SafetyQuantity,
        /// Its value (rad, rad/s or rad/s²).
        value: f64,
        /// The limit, same unit.
        limit: f64,
    },
}

/// The quantities the safety check limits per joint ([`SafetyLimits`](super::SafetyLimits)).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum SafetyQuantity {
    /// The position step Δq of one tick, rad.
    DeltaQ,
    /// The desired velocity q̇_des, rad/s.
    DesiredVelocity,
    /// The commanded acceleration q̈_cmd, rad/s².
    CommandedAcceleration,
}

impl SafetyQuantity {
    /// The unit of its values.
    pub fn unit(self) -> &'static str {
        match self {
            SafetyQuantity::DeltaQ => "rad",
            SafetyQuantity::DesiredVelocity => "rad/s",
            SafetyQuantity::CommandedAcceleration => "rad/s²",
        }
    }
}

impl std::fmt::Display for SafetyQuantity {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            SafetyQuantity::DeltaQ => "|Δq|",
            SafetyQuantity::DesiredVelocity => "|q̇_des|",
            SafetyQuantity::CommandedAcceleration => "|q̈_cmd|",
        })
    }
}
