//! Invalid inputs give an error naming the field and the allowed range; never a panic.

mod common;
use common::*;
use serde_json::{Value, json};
use slopesteer::model::*;
use slopesteer::wire::solve::parse_solve_request;
use slopesteer::wire::sweep::parse_sweep_request;

fn request() -> Value {
    json!({
        "vehicle": { "preset": "bv206_class" },
        "terrain": { "slope_deg": 10, "soil": { "preset": "dry_sand" } },
        "operating_point": { "heading_deg": 60, "articulation_deg": 20 },
        "model": { "preset": "paper" }
    })
}

fn with(path: &[&str], value: Value) -> Value {
    let mut v = request();
    let mut cur = &mut v;
    for p in &path[..path.len() - 1] {
        cur = cur
            .as_object_mut()
            .unwrap()
            .entry(p.to_string())
            .or_insert_with(|| json!({}));
    }
    cur.as_object_mut()
        .unwrap()
        .insert(path[path.len() - 1].to_string(), value);
    v
}

fn err_field(v: &Value) -> (String, String) {
    let e = parse_solve_request(v.to_string().as_bytes()).expect_err("must be rejected");
    assert_eq!(e.kind.code(), "invalid_argument");
    let first = e.violations.first().expect("a field violation");
    (first.field.clone(), first.reason.clone())
}

/// The table of invalid inputs: each invalid input names its field (and the range where there is one).
#[test]
fn invalid_inputs_name_their_field() {
    let mut both = request();
    both["operating_point"]["radius_m"] = json!(10);
    let mut neither = request();
    neither["operating_point"]
        .as_object_mut()
        .unwrap()
        .remove("articulation_deg");
    let cases: Vec<(Value, &str, &str)> = vec![
        (
            with(&["vehicle", "front", "mass_kg"], json!(-5)),
            "vehicle.front.mass_kg",
            "[100, 50000]",
        ),
        (
            {
                let mut v = with(&["vehicle", "track", "width_m"], json!(0.9));
                v["vehicle"]["track"]["gauge_m"] = json!(0.9);
                v
            },
            "vehicle.track.width_m",
            "smaller than gauge_m",
        ),
        (
            with(&["terrain", "slope_deg"], json!(90)),
            "terrain.slope_deg",
            "[0, 60)",
        ),
        (
            with(&["terrain", "slope_deg"], json!(-1)),
            "terrain.slope_deg",
            "[0, 60)",
        ),
        (both, "operating_point", "exactly one"),
        (neither, "operating_point", "exactly one"),
        (
            with(&["vehicle", "preset"], json!("tank")),
            "vehicle.preset",
            "unknown vehicle preset",
        ),
        (
            with(&["terrain", "soil", "preset"], json!("mud")),
            "terrain.soil.preset",
            "unknown soil preset",
        ),
        (
            with(&["model", "preset"], json!("fast")),
            "model.preset",
            "unknown model preset",
        ),
        (
            with(&["model", "closure"], json!("welded")),
            "model.closure",
            "unknown variant",
        ),
        (
            with(&["model", "warp"], json!(1)),
            "model.warp",
            "unknown field",
        ),
        (
            with(&["operating_point", "speed_m_per_s"], json!("fast")),
            "operating_point.speed_m_per_s",
            "invalid type",
        ),
        (
            with(&["operating_point", "speed_m_per_s"], json!(20)),
            "operating_point.speed_m_per_s",
            "[0, 10.3]",
        ),
        (
            with(&["operating_point", "articulation_deg"], json!(95)),
            "operating_point.articulation_deg",
            "(0, 89)",
        ),
        (
            with(&["vehicle", "steering", "rod_m"], json!(0.07)),
            "vehicle.steering.rod_m",
            "bore_m",
        ),
        (
            with(&["terrain", "soil", "shoe_friction_angle_deg"], json!(40)),
            "terrain.soil.shoe_friction_angle_deg",
            "friction_angle_deg",
        ),
        (
            with(&["vehicle", "front", "cg_lateral_offset_m"], json!(0.7)),
            "vehicle.front.cg_lateral_offset_m",
            "0.625",
        ),
    ];
    for (req, field, reason) in cases {
        let (f, r) = err_field(&req);
        assert_eq!(f, field, "{req}");
        assert!(r.contains(reason), "{field}: reason `{r}` lacks `{reason}`");
    }
}

/// Without a preset every field is required, and the missing one is named.
#[test]
fn missing_fields_without_preset_are_named() {
    let mut v = request();
    v["model"] = json!({ "closure": "lock" });
    let (f, r) = err_field(&v);
    assert_eq!(f, "model");
    assert!(r.contains("missing field `shear_law`"), "{r}");
}

/// Malformed JSON: a message with line and column, no violations.
#[test]
fn malformed_json_reports_position() {
    let e = parse_solve_request(b"{\n  \"vehicle\": ,\n}").unwrap_err();
    assert!(e.violations.is_empty());
    assert!(e.message.contains("line 2"), "{}", e.message);
}

/// NaN cannot be written in JSON; at the core it is caught by the same range checks.
#[test]
fn nan_and_infinity_are_rejected_by_the_core() {
    let mut p = reference(10.0, 0.0, 20.0);
    p.vehicle.front.mass = f64::NAN;
    p.terrain.slope = f64::INFINITY;
    p.operating_point.heading = f64::NAN;
    let e = solve(&p).unwrap_err();
    let fields: Vec<String> = e.violations().into_iter().map(|v| v.field).collect();
    for f in [
        "vehicle.front.mass_kg",
        "terrain.slope_deg",
        "operating_point.heading_deg",
    ] {
        assert!(fields.iter().any(|x| x == f), "{f} in {fields:?}");
    }
}

/// Presets merge like RFC 7396: a given field overrides, the rest comes from the preset.
#[test]
fn preset_merge_overrides_single_fields() {
    let v = with(&["vehicle", "front"], json!({ "mass_kg": 3500 }));
    let p = parse_solve_request(v.to_string().as_bytes()).unwrap();
    assert_eq!(p.vehicle.front.mass, 3500.0);
    assert_eq!(p.vehicle.front.cg_height, 0.9);
    assert_eq!(p.vehicle.rear.mass, 2500.0);
    // Two requests that mean the same thing give the same problem.
    let explicit: Value =
        serde_json::from_str(include_str!("../examples/solve_request.json")).unwrap();
    assert_eq!(
        parse_solve_request(explicit.to_string().as_bytes()).unwrap(),
        parse_solve_request(request().to_string().as_bytes()).unwrap()
    );
}

/// A turn the vehicle cannot hold is an answer, not an error.
#[test]
fn infeasible_is_an_answer() {
    let mut v = with(&["terrain", "slope_deg"], json!(40));
    v["operating_point"]["heading_deg"] = json!(0);
    let p = parse_solve_request(v.to_string().as_bytes()).unwrap();
    let s = solve(&p).unwrap();
    assert_eq!(s.status, Status::Slide);
    assert!(!s.feasible);
    let mut tip = reference(35.0, 90.0, 20.0);
    tip.terrain.soil.track_friction = 1.2;
    tip.vehicle.front.cg_height = 1.5;
    let s = solve(&tip).unwrap();
    assert_eq!(s.status, Status::TipLateral, "h tan α > B/2 tips laterally");
    assert!(s.tracks[0].forces.is_none());
    let over = reference(5.0, 0.0, 40.0);
    assert_eq!(solve(&over).unwrap().status, Status::SteerAngleLimit);
}

/// Sweep errors name the sweep field or the offending value.
#[test]
fn sweep_errors_name_their_field() {
    let mut v = request();
    v["sweep"] = json!({ "parameter": "heading_deg", "from": 0, "to": 360, "step": 0 });
    let e = parse_sweep_request(v.to_string().as_bytes(), 10_000).unwrap_err();
    assert_eq!(e.violations[0].field, "sweep.step");
    v["sweep"] = json!({ "parameter": "slope_deg", "values": [5, 75] });
    let e = parse_sweep_request(v.to_string().as_bytes(), 10_000).unwrap_err();
    assert_eq!(e.violations[0].field, "terrain.slope_deg");
    assert!(e.violations[0].reason.contains("sweep.values[1]"));
    v["sweep"] = json!({ "parameter": "heading_deg", "from": 0, "to": 360, "step": 0.01 });
    let e = parse_sweep_request(v.to_string().as_bytes(), 10_000).unwrap_err();
    assert!(e.violations[0].reason.contains("at most 10000"));
    v["sweep"] = json!({ "parameter": "wheel_count", "values": [1] });
    let e = parse_sweep_request(v.to_string().as_bytes(), 10_000).unwrap_err();
    assert_eq!(e.violations[0].field, "sweep.parameter");
}
