//! API keys: off unless keys are configured; then every request needs one, in
//! `authorization: Bearer KEY` or `x-api-key: KEY`, except health (`/healthz`, `/readyz`, gRPC
//! health), CORS preflights, and `/metrics` when `--public-metrics` is set. A missing or wrong
//! key is 401 (`unauthenticated`, `www-authenticate: Bearer`) or gRPC UNAUTHENTICATED. Keys are
//! kept and compared as SHA-256 digests, 32 bytes whatever the key's length, in constant time
//! (`subtle`), so the time of a refusal tells nothing of a key, its length included.

use crate::wire::ServiceError;
use std::path::Path;
use std::sync::Arc;

use axum::extract::{Request, State};
use axum::http::{Method, header};
use axum::middleware::Next;
use axum::response::{IntoResponse, Response};
use subtle::ConstantTimeEq;

use crate::wire::ErrorKind;

/// The configured keys (empty: authentication off).
#[derive(Debug, Clone, Default)]
pub struct ApiKeys {
    /// SHA-256 of each key.
    keys: Vec<[u8; 32]>,
    public_metrics: bool,
}

impl ApiKeys {
    /// Keys from a comma-separated list and from a file of one key per line (`#` comments and
    /// blank lines skipped). A file that cannot be read is a start-up error.
    pub fn load(
        list: Option<&str>,
        file: Option<&Path>,
        public_metrics: bool,
    ) -> std::io::Result<Self> {
        let mut keys: Vec<Vec<u8>> = list
            .unwrap_or("")
            .split(',')
            .map(str::trim)
            .filter(|k| !k.is_empty())
            .map(|k| k.as_bytes().to_vec())
            .collect();
        if let Some(path) = file {
            let text = std::fs::read_to_string(path).map_err(|e| {
                std::io::Error::new(e.kind(), format!("api keys file {}: {e}", path.display()))
            })?;
            keys.extend(
                text.lines()
                    .map(str::trim)
                    .filter(|l| !l.is_empty() && !l.starts_with('#'))
                    .map(|k| k.as_bytes().to_vec()),
            );
        }
        Ok(ApiKeys {
            keys: keys.iter().map(|k| digest(k)).collect(),
            public_metrics,
        })
    }

    /// True when keys are configured.
    pub fn enabled(&self) -> bool {
        !self.keys.is_empty()
    }

    /// True when `offered` is one of the keys; every key's digest is compared with the
    /// offered one's, each in constant time over the same 32 bytes.
    pub fn accepts(&self, offered: &[u8]) -> bool {
        let offered = digest(offered);
        self.keys
            .iter()
            .fold(subtle::Choice::from(0), |ok, k| ok | k.ct_eq(&offered))
            .into()
    }

    fn exempt(&self, req: &Request) -> bool {
        let path = req.uri().path();
        req.method() == Method::OPTIONS
            || path == "/healthz"
            || path == "/readyz"
            // The web page's static files hold no data; its API calls send the key.
            || path == "/"
            || path.starts_with("/web/")
            || path.starts_with("/grpc.health.v1.Health/")
            || (self.public_metrics && path == "/metrics")
    }
}

/// SHA-256 of a key (ring's, already linked for TLS).
fn digest(key: &[u8]) -> [u8; 32] {
    let d = ring::digest::digest(&ring::digest::SHA256, key);
    let mut out = [0u8; 32];
    out.copy_from_slice(d.as_ref());
    out
}

/// The key a request offers, if any.
fn offered(req: &Request) -> Option<&[u8]> {
    let h = req.headers();
    if let Some(v) = h.get("x-api-key") {
        return Some(v.as_bytes());
    }
    let auth = h.get(header::AUTHORIZATION)?.as_bytes();
    let (scheme, rest) = auth.split_at(auth.len().min(7));
    scheme.eq_ignore_ascii_case(b"bearer ").then_some(rest)
}

/// The middleware: passes authenticated (or exempt) requests, refuses the rest.
pub async fn require_key(State(keys): State<Arc<ApiKeys>>, req: Request, next: Next) -> Response {
    if !keys.enabled() || keys.exempt(&req) || offered(&req).is_some_and(|k| keys.accepts(k)) {
        return next.run(req).await;
    }
    let grpc = req
        .headers()
        .get(header::CONTENT_TYPE)
        .is_some_and(|c| c.as_bytes().starts_with(b"application/grpc"));
    let message = "a valid API key is required (authorization: Bearer KEY, or x-api-key: KEY)";
    if grpc {
        tonic::Status::unauthenticated(message).into_http()
    } else {
        ServiceError::new(ErrorKind::Unauthenticated, message).into_response()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn keys_from_list_and_file() {
        let dir = std::env::temp_dir().join(format!("slopesteer-keys-{}", std::process::id()));
        std::fs::write(&dir, "# ops\nfile-key\n\n").unwrap();
        let k = ApiKeys::load(Some(" a , b,"), Some(&dir), false).unwrap();
        std::fs::remove_file(&dir).unwrap();
        assert!(k.enabled());
        for good in ["a", "b", "file-key"] {
            assert!(k.accepts(good.as_bytes()), "{good}");
        }
        for bad in ["", "c", "a ", "file-ke", "# ops"] {
            assert!(!k.accepts(bad.as_bytes()), "{bad}");
        }
        assert!(!ApiKeys::load(None, None, false).unwrap().enabled());
        assert!(ApiKeys::load(None, Some(Path::new("/nonexistent/keys")), false).is_err());
    }
}
