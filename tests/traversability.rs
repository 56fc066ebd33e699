//! Traversability, envelopes, uncertain soil and the cost layer, through the docs/api.md
//! JSON entry points and the core: every limiting factor reached by a physical input, envelope
//! trends and symmetry, probability limits, batch = single.

mod common;

use serde_json::{Value, json};
use slopesteer::model::planning::envelope::{EnvelopeOptions, slope_envelope};
use slopesteer::model::planning::traverse::{Verdict, verdicts};
use slopesteer::model::planning::uncertain;
use slopesteer::model::solver::newton::NewtonConfig;
use slopesteer::model::*;
use slopesteer::wire::batch::{DEFAULT_MAX_CELLS, parse_traversability_request};
use slopesteer::wire::envelope::parse_envelope_request;

fn request(vehicle: Value, soil: Value, cells: Value) -> Vec<u8> {
    json!({
        "vehicle": vehicle,
        "terrain": { "soil": soil },
        "model": { "preset": "paper" },
        "cells": cells,
    })
    .to_string()
    .into_bytes()
}

/// Verdicts of a request, through the same parse as HTTP, gRPC and the CLI.
fn verdicts_of(body: &[u8]) -> Vec<Verdict> {
    let parsed = parse_traversability_request(body, DEFAULT_MAX_CELLS).expect("valid request");
    verdicts(&parsed.problems(), &SolveOptions::default(), true)
        .into_iter()
        .map(|v| v.expect("valid cell"))
        .collect()
}

fn one(vehicle: Value, soil: Value, cell: Value) -> Verdict {
    verdicts_of(&request(vehicle, soil, json!([cell])))
        .pop()
        .expect("one cell")
}

fn bv206() -> Value {
    json!({ "preset": "bv206_class" })
}

fn sand() -> Value {
    json!({ "preset": "dry_sand" })
}

#[test]
fn a_gentle_turn_is_feasible_with_positive_margins_and_a_cost() {
    let v = one(
        bv206(),
        sand(),
        json!({ "slope_deg": 10, "heading_deg": 60, "articulation_deg": 20 }),
    );
    assert!(v.feasible && v.limiting_factor.is_none());
    let m = v.margins;
    assert!(m.min_load_ratio > 0.0 && m.slope_friction_margin > 0.0);
    assert!(m.pressure_margin.expect("solved") > 0.0);
    let p = v.steering_pressure.expect("solved");
    let f = v.total_tractive_force.expect("solved");
    assert!(p > 0.0 && p < 14e6 && f > 0.0, "p {p} f {f}");
    assert!(v.effort().expect("feasible") > 0.0);
}

/// Hand calculation (model §5.6): with `a = 0` the front unit at heading 90° tips when
/// `h tan α ≥ B/2`. Raise the CG to 1.5 m and μ1 to 0.9 so that tipping comes before sliding:
/// `α* = atan(0.625 / 1.5) = 22.62°`.
#[test]
fn lateral_tip_sets_in_at_h_tan_alpha_equal_half_gauge() {
    let vehicle = json!({ "preset": "bv206_class",
        "front": { "cg_height_m": 1.5 }, "rear": { "cg_height_m": 1.5 } });
    let soil = json!({ "preset": "dry_sand", "track_friction_coefficient": 0.9 });
    let star = (0.625f64 / 1.5).atan().to_degrees();
    let below = one(
        vehicle.clone(),
        soil.clone(),
        json!({ "slope_deg": star - 0.3, "heading_deg": 90, "articulation_deg": 20 }),
    );
    assert_ne!(below.status, Status::TipLateral, "{below:?}");
    let above = one(
        vehicle,
        soil,
        json!({ "slope_deg": star + 0.3, "heading_deg": 90, "articulation_deg": 20 }),
    );
    assert_eq!(above.limiting_factor, Some(Status::TipLateral));
    assert!(above.margins.min_load_ratio <= 0.0);
}

/// Uphill, the unit pitches over when `h tan α |cos ψ| ≥ L/2`: with `h = 1.5`, `L = 1.9` at
/// θ = 0, `α* = atan(0.95 / 1.5) = 32.35°` (μ1 = 0.9 keeps sliding away, `atan 0.9 = 42°`).
#[test]
fn pitch_tip_sets_in_at_h_tan_alpha_equal_half_length() {
    let vehicle = json!({ "preset": "bv206_class",
        "front": { "cg_height_m": 1.5 }, "rear": { "cg_height_m": 1.5 } });
    let soil = json!({ "preset": "dry_sand", "track_friction_coefficient": 0.9 });
    let star = (0.95f64 / 1.5).atan().to_degrees();
    let above = one(
        vehicle.clone(),
        soil.clone(),
        json!({ "slope_deg": star + 0.3, "heading_deg": 0, "articulation_deg": 20 }),
    );
    assert_eq!(above.limiting_factor, Some(Status::TipPitch), "{above:?}");
    let below = one(
        vehicle,
        soil,
        json!({ "slope_deg": star - 3.0, "heading_deg": 0, "articulation_deg": 20 }),
    );
    assert_ne!(below.status, Status::TipPitch, "{below:?}");
}

#[test]
fn slope_steeper_than_the_friction_angle_slides() {
    // tan 30° = 0.577 > μ1 = 0.5.
    let v = one(
        bv206(),
        sand(),
        json!({ "slope_deg": 30, "heading_deg": 0, "articulation_deg": 20 }),
    );
    assert_eq!(v.limiting_factor, Some(Status::Slide));
    assert!(v.margins.slope_friction_margin < 0.0);
    // Across the slope the equilibrium branch ends below the friction limit (a fold).
    let v = one(
        bv206(),
        sand(),
        json!({ "slope_deg": 25.5, "heading_deg": 90, "articulation_deg": 20 }),
    );
    assert_eq!(v.limiting_factor, Some(Status::Slide));
    assert!(v.margins.slope_friction_margin > 0.0);
}

#[test]
fn articulation_beyond_the_joint_limit_and_too_tight_a_radius_hit_the_steer_limit() {
    let v = one(
        bv206(),
        sand(),
        json!({ "slope_deg": 10, "heading_deg": 90, "articulation_deg": 40 }),
    );
    assert_eq!(v.limiting_factor, Some(Status::SteerAngleLimit));
    // Kinematic radius at β_max = 35°: (1.8 cos 35° + 1.8)/sin 35° = 5.71 m; 4 m needs more.
    let v = one(
        bv206(),
        sand(),
        json!({ "slope_deg": 10, "heading_deg": 90, "radius_m": 4 }),
    );
    assert_eq!(v.limiting_factor, Some(Status::SteerAngleLimit));
}

#[test]
fn a_weak_steering_circuit_cannot_hold_the_articulation() {
    let strong = one(
        bv206(),
        sand(),
        json!({ "slope_deg": 10, "heading_deg": 60, "articulation_deg": 20 }),
    );
    let need = strong.steering_pressure.expect("solved");
    let weak = json!({ "preset": "bv206_class", "steering": { "max_pressure_pa": need * 0.8 } });
    let v = one(
        weak,
        sand(),
        json!({ "slope_deg": 10, "heading_deg": 60, "articulation_deg": 20 }),
    );
    assert_eq!(v.limiting_factor, Some(Status::SteerPressure));
    assert!(v.margins.pressure_margin.expect("solved") < 0.0);
    assert_eq!(v.steering_pressure, Some(need));
}

/// `no_convergence` is numerical, not physical: starve the solver of iterations.
#[test]
fn a_starved_solver_reports_no_convergence_as_the_limiting_factor() {
    let parsed = parse_traversability_request(
        &request(
            bv206(),
            sand(),
            json!([{ "slope_deg": 15, "heading_deg": 60, "articulation_deg": 20 }]),
        ),
        10,
    )
    .expect("valid");
    let opts = SolveOptions {
        newton: NewtonConfig {
            max_iterations: 1,
            ..NewtonConfig::default()
        },
        continuation: false,
        ..SolveOptions::default()
    };
    let v = verdicts(&parsed.problems(), &opts, false)
        .remove(0)
        .expect("valid");
    assert_eq!(v.limiting_factor, Some(Status::NoConvergence));
    assert!(!v.feasible && v.effort().is_none());
}

#[test]
fn batch_verdicts_equal_single_solves() {
    let mut cells = Vec::new();
    for (k, s) in [0.0, 5.0, 12.0, 20.0, 24.0, 27.0].iter().enumerate() {
        for h in (0..360).step_by(45) {
            cells.push(json!({ "slope_deg": s, "heading_deg": h,
                "articulation_deg": 10 + 5 * (k % 4), "turn": if h % 90 == 0 { "left" } else { "right" } }));
        }
    }
    cells.push(json!({ "slope_deg": 8, "heading_deg": 30, "radius_m": 9, "speed_m_per_s": 4 }));
    let body = request(bv206(), sand(), Value::Array(cells));
    let parsed = parse_traversability_request(&body, DEFAULT_MAX_CELLS).expect("valid");
    let batch = verdicts_of(&body);
    for (p, v) in parsed.problems().iter().zip(&batch) {
        assert_eq!(v, &Verdict::of(p, &solve(p).expect("valid")));
    }
}

fn envelope_base(soil: Value, turn: &str) -> Problem {
    let body = json!({
        "vehicle": { "preset": "bv206_class" },
        "terrain": { "soil": soil },
        "model": { "preset": "paper" },
        "articulation_deg": 20,
        "turn": turn,
    });
    parse_envelope_request(body.to_string().as_bytes())
        .expect("valid")
        .base
}

fn headings(step: f64) -> Vec<f64> {
    common::headings(step)
        .iter()
        .map(|h| h.to_radians())
        .collect()
}

#[test]
fn higher_friction_never_lowers_the_max_slope() {
    let h = headings(30.0);
    let opts = EnvelopeOptions::default();
    let mut previous: Option<Vec<f64>> = None;
    for mu in [0.3, 0.4, 0.5, 0.6, 0.8] {
        let base = envelope_base(
            json!({ "preset": "dry_sand", "track_friction_coefficient": mu }),
            "left",
        );
        let env = slope_envelope(&base, &h, &opts, true).expect("valid");
        let lim: Vec<f64> = env
            .iter()
            .map(|e| e.limit.expect("level is feasible"))
            .collect();
        if let Some(prev) = &previous {
            for (k, (a, b)) in prev.iter().zip(&lim).enumerate() {
                assert!(
                    *b >= *a - opts.slope_tolerance,
                    "μ1 {mu} heading {}: {} < {}",
                    k * 30,
                    b.to_degrees(),
                    a.to_degrees()
                );
            }
        }
        // Never beyond the friction limit tan α < μ1.
        assert!(lim.iter().all(|a| a.tan() <= mu + 1e-12));
        previous = Some(lim);
    }
}

#[test]
fn left_and_right_envelopes_are_mirror_images() {
    let h = headings(15.0);
    let opts = EnvelopeOptions::default();
    let left = slope_envelope(&envelope_base(sand(), "left"), &h, &opts, true).expect("valid");
    let right = slope_envelope(&envelope_base(sand(), "right"), &h, &opts, true).expect("valid");
    assert_eq!((left.len(), right.len()), (h.len(), h.len()));
    for (l, r) in left.iter().zip(&right) {
        assert_eq!(l.limit, r.limit);
        assert_eq!(l.limiting_factor, r.limiting_factor);
        assert_eq!(l.non_monotonic, r.non_monotonic);
        assert_eq!(l.articulation_at_limit.map(|b| -b), r.articulation_at_limit);
    }
}

#[test]
fn the_envelope_is_the_boundary_of_single_solves_on_a_weak_soil() {
    // Loose snow and a compact vehicle: other limits than the friction angle.
    let body = json!({
        "vehicle": { "preset": "compact" },
        "terrain": { "soil": { "preset": "snow_us" } },
        "model": { "preset": "physical" },
        "articulation_deg": 25,
        "headings": { "from": 0, "to": 330, "step": 30 },
    });
    let parsed = parse_envelope_request(body.to_string().as_bytes()).expect("valid");
    let env =
        slope_envelope(&parsed.base, &parsed.headings_rad(), &parsed.options, true).expect("valid");
    let (mut at_limit, mut beyond) = (0, 0);
    for e in &env {
        let Some(lim) = e.limit else { continue };
        at_limit += 1;
        let mut p = parsed.base;
        p.operating_point.heading = e.heading;
        p.terrain.slope = lim;
        assert!(
            solve(&p).expect("valid").feasible,
            "heading {}",
            e.heading.to_degrees()
        );
        if e.limiting_factor.is_some() && !e.non_monotonic {
            p.terrain.slope = lim + 0.1f64.to_radians();
            assert!(
                !solve(&p).expect("valid").feasible,
                "heading {}",
                e.heading.to_degrees()
            );
            beyond += 1;
        }
    }
    // Both checks ran, at every heading with a limit (a loop that skipped all would pass).
    assert_eq!(at_limit, env.len(), "every heading has a limit here");
    assert!(beyond >= env.len() / 2, "{beyond} of {}", env.len());
}

fn uncertain(cells: Value, parameters: Value, samples: usize, method: &str) -> Vec<u8> {
    json!({
        "vehicle": { "preset": "bv206_class" },
        "terrain": { "soil": { "preset": "dry_sand" } },
        "model": { "preset": "paper" },
        "cells": cells,
        "soil_uncertainty": { "samples": samples, "seed": 42, "method": method, "parameters": parameters },
    })
    .to_string()
    .into_bytes()
}

fn probabilities_of(body: &[u8]) -> Vec<uncertain::CellProbability> {
    let parsed = parse_traversability_request(body, DEFAULT_MAX_CELLS).expect("valid");
    let problems = parsed.problems();
    let u = parsed.shared.uncertainty.expect("uncertain");
    uncertain::probabilities(&problems, &u, &SolveOptions::default(), true).expect("valid")
}

#[test]
fn a_collapsed_range_gives_probability_one_or_zero() {
    let cells = json!([
        { "slope_deg": 10, "heading_deg": 60, "articulation_deg": 20 },
        { "slope_deg": 30, "heading_deg": 0, "articulation_deg": 20 },
    ]);
    for params in [
        json!({ "track_friction_coefficient": { "min": 0.5, "max": 0.5 } }),
        json!({ "friction_angle_deg": { "mean": 28, "sd": 0 }, "cohesion_pa": { "min": 1040, "max": 1040 } }),
    ] {
        for method in ["monte_carlo", "latin_hypercube"] {
            let p = probabilities_of(&uncertain(cells.clone(), params.clone(), 16, method));
            assert_eq!(p[0].probability, 1.0);
            assert!(p[0].at_mean.feasible);
            assert_eq!(p[1].probability, 0.0);
            assert!(!p[1].at_mean.feasible);
            assert_eq!(p[1].statuses, vec![(Status::Slide, 16)]);
        }
    }
}

/// Uphill at 20°, the turn holds whenever `tan α < μ1` (the envelope reaches the friction limit
/// there): with μ1 ~ U[0.3, 0.7], `P = (0.7 − tan 20°)/0.4 = 0.840`.
#[test]
fn probability_matches_the_hand_calculation_and_the_seed_fixes_it() {
    let cells = json!([{ "slope_deg": 20, "heading_deg": 0, "articulation_deg": 20 }]);
    let params = json!({ "track_friction_coefficient": { "min": 0.3, "max": 0.7 } });
    let want = (0.7 - 20f64.to_radians().tan()) / 0.4;
    let lhs = probabilities_of(&uncertain(
        cells.clone(),
        params.clone(),
        200,
        "latin_hypercube",
    ));
    assert!(
        (lhs[0].probability - want).abs() <= 0.01,
        "{} vs {want}",
        lhs[0].probability
    );
    let mc = probabilities_of(&uncertain(
        cells.clone(),
        params.clone(),
        200,
        "monte_carlo",
    ));
    let [lo, hi] = mc[0].interval;
    assert!(lo <= want && want <= hi, "{want} outside [{lo}, {hi}]");
    assert_eq!(
        mc,
        probabilities_of(&uncertain(cells, params, 200, "monte_carlo"))
    );
}

#[test]
fn cells_of_a_batch_are_validated_one_by_one() {
    let body = request(
        bv206(),
        sand(),
        json!([
            { "slope_deg": 10, "heading_deg": 0, "articulation_deg": 20 },
            { "slope_deg": 10, "heading_deg": 0, "articulation_deg": 20, "radius_m": 5 },
        ]),
    );
    let e = parse_traversability_request(&body, 10).expect_err("both steer inputs");
    assert_eq!(e.violations[0].field, "cells[1]");
    let mut bad = serde_json::from_slice::<Value>(&body).expect("json");
    bad["terrain"]["slope_deg"] = json!(10);
    let e = parse_traversability_request(bad.to_string().as_bytes(), 10).expect_err("slope");
    assert_eq!(e.violations[0].field, "terrain.slope_deg");
}
