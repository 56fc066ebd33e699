//! `curvature_per_m` on the wire (terrain §1): solve, sweeps, traversability cells and
//! envelopes over real HTTP and gRPC against the running server.

mod common;

use common::server::{grpc, post, spawn};
use serde_json::{Value, json};
use slopesteer::pb;
use tonic_types::StatusExt;

fn straight(slope: f64, heading: f64, law: &str) -> Value {
    json!({
        "vehicle": { "preset": "bv206_class" },
        "terrain": { "slope_deg": slope, "soil": { "preset": "dry_sand" } },
        "operating_point": { "heading_deg": heading, "curvature_per_m": 0 },
        "model": { "preset": "physical", "shear_law": law }
    })
}

fn pb_straight(slope: f64, heading: f64) -> pb::SolveRequest {
    let mut r = slopesteer::api::grpc::preset_request(
        "bv206_class",
        "dry_sand",
        "physical",
        slope,
        heading,
        20.0,
    );
    let op = r.operating_point.as_mut().unwrap();
    op.articulation_deg = None;
    op.curvature_per_m = Some(0.0);
    r.model.as_mut().unwrap().shear_law = pb::ShearLaw::Fjh as i32;
    r
}

/// Straight travel answers over HTTP and gRPC with the same numbers; the response gives
/// `curvature_per_m` and no radius, no IC offsets and no resisting moments.
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn straight_travel_over_both_transports() {
    let s = spawn(|_| {}).await;
    let mut c = grpc(&s).await;
    for (slope, heading) in [(15.0, 90.0), (0.0, 0.0), (20.0, 225.0)] {
        let h: Value = post(&s, "/v1/solve", &straight(slope, heading, "fjh"))
            .await
            .json()
            .await
            .unwrap();
        assert_eq!(h["status"], "ok", "{h}");
        let v = &h["vehicle"];
        assert_eq!(v["curvature_per_m"], 0.0);
        assert!(v.get("radius_m").is_none() && v.get("rear_radius_m").is_none());
        assert!(v["steering_moment_n_m"].is_f64());
        for t in h["tracks"].as_array().unwrap() {
            assert!(t.get("ic_lateral_offset_m").is_none());
            assert!(t.get("resisting_moment_n_m").is_none());
            assert!(t["tractive_force_n"].is_f64());
        }
        assert!(h["units"][0]["side_slip_deg"].is_f64());
        // Uphill and level the tracks pull (slip > 0); they pull the motion resistances at least.
        if heading < 90.0 {
            assert!(v["total_tractive_force_n"].as_f64().unwrap() > 0.0, "{h}");
        }
        assert!(h["margins"].get("lateral_reserve_m").is_none());
        let g = c
            .solve(pb_straight(slope, heading))
            .await
            .unwrap()
            .into_inner();
        assert_eq!(g.status, "ok");
        let gv = g.vehicle.unwrap();
        assert_eq!(gv.curvature_per_m, Some(0.0));
        assert_eq!(gv.radius_m, None);
        assert_eq!(v["steering_moment_n_m"].as_f64(), gv.steering_moment_n_m);
        for (i, t) in g.tracks.iter().enumerate() {
            assert_eq!(
                h["tracks"][i]["tractive_force_n"].as_f64(),
                t.tractive_force_n
            );
            assert_eq!(
                h["tracks"][i]["lateral_force_n"].as_f64(),
                t.lateral_force_n
            );
            assert_eq!(t.resisting_moment_n_m, None);
        }
    }
}

/// A radius and its curvature give the same answer; the answer states both.
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn radius_and_curvature_agree() {
    let s = spawn(|_| {}).await;
    let mut by_radius = straight(10.0, 60.0, "coulomb");
    by_radius["operating_point"] = json!({ "heading_deg": 60, "radius_m": 40 });
    let mut by_curvature = by_radius.clone();
    by_curvature["operating_point"] = json!({ "heading_deg": 60, "curvature_per_m": 0.025 });
    let a: Value = post(&s, "/v1/solve", &by_radius)
        .await
        .json()
        .await
        .unwrap();
    let b: Value = post(&s, "/v1/solve", &by_curvature)
        .await
        .json()
        .await
        .unwrap();
    assert_eq!(a["status"], "ok");
    assert_eq!(a["status"], b["status"]);
    assert!((b["vehicle"]["radius_m"].as_f64().unwrap() - 40.0).abs() < 1e-9);
    assert!((a["vehicle"]["curvature_per_m"].as_f64().unwrap() - 0.025).abs() < 1e-15);
    for key in [
        "steering_moment_n_m",
        "articulation_deg",
        "total_tractive_force_n",
    ] {
        let (x, y) = (
            a["vehicle"][key].as_f64().unwrap(),
            b["vehicle"][key].as_f64().unwrap(),
        );
        assert!(
            (x - y).abs() <= 1e-7 * x.abs().max(1.0),
            "{key}: {x} vs {y}"
        );
    }
}

/// COULOMB straight travel is a 400 / INVALID_ARGUMENT naming `model.shear_law`; two steer
/// inputs name `operating_point`; a negative curvature names its field with the range.
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn straight_travel_errors_name_the_field() {
    let s = spawn(|_| {}).await;
    let r = post(&s, "/v1/solve", &straight(10.0, 90.0, "coulomb")).await;
    assert_eq!(r.status(), 400);
    let e: Value = r.json().await.unwrap();
    assert_eq!(e["violations"][0]["field"], "model.shear_law", "{e}");
    assert!(
        e["violations"][0]["reason"]
            .as_str()
            .unwrap()
            .contains("fjh"),
        "{e}"
    );
    let mut two = straight(10.0, 90.0, "fjh");
    two["operating_point"]["radius_m"] = json!(30);
    let e: Value = post(&s, "/v1/solve", &two).await.json().await.unwrap();
    assert_eq!(e["violations"][0]["field"], "operating_point", "{e}");
    let mut neg = straight(10.0, 90.0, "fjh");
    neg["operating_point"]["curvature_per_m"] = json!(-0.01);
    let e: Value = post(&s, "/v1/solve", &neg).await.json().await.unwrap();
    assert_eq!(
        e["violations"][0]["field"], "operating_point.curvature_per_m",
        "{e}"
    );
    assert!(
        e["violations"][0]["reason"]
            .as_str()
            .unwrap()
            .contains("[0, 10]"),
        "{e}"
    );

    let mut c = grpc(&s).await;
    let mut req = pb_straight(10.0, 90.0);
    req.model.as_mut().unwrap().shear_law = pb::ShearLaw::Coulomb as i32;
    let st = c.solve(req).await.unwrap_err();
    assert_eq!(st.code(), tonic::Code::InvalidArgument);
    let br = st.get_details_bad_request().expect("BadRequest details");
    assert_eq!(br.field_violations[0].field, "model.shear_law");
}

/// `curvature_per_m` is a sweep parameter: from straight travel to R = 25 m, point by point
/// equal to the single solves.
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn curvature_sweeps_from_straight_travel() {
    let s = spawn(|_| {}).await;
    let mut r = straight(12.0, 80.0, "fjh");
    r["operating_point"]
        .as_object_mut()
        .unwrap()
        .remove("curvature_per_m");
    r["sweep"] = json!({ "parameter": "curvature_per_m", "values": [0, 0.001, 0.01, 0.04] });
    let b: Value = post(&s, "/v1/sweep", &r).await.json().await.unwrap();
    let pts = b["points"].as_array().expect("points");
    assert_eq!(pts.len(), 4, "{b}");
    let mut betas = Vec::new();
    for (k, p) in pts.iter().enumerate() {
        let k_val = p["value"].as_f64().unwrap();
        let mut one = straight(12.0, 80.0, "fjh");
        one["operating_point"]["curvature_per_m"] = json!(k_val);
        let single: Value = post(&s, "/v1/solve", &one).await.json().await.unwrap();
        assert_eq!(p["result"]["status"], single["status"], "point {k}");
        let (a, b) = (
            p["result"]["vehicle"]["steering_moment_n_m"]
                .as_f64()
                .unwrap(),
            single["vehicle"]["steering_moment_n_m"].as_f64().unwrap(),
        );
        assert!(
            (a - b).abs() <= 1e-6 * a.abs().max(1.0),
            "point {k}: {a} vs {b}"
        );
        betas.push(p["result"]["vehicle"]["articulation_deg"].as_f64().unwrap());
    }
    // Tighter turns need more articulation.
    assert!(betas.windows(2).all(|w| w[1] > w[0]), "{betas:?}");
}

/// Traversability cells and envelopes take `curvature_per_m`.
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn cells_and_envelopes_take_curvature() {
    let s = spawn(|_| {}).await;
    let req = json!({
        "vehicle": { "preset": "bv206_class" },
        "terrain": { "soil": { "preset": "dry_sand" } },
        "model": { "preset": "physical", "shear_law": "fjh" },
        "cells": [
            { "slope_deg": 10, "heading_deg": 90, "curvature_per_m": 0 },
            { "slope_deg": 29, "heading_deg": 90, "curvature_per_m": 0 },
            { "slope_deg": 10, "heading_deg": 90, "curvature_per_m": 0.05, "turn": "right" }
        ]
    });
    let b: Value = post(&s, "/v1/traversability", &req)
        .await
        .json()
        .await
        .unwrap();
    let verdicts = b["cells"].as_array().expect("cells");
    assert_eq!(verdicts.len(), 3, "{b}");
    assert_eq!(verdicts[0]["status"], "ok");
    assert_eq!(verdicts[1]["status"], "slide", "tan 29° > μ1 = 0.5");
    for (i, cell) in req["cells"].as_array().unwrap().iter().enumerate() {
        let mut one = straight(cell["slope_deg"].as_f64().unwrap(), 90.0, "fjh");
        let mut op = cell.clone();
        op.as_object_mut().unwrap().remove("slope_deg");
        one["operating_point"] = op;
        let single: Value = post(&s, "/v1/solve", &one).await.json().await.unwrap();
        assert_eq!(verdicts[i]["status"], single["status"], "cell {i}");
    }
    let env = json!({
        "vehicle": { "preset": "bv206_class" },
        "terrain": { "soil": { "preset": "dry_sand" } },
        "model": { "preset": "physical", "shear_law": "fjh" },
        "curvature_per_m": 0,
        "headings": { "from": 0, "to": 180, "step": 90 }
    });
    let e: Value = post(&s, "/v1/envelope", &env).await.json().await.unwrap();
    let pts = e["points"].as_array().expect("points");
    assert_eq!(pts.len(), 3, "{e}");
    for p in pts {
        let m = p["max_slope_deg"].as_f64().unwrap();
        // Below the friction limit atan(0.5) = 26.6°, and well above level ground.
        assert!(m > 10.0 && m < 26.6, "{p}");
    }
}
