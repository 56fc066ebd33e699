//! The physics core: steady slope steering of an articulated tracked vehicle
//! (`docs/model.md`). Plain synchronous functions over typed SI inputs; no transport,
//! async or serialisation types inside.
//!
//! - `physics/`: kinematics, loads, soil, friction, track, hydraulics (model §2–§4, §6.4);
//! - `solver/`: equilibrium system, Newton, solve (pre-checks, continuation, classification),
//!   single unit, cancellation (model §5);
//! - `planning/`: sweeps, traversability, envelopes, cost grids, uncertain soil;
//! - here: the typed inputs and their checks, the answer, the presets, the errors.

pub mod error;
pub mod inputs;
pub mod output;
pub mod physics;
pub mod planning;
pub mod presets;
pub mod solver;

pub use error::{ModelError, Violation};
pub use inputs::*;
pub use output::*;
pub use physics::loads::{Contact, PressureStyle};
pub use solver::solve::{SolveOptions, Solved, WarmStart, solve, solve_with};

/// Version of the model reported with every answer.
pub const MODEL_VERSION: &str = "1.0.0";
