//! The physics core: steady slope steering of an articulated tracked vehicle
//! (`../shared/model/spec.md`). Plain synchronous functions over typed SI inputs; no transport,
//! async or serialisation types inside.

pub mod cancel;
pub mod costgrid;
pub mod envelope;
pub mod equilibrium;
pub mod error;
pub mod friction;
pub mod hydraulics;
pub mod inputs;
pub mod kinematics;
pub mod loads;
pub mod newton;
pub mod output;
pub mod presets;
pub mod single_unit;
pub mod soil;
pub mod solve;
pub mod sweep;
pub mod track;
pub mod traverse;
pub mod uncertain;

pub use error::{ModelError, Violation};
pub use inputs::*;
pub use loads::{Contact, PressureStyle};
pub use output::*;
pub use solve::{SolveOptions, WarmStart, solve, solve_with};

/// Version of the model reported with every answer.
pub const MODEL_VERSION: &str = "1.0.0";
