//! The two mappings of the one error type ([`ServiceError`], what the wire parsers and the use
//! cases return): HTTP status + docs/api.md JSON body, and gRPC status + `google.rpc.BadRequest`
//! details. Both matches are exhaustive.

use axum::http::{HeaderValue, StatusCode, header};
use axum::response::{IntoResponse, Response};
use tonic_types::{ErrorDetails, StatusExt};

use crate::wire::{ErrorKind, ServiceError};

/// Seconds a shed client is told to wait.
pub const RETRY_AFTER_S: u64 = 1;

/// HTTP status of an error kind (docs/api.md table).
pub fn http_status(kind: ErrorKind) -> StatusCode {
    match kind {
        ErrorKind::InvalidArgument => StatusCode::BAD_REQUEST,
        ErrorKind::NotFound => StatusCode::NOT_FOUND,
        ErrorKind::MethodNotAllowed => StatusCode::METHOD_NOT_ALLOWED,
        ErrorKind::PayloadTooLarge => StatusCode::PAYLOAD_TOO_LARGE,
        ErrorKind::UnsupportedMediaType => StatusCode::UNSUPPORTED_MEDIA_TYPE,
        ErrorKind::Overloaded | ErrorKind::ShuttingDown => StatusCode::SERVICE_UNAVAILABLE,
        ErrorKind::DeadlineExceeded => StatusCode::GATEWAY_TIMEOUT,
        ErrorKind::Unauthenticated => StatusCode::UNAUTHORIZED,
        ErrorKind::Internal => StatusCode::INTERNAL_SERVER_ERROR,
    }
}

/// gRPC code of an error kind (docs/api.md table).
pub fn grpc_code(kind: ErrorKind) -> tonic::Code {
    match kind {
        ErrorKind::InvalidArgument => tonic::Code::InvalidArgument,
        ErrorKind::NotFound => tonic::Code::NotFound,
        ErrorKind::MethodNotAllowed => tonic::Code::Unimplemented,
        ErrorKind::PayloadTooLarge => tonic::Code::InvalidArgument,
        ErrorKind::UnsupportedMediaType => tonic::Code::InvalidArgument,
        ErrorKind::Overloaded => tonic::Code::ResourceExhausted,
        // What gRPC clients' retry policies retry on another backend.
        ErrorKind::ShuttingDown => tonic::Code::Unavailable,
        ErrorKind::DeadlineExceeded => tonic::Code::DeadlineExceeded,
        ErrorKind::Unauthenticated => tonic::Code::Unauthenticated,
        ErrorKind::Internal => tonic::Code::Internal,
    }
}

impl ServiceError {
    /// The gRPC status with BadRequest field violations.
    pub fn to_status(&self) -> tonic::Status {
        let e = self;
        let code = grpc_code(e.kind);
        if e.kind == ErrorKind::DeadlineExceeded && e.progress.is_some() {
            // Resumable (terrain §8): the message says how far it got; retry at once.
            let retry = std::time::Duration::from_secs(RETRY_AFTER_S);
            let details = ErrorDetails::with_retry_info(Some(retry));
            return tonic::Status::with_error_details(code, e.message.clone(), details);
        }
        if e.violations.is_empty() {
            return tonic::Status::new(code, e.message.clone());
        }
        let mut details = ErrorDetails::new();
        for v in &e.violations {
            details.add_bad_request_violation(v.field.clone(), v.reason.clone());
        }
        tonic::Status::with_error_details(code, e.message.clone(), details)
    }
}

impl IntoResponse for ServiceError {
    fn into_response(self) -> Response {
        let status = http_status(self.kind);
        if status.is_server_error() && self.kind == ErrorKind::Internal {
            tracing::error!(message = %self.message, "internal error");
        }
        let mut resp = (status, axum::Json(self.body())).into_response();
        if self.kind == ErrorKind::Unauthenticated {
            resp.headers_mut().insert(
                header::WWW_AUTHENTICATE,
                HeaderValue::from_static("Bearer realm=\"slopesteer\""),
            );
        }
        // Overloaded: try again shortly; a long request past its deadline: its answered part
        // is cached, so the same request again resumes at once (terrain §8).
        let resumable = self.kind == ErrorKind::DeadlineExceeded && self.progress.is_some();
        if matches!(self.kind, ErrorKind::Overloaded | ErrorKind::ShuttingDown) || resumable {
            resp.headers_mut().insert(
                header::RETRY_AFTER,
                HeaderValue::from_str(&RETRY_AFTER_S.to_string()).expect("digits"),
            );
        }
        resp
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_kind_maps_on_both_transports() {
        for k in [
            ErrorKind::InvalidArgument,
            ErrorKind::NotFound,
            ErrorKind::MethodNotAllowed,
            ErrorKind::PayloadTooLarge,
            ErrorKind::UnsupportedMediaType,
            ErrorKind::Overloaded,
            ErrorKind::ShuttingDown,
            ErrorKind::DeadlineExceeded,
            ErrorKind::Unauthenticated,
            ErrorKind::Internal,
        ] {
            let s = http_status(k);
            assert!(s.is_client_error() || s.is_server_error());
            assert_ne!(grpc_code(k), tonic::Code::Ok);
            // Only a bug is a 500.
            assert_eq!(
                s == StatusCode::INTERNAL_SERVER_ERROR,
                k == ErrorKind::Internal
            );
        }
    }
}
