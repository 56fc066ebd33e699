//! Random valid SolveRequests over the whole validated input domain, and the census
//! that checks them: no panic, no error, finite numbers in the core's own answer, and a direct
//! solve equal to the warm-started slope sweep's point wherever either converged.
//!
//! Shared by `tests/census.rs` (a few hundred requests in every test run) and
//! `examples/census.rs` (a longer run by hand: `cargo run --release --example census -- N SEED`).
#![allow(dead_code)]

use std::collections::BTreeMap;

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde_json::{Value, json};
use slopesteer::model::planning::sweep::{CHUNK, SweepParameter, SweepValue, sweep};
use slopesteer::model::solver::newton::Termination;
use slopesteer::model::*;
use slopesteer::wire::response::SolveResponse;
use slopesteer::wire::solve::parse_solve_request;

/// One random valid request: a vehicle preset with random overrides inside the validated
/// ranges (small and large radii, high CGs, CG offsets, short and long tracks), any soil with
/// any `μ1`, both model presets with every switch, every closure and shear law, left or right,
/// mode A (β in (0, 89)) or mode B (R log-uniform in [0.5, 10 000] m), any slope in [0, 60),
/// speed, acceleration and heading.
pub fn random_request(rng: &mut ChaCha8Rng) -> Value {
    let compact = rng.random_bool(0.4);
    let length: f64 = if rng.random_bool(0.7) {
        if compact { 1.6 } else { 1.9 }
    } else {
        rng.random_range(0.5..4.0)
    };
    let gauge: f64 = if rng.random_bool(0.7) {
        if compact { 1.2 } else { 1.25 }
    } else {
        rng.random_range(0.6..2.8)
    };
    let width = rng.random_range(0.05..(gauge * 0.8).min(1.2));
    let unit = |rng: &mut ChaCha8Rng| {
        let mut u = serde_json::Map::new();
        if rng.random_bool(0.5) {
            u.insert("mass_kg".into(), json!(rng.random_range(300.0..15_000.0)));
        }
        if rng.random_bool(0.5) {
            // High CGs included: up to the validated 3 m.
            u.insert("cg_height_m".into(), json!(rng.random_range(0.1..3.0)));
        }
        if rng.random_bool(0.3) {
            u.insert(
                "cg_lateral_offset_m".into(),
                json!(rng.random_range(-0.4..0.4) * gauge),
            );
        }
        if rng.random_bool(0.3) {
            u.insert(
                "cg_longitudinal_offset_m".into(),
                json!(rng.random_range(-0.4..0.4) * length),
            );
        }
        u.insert(
            "joint_distance_m".into(),
            json!(length / 2.0 + rng.random_range(0.05..2.5)),
        );
        Value::Object(u)
    };
    let front = unit(rng);
    let rear = unit(rng);
    let mut vehicle = json!({
        "preset": if compact { "compact" } else { "bv206_class" },
        "track": { "contact_length_m": length, "gauge_m": gauge, "width_m": width },
        "front": front, "rear": rear,
    });
    if rng.random_bool(0.3) {
        vehicle["joint"] = json!({ "max_articulation_deg": rng.random_range(10.0..89.0),
                                   "height_m": rng.random_range(0.0..2.0) });
    }
    if rng.random_bool(0.2) {
        vehicle["steering"] = json!({ "max_pressure_pa": rng.random_range(1e6..35e6) });
    }
    let soils = presets::soil_names();
    let mut soil = json!({ "preset": soils[rng.random_range(0..soils.len())] });
    if rng.random_bool(0.3) {
        soil["track_friction_coefficient"] = json!(rng.random_range(0.05..1.2));
    }
    let mut model = json!({ "preset": if rng.random_bool(0.5) { "paper" } else { "physical" } });
    let closure = ["lock", "diff", "slip", "prescribed"][rng.random_range(0..4)];
    model["closure"] = json!(closure);
    if closure == "prescribed" {
        let ratio = |rng: &mut ChaCha8Rng| {
            if rng.random_bool(0.8) {
                rng.random_range(0.8..1.25)
            } else {
                rng.random_range(0.01..10.0)
            }
        };
        model["prescribed_ratios"] = json!([ratio(rng), ratio(rng), ratio(rng)]);
    }
    model["shear_law"] = json!(["coulomb", "fjh", "mcjh"][rng.random_range(0..3)]);
    for switch in [
        "bulldozing",
        "compaction",
        "centripetal",
        "joint_load_transfer",
    ] {
        if rng.random_bool(0.3) {
            model[switch] = json!(rng.random_bool(0.5));
        }
    }
    if rng.random_bool(0.2) {
        model["azimuth_mode"] = json!(if rng.random_bool(0.5) {
            "paper"
        } else {
            "exact"
        });
    }
    if rng.random_bool(0.2) {
        model["sinkage_mode"] = json!(if rng.random_bool(0.5) {
            "local"
        } else {
            "mean"
        });
    }
    let mut op = json!({
        "heading_deg": rng.random_range(-720.0..720.0),
        "speed_m_per_s": rng.random_range(0.0..=10.3),
        "acceleration_m_per_s2": if rng.random_bool(0.5) { 0.0 } else { rng.random_range(-3.0..=3.0) },
        "turn": if rng.random_bool(0.5) { "left" } else { "right" },
    });
    match rng.random_range(0..3) {
        0 => op["articulation_deg"] = json!(rng.random_range(0.1..88.9)),
        1 => {
            // Log-uniform over [0.5, 10 000] m: tight turns below the kinematic minimum included.
            op["radius_m"] = json!(0.5 * 20_000f64.powf(rng.random_range(0.0..1.0)));
        }
        _ => {
            // Curvature mode (terrain §1): straight travel (not with COULOMB, which is refused
            // there) or log-uniform over [1e-7, 10] 1/m, the whole valid range but for zero.
            let straight = model["shear_law"] != "coulomb" && rng.random_bool(0.4);
            op["curvature_per_m"] = if straight {
                json!(0.0)
            } else {
                json!(1e-7 * 1e8f64.powf(rng.random_range(0.0..=1.0)))
            };
        }
    }
    let slope = if rng.random_bool(0.8) {
        rng.random_range(0.0..40.0)
    } else {
        rng.random_range(0.0..60.0)
    };
    json!({
        "vehicle": vehicle,
        "terrain": { "slope_deg": slope, "soil": soil },
        "operating_point": op,
        "model": model,
    })
}

/// Where the Debug text of a core value holds a non-finite number, its neighbourhood.
pub fn non_finite(debug: &str) -> Option<String> {
    for pat in ["NaN", "inf"] {
        let mut from = 0;
        while let Some(k) = debug[from..].find(pat) {
            let at = from + k;
            let before = debug[..at].trim_end_matches('-');
            let after = &debug[at + pat.len()..];
            // A number, not part of a name such as `residual_inf` or `info`.
            let starts = before.ends_with([' ', '(', '[']);
            let ends = after.starts_with([',', ')', ']', ' ', '}']) || after.is_empty();
            if starts && ends {
                let lo = debug[..at].char_indices().rev().nth(60).map_or(0, |c| c.0);
                return Some(debug[lo..(at + 10).min(debug.len())].to_string());
            }
            from = at + pat.len();
        }
    }
    None
}

/// What a census found.
#[derive(Debug, Default)]
pub struct Census {
    /// Requests checked.
    pub requests: usize,
    /// Panics (the message and request).
    pub panics: Vec<String>,
    /// Requests the core refused (the generator makes only valid ones): errors.
    pub errors: Vec<String>,
    /// Non-finite numbers in a core answer (where, and the request).
    pub non_finite: Vec<String>,
    /// `null` in the JSON answer.
    pub nulls: Vec<String>,
    /// Answers whose status contradicts their own numbers (a `tip_lateral` with every reported
    /// load positive, an `ok` with a load ≤ 0 or unconverged).
    pub contradictions: Vec<String>,
    /// Answers by status.
    pub statuses: BTreeMap<&'static str, usize>,
    /// Cases where the direct solve and the slope sweep's last point were compared (either
    /// converged).
    pub compared: usize,
    /// Of those, where one converged and the other did not (a missed root), or both converged
    /// to the same equilibrium but disagree beyond solver tolerance, with the request.
    pub disagreements: Vec<String>,
    /// Of those, where both converged to genuine equilibria (residual and balance at
    /// tolerance) that are distinct: the slope continuation followed another branch than the
    /// direct solve found. Not an error of either; reported with the request.
    pub distinct_equilibria: Vec<String>,
    /// Requests answered `no_convergence` (numerical failure), for inspection.
    pub no_convergence: Vec<String>,
}

impl Census {
    /// A one-screen summary.
    pub fn summary(&self) -> String {
        format!(
            "{} requests: {} panics, {} errors, {} non-finite, {} nulls, {} contradictions; statuses {:?}; \
             solve vs sweep compared on {} converged cases: {} disagree, {} distinct equilibria",
            self.requests,
            self.panics.len(),
            self.errors.len(),
            self.non_finite.len(),
            self.nulls.len(),
            self.contradictions.len(),
            self.statuses,
            self.compared,
            self.disagreements.len(),
            self.distinct_equilibria.len()
        )
    }
}

fn converged(s: &Solution) -> bool {
    s.solver.termination == Some(Termination::Converged)
}

/// Relative difference of two optional numbers (`None` on both sides is equal).
fn rel(a: Option<f64>, b: Option<f64>, floor: f64) -> f64 {
    match (a, b) {
        (Some(x), Some(y)) => (x - y).abs() / x.abs().max(y.abs()).max(floor),
        (None, None) => 0.0,
        _ => f64::INFINITY,
    }
}

/// The slope sweep that ends at the request's slope: `0, α/k, …, α` in one warm-started chunk.
fn slope_sweep_end(p: &Problem) -> Option<Solution> {
    let alpha = p.terrain.slope;
    if alpha.to_degrees() < 1.0 {
        return None;
    }
    let k = ((alpha.to_degrees() / 1.5).ceil() as usize).clamp(2, CHUNK - 1);
    let values: Vec<SweepValue> = (0..=k)
        .map(|i| SweepValue::Number(alpha * i as f64 / k as f64))
        .collect();
    let out = sweep(
        p,
        SweepParameter::Slope,
        &values,
        &SolveOptions::default(),
        false,
    );
    out.into_iter().last()?.ok()
}

/// Checks one request; adds what it finds to `c`.
pub fn check(c: &mut Census, req: &Value) {
    c.requests += 1;
    let text = req.to_string();
    let p = match parse_solve_request(text.as_bytes()) {
        Ok(p) => p,
        Err(e) => {
            c.errors.push(format!("wire refused {text}: {e:?}"));
            return;
        }
    };
    let run = std::panic::catch_unwind(|| {
        let s = solve(&p);
        let sw = s
            .as_ref()
            .ok()
            .filter(|_| p.terrain.slope > 0.0)
            .and_then(|_| slope_sweep_end(&p));
        (s, sw)
    });
    let (s, sw) = match run {
        Ok(x) => x,
        Err(e) => {
            let msg = e
                .downcast_ref::<String>()
                .cloned()
                .or_else(|| e.downcast_ref::<&str>().map(|s| s.to_string()))
                .unwrap_or_default();
            c.panics.push(format!("{msg}: {text}"));
            return;
        }
    };
    let s = match s {
        Ok(s) => s,
        Err(e) => {
            c.errors.push(format!("core refused {text}: {e:?}"));
            return;
        }
    };
    *c.statuses.entry(s.status.name()).or_default() += 1;
    if s.status == Status::NoConvergence {
        c.no_convergence.push(text.clone());
    }
    let any_unloaded = s.tracks.iter().any(|t| !(t.vertical_load > 0.0));
    let contradiction = match s.status {
        Status::TipLateral => !any_unloaded,
        Status::Ok => any_unloaded || !converged(&s),
        _ => false,
    };
    if contradiction {
        c.contradictions
            .push(format!("{}: {text}", s.status.name()));
    }
    if let Some(at) = non_finite(&format!("{s:?}")) {
        c.non_finite.push(format!("{at} in the answer to {text}"));
    }
    let json = serde_json::to_string(&SolveResponse::from(&s)).unwrap_or_default();
    if json.contains("null") || json.is_empty() {
        c.nulls.push(text.clone());
    }
    let Some(w) = sw else { return };
    if let Some(at) = non_finite(&format!("{w:?}")) {
        c.non_finite
            .push(format!("{at} in a sweep point of {text}"));
    }
    if !converged(&s) && !converged(&w) {
        return;
    }
    c.compared += 1;
    if converged(&s) != converged(&w) {
        c.disagreements.push(format!(
            "missed root: solve {} ({:?}) vs sweep {} ({:?}): {text}",
            s.status.name(),
            s.solver.termination,
            w.status.name(),
            w.solver.termination
        ));
        return;
    }
    let v = (&s.vehicle, &w.vehicle);
    let d = [
        rel(v.0.radius, v.1.radius, 1e-3),
        rel(v.0.articulation, v.1.articulation, 1e-4),
        rel(v.0.total_tractive_force, v.1.total_tractive_force, 1.0),
        rel(v.0.steering_moment, v.1.steering_moment, 1.0),
    ]
    .into_iter()
    .fold(0.0, f64::max);
    let genuine = |x: &Solution| {
        x.solver.residual_inf.is_some_and(|r| r <= 1e-9)
            && x.solver
                .balance_check
                .is_some_and(|b| b <= 1e-6 * weight(&p))
    };
    if d <= 1e-5 && s.status == w.status {
        return;
    }
    if d > 1e-3 && genuine(&s) && genuine(&w) {
        c.distinct_equilibria.push(format!(
            "solve {} vs sweep {}, relative difference {d:.2e}: {text}",
            s.status.name(),
            w.status.name()
        ));
    } else {
        c.disagreements.push(format!(
            "solve {} vs sweep {}, relative difference {d:.2e}: {text}",
            s.status.name(),
            w.status.name()
        ));
    }
}

fn weight(p: &Problem) -> f64 {
    (p.vehicle.front.mass + p.vehicle.rear.mass) * GRAVITY
}

/// Checks `n` requests drawn from `seed`.
pub fn census(n: usize, seed: u64) -> Census {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut c = Census::default();
    for _ in 0..n {
        let req = random_request(&mut rng);
        check(&mut c, &req);
    }
    c
}
