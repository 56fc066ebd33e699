//! Prometheus metrics (metrics + metrics-exporter-prometheus; rendered on our own `/metrics`).

use std::sync::OnceLock;

use metrics_exporter_prometheus::{PrometheusBuilder, PrometheusHandle};

use crate::model::Solution;

/// Whether an answer came from the cache.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum CacheStatus {
    /// Served from the cache (or from a concurrent identical solve).
    Hit,
    /// Solved for this request.
    Miss,
}

impl CacheStatus {
    /// `hit` / `miss` for the `x-cache` header and metadata.
    pub fn as_str(self) -> &'static str {
        match self {
            CacheStatus::Hit => "hit",
            CacheStatus::Miss => "miss",
        }
    }
}

/// The process-wide recorder (installed once; tests share it), with every metric described
/// (`# HELP`) and every counter of a fixed label set present from the start.
pub fn handle() -> &'static PrometheusHandle {
    static H: OnceLock<PrometheusHandle> = OnceLock::new();
    H.get_or_init(|| {
        let h = PrometheusBuilder::new()
            .set_buckets(&[
                0.0001, 0.00025, 0.0005, 0.001, 0.0025, 0.005, 0.01, 0.025, 0.05, 0.1, 0.25, 0.5,
                1.0, 2.5, 5.0, 10.0,
            ])
            .expect("non-empty buckets")
            .install_recorder()
            .expect("one recorder per process");
        describe();
        register_at_zero();
        process().describe();
        h
    })
}

/// `process_*` metrics (CPU seconds, resident and virtual memory, open and maximum file
/// descriptors, threads, start time) from the metrics-process collector.
fn process() -> &'static metrics_process::Collector {
    static C: OnceLock<metrics_process::Collector> = OnceLock::new();
    C.get_or_init(metrics_process::Collector::default)
}

/// The Prometheus text of every metric, with the process metrics read now.
pub fn render() -> String {
    let h = handle();
    process().collect();
    h.render()
}

/// The version this binary was built from.
pub const VERSION: &str = env!("CARGO_PKG_VERSION");

/// `# HELP` text (and units) of every metric of ours.
fn describe() {
    use metrics::{Unit, describe_counter, describe_gauge, describe_histogram};
    describe_gauge!(
        "slopesteer_build_info",
        "Always 1; the labels say which build runs (version, proto package)"
    );
    describe_counter!(
        "slopesteer_requests_total",
        "Requests finished, by transport, route (router path or gRPC method) and status (HTTP status, or the gRPC status code's name)"
    );
    describe_histogram!(
        "slopesteer_request_duration_seconds",
        Unit::Seconds,
        "Request latency from arrival to the last byte of the answer (a gRPC stream's whole length), by transport and route"
    );
    describe_counter!(
        "slopesteer_solves_total",
        "Equilibrium solves run (not cache hits), by the answer's status"
    );
    describe_histogram!(
        "slopesteer_solver_iterations",
        "Newton iterations per solve, all continuation stages"
    );
    describe_counter!(
        "slopesteer_cache_requests_total",
        "Equilibrium cache lookups, by result (hit, miss)"
    );
    describe_gauge!(
        "slopesteer_cache_entries",
        "Equilibria held in the cache (read at scrape time)"
    );
    describe_gauge!(
        "slopesteer_cache_weight_bytes",
        Unit::Bytes,
        "Estimated bytes held by the equilibrium cache"
    );
    describe_gauge!(
        "slopesteer_solves_in_flight",
        "Solves running on the solver threads now"
    );
    describe_counter!(
        "slopesteer_shed_total",
        "Requests shed at admission (503 / RESOURCE_EXHAUSTED)"
    );
    describe_counter!(
        "slopesteer_deadline_exceeded_total",
        "Requests or streams whose deadline passed (504 / DEADLINE_EXCEEDED)"
    );
    describe_counter!(
        "slopesteer_connections_refused_total",
        "Connections closed at once at the connection cap"
    );
    describe_counter!(
        "slopesteer_tls_handshake_failures_total",
        "TLS handshakes that failed or timed out"
    );
    describe_gauge!("slopesteer_connections_open", "Connections open now");
    describe_gauge!(
        "slopesteer_memory_rss_bytes",
        Unit::Bytes,
        "Resident set size, sampled every 100 ms"
    );
    describe_gauge!(
        "slopesteer_memory_target_bytes",
        Unit::Bytes,
        "RSS above which new batches and streams are shed (0: no target)"
    );
}

/// Counters and gauges of fixed label sets at zero, so that a scrape sees them (and `rate()`
/// works) before they first fire.
fn register_at_zero() {
    metrics::gauge!("slopesteer_build_info", "version" => VERSION, "proto" => "slopesteer.v1")
        .set(1.0);
    for name in [
        "slopesteer_shed_total",
        "slopesteer_deadline_exceeded_total",
        "slopesteer_connections_refused_total",
        "slopesteer_tls_handshake_failures_total",
    ] {
        metrics::counter!(name).absolute(0);
    }
    for r in ["hit", "miss"] {
        metrics::counter!("slopesteer_cache_requests_total", "result" => r).absolute(0);
    }
    for s in crate::model::Status::ALL {
        metrics::counter!("slopesteer_solves_total", "status" => s.name()).absolute(0);
    }
    for g in ["slopesteer_solves_in_flight", "slopesteer_connections_open"] {
        metrics::gauge!(g).increment(0.0);
    }
}

/// Every gRPC method a server of ours can serve, the `route` label of its requests.
pub const GRPC_ROUTES: &[&str] = &[
    "/slopesteer.v1.Slopesteer/Solve",
    "/slopesteer.v1.Slopesteer/Sweep",
    "/slopesteer.v1.Slopesteer/Traversability",
    "/slopesteer.v1.Slopesteer/TraversabilityStream",
    "/slopesteer.v1.Slopesteer/Envelope",
    "/slopesteer.v1.Slopesteer/CostLayer",
    "/slopesteer.v1.Slopesteer/ListPresets",
    "/slopesteer.v1.Slopesteer/TerrainMap",
    "/slopesteer.v1.Slopesteer/RouteCheck",
    "/slopesteer.v1.Ceiling/Solve",
    "/grpc.health.v1.Health/Check",
    "/grpc.health.v1.Health/Watch",
    "/grpc.reflection.v1.ServerReflection/ServerReflectionInfo",
    "/grpc.reflection.v1alpha.ServerReflection/ServerReflectionInfo",
];

/// The `route` label of a path the HTTP router did not match: the gRPC method when it is one
/// of [`GRPC_ROUTES`], else `unmatched` (bounded cardinality, whatever the path).
pub fn grpc_route(path: &str) -> &'static str {
    GRPC_ROUTES
        .iter()
        .find(|r| **r == path)
        .copied()
        .unwrap_or("unmatched")
}

/// A request finished.
pub fn request(transport: &'static str, route: String, status: String, seconds: f64) {
    let (count, latency) = request_handles(transport, route, status);
    count.increment(1);
    latency.record(seconds);
}

/// The request label sets seen so far and their handles.
type RequestHandles = std::collections::HashMap<
    (&'static str, String, String),
    (metrics::Counter, metrics::Histogram),
    foldhash::fast::FixedState,
>;

/// At most this many request label sets are kept (routes × statuses of ours are far fewer;
/// past it, each request looks its series up in the recorder as before).
const MAX_REQUEST_HANDLES: usize = 4096;

/// The counter and histogram of a request's labels, kept once made: the label sets are
/// bounded (our routes and the `unmatched` label, HTTP status codes, gRPC code names), and
/// building the labels and hashing them into the recorder's registry on every request was
/// about 4 000 instructions of an uncached solve's 315 000 (a callgrind profile).
fn request_handles(
    transport: &'static str,
    route: String,
    status: String,
) -> (metrics::Counter, metrics::Histogram) {
    use std::sync::RwLock;
    static HANDLES: OnceLock<RwLock<RequestHandles>> = OnceLock::new();
    // The recorder first: a handle made before it is installed would count nowhere.
    handle();
    let handles = HANDLES.get_or_init(Default::default);
    let key = (transport, route, status);
    if let Some(h) = handles.read().ok().and_then(|m| m.get(&key).cloned()) {
        return h;
    }
    let (transport, route, status) = key;
    let made = (
        metrics::counter!("slopesteer_requests_total", "transport" => transport, "route" => route.clone(), "status" => status.clone()),
        metrics::histogram!("slopesteer_request_duration_seconds", "transport" => transport, "route" => route.clone()),
    );
    if let Ok(mut m) = handles.write()
        && m.len() < MAX_REQUEST_HANDLES
    {
        m.insert((transport, route, status), made.clone());
    }
    made
}

/// The handles of the per-solve series, whose label sets are fixed (the statuses, hit and
/// miss): looking each up in the recorder's registry on every solve (building its key,
/// hashing it) was about 2 900 instructions of an uncached `/v1/solve`'s 230 000, and 1 200 of
/// every cached one (a callgrind profile).
struct SolveHandles {
    /// `slopesteer_solves_total` by [`Status::ALL`] index.
    solves: [metrics::Counter; 7],
    /// `slopesteer_solver_iterations`.
    iterations: metrics::Histogram,
    /// `slopesteer_cache_requests_total`: hit, miss.
    cache: [metrics::Counter; 2],
}

fn solve_handles() -> &'static SolveHandles {
    static H: OnceLock<SolveHandles> = OnceLock::new();
    H.get_or_init(|| {
        // The recorder first: a handle made before it is installed would count nowhere.
        handle();
        SolveHandles {
            solves: crate::model::Status::ALL
                .map(|s| metrics::counter!("slopesteer_solves_total", "status" => s.name())),
            iterations: metrics::histogram!("slopesteer_solver_iterations"),
            cache: [CacheStatus::Hit, CacheStatus::Miss].map(
                |c| metrics::counter!("slopesteer_cache_requests_total", "result" => c.as_str()),
            ),
        }
    })
}

/// A solve finished (iterations and status).
pub fn solved(s: &Solution) {
    let h = solve_handles();
    // `Status::ALL` is in declaration order (a test holds it), so the discriminant indexes it.
    h.solves[s.status as usize].increment(1);
    h.iterations.record(s.solver.iterations as f64);
}

/// Cache lookup outcome.
pub fn cache(s: CacheStatus) {
    let i = match s {
        CacheStatus::Hit => 0,
        CacheStatus::Miss => 1,
    };
    solve_handles().cache[i].increment(1);
}

/// A request was shed.
pub fn shed() {
    metrics::counter!("slopesteer_shed_total").increment(1);
}

/// A deadline passed.
pub fn deadline() {
    metrics::counter!("slopesteer_deadline_exceeded_total").increment(1);
}

/// Solves in flight.
pub fn in_flight(delta: f64) {
    metrics::gauge!("slopesteer_solves_in_flight").increment(delta);
}

/// A connection was refused at the connection cap.
pub fn connection_refused() {
    metrics::counter!("slopesteer_connections_refused_total").increment(1);
}

/// A connection was closed for having no request in flight for the idle time-out.
pub fn connection_idle_closed() {
    metrics::counter!("slopesteer_connections_idle_closed_total").increment(1);
}

/// A TLS handshake failed or timed out (bad or missing client certificate, plain text on a TLS
/// port, a stalled client).
pub fn tls_handshake_failed() {
    metrics::counter!("slopesteer_tls_handshake_failures_total").increment(1);
}

/// The resident set and its target, bytes (0: no target).
pub fn memory(rss: u64, target: u64) {
    metrics::gauge!("slopesteer_memory_rss_bytes").set(rss as f64);
    metrics::gauge!("slopesteer_memory_target_bytes").set(target as f64);
}

/// Open connections.
pub fn connections(delta: f64) {
    metrics::gauge!("slopesteer_connections_open").increment(delta);
}

/// Cache size gauges.
pub fn cache_size(entries: u64, bytes: u64) {
    metrics::gauge!("slopesteer_cache_entries").set(entries as f64);
    metrics::gauge!("slopesteer_cache_weight_bytes").set(bytes as f64);
}

#[cfg(test)]
mod tests {
    use super::*;

    /// `Status::ALL` is in declaration order, so a status's discriminant indexes the solve
    /// counters made from it (`solved`).
    #[test]
    fn status_discriminants_index_all() {
        for (i, s) in crate::model::Status::ALL.iter().enumerate() {
            assert_eq!(*s as usize, i, "{s:?}");
        }
    }

    /// The label set is exactly the proto's methods plus health and reflection.
    #[test]
    fn grpc_routes_are_the_protos_methods() {
        let proto = include_str!("../proto/slopesteer/v1/slopesteer.proto");
        let mut from_proto = Vec::new();
        let mut service = "";
        for line in proto.lines().map(str::trim) {
            if let Some(rest) = line.strip_prefix("service ") {
                service = rest.split_whitespace().next().unwrap_or("");
            } else if let Some(rest) = line.strip_prefix("rpc ") {
                let method = rest.split('(').next().unwrap_or("").trim();
                from_proto.push(format!("/slopesteer.v1.{service}/{method}"));
            }
        }
        let ours: Vec<String> = GRPC_ROUTES
            .iter()
            .filter(|r| r.starts_with("/slopesteer."))
            .map(|r| r.to_string())
            .collect();
        assert_eq!(ours, from_proto);
        assert_eq!(
            grpc_route("/slopesteer.v1.Slopesteer/Solve"),
            "/slopesteer.v1.Slopesteer/Solve"
        );
        assert_eq!(grpc_route("/x/y"), "unmatched");
    }
}
