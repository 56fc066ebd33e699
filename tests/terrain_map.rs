//! The map query (terrain.md §4, §6) against the running server and the binary: a tilted plane's
//! cells have the plane's slope and aspect, each (cell, direction) answer is `/v1/solve` at its
//! lattice point bit for bit, a second identical map solves nothing, bad inputs name their
//! field, and `slopesteer map` writes a GeoTIFF with the DEM's grid.

mod common;

use common::server::{post, spawn};
use serde_json::{Value, json};

const MG: f64 = 5500.0 * 9.8;

/// A plane of slope `slope_deg` rising toward azimuth `up_deg`, `rows × cols` cells of 10 m.
fn plane_dem(rows: usize, cols: usize, slope_deg: f64, up_deg: f64) -> Value {
    let (t, up) = (slope_deg.to_radians().tan(), up_deg.to_radians());
    let mut z = Vec::new();
    for r in 0..rows {
        for c in 0..cols {
            let (x, y) = (10.0 * c as f64, -10.0 * r as f64);
            z.push(500.0 + t * (x * up.sin() + y * up.cos()));
        }
    }
    json!({ "rows": rows, "cols": cols, "cell_size_m": [10, 10], "origin": [400000, 5000000],
            "crs": "EPSG:32633", "elevation_m": z })
}

fn map_request(dem: Value) -> Value {
    json!({
        "vehicle": { "preset": "bv206_class" },
        "soil": { "preset": "dry_sand" },
        "model": { "preset": "physical", "shear_law": "fjh" },
        "dem": dem,
        "directions": { "count": 8 },
        "motion": { "curvature_per_m": 0, "speed_m_per_s": 2 }
    })
}

fn solve_request(slope_deg: f64, heading_deg: f64) -> Value {
    json!({
        "vehicle": { "preset": "bv206_class" },
        "terrain": { "slope_deg": slope_deg, "soil": { "preset": "dry_sand" } },
        "operating_point": { "heading_deg": heading_deg, "curvature_per_m": 0, "speed_m_per_s": 2 },
        "model": { "preset": "physical", "shear_law": "fjh" }
    })
}

/// A tilted plane of any aspect: every interior cell has the plane's slope and aspect to
/// 1e-9°, every edge cell is unknown, and every (cell, direction) is `/v1/solve` at the
/// lattice point (slope to 0.1°, heading `(U − A) mod 360` to 1°), bit for bit. A second
/// identical map solves nothing.
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_tilted_plane_maps_to_the_single_solves() {
    let s = spawn(|_| {}).await;
    for (slope, up) in [(12.3456, 37.0), (7.0, 200.0), (22.0, 305.3)] {
        let (rows, cols) = (5, 6);
        let req = map_request(plane_dem(rows, cols, slope, up));
        let r = post(&s, "/v1/terrain/map", &req).await;
        assert_eq!(r.status(), 200);
        let m: Value = r.json().await.unwrap();
        assert_eq!(m["grid"]["rows"], rows);
        assert_eq!(m["grid"]["crs"], "EPSG:32633");
        assert_eq!(m["cost"], "traction_effort");
        let dirs: Vec<f64> = serde_json::from_value(m["directions_deg"].clone()).unwrap();
        assert_eq!(dirs, [0.0, 45.0, 90.0, 135.0, 180.0, 225.0, 270.0, 315.0]);
        let aspect = (up + 180.0) % 360.0;
        let mut compared = 0;
        for k in 0..rows * cols {
            let (row, col) = (k / cols, k % cols);
            let edge = row == 0 || col == 0 || row == rows - 1 || col == cols - 1;
            if edge {
                assert!(m["slope_deg"][k].is_null(), "cell {k}");
                for l in m["layers"].as_array().unwrap() {
                    assert!(l["status"][k].is_null() && l["cost"][k].is_null());
                }
                continue;
            }
            let got_slope = m["slope_deg"][k].as_f64().unwrap();
            let got_aspect = m["aspect_deg"][k].as_f64().unwrap();
            assert!((got_slope - slope).abs() < 1e-9, "{got_slope} vs {slope}");
            assert!(
                (got_aspect - aspect).abs() < 1e-9,
                "{got_aspect} vs {aspect}"
            );
        }
        // The lattice point of every direction (all interior cells share it on a plane).
        let lattice_slope = (slope * 10.0).round() / 10.0;
        for (d, l) in m["layers"].as_array().unwrap().iter().enumerate() {
            assert_eq!(l["direction_deg"].as_f64().unwrap(), dirs[d]);
            let mut heading = ((up - dirs[d]).rem_euclid(360.0)).round();
            if heading >= 360.0 {
                heading = 0.0;
            }
            let single: Value = post(&s, "/v1/solve", &solve_request(lattice_slope, heading))
                .await
                .json()
                .await
                .unwrap();
            let want_cost = single["feasible"].as_bool().unwrap().then(|| {
                single["vehicle"]["total_tractive_force_n"]
                    .as_f64()
                    .unwrap()
                    .abs()
                    / MG
            });
            for k in 0..rows * cols {
                if l["status"][k].is_null() {
                    continue;
                }
                assert_eq!(
                    l["status"][k], single["status"],
                    "slope {slope} dir {d} cell {k}"
                );
                assert_eq!(
                    l["cost"][k].as_f64(),
                    want_cost,
                    "slope {slope} dir {d} cell {k}"
                );
                compared += 1;
            }
        }
        assert_eq!(compared, 8 * (rows - 2) * (cols - 2));
        let st = &m["stats"];
        assert_eq!(st["cells"], rows * cols);
        assert_eq!(st["lattice_points"], 8, "{st}");
        // The single solves above went through the same cache: the map is now all hits.
        let again: Value = post(&s, "/v1/terrain/map", &req)
            .await
            .json()
            .await
            .unwrap();
        assert_eq!(again["stats"]["solved"], 0, "{}", again["stats"]);
        assert_eq!(again["stats"]["cache_hits"], 8);
        assert_eq!(again["layers"], m["layers"]);
        let sum = &m["summary"];
        assert_eq!(sum["known_cells"], (rows - 2) * (cols - 2));
        assert_eq!(sum["unknown_cells"], 2 * rows + 2 * cols - 4);
    }
}

/// A first map solves its lattice points, and a map of the same plane shifted elsewhere solves
/// none of them again.
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_second_map_of_the_same_ground_solves_nothing() {
    let s = spawn(|_| {}).await;
    let req = map_request(plane_dem(4, 4, 9.0, 90.0));
    let first: Value = post(&s, "/v1/terrain/map", &req)
        .await
        .json()
        .await
        .unwrap();
    assert_eq!(first["stats"]["solved"], 8, "{}", first["stats"]);
    assert_eq!(first["stats"]["cache_hits"], 0);
    let mut moved = req.clone();
    moved["dem"]["origin"] = json!([0, 0]);
    let second: Value = post(&s, "/v1/terrain/map", &moved)
        .await
        .json()
        .await
        .unwrap();
    assert_eq!(second["stats"]["solved"], 0);
    assert_eq!(second["layers"], first["layers"]);
}

/// Bad inputs are 400s naming their field.
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn bad_map_requests_name_the_field() {
    let server = spawn(|c| c.max_map_cells = 1000).await;
    let s = &server;
    let field = |v: Value| async move {
        let r = post(s, "/v1/terrain/map", &v).await;
        assert_eq!(r.status(), 400);
        let e: Value = r.json().await.unwrap();
        e["violations"][0]["field"].as_str().unwrap().to_string()
    };
    let small = json!({ "rows": 2, "cols": 2, "cell_size_m": [10, 10], "origin": [0, 0],
                        "elevation_m": [1, 2, 3, 4] });
    assert_eq!(field(map_request(small)).await, "dem.rows");
    let mut coulomb = map_request(plane_dem(4, 4, 5.0, 0.0));
    coulomb["model"] = json!({ "preset": "physical" });
    assert_eq!(field(coulomb).await, "model.shear_law");
    let mut dirs = map_request(plane_dem(4, 4, 5.0, 0.0));
    dirs["directions"] = json!({ "count": 0 });
    assert_eq!(field(dirs).await, "directions.count");
    // 20 × 20 cells × 8 directions is over this server's 1000.
    assert_eq!(field(map_request(plane_dem(20, 20, 5.0, 0.0))).await, "dem");
    let mut nan = map_request(plane_dem(4, 4, 5.0, 0.0));
    nan["dem"]["cell_size_m"] = json!([10, -1]);
    assert_eq!(field(nan).await, "dem.cell_size_m");
}

/// Cliffs beyond the model's 60° are `slide` without a solve; flat cells use heading 0.
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn cliffs_slide_and_flats_have_one_heading() {
    let s = spawn(|_| {}).await;
    let cliff: Value = post(
        &s,
        "/v1/terrain/map",
        &map_request(plane_dem(3, 3, 70.0, 0.0)),
    )
    .await
    .json()
    .await
    .unwrap();
    assert_eq!(
        cliff["stats"]["beyond_slope_range"],
        cliff["stats"]["lattice_points"]
    );
    for l in cliff["layers"].as_array().unwrap() {
        assert_eq!(l["status"][4], "slide");
    }
    let flat: Value = post(
        &s,
        "/v1/terrain/map",
        &map_request(plane_dem(3, 3, 0.0, 0.0)),
    )
    .await
    .json()
    .await
    .unwrap();
    assert_eq!(flat["stats"]["lattice_points"], 1, "{}", flat["stats"]);
    assert_eq!(flat["summary"]["passable_all_directions"], 1);
}
