//! The transports over [`crate::service`]: HTTP/JSON (`http`), gRPC (`grpc`, with every
//! protobuf conversion in `grpc::convert`), the server that puts both on one port with health,
//! reflection and graceful shutdown (`server`), its accept loop and TLS (`listener`, `tls`),
//! API keys (`auth`), the load-test ceiling (`ceiling`), and the error mappings (`error`).

pub mod auth;
pub mod ceiling;
pub mod error;
pub mod grpc;
pub mod http;
pub mod listener;
pub mod observe;
pub mod openapi;
pub mod request_schemas;
pub mod server;
pub mod tls;
pub mod web;

pub use crate::service::{Arrival, BatchChunk, CacheStatus, Service, chunk_cells, with_deadline};
