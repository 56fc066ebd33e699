//! The OpenTelemetry export: the real binary with `--otlp-endpoint` sends its
//! request spans over OTLP/gRPC to a collector started here (a tonic `TraceService` on
//! loopback, from the opentelemetry-proto definitions). A request with a W3C `traceparent` is
//! exported as a child of the caller's span, in the caller's trace; one without starts its own
//! trace; both carry the route, status-independent attributes and the `x-request-id` that was
//! echoed. The spans still buffered at SIGTERM are flushed before the process exits.

mod common;

use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

use common::server::ServerProcess;
use opentelemetry_proto::tonic::collector::trace::v1::trace_service_server::{
    TraceService, TraceServiceServer,
};
use opentelemetry_proto::tonic::collector::trace::v1::{
    ExportTraceServiceRequest, ExportTraceServiceResponse,
};
use opentelemetry_proto::tonic::common::v1::any_value::Value as AnyValue;
use opentelemetry_proto::tonic::trace::v1::Span;

/// A received span with its resource's attributes (`key=value`).
type Received = (Vec<String>, Span);

#[derive(Default, Clone)]
struct Collector {
    spans: Arc<Mutex<Vec<Received>>>,
}

#[tonic::async_trait]
impl TraceService for Collector {
    async fn export(
        &self,
        request: tonic::Request<ExportTraceServiceRequest>,
    ) -> Result<tonic::Response<ExportTraceServiceResponse>, tonic::Status> {
        let mut spans = self.spans.lock().expect("lock");
        for rs in request.into_inner().resource_spans {
            let service: Vec<String> = rs
                .resource
                .iter()
                .flat_map(|r| r.attributes.iter())
                .map(|kv| format!("{}={}", kv.key, text(kv.value.as_ref())))
                .collect();
            for ss in rs.scope_spans {
                for span in ss.spans {
                    spans.push((service.clone(), span));
                }
            }
        }
        Ok(tonic::Response::new(ExportTraceServiceResponse::default()))
    }
}

fn text(v: Option<&opentelemetry_proto::tonic::common::v1::AnyValue>) -> String {
    match v.and_then(|v| v.value.as_ref()) {
        Some(AnyValue::StringValue(s)) => s.clone(),
        Some(AnyValue::IntValue(i)) => i.to_string(),
        Some(other) => format!("{other:?}"),
        None => String::new(),
    }
}

/// The attribute's last value (a field recorded after the span opened is appended).
fn attribute(span: &Span, key: &str) -> Option<String> {
    span.attributes
        .iter()
        .rev()
        .find(|kv| kv.key == key)
        .map(|kv| text(kv.value.as_ref()))
}

fn hex(bytes: &[u8]) -> String {
    bytes.iter().map(|b| format!("{b:02x}")).collect()
}

async fn start_collector() -> (Collector, String) {
    let collector = Collector::default();
    let listener = tokio::net::TcpListener::bind("127.0.0.1:0")
        .await
        .expect("bind");
    let addr = listener.local_addr().expect("addr");
    let service = TraceServiceServer::new(collector.clone());
    tokio::spawn(async move {
        tonic::transport::Server::builder()
            .add_service(service)
            .serve_with_incoming(tokio_stream::wrappers::TcpListenerStream::new(listener))
            .await
    });
    (collector, format!("http://{addr}"))
}

fn sigterm_and_wait(mut server: ServerProcess) {
    let status = std::process::Command::new("kill")
        .args(["-TERM", &server.child.id().to_string()])
        .status()
        .expect("kill");
    assert!(status.success());
    let start = Instant::now();
    while server.child.try_wait().expect("wait").is_none() {
        assert!(
            start.elapsed() < Duration::from_secs(15),
            "still running 15 s after SIGTERM"
        );
        std::thread::sleep(Duration::from_millis(20));
    }
}

const TRACE: &str = "4bf92f3577b34da6a3ce929d0e0e4736";
const PARENT: &str = "00f067aa0ba902b7";

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn request_spans_reach_an_otlp_collector_in_the_callers_trace() {
    let (collector, endpoint) = start_collector().await;
    let server = tokio::task::spawn_blocking(move || {
        ServerProcess::start(&["--otlp-endpoint", &endpoint, "--drain-grace-ms", "0"])
    })
    .await
    .expect("starts");
    let base = format!("http://{}", server.addr);
    let body = std::fs::read(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/examples/solve_request.json"
    ))
    .expect("example");
    let client = reqwest::Client::new();
    let joined = client
        .post(format!("{base}/v1/solve"))
        .header("content-type", "application/json")
        .header("traceparent", format!("00-{TRACE}-{PARENT}-01"))
        .header("x-request-id", "otlp-joined")
        .body(body.clone())
        .send()
        .await
        .expect("answers");
    assert_eq!(joined.status(), 200);
    let own = client
        .get(format!("{base}/v1/presets"))
        .send()
        .await
        .expect("answers");
    assert_eq!(own.status(), 200);
    let own_id = own
        .headers()
        .get("x-request-id")
        .and_then(|v| v.to_str().ok())
        .expect("x-request-id")
        .to_string();
    // SIGTERM flushes what the batch still holds (the default batch delay is 5 s).
    tokio::task::spawn_blocking(move || sigterm_and_wait(server))
        .await
        .expect("exits");
    let spans = collector.spans.lock().expect("lock").clone();
    let requests: Vec<&Received> = spans.iter().filter(|(_, s)| s.name == "request").collect();
    assert!(
        requests.len() >= 2,
        "{} request spans of {} spans",
        requests.len(),
        spans.len()
    );
    let (service, joined) = requests
        .iter()
        .find(|(_, s)| attribute(s, "request_id").as_deref() == Some("otlp-joined"))
        .expect("the joined request's span");
    assert!(
        service.iter().any(|a| a == "service.name=slopesteer"),
        "{service:?}"
    );
    assert_eq!(hex(&joined.trace_id), TRACE, "the caller's trace");
    assert_eq!(hex(&joined.parent_span_id), PARENT, "the caller's span");
    assert_eq!(attribute(joined, "route").as_deref(), Some("/v1/solve"));
    assert_eq!(attribute(joined, "transport").as_deref(), Some("http"));
    let (_, fresh) = requests
        .iter()
        .find(|(_, s)| attribute(s, "request_id").as_deref() == Some(own_id.as_str()))
        .expect("the span of the request without trace context");
    assert_eq!(fresh.trace_id.len(), 16);
    assert!(fresh.trace_id.iter().any(|b| *b != 0));
    assert_ne!(hex(&fresh.trace_id), TRACE, "a trace of its own");
    assert!(fresh.parent_span_id.is_empty(), "a root span");
    assert_eq!(attribute(fresh, "route").as_deref(), Some("/v1/presets"));
    // Its log lines carry the exported trace id (recorded on the span).
    assert_eq!(
        attribute(fresh, "trace_id").as_deref(),
        Some(hex(&fresh.trace_id).as_str())
    );
}
