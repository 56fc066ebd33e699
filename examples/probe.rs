//! Resilience probes against a running server (loopback), with the server's memory
//! read from `/proc/PID/status`:
//!
//! ```sh
//! slopesteer serve --listen 127.0.0.1:8080 & PID=$!
//! cargo run --release --example probe -- streams 127.0.0.1:8080 $PID 40 100000
//! cargo run --release --example probe -- batches 127.0.0.1:8080 $PID 20 100000
//! cargo run --release --example probe -- headers 127.0.0.1:8080 $PID 3000 400000
//! ```
//!
//! - `streams N CELLS`: N `TraversabilityStream` calls that each send CELLS cells and never read
//!   an answer; then all are dropped.
//! - `batches M CELLS`: M concurrent `POST /v1/traversability` of CELLS cells each.
//! - `headers C BYTES`: C connections that each send BYTES of an unfinished header block.
//!
//! Each prints the answers by status, the server's RSS peak (VmHWM) and RSS after, and whether
//! an uncached solve right after answers 200 and how fast. Every wait is bounded.

use std::time::{Duration, Instant};

use serde_json::{Value, json};
use slopesteer::pb;
use tokio::io::AsyncWriteExt;

fn status_kib(pid: u32, field: &str) -> u64 {
    std::fs::read_to_string(format!("/proc/{pid}/status"))
        .ok()
        .and_then(|t| {
            t.lines().find(|l| l.starts_with(field)).and_then(|l| {
                l[field.len()..]
                    .trim()
                    .trim_end_matches("kB")
                    .trim()
                    .parse()
                    .ok()
            })
        })
        .unwrap_or(0)
}

fn report(pid: u32, what: &str) {
    println!(
        "{what}: server VmHWM {} MiB, VmRSS {} MiB",
        status_kib(pid, "VmHWM:") / 1024,
        status_kib(pid, "VmRSS:") / 1024
    );
}

fn cells(n: usize, offset: usize) -> Vec<pb::Cell> {
    (0..n)
        .map(|k| pb::Cell {
            slope_deg: Some(2.0 + ((k + offset) % 25) as f64 + 0.01 * (offset % 97) as f64),
            heading_deg: Some(((k * 7 + offset) % 360) as f64),
            articulation_deg: Some(20.0),
            ..Default::default()
        })
        .collect()
}

fn setup() -> pb::TraversabilityRequest {
    pb::TraversabilityRequest {
        vehicle: Some(pb::Vehicle {
            preset: Some("bv206_class".into()),
            ..Default::default()
        }),
        terrain: Some(pb::Terrain {
            slope_deg: None,
            soil: Some(pb::Soil {
                preset: Some("dry_sand".into()),
                ..Default::default()
            }),
        }),
        model: Some(pb::Model {
            preset: Some("paper".into()),
            ..Default::default()
        }),
        ..Default::default()
    }
}

async fn solve_after(addr: &str) {
    let t = Instant::now();
    let r = reqwest::Client::new()
        .post(format!("http://{addr}/v1/solve"))
        .json(&json!({
            "vehicle": { "preset": "bv206_class" },
            "terrain": { "slope_deg": 13.37, "soil": { "preset": "dry_sand" } },
            "operating_point": { "heading_deg": 41, "articulation_deg": 20 },
            "model": { "preset": "paper" }
        }))
        .timeout(Duration::from_secs(30))
        .send()
        .await;
    println!(
        "uncached solve after: {:?} in {:.1} ms",
        r.map(|r| r.status().as_u16()),
        t.elapsed().as_secs_f64() * 1e3
    );
}

async fn streams(addr: &str, pid: u32, n: usize, per: usize) {
    let mut held = Vec::new();
    let mut codes = std::collections::BTreeMap::<String, usize>::new();
    for s in 0..n {
        let Ok(c) =
            pb::slopesteer_client::SlopesteerClient::connect(format!("http://{addr}")).await
        else {
            *codes.entry("connect failed".into()).or_default() += 1;
            continue;
        };
        let mut c = c
            .max_decoding_message_size(64 << 20)
            .max_encoding_message_size(64 << 20);
        let first = pb::TraversabilityRequest {
            cells: cells(per, s * per),
            ..setup()
        };
        let (tx, rx) = tokio::sync::mpsc::channel(2);
        tx.send(first).await.ok();
        let r = tokio::time::timeout(
            Duration::from_secs(30),
            c.traversability_stream(tokio_stream::wrappers::ReceiverStream::new(rx)),
        )
        .await;
        let key = match r {
            Ok(Ok(resp)) => {
                // Never read: the answers back up against the server's bounded buffer.
                held.push((tx, resp, c));
                "opened".to_string()
            }
            Ok(Err(st)) => format!("{:?}", st.code()),
            Err(_) => "timeout".to_string(),
        };
        *codes.entry(key).or_default() += 1;
    }
    // Give the opened streams time to fill their buffers.
    tokio::time::sleep(Duration::from_secs(8)).await;
    println!("streams (client side): {codes:?}");
    report(pid, "while held");
    // Each held stream's first answer tells whether it was served or shed.
    let mut first = std::collections::BTreeMap::<String, usize>::new();
    for (_, resp, _) in held.iter_mut() {
        let key =
            match tokio::time::timeout(Duration::from_secs(30), resp.get_mut().message()).await {
                Ok(Ok(Some(_))) => "served (verdicts)".to_string(),
                Ok(Ok(None)) => "ended without an answer".to_string(),
                Ok(Err(st)) => format!("{:?}", st.code()),
                Err(_) => "no answer in 30 s".to_string(),
            };
        *first.entry(key).or_default() += 1;
    }
    println!("streams (first answer): {first:?}");
    drop(held);
    tokio::time::sleep(Duration::from_secs(3)).await;
    report(pid, "3 s after dropping them");
    solve_after(addr).await;
}

async fn batches(addr: &str, pid: u32, m: usize, per: usize) {
    let body: Vec<Value> = (0..per)
        .map(|k| json!({ "slope_deg": 2.0 + (k % 25) as f64, "heading_deg": (k * 7 % 360) as f64, "articulation_deg": 20 }))
        .collect();
    let base = json!({ "vehicle": { "preset": "bv206_class" }, "terrain": { "soil": { "preset": "dry_sand" } },
                       "model": { "preset": "paper" }, "cells": body });
    let http = reqwest::Client::new();
    let t = Instant::now();
    let jobs: Vec<_> = (0..m)
        .map(|j| {
            let mut b = base.clone();
            // Distinct bodies: each batch solves, none is answered from the answer cache.
            b["cells"][0]["slope_deg"] = json!(1.0 + j as f64 * 0.001);
            let body = serde_json::to_vec(&b).unwrap();
            let http = http.clone();
            let url = format!("http://{addr}/v1/traversability");
            tokio::spawn(async move {
                let t = Instant::now();
                let r = http
                    .post(url)
                    .header("content-type", "application/json")
                    .body(body)
                    .timeout(Duration::from_secs(120))
                    .send()
                    .await;
                let code = match r {
                    Ok(r) => {
                        let c = r.status().as_u16();
                        let _ = r.bytes().await;
                        c
                    }
                    Err(_) => 0,
                };
                (code, t.elapsed())
            })
        })
        .collect();
    let mut codes = std::collections::BTreeMap::<u16, Vec<f64>>::new();
    for j in jobs {
        if let Ok((c, e)) = j.await {
            codes.entry(c).or_default().push(e.as_secs_f64());
        }
    }
    for (c, t) in &codes {
        let max = t.iter().cloned().fold(0.0, f64::max);
        println!("batches: {} × {c} (slowest {max:.2} s)", t.len());
    }
    println!("all answered in {:.1} s", t.elapsed().as_secs_f64());
    report(pid, "after");
    solve_after(addr).await;
}

async fn headers(addr: &str, pid: u32, conns: usize, bytes: usize) {
    let mut held = Vec::new();
    let mut refused = 0;
    let chunk = format!("x-pad: {}\r\n", "a".repeat(4000));
    for _ in 0..conns {
        let Ok(Ok(mut s)) =
            tokio::time::timeout(Duration::from_secs(2), tokio::net::TcpStream::connect(addr))
                .await
        else {
            refused += 1;
            continue;
        };
        let mut sent = 0;
        let _ = s.write_all(b"POST /v1/solve HTTP/1.1\r\nhost: x\r\n").await;
        while sent < bytes {
            match tokio::time::timeout(Duration::from_millis(200), s.write_all(chunk.as_bytes()))
                .await
            {
                Ok(Ok(())) => sent += chunk.len(),
                _ => break,
            }
        }
        held.push(s);
    }
    println!(
        "headers: {} connections opened, {refused} refused",
        held.len()
    );
    report(pid, "while held");
    drop(held);
    tokio::time::sleep(Duration::from_secs(2)).await;
    report(pid, "2 s after closing them");
    solve_after(addr).await;
}

#[tokio::main]
async fn main() {
    let a: Vec<String> = std::env::args().skip(1).collect();
    let usage = "probe streams|batches|headers ADDR PID N SIZE";
    if a.len() != 5 {
        eprintln!("{usage}");
        std::process::exit(2);
    }
    let (addr, pid) = (a[1].as_str(), a[2].parse().expect("PID"));
    let (n, size) = (a[3].parse().expect("N"), a[4].parse().expect("SIZE"));
    report(pid, "before");
    match a[0].as_str() {
        "streams" => streams(addr, pid, n, size).await,
        "batches" => batches(addr, pid, n, size).await,
        "headers" => headers(addr, pid, n, size).await,
        _ => {
            eprintln!("{usage}");
            std::process::exit(2);
        }
    }
}
