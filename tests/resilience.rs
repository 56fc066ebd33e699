//! Issue 10: bounded metrics labels and the smaller items (gRPC status codes for undecodable
//! and oversize messages, one Solve size limit on both transports, deadlines from arrival, the
//! slope's open bound, duplicate JSON keys, media types, non-finite gRPC numbers). Loopback
//! only; every loop bounded.

mod common;

use std::io::{Read, Write};
use std::time::Duration;

use common::server::{grpc, post, spawn, url};
use serde_json::{Value, json};
use tonic_types::StatusExt;

fn request(slope: f64) -> Value {
    json!({
        "vehicle": { "preset": "bv206_class" },
        "terrain": { "slope_deg": slope, "soil": { "preset": "dry_sand" } },
        "operating_point": { "heading_deg": 60, "articulation_deg": 20 },
        "model": { "preset": "paper" }
    })
}

/// The metric series (names and labels, without values) of a `/metrics` text.
fn series(text: &str) -> std::collections::BTreeSet<String> {
    text.lines()
        .filter(|l| !l.starts_with('#') && !l.is_empty())
        .filter_map(|l| l.rsplit_once(' ').map(|(k, _)| k.to_string()))
        .collect()
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn random_grpc_paths_do_not_grow_metrics() {
    let s = spawn(|_| {}).await;
    let h2 = reqwest::Client::builder()
        .http2_prior_knowledge()
        .build()
        .unwrap();
    let h1 = reqwest::Client::new();
    let metrics = || async {
        h1.get(url(&s, "/metrics"))
            .send()
            .await
            .unwrap()
            .text()
            .await
            .unwrap()
    };
    let hit = |k: usize| {
        let c = if k.is_multiple_of(2) {
            h2.clone()
        } else {
            h1.clone()
        };
        let u = url(&s, &format!("/x{k}.Svc/{}", "m".repeat(k % 50 + 1)));
        async move {
            let r = c
                .post(u)
                .header("content-type", "application/grpc")
                .body(vec![0u8; 5])
                .send()
                .await
                .unwrap();
            r.status()
        }
    };
    for k in 0..10 {
        hit(k).await;
    }
    metrics().await; // the scrape's own series
    let before = series(&metrics().await);
    for k in 10..1010 {
        let st = hit(k).await;
        assert!(st.is_success() || st.is_client_error(), "{st}");
    }
    let after = series(&metrics().await);
    // The recorder is one per process: the other tests of this file, running at the same time,
    // add series of the service's own routes (a shed Traversability, a solve past its
    // deadline). Those are bounded by the route table; any other new series is a leak.
    let declared = |l: &&String| {
        l.contains("route=\"/slopesteer.v1.Slopesteer/") || l.contains("route=\"/v1/")
    };
    let new: Vec<_> = after.difference(&before).filter(|l| !declared(l)).collect();
    assert!(
        new.is_empty(),
        "{} new series: {:?}",
        new.len(),
        new.iter()
            .filter(|l| !l.contains("_bucket"))
            .collect::<Vec<_>>()
    );
    assert!(after.iter().any(|l| l.contains("route=\"unmatched\"")));
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn grpc_client_errors_are_invalid_argument() {
    let s = spawn(|_| {}).await;
    let h2 = reqwest::Client::builder()
        .http2_prior_knowledge()
        .build()
        .unwrap();
    let call = |body: Vec<u8>| {
        let h2 = h2.clone();
        let u = url(&s, "/slopesteer.v1.Slopesteer/Solve");
        async move {
            let r = h2
                .post(u)
                .header("content-type", "application/grpc")
                .header("te", "trailers")
                .body(body)
                .send()
                .await
                .unwrap();
            r.headers()
                .get("grpc-status")
                .map(|v| v.to_str().unwrap().to_string())
        }
    };
    // An undecodable message (a field tag with wire type 7).
    let garbage = [0u8, 0, 0, 0, 3, 0x0f, 0xff, 0xff];
    assert_eq!(call(garbage.to_vec()).await.as_deref(), Some("3"));
    // A length prefix over the message limit (the 64 MiB of a map's DEM).
    let mut big = vec![0u8];
    big.extend_from_slice(&(80u32 << 20).to_be_bytes());
    big.extend_from_slice(&[0u8; 16]);
    assert_eq!(call(big).await.as_deref(), Some("3"));
    // A length prefix under the limit with the message cut short.
    let mut cut = vec![0u8];
    cut.extend_from_slice(&(40u32 << 20).to_be_bytes());
    cut.extend_from_slice(&[0u8; 16]);
    assert_eq!(call(cut).await.as_deref(), Some("3"));
    // A SolveRequest over the HTTP body limit (1 MiB) of /v1/solve: the same limit.
    let mut c = grpc(&s).await;
    let mut req =
        slopesteer::api::grpc::preset_request("bv206_class", "dry_sand", "paper", 10.0, 60.0, 20.0);
    req.vehicle.as_mut().unwrap().preset = Some("x".repeat(2 << 20));
    let st = c.solve(req).await.unwrap_err();
    assert_eq!(st.code(), tonic::Code::InvalidArgument, "{st:?}");
    assert!(st.message().contains("too large"), "{}", st.message());
    // NaN: named as the field that is not a number, not as a missing field.
    let mut req = slopesteer::api::grpc::preset_request(
        "bv206_class",
        "dry_sand",
        "paper",
        f64::NAN,
        60.0,
        20.0,
    );
    req.terrain.as_mut().unwrap().slope_deg = Some(f64::INFINITY);
    let st = c.solve(req).await.unwrap_err();
    assert_eq!(st.code(), tonic::Code::InvalidArgument);
    let text = format!("{} {:?}", st.message(), st.get_details_bad_request());
    assert!(text.contains("slope_deg"), "{text}");
    assert!(!text.contains("missing"), "{text}");
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn http_input_rules() {
    let s = spawn(|_| {}).await;
    // [0, 60): 60 itself is out.
    let r = post(&s, "/v1/solve", &request(60.0)).await;
    assert_eq!(r.status(), 400);
    let b: Value = r.json().await.unwrap();
    assert_eq!(b["violations"][0]["field"], "terrain.slope_deg");
    assert_eq!(post(&s, "/v1/solve", &request(59.9)).await.status(), 200);
    // Duplicate keys are refused, naming the object.
    let client = reqwest::Client::new();
    let dup = r#"{"vehicle":{"preset":"bv206_class"},"terrain":{"slope_deg":5,"slope_deg":50,"soil":{"preset":"dry_sand"}},"operating_point":{"heading_deg":60,"articulation_deg":20},"model":{"preset":"paper"}}"#;
    let send = |ct: &'static str, body: String| {
        let c = client.clone();
        let u = url(&s, "/v1/solve");
        async move {
            c.post(u)
                .header("content-type", ct)
                .body(body)
                .send()
                .await
                .unwrap()
        }
    };
    let r = send("application/json", dup.to_string()).await;
    assert_eq!(r.status(), 400);
    let text = r.text().await.unwrap();
    assert!(
        text.contains("duplicate key `slope_deg` in terrain"),
        "{text}"
    );
    // Media types: the essence, case-insensitive, parameters allowed; nothing else.
    let ok = request(10.0).to_string();
    assert_eq!(send("APPLICATION/JSON", ok.clone()).await.status(), 200);
    assert_eq!(
        send("application/json; charset=utf-8", ok.clone())
            .await
            .status(),
        200
    );
    assert_eq!(send("application/jsonx", ok.clone()).await.status(), 415);
    assert_eq!(send("text/json", ok).await.status(), 415);
}

/// The deadline runs from the request's arrival: a body that trickles in past it is answered
/// 504 at once, not given a full deadline of its own after it arrived.
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn deadline_runs_from_arrival() {
    let s = spawn(|c| c.request_timeout_ms = 800).await;
    let addr = s.addr;
    let status = tokio::task::spawn_blocking(move || {
        let body = request(12.5).to_string();
        let mut tcp = std::net::TcpStream::connect(addr).unwrap();
        tcp.set_read_timeout(Some(Duration::from_secs(10))).unwrap();
        let head = format!(
            "POST /v1/solve HTTP/1.1\r\nhost: x\r\ncontent-type: application/json\r\ncontent-length: {}\r\n\r\n",
            body.len()
        );
        tcp.write_all(head.as_bytes()).unwrap();
        std::thread::sleep(Duration::from_millis(1200));
        tcp.write_all(body.as_bytes()).unwrap();
        let mut buf = [0u8; 64];
        let n = tcp.read(&mut buf).unwrap();
        String::from_utf8_lossy(&buf[..n]).to_string()
    })
    .await
    .unwrap();
    assert!(status.starts_with("HTTP/1.1 504"), "{status}");
}

/// Reads until EOF or error; true when the server closed the connection within `within`.
fn closed_within(tcp: &mut std::net::TcpStream, within: Duration) -> bool {
    tcp.set_read_timeout(Some(within)).unwrap();
    let mut buf = [0u8; 1024];
    loop {
        match tcp.read(&mut buf) {
            Ok(0) => return true,
            Ok(_) => continue, // e.g. a 408 before the close
            Err(e) if e.kind() == std::io::ErrorKind::ConnectionReset => return true,
            Err(_) => return false, // timed out: still open
        }
    }
}

/// Slowloris (a head that trickles in), silent and idle keep-alive connections are closed by
/// the header-read time-out.
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn header_read_timeout_closes_slow_silent_and_idle_connections() {
    let s = spawn(|c| c.header_read_timeout_ms = 300).await;
    let addr = s.addr;
    let closed = tokio::task::spawn_blocking(move || {
        let mut slow = Vec::new();
        for _ in 0..20 {
            let mut t = std::net::TcpStream::connect(addr).unwrap();
            t.write_all(b"POST /v1/solve HTTP/1.1\r\nhost: x\r\n")
                .unwrap();
            slow.push(t);
        }
        // Keep trickling header bytes: a byte every 100 ms never completes the head.
        for _ in 0..3 {
            std::thread::sleep(Duration::from_millis(100));
            for t in &mut slow {
                let _ = t.write_all(b"x");
            }
        }
        let mut silent = std::net::TcpStream::connect(addr).unwrap();
        // An idle keep-alive connection after one complete request.
        let mut idle = std::net::TcpStream::connect(addr).unwrap();
        idle.write_all(b"GET /healthz HTTP/1.1\r\nhost: x\r\n\r\n")
            .unwrap();
        let mut n = 0;
        for t in &mut slow {
            n += usize::from(closed_within(t, Duration::from_secs(3)));
        }
        (
            n,
            closed_within(&mut silent, Duration::from_secs(3)),
            closed_within(&mut idle, Duration::from_secs(3)),
        )
    })
    .await
    .unwrap();
    assert_eq!(closed, (20, true, true));
}

/// The connection cap holds: past it a new connection is closed at once; when one closes, a
/// new one is served again.
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn connection_cap_holds() {
    let s = spawn(|c| c.max_connections = 8).await;
    let addr = s.addr;
    let (over, served) = tokio::task::spawn_blocking(move || {
        let mut held: Vec<_> = (0..8)
            .map(|_| {
                let mut t = std::net::TcpStream::connect(addr).unwrap();
                // A complete request each, so the server has surely accepted all eight.
                t.write_all(b"GET /healthz HTTP/1.1\r\nhost: x\r\n\r\n")
                    .unwrap();
                let mut buf = [0u8; 256];
                t.set_read_timeout(Some(Duration::from_secs(5))).unwrap();
                assert!(t.read(&mut buf).unwrap() > 0);
                t
            })
            .collect();
        let mut extra = std::net::TcpStream::connect(addr).unwrap();
        let _ = extra.write_all(b"GET /healthz HTTP/1.1\r\nhost: x\r\n\r\n");
        let over = closed_within(&mut extra, Duration::from_secs(3));
        held.truncate(4);
        std::thread::sleep(Duration::from_millis(200));
        let mut again = std::net::TcpStream::connect(addr).unwrap();
        again
            .write_all(b"GET /healthz HTTP/1.1\r\nhost: x\r\n\r\n")
            .unwrap();
        again
            .set_read_timeout(Some(Duration::from_secs(5)))
            .unwrap();
        let mut buf = [0u8; 64];
        let n = again.read(&mut buf).unwrap_or(0);
        (
            over,
            String::from_utf8_lossy(&buf[..n]).starts_with("HTTP/1.1 200"),
        )
    })
    .await
    .unwrap();
    assert!(over, "the ninth connection must be closed");
    assert!(served, "a freed slot serves again");
    let m = reqwest::get(url(&s, "/metrics"))
        .await
        .unwrap()
        .text()
        .await
        .unwrap();
    assert!(m.contains("slopesteer_connections_refused_total"), "{m}");
}

fn batch(cells: usize, shear: &str) -> Value {
    let cells: Vec<Value> = (0..cells)
        .map(|k| json!({ "slope_deg": 5.0 + (k % 20) as f64, "heading_deg": (k * 7 % 360) as f64, "articulation_deg": 20 }))
        .collect();
    json!({ "vehicle": { "preset": "bv206_class" },
            "terrain": { "soil": { "preset": "dry_sand" } },
            "model": { "preset": "physical", "shear_law": shear }, "cells": cells })
}

/// The work budget: while a batch holds it, another batch is shed with 503 (HTTP) and
/// RESOURCE_EXHAUSTED (gRPC) before any work starts; streams past `--max-streams` likewise;
/// once the batch is done, the budget serves again.
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn work_budget_and_stream_cap_shed_the_excess() {
    use slopesteer::pb;
    let s = spawn(|c| {
        c.max_inflight_cells = 400;
        c.max_streams = 1;
        c.workers = 1;
    })
    .await;
    // A slow batch (FJH, 400 cells) streamed as NDJSON holds the whole budget while it runs.
    let http = reqwest::Client::new();
    let mut slow = http
        .post(url(&s, "/v1/traversability"))
        .header("accept", "application/x-ndjson")
        .json(&batch(400, "fjh"))
        .send()
        .await
        .unwrap();
    assert_eq!(slow.status(), 200);
    let r = post(&s, "/v1/traversability", &batch(3, "coulomb")).await;
    assert_eq!(r.status(), 503);
    assert!(r.headers().contains_key("retry-after"));
    assert_eq!(r.json::<Value>().await.unwrap()["error"], "overloaded");
    let mut c = grpc(&s).await;
    let req = pb::TraversabilityRequest {
        cells: vec![pb::Cell {
            slope_deg: Some(5.0),
            heading_deg: Some(0.0),
            articulation_deg: Some(20.0),
            ..Default::default()
        }],
        ..slopesteer_setup()
    };
    let st = c.traversability(req.clone()).await.unwrap_err();
    assert_eq!(st.code(), tonic::Code::ResourceExhausted, "{st:?}");
    // Drain the slow batch: then the budget serves again.
    let mut lines = 0;
    while let Some(chunk) = tokio::time::timeout(Duration::from_secs(120), slow.chunk())
        .await
        .unwrap()
        .unwrap()
    {
        lines += chunk.iter().filter(|b| **b == b'\n').count();
    }
    assert_eq!(lines, 400);
    assert_eq!(
        post(&s, "/v1/traversability", &batch(3, "coulomb"))
            .await
            .status(),
        200
    );
    // One stream is open (it waits for more cells); a second is refused.
    let (tx, rx) = tokio::sync::mpsc::channel::<pb::TraversabilityRequest>(4);
    tx.send(pb::TraversabilityRequest {
        cells: req.cells.clone(),
        ..slopesteer_setup()
    })
    .await
    .unwrap();
    let _open = c
        .traversability_stream(tokio_stream::wrappers::ReceiverStream::new(rx))
        .await
        .unwrap();
    let st = c
        .traversability_stream(tokio_stream::iter(vec![req.clone()]))
        .await
        .unwrap_err();
    assert_eq!(st.code(), tonic::Code::ResourceExhausted, "{st:?}");
    drop(tx);
}

/// A batch shed before its body is read still gets its 503 when the client goes on uploading
/// a large body (lingering close): the server reads and drops the upload, then answers and
/// closes. Without that the socket closes with unread data, the kernel resets the connection,
/// and the client's write fails or its read loses the answer.
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_shed_batch_upload_reads_its_503_not_a_reset() {
    use tokio::io::{AsyncReadExt, AsyncWriteExt};
    let s = spawn(|c| c.memory_target_mib = Some(1)).await;
    let body = vec![b' '; 12 << 20];
    let head = format!(
        "POST /v1/traversability HTTP/1.1\r\nhost: x\r\ncontent-type: application/json\r\n\
         content-length: {}\r\n\r\n",
        body.len()
    );
    let mut tcp = tokio::net::TcpStream::connect(s.addr).await.unwrap();
    let sent = tokio::time::timeout(Duration::from_secs(20), async {
        tcp.write_all(head.as_bytes()).await?;
        tcp.write_all(&body).await?;
        tcp.flush().await
    })
    .await
    .expect("the upload is read within 20 s");
    assert!(sent.is_ok(), "the upload was cut: {sent:?}");
    let mut answer = Vec::new();
    let read = tokio::time::timeout(Duration::from_secs(20), tcp.read_to_end(&mut answer))
        .await
        .expect("the answer within 20 s");
    assert!(read.is_ok(), "the answer was lost: {read:?}");
    let text = String::from_utf8_lossy(&answer).to_ascii_lowercase();
    assert!(text.starts_with("http/1.1 503"), "{text}");
    assert!(text.contains("retry-after"), "{text}");
    assert!(text.contains("connection: close"), "{text}");
    assert!(text.contains("memory"), "{text}");
}

/// The RSS target: while the resident set is above it, new batches and streams are shed with
/// 503 / RESOURCE_EXHAUSTED naming memory; single solves still answer. Here the target (1 MiB)
/// is below any real process, so the gate is closed from the start.
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn rss_target_sheds_batches_and_streams_not_solves() {
    use slopesteer::pb;
    let s = spawn(|c| c.memory_target_mib = Some(1)).await;
    assert_eq!(s.service.memory.target(), Some(1 << 20));
    let r = post(&s, "/v1/traversability", &batch(3, "coulomb")).await;
    assert_eq!(r.status(), 503);
    assert!(r.headers().contains_key("retry-after"));
    let body: Value = r.json().await.unwrap();
    assert!(
        body["message"].as_str().unwrap().contains("memory"),
        "{body}"
    );
    let mut c = grpc(&s).await;
    let req = pb::TraversabilityRequest {
        cells: vec![pb::Cell {
            slope_deg: Some(5.0),
            heading_deg: Some(0.0),
            articulation_deg: Some(20.0),
            ..Default::default()
        }],
        ..slopesteer_setup()
    };
    let st = c.traversability(req.clone()).await.unwrap_err();
    assert_eq!(st.code(), tonic::Code::ResourceExhausted, "{st:?}");
    let st = c
        .traversability_stream(tokio_stream::iter(vec![req]))
        .await
        .unwrap_err();
    assert_eq!(st.code(), tonic::Code::ResourceExhausted, "{st:?}");
    assert!(st.message().contains("memory"), "{st:?}");
    assert_eq!(post(&s, "/v1/solve", &request(10.0)).await.status(), 200);
    // The sampler publishes both figures (the target's value is not checked: the recorder is
    // shared by the other tests' servers in this process, each with its own target).
    tokio::time::sleep(Duration::from_millis(300)).await;
    let m = reqwest::get(url(&s, "/metrics"))
        .await
        .unwrap()
        .text()
        .await
        .unwrap();
    assert!(m.contains("slopesteer_memory_target_bytes "), "{m}");
    let rss = m
        .lines()
        .find_map(|l| l.strip_prefix("slopesteer_memory_rss_bytes "))
        .and_then(|v| v.parse::<f64>().ok())
        .expect("RSS gauge");
    assert!(rss > 1e6, "{rss}");
    // Off (0): the same batch is served.
    let s = spawn(|c| c.memory_target_mib = Some(0)).await;
    assert_eq!(s.service.memory.target(), None);
    let r = post(&s, "/v1/traversability", &batch(3, "coulomb")).await;
    assert_eq!(r.status(), 200);
}

fn slopesteer_setup() -> slopesteer::pb::TraversabilityRequest {
    let r =
        slopesteer::api::grpc::preset_request("bv206_class", "dry_sand", "paper", 0.0, 0.0, 20.0);
    slopesteer::pb::TraversabilityRequest {
        vehicle: r.vehicle,
        terrain: Some(slopesteer::pb::Terrain {
            slope_deg: None,
            soil: r.terrain.and_then(|t| t.soil),
        }),
        model: r.model,
        cells: Vec::new(),
        soil_uncertainty: None,
        invalid_cells: 0,
    }
}

/// API keys: with keys configured, requests without a valid one get 401 / UNAUTHENTICATED;
/// health and the web page's static files stay open; metrics too only with `--public-metrics`. CORS answers only the listed
/// origins.
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn api_keys_and_cors_origins() {
    let s = spawn(|c| {
        c.api_keys = Some("k-one, k-two".into());
        c.cors_origins = "https://planner.example".into();
    })
    .await;
    let http = reqwest::Client::new();
    let solve = |auth: Option<(&'static str, &'static str)>| {
        let mut r = http.post(url(&s, "/v1/solve")).json(&request(10.0));
        if let Some((k, v)) = auth {
            r = r.header(k, v);
        }
        async move { r.send().await.unwrap() }
    };
    let r = solve(None).await;
    assert_eq!(r.status(), 401);
    assert!(
        r.headers()["www-authenticate"]
            .to_str()
            .unwrap()
            .starts_with("Bearer")
    );
    assert_eq!(r.json::<Value>().await.unwrap()["error"], "unauthenticated");
    assert_eq!(
        solve(Some(("authorization", "Bearer k-wrong")))
            .await
            .status(),
        401
    );
    assert_eq!(
        solve(Some(("authorization", "Bearer k-one")))
            .await
            .status(),
        200
    );
    assert_eq!(
        solve(Some(("authorization", "bearer k-two")))
            .await
            .status(),
        200
    );
    assert_eq!(solve(Some(("x-api-key", "k-two"))).await.status(), 200);
    assert_eq!(
        http.get(url(&s, "/healthz")).send().await.unwrap().status(),
        200
    );
    assert_eq!(
        http.get(url(&s, "/metrics")).send().await.unwrap().status(),
        401
    );
    // The web page's static files are open (they hold no data; its API calls send the key).
    for page in ["/", "/web/app.js", "/web/echarts.min.js"] {
        assert_eq!(
            http.get(url(&s, page)).send().await.unwrap().status(),
            200,
            "{page}"
        );
    }
    assert_eq!(
        http.get(url(&s, "/v1/presets"))
            .send()
            .await
            .unwrap()
            .status(),
        401
    );
    // gRPC: UNAUTHENTICATED without the key, answers with it; health is open.
    let mut c = grpc(&s).await;
    let req = || {
        slopesteer::api::grpc::preset_request("bv206_class", "dry_sand", "paper", 10.0, 60.0, 20.0)
    };
    let st = c.solve(req()).await.unwrap_err();
    assert_eq!(st.code(), tonic::Code::Unauthenticated);
    let mut with_key = tonic::Request::new(req());
    with_key
        .metadata_mut()
        .insert("authorization", "Bearer k-one".parse().unwrap());
    assert_eq!(c.solve(with_key).await.unwrap().into_inner().status, "ok");
    let ch = tonic::transport::Channel::from_shared(format!("http://{}", s.addr))
        .unwrap()
        .connect()
        .await
        .unwrap();
    let health = tonic_health::pb::health_client::HealthClient::new(ch)
        .check(tonic_health::pb::HealthCheckRequest {
            service: String::new(),
        })
        .await
        .unwrap();
    assert_eq!(health.into_inner().status, 1);
    // CORS: the listed origin is echoed, another gets no allow-origin header.
    let pre = |origin: &'static str| {
        let r = http
            .request(reqwest::Method::OPTIONS, url(&s, "/v1/solve"))
            .header("origin", origin)
            .header("access-control-request-method", "POST");
        async move { r.send().await.unwrap() }
    };
    let ok = pre("https://planner.example").await;
    assert_eq!(
        ok.headers()["access-control-allow-origin"],
        "https://planner.example"
    );
    let other = pre("https://evil.example").await;
    assert!(!other.headers().contains_key("access-control-allow-origin"));
    // And with --public-metrics the scrape needs no key.
    let open = spawn(|c| {
        c.api_keys = Some("k".into());
        c.public_metrics = true;
    })
    .await;
    assert_eq!(
        http.get(url(&open, "/metrics"))
            .send()
            .await
            .unwrap()
            .status(),
        200
    );
}

/// An HTTP/2 (h2c) connection from `source` that sends no request and answers the server's
/// pings (hyper's client connection, polled in its own task); resolves when the server closes
/// it.
async fn idle_h2c(
    source: std::net::IpAddr,
    server: std::net::SocketAddr,
) -> Option<tokio::task::JoinHandle<()>> {
    let socket = tokio::net::TcpSocket::new_v4().ok()?;
    socket.bind(std::net::SocketAddr::new(source, 0)).ok()?;
    let tcp = tokio::time::timeout(Duration::from_secs(5), socket.connect(server))
        .await
        .ok()?
        .ok()?;
    let io = hyper_util::rt::TokioIo::new(tcp);
    let (send, conn) = tokio::time::timeout(
        Duration::from_secs(5),
        hyper::client::conn::http2::handshake::<_, _, http_body_util::Empty<axum::body::Bytes>>(
            hyper_util::rt::TokioExecutor::new(),
            io,
        ),
    )
    .await
    .ok()?
    .ok()?;
    Some(tokio::spawn(async move {
        let _keep = send;
        let _ = tokio::time::timeout(Duration::from_secs(120), conn).await;
    }))
}

/// `GET /healthz` on a fresh connection from 127.0.0.1: served within a second.
async fn fresh_healthz(addr: std::net::SocketAddr) -> bool {
    let c = reqwest::Client::builder()
        .pool_max_idle_per_host(0)
        .timeout(Duration::from_secs(1))
        .build()
        .unwrap();
    c.get(format!("http://{addr}/healthz"))
        .send()
        .await
        .is_ok_and(|r| r.status() == 200)
}

/// 1 030 idle h2c connections from one address (127.0.0.2) that only answer pings cannot take
/// the 1 024 connection slots of the defaults: one peer holds at most
/// `--max-connections-per-peer` (512), the rest are closed at once, and a client from another
/// address is served every time.
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn idle_h2_connections_from_one_peer_leave_room_for_others() {
    let s = spawn(|_| {}).await;
    let cfg = slopesteer::config::ServeConfig::default_for_tests();
    assert_eq!(
        (cfg.max_connections, cfg.max_connections_per_peer),
        (1024, 512)
    );
    let attacker: std::net::IpAddr = "127.0.0.2".parse().unwrap();
    let mut held = Vec::new();
    for _ in 0..1030 {
        if let Some(h) = idle_h2c(attacker, s.addr).await {
            held.push(h);
        }
    }
    // Those past the cap were accepted by the kernel, then closed by the server.
    tokio::time::sleep(Duration::from_millis(500)).await;
    let open = held.iter().filter(|h| !h.is_finished()).count();
    assert!((400..=512).contains(&open), "{open} idle connections open");
    let mut served = 0;
    for _ in 0..20 {
        served += usize::from(fresh_healthz(s.addr).await);
    }
    assert!(
        served >= 18,
        "{served} of 20 served beside the idle connections"
    );
    for h in held {
        h.abort();
    }
}

/// A connection with no request in flight for `--idle-timeout-ms` is closed (HTTP/2: a GOAWAY),
/// while one that keeps asking stays open.
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn idle_h2_connections_are_closed_after_the_idle_timeout() {
    let s = spawn(|c| c.idle_timeout_ms = 600).await;
    let local: std::net::IpAddr = "127.0.0.1".parse().unwrap();
    let idle = idle_h2c(local, s.addr).await.expect("h2c connects");
    let started = std::time::Instant::now();
    let closed = tokio::time::timeout(Duration::from_secs(5), idle).await;
    assert!(
        closed.is_ok(),
        "the idle connection is still open after 5 s"
    );
    assert!(started.elapsed() >= Duration::from_millis(500));
    // A busy connection: a request every 200 ms, each answered on the same connection.
    let c = reqwest::Client::builder()
        .http2_prior_knowledge()
        .build()
        .unwrap();
    for _ in 0..8 {
        let r = c.get(url(&s, "/healthz")).send().await.unwrap();
        assert_eq!(r.status(), 200);
        tokio::time::sleep(Duration::from_millis(200)).await;
    }
    let m = c
        .get(url(&s, "/metrics"))
        .send()
        .await
        .unwrap()
        .text()
        .await
        .unwrap();
    assert!(
        m.contains("slopesteer_connections_idle_closed_total"),
        "{m}"
    );
}

/// Every answer says `x-content-type-options: nosniff` (the JSON API, the OpenAPI document,
/// the docs page, errors); without TLS there is no HSTS header (it is sent over TLS only).
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn answers_carry_nosniff() {
    let s = spawn(|_| {}).await;
    let c = reqwest::Client::new();
    let solve = post(&s, "/v1/solve", &request(10.0)).await;
    let mut answers = vec![("/v1/solve", solve)];
    for path in ["/openapi.json", "/docs/", "/healthz", "/nowhere"] {
        answers.push((path, c.get(url(&s, path)).send().await.unwrap()));
    }
    for (path, r) in answers {
        assert_eq!(
            r.headers()
                .get("x-content-type-options")
                .map(|v| v.to_str().unwrap().to_string()),
            Some("nosniff".to_string()),
            "{path}"
        );
        assert!(
            r.headers().get("strict-transport-security").is_none(),
            "{path}"
        );
    }
}
