//! Errors of the simulator.
//!
//! A step either returns a consistent state or one of these; it never returns positions
//! with NaNs in them or nodes outside the lumen. After an error the simulator's state is
//! unspecified: the caller truncates the episode and calls [`crate::Sim::reset`].

use thiserror::Error;

/// Why the simulator refused or failed.
#[derive(Clone, Debug, PartialEq, Error)]
pub enum SimError {
    /// A parameter is out of range (the message names the field).
    #[error("invalid simulator parameters: {0}")]
    InvalidParams(String),
    /// The insertion pose is not finite or its direction is not a unit vector.
    #[error("invalid insertion: {0}")]
    InvalidInsertion(String),
    /// An action component is not finite (NaN or infinite speeds cannot be clamped).
    #[error("invalid action: {0}")]
    InvalidAction(String),
    /// The solver could not bring the rod back into the lumen or to equilibrium within
    /// its iteration budget.
    #[error(
        "solver did not converge after {iterations} iterations \
         (residual {residual_n:.3e} N, penetration {penetration_mm:.3} mm)"
    )]
    NotConverged {
        /// Newton iterations spent on the failing substep (or relaxation).
        iterations: u32,
        /// Largest unbalanced nodal force at the end, N.
        residual_n: f64,
        /// Deepest penetration of the rod surface into the wall at the end, mm.
        penetration_mm: f64,
    },
    /// A position, force or intermediate value became NaN or infinite.
    #[error("non-finite value in the solver ({0})")]
    NonFinite(&'static str),
}
