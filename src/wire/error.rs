//! The error of every use case (`ServiceError`: what went wrong, and which fields) and its wire
//! shape (docs/api.md "Errors"), shared by the service, the CLI and both transports.

use serde::{Deserialize, Serialize};

use crate::model::{ModelError, Violation};

/// Error classes of docs/api.md; each transport maps them to its status in one place.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum ErrorKind {
    /// Bad JSON, unknown field, missing field, out-of-range value.
    InvalidArgument,
    /// Unknown route or preset path.
    NotFound,
    /// Wrong HTTP method.
    MethodNotAllowed,
    /// Body or batch too large.
    PayloadTooLarge,
    /// Wrong content type.
    UnsupportedMediaType,
    /// Load shed.
    Overloaded,
    /// The drain deadline passed while the request was being answered (the server is
    /// stopping): docs/api.md's `overloaded` code, so a client retries elsewhere.
    ShuttingDown,
    /// Deadline passed.
    DeadlineExceeded,
    /// No valid API key (when keys are configured).
    Unauthenticated,
    /// A bug.
    Internal,
}

impl ErrorKind {
    /// The docs/api.md `error` code.
    pub fn code(self) -> &'static str {
        match self {
            ErrorKind::InvalidArgument => "invalid_argument",
            ErrorKind::NotFound => "not_found",
            ErrorKind::MethodNotAllowed => "method_not_allowed",
            ErrorKind::PayloadTooLarge => "payload_too_large",
            ErrorKind::UnsupportedMediaType => "unsupported_media_type",
            ErrorKind::Overloaded | ErrorKind::ShuttingDown => "overloaded",
            ErrorKind::DeadlineExceeded => "deadline_exceeded",
            ErrorKind::Unauthenticated => "unauthenticated",
            ErrorKind::Internal => "internal",
        }
    }
}

/// One field violation on the wire.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize, utoipa::ToSchema)]
pub struct ViolationDto {
    /// Dotted JSON path.
    pub field: String,
    /// The rule broken.
    pub reason: String,
}

/// What went wrong in a use case: its kind (each transport maps it to its status in one place,
/// `api::error`), a message and the offending fields.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct ServiceError {
    /// Class.
    pub kind: ErrorKind,
    /// Human-readable message.
    pub message: String,
    /// Field violations (empty for malformed JSON).
    pub violations: Vec<ViolationDto>,
    /// With `DeadlineExceeded` on a long request: how far it got.
    pub progress: Option<ProgressDto>,
}

/// How far a long request got before its deadline (terrain §8): a map's lattice points.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, utoipa::ToSchema)]
pub struct ProgressDto {
    /// Answered (solved now, or from the cache); they stay cached, so the same request again
    /// resumes from here.
    pub done: u64,
    /// All of the request's.
    pub total: u64,
}

/// The JSON body of every error (docs/api.md).
#[derive(Debug, Clone, PartialEq, Eq, Serialize, utoipa::ToSchema)]
pub struct ErrorBody {
    /// docs/api.md error code.
    pub error: &'static str,
    /// Message.
    pub message: String,
    /// Violations.
    pub violations: Vec<ViolationDto>,
    /// With `deadline_exceeded` on a map: how far it got.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub progress: Option<ProgressDto>,
}

impl ServiceError {
    /// An error of `kind` without violations.
    pub fn new(kind: ErrorKind, message: impl Into<String>) -> Self {
        Self {
            kind,
            message: message.into(),
            violations: Vec::new(),
            progress: None,
        }
    }

    /// Invalid input with one field violation.
    pub fn field(field: impl Into<String>, reason: impl Into<String>) -> Self {
        let v = ViolationDto {
            field: field.into(),
            reason: reason.into(),
        };
        Self {
            kind: ErrorKind::InvalidArgument,
            message: format!("{}: {}", v.field, v.reason),
            violations: vec![v],
            progress: None,
        }
    }

    /// Prefixes every violation path with `prefix` (e.g. `cells[3]`); the message is then
    /// written from the violations (or prefixed, when there are none).
    pub fn within(self, prefix: &str) -> Self {
        if self.violations.is_empty() {
            let message = format!("{prefix}: {}", self.message);
            return Self { message, ..self };
        }
        self.map_fields(|field| {
            if field.is_empty() {
                prefix.to_string()
            } else {
                format!("{prefix}.{field}")
            }
        })
    }

    /// Renames every violation's field with `f` (e.g. core paths to a request's own) and
    /// rewrites the message from the renamed violations.
    pub fn map_fields(mut self, f: impl Fn(&str) -> String) -> Self {
        for v in &mut self.violations {
            v.field = f(&v.field);
        }
        self.message = self
            .violations
            .iter()
            .map(|v| format!("{}: {}", v.field, v.reason))
            .collect::<Vec<_>>()
            .join("; ");
        self
    }

    /// The JSON body.
    pub fn body(&self) -> ErrorBody {
        ErrorBody {
            error: self.kind.code(),
            message: self.message.clone(),
            violations: self.violations.clone(),
            progress: self.progress,
        }
    }
}

impl From<ModelError> for ServiceError {
    fn from(e: ModelError) -> Self {
        if e == ModelError::Cancelled {
            return ServiceError::new(ErrorKind::DeadlineExceeded, e.to_string());
        }
        let violations = e
            .violations()
            .into_iter()
            .map(|Violation { field, reason }| ViolationDto { field, reason })
            .collect();
        ServiceError {
            kind: ErrorKind::InvalidArgument,
            message: e.to_string(),
            violations,
            progress: None,
        }
    }
}

impl std::fmt::Display for ServiceError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{}: {}", self.kind.code(), self.message)
    }
}

impl std::error::Error for ServiceError {}
