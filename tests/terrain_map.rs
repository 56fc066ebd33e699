//! The map query (terrain §4, §6) against the running server and the binary: a tilted plane's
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
/// A map past its deadline (terrain §8) is 504 with how far it got (`progress: { done,
/// total }`, lattice points) and `retry-after`; the points it answered stay cached, so the same
/// request again, with a deadline that lets it finish, answers at least those from the cache.
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_map_past_its_deadline_says_how_far_it_got_and_resumes() {
    let s = spawn(|c| c.request_timeout_ms = 150).await;
    // A bumpy 24 × 24 grid of slopes up to about 30° in 16 directions: seconds of solves.
    let (rows, cols) = (24, 24);
    let z = common::bumpy_elevations(rows, cols);
    let mut req = map_request(json!({ "rows": rows, "cols": cols, "cell_size_m": [10, 10],
        "origin": [400000, 5000000], "crs": "EPSG:32633", "elevation_m": z }));
    req["directions"] = json!({ "count": 16 });
    let r = post(&s, "/v1/terrain/map", &req).await;
    assert_eq!(r.status(), 504);
    assert_eq!(r.headers()["retry-after"], "1");
    let e: Value = r.json().await.unwrap();
    assert_eq!(e["error"], "deadline_exceeded");
    let (done, total) = (
        e["progress"]["done"].as_u64().unwrap(),
        e["progress"]["total"].as_u64().unwrap(),
    );
    assert!(done < total, "{e}");
    assert!(e["message"].as_str().unwrap().contains("resumes"), "{e}");
    let r = reqwest::Client::new()
        .post(common::server::url(&s, "/v1/terrain/map"))
        .header("x-request-timeout-ms", "300000")
        .json(&req)
        .send()
        .await
        .unwrap();
    assert_eq!(r.status(), 200);
    let m: Value = r.json().await.unwrap();
    assert_eq!(m["stats"]["lattice_points"].as_u64(), Some(total));
    let hits = m["stats"]["cache_hits"].as_u64().unwrap();
    let beyond = m["stats"]["beyond_slope_range"].as_u64().unwrap();
    assert!(
        hits + beyond >= done,
        "resumed: {hits} hits + {beyond} beyond the range, {done} done"
    );
}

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

/// A `multipart/form-data` body with the given parts (name, content type, bytes).
fn multipart(parts: &[(&str, &str, Vec<u8>)]) -> (String, Vec<u8>) {
    let boundary = "slopesteer-test-boundary-7f3a";
    let mut body = Vec::new();
    for (name, ct, bytes) in parts {
        body.extend_from_slice(
            format!(
                "--{boundary}\r\nContent-Disposition: form-data; name=\"{name}\"; filename=\"{name}\"\r\nContent-Type: {ct}\r\n\r\n"
            )
            .as_bytes(),
        );
        body.extend_from_slice(bytes);
        body.extend_from_slice(b"\r\n");
    }
    body.extend_from_slice(format!("--{boundary}--\r\n").as_bytes());
    (format!("multipart/form-data; boundary={boundary}"), body)
}

/// The DEM of [`plane_dem`] as a float32 GeoTIFF (our writer; GDAL reads it in terrain_gdal).
fn plane_tiff(dem: &Value) -> Vec<u8> {
    use slopesteer::terrain::geotiff_out::{Bands, encode};
    use slopesteer::terrain::grid::{Grid, Units};
    let z: Vec<f64> = serde_json::from_value(dem["elevation_m"].clone()).unwrap();
    let rows = dem["rows"].as_u64().unwrap() as usize;
    let cols = dem["cols"].as_u64().unwrap() as usize;
    let g = Grid {
        rows,
        cols,
        cell_size: [10.0, 10.0],
        origin: [400_000.0, 5_000_000.0],
        crs: Some("EPSG:32633".into()),
        units: Units::Metres,
        elevation: z.iter().map(|v| Some(*v as f32 as f64)).collect(),
    };
    let band = vec![z.iter().map(|v| *v as f32).collect::<Vec<f32>>()];
    encode(&g, Bands::F32(&band), None).unwrap()
}

async fn post_raw(
    s: &slopesteer::api::server::Running,
    path: &str,
    content_type: &str,
    accept: &str,
    body: Vec<u8>,
) -> reqwest::Response {
    reqwest::Client::new()
        .post(common::server::url(s, path))
        .header("content-type", content_type)
        .header("accept", accept)
        .body(body)
        .send()
        .await
        .unwrap()
}

/// Every answer format of terrain §4 by `Accept`, and the DEM as a multipart GeoTIFF part:
/// the JSON equals the inline grid's; the GeoTIFF is a TIFF; the nav2 zip holds a PGM + YAML
/// per direction plus `any` and `all`, read by map_server's rules (origin at the lower-left
/// corner, raw values: 0–99 cost, 100 lethal, 255 unknown); the PNG decodes to the grid with a
/// legend below.
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn every_format_and_the_multipart_upload() {
    let s = spawn(|_| {}).await;
    // A plane steep enough that some directions are infeasible (slide) and some not.
    let mut dem = plane_dem(6, 7, 24.0, 100.0);
    // The GeoTIFF is float32: the inline grid carries the same values.
    let z: Vec<f64> = serde_json::from_value(dem["elevation_m"].clone()).unwrap();
    dem["elevation_m"] = json!(z.iter().map(|v| *v as f32 as f64).collect::<Vec<f64>>());
    let mut req = map_request(dem.clone());
    let inline: Value = post(&s, "/v1/terrain/map", &req)
        .await
        .json()
        .await
        .unwrap();
    req.as_object_mut().unwrap().remove("dem");
    let tiff = plane_tiff(&dem);
    let parts = |extra: Option<(&'static str, Vec<u8>)>| {
        let mut p = vec![
            ("request", "application/json", req.to_string().into_bytes()),
            ("dem", "image/tiff", tiff.clone()),
        ];
        if let Some((name, bytes)) = extra {
            p.push((name, "application/octet-stream", bytes));
        }
        multipart(&p)
    };
    let (ct, body) = parts(None);
    let r = post_raw(&s, "/v1/terrain/map", &ct, "application/json", body).await;
    assert_eq!(r.status(), 200);
    let up: Value = r.json().await.unwrap();
    assert_eq!(
        up["layers"], inline["layers"],
        "multipart GeoTIFF = inline grid"
    );
    assert_eq!(up["slope_deg"], inline["slope_deg"]);
    let statuses: Vec<&str> = inline["layers"]
        .as_array()
        .unwrap()
        .iter()
        .map(|l| l["status"][8].as_str().unwrap())
        .collect();
    assert!(
        statuses.contains(&"ok") && statuses.iter().any(|s| *s != "ok"),
        "{statuses:?}"
    );

    let (ct, body) = parts(None);
    let r = post_raw(&s, "/v1/terrain/map", &ct, "image/tiff", body).await;
    assert_eq!(r.headers()["content-type"], "image/tiff");
    assert_eq!(&r.bytes().await.unwrap()[..4], b"II*\0");

    let (ct, body) = parts(None);
    let r = post_raw(&s, "/v1/terrain/map", &ct, "application/zip", body).await;
    assert_eq!(r.headers()["content-type"], "application/zip");
    let bytes = r.bytes().await.unwrap().to_vec();
    let mut zip = zip::ZipArchive::new(std::io::Cursor::new(bytes)).unwrap();
    let names: Vec<String> = zip.file_names().map(|n| n.unwrap().to_string()).collect();
    assert_eq!(names.len(), 2 * (8 + 2), "{names:?}");
    let read = |zip: &mut zip::ZipArchive<std::io::Cursor<Vec<u8>>>, name: &str| {
        use std::io::Read;
        let mut v = Vec::new();
        zip.by_name(name).unwrap().read_to_end(&mut v).unwrap();
        v
    };
    let (lo, hi) = {
        let r = &inline["summary"]["cost_range"];
        (r[0].as_f64().unwrap(), r[1].as_f64().unwrap())
    };
    for d in 0..8 {
        let yaml = String::from_utf8(read(&mut zip, &format!("dir_{d:03}.yaml"))).unwrap();
        let y: serde_json::Map<String, Value> = yaml
            .lines()
            .filter_map(|l| l.split_once(": "))
            .map(|(k, v)| (k.to_string(), json!(v)))
            .collect();
        assert_eq!(y["image"], format!("dir_{d:03}.pgm"));
        assert_eq!(y["mode"], "raw");
        assert_eq!(y["resolution"], "10");
        // Lower-left corner: y_north − rows × dy.
        assert_eq!(y["origin"], "[400000, 4999940, 0.0]");
        let pgm = read(&mut zip, &format!("dir_{d:03}.pgm"));
        let header = b"P5\n7 6\n255\n";
        assert_eq!(&pgm[..header.len()], header);
        let raw = &pgm[header.len()..];
        assert_eq!(raw.len(), 42);
        let layer = &inline["layers"][d];
        for (k, v) in raw.iter().enumerate() {
            let want = match (layer["status"][k].as_str(), layer["cost"][k].as_f64()) {
                (None, _) => 255,
                (Some(_), None) => 100,
                (Some(_), Some(c)) => ((c - lo) / (hi - lo) * 99.0).round() as u8,
            };
            assert_eq!(*v, want, "dir {d} cell {k}");
        }
    }
    for name in ["any.pgm", "all.pgm", "any.yaml", "all.yaml"] {
        assert!(!read(&mut zip, name).is_empty(), "{name}");
    }

    let (ct, body) = parts(None);
    let r = post_raw(&s, "/v1/terrain/map", &ct, "image/png", body).await;
    assert_eq!(r.headers()["content-type"], "image/png");
    let png = r.bytes().await.unwrap().to_vec();
    let dec = png::Decoder::new(std::io::Cursor::new(png));
    let info = dec.read_info().unwrap().info().clone();
    // Small grids are drawn 32 px per cell, at least 420 px wide; a legend strip below.
    assert_eq!(info.width, 420);
    assert_eq!(info.height, 6 * 32 + 56);

    // Bad parts name themselves.
    let (ct, body) = parts(Some(("soil_map", vec![1, 2, 3])));
    let e: Value = post_raw(&s, "/v1/terrain/map", &ct, "application/json", body)
        .await
        .json()
        .await
        .unwrap();
    assert_eq!(e["violations"][0]["field"], "soil_map", "{e}");
    let png_dem = multipart(&[
        ("request", "application/json", req.to_string().into_bytes()),
        ("dem", "image/png", b"\x89PNG\r\n\x1a\n0000".to_vec()),
    ]);
    let r = post_raw(
        &s,
        "/v1/terrain/map",
        &png_dem.0,
        "application/json",
        png_dem.1,
    )
    .await;
    assert_eq!(r.status(), 400);
    let e: Value = r.json().await.unwrap();
    assert_eq!(e["violations"][0]["field"], "dem", "{e}");
    let no_dem = multipart(&[("request", "application/json", req.to_string().into_bytes())]);
    let e: Value = post_raw(
        &s,
        "/v1/terrain/map",
        &no_dem.0,
        "application/json",
        no_dem.1,
    )
    .await
    .json()
    .await
    .unwrap();
    assert_eq!(e["violations"][0]["field"], "dem", "{e}");
}

/// A multipart body takes each part once (a second `dem` is refused naming it, not decoded
/// twice), and an unknown part's name comes back cut to 64 characters, however long it is.
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn multipart_parts_once_each_and_short_errors() {
    let s = spawn(|_| {}).await;
    let mut dem = plane_dem(6, 7, 10.0, 100.0);
    let z: Vec<f64> = serde_json::from_value(dem["elevation_m"].clone()).unwrap();
    dem["elevation_m"] = json!(z.iter().map(|v| *v as f32 as f64).collect::<Vec<f64>>());
    let mut req = map_request(dem.clone());
    req.as_object_mut().unwrap().remove("dem");
    let tiff = plane_tiff(&dem);
    let request = ("request", "application/json", req.to_string().into_bytes());
    let (ct, body) = multipart(&[
        request.clone(),
        ("dem", "image/tiff", tiff.clone()),
        ("dem", "image/tiff", tiff.clone()),
    ]);
    let r = post_raw(&s, "/v1/terrain/map", &ct, "application/json", body).await;
    assert_eq!(r.status(), 400);
    let e: Value = r.json().await.unwrap();
    assert_eq!(e["violations"][0]["field"], "dem", "{e}");
    let long = "x".repeat(1 << 20);
    let (ct, body) = multipart(&[request, (long.as_str(), "text/plain", b"1".to_vec())]);
    let r = post_raw(&s, "/v1/terrain/map", &ct, "application/json", body).await;
    assert_eq!(r.status(), 400);
    let text = r.text().await.unwrap();
    assert!(text.len() < 1024, "{} bytes of error", text.len());
    assert!(
        text.contains(&"x".repeat(64)) && !text.contains(&"x".repeat(65)),
        "{text}"
    );
}
