//! Black-box tests of traversability, envelope and cost layer on the running service: real
//! HTTP and gRPC clients (unary and bidirectional streams) against the real server.

mod common;

use common::server::{grpc, post, spawn, url};
use serde_json::{Value, json};
use slopesteer::pb;
use slopesteer::wire::costgrid::read_costgrid_binary;
use tonic_types::StatusExt;

fn setup() -> Value {
    json!({
        "vehicle": { "preset": "bv206_class" },
        "terrain": { "soil": { "preset": "dry_sand" } },
        "model": { "preset": "paper" },
    })
}

fn cells() -> Vec<Value> {
    let mut out = Vec::new();
    for s in [0.0, 10.0, 24.0, 30.0] {
        for h in [0.0, 60.0, 90.0, 200.0] {
            out.push(json!({ "slope_deg": s, "heading_deg": h, "articulation_deg": 20 }));
        }
    }
    out.push(json!({ "slope_deg": 10, "heading_deg": 90, "articulation_deg": 40 }));
    out.push(json!({ "slope_deg": 10, "heading_deg": 90, "radius_m": 9, "turn": "right" }));
    out
}

fn with(mut base: Value, key: &str, v: Value) -> Value {
    base[key] = v;
    base
}

fn pb_setup() -> pb::TraversabilityRequest {
    let r =
        slopesteer::api::grpc::preset_request("bv206_class", "dry_sand", "paper", 0.0, 0.0, 20.0);
    pb::TraversabilityRequest {
        vehicle: r.vehicle,
        terrain: Some(pb::Terrain {
            slope_deg: None,
            soil: r.terrain.and_then(|t| t.soil),
        }),
        model: r.model,
        cells: Vec::new(),
        soil_uncertainty: None,
        invalid_cells: 0,
    }
}

fn pb_cell(c: &Value) -> pb::Cell {
    pb::Cell {
        slope_deg: c["slope_deg"].as_f64(),
        heading_deg: c["heading_deg"].as_f64(),
        articulation_deg: c["articulation_deg"].as_f64(),
        radius_m: c["radius_m"].as_f64(),
        curvature_per_m: c["curvature_per_m"].as_f64(),
        speed_m_per_s: None,
        acceleration_m_per_s2: None,
        turn: if c["turn"] == "right" { 2 } else { 0 },
    }
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn batch_cells_equal_single_solves_on_both_transports() {
    let s = spawn(|_| {}).await;
    let cells = cells();
    let r = post(
        &s,
        "/v1/traversability",
        &with(setup(), "cells", json!(cells)),
    )
    .await;
    assert_eq!(r.status(), 200);
    let batch: Value = r.json().await.unwrap();
    let out = batch["cells"].as_array().unwrap();
    assert_eq!(out.len(), cells.len());
    let mut factors = std::collections::BTreeSet::new();
    for (i, (c, v)) in cells.iter().zip(out).enumerate() {
        assert_eq!(v["index"], i);
        let mut req = setup();
        req["terrain"]["slope_deg"] = c["slope_deg"].clone();
        let mut op = c.clone();
        op.as_object_mut().unwrap().remove("slope_deg");
        req["operating_point"] = op;
        let r = post(&s, "/v1/solve", &req).await;
        // The batch filled the cache that single solves use.
        assert_eq!(r.headers()["x-cache"], "hit", "cell {i}");
        let single: Value = r.json().await.unwrap();
        assert_eq!(v["status"], single["status"], "cell {i}");
        assert_eq!(v["feasible"], single["feasible"]);
        assert_eq!(v["margins"], single["margins"]);
        assert_eq!(
            v["steering_pressure_pa"],
            single["vehicle"]["steering_pressure_pa"]
        );
        assert_eq!(
            v["total_tractive_force_n"],
            single["vehicle"]["total_tractive_force_n"]
        );
        let lf = if single["feasible"] == true {
            json!("none")
        } else {
            single["status"].clone()
        };
        assert_eq!(v["limiting_factor"], lf);
        factors.insert(v["limiting_factor"].as_str().unwrap().to_string());
    }
    assert!(factors.len() >= 3, "{factors:?}");

    // gRPC unary: the same numbers.
    let mut c = grpc(&s).await;
    let mut req = pb_setup();
    req.cells = cells.iter().map(pb_cell).collect();
    let g = c.traversability(req).await.unwrap().into_inner();
    assert_eq!(g.cells.len(), out.len());
    for (p, v) in g.cells.iter().zip(out) {
        assert_eq!(p.status, v["status"].as_str().unwrap());
        assert_eq!(p.limiting_factor, v["limiting_factor"].as_str().unwrap());
        assert_eq!(
            p.total_tractive_force_n,
            v["total_tractive_force_n"].as_f64()
        );
        assert_eq!(
            p.margins.as_ref().unwrap().min_load_ratio,
            v["margins"]["min_load_ratio"].as_f64()
        );
    }

    // NDJSON: one line per cell, in order.
    let r = reqwest::Client::new()
        .post(url(&s, "/v1/traversability"))
        .header("accept", "application/x-ndjson")
        .json(&with(setup(), "cells", json!(cells)))
        .send()
        .await
        .unwrap();
    assert_eq!(r.headers()["content-type"], "application/x-ndjson");
    let text = r.text().await.unwrap();
    let lines: Vec<Value> = text
        .lines()
        .map(|l| serde_json::from_str(l).unwrap())
        .collect();
    assert_eq!(lines.len(), cells.len());
    for (i, (l, v)) in lines.iter().zip(out).enumerate() {
        assert_eq!(l["index"], i);
        assert_eq!(l, v);
    }
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn the_bidirectional_stream_answers_cells_as_they_come() {
    let s = spawn(|_| {}).await;
    let mut c = grpc(&s).await;
    let cells = cells();
    let unary = {
        let mut req = pb_setup();
        req.cells = cells.iter().map(pb_cell).collect();
        c.traversability(req).await.unwrap().into_inner().cells
    };
    // EquilibriumSystem with the first cells, then two messages of cells only.
    let mut first = pb_setup();
    first.cells = cells[..5].iter().map(pb_cell).collect();
    let msgs = vec![
        first,
        pb::TraversabilityRequest {
            cells: cells[5..11].iter().map(pb_cell).collect(),
            ..Default::default()
        },
        pb::TraversabilityRequest {
            cells: cells[11..].iter().map(pb_cell).collect(),
            ..Default::default()
        },
    ];
    let mut stream = c
        .traversability_stream(tokio_stream::iter(msgs))
        .await
        .unwrap()
        .into_inner();
    let mut got = Vec::new();
    while let Some(v) = stream.message().await.unwrap() {
        got.push(v);
    }
    assert_eq!(got, unary);
    assert!(got.iter().enumerate().all(|(i, v)| v.index as usize == i));

    // A setup in a later message is refused with a field violation.
    let msgs = vec![pb_setup(), pb_setup()];
    let mut stream = c
        .traversability_stream(tokio_stream::iter(msgs))
        .await
        .unwrap()
        .into_inner();
    let err = loop {
        match stream.message().await {
            Ok(Some(_)) => continue,
            Ok(None) => panic!("stream ended without the error"),
            Err(e) => break e,
        }
    };
    assert_eq!(err.code(), tonic::Code::InvalidArgument);
    assert_eq!(
        err.get_details_bad_request().unwrap().field_violations[0].field,
        "vehicle"
    );
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn uncertain_soil_probabilities_on_the_wire() {
    let s = spawn(|_| {}).await;
    let mut req = with(
        setup(),
        "cells",
        json!([
            { "slope_deg": 10, "heading_deg": 60, "articulation_deg": 20 },
            { "slope_deg": 20, "heading_deg": 0, "articulation_deg": 20 },
        ]),
    );
    req["soil_uncertainty"] = json!({ "samples": 64, "seed": 3,
        "parameters": { "track_friction_coefficient": { "min": 0.3, "max": 0.7 } } });
    let a: Value = post(&s, "/v1/traversability", &req)
        .await
        .json()
        .await
        .unwrap();
    let b: Value = post(&s, "/v1/traversability", &req)
        .await
        .json()
        .await
        .unwrap();
    assert_eq!(a, b, "same seed, same answer");
    let p1 = a["cells"][1]["probability_feasible"].as_f64().unwrap();
    assert!(p1 > 0.7 && p1 < 0.95, "{p1}");
    assert_eq!(a["cells"][1]["samples"], 64);
    let total: u64 = a["cells"][1]["sample_statuses"]
        .as_object()
        .unwrap()
        .values()
        .map(|v| v.as_u64().unwrap())
        .sum();
    assert_eq!(total, 64);
    // Too many solves for the limit: named field.
    let s2 = spawn(|c| c.max_batch_cells = 100).await;
    let r = post(&s2, "/v1/traversability", &req).await;
    assert_eq!(r.status(), 400);
    let e: Value = r.json().await.unwrap();
    assert_eq!(e["violations"][0]["field"], "soil_uncertainty.samples");
    // gRPC: the same probability.
    let mut c = grpc(&s).await;
    let mut g = pb_setup();
    g.cells = req["cells"]
        .as_array()
        .unwrap()
        .iter()
        .map(pb_cell)
        .collect();
    g.soil_uncertainty = Some(pb::SoilUncertainty {
        method: 0,
        samples: 64,
        seed: 3,
        parameters: [(
            "track_friction_coefficient".to_string(),
            pb::Distribution {
                min: Some(0.3),
                max: Some(0.7),
                mean: None,
                sd: None,
            },
        )]
        .into(),
    });
    let r = c.traversability(g).await.unwrap().into_inner();
    assert_eq!(r.cells[1].probability_feasible, Some(p1));
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn envelope_and_cost_layer_agree_across_transports() {
    let s = spawn(|_| {}).await;
    let env_req = with(
        with(setup(), "articulation_deg", json!(20)),
        "headings",
        json!({ "from": 0, "to": 350, "step": 10 }),
    );
    let r = post(&s, "/v1/envelope", &env_req).await;
    assert_eq!(r.status(), 200);
    let env: Value = r.json().await.unwrap();
    let pts = env["points"].as_array().unwrap();
    assert_eq!(pts.len(), 36);
    for p in pts {
        let m = p["max_slope_deg"].as_f64().unwrap();
        assert!(m > 10.0 && m <= 0.5f64.atan().to_degrees() + 1e-9, "{p}");
        assert_ne!(p["limiting_factor"], "none");
    }
    let mut c = grpc(&s).await;
    let base = pb_setup();
    let g = c
        .envelope(pb::EnvelopeRequest {
            vehicle: base.vehicle.clone(),
            terrain: base.terrain.clone(),
            model: base.model.clone(),
            articulation_deg: Some(20.0),
            headings: Some(pb::Grid {
                from: 0.0,
                to: 350.0,
                step: 10.0,
            }),
            ..Default::default()
        })
        .await
        .unwrap()
        .into_inner();
    assert_eq!(g.quantity, "max_slope");
    for (a, b) in g.points.iter().zip(pts) {
        // Present at every heading, 0 included.
        assert_eq!(a.heading_deg, b["heading_deg"].as_f64());
        assert!(a.heading_deg.is_some());
        assert_eq!(a.max_slope_deg, b["max_slope_deg"].as_f64());
        assert_eq!(a.limiting_factor, b["limiting_factor"].as_str().unwrap());
    }
    assert_eq!(g.points[0].heading_deg, Some(0.0));

    // Minimum radius on a 10° slope.
    let mut rr = with(setup(), "quantity", json!("min_radius"));
    rr["terrain"]["slope_deg"] = json!(10);
    rr["headings"] = json!({ "from": 0, "to": 180, "step": 90 });
    let r: Value = post(&s, "/v1/envelope", &rr).await.json().await.unwrap();
    for p in r["points"].as_array().unwrap() {
        let rmin = p["min_radius_m"].as_f64().unwrap();
        // Kinematic radius at β_max = 35°: 5.71 m; understeer makes it larger.
        assert!(rmin > 5.71 && rmin < 12.0, "{p}");
        assert_eq!(p["limiting_factor"], "steer_angle_limit");
    }

    // Cost layer: JSON, binary and gRPC carry the same grid.
    let cm = with(
        with(
            with(setup(), "articulation_deg", json!(20)),
            "headings",
            json!({ "from": 0, "to": 270, "step": 90 }),
        ),
        "slopes",
        json!({ "from": 0, "to": 30, "step": 5 }),
    );
    let js: Value = post(&s, "/v1/costmap", &cm).await.json().await.unwrap();
    let cells = js["cells"].as_array().unwrap();
    assert_eq!(cells.len(), 4 * 7);
    let bin = reqwest::Client::new()
        .post(url(&s, "/v1/costmap"))
        .header("accept", "application/octet-stream")
        .json(&cm)
        .send()
        .await
        .unwrap()
        .bytes()
        .await
        .unwrap();
    let (header, costs) = read_costgrid_binary(&bin).unwrap();
    assert_eq!(
        (header["rows"].as_u64(), header["cols"].as_u64()),
        (Some(4), Some(7))
    );
    for (c, j) in costs.iter().zip(cells) {
        match j["cost"].as_f64() {
            Some(x) => assert_eq!(*c, x as f32),
            None => {
                assert!(c.is_nan());
                assert_eq!(j["feasible"], false);
            }
        }
    }
    assert!(costs[6].is_nan(), "30° > atan 0.5 is lethal");
    let gl = c
        .cost_layer(pb::CostLayerRequest {
            vehicle: base.vehicle,
            terrain: base.terrain,
            model: base.model,
            articulation_deg: Some(20.0),
            headings: Some(pb::Grid {
                from: 0.0,
                to: 270.0,
                step: 90.0,
            }),
            slopes: Some(pb::Grid {
                from: 0.0,
                to: 30.0,
                step: 5.0,
            }),
            ..Default::default()
        })
        .await
        .unwrap()
        .into_inner();
    assert_eq!(gl.costs.len(), costs.len());
    for (a, b) in gl.costs.iter().zip(&costs) {
        assert!(a == b || (a.is_nan() && b.is_nan()));
    }
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn batch_limits_and_bad_cells_are_clear_errors() {
    let s = spawn(|c| c.max_batch_cells = 5).await;
    let six = json!(vec![
        json!({ "slope_deg": 5, "heading_deg": 0, "articulation_deg": 20 });
        6
    ]);
    let r = post(&s, "/v1/traversability", &with(setup(), "cells", six)).await;
    assert_eq!(r.status(), 400);
    let e: Value = r.json().await.unwrap();
    assert_eq!(e["violations"][0]["field"], "cells");
    let bad = json!([{ "slope_deg": 5, "heading_deg": 0, "articulation_deg": 20 },
                     { "slope_deg": 65, "heading_deg": 0, "articulation_deg": 20 }]);
    let e: Value = post(
        &s,
        "/v1/traversability",
        &with(setup(), "cells", bad.clone()),
    )
    .await
    .json()
    .await
    .unwrap();
    assert_eq!(e["violations"][0]["field"], "cells[1].slope_deg");
    let mut c = grpc(&s).await;
    let mut req = pb_setup();
    req.cells = bad.as_array().unwrap().iter().map(pb_cell).collect();
    let st = c.traversability(req).await.unwrap_err();
    assert_eq!(st.code(), tonic::Code::InvalidArgument);
    assert_eq!(
        st.get_details_bad_request().unwrap().field_violations[0].field,
        "cells[1].slope_deg"
    );
    // Envelope: an unknown quantity names its field.
    let e: Value = post(
        &s,
        "/v1/envelope",
        &with(
            with(setup(), "articulation_deg", json!(20)),
            "quantity",
            json!("max_speed"),
        ),
    )
    .await
    .json()
    .await
    .unwrap();
    assert_eq!(e["violations"][0]["field"], "quantity");
}

/// `"invalid_cells": "report"`: a batch with invalid cells answers every cell in
/// order, each invalid one `{ status: invalid, violations }` naming its own field and the valid
/// ones exactly as a batch of the valid cells alone answers them (indices and warm-start cells
/// in the request's numbering); NDJSON, gRPC unary and the gRPC stream say the same; the default
/// (`reject`) stays a 400 naming the first bad cell; an unknown mode is a 400 naming
/// `invalid_cells`.
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn invalid_cells_are_reported_and_the_rest_solved() {
    let s = spawn(|_| {}).await;
    let mut cells = cells();
    let valid = cells.clone();
    // Invalid: slope 75° at 1, no steer input at 4, an unknown field at the very end.
    cells.insert(
        1,
        json!({ "slope_deg": 75, "heading_deg": 0, "articulation_deg": 20 }),
    );
    cells.insert(4, json!({ "slope_deg": 5, "heading_deg": 0 }));
    cells.push(json!({ "slope_deg": 5, "heading_deg": 0, "articulation_deg": 20, "speed": 1 }));
    let bad = [
        (1, "cells[1].slope_deg"),
        (4, "cells[4]"),
        (cells.len() - 1, "cells[20].speed"),
    ];
    assert_eq!(cells.len(), 21);
    let reject = post(
        &s,
        "/v1/traversability",
        &with(setup(), "cells", json!(cells)),
    )
    .await;
    assert_eq!(reject.status(), 400);
    let e: Value = reject.json().await.unwrap();
    assert_eq!(e["violations"][0]["field"], "cells[1].slope_deg");
    let r = post(
        &s,
        "/v1/traversability",
        &with(
            with(setup(), "cells", json!(cells)),
            "invalid_cells",
            json!("bogus"),
        ),
    )
    .await;
    assert_eq!(r.status(), 400);
    let e: Value = r.json().await.unwrap();
    assert_eq!(e["violations"][0]["field"], "invalid_cells");

    let report = with(
        with(setup(), "cells", json!(cells)),
        "invalid_cells",
        json!("report"),
    );
    let r = post(&s, "/v1/traversability", &report).await;
    assert_eq!(r.status(), 200);
    let got: Value = r.json().await.unwrap();
    let got = got["cells"].as_array().unwrap().clone();
    let alone: Value = post(
        &s,
        "/v1/traversability",
        &with(setup(), "cells", json!(valid)),
    )
    .await
    .json()
    .await
    .unwrap();
    let alone = alone["cells"].as_array().unwrap();
    assert_eq!(got.len(), cells.len());
    let mut k = 0;
    for (i, c) in got.iter().enumerate() {
        assert_eq!(c["index"], i);
        if let Some((_, field)) = bad.iter().find(|(j, _)| *j == i) {
            assert_eq!(c["status"], "invalid", "cell {i}");
            assert_eq!(c["feasible"], false);
            assert_eq!(c["violations"][0]["field"], *field, "cell {i}");
            assert!(c["violations"][0]["reason"].as_str().unwrap().len() > 3);
            continue;
        }
        // The valid cell's answer, renumbered.
        let mut want = alone[k].clone();
        want["index"] = json!(i);
        assert_eq!(c, &want, "cell {i} (valid cell {k})");
        k += 1;
    }
    assert_eq!(k, valid.len());

    // NDJSON: the same lines.
    let text = reqwest::Client::new()
        .post(url(&s, "/v1/traversability"))
        .header("accept", "application/x-ndjson")
        .json(&report)
        .send()
        .await
        .unwrap()
        .text()
        .await
        .unwrap();
    let lines: Vec<Value> = text
        .lines()
        .map(|l| serde_json::from_str(l).unwrap())
        .collect();
    assert_eq!(lines, got);

    // gRPC: unary and the stream (cells over three messages).
    let mut c = grpc(&s).await;
    let pb_cells: Vec<pb::Cell> = cells
        .iter()
        .map(|c| {
            let mut p = pb_cell(c);
            if c.get("speed").is_some() {
                p.speed_m_per_s = Some(50.0); // the gRPC form of a bad cell: out of range
            }
            p
        })
        .collect();
    let mut req = pb_setup();
    req.invalid_cells = pb::InvalidCells::Report as i32;
    req.cells = pb_cells.clone();
    let unary = c
        .traversability(req.clone())
        .await
        .unwrap()
        .into_inner()
        .cells;
    assert_eq!(unary.len(), cells.len());
    for (i, v) in unary.iter().enumerate() {
        assert_eq!(v.index as usize, i);
        assert_eq!(v.status, got[i]["status"].as_str().unwrap(), "cell {i}");
        match bad.iter().find(|(j, _)| *j == i) {
            Some((j, field)) if *j != cells.len() - 1 => assert_eq!(v.violations[0].field, *field),
            Some(_) => assert_eq!(v.violations[0].field, "cells[20].speed_m_per_s"),
            None => {
                assert!(v.violations.is_empty());
                assert_eq!(
                    v.traction_effort,
                    got[i]["traction_effort"].as_f64(),
                    "cell {i}"
                );
            }
        }
    }
    let mut first = pb_setup();
    first.invalid_cells = pb::InvalidCells::Report as i32;
    first.cells = pb_cells[..3].to_vec();
    let msgs = vec![
        first,
        pb::TraversabilityRequest {
            cells: pb_cells[3..11].to_vec(),
            ..Default::default()
        },
        pb::TraversabilityRequest {
            cells: pb_cells[11..].to_vec(),
            ..Default::default()
        },
    ];
    let mut stream = c
        .traversability_stream(tokio_stream::iter(msgs))
        .await
        .unwrap()
        .into_inner();
    let mut streamed = Vec::new();
    for _ in 0..1000 {
        match stream.message().await.unwrap() {
            Some(v) => streamed.push(v),
            None => break,
        }
    }
    assert_eq!(streamed, unary);

    // Every cell invalid: every cell reported.
    let all_bad = vec![json!({ "slope_deg": 80, "heading_deg": 0, "articulation_deg": 20 }); 3];
    let r = post(
        &s,
        "/v1/traversability",
        &with(
            with(setup(), "cells", json!(all_bad)),
            "invalid_cells",
            json!("report"),
        ),
    )
    .await;
    assert_eq!(r.status(), 200);
    let v: Value = r.json().await.unwrap();
    let statuses: Vec<&str> = v["cells"]
        .as_array()
        .unwrap()
        .iter()
        .map(|c| c["status"].as_str().unwrap())
        .collect();
    assert_eq!(statuses, ["invalid"; 3]);
}

/// A cost layer at the smallest positive articulation a JSON number holds (5e-324°, kept
/// positive in radians): some iterates of its near-straight turns give a track a curvature just
/// below zero, which once took the straight-travel friction (a debug assertion, 500) instead
/// of the integral. Every cell is answered.
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_cost_layer_at_the_smallest_articulation_is_answered() {
    let s = spawn(|_| {}).await;
    let body = json!({
        "model": { "compaction": true, "bulldozing": false, "joint_load_transfer": false,
                   "shear_law": "fjh", "centripetal": false, "closure": "diff",
                   "azimuth_mode": "paper" },
        "articulation_deg": 5e-324, "cost": "traction_effort",
        "terrain": { "soil": { "preset": "heavy_clay_40", "rigid": false } },
        "vehicle": { "preset": "bv206_class" }
    });
    let r = post(&s, "/v1/costmap", &body).await;
    assert_eq!(r.status(), 200, "{:?}", r.text().await);
}
