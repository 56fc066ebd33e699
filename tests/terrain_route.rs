//! The route check (terrain §5, §6) against the running server: a straight line on a plane
//! is straight travel at every sample, a circle of radius R gives κ = 1/R (±1 %) and the
//! mode-B answer, a route leaving the DEM is unknown there and not feasible, bad inputs name
//! their field.

mod common;

use common::server::{post, spawn};
use serde_json::{Value, json};

/// A plane of slope `slope_deg` rising toward azimuth `up_deg`, 60 × 60 cells of 10 m, its
/// north-west corner at (0, 600).
fn plane_dem(slope_deg: f64, up_deg: f64) -> Value {
    let (t, up) = (slope_deg.to_radians().tan(), up_deg.to_radians());
    let mut z = Vec::new();
    for r in 0..60 {
        for c in 0..60 {
            let (x, y) = (10.0 * c as f64 + 5.0, 600.0 - 10.0 * r as f64 - 5.0);
            z.push(100.0 + t * (x * up.sin() + y * up.cos()));
        }
    }
    json!({ "rows": 60, "cols": 60, "cell_size_m": [10, 10], "origin": [0, 600], "elevation_m": z })
}

fn route_request(dem: Value, coords: Vec<[f64; 2]>, law: &str) -> Value {
    json!({
        "vehicle": { "preset": "bv206_class" },
        "soil": { "preset": "dry_sand" },
        "model": { "preset": "physical", "shear_law": law },
        "dem": dem,
        "route": { "type": "LineString", "coordinates": coords },
        "speed_m_per_s": 3,
        "sample_spacing_m": 10,
        "curvature_window_m": 30
    })
}

fn solve_at(props: &Value) -> Value {
    let turn = props["turn"].as_str().unwrap();
    json!({
        "vehicle": { "preset": "bv206_class" },
        "terrain": { "slope_deg": props["slope_deg"], "soil": { "preset": "dry_sand" } },
        "operating_point": { "heading_deg": props["heading_deg"],
                             "curvature_per_m": props["curvature_per_m"].as_f64().unwrap().abs(),
                             "speed_m_per_s": 3, "turn": turn },
        "model": { "preset": "physical", "shear_law": "fjh" }
    })
}

fn close(a: f64, b: f64) -> bool {
    (a - b).abs() <= 1e-6 * a.abs().max(b.abs()).max(1.0)
}

/// Every sample's answer is the single solve at its slope, heading and curvature.
async fn check_against_single_solves(
    s: &slopesteer::api::server::Running,
    features: &[Value],
) -> usize {
    let mut n = 0;
    for f in features.iter().filter(|f| f["geometry"]["type"] == "Point") {
        let p = &f["properties"];
        let single: Value = post(s, "/v1/solve", &solve_at(p))
            .await
            .json()
            .await
            .unwrap();
        assert_eq!(p["status"], single["status"], "{p}");
        let (a, b) = (
            p["steering_pressure_pa"].as_f64().unwrap(),
            single["vehicle"]["steering_pressure_pa"].as_f64().unwrap(),
        );
        assert!(close(a, b), "{a} vs {b}");
        let (a, b) = (
            p["drive_power_w"].as_f64().unwrap(),
            single["vehicle"]["drive_power_w"].as_f64().unwrap(),
        );
        assert!(close(a, b), "{a} vs {b}");
        n += 1;
    }
    n
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_straight_route_on_a_plane_is_straight_travel() {
    let s = spawn(|_| {}).await;
    let req = route_request(
        plane_dem(8.0, 30.0),
        vec![[100.0, 100.0], [500.0, 400.0]],
        "fjh",
    );
    let r = post(&s, "/v1/terrain/route", &req).await;
    assert_eq!(r.status(), 200);
    assert_eq!(r.headers()["content-type"], "application/geo+json");
    let g: Value = r.json().await.unwrap();
    assert_eq!(g["type"], "FeatureCollection");
    let features = g["features"].as_array().unwrap();
    // 500 m every 10 m: 51 samples and the line.
    assert_eq!(features.len(), 52);
    let azimuth = 400.0f64.atan2(300.0).to_degrees(); // 53.13° clockwise from north
    for f in &features[..51] {
        let p = &f["properties"];
        assert_eq!(p["curvature_per_m"], 0.0, "{p}");
        assert_eq!(p["turn"], "left");
        assert!((p["slope_deg"].as_f64().unwrap() - 8.0).abs() < 1e-9, "{p}");
        assert!(
            (p["aspect_deg"].as_f64().unwrap() - 210.0).abs() < 1e-9,
            "{p}"
        );
        let want = (30.0 - azimuth).rem_euclid(360.0);
        assert!(
            (p["heading_deg"].as_f64().unwrap() - want).abs() < 1e-9,
            "{p}"
        );
        assert_eq!(p["status"], "ok");
    }
    assert_eq!(check_against_single_solves(&s, features).await, 51);
    let line = &features[51]["properties"];
    assert_eq!(line["feasible"], true);
    assert!(line.get("first_infeasible_distance_m").is_none());
    assert!((line["length_m"].as_f64().unwrap() - 500.0).abs() < 1e-9);
    assert_eq!(line["worst_limiting_factor"], "none");
    // Energy: power/speed is the same at every sample on a plane, so it times the length.
    let per_m = features[0]["properties"]["drive_power_w"].as_f64().unwrap() / 3.0;
    assert!(close(line["energy_j"].as_f64().unwrap(), per_m * 500.0));
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_circle_gives_its_radius_and_the_mode_b_answer() {
    let s = spawn(|_| {}).await;
    let (cx, cy, r) = (300.0, 300.0, 120.0);
    // Clockwise seen from above: a right turn. Vertices every 0.5°.
    let coords: Vec<[f64; 2]> = (0..=300)
        .map(|k| {
            let a = -(0.5 * k as f64).to_radians();
            [cx + r * a.cos(), cy + r * a.sin()]
        })
        .collect();
    let req = route_request(plane_dem(6.0, 0.0), coords, "fjh");
    let g: Value = post(&s, "/v1/terrain/route", &req)
        .await
        .json()
        .await
        .unwrap();
    let features = g["features"].as_array().unwrap();
    let mut inner = 0;
    for f in features.iter().filter(|f| f["geometry"]["type"] == "Point") {
        let p = &f["properties"];
        let d = p["distance_m"].as_f64().unwrap();
        if !(20.0..=290.0).contains(&d) {
            continue; // the window is clamped at the route's ends
        }
        let k = p["curvature_per_m"].as_f64().unwrap();
        assert!((k + 1.0 / r).abs() < 0.01 / r, "{d}: {k}");
        assert_eq!(p["turn"], "right");
        // And the mode-B answer at R: the same turn asked by radius.
        let mut by_radius = solve_at(p);
        by_radius["operating_point"]["curvature_per_m"] = Value::Null;
        by_radius["operating_point"]
            .as_object_mut()
            .unwrap()
            .remove("curvature_per_m");
        by_radius["operating_point"]["radius_m"] = json!(1.0 / k.abs());
        let b: Value = post(&s, "/v1/solve", &by_radius)
            .await
            .json()
            .await
            .unwrap();
        assert_eq!(b["status"], p["status"]);
        let (x, y) = (
            b["vehicle"]["steering_pressure_pa"].as_f64().unwrap(),
            p["steering_pressure_pa"].as_f64().unwrap(),
        );
        assert!((x - y).abs() <= 1e-6 * x.abs().max(1.0), "{x} vs {y}");
        inner += 1;
    }
    assert!(inner >= 25, "{inner}");
    assert!(check_against_single_solves(&s, features).await > 25);
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_route_leaving_the_dem_is_unknown_there() {
    let s = spawn(|_| {}).await;
    let req = route_request(
        plane_dem(5.0, 90.0),
        vec![[300.0, 300.0], [900.0, 300.0]],
        "fjh",
    );
    let g: Value = post(&s, "/v1/terrain/route", &req)
        .await
        .json()
        .await
        .unwrap();
    let f = g["features"].as_array().unwrap();
    let points: Vec<&Value> = f
        .iter()
        .filter(|f| f["geometry"]["type"] == "Point")
        .collect();
    let first_unknown = points
        .iter()
        .find(|p| p["properties"]["status"] == "unknown")
        .expect("samples off the DEM");
    let d = first_unknown["properties"]["distance_m"].as_f64().unwrap();
    // The interior cells' centres end at x = 585 m: 285 m along the route.
    assert!(d > 280.0 && d <= 295.0, "{d}");
    assert!(first_unknown["properties"].get("slope_deg").is_none());
    let line = &f.last().unwrap()["properties"];
    assert_eq!(line["feasible"], false);
    assert_eq!(line["first_infeasible_distance_m"].as_f64(), Some(d));
    assert_eq!(line["worst_limiting_factor"], "unknown");
    assert!(
        line.get("energy_j").is_none(),
        "energy is unknown off the DEM"
    );
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn bad_routes_name_the_field() {
    let server = spawn(|_| {}).await;
    let s = &server;
    let field = |v: Value| async move {
        let r = post(s, "/v1/terrain/route", &v).await;
        assert_eq!(r.status(), 400);
        let e: Value = r.json().await.unwrap();
        e["violations"][0]["field"].as_str().unwrap().to_string()
    };
    let dem = plane_dem(5.0, 0.0);
    assert_eq!(
        field(route_request(dem.clone(), vec![[1.0, 2.0]], "fjh")).await,
        "route.coordinates"
    );
    // A vertex that is not a pair (or triple) is named; a coordinate that is not a number is
    // named as itself.
    let mut bad = route_request(dem.clone(), vec![[1.0, 2.0], [3.0, 4.0]], "fjh");
    bad["route"]["coordinates"][1] = json!([3.0]);
    assert_eq!(field(bad.clone()).await, "route.coordinates[1]");
    bad["route"]["coordinates"][1] = json!([3.0, "x"]);
    assert_eq!(field(bad).await, "route.coordinates[1][1]");
    assert_eq!(
        field(route_request(
            dem.clone(),
            vec![[1.0, 2.0], [3.0, 4.0]],
            "coulomb"
        ))
        .await,
        "model.shear_law"
    );
    let mut polygon = route_request(dem.clone(), vec![[1.0, 2.0], [3.0, 4.0]], "fjh");
    polygon["route"]["type"] = json!("Polygon");
    assert_eq!(field(polygon).await, "route.type");
    let mut dense = route_request(dem.clone(), vec![[0.0, 0.0], [600.0, 600.0]], "fjh");
    dense["sample_spacing_m"] = json!(0.001);
    assert_eq!(field(dense).await, "sample_spacing_m");
    // Entirely off the DEM (x 0 … 600, y 0 … 600), and lon/lat on a projected DEM.
    let reason = |v: Value| async move {
        let r = post(s, "/v1/terrain/route", &v).await;
        assert_eq!(r.status(), 400);
        let e: Value = r.json().await.unwrap();
        assert_eq!(e["violations"][0]["field"], "route.coordinates", "{e}");
        e["violations"][0]["reason"].as_str().unwrap().to_string()
    };
    let off = reason(route_request(
        dem.clone(),
        vec![[700.0, 100.0], [900.0, 500.0]],
        "fjh",
    ))
    .await;
    assert!(
        off.contains("entirely outside") && off.contains("x 0 … 600"),
        "{off}"
    );
    let mut utm = dem.clone();
    utm["origin"] = json!([431_000.0, 5_251_000.0]);
    let lon_lat = reason(route_request(
        utm.clone(),
        vec![[14.1, 47.4], [14.2, 47.41]],
        "fjh",
    ))
    .await;
    assert!(lon_lat.contains("longitudes and latitudes"), "{lon_lat}");
    // Crossing the DEM with both ends outside is a route on it.
    let across = post(
        s,
        "/v1/terrain/route",
        &route_request(dem, vec![[-100.0, 300.0], [700.0, 300.0]], "fjh"),
    )
    .await;
    assert_eq!(across.status(), 200);
}

/// A route of a million vertices inside its DEM is parsed, planned and encoded within the
/// request deadline (1.5 s here): its answer (200) or 504 comes by the deadline plus a
/// margin, not after the work.
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_million_vertex_route_answers_within_its_deadline() {
    let s = spawn(|c| c.request_timeout_ms = 1_500).await;
    let n = 1_000_000;
    let coords: Vec<[f64; 2]> = (0..n)
        .map(|k| {
            let t = k as f64 / n as f64;
            [10.0 + 580.0 * t, 300.0 + 100.0 * (t * 40.0).sin()]
        })
        .collect();
    let body = serde_json::to_vec(&route_request(plane_dem(5.0, 0.0), coords, "fjh")).unwrap();
    let t0 = std::time::Instant::now();
    let r = reqwest::Client::new()
        .post(common::server::url(&s, "/v1/terrain/route"))
        .header("content-type", "application/json")
        .body(body)
        .send()
        .await
        .unwrap();
    let took = t0.elapsed();
    let status = r.status().as_u16();
    assert!(status == 200 || status == 504, "{status}");
    assert!(took < std::time::Duration::from_millis(3_500), "{took:?}");
}
