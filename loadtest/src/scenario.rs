//! The requests of each scenario on each transport, sent with the project's own clients (reqwest
//! for HTTP/JSON, the generated tonic client for gRPC), and the check of every answer.

use std::sync::Arc;
use std::sync::atomic::{AtomicU64, Ordering};
use std::time::Duration;

use bytes::Bytes;
use serde_json::{Value, json};
use tonic::transport::Channel;

use super::drive::{Call, Outcome};
use slopesteer::pb;
use slopesteer::pb::ceiling_client::CeilingClient;
use slopesteer::pb::slopesteer_client::SlopesteerClient;

/// Transport of a run.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum, serde::Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Transport {
    /// HTTP/1.1 JSON.
    Http,
    /// gRPC (h2c).
    Grpc,
}

/// A scenario of the suite.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, clap::ValueEnum, serde::Serialize)]
#[serde(rename_all = "snake_case")]
#[value(rename_all = "snake_case")]
pub enum Scenario {
    /// The bare endpoint: same stack, fixed answer of a real answer's size, no solving.
    Ceiling,
    /// Solves from a hot set of 16 requests (cache hits).
    CachedSolve,
    /// Cached solves, open loop at half the closed-loop rate just measured.
    CachedHalfRate,
    /// Every request unique (a solve each).
    UncachedSolve,
    /// 80 % cached solves, 15 % uncached, 5 % 72-point sweeps.
    Mixed,
    /// Uncached 72-point heading sweeps, streamed (NDJSON / server streaming).
    SweepStream,
    /// Traversability batches of 500 uncached cells.
    Batch,
    /// Uncached solves, open loop at 3× the uncached closed-loop rate.
    Overload,
}

impl Scenario {
    /// Every scenario, in the order the suite runs them (the open-loop ones need the rate of
    /// an earlier closed-loop one).
    pub const ALL: [Scenario; 8] = [
        Scenario::Ceiling,
        Scenario::CachedSolve,
        Scenario::CachedHalfRate,
        Scenario::UncachedSolve,
        Scenario::Mixed,
        Scenario::SweepStream,
        Scenario::Batch,
        Scenario::Overload,
    ];

    /// Wire name.
    pub fn name(self) -> &'static str {
        match self {
            Scenario::Ceiling => "ceiling",
            Scenario::CachedSolve => "cached_solve",
            Scenario::CachedHalfRate => "cached_half_rate",
            Scenario::UncachedSolve => "uncached_solve",
            Scenario::Mixed => "mixed",
            Scenario::SweepStream => "sweep_stream",
            Scenario::Batch => "batch",
            Scenario::Overload => "overload",
        }
    }
}

/// The NDJSON media type (the API's streamed answers).
const NDJSON: &str = "application/x-ndjson";

/// Points of a sweep request.
pub const SWEEP_POINTS: usize = 72;
/// Cells of a batch request.
pub const BATCH_CELLS: usize = 500;
/// Requests in the hot (cached) set.
pub const HOT: usize = 16;

/// What the generator reads of a batch answer: the whole body is parsed (it must be JSON),
/// its cells counted without building a tree of them (the generator shares the
/// cores with the server, and a `Value` of 500 cells cost it more than the server's parse).
#[derive(serde::Deserialize)]
struct BatchCells {
    cells: Vec<serde::de::IgnoredAny>,
}

/// The JSON body of a batch of `(slope, heading)` cells, written straight into its bytes, its
/// numbers as serde_json writes them (`zmij`; the cells' numbers are finite).
fn batch_body(cells: &[(f64, f64)]) -> Vec<u8> {
    let mut s = String::with_capacity(160 + cells.len() * 72);
    let mut number = zmij::Buffer::new();
    s.push_str(
        r#"{"vehicle":{"preset":"bv206_class"},"terrain":{"soil":{"preset":"dry_sand"}},"model":{"preset":"paper"},"cells":["#,
    );
    for (i, (slope, heading)) in cells.iter().enumerate() {
        if i > 0 {
            s.push(',');
        }
        s.push_str(r#"{"slope_deg":"#);
        s.push_str(number.format_finite(*slope));
        s.push_str(r#","heading_deg":"#);
        s.push_str(number.format_finite(*heading));
        s.push_str(r#","articulation_deg":19}"#);
    }
    s.push_str("]}");
    s.into_bytes()
}

/// The generator's HTTP/1.1 client for small requests: hyper's own pooled client, without
/// reqwest's per-request URL parsing, header building and policy layers (reqwest
/// reached a fraction of `wrk`'s rate on the same pinned core).
type FastHttp = hyper_util::client::legacy::Client<
    hyper_util::client::legacy::connect::HttpConnector,
    http_body_util::Full<Bytes>,
>;

/// The clients, shared by every request of a run.
#[derive(Clone)]
pub struct Clients {
    /// Base URL, `http://host:port`.
    pub base: String,
    /// HTTP client (connection pool, keep-alive) for sweeps and batches.
    pub http: reqwest::Client,
    /// HTTP client of the solve and ceiling requests.
    fast: FastHttp,
    /// `/v1/solve` and `/v1/ceiling` on the target.
    solve_uri: http::Uri,
    ceiling_uri: http::Uri,
    /// Client time-out of one request.
    timeout: std::time::Duration,
    /// gRPC channels (HTTP/2 connections), used round-robin.
    pub grpc: Arc<Vec<Channel>>,
    /// Check every answer in full (smoke) rather than by its shape.
    pub strict: bool,
    /// Source of unique request numbers, shared by every scenario and transport so no
    /// "uncached" request is ever repeated.
    pub unique: Arc<AtomicU64>,
    /// The hot set, serialised once (the generator should spend its CPU on sending).
    hot_json: Arc<Vec<Bytes>>,
    hot_pb: Arc<Vec<pb::SolveRequest>>,
}

/// A mode-A solve request (docs/api.md JSON) at a slope, heading and articulation.
fn solve_json(slope: f64, heading: f64, beta: f64) -> Value {
    json!({
        "vehicle": { "preset": "bv206_class" },
        "terrain": { "slope_deg": slope, "soil": { "preset": "dry_sand" } },
        "operating_point": { "heading_deg": heading, "articulation_deg": beta },
        "model": { "preset": "paper" },
    })
}

/// [`solve_json`] as text, written without building the JSON tree (the generator's CPU is
/// for sending; a test pins the two equal).
fn solve_body(slope: f64, heading: f64, beta: f64) -> Bytes {
    Bytes::from(format!(
        r#"{{"vehicle":{{"preset":"bv206_class"}},"terrain":{{"slope_deg":{slope:?},"soil":{{"preset":"dry_sand"}}}},"operating_point":{{"heading_deg":{heading:?},"articulation_deg":{beta:?}}},"model":{{"preset":"paper"}}}}"#
    ))
}

fn solve_pb(slope: f64, heading: f64, beta: f64) -> pb::SolveRequest {
    slopesteer::api::grpc::preset_request("bv206_class", "dry_sand", "paper", slope, heading, beta)
}

/// The `k`-th member of the hot set.
fn hot(k: u64) -> (f64, f64) {
    (10.0, (k % HOT as u64) as f64 * 15.0)
}

/// A slope and heading never asked before in this run (2–20° by 0.01°, 0.1° heading steps).
fn unique(u: u64) -> (f64, f64) {
    (
        2.0 + (u % 1800) as f64 * 0.01,
        ((u / 1800) % 3600) as f64 * 0.1,
    )
}

fn grpc_status(s: &tonic::Status) -> Outcome {
    match s.code() {
        tonic::Code::ResourceExhausted => Outcome::Shed,
        tonic::Code::DeadlineExceeded => Outcome::Deadline,
        c => Outcome::Other(format!("gRPC {c:?}: {}", s.message())),
    }
}

/// Outcome of a non-200 HTTP answer.
fn http_status(r: &reqwest::Response) -> Outcome {
    status_outcome(r.status().as_u16(), r.headers().contains_key("retry-after"))
}

/// Outcome of a non-200 HTTP status, with or without `retry-after`.
fn status_outcome(status: u16, retry_after: bool) -> Outcome {
    match status {
        503 if retry_after => Outcome::Shed,
        503 => Outcome::Other("503 without retry-after".into()),
        504 => Outcome::Deadline,
        s => Outcome::Other(format!("HTTP {s}")),
    }
}

const STATUSES: [&str; 7] = [
    "ok",
    "tip_lateral",
    "tip_pitch",
    "slide",
    "steer_angle_limit",
    "steer_pressure",
    "no_convergence",
];

/// A SolveResponse body: in full when strict, else by its shape.
fn check_solve(body: &[u8], strict: bool) -> Outcome {
    if strict {
        let v: Value = match serde_json::from_slice(body) {
            Ok(v) => v,
            Err(e) => return Outcome::Other(format!("body is not JSON: {e}")),
        };
        let st = v["status"].as_str().unwrap_or("");
        if !STATUSES.contains(&st)
            || !v["feasible"].is_boolean()
            || v["tracks"].as_array().map(Vec::len) != Some(4)
        {
            let head: String = v.to_string().chars().take(80).collect();
            return Outcome::Other(format!("not a SolveResponse: {head}"));
        }
        return Outcome::Ok;
    }
    let ok = body.first() == Some(&b'{') && body.windows(10).any(|w| w == b"\"status\":\"");
    if ok {
        Outcome::Ok
    } else {
        Outcome::Other("body is not a SolveResponse".into())
    }
}

fn check_solve_pb(r: &pb::SolveResponse) -> Outcome {
    if STATUSES.contains(&r.status.as_str()) && r.tracks.len() == 4 {
        Outcome::Ok
    } else {
        Outcome::Other(format!("not a SolveResponse: status `{}`", r.status))
    }
}

impl Clients {
    /// Clients for `base`.
    pub fn new(
        base: String,
        http: reqwest::Client,
        grpc: Vec<Channel>,
        strict: bool,
        timeout: std::time::Duration,
        pool: usize,
    ) -> Result<Clients, String> {
        let uri = |path: &str| {
            format!("{base}{path}")
                .parse::<http::Uri>()
                .map_err(|e| format!("{base}{path}: {e}"))
        };
        let (solve_uri, ceiling_uri) = (uri("/v1/solve")?, uri("/v1/ceiling")?);
        let mut connector = hyper_util::client::legacy::connect::HttpConnector::new();
        connector.set_nodelay(true);
        let fast =
            hyper_util::client::legacy::Client::builder(hyper_util::rt::TokioExecutor::new())
                .pool_max_idle_per_host(pool)
                .build(connector);
        let hot_json = (0..HOT as u64)
            .map(|k| {
                let (s, h) = hot(k);
                Bytes::from(serde_json::to_vec(&solve_json(s, h, 20.0)).unwrap_or_default())
            })
            .collect();
        let hot_pb = (0..HOT as u64)
            .map(|k| {
                let (s, h) = hot(k);
                solve_pb(s, h, 20.0)
            })
            .collect();
        Ok(Clients {
            base,
            http,
            fast,
            solve_uri,
            ceiling_uri,
            timeout,
            grpc: Arc::new(grpc),
            strict,
            unique: Arc::new(AtomicU64::new(0)),
            hot_json: Arc::new(hot_json),
            hot_pb: Arc::new(hot_pb),
        })
    }

    /// The ceiling's request as HTTP body and as protobuf bytes (for wrk and h2load).
    pub fn ceiling_requests(&self) -> (Bytes, Vec<u8>) {
        (
            self.hot_json[0].clone(),
            prost::Message::encode_to_vec(&self.hot_pb[0]),
        )
    }

    fn channel(&self, k: u64) -> Channel {
        self.grpc[(k % self.grpc.len() as u64) as usize].clone()
    }

    fn next_unique(&self) -> u64 {
        self.unique.fetch_add(1, Ordering::Relaxed)
    }

    async fn post(
        &self,
        path: &str,
        body: impl Into<reqwest::Body>,
        accept: Option<&str>,
    ) -> Result<reqwest::Response, Outcome> {
        let mut r = self
            .http
            .post(format!("{}{path}", self.base))
            .header("content-type", "application/json")
            .body(body);
        if let Some(a) = accept {
            r = r.header("accept", a);
        }
        r.send()
            .await
            .map_err(|e| Outcome::Other(format!("HTTP transport: {e}")))
    }

    /// One solve (or ceiling) request and its checked answer.
    async fn http_solve(&self, ceiling: bool, body: Bytes) -> Outcome {
        use http_body_util::BodyExt;
        let uri = if ceiling {
            &self.ceiling_uri
        } else {
            &self.solve_uri
        };
        let req = match http::Request::post(uri.clone())
            .header(
                http::header::CONTENT_TYPE,
                http::HeaderValue::from_static("application/json"),
            )
            .body(http_body_util::Full::new(body))
        {
            Ok(r) => r,
            Err(e) => return Outcome::Other(format!("HTTP request: {e}")),
        };
        let exchange = async {
            let r = self
                .fast
                .request(req)
                .await
                .map_err(|e| Outcome::Other(format!("HTTP transport: {e}")))?;
            let status = r.status().as_u16();
            let retry_after = r.headers().contains_key(http::header::RETRY_AFTER);
            let body = r
                .into_body()
                .collect()
                .await
                .map_err(|e| Outcome::Other(format!("HTTP body: {e}")))?
                .to_bytes();
            Ok::<_, Outcome>((status, retry_after, body))
        };
        match tokio::time::timeout(self.timeout, exchange).await {
            Err(_) => Outcome::Other("client time-out".into()),
            Ok(Err(o)) => o,
            Ok(Ok((200, _, b))) => check_solve(&b, self.strict),
            Ok(Ok((status, retry_after, _))) => status_outcome(status, retry_after),
        }
    }

    async fn grpc_solve(&self, k: u64, req: pb::SolveRequest, ceiling: bool) -> Outcome {
        let ch = self.channel(k);
        let r = if ceiling {
            CeilingClient::new(ch).solve(req).await
        } else {
            SlopesteerClient::new(ch).solve(req).await
        };
        match r {
            Ok(r) => check_solve_pb(r.get_ref()),
            Err(s) => grpc_status(&s),
        }
    }

    async fn solve(&self, t: Transport, k: u64, (slope, heading): (f64, f64)) -> Outcome {
        match t {
            Transport::Http => {
                self.http_solve(false, solve_body(slope, heading, 20.0))
                    .await
            }
            Transport::Grpc => {
                self.grpc_solve(k, solve_pb(slope, heading, 20.0), false)
                    .await
            }
        }
    }

    /// A member of the hot set, on the solve route or on the ceiling.
    async fn hot(&self, t: Transport, k: u64, ceiling: bool) -> Outcome {
        let i = (k % HOT as u64) as usize;
        match t {
            Transport::Http => self.http_solve(ceiling, self.hot_json[i].clone()).await,
            Transport::Grpc => self.grpc_solve(k, self.hot_pb[i].clone(), ceiling).await,
        }
    }

    /// A 72-point heading sweep at a slope never swept before (β = 21°, apart from the solves).
    async fn sweep(&self, t: Transport, k: u64) -> Outcome {
        let (slope, _) = unique(self.next_unique());
        match t {
            Transport::Http => {
                let mut v = solve_json(slope, 0.0, 21.0);
                v["operating_point"]
                    .as_object_mut()
                    .map(|o| o.remove("heading_deg"));
                v["sweep"] = json!({ "parameter": "heading_deg", "from": 0, "to": 355, "step": 5 });
                let r = match self
                    .post(
                        "/v1/sweep",
                        serde_json::to_vec(&v).unwrap_or_default(),
                        Some(NDJSON),
                    )
                    .await
                {
                    Ok(r) => r,
                    Err(o) => return o,
                };
                if r.status() != 200 {
                    return http_status(&r);
                }
                let text = match r.text().await {
                    Ok(t) => t,
                    Err(e) => return Outcome::Other(format!("HTTP body: {e}")),
                };
                let lines: Vec<&str> = text.lines().collect();
                if let Some(last) = lines.last()
                    && last.starts_with("{\"error\"")
                {
                    return if last.contains("overloaded") {
                        Outcome::Shed
                    } else if last.contains("deadline_exceeded") {
                        Outcome::Deadline
                    } else {
                        Outcome::Other(format!("stream error line: {last}"))
                    };
                }
                if lines.len() != SWEEP_POINTS {
                    return Outcome::Other(format!(
                        "{} NDJSON lines, want {SWEEP_POINTS}",
                        lines.len()
                    ));
                }
                if self.strict {
                    for l in lines {
                        let v: Value = match serde_json::from_str(l) {
                            Ok(v) => v,
                            Err(e) => return Outcome::Other(format!("NDJSON line: {e}")),
                        };
                        if !v["result"]["status"].is_string() {
                            return Outcome::Other("NDJSON line without result.status".into());
                        }
                    }
                }
                Outcome::Ok
            }
            Transport::Grpc => {
                let base = pb::SolveRequest {
                    operating_point: Some(pb::OperatingPoint {
                        heading_deg: None,
                        articulation_deg: Some(21.0),
                        ..Default::default()
                    }),
                    ..solve_pb(slope, 0.0, 21.0)
                };
                let req = pb::SweepRequest::of(
                    base,
                    pb::SweepSpec {
                        parameter: "heading_deg".into(),
                        from: Some(0.0),
                        to: Some(355.0),
                        step: Some(5.0),
                        ..Default::default()
                    },
                );
                let mut s = match SlopesteerClient::new(self.channel(k)).sweep(req).await {
                    Ok(s) => s.into_inner(),
                    Err(e) => return grpc_status(&e),
                };
                let mut n = 0;
                loop {
                    match s.message().await {
                        Ok(Some(p)) => {
                            if p.result.as_ref().map(check_solve_pb) != Some(Outcome::Ok) {
                                return Outcome::Other("sweep point without a valid result".into());
                            }
                            n += 1;
                        }
                        Ok(None) => break,
                        Err(e) => return grpc_status(&e),
                    }
                }
                if n == SWEEP_POINTS {
                    Outcome::Ok
                } else {
                    Outcome::Other(format!("{n} sweep points, want {SWEEP_POINTS}"))
                }
            }
        }
    }

    /// A traversability batch of never-asked cells (β = 19°, apart from the solves).
    async fn batch(&self, t: Transport, k: u64) -> Outcome {
        let cells: Vec<(f64, f64)> = (0..BATCH_CELLS)
            .map(|_| unique(self.next_unique()))
            .collect();
        match t {
            Transport::Http => {
                let r = match self
                    .post("/v1/traversability", batch_body(&cells), None)
                    .await
                {
                    Ok(r) => r,
                    Err(o) => return o,
                };
                if r.status() != 200 {
                    return http_status(&r);
                }
                let bytes = match r.bytes().await {
                    Ok(b) => b,
                    Err(e) => return Outcome::Other(format!("batch body: {e}")),
                };
                match serde_json::from_slice::<BatchCells>(&bytes) {
                    Ok(v) if v.cells.len() == BATCH_CELLS => Outcome::Ok,
                    Ok(_) => Outcome::Other("batch answer without every cell".into()),
                    Err(e) => Outcome::Other(format!("batch body: {e}")),
                }
            }
            Transport::Grpc => {
                let s = solve_pb(0.0, 0.0, 19.0);
                let req = pb::TraversabilityRequest {
                    vehicle: s.vehicle,
                    terrain: Some(pb::Terrain {
                        slope_deg: None,
                        soil: s.terrain.and_then(|t| t.soil),
                    }),
                    model: s.model,
                    cells: cells
                        .iter()
                        .map(|(sl, h)| pb::Cell {
                            slope_deg: Some(*sl),
                            heading_deg: Some(*h),
                            articulation_deg: Some(19.0),
                            ..Default::default()
                        })
                        .collect(),
                    soil_uncertainty: None,
                    invalid_cells: 0,
                };
                match SlopesteerClient::new(self.channel(k))
                    .traversability(req)
                    .await
                {
                    Ok(r) if r.get_ref().cells.len() == BATCH_CELLS => Outcome::Ok,
                    Ok(_) => Outcome::Other("batch answer without every cell".into()),
                    Err(e) => grpc_status(&e),
                }
            }
        }
    }

    /// The request maker of a scenario on a transport.
    pub fn call(&self, s: Scenario, t: Transport) -> Call {
        let c = self.clone();
        Arc::new(move |k| {
            let c = c.clone();
            Box::pin(async move {
                match s {
                    Scenario::Ceiling => c.hot(t, k, true).await,
                    Scenario::CachedSolve | Scenario::CachedHalfRate => c.hot(t, k, false).await,
                    Scenario::UncachedSolve | Scenario::Overload => {
                        let u = c.next_unique();
                        c.solve(t, k, unique(u)).await
                    }
                    Scenario::Mixed => match k % 20 {
                        0..16 => c.hot(t, k, false).await,
                        16..19 => {
                            let u = c.next_unique();
                            c.solve(t, k, unique(u)).await
                        }
                        _ => c.sweep(t, k).await,
                    },
                    Scenario::SweepStream => c.sweep(t, k).await,
                    Scenario::Batch => c.batch(t, k).await,
                }
            })
        })
    }

    /// Solves the hot set once, so that the cached scenarios hit the cache.
    pub async fn warm(&self, t: Transport) -> Result<(), String> {
        for k in 0..HOT as u64 {
            match self.hot(t, k, false).await {
                Outcome::Ok => {}
                o => return Err(format!("warming the hot set: {o:?}")),
            }
        }
        Ok(())
    }
}

/// Mean in-process solve time of the first `n` uncached problems, µs (the same questions as
/// the uncached requests: `presets::reference_problem` is what their JSON means).
pub fn solve_time_us(n: u64) -> f64 {
    let t0 = std::time::Instant::now();
    for u in 0..n {
        let (slope, heading) = unique(u);
        let _ = slopesteer::model::solve(&slopesteer::model::presets::reference_problem(
            slope, heading, 20.0,
        ));
    }
    t0.elapsed().as_secs_f64() * 1e6 / n.max(1) as f64
}

/// A gRPC channel to `base` (loopback h2c), with TCP_NODELAY and a per-request time-out.
pub async fn channel(base: &str, timeout: Duration) -> Result<Channel, String> {
    tonic::transport::Endpoint::from_shared(base.to_string())
        .map_err(|e| e.to_string())?
        .tcp_nodelay(true)
        .timeout(timeout)
        .connect()
        .await
        .map_err(|e| format!("gRPC connect {base}: {e}"))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The generator's request text is the JSON of the request it stands for.
    #[test]
    fn solve_body_is_the_solve_json() {
        for u in [0, 1, 1799, 1800, 123_456, 6_479_999] {
            let (s, h) = unique(u);
            let text: Value = serde_json::from_slice(&solve_body(s, h, 20.0)).unwrap();
            assert_eq!(text, solve_json(s, h, 20.0), "{u}");
        }
    }

    /// The batch body written by hand is the JSON tree the generator used to build, and the
    /// answer reader counts cells (and refuses what is not JSON).
    #[test]
    fn batch_body_is_the_batch_json() {
        let cells: Vec<(f64, f64)> = [0, 1, 1799, 1800, 6_479_999, 987_654_321]
            .into_iter()
            .map(unique)
            .chain([(0.1 + 0.2, 1e-7), (59.999_999_999_9, 359.9)])
            .collect();
        let text: Value = serde_json::from_slice(&batch_body(&cells)).unwrap();
        let tree = json!({
            "vehicle": { "preset": "bv206_class" },
            "terrain": { "soil": { "preset": "dry_sand" } },
            "model": { "preset": "paper" },
            "cells": cells.iter().map(|(s, h)| json!({ "slope_deg": s, "heading_deg": h, "articulation_deg": 19 })).collect::<Vec<_>>(),
        });
        assert_eq!(text, tree);
        let answer = br#"{"cells":[{"status":"ok","x":[1,2]},{"status":"slide"}],"other":{"a":1}}"#;
        assert_eq!(
            serde_json::from_slice::<BatchCells>(answer)
                .unwrap()
                .cells
                .len(),
            2
        );
        assert!(serde_json::from_slice::<BatchCells>(br#"{"cells":[{"status":"ok"},]}"#).is_err());
        assert!(serde_json::from_slice::<BatchCells>(br#"{"verdicts":[]}"#).is_err());
    }
}
