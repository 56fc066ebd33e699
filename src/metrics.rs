//! Prometheus metrics (metrics + metrics-exporter-prometheus; rendered on our own `/metrics`).

use std::sync::OnceLock;

use metrics_exporter_prometheus::{PrometheusBuilder, PrometheusHandle};

use crate::model::Solution;
use crate::service::CacheStatus;

/// The process-wide recorder (installed once; tests share it).
pub fn handle() -> &'static PrometheusHandle {
    static H: OnceLock<PrometheusHandle> = OnceLock::new();
    H.get_or_init(|| {
        PrometheusBuilder::new()
            .set_buckets(&[
                0.0001, 0.00025, 0.0005, 0.001, 0.0025, 0.005, 0.01, 0.025, 0.05, 0.1, 0.25, 0.5,
                1.0, 2.5, 5.0, 10.0,
            ])
            .expect("non-empty buckets")
            .install_recorder()
            .expect("one recorder per process")
    })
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
    metrics::counter!("slopesteer_requests_total", "transport" => transport, "route" => route.clone(), "status" => status).increment(1);
    metrics::histogram!("slopesteer_request_duration_seconds", "transport" => transport, "route" => route).record(seconds);
}

/// A solve finished (iterations and status).
pub fn solved(s: &Solution) {
    metrics::counter!("slopesteer_solves_total", "status" => s.status.name()).increment(1);
    metrics::histogram!("slopesteer_solver_iterations").record(s.solver.iterations as f64);
}

/// Cache lookup outcome.
pub fn cache(s: CacheStatus) {
    metrics::counter!("slopesteer_cache_requests_total", "result" => s.as_str()).increment(1);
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
