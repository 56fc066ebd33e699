//! Issue 10 item 1: a request whose deadline passes stops its work (cooperative cancellation),
//! so the solver threads are free again at once; SIGTERM during such work exits within the
//! drain deadline. Loopback only; every wait bounded.

mod common;

use std::process::Command;
use std::time::{Duration, Instant};

use common::server::{post, spawn};
use serde_json::{Value, json};

/// A min-radius envelope over 3 600 headings with `physical` + `fjh`: about 2 000 CPU-seconds.
fn huge_envelope() -> Value {
    json!({
        "vehicle": { "preset": "bv206_class" },
        "terrain": { "slope_deg": 15, "soil": { "preset": "dry_sand" } },
        "model": { "preset": "physical", "shear_law": "fjh" },
        "quantity": "min_radius",
        "headings": { "from": 0, "to": 359.9, "step": 0.1 },
    })
}

fn solve_request(slope: f64) -> Value {
    json!({
        "vehicle": { "preset": "bv206_class" },
        "terrain": { "slope_deg": slope, "soil": { "preset": "dry_sand" } },
        "operating_point": { "heading_deg": 33, "articulation_deg": 20 },
        "model": { "preset": "paper" }
    })
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_deadline_frees_the_solver_threads() {
    let s = spawn(|c| {
        c.workers = 2;
        c.request_timeout_ms = 1_000;
    })
    .await;
    let r = post(&s, "/v1/envelope", &huge_envelope()).await;
    assert_eq!(r.status(), 504);
    // Without cancellation both solver threads would still be busy with the envelope for
    // half an hour, and this uncached solve would wait past its own 1 s deadline (504).
    let r = post(&s, "/v1/solve", &solve_request(11.25)).await;
    assert_eq!(r.status(), 200);
    assert_eq!(r.headers()["x-cache"], "miss");
    // And a client that goes away cancels too: a sweep stream dropped after its first line.
    let mut sweep = solve_request(10.0);
    sweep["model"]["shear_law"] = json!("fjh");
    sweep["model"]["preset"] = json!("physical");
    sweep["operating_point"]
        .as_object_mut()
        .unwrap()
        .remove("heading_deg");
    sweep["sweep"] = json!({ "parameter": "heading_deg", "from": 0.0, "to": 359.0, "step": 0.05 });
    let mut resp = reqwest::Client::new()
        .post(common::server::url(&s, "/v1/sweep"))
        .header("accept", "application/x-ndjson")
        .json(&sweep)
        .send()
        .await
        .unwrap();
    assert_eq!(resp.status(), 200);
    let first = tokio::time::timeout(Duration::from_secs(30), resp.chunk())
        .await
        .expect("a first chunk")
        .unwrap();
    assert!(first.is_some());
    drop(resp);
    // The server notices the closed connection when it next writes; then the work stops.
    let mut freed = false;
    for k in 0..50 {
        tokio::time::sleep(Duration::from_millis(100)).await;
        if s.service.admitted() == 0 {
            freed = true;
            break;
        }
        assert!(k < 49, "still {} jobs admitted", s.service.admitted());
    }
    assert!(freed);
}

/// SIGTERM while the huge envelope runs: the process exits within the drain deadline (2 s
/// here) plus one solve, not after the envelope.
#[test]
fn sigterm_during_long_work_exits_within_the_drain_deadline() {
    let mut server = common::server::ServerProcess::start(&[
        "--drain-timeout-ms",
        "2000",
        "--request-timeout-ms",
        "600000",
    ]);
    let addr = server.addr.clone();
    let body = huge_envelope().to_string();
    let client = std::thread::spawn(move || {
        use std::io::{Read, Write};
        let mut tcp = std::net::TcpStream::connect(&addr).unwrap();
        tcp.set_read_timeout(Some(Duration::from_secs(30))).unwrap();
        let head = format!(
            "POST /v1/envelope HTTP/1.1\r\nhost: {addr}\r\ncontent-type: application/json\r\ncontent-length: {}\r\n\r\n",
            body.len()
        );
        tcp.write_all(head.as_bytes()).unwrap();
        tcp.write_all(body.as_bytes()).unwrap();
        let mut answer = Vec::new();
        let _ = tcp.read_to_end(&mut answer);
        String::from_utf8_lossy(&answer).into_owned()
    });
    std::thread::sleep(Duration::from_millis(1500));
    let child = &mut server.child;
    let pid = child.id().to_string();
    assert!(
        Command::new("kill")
            .args(["-TERM", &pid])
            .status()
            .unwrap()
            .success()
    );
    let sent = Instant::now();
    let code = loop {
        if let Some(st) = child.try_wait().unwrap() {
            break st;
        }
        if sent.elapsed() > Duration::from_secs(15) {
            let _ = child.kill();
            panic!("still running 15 s after SIGTERM (drain deadline 2 s)");
        }
        std::thread::sleep(Duration::from_millis(50));
    };
    assert!(code.success(), "{code:?}");
    assert!(
        sent.elapsed() < Duration::from_secs(8),
        "{:?}",
        sent.elapsed()
    );
    // The request cut short by the drain deadline is answered, not reset: 503 with
    // `retry-after`, so that a client retries on another replica.
    let answer = client.join().unwrap();
    assert!(answer.starts_with("HTTP/1.1 503"), "{answer}");
    assert!(
        answer.to_ascii_lowercase().contains("retry-after:"),
        "{answer}"
    );
    assert!(answer.contains("shutting down"), "{answer}");
}
