//! Service configuration: one typed struct, read once at start from flags and `SLOPESTEER_*`
//! environment variables (clap).

use std::net::SocketAddr;
use std::time::Duration;

use clap::{Args, ValueEnum};

/// Log output format.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum LogFormat {
    /// Human-readable.
    Pretty,
    /// One JSON object per line.
    Json,
}

/// `slopesteer serve` settings.
#[derive(Debug, Clone, Args)]
pub struct ServeConfig {
    /// HTTP/1.1 JSON and h2c gRPC listen address (one port).
    #[arg(long, env = "SLOPESTEER_LISTEN", default_value_t = ServeConfig::default().listen)]
    pub listen: SocketAddr,
    /// Optional separate gRPC listen address (gRPC stays on the main port too).
    #[arg(long, env = "SLOPESTEER_GRPC_LISTEN")]
    pub grpc_listen: Option<SocketAddr>,
    /// Cache capacity in MiB (weighed by entry size).
    #[arg(long, env = "SLOPESTEER_CACHE_MIB", default_value_t = ServeConfig::default().cache_mib)]
    pub cache_mib: u64,
    /// Solver threads (concurrent solves); 0 = one per CPU.
    #[arg(long, env = "SLOPESTEER_WORKERS", default_value_t = ServeConfig::default().workers)]
    pub workers: usize,
    /// Solves allowed to wait for a solver thread before new ones are shed (503).
    #[arg(long, env = "SLOPESTEER_QUEUE_DEPTH", default_value_t = ServeConfig::default().queue_depth)]
    pub queue_depth: usize,
    /// Largest request body, bytes.
    #[arg(long, env = "SLOPESTEER_MAX_BODY_BYTES", default_value_t = ServeConfig::default().max_body_bytes)]
    pub max_body_bytes: usize,
    /// Most points in one sweep.
    #[arg(long, env = "SLOPESTEER_MAX_SWEEP_POINTS", default_value_t = ServeConfig::default().max_sweep_points)]
    pub max_sweep_points: usize,
    /// Most cells in one traversability request or stream (and `cells × (samples + 1)` under
    /// uncertain soil, and headings × slopes of a cost layer).
    #[arg(long, env = "SLOPESTEER_MAX_BATCH_CELLS", default_value_t = ServeConfig::default().max_batch_cells)]
    pub max_batch_cells: usize,
    /// Largest body of a traversability request (HTTP) or gRPC message, bytes.
    #[arg(long, env = "SLOPESTEER_MAX_BATCH_BODY_BYTES", default_value_t = ServeConfig::default().max_batch_body_bytes)]
    pub max_batch_body_bytes: usize,
    /// Most cells × directions of one terrain map (terrain §4).
    #[arg(long, env = "SLOPESTEER_MAX_MAP_CELLS", default_value_t = ServeConfig::default().max_map_cells)]
    pub max_map_cells: usize,
    /// Largest body of a terrain map or route request (JSON or multipart with the DEM), bytes.
    #[arg(long, env = "SLOPESTEER_MAX_MAP_BODY_BYTES", default_value_t = ServeConfig::default().max_map_body_bytes)]
    pub max_map_body_bytes: usize,
    /// Default per-request deadline, ms: for requests without their own
    /// (`x-request-timeout-ms` on HTTP, `grpc-timeout` on gRPC).
    #[arg(long, env = "SLOPESTEER_REQUEST_TIMEOUT_MS", default_value_t = ServeConfig::default().request_timeout_ms)]
    pub request_timeout_ms: u64,
    /// Largest deadline a request may ask for with `x-request-timeout-ms` or `grpc-timeout`, ms
    /// (a larger one is refused naming the header): long maps of real terrain ask for more than
    /// the default.
    #[arg(long, env = "SLOPESTEER_MAX_REQUEST_TIMEOUT_MS", default_value_t = ServeConfig::default().max_request_timeout_ms)]
    pub max_request_timeout_ms: u64,
    /// After SIGTERM/SIGINT: how long readiness answers 503 (and gRPC health NOT_SERVING)
    /// while requests are still served, so that load balancers stop sending new ones before
    /// the listener closes, ms; 0 closes at once (local runs).
    #[arg(long, env = "SLOPESTEER_DRAIN_GRACE_MS", default_value_t = ServeConfig::default().drain_grace_ms)]
    pub drain_grace_ms: u64,
    /// Time allowed for in-flight requests once the listeners have closed, ms.
    #[arg(long, env = "SLOPESTEER_DRAIN_TIMEOUT_MS", default_value_t = ServeConfig::default().drain_timeout_ms)]
    pub drain_timeout_ms: u64,
    /// Work budget: batch cells (× (samples + 1) under uncertain soil) in flight at once across
    /// all requests and streams; a batch that does not fit is shed (503 / RESOURCE_EXHAUSTED).
    #[arg(long, env = "SLOPESTEER_MAX_INFLIGHT_CELLS", default_value_t = ServeConfig::default().max_inflight_cells)]
    pub max_inflight_cells: usize,
    /// Bidirectional traversability streams open at once.
    #[arg(long, env = "SLOPESTEER_MAX_STREAMS", default_value_t = ServeConfig::default().max_streams)]
    pub max_streams: usize,
    /// Batch requests (`/v1/traversability`) whose bodies are read at once (each up to
    /// `--max-batch-body-bytes`); more are shed before their bodies are read.
    #[arg(long, env = "SLOPESTEER_MAX_CONCURRENT_BATCHES", default_value_t = ServeConfig::default().max_concurrent_batches)]
    pub max_concurrent_batches: usize,
    /// Resident-memory target, MiB: above it, new batches and streams are shed (503 /
    /// RESOURCE_EXHAUSTED). Unset: ¾ of the container's memory limit (cgroup), off without
    /// one; 0: off.
    #[arg(long, env = "SLOPESTEER_MEMORY_TARGET_MIB")]
    pub memory_target_mib: Option<u64>,
    /// Let the kernel back this process's heap with transparent huge pages (2 MiB). Off by
    /// default: mimalloc asks for them on its arenas, and a huge page counts whole in the
    /// resident set while only part of it is in use (RSS peak under the load-test
    /// batches 175–183 MB with them, 131–133 MB without, at the same rate).
    #[arg(long, env = "SLOPESTEER_TRANSPARENT_HUGE_PAGES")]
    pub transparent_huge_pages: bool,
    /// API keys, comma-separated (empty: authentication off). Prefer the file in deployments.
    #[arg(long, env = "SLOPESTEER_API_KEYS", hide_env_values = true)]
    pub api_keys: Option<String>,
    /// File of API keys, one per line (`#` comments); e.g. a mounted Kubernetes Secret.
    #[arg(long, env = "SLOPESTEER_API_KEYS_FILE")]
    pub api_keys_file: Option<std::path::PathBuf>,
    /// Serve `/metrics` without a key when keys are configured (health is always open).
    #[arg(long, env = "SLOPESTEER_PUBLIC_METRICS")]
    pub public_metrics: bool,
    /// Origins allowed to call from a browser (CORS), comma-separated, or `*` for any.
    #[arg(long, env = "SLOPESTEER_CORS_ORIGINS", default_value_t = ServeConfig::default().cors_origins)]
    pub cors_origins: String,
    /// Most connections open at once, per port; past it a new
    /// connection is closed at once.
    #[arg(long, env = "SLOPESTEER_MAX_CONNECTIONS", default_value_t = ServeConfig::default().max_connections)]
    pub max_connections: usize,
    /// Time for a request head to arrive, ms: closes slowloris, silent and idle HTTP/1.1
    /// keep-alive connections.
    #[arg(
        long,
        env = "SLOPESTEER_HEADER_READ_TIMEOUT_MS",
        default_value_t = ServeConfig::default().header_read_timeout_ms
    )]
    pub header_read_timeout_ms: u64,
    /// Most connections open at once from one peer address, per port (0: no cap); past it a
    /// new connection from that address is closed at once. Half of `--max-connections`: one
    /// address (an idle flood, or a load balancer) cannot hold every slot.
    #[arg(
        long,
        env = "SLOPESTEER_MAX_CONNECTIONS_PER_PEER",
        default_value_t = ServeConfig::default().max_connections_per_peer
    )]
    pub max_connections_per_peer: usize,
    /// A connection with no request in flight for this long is closed, ms (HTTP/2: GOAWAY):
    /// idle HTTP/2 connections that only answer pings hold no slot past it.
    #[arg(long, env = "SLOPESTEER_IDLE_TIMEOUT_MS", default_value_t = ServeConfig::default().idle_timeout_ms)]
    pub idle_timeout_ms: u64,
    /// HTTP/2 concurrent streams per connection.
    #[arg(
        long,
        env = "SLOPESTEER_MAX_STREAMS_PER_CONNECTION",
        default_value_t = ServeConfig::default().max_streams_per_connection
    )]
    pub max_streams_per_connection: u32,
    /// HTTP/2 keep-alive ping interval, ms (a peer that does not answer in as long is closed).
    #[arg(long, env = "SLOPESTEER_HTTP2_PING_MS", default_value_t = ServeConfig::default().http2_ping_ms)]
    pub http2_ping_ms: u64,
    /// Largest request header block, bytes.
    #[arg(long, env = "SLOPESTEER_MAX_HEADER_BYTES", default_value_t = ServeConfig::default().max_header_bytes)]
    pub max_header_bytes: usize,
    /// TLS certificate chain (PEM, leaf first); with `--tls-key`, every listener but the ops
    /// port speaks TLS (ALPN h2 and http/1.1). Files are re-read when they change.
    #[arg(long, env = "SLOPESTEER_TLS_CERT", requires = "tls_key")]
    pub tls_cert: Option<std::path::PathBuf>,
    /// TLS private key (PEM: PKCS#8, PKCS#1 or SEC1).
    #[arg(long, env = "SLOPESTEER_TLS_KEY", requires = "tls_cert")]
    pub tls_key: Option<std::path::PathBuf>,
    /// CA bundle (PEM) for client certificates: clients must present one that chains to it.
    #[arg(long, env = "SLOPESTEER_TLS_CLIENT_CA", requires = "tls_cert")]
    pub tls_client_ca: Option<std::path::PathBuf>,
    /// With `--tls-client-ca`: clients without a certificate are let in too (API keys then
    /// decide); a certificate that is presented must still be valid.
    #[arg(
        long,
        env = "SLOPESTEER_TLS_CLIENT_OPTIONAL",
        requires = "tls_client_ca"
    )]
    pub tls_client_optional: bool,
    /// Optional operations port: plain HTTP/h2c with `/healthz`, `/readyz`, `/metrics` and gRPC
    /// health only, never behind API keys or TLS (for kubelet probes and Prometheus inside the
    /// cluster). Those routes stay on the main port too.
    #[arg(long, env = "SLOPESTEER_OPS_LISTEN")]
    pub ops_listen: Option<SocketAddr>,
    /// Also serve the load-test ceiling (`POST /v1/ceiling`, gRPC `slopesteer.v1.Ceiling/Solve`):
    /// a fixed answer of a real answer's size, no parsing and no solving.
    #[arg(long, env = "SLOPESTEER_LOADTEST_CEILING")]
    pub loadtest_ceiling: bool,
    /// Log format.
    #[arg(long, env = "SLOPESTEER_LOG_FORMAT", value_enum, default_value_t = ServeConfig::default().log_format)]
    pub log_format: LogFormat,
    /// Log filter (tracing env-filter syntax).
    #[arg(long, env = "SLOPESTEER_LOG", default_value_t = ServeConfig::default().log)]
    pub log: String,
    /// Export every request span over OTLP/gRPC to this collector (e.g.
    /// `http://otel-collector:4317`), joined to the caller's W3C `traceparent`; off when not
    /// given. The OTEL_BSP_* variables tune the batching (default: every 5 s).
    #[arg(long, env = "SLOPESTEER_OTLP_ENDPOINT")]
    pub otlp_endpoint: Option<String>,
}

/// The defaults of every setting, written once: what `slopesteer serve` runs with when no flag or
/// variable is given (clap takes each flag's default from here).
impl Default for ServeConfig {
    fn default() -> Self {
        ServeConfig {
            listen: "127.0.0.1:8080".parse().expect("literal address"),
            grpc_listen: None,
            cache_mib: 64,
            workers: 0,
            queue_depth: 64,
            max_body_bytes: 1 << 20,
            max_sweep_points: 10_000,
            max_batch_cells: 100_000,
            max_batch_body_bytes: 32 << 20,
            max_map_cells: 67_108_864,
            max_map_body_bytes: 64 << 20,
            request_timeout_ms: 10_000,
            max_request_timeout_ms: 600_000,
            drain_grace_ms: 5_000,
            drain_timeout_ms: 20_000,
            memory_target_mib: None,
            transparent_huge_pages: false,
            api_keys: None,
            api_keys_file: None,
            public_metrics: false,
            cors_origins: "*".into(),
            max_inflight_cells: 100_000,
            max_streams: 16,
            max_concurrent_batches: 4,
            max_connections: 1024,
            header_read_timeout_ms: 10_000,
            max_connections_per_peer: 512,
            idle_timeout_ms: 60_000,
            max_streams_per_connection: 64,
            http2_ping_ms: 20_000,
            max_header_bytes: 64 << 10,
            tls_cert: None,
            tls_key: None,
            tls_client_ca: None,
            tls_client_optional: false,
            ops_listen: None,
            loadtest_ceiling: false,
            log_format: LogFormat::Pretty,
            log: "info".into(),
            otlp_endpoint: None,
        }
    }
}

impl ServeConfig {
    /// [`ServeConfig::default`] with what a test needs: an ephemeral port, no drain grace
    /// (a test's server stops at once) and warnings only in the log.
    pub fn default_for_tests() -> Self {
        ServeConfig {
            listen: "127.0.0.1:0".parse().expect("literal address"),
            drain_grace_ms: 0,
            log: "warn".into(),
            ..Self::default()
        }
    }

    /// Effective solver threads.
    pub fn solver_threads(&self) -> usize {
        if self.workers == 0 {
            std::thread::available_parallelism().map_or(2, |n| n.get())
        } else {
            self.workers
        }
    }

    /// HTTP deadline.
    pub fn request_timeout(&self) -> Duration {
        Duration::from_millis(self.request_timeout_ms)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use clap::Parser;

    #[derive(Parser)]
    struct Serve {
        #[command(flatten)]
        config: ServeConfig,
    }

    /// `slopesteer serve` with no flag or variable runs with [`ServeConfig::default`], and the
    /// tests' settings differ from it only where they say so.
    #[test]
    fn flags_default_to_the_one_default() {
        let set: Vec<String> = std::env::vars()
            .map(|(k, _)| k)
            .filter(|k| k.starts_with("SLOPESTEER_"))
            .collect();
        assert!(
            set.is_empty(),
            "the test needs no SLOPESTEER_* variables: {set:?}"
        );
        let parsed = Serve::try_parse_from(["serve"])
            .expect("no flags parse")
            .config;
        assert_eq!(
            format!("{parsed:?}"),
            format!("{:?}", ServeConfig::default())
        );
        let d = ServeConfig::default();
        assert_eq!(d.listen.port(), 8080);
        assert_eq!(d.drain_grace_ms, 5_000);
        let t = ServeConfig::default_for_tests();
        assert_eq!(t.listen.port(), 0);
        let same = ServeConfig {
            listen: d.listen,
            drain_grace_ms: d.drain_grace_ms,
            log: d.log.clone(),
            ..t
        };
        assert_eq!(format!("{same:?}"), format!("{d:?}"));
    }
}
