//! Soil per cell (terrain §3) against the running server and the binary: a map with a soil
//! map answers each cell as the single-soil map of its class does, bit for bit (and, after
//! those, solves nothing); class 0 is unknown; the GeoTIFF soil map (multipart, gRPC, CLI)
//! equals the inline classes; a route takes the soil of the cell each sample lies in; a class
//! missing from the legend, a soil map on another grid or of another sample type, and
//! `soil` with `soil_classes` are 400 naming their field.

mod common;

use common::server::{grpc, post, spawn, url};
use serde_json::{Value, json};
use slopesteer::terrain::geotiff_out::{Bands, encode};
use slopesteer::terrain::grid::{Grid, Units};

const ROWS: usize = 6;
const COLS: usize = 8;
const ORIGIN: [f64; 2] = [400_000.0, 5_000_000.0];
const SAND: u8 = 3;
const CLAY: u8 = 7;
/// An interior cell of unknown soil (class 0).
const UNKNOWN_CELL: usize = 2 * COLS + 2;

/// A plane of 16° rising toward azimuth 100°, float32 values.
fn elevations() -> Vec<f64> {
    let (t, up) = (16f64.to_radians().tan(), 100f64.to_radians());
    let mut z = Vec::new();
    for r in 0..ROWS {
        for c in 0..COLS {
            let (x, y) = (10.0 * c as f64, -10.0 * r as f64);
            z.push((500.0 + t * (x * up.sin() + y * up.cos())) as f32 as f64);
        }
    }
    z
}

/// West half sand, east half clay, one interior cell unknown.
fn classes() -> Vec<u8> {
    (0..ROWS * COLS)
        .map(|i| {
            if i == UNKNOWN_CELL {
                0
            } else if i % COLS < COLS / 2 {
                SAND
            } else {
                CLAY
            }
        })
        .collect()
}

fn grid(values: Vec<Option<f64>>) -> Grid {
    Grid {
        rows: ROWS,
        cols: COLS,
        cell_size: [10.0, 10.0],
        origin: ORIGIN,
        crs: Some("EPSG:32633".into()),
        units: Units::Metres,
        elevation: values,
    }
}

fn dem_json() -> Value {
    json!({ "rows": ROWS, "cols": COLS, "cell_size_m": [10, 10], "origin": ORIGIN,
            "crs": "EPSG:32633", "elevation_m": elevations() })
}

fn dem_tiff() -> Vec<u8> {
    let z = elevations();
    let band = vec![z.iter().map(|v| *v as f32).collect::<Vec<f32>>()];
    encode(
        &grid(z.iter().map(|v| Some(*v)).collect()),
        Bands::F32(&band),
        None,
    )
    .unwrap()
}

fn soil_tiff(cols: usize) -> Vec<u8> {
    let mut g = grid(vec![Some(0.0); ROWS * cols]);
    g.cols = cols;
    let band = vec![
        (0..ROWS * cols)
            .map(|i| classes()[i % (ROWS * COLS)])
            .collect::<Vec<u8>>(),
    ];
    encode(&g, Bands::U8(&band), None).unwrap()
}

fn legend() -> Value {
    json!({ SAND.to_string(): { "preset": "dry_sand" },
            CLAY.to_string(): { "preset": "lean_clay_22" } })
}

fn map_request(soil: Value) -> Value {
    let mut r = json!({
        "vehicle": { "preset": "bv206_class" },
        "model": { "preset": "physical", "shear_law": "fjh" },
        "dem": dem_json(),
        "directions": { "count": 8 },
        "motion": { "curvature_per_m": 0, "speed_m_per_s": 2 }
    });
    for (k, v) in soil.as_object().unwrap() {
        r[k] = v.clone();
    }
    r
}

fn multipart(parts: &[(&str, Vec<u8>)]) -> (String, Vec<u8>) {
    let boundary = "soil-map-test-boundary";
    let mut body = Vec::new();
    for (name, bytes) in parts {
        body.extend_from_slice(
            format!(
                "--{boundary}\r\ncontent-disposition: form-data; name=\"{name}\"; \
                 filename=\"{name}\"\r\ncontent-type: application/octet-stream\r\n\r\n"
            )
            .as_bytes(),
        );
        body.extend_from_slice(bytes);
        body.extend_from_slice(b"\r\n");
    }
    body.extend_from_slice(format!("--{boundary}--\r\n").as_bytes());
    (format!("multipart/form-data; boundary={boundary}"), body)
}

async fn post_multipart(
    s: &slopesteer::api::server::Running,
    path: &str,
    parts: &[(&str, Vec<u8>)],
) -> reqwest::Response {
    let (ct, body) = multipart(parts);
    reqwest::Client::new()
        .post(url(s, path))
        .header("content-type", ct)
        .body(body)
        .send()
        .await
        .unwrap()
}

fn field(e: &Value) -> String {
    e["violations"][0]["field"]
        .as_str()
        .unwrap_or("")
        .to_string()
}

/// Each known cell of the soil map is the single-soil map of its class at that cell, bit for
/// bit; the unknown-class cell is unknown in every direction (its slope is still reported); the
/// map after the two single-soil maps solves nothing; the GeoTIFF soil map as a multipart part
/// and over gRPC gives the same layers.
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn each_cell_answers_as_its_soil() {
    let s = spawn(|_| {}).await;
    let single = |preset: &str| map_request(json!({ "soil": { "preset": preset } }));
    let sand: Value = post(&s, "/v1/terrain/map", &single("dry_sand"))
        .await
        .json()
        .await
        .unwrap();
    let clay: Value = post(&s, "/v1/terrain/map", &single("lean_clay_22"))
        .await
        .json()
        .await
        .unwrap();
    let inline = map_request(json!({ "soil_classes": legend(), "soil_map": classes() }));
    let r = post(&s, "/v1/terrain/map", &inline).await;
    assert_eq!(r.status(), 200);
    let m: Value = r.json().await.unwrap();
    assert_eq!(
        m["stats"]["solved"], 0,
        "every point was solved by the single-soil maps"
    );
    assert!(m["stats"]["cache_hits"].as_u64().unwrap() > 0);
    let cls = classes();
    let (mut from_sand, mut from_clay, mut differ) = (0, 0, 0);
    for d in 0..8 {
        for (i, class) in cls.iter().enumerate() {
            let got = (&m["layers"][d]["status"][i], &m["layers"][d]["cost"][i]);
            let of = |a: &Value| {
                (
                    a["layers"][d]["status"][i].clone(),
                    a["layers"][d]["cost"][i].clone(),
                )
            };
            let (ss, sc) = of(&sand);
            let (cs, cc) = of(&clay);
            match *class {
                0 => assert_eq!(got, (&Value::Null, &Value::Null), "unknown soil, cell {i}"),
                SAND => {
                    assert_eq!((got.0, got.1), (&ss, &sc), "sand cell {i} direction {d}");
                    from_sand += usize::from(!ss.is_null());
                }
                _ => {
                    assert_eq!((got.0, got.1), (&cs, &cc), "clay cell {i} direction {d}");
                    from_clay += usize::from(!cs.is_null());
                }
            }
            differ += usize::from(!ss.is_null() && (ss, sc) != (cs, cc));
        }
    }
    assert!(from_sand > 0 && from_clay > 0, "{from_sand} {from_clay}");
    assert!(differ > 0, "the two soils answer differently somewhere");
    assert!(
        m["slope_deg"][UNKNOWN_CELL].is_number(),
        "the slope is known"
    );
    let interior = (ROWS - 2) * (COLS - 2);
    assert_eq!(m["summary"]["known_cells"], interior - 1);
    assert_eq!(m["summary"]["unknown_cells"], ROWS * COLS - interior + 1);

    // The same soil map as a uint8 GeoTIFF part, with the DEM as a GeoTIFF part.
    let mut req = inline.clone();
    req.as_object_mut().unwrap().remove("dem");
    req.as_object_mut().unwrap().remove("soil_map");
    let r = post_multipart(
        &s,
        "/v1/terrain/map",
        &[
            ("request", req.to_string().into_bytes()),
            ("dem", dem_tiff()),
            ("soil_map", soil_tiff(COLS)),
        ],
    )
    .await;
    assert_eq!(r.status(), 200);
    let up: Value = r.json().await.unwrap();
    assert_eq!(up["layers"], m["layers"]);

    // gRPC: the legend and the classes inline, and the GeoTIFF.
    use slopesteer::pb;
    let mut c = grpc(&s).await;
    let soil = |p: &str| pb::Soil {
        preset: Some(p.into()),
        ..Default::default()
    };
    for soil_map in [
        pb::terrain_map_request::SoilMap::SoilMapClasses(pb::SoilClasses {
            classes: cls.iter().map(|c| *c as u32).collect(),
        }),
        pb::terrain_map_request::SoilMap::SoilMapGeotiff(soil_tiff(COLS)),
    ] {
        let r = pb::TerrainMapRequest {
            vehicle: Some(pb::Vehicle {
                preset: Some("bv206_class".into()),
                ..Default::default()
            }),
            model: Some(pb::Model {
                preset: Some("physical".into()),
                shear_law: pb::ShearLaw::Fjh as i32,
                ..Default::default()
            }),
            dem: Some(pb::terrain_map_request::Dem::DemGeotiff(dem_tiff())),
            directions: Some(pb::Directions {
                count: Some(8),
                azimuths_deg: vec![],
            }),
            motion: Some(pb::Motion {
                curvature_per_m: Some(0.0),
                speed_m_per_s: Some(2.0),
                ..Default::default()
            }),
            soil_classes: [
                (SAND as u32, soil("dry_sand")),
                (CLAY as u32, soil("lean_clay_22")),
            ]
            .into_iter()
            .collect(),
            soil_map: Some(soil_map),
            ..Default::default()
        };
        let mut stream = c.terrain_map(r).await.unwrap().into_inner();
        let mut statuses = vec![Vec::new(); 8];
        for _ in 0..100 {
            let Some(msg) = stream.message().await.unwrap() else {
                break;
            };
            if let Some(pb::terrain_map_chunk::Chunk::Rows(b)) = msg.chunk {
                for (d, l) in b.layers.iter().enumerate() {
                    statuses[d].extend(l.status.iter().copied());
                }
            }
        }
        for d in 0..8 {
            assert_eq!(statuses[d].len(), ROWS * COLS);
            for i in 0..ROWS * COLS {
                assert_eq!(
                    statuses[d][i] == 255,
                    m["layers"][d]["status"][i].is_null(),
                    "{d} {i}"
                );
            }
            assert_eq!(statuses[d][UNKNOWN_CELL], 255);
        }
    }
}

/// A route across the soil boundary: each sample's answer is the single-soil route's at that
/// sample for the soil of the cell it lies in; a sample on the unknown-class cell is unknown.
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_route_takes_the_soil_under_each_sample() {
    let s = spawn(|_| {}).await;
    // West to east along row 2 (through the unknown cell at column 2), cell centres' row.
    let y = ORIGIN[1] - 25.0;
    let route = |soil: Value| {
        let mut r = json!({
            "vehicle": { "preset": "bv206_class" },
            "model": { "preset": "physical", "shear_law": "fjh" },
            "dem": dem_json(),
            "route": { "type": "LineString", "coordinates": [[ORIGIN[0] + 12.0, y], [ORIGIN[0] + 68.0, y]] },
            "speed_m_per_s": 2, "sample_spacing_m": 4
        });
        for (k, v) in soil.as_object().unwrap() {
            r[k] = v.clone();
        }
        r
    };
    let mut answers = Vec::new();
    for soil in [
        json!({ "soil": { "preset": "dry_sand" } }),
        json!({ "soil": { "preset": "lean_clay_22" } }),
        json!({ "soil_classes": legend(), "soil_map": classes() }),
    ] {
        let r = post(&s, "/v1/terrain/route", &route(soil)).await;
        assert_eq!(r.status(), 200);
        answers.push(r.json::<Value>().await.unwrap());
    }
    let (sand, clay, mixed) = (&answers[0], &answers[1], &answers[2]);
    let points = |a: &Value| -> Vec<Value> {
        a["features"]
            .as_array()
            .unwrap()
            .iter()
            .filter(|f| f["geometry"]["type"] == "Point")
            .cloned()
            .collect()
    };
    let (ps, pc, pm) = (points(sand), points(clay), points(mixed));
    assert_eq!(ps.len(), pm.len());
    let mut seen = [0usize; 3];
    for k in 0..pm.len() {
        let x = pm[k]["geometry"]["coordinates"][0].as_f64().unwrap();
        let col = ((x - ORIGIN[0]) / 10.0).floor() as usize;
        let class = classes()[2 * COLS + col];
        let props = &pm[k]["properties"];
        let want = match class {
            0 => {
                assert_eq!(props["status"], "unknown", "sample {k} at column {col}");
                seen[0] += 1;
                continue;
            }
            SAND => {
                seen[1] += 1;
                &ps[k]["properties"]
            }
            _ => {
                seen[2] += 1;
                &pc[k]["properties"]
            }
        };
        // The geometry and the status are the same bits. The numbers are the same equilibrium
        // to the solver's tolerance: a route's samples are solved as chains (each from its
        // predecessor's state), and the mixed route's predecessors are not the pure one's.
        for key in ["status", "heading_deg"] {
            assert_eq!(props[key], want[key], "sample {k} {key}");
        }
        for key in ["traction_effort", "margins"] {
            same_numbers(&props[key], &want[key], k);
        }
    }
    assert!(seen.iter().all(|n| *n > 0), "{seen:?}");
    let line = &mixed["features"].as_array().unwrap().last().unwrap()["properties"];
    assert_eq!(
        line["feasible"], false,
        "the unknown sample makes the route infeasible"
    );
}

/// Equal JSON, numbers to the solver's tolerance (1e-6 relative, as route samples against
/// single solves in tests/terrain_route.rs), objects key by key, everything else exactly.
fn same_numbers(a: &Value, b: &Value, sample: usize) {
    match (a, b) {
        (Value::Number(x), Value::Number(y)) => {
            let (x, y) = (x.as_f64().unwrap(), y.as_f64().unwrap());
            assert!(
                (x - y).abs() <= 1e-6 * x.abs().max(y.abs()).max(1.0),
                "sample {sample}: {x} vs {y}"
            );
        }
        (Value::Object(x), Value::Object(y)) => {
            assert_eq!(
                x.keys().collect::<Vec<_>>(),
                y.keys().collect::<Vec<_>>(),
                "sample {sample}"
            );
            for (k, v) in x {
                same_numbers(v, &y[k], sample);
            }
        }
        _ => assert_eq!(a, b, "sample {sample}"),
    }
}

/// Bad soil maps name their field.
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn bad_soil_maps_name_their_field() {
    let s = spawn(|_| {}).await;
    let bad = |soil: Value| async {
        let r = post(&s, "/v1/terrain/map", &map_request(soil)).await;
        assert_eq!(r.status(), 400);
        field(&r.json::<Value>().await.unwrap())
    };
    let mut missing = classes();
    missing[9] = 9;
    assert_eq!(
        bad(json!({ "soil_classes": legend(), "soil_map": missing })).await,
        "soil_classes.9"
    );
    assert_eq!(
        bad(json!({ "soil": { "preset": "dry_sand" }, "soil_classes": legend(), "soil_map": classes() })).await,
        "soil"
    );
    assert_eq!(bad(json!({ "soil_classes": legend() })).await, "soil_map");
    assert_eq!(
        bad(json!({ "soil": { "preset": "dry_sand" }, "soil_map": classes() })).await,
        "soil_classes"
    );
    assert_eq!(
        bad(json!({ "soil_classes": legend(), "soil_map": [3, 7] })).await,
        "soil_map"
    );
    assert_eq!(
        bad(json!({ "soil_classes": { "0": { "preset": "dry_sand" } }, "soil_map": classes() }))
            .await,
        "soil_classes.0"
    );
    assert_eq!(
        bad(json!({ "soil_classes": { "3": { "preset": "moon_dust" }, "7": { "preset": "dry_sand" } },
                    "soil_map": classes() }))
        .await,
        "soil_classes.3.preset"
    );
    // GeoTIFF soil maps: another grid, another sample type.
    let mut req = map_request(json!({ "soil_classes": legend() }));
    req.as_object_mut().unwrap().remove("dem");
    for (soil_map, why) in [(soil_tiff(COLS + 1), "other grid"), (dem_tiff(), "float32")] {
        let r = post_multipart(
            &s,
            "/v1/terrain/map",
            &[
                ("request", req.to_string().into_bytes()),
                ("dem", dem_tiff()),
                ("soil_map", soil_map),
            ],
        )
        .await;
        assert_eq!(r.status(), 400, "{why}");
        let e: Value = r.json().await.unwrap();
        assert_eq!(field(&e), "soil_map", "{why}: {e}");
    }
}

/// `slopesteer map --soil-map` and `slopesteer route --soil-map` answer what the server answers.
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn the_cli_takes_a_soil_map_file() {
    let s = spawn(|_| {}).await;
    let dir = std::env::temp_dir().join(format!("slopesteer-soil-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let (dem, soils, req_path) = (
        dir.join("dem.tif"),
        dir.join("soils.tif"),
        dir.join("req.json"),
    );
    std::fs::write(&dem, dem_tiff()).unwrap();
    std::fs::write(&soils, soil_tiff(COLS)).unwrap();
    let mut req = map_request(json!({ "soil_classes": legend() }));
    req.as_object_mut().unwrap().remove("dem");
    std::fs::write(&req_path, req.to_string()).unwrap();
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_slopesteer"))
        .args([
            "map",
            dem.to_str().unwrap(),
            "--request",
            req_path.to_str().unwrap(),
        ])
        .args(["--soil-map", soils.to_str().unwrap()])
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let cli: Value = serde_json::from_slice(&out.stdout).unwrap();
    let http: Value = post(
        &s,
        "/v1/terrain/map",
        &map_request(json!({ "soil_classes": legend(), "soil_map": classes() })),
    )
    .await
    .json()
    .await
    .unwrap();
    assert_eq!(cli["layers"], http["layers"]);
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_slopesteer"))
        .args([
            "map",
            dem.to_str().unwrap(),
            "--request",
            req_path.to_str().unwrap(),
        ])
        .output()
        .unwrap();
    assert_eq!(
        out.status.code(),
        Some(2),
        "soil_classes without a soil map"
    );
    assert!(
        String::from_utf8_lossy(&out.stdout).contains("soil_map")
            || String::from_utf8_lossy(&out.stderr).contains("soil_map")
    );
    let _ = std::fs::remove_dir_all(&dir);
}
