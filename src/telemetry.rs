//! Logging and tracing: tracing-subscriber with an env-filter, pretty or JSON lines, and
//! optionally (`--otlp-endpoint`, off by default) every request span exported to an
//! OpenTelemetry collector over OTLP/gRPC, as a child of the caller's W3C `traceparent`.

use opentelemetry::trace::{
    SpanContext, SpanId, TraceContextExt, TraceFlags, TraceId, TraceState, TracerProvider as _,
};
use opentelemetry_otlp::WithExportConfig;
use opentelemetry_sdk::trace::SdkTracerProvider;
use tracing_opentelemetry::OpenTelemetrySpanExt;
use tracing_subscriber::layer::SubscriberExt;
use tracing_subscriber::util::SubscriberInitExt;
use tracing_subscriber::{EnvFilter, Layer};

use crate::config::LogFormat;

/// The OTLP export, when on: flushes the spans still buffered when dropped (at shutdown).
pub struct Telemetry {
    provider: Option<SdkTracerProvider>,
}

impl Drop for Telemetry {
    fn drop(&mut self) {
        if let Some(p) = self.provider.take()
            && let Err(e) = p.shutdown()
        {
            eprintln!("OTLP export: the last spans were not sent: {e}");
        }
    }
}

/// Whether spans are exported (`--otlp-endpoint` given and the exporter built).
pub fn exporting() -> bool {
    EXPORTING.load(std::sync::atomic::Ordering::Relaxed)
}

static EXPORTING: std::sync::atomic::AtomicBool = std::sync::atomic::AtomicBool::new(false);

/// Installs the global subscriber once (later calls are ignored). Noisy transport crates are
/// held at `warn` unless the filter names them. With `otlp_endpoint` (e.g.
/// `http://collector:4317`), request spans are also exported over OTLP/gRPC in batches; this
/// must run inside the Tokio runtime that will serve (the exporter's channel lives on it).
pub fn init(filter: &str, format: LogFormat, otlp_endpoint: Option<&str>) -> Telemetry {
    let filter_for = || {
        EnvFilter::try_new(format!("{filter},h2=warn,hyper=warn,tower=warn"))
            .unwrap_or_else(|_| EnvFilter::new("info"))
    };
    let fmt = tracing_subscriber::fmt::layer().with_target(false);
    let fmt = match format {
        LogFormat::Json => fmt.json().boxed(),
        LogFormat::Pretty => fmt.boxed(),
    };
    let provider = otlp_endpoint.and_then(|endpoint| {
        let exporter = opentelemetry_otlp::SpanExporter::builder()
            .with_tonic()
            .with_endpoint(endpoint)
            .build();
        match exporter {
            Ok(exporter) => Some(
                SdkTracerProvider::builder()
                    .with_batch_exporter(exporter)
                    .with_resource(
                        opentelemetry_sdk::Resource::builder_empty()
                            .with_service_name("slopesteer")
                            .with_attribute(opentelemetry::KeyValue::new(
                                "service.version",
                                env!("CARGO_PKG_VERSION"),
                            ))
                            .build(),
                    )
                    .build(),
            ),
            Err(e) => {
                eprintln!("OTLP export to {endpoint} is off: {e}");
                None
            }
        }
    });
    // Only the request spans (and what runs inside them) go to the collector; the log level
    // filter applies to the log lines, not to the export.
    let otel = provider.as_ref().map(|p| {
        tracing_opentelemetry::layer()
            .with_tracer(p.tracer("slopesteer"))
            .with_filter(EnvFilter::new("slopesteer=info"))
    });
    let installed = tracing_subscriber::registry()
        .with(fmt.with_filter(filter_for()))
        .with(otel)
        .try_init()
        .is_ok();
    if installed && provider.is_some() {
        EXPORTING.store(true, std::sync::atomic::Ordering::Relaxed);
    }
    Telemetry { provider }
}

/// Makes `span` (a request span) a child of the caller's trace (`traceparent`'s trace id and
/// parent span id, hex), and returns the trace id the span is exported under: the caller's, or
/// a new one when the request came without trace context. `None` when nothing is exported.
pub fn join_trace(span: &tracing::Span, remote: Option<(&str, &str)>) -> Option<String> {
    if !exporting() {
        return None;
    }
    if let Some((trace, parent)) = remote
        && let (Ok(t), Ok(p)) = (TraceId::from_hex(trace), SpanId::from_hex(parent))
    {
        let remote = SpanContext::new(t, p, TraceFlags::SAMPLED, true, TraceState::default());
        let _ = span.set_parent(opentelemetry::Context::new().with_remote_span_context(remote));
    }
    let id = span.context().span().span_context().trace_id();
    (id != TraceId::INVALID).then(|| id.to_string())
}
