//! Per-request observation for both transports: the request id (the client's
//! `x-request-id` or a new one, echoed), the W3C trace context, one span per request whose
//! fields every log line of the request carries, and the request counter and latency histogram
//! labelled by route and outcome: the HTTP status, or for gRPC the status code's name, read from
//! the response headers (errors answered at once) or from the trailers at the end of the stream
//! (so a stream's latency is its whole length, and a stream the client drops counts as
//! `CANCELLED`).

use std::pin::Pin;
use std::task::{Context, Poll};
use std::time::Instant;

use axum::body::Body;
use axum::extract::{MatchedPath, Request};
use axum::http::{HeaderMap, HeaderValue, header};
use axum::middleware::Next;
use axum::response::Response;
use http_body::Frame;
use tracing::Instrument;

use super::Arrival;
use crate::metrics;

/// The longest client request id taken as it is.
const MAX_REQUEST_ID: usize = 128;

/// The client's `x-request-id` when it is 1–128 visible ASCII characters, else a new random
/// one (128 bits, hex).
pub fn request_id(headers: &HeaderMap) -> String {
    let given = headers
        .get("x-request-id")
        .and_then(|v| v.to_str().ok())
        .filter(|s| {
            !s.is_empty() && s.len() <= MAX_REQUEST_ID && s.bytes().all(|b| b.is_ascii_graphic())
        });
    match given {
        Some(s) => s.to_string(),
        None => format!("{:032x}", rand::random::<u128>()),
    }
}

/// The W3C trace context of `traceparent` (`00-<32 hex trace id>-<16 hex parent id>-<2 hex
/// flags>`): the trace id and parent span id, when the header is valid (all-zero ids are not).
pub fn trace_context(headers: &HeaderMap) -> Option<(String, String)> {
    let v = headers.get("traceparent")?.to_str().ok()?.trim();
    let parts: Vec<&str> = v.split('-').collect();
    let hex = |s: &str, n: usize| {
        s.len() == n
            && s.bytes()
                .all(|b| b.is_ascii_digit() || (b'a'..=b'f').contains(&b))
    };
    let [version, trace, parent, flags] = parts.as_slice() else {
        return None;
    };
    let ok = hex(version, 2)
        && *version != "ff"
        && hex(trace, 32)
        && hex(parent, 16)
        && hex(flags, 2)
        && trace.bytes().any(|b| b != b'0')
        && parent.bytes().any(|b| b != b'0');
    ok.then(|| (trace.to_string(), parent.to_string()))
}

/// The gRPC status code's name (`3` → `INVALID_ARGUMENT`).
pub fn grpc_code_name(code: &str) -> &'static str {
    match code.trim() {
        "0" => "OK",
        "1" => "CANCELLED",
        "2" => "UNKNOWN",
        "3" => "INVALID_ARGUMENT",
        "4" => "DEADLINE_EXCEEDED",
        "5" => "NOT_FOUND",
        "6" => "ALREADY_EXISTS",
        "7" => "PERMISSION_DENIED",
        "8" => "RESOURCE_EXHAUSTED",
        "9" => "FAILED_PRECONDITION",
        "10" => "ABORTED",
        "11" => "OUT_OF_RANGE",
        "12" => "UNIMPLEMENTED",
        "13" => "INTERNAL",
        "14" => "UNAVAILABLE",
        "15" => "DATA_LOSS",
        "16" => "UNAUTHENTICATED",
        _ => "UNKNOWN",
    }
}

/// What is recorded when a request ends.
struct Finish {
    span: tracing::Span,
    transport: &'static str,
    route: String,
    started: Instant,
    cache: String,
}

impl Finish {
    fn finish(self, status: &str) {
        let secs = self.started.elapsed().as_secs_f64();
        tracing::info!(parent: &self.span, status = %status, latency_ms = secs * 1e3, cache = %self.cache, "done");
        metrics::request(self.transport, self.route, status.to_string(), secs);
    }
}

/// A gRPC response body that records the request when its trailers (or, for grpc-web, its
/// trailer frame) pass, when it ends without them, or when it is dropped unfinished.
struct GrpcBody {
    inner: Body,
    finish: Option<Finish>,
}

impl GrpcBody {
    fn end(&mut self, status: &str) {
        if let Some(f) = self.finish.take() {
            f.finish(status);
        }
    }
}

/// The `grpc-status` in a grpc-web trailer frame (flag 0x80, then the length, then HTTP/1
/// header lines).
fn grpc_web_trailer_status(data: &[u8]) -> Option<String> {
    if data.len() < 5 || data[0] & 0x80 == 0 {
        return None;
    }
    let text = std::str::from_utf8(&data[5..]).ok()?;
    text.lines().find_map(|l| {
        let (k, v) = l.split_once(':')?;
        k.trim()
            .eq_ignore_ascii_case("grpc-status")
            .then(|| v.trim().to_string())
    })
}

impl http_body::Body for GrpcBody {
    type Data = axum::body::Bytes;
    type Error = axum::Error;

    fn poll_frame(
        mut self: Pin<&mut Self>,
        cx: &mut Context<'_>,
    ) -> Poll<Option<Result<Frame<Self::Data>, Self::Error>>> {
        let polled = Pin::new(&mut self.inner).poll_frame(cx);
        match &polled {
            Poll::Ready(Some(Ok(frame))) => {
                let status = match frame.trailers_ref() {
                    Some(t) => Some(
                        t.get("grpc-status")
                            .and_then(|v| v.to_str().ok())
                            .unwrap_or("2")
                            .to_string(),
                    ),
                    None => frame.data_ref().and_then(|d| grpc_web_trailer_status(d)),
                };
                if let Some(code) = status {
                    self.end(grpc_code_name(&code));
                }
            }
            Poll::Ready(Some(Err(_))) => self.end("UNKNOWN"),
            Poll::Ready(None) => self.end("UNKNOWN"),
            Poll::Pending => {}
        }
        polled
    }

    fn is_end_stream(&self) -> bool {
        self.inner.is_end_stream()
    }

    fn size_hint(&self) -> http_body::SizeHint {
        self.inner.size_hint()
    }
}

impl Drop for GrpcBody {
    fn drop(&mut self) {
        // The client went away (or the server stopped) before the stream's end.
        self.end("CANCELLED");
    }
}

/// Per-request id, span, latency histogram and counter, for both transports.
pub async fn observe(mut req: Request, next: Next) -> Response {
    let started = Instant::now();
    // The deadline runs from here, the request's arrival, not from after its body was read.
    req.extensions_mut().insert(Arrival(started));
    let grpc = req
        .headers()
        .get(header::CONTENT_TYPE)
        .and_then(|v| v.to_str().ok())
        .is_some_and(|c| c.starts_with("application/grpc"));
    // Labels come from a fixed set: the router's routes, the served gRPC methods
    // (by their own path: the router matches them all as one `/{*rest}` route), and
    // `unmatched` for any other path, so no request can add series.
    let matched = req.extensions().get::<MatchedPath>();
    let route = match (grpc, matched) {
        (false, Some(m)) => m.as_str().to_string(),
        _ => metrics::grpc_route(req.uri().path()).to_string(),
    };
    let transport = if grpc { "grpc" } else { "http" };
    let id = request_id(req.headers());
    let trace = trace_context(req.headers());
    let (trace_id, parent_id) = trace
        .as_ref()
        .map_or(("", ""), |(t, p)| (t.as_str(), p.as_str()));
    let span = tracing::info_span!(
        "request",
        transport,
        route = %route,
        method = %req.method(),
        request_id = %id,
        trace_id = %trace_id,
        parent_span_id = %parent_id,
    );
    // With the OTLP export on, the span joins the caller's trace (or starts one), and the log
    // lines carry the trace id it is exported under.
    if trace.is_none()
        && let Some(t) = crate::telemetry::join_trace(&span, None)
    {
        span.record("trace_id", tracing::field::display(&t));
    } else if let Some((t, p)) = &trace {
        crate::telemetry::join_trace(&span, Some((t, p)));
    }
    let mut resp = next.run(req).instrument(span.clone()).await;
    if let Ok(v) = HeaderValue::from_str(&id) {
        resp.headers_mut().insert("x-request-id", v);
    }
    let cache = resp
        .headers()
        .get("x-cache")
        .and_then(|v| v.to_str().ok())
        .unwrap_or("-")
        .to_string();
    let finish = Finish {
        span,
        transport,
        route,
        started,
        cache,
    };
    if !grpc {
        finish.finish(&resp.status().as_u16().to_string());
        return resp;
    }
    super::grpc::remap_decode_status(resp.headers_mut());
    // Trailers-only answers (errors) carry the status in the headers.
    if let Some(code) = resp
        .headers()
        .get("grpc-status")
        .and_then(|v| v.to_str().ok())
    {
        finish.finish(grpc_code_name(code));
        return resp;
    }
    if !resp.status().is_success() {
        finish.finish(&resp.status().as_u16().to_string());
        return resp;
    }
    resp.map(|inner| {
        Body::new(GrpcBody {
            inner,
            finish: Some(finish),
        })
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn request_ids_are_taken_when_sane_and_made_otherwise() {
        let mut h = HeaderMap::new();
        let made = request_id(&h);
        assert_eq!(made.len(), 32);
        assert_ne!(made, request_id(&h), "random");
        h.insert("x-request-id", HeaderValue::from_static("abc-123"));
        assert_eq!(request_id(&h), "abc-123");
        h.insert("x-request-id", HeaderValue::from_static("has space"));
        assert_eq!(request_id(&h).len(), 32);
        let long = "x".repeat(129);
        h.insert("x-request-id", HeaderValue::from_str(&long).unwrap());
        assert_eq!(request_id(&h).len(), 32);
    }

    #[test]
    fn trace_parents_follow_the_w3c_form() {
        let mut h = HeaderMap::new();
        let tp = "00-4bf92f3577b34da6a3ce929d0e0e4736-00f067aa0ba902b7-01";
        h.insert("traceparent", HeaderValue::from_static(tp));
        assert_eq!(
            trace_context(&h),
            Some((
                "4bf92f3577b34da6a3ce929d0e0e4736".into(),
                "00f067aa0ba902b7".into()
            ))
        );
        for bad in [
            "00-00000000000000000000000000000000-00f067aa0ba902b7-01",
            "00-4bf92f3577b34da6a3ce929d0e0e4736-0000000000000000-01",
            "ff-4bf92f3577b34da6a3ce929d0e0e4736-00f067aa0ba902b7-01",
            "00-4BF92F3577B34DA6A3CE929D0E0E4736-00f067aa0ba902b7-01",
            "00-4bf92f3577b34da6a3ce929d0e0e4736-00f067aa0ba902b7",
        ] {
            h.insert("traceparent", HeaderValue::from_static(bad));
            assert_eq!(trace_context(&h), None, "{bad}");
        }
    }

    #[test]
    fn grpc_web_trailer_frames_give_their_status() {
        let mut f = vec![0x80, 0, 0, 0, 0];
        f.extend_from_slice(b"grpc-status:3\r\ngrpc-message:bad\r\n");
        assert_eq!(grpc_web_trailer_status(&f).as_deref(), Some("3"));
        assert_eq!(grpc_web_trailer_status(&[0, 0, 0, 0, 1, 7]), None);
        assert_eq!(grpc_code_name("3"), "INVALID_ARGUMENT");
        assert_eq!(grpc_code_name("12"), "UNIMPLEMENTED");
    }
}
