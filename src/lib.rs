//! slopesteer: steady slope steering of articulated tracked vehicles.
//!
//! `model` is the physics core (spec.md); `wire` is the JSON contract of api.md shared by the CLI
//! and the transports.

pub mod cli;
pub mod model;
pub mod wire;
