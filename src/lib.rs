//! slopesteer: steady slope steering of articulated tracked vehicles.
//!
//! `model` is the physics core (spec.md); `wire` is the JSON contract of api.md shared by the CLI
//! and the transports.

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
