//! The JSON wire contract of docs/api.md: request/response DTOs and the error shape, shared by the
//! CLI and the transports. Degrees and wire names live here; the core is SI.

pub mod batch;
pub mod costgrid;
pub mod envelope;
pub mod error;
pub mod fast_request;
pub mod input;
pub mod json_out;
pub mod names;
pub mod request;
pub mod response;
pub mod schema;
pub mod shared;
pub mod solve;
pub mod strict_json;
pub mod sweep;
pub mod terrain;
pub mod terrain_map;
pub mod terrain_route;
pub mod uncertainty;

pub use error::{ErrorBody, ErrorKind, ProgressDto, ServiceError};
