//! What an operator sees: `/metrics` with `# HELP` for every metric, process and
//! build-info metrics, counters present before they fire, gRPC requests labelled by method and
//! gRPC status code (errors, unknown methods and streams alike); the request id accepted or
//! made and echoed on both transports; and the request id and W3C trace id in every log line of
//! the request (the real binary's JSON logs).

mod common;

use std::collections::BTreeSet;
use std::io::{BufRead, BufReader};
use std::sync::{Arc, Mutex};
use std::time::Duration;

use common::server::{grpc, post, spawn, url};
use serde_json::{Value, json};
use slopesteer::pb;

fn request(slope: f64) -> Value {
    json!({
        "vehicle": { "preset": "bv206_class" },
        "terrain": { "slope_deg": slope, "soil": { "preset": "dry_sand" } },
        "operating_point": { "heading_deg": 30, "articulation_deg": 20 },
        "model": { "preset": "paper" }
    })
}

async fn scrape(s: &slopesteer::api::server::Running) -> String {
    reqwest::get(url(s, "/metrics"))
        .await
        .unwrap()
        .text()
        .await
        .unwrap()
}

/// The value of the series whose line holds every one of `parts`.
fn value(text: &str, parts: &[&str]) -> Option<f64> {
    text.lines()
        .filter(|l| !l.starts_with('#'))
        .find(|l| parts.iter().all(|p| l.contains(p)))
        .and_then(|l| l.rsplit(' ').next())
        .and_then(|v| v.parse().ok())
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn metrics_are_described_and_label_grpc_by_method_and_code() {
    let s = spawn(|_| {}).await;
    let m = scrape(&s).await;
    // Present from the start, before anything fired.
    for name in [
        "slopesteer_shed_total",
        "slopesteer_deadline_exceeded_total",
        "slopesteer_connections_refused_total",
        "slopesteer_tls_handshake_failures_total",
    ] {
        assert!(
            value(&m, &[&format!("{name} ")]).is_some(),
            "{name} present: {m}"
        );
    }
    assert!(value(&m, &["slopesteer_solves_total{status=\"steer_pressure\"}"]).is_some());
    assert!(value(&m, &["slopesteer_cache_requests_total{result=\"miss\"}"]).is_some());
    assert_eq!(
        value(
            &m,
            &[
                "slopesteer_build_info{",
                "version=\"0.1.0\"",
                "proto=\"slopesteer.v1\""
            ]
        ),
        Some(1.0)
    );
    for p in [
        "process_resident_memory_bytes",
        "process_open_fds",
        "process_start_time_seconds",
    ] {
        let v = value(&m, &[&format!("{p} ")]).unwrap_or_else(|| panic!("{p}: {m}"));
        assert!(v > 0.0, "{p} = {v}");
    }
    // CPU time counts in clock ticks: a fresh process may show 0.
    assert!(value(&m, &["process_cpu_seconds_total "]).is_some_and(|v| v >= 0.0));

    // gRPC outcomes: OK, INVALID_ARGUMENT, a stream's OK at its end, UNIMPLEMENTED.
    let mut c = grpc(&s).await;
    let ok =
        slopesteer::api::grpc::preset_request("bv206_class", "dry_sand", "paper", 10.0, 0.0, 20.0);
    let solved_status = c.solve(ok.clone()).await.unwrap().into_inner().status;
    let mut bad = ok.clone();
    bad.terrain.as_mut().unwrap().slope_deg = Some(75.0);
    assert_eq!(
        c.solve(bad).await.unwrap_err().code(),
        tonic::Code::InvalidArgument
    );
    let mut stream = c
        .sweep(pb::SweepRequest::of(
            ok.clone(),
            pb::SweepSpec {
                parameter: "heading_deg".into(),
                from: Some(0.0),
                to: Some(90.0),
                step: Some(30.0),
                ..Default::default()
            },
        ))
        .await
        .unwrap()
        .into_inner();
    let mut points = 0;
    while stream.message().await.unwrap().is_some() {
        points += 1;
    }
    assert_eq!(points, 4);
    let ch = tonic::transport::Channel::from_shared(format!("http://{}", s.addr))
        .unwrap()
        .connect()
        .await
        .unwrap();
    let mut raw = tonic::client::Grpc::new(ch);
    raw.ready().await.unwrap();
    let st = raw
        .unary::<pb::SolveRequest, pb::SolveResponse, _>(
            tonic::Request::new(ok),
            "/slopesteer.v1.Slopesteer/NoSuchMethod".parse().unwrap(),
            tonic_prost::ProstCodec::default(),
        )
        .await
        .unwrap_err();
    assert_eq!(st.code(), tonic::Code::Unimplemented);
    // The stream is recorded when its trailers pass, just after the last message.
    tokio::time::sleep(Duration::from_millis(100)).await;
    let m = scrape(&s).await;
    let grpc = |route: &str, status: &str| {
        value(
            &m,
            &[
                "slopesteer_requests_total{",
                "transport=\"grpc\"",
                &format!("route=\"{route}\""),
                &format!("status=\"{status}\""),
            ],
        )
    };
    assert!(
        grpc("/slopesteer.v1.Slopesteer/Solve", "OK") >= Some(1.0),
        "{m}"
    );
    assert!(
        grpc("/slopesteer.v1.Slopesteer/Solve", "INVALID_ARGUMENT") >= Some(1.0),
        "{m}"
    );
    assert!(
        grpc("/slopesteer.v1.Slopesteer/Sweep", "OK") >= Some(1.0),
        "{m}"
    );
    assert!(grpc("unmatched", "UNIMPLEMENTED") >= Some(1.0), "{m}");
    // The per-solve series count under the solve's own labels.
    assert!(
        value(
            &m,
            &[&format!(
                "slopesteer_solves_total{{status=\"{solved_status}\"}}"
            )]
        ) >= Some(1.0),
        "{solved_status}: {m}"
    );
    assert!(value(&m, &["slopesteer_cache_requests_total{result=\"miss\"}"]) >= Some(1.0));
    assert!(value(&m, &["slopesteer_solver_iterations_count"]) >= Some(1.0));
    assert!(
        !m.contains("status=\"200\",transport=\"grpc\"")
            && grpc("/slopesteer.v1.Slopesteer/Solve", "200").is_none()
    );

    // Every metric of ours has HELP and TYPE.
    let names: BTreeSet<&str> = m
        .lines()
        .filter(|l| l.starts_with("slopesteer_"))
        .map(|l| {
            let n = l.split(['{', ' ']).next().unwrap();
            n.trim_end_matches("_bucket")
                .trim_end_matches("_sum")
                .trim_end_matches("_count")
        })
        .collect();
    assert!(names.len() >= 12, "{names:?}");
    for n in names {
        assert!(m.contains(&format!("# HELP {n} ")), "HELP for {n}");
        assert!(m.contains(&format!("# TYPE {n} ")), "TYPE for {n}");
    }
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn request_ids_are_echoed_on_both_transports() {
    let s = spawn(|_| {}).await;
    let http = reqwest::Client::new();
    let r = http
        .post(url(&s, "/v1/solve"))
        .header("x-request-id", "planner-42")
        .json(&request(10.0))
        .send()
        .await
        .unwrap();
    assert_eq!(r.headers()["x-request-id"], "planner-42");
    let made = post(&s, "/v1/solve", &request(10.0)).await;
    let id = made.headers()["x-request-id"].to_str().unwrap().to_string();
    assert_eq!(id.len(), 32);
    assert!(id.bytes().all(|b| b.is_ascii_hexdigit()));
    // Errors carry it too.
    let r = post(&s, "/v1/solve", &request(75.0)).await;
    assert_eq!(r.status(), 400);
    assert!(r.headers().contains_key("x-request-id"));
    // gRPC: response metadata.
    let mut c = grpc(&s).await;
    let mut req = tonic::Request::new(slopesteer::api::grpc::preset_request(
        "bv206_class",
        "dry_sand",
        "paper",
        10.0,
        0.0,
        20.0,
    ));
    req.metadata_mut()
        .insert("x-request-id", "grpc-7".parse().unwrap());
    let resp = c.solve(req).await.unwrap();
    assert_eq!(resp.metadata().get("x-request-id").unwrap(), "grpc-7");
}

/// The real binary with JSON logs: every line the request logs carries its request id and the
/// trace id of its `traceparent`.
#[test]
fn log_lines_carry_the_request_and_trace_ids() {
    let mut child = std::process::Command::new(env!("CARGO_BIN_EXE_slopesteer"))
        .args([
            "serve",
            "--listen",
            "127.0.0.1:0",
            "--log",
            "info",
            "--log-format",
            "json",
        ])
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .expect("the binary starts");
    let stderr = child.stderr.take().unwrap();
    let mut err_lines = BufReader::new(stderr).lines();
    let addr = loop {
        let line = err_lines.next().expect("the address line").unwrap();
        if let Some(rest) = line.split("listening on http://").nth(1) {
            break rest.split_whitespace().next().unwrap().to_string();
        }
    };
    std::thread::spawn(move || for _ in err_lines {});
    let logs = Arc::new(Mutex::new(Vec::new()));
    let sink = logs.clone();
    let stdout = child.stdout.take().unwrap();
    std::thread::spawn(move || {
        for l in BufReader::new(stdout).lines().map_while(Result::ok) {
            sink.lock().unwrap().push(l);
        }
    });
    let trace = "4bf92f3577b34da6a3ce929d0e0e4736";
    let rt = tokio::runtime::Builder::new_current_thread()
        .enable_all()
        .build()
        .unwrap();
    rt.block_on(async {
        let r = reqwest::Client::new()
            .post(format!("http://{addr}/v1/solve"))
            .header("x-request-id", "log-check-1")
            .header("traceparent", format!("00-{trace}-00f067aa0ba902b7-01"))
            .json(&request(12.0))
            .send()
            .await
            .unwrap();
        assert_eq!(r.status(), 200);
    });
    // Bounded wait for the access line.
    let mut mine = Vec::new();
    for _ in 0..50 {
        std::thread::sleep(Duration::from_millis(100));
        mine = logs
            .lock()
            .unwrap()
            .iter()
            .filter(|l| l.contains("log-check-1"))
            .cloned()
            .collect();
        if mine.iter().any(|l| l.contains("\"done\"")) {
            break;
        }
    }
    let _ = child.kill();
    let _ = child.wait();
    assert!(
        !mine.is_empty(),
        "no log line of the request: {:?}",
        logs.lock().unwrap()
    );
    for l in &mine {
        let v: Value = serde_json::from_str(l).unwrap_or_else(|e| panic!("{e}: {l}"));
        assert_eq!(v["span"]["request_id"], "log-check-1", "{l}");
        assert_eq!(v["span"]["trace_id"], trace, "{l}");
    }
    assert!(mine.iter().any(|l| l.contains("\"done\"")), "{mine:?}");
}
