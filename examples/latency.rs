//! Loopback latency of one cached and one uncached solve, over HTTP and gRPC.
//!
//! `cargo run --release --example latency -- 127.0.0.1:8080 [N]` against a running
//! `slopesteer serve`. Sequential requests on one kept-alive connection; prints median and p90.
//! Loopback only: refuses any other address.

use std::net::SocketAddr;
use std::time::Instant;

use serde_json::json;
use slopesteer::pb;

fn stats(mut v: Vec<f64>) -> String {
    v.sort_by(f64::total_cmp);
    let q = |p: f64| v[((v.len() - 1) as f64 * p) as usize];
    format!(
        "median {:.1} µs, p90 {:.1} µs (n = {})",
        q(0.5),
        q(0.9),
        v.len()
    )
}

fn body(heading: f64) -> serde_json::Value {
    json!({ "vehicle": { "preset": "bv206_class" },
            "terrain": { "slope_deg": 10, "soil": { "preset": "dry_sand" } },
            "operating_point": { "heading_deg": heading, "articulation_deg": 20 },
            "model": { "preset": "paper" } })
}

fn pb_req(heading: f64) -> pb::SolveRequest {
    slopesteer::api::grpc::preset_request("bv206_class", "dry_sand", "paper", 10.0, heading, 20.0)
}

#[tokio::main(flavor = "current_thread")]
async fn main() {
    let args: Vec<String> = std::env::args().collect();
    let addr: SocketAddr = args
        .get(1)
        .map_or("127.0.0.1:8080", |s| s)
        .parse()
        .expect("address");
    assert!(addr.ip().is_loopback(), "loopback targets only");
    let n: usize = args.get(2).map_or(2000, |s| s.parse().expect("count"));
    let http = reqwest::Client::new();
    let url = format!("http://{addr}/v1/solve");
    // Per run a fresh base heading so "uncached" really misses.
    let base = (std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .unwrap()
        .as_millis()
        % 1000) as f64
        * 0.3;
    for (name, cached) in [("http cached", true), ("http uncached", false)] {
        let mut t = Vec::with_capacity(n);
        for k in 0..n {
            let h = if cached {
                60.0
            } else {
                base + 1e-6 * (k + 1) as f64
            };
            let s = Instant::now();
            let r = http.post(&url).json(&body(h)).send().await.unwrap();
            assert!(r.status().is_success());
            let _ = r.bytes().await.unwrap();
            t.push(s.elapsed().as_secs_f64() * 1e6);
        }
        println!("{name}: {}", stats(t));
    }
    let mut c = pb::slopesteer_client::SlopesteerClient::connect(format!("http://{addr}"))
        .await
        .unwrap();
    for (name, cached) in [("grpc cached", true), ("grpc uncached", false)] {
        let mut t = Vec::with_capacity(n);
        for k in 0..n {
            let h = if cached {
                60.0
            } else {
                base + 0.5e-6 + 1e-6 * (k + 1) as f64
            };
            let s = Instant::now();
            c.solve(pb_req(h)).await.unwrap();
            t.push(s.elapsed().as_secs_f64() * 1e6);
        }
        println!("{name}: {}", stats(t));
    }
}
