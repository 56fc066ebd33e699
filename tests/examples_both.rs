//! Every example request under `examples/` through both transports: each is sent as
//! it is to its HTTP route and, rewritten into protobuf by the JSON mapping rules docs/api.md
//! states (same field names, enums as `PREFIX_WORD`), to its gRPC method; the answers agree.
//! A new example without a route here fails the test, so the walk stays complete.

mod common;

use common::server::{grpc, spawn, url};
use serde_json::Value;
use slopesteer::pb;

fn f(v: &Value, k: &str) -> Option<f64> {
    v.get(k).and_then(Value::as_f64)
}

fn text(v: &Value, k: &str) -> Option<String> {
    v.get(k).and_then(Value::as_str).map(str::to_string)
}

/// An docs/api.md enum word as the proto value of the enum whose values start with `prefix`.
fn enum_value(v: &Value, k: &str, prefix: &str, from: fn(&str) -> Option<i32>) -> i32 {
    match v.get(k).and_then(Value::as_str) {
        None => 0,
        Some(word) => from(&format!("{prefix}{}", word.to_ascii_uppercase()))
            .unwrap_or_else(|| panic!("{k}: {word} is not a {prefix}… value")),
    }
}

fn unit(v: &Value) -> pb::Unit {
    pb::Unit {
        mass_kg: f(v, "mass_kg"),
        yaw_inertia_kg_m2: f(v, "yaw_inertia_kg_m2"),
        cg_height_m: f(v, "cg_height_m"),
        cg_lateral_offset_m: f(v, "cg_lateral_offset_m"),
        cg_longitudinal_offset_m: f(v, "cg_longitudinal_offset_m"),
        joint_distance_m: f(v, "joint_distance_m"),
    }
}

fn vehicle(v: &Value) -> pb::Vehicle {
    pb::Vehicle {
        preset: text(v, "preset"),
        front: v.get("front").map(unit),
        rear: v.get("rear").map(unit),
        track: v.get("track").map(|t| pb::Track {
            contact_length_m: f(t, "contact_length_m"),
            width_m: f(t, "width_m"),
            gauge_m: f(t, "gauge_m"),
            sprocket_radius_m: f(t, "sprocket_radius_m"),
            internal_resistance_coefficient: f(t, "internal_resistance_coefficient"),
        }),
        joint: v.get("joint").map(|j| pb::Joint {
            height_m: f(j, "height_m"),
            max_articulation_deg: f(j, "max_articulation_deg"),
        }),
        steering: v.get("steering").map(|t| pb::Steering {
            bore_m: f(t, "bore_m"),
            rod_m: f(t, "rod_m"),
            max_pressure_pa: f(t, "max_pressure_pa"),
            anchor_lateral_m: f(t, "anchor_lateral_m"),
            anchor_front_m: f(t, "anchor_front_m"),
            anchor_rear_m: f(t, "anchor_rear_m"),
        }),
    }
}

fn soil(v: &Value) -> pb::Soil {
    pb::Soil {
        preset: text(v, "preset"),
        n: f(v, "n"),
        kc: f(v, "kc"),
        kphi: f(v, "kphi"),
        cohesion_pa: f(v, "cohesion_pa"),
        friction_angle_deg: f(v, "friction_angle_deg"),
        shear_modulus_m: f(v, "shear_modulus_m"),
        unit_weight_n_per_m3: f(v, "unit_weight_n_per_m3"),
        shoe_friction_angle_deg: f(v, "shoe_friction_angle_deg"),
        track_friction_coefficient: f(v, "track_friction_coefficient"),
        rigid: v.get("rigid").and_then(Value::as_bool),
    }
}

fn terrain(v: &Value) -> pb::Terrain {
    pb::Terrain {
        slope_deg: f(v, "slope_deg"),
        soil: v.get("soil").map(soil),
    }
}

fn model(v: &Value) -> pb::Model {
    pb::Model {
        preset: text(v, "preset"),
        closure: enum_value(v, "closure", "CLOSURE_", |n| {
            pb::Closure::from_str_name(n).map(|e| e as i32)
        }),
        shear_law: enum_value(v, "shear_law", "SHEAR_LAW_", |n| {
            pb::ShearLaw::from_str_name(n).map(|e| e as i32)
        }),
        bulldozing: v.get("bulldozing").and_then(Value::as_bool),
        compaction: v.get("compaction").and_then(Value::as_bool),
        centripetal: v.get("centripetal").and_then(Value::as_bool),
        joint_load_transfer: v.get("joint_load_transfer").and_then(Value::as_bool),
        azimuth_mode: enum_value(v, "azimuth_mode", "AZIMUTH_MODE_", |n| {
            pb::AzimuthMode::from_str_name(n).map(|e| e as i32)
        }),
        sinkage_mode: enum_value(v, "sinkage_mode", "SINKAGE_MODE_", |n| {
            pb::SinkageMode::from_str_name(n).map(|e| e as i32)
        }),
        prescribed_ratios: v
            .get("prescribed_ratios")
            .and_then(Value::as_array)
            .map(|a| a.iter().filter_map(Value::as_f64).collect())
            .unwrap_or_default(),
    }
}

fn turn(v: &Value) -> i32 {
    enum_value(v, "turn", "TURN_", |n| {
        pb::Turn::from_str_name(n).map(|e| e as i32)
    })
}

fn grid(v: &Value) -> pb::Grid {
    pb::Grid {
        from: f(v, "from").unwrap(),
        to: f(v, "to").unwrap(),
        step: f(v, "step").unwrap(),
    }
}

fn cell(v: &Value) -> pb::Cell {
    pb::Cell {
        slope_deg: f(v, "slope_deg"),
        heading_deg: f(v, "heading_deg"),
        articulation_deg: f(v, "articulation_deg"),
        radius_m: f(v, "radius_m"),
        curvature_per_m: f(v, "curvature_per_m"),
        speed_m_per_s: f(v, "speed_m_per_s"),
        acceleration_m_per_s2: f(v, "acceleration_m_per_s2"),
        turn: turn(v),
    }
}

fn read(path: &std::path::Path) -> Value {
    serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap()
}

async fn http_json(s: &slopesteer::api::server::Running, path: &str, body: &Value) -> Value {
    let r = reqwest::Client::new()
        .post(url(s, path))
        .json(body)
        .send()
        .await
        .unwrap();
    assert_eq!(r.status(), 200, "{path}");
    r.json().await.unwrap()
}

async fn http_multipart(
    s: &slopesteer::api::server::Running,
    path: &str,
    request: &Value,
    dem: Vec<u8>,
) -> Value {
    let boundary = "examples-both";
    let mut body = Vec::new();
    for (name, bytes) in [("request", request.to_string().into_bytes()), ("dem", dem)] {
        body.extend_from_slice(
            format!("--{boundary}\r\ncontent-disposition: form-data; name=\"{name}\"\r\n\r\n")
                .as_bytes(),
        );
        body.extend_from_slice(&bytes);
        body.extend_from_slice(b"\r\n");
    }
    body.extend_from_slice(format!("--{boundary}--\r\n").as_bytes());
    let r = reqwest::Client::new()
        .post(url(s, path))
        .header(
            "content-type",
            format!("multipart/form-data; boundary={boundary}"),
        )
        .header("accept", "application/json")
        .body(body)
        .send()
        .await
        .unwrap();
    assert_eq!(r.status(), 200, "{path}");
    serde_json::from_slice(&r.bytes().await.unwrap()).unwrap()
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn every_example_answers_alike_on_both_transports() {
    let s = spawn(|_| {}).await;
    let mut c = grpc(&s).await;
    let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("examples");
    let mut files: Vec<std::path::PathBuf> = Vec::new();
    for dir in [root.clone(), root.join("terrain")] {
        for e in std::fs::read_dir(dir).unwrap() {
            let p = e.unwrap().path();
            if p.extension().is_some_and(|x| x == "json") {
                files.push(p);
            }
        }
    }
    files.sort();
    assert!(files.len() >= 6, "{files:?}");
    let dem = std::fs::read(root.join("terrain/dem.tif")).unwrap();
    let mut walked = Vec::new();
    for path in &files {
        let name = path
            .strip_prefix(&root)
            .unwrap()
            .to_str()
            .unwrap()
            .to_string();
        let v = read(path);
        match name.as_str() {
            "solve_request.json" => {
                let http = http_json(&s, "/v1/solve", &v).await;
                let got = c
                    .solve(pb::SolveRequest {
                        vehicle: v.get("vehicle").map(vehicle),
                        terrain: v.get("terrain").map(terrain),
                        operating_point: v.get("operating_point").map(|o| pb::OperatingPoint {
                            heading_deg: f(o, "heading_deg"),
                            articulation_deg: f(o, "articulation_deg"),
                            radius_m: f(o, "radius_m"),
                            curvature_per_m: f(o, "curvature_per_m"),
                            speed_m_per_s: f(o, "speed_m_per_s"),
                            acceleration_m_per_s2: f(o, "acceleration_m_per_s2"),
                            turn: turn(o),
                        }),
                        model: v.get("model").map(model),
                    })
                    .await
                    .unwrap()
                    .into_inner();
                assert_eq!(got.status, http["status"].as_str().unwrap());
                let gv = got.vehicle.unwrap();
                assert_eq!(gv.radius_m, f(&http["vehicle"], "radius_m"));
                assert_eq!(
                    gv.steering_pressure_pa,
                    f(&http["vehicle"], "steering_pressure_pa")
                );
                for (t, h) in got.tracks.iter().zip(http["tracks"].as_array().unwrap()) {
                    assert_eq!(t.tractive_force_n, f(h, "tractive_force_n"));
                    assert_eq!(t.vertical_load_n, f(h, "vertical_load_n"));
                }
            }
            "traverse_request.json" => {
                let http = http_json(&s, "/v1/traversability", &v).await;
                let got = c
                    .traversability(pb::TraversabilityRequest {
                        vehicle: v.get("vehicle").map(vehicle),
                        terrain: v.get("terrain").map(terrain),
                        model: v.get("model").map(model),
                        cells: v["cells"].as_array().unwrap().iter().map(cell).collect(),
                        ..Default::default()
                    })
                    .await
                    .unwrap()
                    .into_inner();
                let cells = http["cells"].as_array().unwrap();
                assert_eq!(got.cells.len(), cells.len());
                for (g, h) in got.cells.iter().zip(cells) {
                    assert_eq!(g.status, h["status"].as_str().unwrap());
                    assert_eq!(g.traction_effort, f(h, "traction_effort"));
                    assert_eq!(g.steering_pressure_pa, f(h, "steering_pressure_pa"));
                }
            }
            "envelope_request.json" => {
                let http = http_json(&s, "/v1/envelope", &v).await;
                let got = c
                    .envelope(pb::EnvelopeRequest {
                        vehicle: v.get("vehicle").map(vehicle),
                        terrain: v.get("terrain").map(terrain),
                        model: v.get("model").map(model),
                        articulation_deg: f(&v, "articulation_deg"),
                        radius_m: f(&v, "radius_m"),
                        curvature_per_m: f(&v, "curvature_per_m"),
                        headings: v.get("headings").map(grid),
                        turn: turn(&v),
                        ..Default::default()
                    })
                    .await
                    .unwrap()
                    .into_inner();
                let pts = http["points"].as_array().unwrap();
                assert_eq!(got.points.len(), pts.len());
                for (g, h) in got.points.iter().zip(pts) {
                    assert_eq!(g.heading_deg, f(h, "heading_deg"));
                    assert_eq!(g.max_slope_deg, f(h, "max_slope_deg"));
                    assert_eq!(g.limiting_factor, h["limiting_factor"].as_str().unwrap());
                }
            }
            "costmap_request.json" => {
                let http = http_json(&s, "/v1/costmap", &v).await;
                let got = c
                    .cost_layer(pb::CostLayerRequest {
                        vehicle: v.get("vehicle").map(vehicle),
                        terrain: v.get("terrain").map(terrain),
                        model: v.get("model").map(model),
                        articulation_deg: f(&v, "articulation_deg"),
                        headings: v.get("headings").map(grid),
                        slopes: v.get("slopes").map(grid),
                        cost: text(&v, "cost"),
                        turn: turn(&v),
                        ..Default::default()
                    })
                    .await
                    .unwrap()
                    .into_inner();
                let cells = http["cells"].as_array().unwrap();
                assert_eq!(got.costs.len(), cells.len());
                for (k, h) in cells.iter().enumerate() {
                    match f(h, "cost") {
                        Some(x) => assert_eq!(got.costs[k], x as f32, "cell {k}"),
                        None => assert!(got.costs[k].is_nan(), "cell {k}"),
                    }
                    assert_eq!(
                        got.limiting_factors[k],
                        h["limiting_factor"].as_str().unwrap()
                    );
                }
            }
            "terrain/map_request.json" => {
                let http = http_multipart(&s, "/v1/terrain/map", &v, dem.clone()).await;
                let r = pb::TerrainMapRequest {
                    vehicle: v.get("vehicle").map(vehicle),
                    soil: v.get("soil").map(soil),
                    model: v.get("model").map(model),
                    dem: Some(pb::terrain_map_request::Dem::DemGeotiff(dem.clone())),
                    directions: v.get("directions").map(|d| pb::Directions {
                        count: d.get("count").and_then(Value::as_u64).map(|n| n as u32),
                        azimuths_deg: vec![],
                    }),
                    motion: v.get("motion").map(|m| pb::Motion {
                        curvature_per_m: f(m, "curvature_per_m"),
                        articulation_deg: f(m, "articulation_deg"),
                        speed_m_per_s: f(m, "speed_m_per_s"),
                        acceleration_m_per_s2: f(m, "acceleration_m_per_s2"),
                        turn: turn(m),
                    }),
                    cost: text(&v, "cost"),
                    lattice: v.get("lattice").map(|l| pb::Lattice {
                        exact: false,
                        slope_deg: f(l, "slope_deg"),
                        heading_deg: f(l, "heading_deg"),
                    }),
                    ..Default::default()
                };
                let mut stream = c.terrain_map(r).await.unwrap().into_inner();
                let (mut statuses, mut footer) = (Vec::new(), None);
                for _ in 0..100_000 {
                    let Some(m) = stream.message().await.unwrap() else {
                        break;
                    };
                    match m.chunk.unwrap() {
                        pb::terrain_map_chunk::Chunk::Rows(b) => {
                            statuses.push(b.layers[0].status.clone())
                        }
                        pb::terrain_map_chunk::Chunk::Footer(f) => footer = Some(f),
                        _ => {}
                    }
                }
                let footer = footer.expect("a footer");
                let sum = footer.summary.unwrap();
                assert_eq!(
                    sum.known_cells,
                    http["summary"]["known_cells"].as_u64().unwrap()
                );
                assert_eq!(
                    sum.passable_any_direction,
                    http["summary"]["passable_any_direction"].as_u64().unwrap()
                );
                let codes: Vec<u8> = statuses.concat();
                let layer0 = http["layers"][0]["status"].as_array().unwrap();
                assert_eq!(codes.len(), layer0.len());
                for (code, h) in codes.iter().zip(layer0) {
                    assert_eq!(*code == 255, h.is_null());
                    assert_eq!(*code == 0, h == "ok");
                }
                assert_eq!(
                    footer.stats.unwrap().lattice_points,
                    http["stats"]["lattice_points"].as_u64().unwrap()
                );
            }
            "terrain/route_request.json" => {
                let http = http_multipart(&s, "/v1/terrain/route", &v, dem.clone()).await;
                let coords: Vec<f64> = v["route"]["coordinates"]
                    .as_array()
                    .unwrap()
                    .iter()
                    .flat_map(|p| [p[0].as_f64().unwrap(), p[1].as_f64().unwrap()])
                    .collect();
                let got = c
                    .route_check(pb::RouteCheckRequest {
                        vehicle: v.get("vehicle").map(vehicle),
                        soil: v.get("soil").map(soil),
                        model: v.get("model").map(model),
                        dem: Some(pb::route_check_request::Dem::DemGeotiff(dem.clone())),
                        coordinates: coords,
                        speed_m_per_s: f(&v, "speed_m_per_s"),
                        sample_spacing_m: f(&v, "sample_spacing_m"),
                        curvature_window_m: f(&v, "curvature_window_m"),
                        ..Default::default()
                    })
                    .await
                    .unwrap()
                    .into_inner();
                let features = http["features"].as_array().unwrap();
                assert_eq!(got.samples.len() + 1, features.len());
                for (g, h) in got.samples.iter().zip(features) {
                    assert_eq!(g.status, h["properties"]["status"].as_str().unwrap());
                    assert_eq!(g.traction_effort, f(&h["properties"], "traction_effort"));
                }
                let line = &features.last().unwrap()["properties"];
                let r = got.route.unwrap();
                assert_eq!(r.feasible, line["feasible"].as_bool().unwrap());
                assert_eq!(r.energy_j, f(line, "energy_j"));
            }
            other => panic!("examples/{other} has no transport comparison here: add one"),
        }
        walked.push(name);
    }
    assert_eq!(walked.len(), files.len());
}
