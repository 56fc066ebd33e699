//! Issue 9: every valid request answers. A census of random valid requests over the whole
//! validated domain, and the reproductions of the issue as regression tests.

mod common;

use common::domain::{census, non_finite};
use serde_json::{Value, json};
use slopesteer::model::planning::sweep::{SweepParameter, SweepValue, sweep};
use slopesteer::model::solver::newton::Termination;
use slopesteer::model::*;
use slopesteer::wire::solve::parse_solve_request;

fn parse(v: &Value) -> Problem {
    parse_solve_request(v.to_string().as_bytes()).expect("valid request")
}

fn solved(v: &Value) -> Solution {
    let s = solve(&parse(v)).expect("answered");
    assert_eq!(non_finite(&format!("{s:?}")), None, "{s:?}");
    s
}

/// 250 random valid requests (both vehicles with random geometry, every soil, preset, switch,
/// closure and shear law, modes A and B down to 0.5 m, slopes up to 60°): no panic, no error,
/// no non-finite number in the core's answer, no `null` on the wire, and the direct solve equal
/// to the warm-started slope sweep wherever either converged. A longer run by hand:
/// `cargo run --release --example census -- 2000`.
#[test]
fn census_of_random_valid_requests() {
    let c = census(250, 9);
    assert!(c.panics.is_empty(), "{:#?}", c.panics);
    assert!(c.errors.is_empty(), "{:#?}", c.errors);
    assert!(c.non_finite.is_empty(), "{:#?}", c.non_finite);
    assert!(c.nulls.is_empty(), "{:#?}", c.nulls);
    assert!(c.contradictions.is_empty(), "{:#?}", c.contradictions);
    assert!(c.disagreements.is_empty(), "{:#?}", c.disagreements);
    // The census must have exercised what it claims to.
    assert_eq!(c.requests, 250);
    assert!(c.statuses.len() >= 6, "{:?}", c.statuses);
    assert!(c.compared >= 30, "{}", c.summary());
}

fn bv206(slope: f64, op: Value, model: Value) -> Value {
    json!({ "vehicle": { "preset": "bv206_class" },
            "terrain": { "slope_deg": slope, "soil": { "preset": "dry_sand" } },
            "operating_point": op, "model": model })
}

/// Item 1: a radius whose no-skid articulation reaches 89° answered `steer_angle_limit` before
/// any solve (it panicked), and so does every radius with β_kin(R) ≥ β_max; a sweep and a
/// min-radius style scan through such radii answer every point.
#[test]
fn tight_radius_is_steer_angle_limit_not_a_panic() {
    let s = solved(&bv206(
        0.0,
        json!({ "heading_deg": 0, "radius_m": 1.5 }),
        json!({ "preset": "paper" }),
    ));
    assert_eq!(s.status, Status::SteerAngleLimit);
    assert_eq!(s.solver.iterations, 0, "decided before the solve");
    // β_kin(R) for l1 = l2 = 1.8 m is 2 atan(l/R): β_max = 35° is reached at R = 5.71 m.
    let r_limit = 1.8 / (17.5f64.to_radians()).tan();
    for (r, want_limit) in [(r_limit * 0.999, true), (r_limit * 1.3, false)] {
        let s = solved(&bv206(
            0.0,
            json!({ "heading_deg": 0, "radius_m": r }),
            json!({ "preset": "paper" }),
        ));
        assert_eq!(s.status == Status::SteerAngleLimit, want_limit, "R = {r}");
    }
    // The compact vehicle (l1 = l2 = 1.2 m) below 1.22 m, and a rear arm longer than the
    // joint's distance from the centre (no no-skid pair at all).
    let mut v = bv206(
        0.0,
        json!({ "heading_deg": 0, "radius_m": 1.0 }),
        json!({ "preset": "physical" }),
    );
    v["vehicle"] = json!({ "preset": "compact", "rear": { "joint_distance_m": 2.5 } });
    let s = solved(&v);
    assert_eq!(s.status, Status::SteerAngleLimit);
    assert_eq!(s.vehicle.kinematic_articulation, None);
    // A radius sweep from 1 m to 50 m answers every point.
    let base = parse(&bv206(
        5.0,
        json!({ "heading_deg": 30, "radius_m": 10 }),
        json!({ "preset": "paper" }),
    ));
    let values: Vec<SweepValue> = (0..50)
        .map(|k| SweepValue::Number(1.0 + k as f64))
        .collect();
    let out = sweep(
        &base,
        SweepParameter::Radius,
        &values,
        &SolveOptions::default(),
        false,
    );
    let statuses: Vec<Status> = out
        .iter()
        .map(|r| r.as_ref().expect("answered").status)
        .collect();
    assert_eq!(statuses[0], Status::SteerAngleLimit);
    assert_eq!(statuses[49], Status::Ok);
}

/// Item 2: after a failed solve the tip status comes from the loads at the last iterate, which
/// the answer reports: here all four are positive and the branch folds below the slope (24.9°,
/// the fine continuation: 24.97°), so the vehicle slides; it does not tip.
#[test]
fn failed_solve_status_agrees_with_the_reported_loads() {
    let s = solved(&bv206(
        25.5,
        json!({ "heading_deg": 135, "articulation_deg": 20 }),
        json!({ "preset": "physical" }),
    ));
    assert_eq!(s.status, Status::Slide);
    assert!(
        s.tracks.iter().all(|t| t.vertical_load > 0.0),
        "{:?}",
        s.tracks
    );
    assert!(s.margins.min_load_ratio > 0.0);
    let fold = s
        .solver
        .continuation_slope
        .expect("the branch ends")
        .to_degrees();
    assert!((24.5..25.5).contains(&fold), "{fold}");
    // A slope sweep across the boundary does not alternate slide / tip / slide.
    let base = parse(&bv206(
        20.0,
        json!({ "heading_deg": 135, "articulation_deg": 20 }),
        json!({ "preset": "physical" }),
    ));
    let values: Vec<SweepValue> = (0..12)
        .map(|k| SweepValue::Number((25.0 + 0.25 * k as f64).to_radians()))
        .collect();
    let out = sweep(
        &base,
        SweepParameter::Slope,
        &values,
        &SolveOptions::default(),
        false,
    );
    let seq: Vec<Status> = out.iter().map(|r| r.as_ref().unwrap().status).collect();
    for r in &out {
        let s = r.as_ref().unwrap();
        if s.status == Status::TipLateral {
            assert!(s.tracks.iter().any(|t| t.vertical_load <= 0.0), "{s:?}");
        }
    }
    let tip = |s: &Status| matches!(s, Status::TipLateral | Status::TipPitch);
    assert!(
        !seq.windows(3)
            .any(|w| w[0] == Status::Slide && tip(&w[1]) && w[2] == Status::Slide),
        "{seq:?}"
    );
}

/// Item 3: the equilibrium that the warm-started sweep reaches (β = 5.8336°) is found by the
/// direct solve (it said `slide`), and both agree.
#[test]
fn direct_solve_finds_the_root_the_sweep_reaches() {
    let req = json!({"vehicle":{"preset":"compact","track":{"gauge_m":1.496},"front":{"cg_longitudinal_offset_m":-0.0963},"rear":{"mass_kg":8537.4,"cg_height_m":1.482}},"terrain":{"slope_deg":25,"soil":{"preset":"sandy_loam_22"}},"operating_point":{"heading_deg":30.46,"radius_m":28.29,"speed_m_per_s":5.487},"model":{"preset":"paper","bulldozing":false}});
    let s = solved(&req);
    assert_eq!(s.status, Status::Ok);
    let beta = s.vehicle.articulation.unwrap().to_degrees();
    assert!((beta - 5.8336).abs() < 1e-3, "{beta}");
    let p = parse(&req);
    let values: Vec<SweepValue> = (0..=20)
        .map(|k| SweepValue::Number((25.0 * k as f64 / 20.0).to_radians()))
        .collect();
    let w = sweep(
        &p,
        SweepParameter::Slope,
        &values,
        &SolveOptions::default(),
        false,
    )
    .pop()
    .unwrap()
    .unwrap();
    assert_eq!(w.status, Status::Ok);
    let wb = w.vehicle.articulation.unwrap().to_degrees();
    assert!((wb - beta).abs() < 1e-7, "{wb} vs {beta}");
}

/// Item 4: a converged mode-B turn that needs counter-steer (β < 0) is an answer: `ok` on level
/// ground with prescribed ratios, and with FJH on a side slope at large radii.
#[test]
fn converged_counter_steer_is_ok_in_mode_b() {
    let s = solved(
        &json!({"vehicle":{"preset":"bv206_class"},"terrain":{"slope_deg":0,"soil":{"preset":"hard_surface"}},"operating_point":{"heading_deg":0,"radius_m":160},"model":{"preset":"paper","closure":"prescribed","prescribed_ratios":[1.1,1.0,1.1]}}),
    );
    assert_eq!(s.status, Status::Ok);
    let beta = s.vehicle.articulation.unwrap().to_degrees();
    assert!((beta + 0.366).abs() < 0.01, "{beta}");
    assert_eq!(s.solver.termination, Some(Termination::Converged));
    // Documented sign: the no-skid radius at a counter-steer articulation is negative.
    assert!(s.vehicle.kinematic_radius.unwrap() < 0.0);
    let mut counter = 0;
    for r in [1000.0, 3000.0, 10000.0] {
        let s = solved(&bv206(
            15.0,
            json!({ "heading_deg": 90, "radius_m": r }),
            json!({ "preset": "paper", "shear_law": "fjh" }),
        ));
        assert_eq!(s.solver.termination, Some(Termination::Converged), "R {r}");
        assert_eq!(s.status, Status::Ok, "R {r}");
        counter += usize::from(s.vehicle.articulation.unwrap() < 0.0);
    }
    assert!(
        counter >= 1,
        "the side slope needs counter-steer at some radius"
    );
}
