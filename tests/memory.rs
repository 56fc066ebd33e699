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
    let hwm_streams = server.peak_kib();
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
    let hwm = server.peak_kib();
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
        v.extend_from_slice(&common::bomb_header(rows, cols));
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
    let peak = server.peak_kib();
    assert!(peak < 384 * 1024, "peak RSS {peak} kB");
}

/// Polls `/healthz` every 100 ms until `stop`, each with a 1 s limit; the slowest answer (an
/// unanswered poll counts as 1 s or more) and the number of polls.
async fn health_poller(
    addr: String,
    stop: std::sync::Arc<std::sync::atomic::AtomicBool>,
) -> (Duration, usize) {
    let client = reqwest::Client::new();
    let (mut worst, mut polls) = (Duration::ZERO, 0);
    // Bounded: at most 10 minutes of polls.
    for _ in 0..6000 {
        if stop.load(std::sync::atomic::Ordering::SeqCst) {
            break;
        }
        let t0 = std::time::Instant::now();
        let ok = client
            .get(format!("http://{addr}/healthz"))
            .timeout(Duration::from_secs(1))
            .send()
            .await
            .is_ok_and(|r| r.status() == 200);
        let took = if ok {
            t0.elapsed()
        } else {
            t0.elapsed().max(Duration::from_secs(1))
        };
        worst = worst.max(took);
        polls += 1;
        tokio::time::sleep(Duration::from_millis(100)).await;
    }
    (worst, polls)
}

/// A flat DEM of `n × n` cells of 30 m as an uncompressed float32 GeoTIFF (what the server
/// really decodes, unlike the bomb's header).
fn flat_geotiff(n: usize) -> Vec<u8> {
    let grid = slopesteer::terrain::grid::Grid {
        rows: n,
        cols: n,
        cell_size: [30.0, 30.0],
        origin: [500_000.0, 4_000_000.0],
        crs: Some("EPSG:32633".into()),
        units: slopesteer::terrain::grid::Units::Metres,
        elevation: Vec::new(),
    };
    let band = vec![vec![100.0f32; n * n]];
    slopesteer::terrain::geotiff_out::encode(
        &grid,
        slopesteer::terrain::geotiff_out::Bands::F32(&band),
        None,
    )
    .expect("encodes")
}

/// Terrain uploads at the default memory target (1024 MiB): one decompression bomb (a header
/// of 8 000 × 8 000 float32), four at once, twelve real 3 000 × 3 000 float32 GeoTIFFs at once
/// (36 MB each, one direction: about 860 MB each decoded, more than the 512 MiB terrain share)
/// and four 1 500 × 1 500 ones with four directions (about 290 MB each: decoded and mapped). Every request gets a clear answer (200, 4xx, 503 with `retry-after`, or 504 at
/// the deadline), the peak RSS of each case (VmHWM, reset between cases) stays under the
/// target, and `/healthz` answers within 1 s throughout.
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn terrain_uploads_stay_under_the_default_memory_target() {
    let server = ServerProcess::start(&["--memory-target-mib", "1024"]);
    let url = format!("http://{}/v1/terrain/map", server.addr);
    let stop = std::sync::Arc::new(std::sync::atomic::AtomicBool::new(false));
    let poller = tokio::spawn(health_poller(server.addr.clone(), stop.clone()));
    let bomb = common::bomb_header(8000, 8000);
    let big = flat_geotiff(3000);
    let fits = flat_geotiff(1500);
    let client = reqwest::Client::builder()
        .timeout(Duration::from_secs(60))
        .build()
        .unwrap();
    for (name, tiff, directions, at_once) in [
        ("one bomb", &bomb, 4, 1),
        ("four bombs", &bomb, 4, 4),
        ("twelve 3000² DEMs", &big, 1, 12),
        ("four 1500² DEMs", &fits, 4, 4),
    ] {
        server.reset_peak();
        let request = json!({ "vehicle": { "preset": "bv206_class" }, "soil": { "preset": "dry_sand" },
            "model": { "preset": "physical", "shear_law": "fjh" },
            "directions": { "count": directions }, "motion": { "curvature_per_m": 0 } });
        let b = "slopesteer-upload-boundary";
        let mut body = format!("--{b}\r\nContent-Disposition: form-data; name=\"request\"\r\n\r\n{request}\r\n--{b}\r\nContent-Disposition: form-data; name=\"dem\"; filename=\"dem.tif\"\r\nContent-Type: image/tiff\r\n\r\n").into_bytes();
        body.extend_from_slice(tiff);
        body.extend_from_slice(format!("\r\n--{b}--\r\n").as_bytes());
        let body = axum::body::Bytes::from(body);
        let sends = (0..at_once).map(|_| {
            client
                .post(&url)
                .header("accept", "image/tiff")
                .header("content-type", format!("multipart/form-data; boundary={b}"))
                .body(body.clone())
                .send()
        });
        let mut seen = std::collections::BTreeMap::new();
        for a in futures::future::join_all(sends).await {
            let r = a.expect("an answer");
            let status = r.status().as_u16();
            assert!(
                [200, 413, 503, 504].contains(&status),
                "{name}: {status} {:?}",
                r.text().await
            );
            if status == 503 {
                assert!(r.headers().contains_key("retry-after"), "{name}");
            }
            if status == 413 {
                let e: Value = r.json().await.unwrap();
                assert_eq!(e["violations"][0]["field"], "dem", "{name}: {e}");
            }
            *seen.entry(status).or_insert(0) += 1;
        }
        let peak = server.peak_kib();
        eprintln!("{name}: answers {seen:?}, peak RSS {} MiB", peak >> 10);
        assert!(peak < 1024 * 1024, "{name}: peak RSS {peak} kB");
        if name != "four 1500² DEMs" {
            // More than the terrain share (512 MiB) each: refused from the header (413), or
            // before the upload is read while four others are (503).
            assert!(seen.get(&413).is_some_and(|n| *n >= 1), "{name}: {seen:?}");
            assert_eq!(
                seen.get(&413).unwrap_or(&0) + seen.get(&503).unwrap_or(&0),
                at_once,
                "{name}: {seen:?}"
            );
        } else {
            // About 290 MB each: decoded and mapped (or 504 at the deadline) a few at a time.
            assert!(
                seen.get(&200).or(seen.get(&504)).is_some(),
                "{name}: {seen:?}"
            );
        }
    }
    stop.store(true, std::sync::atomic::Ordering::SeqCst);
    let (worst, polls) = poller.await.unwrap();
    assert!(polls > 5, "{polls} polls");
    assert!(worst < Duration::from_secs(1), "/healthz took {worst:?}");
}

/// Streamed sweeps take the work budget as batches do: with a budget of 40 000 points, 200
/// gRPC sweeps of 10 000 points that are never read are four accepted and the rest refused with
/// RESOURCE_EXHAUSTED; the accepted ones end shortly after their deadline (2 s) plus the slow
/// reader grace (5 s), their last item `DEADLINE_EXCEEDED`, and then free the budget; the peak
/// RSS stays under the 384 MiB target.
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn unread_grpc_sweeps_take_the_work_budget() {
    let server = ServerProcess::start(&[
        "--memory-target-mib",
        "384",
        "--max-inflight-cells",
        "40000",
        "--request-timeout-ms",
        "2000",
    ]);
    let mut c = pb::slopesteer_client::SlopesteerClient::connect(format!("http://{}", server.addr))
        .await
        .unwrap();
    let sweep = |salt: usize| {
        pb::SweepRequest::of(
            slopesteer::api::grpc::preset_request(
                "bv206_class",
                "dry_sand",
                "paper",
                10.0 + 1e-3 * salt as f64,
                0.0,
                20.0,
            ),
            pb::SweepSpec {
                parameter: "heading_deg".into(),
                from: Some(0.0),
                to: Some(359.964),
                step: Some(0.036),
                ..Default::default()
            },
        )
    };
    let (mut open, mut refused) = (Vec::new(), 0);
    for k in 0..200 {
        match c.sweep(sweep(k)).await {
            Ok(s) => open.push(s.into_inner()),
            Err(e) => {
                assert_eq!(e.code(), tonic::Code::ResourceExhausted, "{e:?}");
                refused += 1;
            }
        }
    }
    assert_eq!((open.len(), refused), (4, 196));
    let peak = server.peak_kib();
    assert!(peak < 384 * 1024, "peak RSS {peak} kB");
    // Past the deadline and the grace, the unread sweeps have ended and freed the budget.
    tokio::time::sleep(Duration::from_secs(9)).await;
    let mut again = c
        .sweep(sweep(1000))
        .await
        .expect("budget freed")
        .into_inner();
    let mut last = None;
    let mut items = 0;
    let first = &mut open[0];
    // Bounded: 10 000 points at most.
    for _ in 0..10_001 {
        match tokio::time::timeout(Duration::from_secs(10), first.message())
            .await
            .expect("the stream answers")
        {
            Ok(Some(_)) => items += 1,
            Ok(None) => break,
            Err(e) => {
                last = Some(e.code());
                break;
            }
        }
    }
    assert!(items < 10_000, "{items} points of an unread sweep");
    assert_eq!(last, Some(tonic::Code::DeadlineExceeded));
    // The new sweep is answered (here read at once: its points or its deadline).
    let got = tokio::time::timeout(Duration::from_secs(10), again.message())
        .await
        .expect("answers");
    assert!(
        got.is_ok() || got.as_ref().unwrap_err().code() == tonic::Code::DeadlineExceeded,
        "{got:?}"
    );
}
