//! Protobuf ↔ wire conversions of the terrain calls (terrain §4, §5): `TerrainMap` and
//! `RouteCheck` requests become typed sections (vehicle, soil or legend, model: the same values
//! HTTP builds), the JSON of their other members and a decoded DEM, and go through the same
//! parsers as HTTP; answers are built from the same [`MapAnswer`] and the same GeoJSON route
//! answer, so both transports say the same thing.

use serde_json::{Map, Value, json};

use super::requests;
use crate::pb;
use crate::terrain::grid::Grid;
use crate::terrain::lattice::Lattice;
use crate::terrain::map::status_code;
use crate::wire::terrain::TerrainSections;
use crate::wire::terrain_map::{GridOut, MapAnswer, MapFormat, rounded_deg};
use crate::wire::{ErrorKind, ServiceError};

/// Target size of one row block or file chunk, bytes: well under gRPC's 4 MiB default message
/// limit of clients.
pub const BLOCK_BYTES: usize = 1 << 20;

/// A number for the wire parser: NaN and ±∞ go over as their text so that the parser names
/// the field (as `convert::wire_value` does).
fn number(x: f64) -> Value {
    if x.is_finite() {
        json!(x)
    } else {
        Value::String(format!("{x:?}"))
    }
}

fn numbers(xs: &[f64]) -> Value {
    Value::Array(xs.iter().map(|x| number(*x)).collect())
}

/// The soil map of a request: `soil_map_geotiff` decoded (errors name it), or the classes
/// into the JSON.
type SoilMapPb<'a> = (Option<&'a [u8]>, Option<&'a pb::SoilClasses>);

/// `vehicle`, `soil` (or `soil_classes`) and `model` of a map or route request as typed
/// sections, the inline soil map into the JSON `m`, and the soil map's file when it came as a
/// GeoTIFF.
fn terrain_sections(
    m: &mut Map<String, Value>,
    vehicle: &Option<pb::Vehicle>,
    soil: &Option<pb::Soil>,
    model: &Option<pb::Model>,
    legend: &std::collections::HashMap<u32, pb::Soil>,
    soil_map: SoilMapPb<'_>,
    max_cells: usize,
) -> Result<(TerrainSections, Option<Grid>), ServiceError> {
    let sections = TerrainSections {
        vehicle: vehicle.as_ref().map(requests::vehicle),
        // Neither a soil nor a legend: the soil is missing, named by its first field.
        soil: (soil.is_some() || legend.is_empty())
            .then(|| requests::soil(&soil.clone().unwrap_or_default())),
        soil_classes: (!legend.is_empty()).then(|| {
            legend
                .iter()
                .map(|(k, s)| (k.to_string(), requests::soil(s)))
                .collect()
        }),
        model: model.as_ref().map(requests::model).transpose()?,
    };
    let file = match soil_map {
        (Some(bytes), _) => Some(crate::wire::terrain_map::decode_soil_map(
            bytes,
            "soil_map_geotiff",
            max_cells,
        )?),
        (None, Some(c)) => {
            m.insert("soil_map".into(), json!(c.classes));
            None
        }
        (None, None) => None,
    };
    Ok((sections, file))
}

/// The inline grid as its docs/api.md JSON (`NaN` elevations are no data, JSON's `null`).
fn inline_dem(d: &pb::InlineDem) -> Value {
    let mut m = Map::new();
    m.insert("rows".into(), json!(d.rows));
    m.insert("cols".into(), json!(d.cols));
    m.insert("cell_size_m".into(), numbers(&d.cell_size_m));
    m.insert("origin".into(), numbers(&d.origin));
    if let Some(c) = &d.crs {
        m.insert("crs".into(), json!(c));
    }
    let z: Vec<Value> = d
        .elevation_m
        .iter()
        .map(|z| if z.is_nan() { Value::Null } else { number(*z) })
        .collect();
    m.insert("elevation_m".into(), Value::Array(z));
    Value::Object(m)
}

/// The DEM of a request: the inline grid into the JSON, or the GeoTIFF decoded (errors name
/// `dem_geotiff`).
fn dem(
    m: &mut Map<String, Value>,
    geotiff: Option<&[u8]>,
    grid: Option<&pb::InlineDem>,
    max_cells: usize,
) -> Result<Option<Grid>, ServiceError> {
    match (geotiff, grid) {
        (Some(bytes), None) => Ok(Some(crate::wire::terrain_map::decode_dem(
            bytes,
            "dem_geotiff",
            max_cells,
        )?)),
        (None, Some(g)) => {
            m.insert("dem".into(), inline_dem(g));
            Ok(None)
        }
        _ => Err(ServiceError::field(
            "dem",
            "missing: give dem_geotiff (a GeoTIFF file) or dem_grid",
        )),
    }
}

/// The request JSON, DEM and soil map of a `TerrainMapRequest` or `RouteCheckRequest` (the same
/// fields; prost generates their `dem` and `soil_map` oneofs once per message, in `$module`).
macro_rules! terrain_parts {
    ($r:expr, $module:ident, $max:expr) => {{
        use pb::$module::{Dem, SoilMap};
        let soil_map = match &$r.soil_map {
            Some(SoilMap::SoilMapGeotiff(b)) => (Some(b.as_slice()), None),
            Some(SoilMap::SoilMapClasses(c)) => (None, Some(c)),
            None => (None, None),
        };
        let mut m = Map::new();
        let (sections, soil_file) = terrain_sections(
            &mut m,
            &$r.vehicle,
            &$r.soil,
            &$r.model,
            &$r.soil_classes,
            soil_map,
            $max,
        )?;
        let (geotiff, grid) = match &$r.dem {
            Some(Dem::DemGeotiff(b)) => (Some(b.as_slice()), None),
            Some(Dem::DemGrid(g)) => (None, Some(g)),
            None => (None, None),
        };
        let grid = dem(&mut m, geotiff, grid, $max)?;
        (m, sections, grid, soil_file)
    }};
}

/// The raster cells of a `TerrainMapRequest` or `RouteCheckRequest` from the GeoTIFF headers
/// and the inline grids' lengths, before anything is decoded (for its admission).
macro_rules! terrain_cells {
    ($r:expr, $module:ident) => {{
        use pb::$module::{Dem, SoilMap};
        let header = |b: &[u8]| {
            crate::terrain::geotiff::dimensions(b)
                .map_or(0u64, |(r, c)| (r as u64).saturating_mul(c as u64))
        };
        let (dem, inline) = match &$r.dem {
            Some(Dem::DemGeotiff(b)) => (header(b), 0),
            Some(Dem::DemGrid(g)) => (g.elevation_m.len() as u64, g.elevation_m.len() as u64),
            None => (0, 0),
        };
        let soil_map = match &$r.soil_map {
            Some(SoilMap::SoilMapGeotiff(b)) => header(b),
            Some(SoilMap::SoilMapClasses(c)) => c.classes.len() as u64,
            None => 0,
        };
        crate::service::budget::TerrainCells {
            dem,
            soil_map,
            inline,
        }
    }};
}

/// The cells of a map request (see `terrain_cells`).
pub fn map_cells(r: &pb::TerrainMapRequest) -> crate::service::budget::TerrainCells {
    terrain_cells!(r, terrain_map_request)
}

/// The cells of a route check (see `terrain_cells`).
pub fn route_cells(r: &pb::RouteCheckRequest) -> crate::service::budget::TerrainCells {
    terrain_cells!(r, route_check_request)
}

/// The directions a map request asks for (`count`, or the azimuths, else 16), for its
/// admission; the parse checks them.
pub fn map_directions(r: &pb::TerrainMapRequest) -> u64 {
    match &r.directions {
        Some(d) => d
            .count
            .map(u64::from)
            .unwrap_or(d.azimuths_deg.len() as u64)
            .clamp(1, 72),
        None => 16,
    }
}

/// What a terrain request becomes: its JSON (what is not in the sections), its typed sections,
/// and the DEM and the soil map when they came as files.
pub type TerrainParts = (Value, TerrainSections, Option<Grid>, Option<Grid>);

/// A `TerrainMapRequest` as the map request's JSON, DEM and soil map, with its format and
/// block size.
pub fn map_request(
    r: &pb::TerrainMapRequest,
    max_cells: usize,
) -> Result<(TerrainParts, MapFormat, Option<usize>), ServiceError> {
    let (mut m, sections, grid, soil_file) = terrain_parts!(r, terrain_map_request, max_cells);
    if let Some(d) = &r.directions {
        let mut o = Map::new();
        if let Some(n) = d.count {
            o.insert("count".into(), json!(n));
        }
        if !d.azimuths_deg.is_empty() {
            o.insert("azimuths_deg".into(), numbers(&d.azimuths_deg));
        }
        m.insert("directions".into(), Value::Object(o));
    }
    if let Some(mo) = &r.motion {
        let mut o = Map::new();
        for (k, v) in [
            ("curvature_per_m", mo.curvature_per_m),
            ("articulation_deg", mo.articulation_deg),
            ("speed_m_per_s", mo.speed_m_per_s),
            ("acceleration_m_per_s2", mo.acceleration_m_per_s2),
        ] {
            if let Some(x) = v {
                o.insert(k.into(), number(x));
            }
        }
        match pb::Turn::try_from(mo.turn) {
            Ok(pb::Turn::Unspecified) => {}
            Ok(pb::Turn::Left) => {
                o.insert("turn".into(), json!("left"));
            }
            Ok(pb::Turn::Right) => {
                o.insert("turn".into(), json!("right"));
            }
            Err(_) => {
                return Err(ServiceError::field(
                    "motion.turn",
                    format!("unknown enum value {}", mo.turn),
                ));
            }
        }
        m.insert("motion".into(), Value::Object(o));
    }
    if let Some(c) = &r.cost {
        m.insert("cost".into(), json!(c));
    }
    if let Some(l) = &r.lattice {
        let v = if l.exact {
            if l.slope_deg.is_some() || l.heading_deg.is_some() {
                return Err(ServiceError::field(
                    "lattice",
                    "exact takes no slope_deg or heading_deg",
                ));
            }
            json!("exact")
        } else {
            let mut o = Map::new();
            if let Some(x) = l.slope_deg {
                o.insert("slope_deg".into(), number(x));
            }
            if let Some(x) = l.heading_deg {
                o.insert("heading_deg".into(), number(x));
            }
            Value::Object(o)
        };
        m.insert("lattice".into(), v);
    }
    let format = match pb::MapFormat::try_from(r.format) {
        Ok(pb::MapFormat::Unspecified | pb::MapFormat::Rows) => MapFormat::Json,
        Ok(pb::MapFormat::CostGeotiff) => MapFormat::CostTiff,
        Ok(pb::MapFormat::StatusGeotiff) => MapFormat::StatusTiff,
        Ok(pb::MapFormat::Nav2Zip) => MapFormat::Nav2Zip,
        Ok(pb::MapFormat::Png) => MapFormat::Png,
        Err(_) => {
            return Err(ServiceError::field(
                "format",
                format!("unknown enum value {}", r.format),
            ));
        }
    };
    let rows = match r.rows_per_block {
        None => None,
        Some(0) => return Err(ServiceError::field("rows_per_block", "must be ≥ 1")),
        Some(n) => Some(n as usize),
    };
    // Only what a JSON answer would carry anyway: the row blocks hold every layer.
    m.insert("outputs".into(), json!(["summary", "layers", "geometry"]));
    Ok(((Value::Object(m), sections, grid, soil_file), format, rows))
}

fn format_pb(f: MapFormat) -> pb::MapFormat {
    match f {
        MapFormat::Json => pb::MapFormat::Rows,
        MapFormat::CostTiff => pb::MapFormat::CostGeotiff,
        MapFormat::StatusTiff => pb::MapFormat::StatusGeotiff,
        MapFormat::Nav2Zip => pb::MapFormat::Nav2Zip,
        MapFormat::Png => pb::MapFormat::Png,
    }
}

fn u64_of(x: usize) -> u64 {
    x as u64
}

/// The first message of a map stream.
pub fn map_header(a: &MapAnswer, format: MapFormat) -> pb::TerrainMapChunk {
    let r = &a.request;
    let g = GridOut::from(&r.grid);
    let grid = pb::MapGrid {
        rows: g.rows as u32,
        cols: g.cols as u32,
        origin: g.origin.to_vec(),
        cell_size_m: g.cell_size_m.to_vec(),
        crs: g.crs.clone(),
        metric_cell_size: g.metric_cell_size.to_vec(),
        metric_cell_size_by_row: g
            .metric_cell_size_by_row
            .iter()
            .flatten()
            .flatten()
            .copied()
            .collect(),
    };
    let lattice = match r.lattice {
        Lattice::Exact => pb::Lattice {
            exact: true,
            slope_deg: None,
            heading_deg: None,
        },
        Lattice::Rounded {
            slope_step_deg,
            heading_step_deg,
        } => pb::Lattice {
            exact: false,
            slope_deg: Some(slope_step_deg),
            heading_deg: Some(heading_step_deg),
        },
    };
    let header = pb::MapHeader {
        grid: Some(grid),
        directions_deg: r.directions_deg.clone(),
        lattice: Some(lattice),
        cost: r.cost.name().to_string(),
        format: format_pb(format) as i32,
        media_type: if format == MapFormat::Json {
            String::new()
        } else {
            format.media_type().to_string()
        },
    };
    pb::TerrainMapChunk {
        chunk: Some(pb::terrain_map_chunk::Chunk::Header(header)),
    }
}

/// Rows per block: `asked`, or blocks of about [`BLOCK_BYTES`].
pub fn rows_per_block(a: &MapAnswer, asked: Option<usize>) -> usize {
    let g = &a.request.grid;
    let per_row = g.cols * (16 + 9 * a.request.directions_deg.len()) + 16;
    asked
        .unwrap_or(BLOCK_BYTES / per_row.max(1))
        .clamp(1, g.rows.max(1))
}

/// The row block `[first, first + rows)`.
pub fn map_rows(a: &MapAnswer, first: usize, rows: usize) -> pb::TerrainMapChunk {
    let cols = a.request.grid.cols;
    let span = first * cols..(first + rows) * cols;
    let cells = &a.plan.cells[span.clone()];
    let block = pb::MapRowBlock {
        first_row: first as u32,
        rows: rows as u32,
        slope_deg: cells
            .iter()
            .map(|c| c.map_or(0.0, |c| rounded_deg(c.slope)))
            .collect(),
        aspect_deg: cells
            .iter()
            .map(|c| c.map_or(0.0, |c| rounded_deg(c.aspect)))
            .collect(),
        layers: a
            .layers()
            .iter()
            .map(|l| pb::MapLayerRows {
                direction_deg: l.direction_deg,
                status: span.clone().map(|i| status_code(l.status(i))).collect(),
                cost: span
                    .clone()
                    .map(|i| match (l.status(i), l.cost(i)) {
                        (Some(crate::model::Status::Ok), Some(c)) => c,
                        _ => 0.0,
                    })
                    .collect(),
            })
            .collect(),
    };
    pb::TerrainMapChunk {
        chunk: Some(pb::terrain_map_chunk::Chunk::Rows(block)),
    }
}

/// A piece of a map file.
pub fn map_file(bytes: &[u8]) -> pb::TerrainMapChunk {
    pb::TerrainMapChunk {
        chunk: Some(pb::terrain_map_chunk::Chunk::File(bytes.to_vec())),
    }
}

/// The last message of a map stream.
pub fn map_footer(a: &MapAnswer) -> pb::TerrainMapChunk {
    let s = &a.summary;
    let summary = pb::MapSummary {
        known_cells: u64_of(s.known_cells),
        unknown_cells: u64_of(a.stats.cells - s.known_cells),
        passable_any_direction: u64_of(s.passable_any),
        passable_all_directions: u64_of(s.passable_all),
        feasible_per_direction: s.feasible_per_direction.iter().map(|n| *n as u64).collect(),
        status_counts: s
            .status_counts
            .iter()
            .map(|(st, n)| pb::StatusCount {
                status: st.name().to_string(),
                count: u64_of(*n),
            })
            .collect(),
        max_slope_deg: s.max_slope_deg.map(|x| (x * 1e9).round() / 1e9),
        cost_range: s.cost_range.map(|(a, b)| vec![a, b]).unwrap_or_default(),
    };
    let t = &a.stats;
    let stats = pb::MapStats {
        cells: u64_of(t.cells),
        lattice_points: u64_of(t.lattice_points),
        solved: u64_of(t.solved),
        cache_hits: u64_of(t.cache_hits),
        beyond_slope_range: u64_of(t.beyond_slope_range),
        ms: t.ms,
    };
    pb::TerrainMapChunk {
        chunk: Some(pb::terrain_map_chunk::Chunk::Footer(pb::MapFooter {
            summary: Some(summary),
            stats: Some(stats),
        })),
    }
}

/// A `RouteCheckRequest` as the route request's JSON, DEM and soil map.
pub fn route_request(
    r: &pb::RouteCheckRequest,
    max_cells: usize,
) -> Result<TerrainParts, ServiceError> {
    let (mut m, sections, grid, soil_file) = terrain_parts!(r, route_check_request, max_cells);
    if !r.coordinates.len().is_multiple_of(2) {
        return Err(ServiceError::field(
            "coordinates",
            format!("must be x, y pairs: got {} numbers", r.coordinates.len()),
        ));
    }
    let coords: Vec<Value> = r
        .coordinates
        .chunks_exact(2)
        .map(|p| json!([number(p[0]), number(p[1])]))
        .collect();
    m.insert(
        "route".into(),
        json!({ "type": "LineString", "coordinates": coords }),
    );
    for (k, v) in [
        ("speed_m_per_s", r.speed_m_per_s),
        ("sample_spacing_m", r.sample_spacing_m),
        ("curvature_window_m", r.curvature_window_m),
    ] {
        if let Some(x) = v {
            m.insert(k.into(), number(x));
        }
    }
    Ok((Value::Object(m), sections, grid, soil_file))
}

fn f(p: &Value, k: &str) -> Option<f64> {
    p.get(k).and_then(Value::as_f64)
}

fn text(p: &Value, k: &str) -> String {
    p.get(k).and_then(Value::as_str).unwrap_or("").to_string()
}

/// The protobuf answer of a route check, from its GeoJSON FeatureCollection (terrain §5):
/// the same numbers, field by field.
pub fn route_pb(geojson: &Value) -> Result<pb::RouteCheckResponse, ServiceError> {
    let internal = || ServiceError::new(ErrorKind::Internal, "route answer without features");
    let features = geojson
        .get("features")
        .and_then(Value::as_array)
        .ok_or_else(internal)?;
    let (line, points) = features.split_last().ok_or_else(internal)?;
    let samples = points
        .iter()
        .map(|feat| {
            let p = &feat["properties"];
            let point = feat["geometry"]["coordinates"]
                .as_array()
                .map(|a| a.iter().filter_map(Value::as_f64).collect())
                .unwrap_or_default();
            let margins = p.get("margins").map(|m| pb::Margins {
                min_load_ratio: f(m, "min_load_ratio"),
                pitch_margin_m: f(m, "pitch_margin_m"),
                lateral_reserve_m: f(m, "lateral_reserve_m"),
                friction_reserve: f(m, "friction_reserve"),
                pressure_margin_pa: f(m, "pressure_margin_pa"),
                slope_friction_margin: f(m, "slope_friction_margin"),
            });
            pb::RouteSample {
                point,
                distance_m: f(p, "distance_m").unwrap_or(0.0),
                elevation_m: f(p, "elevation_m"),
                slope_deg: f(p, "slope_deg"),
                aspect_deg: f(p, "aspect_deg"),
                heading_deg: f(p, "heading_deg"),
                curvature_per_m: f(p, "curvature_per_m").unwrap_or(0.0),
                turn: text(p, "turn"),
                status: text(p, "status"),
                feasible: p["feasible"].as_bool().unwrap_or(false),
                limiting_factor: text(p, "limiting_factor"),
                margins,
                steering_pressure_pa: f(p, "steering_pressure_pa"),
                traction_effort: f(p, "traction_effort"),
                drive_power_w: f(p, "drive_power_w"),
            }
        })
        .collect();
    let p = &line["properties"];
    let route = pb::RouteSummary {
        feasible: p["feasible"].as_bool().unwrap_or(false),
        length_m: f(p, "length_m").unwrap_or(0.0),
        samples: p["samples"].as_u64().unwrap_or(0) as u32,
        worst_limiting_factor: text(p, "worst_limiting_factor"),
        first_infeasible_distance_m: f(p, "first_infeasible_distance_m"),
        max_traction_effort: f(p, "max_traction_effort"),
        energy_j: f(p, "energy_j"),
    };
    Ok(pb::RouteCheckResponse {
        samples,
        route: Some(route),
    })
}
