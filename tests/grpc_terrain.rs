//! gRPC `TerrainMap` and `RouteCheck` (terrain §4, §5) against the running server, compared
//! with what HTTP answers for the same request: the row blocks reassemble into the JSON answer's
//! layers and geometry bit for bit (and cover every row once, in order), the file formats are the
//! HTTP bytes, a GeoTIFF DEM sent as `dem_geotiff` answers as its inline grid, the route's samples
//! are the GeoJSON features, and bad inputs are INVALID_ARGUMENT naming their field.

mod common;

use common::server::{grpc, post, spawn};
use serde_json::{Value, json};
use slopesteer::pb;
use tonic_types::StatusExt;

/// A plane of slope `slope_deg` rising toward azimuth `up_deg`, 10 m cells, float32 values (so
/// that a GeoTIFF of it holds the same numbers).
fn plane(rows: usize, cols: usize, slope_deg: f64, up_deg: f64) -> Vec<f64> {
    let (t, up) = (slope_deg.to_radians().tan(), up_deg.to_radians());
    let mut z = Vec::new();
    for r in 0..rows {
        for c in 0..cols {
            let (x, y) = (10.0 * c as f64 + 5.0, -10.0 * r as f64 - 5.0);
            z.push((500.0 + t * (x * up.sin() + y * up.cos())) as f32 as f64);
        }
    }
    z
}

const ORIGIN: [f64; 2] = [400_000.0, 5_000_000.0];

fn dem_json(rows: usize, cols: usize, z: &[f64]) -> Value {
    json!({ "rows": rows, "cols": cols, "cell_size_m": [10, 10], "origin": ORIGIN,
            "crs": "EPSG:32633", "elevation_m": z })
}

fn dem_pb(rows: usize, cols: usize, z: &[f64]) -> pb::InlineDem {
    pb::InlineDem {
        rows: rows as u32,
        cols: cols as u32,
        cell_size_m: vec![10.0, 10.0],
        origin: ORIGIN.to_vec(),
        crs: Some("EPSG:32633".into()),
        elevation_m: z.to_vec(),
    }
}

fn dem_tiff(rows: usize, cols: usize, z: &[f64]) -> Vec<u8> {
    use slopesteer::terrain::geotiff_out::{Bands, encode};
    use slopesteer::terrain::grid::{Grid, Units};
    let g = Grid {
        rows,
        cols,
        cell_size: [10.0, 10.0],
        origin: ORIGIN,
        crs: Some("EPSG:32633".into()),
        units: Units::Metres,
        elevation: z.iter().map(|v| Some(*v)).collect(),
    };
    let band = vec![z.iter().map(|v| *v as f32).collect::<Vec<f32>>()];
    encode(&g, Bands::F32(&band), None).unwrap()
}

fn map_json_request(dem: Value) -> Value {
    json!({
        "vehicle": { "preset": "bv206_class" },
        "soil": { "preset": "dry_sand" },
        "model": { "preset": "physical", "shear_law": "fjh" },
        "dem": dem,
        "directions": { "count": 8 },
        "motion": { "curvature_per_m": 0, "speed_m_per_s": 2 }
    })
}

fn setup_pb() -> (pb::Vehicle, pb::Soil, pb::Model) {
    (
        pb::Vehicle {
            preset: Some("bv206_class".into()),
            ..Default::default()
        },
        pb::Soil {
            preset: Some("dry_sand".into()),
            ..Default::default()
        },
        pb::Model {
            preset: Some("physical".into()),
            shear_law: pb::ShearLaw::Fjh as i32,
            ..Default::default()
        },
    )
}

fn map_pb_request(dem: pb::terrain_map_request::Dem) -> pb::TerrainMapRequest {
    let (v, s, m) = setup_pb();
    pb::TerrainMapRequest {
        vehicle: Some(v),
        soil: Some(s),
        model: Some(m),
        dem: Some(dem),
        directions: Some(pb::Directions {
            count: Some(8),
            azimuths_deg: vec![],
        }),
        motion: Some(pb::Motion {
            curvature_per_m: Some(0.0),
            speed_m_per_s: Some(2.0),
            ..Default::default()
        }),
        ..Default::default()
    }
}

/// Every message of a map stream.
async fn map_stream(
    c: &mut pb::slopesteer_client::SlopesteerClient<tonic::transport::Channel>,
    r: pb::TerrainMapRequest,
) -> Result<Vec<pb::terrain_map_chunk::Chunk>, tonic::Status> {
    let mut s = c.terrain_map(r).await?.into_inner();
    let mut out = Vec::new();
    // Bounded: a map of a few rows has a few messages.
    for _ in 0..10_000 {
        match s.message().await? {
            Some(m) => out.push(m.chunk.expect("every message carries a chunk")),
            None => return Ok(out),
        }
    }
    panic!("the stream did not end");
}

const STATUS_NAMES: [&str; 7] = [
    "ok",
    "tip_lateral",
    "tip_pitch",
    "slide",
    "steer_angle_limit",
    "steer_pressure",
    "no_convergence",
];

/// The row blocks of a map stream reassembled: the layers as the JSON answer writes them
/// (status names and costs, `null` for unknown), slope and aspect, the rows each block covered,
/// and the footer's stats.
fn reassemble(chunks: &[pb::terrain_map_chunk::Chunk]) -> (Value, Value, Vec<(u32, u32)>, Value) {
    use pb::terrain_map_chunk::Chunk;
    let Some(Chunk::Header(h)) = chunks.first() else {
        panic!("the first message is the header");
    };
    let Some(Chunk::Footer(f)) = chunks.last() else {
        panic!("the last message is the footer");
    };
    let dirs = h.directions_deg.len();
    let (mut status, mut cost) = (vec![Vec::new(); dirs], vec![Vec::new(); dirs]);
    let (mut slope, mut aspect, mut spans) = (Vec::new(), Vec::new(), Vec::new());
    for c in &chunks[1..chunks.len() - 1] {
        let Chunk::Rows(b) = c else {
            panic!("row blocks between header and footer, got {c:?}");
        };
        spans.push((b.first_row, b.rows));
        assert_eq!(b.layers.len(), dirs);
        for (k, l) in b.layers.iter().enumerate() {
            assert_eq!(l.direction_deg, h.directions_deg[k]);
            for (code, x) in l.status.iter().zip(&l.cost) {
                let name = STATUS_NAMES.get(*code as usize).copied();
                assert!(name.is_some() || *code == 255, "status code {code}");
                status[k].push(json!(name));
                cost[k].push(if *code == 0 { json!(x) } else { Value::Null });
            }
        }
        for (i, (s, a)) in b.slope_deg.iter().zip(&b.aspect_deg).enumerate() {
            let unknown = b.layers.iter().all(|l| l.status[i] == 255);
            slope.push(if unknown { Value::Null } else { json!(s) });
            aspect.push(if unknown { Value::Null } else { json!(a) });
        }
    }
    let layers: Vec<Value> = (0..dirs)
        .map(|k| {
            json!({ "direction_deg": h.directions_deg[k], "status": status[k], "cost": cost[k] })
        })
        .collect();
    let st = f.stats.as_ref().unwrap();
    let stats = json!({ "cells": st.cells, "lattice_points": st.lattice_points,
                        "solved": st.solved, "cache_hits": st.cache_hits });
    (
        json!(layers),
        json!({ "slope_deg": slope, "aspect_deg": aspect }),
        spans,
        stats,
    )
}

/// The row-block stream of a 7 × 9 plane, in blocks of 2 rows, is the HTTP JSON answer bit for
/// bit (layers, slope, aspect, grid, summary); the blocks cover rows 0–6 once and in order; the
/// first request solves its lattice points and the HTTP request after it solves none; the
/// default block size sends the whole small map in one block.
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn the_row_blocks_are_the_json_answer() {
    let s = spawn(|_| {}).await;
    let mut c = grpc(&s).await;
    let (rows, cols) = (7, 9);
    // Steep enough that some directions slide and some are ok.
    let z = plane(rows, cols, 24.0, 100.0);
    let mut r = map_pb_request(pb::terrain_map_request::Dem::DemGrid(dem_pb(
        rows, cols, &z,
    )));
    r.rows_per_block = Some(2);
    let chunks = map_stream(&mut c, r.clone()).await.unwrap();
    let (layers, geometry, spans, stats) = reassemble(&chunks);
    assert_eq!(spans, [(0, 2), (2, 2), (4, 2), (6, 1)]);
    assert!(stats["solved"].as_u64().unwrap() > 0, "{stats}");
    let http: Value = post(
        &s,
        "/v1/terrain/map",
        &map_json_request(dem_json(rows, cols, &z)),
    )
    .await
    .json()
    .await
    .unwrap();
    assert_eq!(http["stats"]["solved"], 0, "the gRPC map filled the cache");
    assert_eq!(layers, http["layers"]);
    assert_eq!(geometry["slope_deg"], http["slope_deg"]);
    assert_eq!(geometry["aspect_deg"], http["aspect_deg"]);
    let statuses: Vec<&str> = http["layers"]
        .as_array()
        .unwrap()
        .iter()
        .map(|l| l["status"][cols + 1].as_str().unwrap())
        .collect();
    assert!(
        statuses.contains(&"ok") && statuses.iter().any(|s| *s != "ok"),
        "{statuses:?}"
    );
    for k in ["cells", "lattice_points"] {
        assert_eq!(stats[k], http["stats"][k], "{k}");
    }
    use pb::terrain_map_chunk::Chunk;
    let (Chunk::Header(h), Chunk::Footer(f)) = (&chunks[0], chunks.last().unwrap()) else {
        unreachable!()
    };
    let g = h.grid.as_ref().unwrap();
    assert_eq!((g.rows, g.cols), (rows as u32, cols as u32));
    assert_eq!(
        g.origin,
        http["grid"]["origin"]
            .as_array()
            .unwrap()
            .iter()
            .map(|v| v.as_f64().unwrap())
            .collect::<Vec<_>>()
    );
    assert_eq!(h.cost, "traction_effort");
    assert_eq!(h.lattice.as_ref().unwrap().slope_deg, Some(0.1));
    let sum = f.summary.as_ref().unwrap();
    assert_eq!(
        sum.known_cells,
        http["summary"]["known_cells"].as_u64().unwrap()
    );
    assert_eq!(
        sum.passable_any_direction,
        http["summary"]["passable_any_direction"].as_u64().unwrap()
    );
    let counts: u64 = sum.status_counts.iter().map(|s| s.count).sum();
    assert_eq!(counts, sum.known_cells * 8);

    // Default blocks: a map this small is one block; a repeat solves nothing.
    r.rows_per_block = None;
    let chunks = map_stream(&mut c, r).await.unwrap();
    let (again, _, spans, stats) = reassemble(&chunks);
    assert_eq!(spans, [(0, rows as u32)]);
    assert_eq!(again, layers);
    assert_eq!(stats["solved"], 0);
}

/// The file formats over gRPC are the bytes HTTP answers for the same map, in chunks after a
/// header naming the media type; a GeoTIFF DEM sent as `dem_geotiff` gives the inline grid's
/// answer.
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn file_formats_and_geotiff_dems_equal_http() {
    use pb::terrain_map_chunk::Chunk;
    let s = spawn(|_| {}).await;
    let mut c = grpc(&s).await;
    let (rows, cols) = (6, 7);
    let z = plane(rows, cols, 18.0, 250.0);
    let http_req = map_json_request(dem_json(rows, cols, &z));
    for (format, accept, query, media) in [
        (pb::MapFormat::CostGeotiff, "image/tiff", "", "image/tiff"),
        (
            pb::MapFormat::StatusGeotiff,
            "image/tiff",
            "?layer=status",
            "image/tiff",
        ),
        (
            pb::MapFormat::Nav2Zip,
            "application/zip",
            "",
            "application/zip",
        ),
        (pb::MapFormat::Png, "image/png", "", "image/png"),
    ] {
        let mut r = map_pb_request(pb::terrain_map_request::Dem::DemGeotiff(dem_tiff(
            rows, cols, &z,
        )));
        r.format = format as i32;
        let chunks = map_stream(&mut c, r).await.unwrap();
        let Chunk::Header(h) = &chunks[0] else {
            panic!("header first")
        };
        assert_eq!(h.media_type, media);
        assert!(matches!(chunks.last(), Some(Chunk::Footer(_))));
        let file: Vec<u8> = chunks[1..chunks.len() - 1]
            .iter()
            .flat_map(|c| match c {
                Chunk::File(b) => b.clone(),
                other => panic!("file chunks only, got {other:?}"),
            })
            .collect();
        let want = reqwest::Client::new()
            .post(common::server::url(&s, &format!("/v1/terrain/map{query}")))
            .header("accept", accept)
            .json(&http_req)
            .send()
            .await
            .unwrap();
        assert_eq!(want.status(), 200);
        let want = want.bytes().await.unwrap();
        assert!(!file.is_empty());
        assert_eq!(file, want.as_ref(), "{format:?}: gRPC file = HTTP body");
    }
}

fn route_coords() -> Vec<[f64; 2]> {
    // Inside a 40 × 40 grid of 10 m: a straight leg and a bend.
    vec![
        [ORIGIN[0] + 50.0, ORIGIN[1] - 50.0],
        [ORIGIN[0] + 200.0, ORIGIN[1] - 60.0],
        [ORIGIN[0] + 300.0, ORIGIN[1] - 200.0],
    ]
}

/// `RouteCheck` answers what `POST /v1/terrain/route` answers: the same samples (point,
/// distance, ground, heading, curvature, status, margins, effort) and the same route summary.
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn route_check_equals_the_geojson_answer() {
    let s = spawn(|_| {}).await;
    let mut c = grpc(&s).await;
    let (rows, cols) = (40, 40);
    let z = plane(rows, cols, 14.0, 30.0);
    let coords = route_coords();
    let http: Value = post(
        &s,
        "/v1/terrain/route",
        &json!({
            "vehicle": { "preset": "bv206_class" },
            "soil": { "preset": "dry_sand" },
            "model": { "preset": "physical", "shear_law": "fjh" },
            "dem": dem_json(rows, cols, &z),
            "route": { "type": "LineString", "coordinates": coords },
            "speed_m_per_s": 3, "sample_spacing_m": 10, "curvature_window_m": 30
        }),
    )
    .await
    .json()
    .await
    .unwrap();
    let (v, so, m) = setup_pb();
    let got = c
        .route_check(pb::RouteCheckRequest {
            vehicle: Some(v),
            soil: Some(so),
            model: Some(m),
            dem: Some(pb::route_check_request::Dem::DemGeotiff(dem_tiff(
                rows, cols, &z,
            ))),
            coordinates: coords.iter().flatten().copied().collect(),
            speed_m_per_s: Some(3.0),
            sample_spacing_m: Some(10.0),
            curvature_window_m: Some(30.0),
            ..Default::default()
        })
        .await
        .unwrap()
        .into_inner();
    let features = http["features"].as_array().unwrap();
    let points: Vec<&Value> = features
        .iter()
        .filter(|f| f["geometry"]["type"] == "Point")
        .collect();
    assert_eq!(got.samples.len(), points.len());
    assert!(points.len() > 30, "{} samples", points.len());
    let mut turning = 0;
    for (a, f) in got.samples.iter().zip(&points) {
        let p = &f["properties"];
        let coords: Vec<f64> =
            serde_json::from_value(f["geometry"]["coordinates"].clone()).unwrap();
        assert_eq!(a.point, coords);
        assert_eq!(a.distance_m, p["distance_m"].as_f64().unwrap());
        assert_eq!(a.elevation_m, p["elevation_m"].as_f64());
        assert_eq!(a.slope_deg, p["slope_deg"].as_f64());
        assert_eq!(a.heading_deg, p["heading_deg"].as_f64());
        assert_eq!(a.curvature_per_m, p["curvature_per_m"].as_f64().unwrap());
        assert_eq!(a.status, p["status"].as_str().unwrap());
        assert_eq!(a.feasible, p["feasible"].as_bool().unwrap());
        assert_eq!(a.traction_effort, p["traction_effort"].as_f64());
        assert_eq!(
            a.margins.as_ref().unwrap().min_load_ratio,
            p["margins"]["min_load_ratio"].as_f64()
        );
        turning += usize::from(a.curvature_per_m != 0.0);
    }
    assert!(turning > 0, "the bend is a turn");
    let line = &features.last().unwrap()["properties"];
    let r = got.route.unwrap();
    assert_eq!(r.feasible, line["feasible"].as_bool().unwrap());
    assert_eq!(r.length_m, line["length_m"].as_f64().unwrap());
    assert_eq!(r.energy_j, line["energy_j"].as_f64());
    assert_eq!(r.max_traction_effort, line["max_traction_effort"].as_f64());
    assert_eq!(
        r.worst_limiting_factor,
        line["worst_limiting_factor"].as_str().unwrap()
    );
}

fn fields(st: &tonic::Status) -> Vec<String> {
    assert_eq!(st.code(), tonic::Code::InvalidArgument, "{st:?}");
    st.get_details_bad_request()
        .expect("BadRequest details")
        .field_violations
        .iter()
        .map(|v| v.field.clone())
        .collect()
}

/// Bad terrain requests are INVALID_ARGUMENT naming their field: no DEM, a PNG as
/// `dem_geotiff`, an inline grid of the wrong length, odd coordinates, COULOMB on a route, an
/// unknown format, zero rows per block, NaN in the motion.
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn bad_terrain_requests_name_their_field() {
    let s = spawn(|_| {}).await;
    let mut c = grpc(&s).await;
    let z = plane(5, 5, 5.0, 0.0);
    let ok = map_pb_request(pb::terrain_map_request::Dem::DemGrid(dem_pb(5, 5, &z)));
    let mut cases: Vec<(pb::TerrainMapRequest, &str)> = Vec::new();
    let mut r = ok.clone();
    r.dem = None;
    cases.push((r, "dem"));
    let mut r = ok.clone();
    r.dem = Some(pb::terrain_map_request::Dem::DemGeotiff(
        b"\x89PNG\r\n\x1a\n\0\0\0\rIHDR".to_vec(),
    ));
    cases.push((r, "dem_geotiff"));
    let mut r = ok.clone();
    r.dem = Some(pb::terrain_map_request::Dem::DemGrid(dem_pb(5, 6, &z)));
    cases.push((r, "dem.elevation_m"));
    let mut r = ok.clone();
    r.format = 99;
    cases.push((r, "format"));
    let mut r = ok.clone();
    r.rows_per_block = Some(0);
    cases.push((r, "rows_per_block"));
    let mut r = ok.clone();
    r.motion.as_mut().unwrap().speed_m_per_s = Some(f64::NAN);
    cases.push((r, "motion.speed_m_per_s"));
    let mut r = ok.clone();
    r.directions.as_mut().unwrap().count = Some(500);
    cases.push((r, "directions.count"));
    for (r, field) in cases {
        let st = map_stream(&mut c, r).await.unwrap_err();
        assert_eq!(fields(&st), [field], "{st:?}");
    }
    let (v, so, m) = setup_pb();
    let route = pb::RouteCheckRequest {
        vehicle: Some(v),
        soil: Some(so),
        model: Some(m),
        dem: Some(pb::route_check_request::Dem::DemGrid(dem_pb(5, 5, &z))),
        coordinates: vec![
            ORIGIN[0] + 5.0,
            ORIGIN[1] - 5.0,
            ORIGIN[0] + 40.0,
            ORIGIN[1] - 40.0,
        ],
        ..Default::default()
    };
    assert!(c.route_check(route.clone()).await.is_ok());
    let mut r = route.clone();
    r.coordinates.pop();
    assert_eq!(
        fields(&c.route_check(r).await.unwrap_err()),
        ["coordinates"]
    );
    let mut r = route.clone();
    r.model.as_mut().unwrap().shear_law = pb::ShearLaw::Coulomb as i32;
    assert_eq!(
        fields(&c.route_check(r).await.unwrap_err()),
        ["model.shear_law"]
    );
    let mut r = route;
    r.coordinates[2] = f64::INFINITY;
    assert_eq!(
        fields(&c.route_check(r).await.unwrap_err()),
        ["route.coordinates[1]"]
    );
}

/// gRPC terrain requests are admitted as HTTP's are, before anything is decoded: a GeoTIFF
/// whose header claims 8 000 × 8 000 float32 cells (a decompression bomb) is refused naming
/// `dem` on a map and on a route, and a map that fits is still answered.
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn grpc_terrain_is_admitted_from_the_geotiff_header() {
    let s = spawn(|c| c.memory_target_mib = Some(384)).await;
    let mut c = grpc(&s).await;
    let bomb = common::bomb_header(8000, 8000);
    let r = map_pb_request(pb::terrain_map_request::Dem::DemGeotiff(bomb.clone()));
    let st = map_stream(&mut c, r).await.unwrap_err();
    assert_eq!(fields(&st), ["dem"], "{st:?}");
    assert!(st.message().contains("MiB"), "{st:?}");
    let (v, so, m) = setup_pb();
    let route = pb::RouteCheckRequest {
        vehicle: Some(v),
        soil: Some(so),
        model: Some(m),
        dem: Some(pb::route_check_request::Dem::DemGeotiff(bomb)),
        coordinates: vec![0.0, 0.0, 10.0, 10.0],
        ..Default::default()
    };
    assert_eq!(fields(&c.route_check(route).await.unwrap_err()), ["dem"]);
    let z = plane(5, 5, 5.0, 0.0);
    let ok = map_pb_request(pb::terrain_map_request::Dem::DemGrid(dem_pb(5, 5, &z)));
    assert!(map_stream(&mut c, ok).await.is_ok());
}

/// A `TerrainMap` past its deadline (terrain §8; here the server's default, since a client's
/// own `grpc-timeout` also stops the client at the same moment) is DEADLINE_EXCEEDED saying
/// how far it got, with `google.rpc.RetryInfo`: its answered lattice points stay cached for
/// the retry.
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_grpc_map_past_its_deadline_says_how_far_it_got() {
    let s = spawn(|c| c.request_timeout_ms = 150).await;
    let (rows, cols) = (24, 24);
    let z = common::bumpy_elevations(rows, cols);
    let mut r = map_pb_request(pb::terrain_map_request::Dem::DemGrid(dem_pb(
        rows, cols, &z,
    )));
    r.directions = Some(pb::Directions {
        count: Some(16),
        azimuths_deg: vec![],
    });
    let st = grpc(&s).await.terrain_map(r).await.unwrap_err();
    assert_eq!(st.code(), tonic::Code::DeadlineExceeded, "{st:?}");
    assert!(st.message().contains("lattice points answered"), "{st:?}");
    assert!(st.message().contains("resumes"), "{st:?}");
    let retry = st.get_details_retry_info().expect("RetryInfo details");
    assert_eq!(retry.retry_delay, Some(std::time::Duration::from_secs(1)));
}
