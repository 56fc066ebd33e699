//! slopesteer: steady slope steering of articulated tracked vehicles.
//!
//! `model` is the physics core (`docs/model.md`); `wire` is the JSON contract of `docs/api.md`
//! shared by the CLI and the transports; `terrain` reads elevation models and computes their
//! geometry (`docs/terrain.md`). Doc comments cite those pages' sections as `model §N` and
//! `terrain §N`.

pub mod cli;
pub mod model;
pub mod wire;

/// Generated protobuf and gRPC code for `proto/slopesteer/v1/slopesteer.proto`.
#[allow(missing_docs, clippy::all)]
pub mod pb {
    tonic::include_proto!("slopesteer.v1");
    /// Encoded descriptor set, for gRPC server reflection.
    pub const FILE_DESCRIPTOR_SET: &[u8] =
        tonic::include_file_descriptor_set!("slopesteer_descriptor");
}
pub mod api;
pub mod config;
pub mod metrics;
pub mod service;
pub mod telemetry;
pub mod terrain;
