//! Issue 10 item 2: unread bidirectional streams and concurrent huge batches keep the server's
//! resident set under a 512 MiB container's limit, with the settings such a container gets
//! (the RSS target is ¾ of the limit: 384 MiB), and the excess is shed with 503 /
//! RESOURCE_EXHAUSTED before work starts. The server runs as its own process so that its RSS is
//! read from `/proc/PID/status`. Loopback only; every wait bounded.

mod common;

use std::time::Duration;

use common::server::ServerProcess;
use serde_json::{Value, json};
use slopesteer::pb;

/// What a 512 MiB container allows.
const CONTAINER_LIMIT_KIB: u64 = 512 * 1024;
const CELLS: usize = 100_000;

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

fn pb_cells(n: usize, salt: usize) -> Vec<pb::Cell> {
    (0..n)
        .map(|k| pb::Cell {
            slope_deg: Some(2.0 + (k % 25) as f64 + 1e-4 * salt as f64),
            heading_deg: Some((k * 7 % 360) as f64),
            articulation_deg: Some(20.0),
            ..Default::default()
        })
        .collect()
}

fn json_batch(n: usize, salt: usize) -> Vec<u8> {
    let cells: Vec<Value> = (0..n)
        .map(|k| {
            json!({ "slope_deg": 2.0 + (k % 25) as f64 + 1e-4 * salt as f64,
                         "heading_deg": (k * 7 % 360) as f64, "articulation_deg": 20 })
        })
        .collect();
    serde_json::to_vec(&json!({ "vehicle": { "preset": "bv206_class" },
        "terrain": { "soil": { "preset": "dry_sand" } }, "model": { "preset": "paper" },
        "cells": cells }))
    .unwrap()
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn unread_streams_and_huge_batches_stay_under_a_512_mib_container() {
    let server = ServerProcess::start(&["--memory-target-mib", "384"]);
    let addr = server.addr.clone();

    // 24 streams that each send 100 000 cells and never read their answers.
    let mut held = Vec::new();
    for s in 0..24 {
        let c = pb::slopesteer_client::SlopesteerClient::connect(format!("http://{addr}"))
            .await
            .unwrap();
        let mut c = c
            .max_decoding_message_size(64 << 20)
            .max_encoding_message_size(64 << 20);
        let (tx, rx) = tokio::sync::mpsc::channel(2);
        tx.send(pb::TraversabilityRequest {
            cells: pb_cells(CELLS, s),
            ..setup()
        })
        .await
        .unwrap();
        let r = tokio::time::timeout(
            Duration::from_secs(60),
            c.traversability_stream(tokio_stream::wrappers::ReceiverStream::new(rx)),
        )
        .await
        .expect("the stream answers within 60 s");
        match r {
            Ok(resp) => held.push((tx, resp, c)),
            Err(st) => assert_eq!(st.code(), tonic::Code::ResourceExhausted, "{st:?}"),
        }
    }
    // Let the admitted ones compute until their bounded buffers are full.
    tokio::time::sleep(Duration::from_secs(5)).await;
    let hwm_streams = server.status_kib("VmHWM:");
    // Now read one answer from each: verdicts from the one that holds the work budget, shed
    // answers (RESOURCE_EXHAUSTED) from the others.
    let (mut computing, mut shed) = (0, 0);
    for (_, resp, _) in held.iter_mut() {
        let m = tokio::time::timeout(Duration::from_secs(60), resp.get_mut().message())
            .await
            .expect("a first answer within 60 s");
        match m {
            Ok(Some(v)) => {
                assert_eq!(v.index, 0);
                computing += 1;
            }
            Ok(None) => panic!("a stream ended without an answer"),
            Err(st) => {
                assert_eq!(st.code(), tonic::Code::ResourceExhausted, "{st:?}");
                shed += 1;
            }
        }
    }
    let shed_streams = shed + (24 - held.len());
    assert!(computing >= 1, "no stream was served");
    assert!(shed_streams >= 1, "no stream was shed");
    drop(held);

    // 8 concurrent batches of 100 000 cells each (distinct bodies: no answer cache).
    let http = reqwest::Client::new();
    let jobs: Vec<_> = (0..8)
        .map(|j| {
            let http = http.clone();
            let url = format!("http://{addr}/v1/traversability");
            let body = json_batch(CELLS, 100 + j);
            tokio::spawn(async move {
                let r = http
                    .post(url)
                    .header("content-type", "application/json")
                    .body(body)
                    .timeout(Duration::from_secs(120))
                    .send()
                    .await
                    .expect("an answer within 120 s");
                let code = r.status().as_u16();
                let retry = r.headers().contains_key("retry-after");
                let body = r.bytes().await.expect("the whole body");
                (code, retry, body.len())
            })
        })
        .collect();
    let (mut ok, mut busy) = (0, 0);
    for j in jobs {
        let (code, retry, len) = j.await.unwrap();
        match code {
            200 => {
                assert!(len > CELLS * 50, "a whole answer: {len} bytes");
                ok += 1;
            }
            503 => {
                assert!(retry, "503 carries retry-after");
                busy += 1;
            }
            other => panic!("batch answered {other}"),
        }
    }
    assert!(ok >= 1 && busy >= 1, "{ok} served, {busy} shed");
    let hwm = server.status_kib("VmHWM:");
    assert!(
        hwm < CONTAINER_LIMIT_KIB,
        "peak RSS {} MiB (streams phase {} MiB) is over a 512 MiB container",
        hwm / 1024,
        hwm_streams / 1024
    );
    // And the server still answers an uncached solve.
    let r = http
        .post(format!("http://{addr}/v1/solve"))
        .header("content-type", "application/json")
        .body(include_str!("../examples/solve_request.json"))
        .timeout(Duration::from_secs(10))
        .send()
        .await
        .unwrap();
    assert_eq!(r.status(), 200);
    eprintln!(
        "streams: {computing} served, {shed_streams} shed; batches: {ok} served, {busy} shed; \
         peak RSS {} MiB (after streams {} MiB)",
        hwm / 1024,
        hwm_streams / 1024
    );
}

/// Issue 12 (RSS): `serve` turns transparent huge pages off for its process unless
/// `--transparent-huge-pages` is given (the kernel's own view, `THP_enabled` of
/// `/proc/PID/status`).
#[cfg(target_os = "linux")]
#[test]
fn serve_keeps_transparent_huge_pages_off_unless_asked() {
    let off = ServerProcess::start(&[]);
    assert_eq!(
        off.status_kib("THP_enabled:"),
        0,
        "huge pages left on by default"
    );
    let on = ServerProcess::start(&["--transparent-huge-pages"]);
    assert_eq!(
        on.status_kib("THP_enabled:"),
        1,
        "the flag did not keep them on"
    );
}

/// A TIFF header that claims a `rows × cols` float32 Deflate raster with 16 bytes of strip: what
/// a decompression bomb's header says (its strip never gets decoded here).
fn bomb_header(rows: u32, cols: u32) -> Vec<u8> {
    let mut t = b"II*\0".to_vec();
    t.extend_from_slice(&8u32.to_le_bytes());
    // (tag, type, value): type 3 SHORT, 4 LONG; one value each.
    let entries: [(u16, u16, u32); 10] = [
        (256, 4, cols),
        (257, 4, rows),
        (258, 3, 32),
        (259, 3, 8),
        (262, 3, 1),
        (273, 4, 8 + 2 + 10 * 12 + 4),
        (277, 3, 1),
        (278, 4, rows),
        (279, 4, 16),
        (339, 3, 3),
    ];
    t.extend_from_slice(&(entries.len() as u16).to_le_bytes());
    for (tag, ty, v) in entries {
        t.extend_from_slice(&tag.to_le_bytes());
        t.extend_from_slice(&ty.to_le_bytes());
        t.extend_from_slice(&1u32.to_le_bytes());
        if ty == 3 {
            t.extend_from_slice(&(v as u16).to_le_bytes());
            t.extend_from_slice(&[0, 0]);
        } else {
            t.extend_from_slice(&v.to_le_bytes());
        }
    }
    t.extend_from_slice(&0u32.to_le_bytes());
    t.extend_from_slice(&[0x78, 0x9c, 0x63, 0, 0, 0, 0, 1, 0, 0, 0, 0, 0, 0, 0, 0]);
    t
}

/// Terrain uploads are admitted from their headers (issue: decompression bombs): with a 384 MiB
/// target the terrain share is 192 MiB; an 8 000 × 8 000 float32 DEM (one bomb, then four at
/// once) and twelve 3 000 × 3 000 ones at once are each refused with 413 naming `dem` before a
/// sample is decoded, the server's peak RSS stays far below the target, and `/healthz`
/// answers within a second right after.
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn terrain_uploads_are_admitted_from_their_headers() {
    let server = ServerProcess::start(&["--memory-target-mib", "384"]);
    let url = format!("http://{}/v1/terrain/map", server.addr);
    let request = json!({ "vehicle": { "preset": "bv206_class" }, "soil": { "preset": "dry_sand" },
        "model": { "preset": "physical", "shear_law": "fjh" }, "directions": { "count": 4 },
        "motion": { "curvature_per_m": 0 } });
    let body = |rows: u32, cols: u32| {
        let b = "slopesteer-bomb-boundary";
        let mut v = format!("--{b}\r\nContent-Disposition: form-data; name=\"request\"\r\n\r\n{request}\r\n--{b}\r\nContent-Disposition: form-data; name=\"dem\"; filename=\"dem.tif\"\r\nContent-Type: image/tiff\r\n\r\n").into_bytes();
        v.extend_from_slice(&bomb_header(rows, cols));
        v.extend_from_slice(format!("\r\n--{b}--\r\n").as_bytes());
        (format!("multipart/form-data; boundary={b}"), v)
    };
    let client = reqwest::Client::builder()
        .timeout(Duration::from_secs(20))
        .build()
        .unwrap();
    for (rows, at_once) in [(8000, 1), (8000, 4), (3000, 12)] {
        let sends = (0..at_once).map(|_| {
            let (ct, b) = body(rows, rows);
            client.post(&url).header("content-type", ct).body(b).send()
        });
        let answers = futures::future::join_all(sends).await;
        for a in answers {
            let r = a.expect("an answer");
            // 413 for what can never fit, or 503 while the upload permits are taken.
            let status = r.status().as_u16();
            assert!(status == 413 || status == 503, "{rows}²: {status}");
            let e: Value = r.json().await.unwrap();
            if status == 413 {
                assert_eq!(e["violations"][0]["field"], "dem", "{e}");
            }
        }
        let t0 = std::time::Instant::now();
        let h = client
            .get(format!("http://{}/healthz", server.addr))
            .timeout(Duration::from_secs(1))
            .send()
            .await
            .expect("/healthz within 1 s");
        assert_eq!(h.status(), 200);
        assert!(t0.elapsed() < Duration::from_secs(1));
    }
    let peak = server.status_kib("VmHWM:");
    assert!(peak < 384 * 1024, "peak RSS {peak} kB");
}
