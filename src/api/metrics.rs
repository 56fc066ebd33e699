//! Prometheus metrics (metrics + metrics-exporter-prometheus; rendered on our own `/metrics`).

use std::sync::OnceLock;

use metrics_exporter_prometheus::{PrometheusBuilder, PrometheusHandle};

use super::CacheStatus;
use crate::model::Solution;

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

/// Cache size gauges.
pub fn cache_size(entries: u64, bytes: u64) {
    metrics::gauge!("slopesteer_cache_entries").set(entries as f64);
    metrics::gauge!("slopesteer_cache_weight_bytes").set(bytes as f64);
}
