//! Typed errors of the physics core.
//!
//! Invalid input is the only error the core returns for a question (a turn that the vehicle
//! cannot hold is an answer, `Status`, model §5.6, never an error); besides it, a computation can
//! be cancelled from outside.

use thiserror::Error;

/// One offending input value: the dotted wire path of the field (docs/api.md "Errors") and the rule
/// it breaks, e.g. `terrain.slope_deg` / `must be in [0, 60)`.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Violation {
    /// Dotted path of the field, as the wire names it (`vehicle.front.mass_kg`).
    pub field: String,
    /// The allowed range or rule, in the wire's units (degrees for angles).
    pub reason: String,
}

impl Violation {
    /// A violation of `field` with `reason`.
    pub fn new(field: impl Into<String>, reason: impl Into<String>) -> Self {
        Self {
            field: field.into(),
            reason: reason.into(),
        }
    }
}

/// Errors of the physics core.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum ModelError {
    /// One or more inputs are outside the ranges of model §1.
    #[error("invalid input: {}", summarise(.0))]
    InvalidInput(Vec<Violation>),
    /// A named preset does not exist.
    #[error("unknown {kind} preset `{name}`")]
    UnknownPreset {
        /// `vehicle`, `soil` or `model`.
        kind: &'static str,
        /// The name that was asked for.
        name: String,
        /// Dotted path of the preset field.
        field: String,
    },
    /// The computation was cancelled (its deadline passed, its client went away or the server
    /// is stopping) before it finished: not an answer, never cached.
    #[error("cancelled before an answer was reached")]
    Cancelled,
}

impl ModelError {
    /// The field violations carried by this error (one for an unknown preset).
    pub fn violations(&self) -> Vec<Violation> {
        match self {
            ModelError::InvalidInput(v) => v.clone(),
            ModelError::UnknownPreset { kind, name, field } => vec![Violation::new(
                field.clone(),
                format!("unknown {kind} preset `{name}`"),
            )],
            ModelError::Cancelled => Vec::new(),
        }
    }
}

fn summarise(v: &[Violation]) -> String {
    v.iter()
        .map(|v| format!("{}: {}", v.field, v.reason))
        .collect::<Vec<_>>()
        .join("; ")
}
