//! The map query on the wire (terrain §4): `{ vehicle, soil, model, dem, directions,
//! motion, cost, lattice, outputs }` in, the JSON answer out (the binary formats are built from
//! the same layers).

use serde::Serialize;
use serde_json::{Map, Value, json};

use super::error::ServiceError;
use super::request::{OperatingPointDto, typed};
use super::shared::{no_other_members, object};
use super::terrain::{TerrainSections, take_dem, take_soil_map};
use crate::model::{Problem, Status};
use crate::terrain::grid::{Grid, Units};
use crate::terrain::lattice::Lattice;
use crate::terrain::map::{CostKind, Layer, MapPlan, PointAnswer, Summary};
use crate::terrain::soil_map::SoilMap;

/// Most directions of one map.
pub const MAX_DIRECTIONS: usize = 72;
/// Most cell-directions of a JSON answer (terrain §4); larger maps use the binary formats.
pub const MAX_JSON_CELL_DIRECTIONS: usize = 1_000_000;

const MAP_KEYS: &str = "vehicle, soil, soil_classes, soil_map, model, dem, directions, motion, \
                        cost, lattice, outputs";
const MOTION_KEYS: [&str; 5] = [
    "curvature_per_m",
    "articulation_deg",
    "speed_m_per_s",
    "acceleration_m_per_s2",
    "turn",
];

/// What the JSON answer carries besides grid, directions and stats.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Outputs {
    /// `summary`.
    pub summary: bool,
    /// `layers` (status and cost per direction).
    pub layers: bool,
    /// `geometry`: `slope_deg` and `aspect_deg` per cell.
    pub geometry: bool,
}

/// A parsed, validated map request.
#[derive(Debug, Clone, PartialEq)]
pub struct MapRequest {
    /// Vehicle, soil, model and motion (slope and heading are per lattice point).
    pub base: Problem,
    /// The elevation grid.
    pub grid: Grid,
    /// Soil per cell, when the request has a soil map (else `base`'s soil everywhere).
    pub soils: Option<SoilMap>,
    /// Travel azimuths, degrees clockwise from grid north.
    pub directions_deg: Vec<f64>,
    /// The cost per feasible cell.
    pub cost: CostKind,
    /// How (cell, direction) pairs become solves.
    pub lattice: Lattice,
    /// What the JSON answer includes.
    pub outputs: Outputs,
}

impl MapRequest {
    /// Travel azimuths, rad.
    pub fn azimuths(&self) -> Vec<f64> {
        self.directions_deg.iter().map(|d| d.to_radians()).collect()
    }

    /// Cells × directions.
    pub fn cell_directions(&self) -> usize {
        self.grid.rows * self.grid.cols * self.directions_deg.len()
    }
}

/// Parses a map request. `dem` is the grid when it came as a file (multipart part, gRPC bytes,
/// CLI path); the JSON then must not carry one; `soil_file` likewise the soil map's classes.
/// `max_cells` bounds cells × directions.
pub fn parse_map_request(
    v: Value,
    sections: Option<TerrainSections>,
    dem: Option<Grid>,
    soil_file: Option<Grid>,
    max_cells: usize,
) -> Result<MapRequest, ServiceError> {
    let mut root = object(v)?;
    let grid = take_dem(&mut root, dem)?;
    let directions_deg = directions(root.remove("directions"))?;
    let cells = grid.rows * grid.cols;
    if cells.saturating_mul(directions_deg.len()) > max_cells {
        return Err(ServiceError::field(
            "dem",
            format!(
                "{} cells × {} directions is more than this server's limit of {max_cells} \
                 cell-directions (--max-map-cells)",
                cells,
                directions_deg.len()
            ),
        ));
    }
    let cost = match root.remove("cost") {
        None => CostKind::TractionEffort,
        Some(Value::String(s)) => match s.as_str() {
            "traction_effort" => CostKind::TractionEffort,
            "steering_pressure_ratio" => CostKind::SteeringPressureRatio,
            "energy_j_per_m" => CostKind::EnergyPerMetre,
            _ => return Err(cost_error()),
        },
        Some(_) => return Err(cost_error()),
    };
    let lattice = lattice(root.remove("lattice"))?;
    let outputs = outputs(root.remove("outputs"))?;
    let op = motion(root.remove("motion"))?;
    let op: OperatingPointDto = typed(Value::Object(op)).map_err(|e| e.within("motion"))?;
    let sections = match sections {
        Some(s) => s,
        None => TerrainSections::take(&mut root)?,
    };
    let (base, legend) = sections.resolve(op, "motion")?;
    let soils = take_soil_map(&mut root, &grid, soil_file, legend.as_deref())?;
    no_other_members(&root, MAP_KEYS)?;
    if cost == CostKind::EnergyPerMetre && base.operating_point.speed <= 0.0 {
        return Err(ServiceError::field(
            "motion.speed_m_per_s",
            "must be > 0 with cost energy_j_per_m (energy per metre travelled)",
        ));
    }
    Ok(MapRequest {
        base,
        grid,
        soils,
        directions_deg,
        cost,
        lattice,
        outputs,
    })
}

/// A JSON answer carries at most [`MAX_JSON_CELL_DIRECTIONS`] cell-directions of layers
/// (terrain §4): checked before any solve when the answer is to be JSON.
pub fn json_answer_fits(req: &MapRequest) -> Result<(), ServiceError> {
    if req.outputs.layers && req.cell_directions() > MAX_JSON_CELL_DIRECTIONS {
        return Err(ServiceError::field(
            "dem",
            format!(
                "{} cell-directions is more than a JSON answer carries ({MAX_JSON_CELL_DIRECTIONS}); \
                 ask for image/tiff, application/zip or image/png, or leave `layers` out of \
                 `outputs`",
                req.cell_directions()
            ),
        ));
    }
    Ok(())
}

fn cost_error() -> ServiceError {
    ServiceError::field(
        "cost",
        "must be one of traction_effort, steering_pressure_ratio, energy_j_per_m",
    )
}

/// `{ "count": N }` (azimuths `k · 360/N`) or `{ "azimuths_deg": [...] }`; default 16.
fn directions(v: Option<Value>) -> Result<Vec<f64>, ServiceError> {
    let bad = || {
        ServiceError::field(
            "directions",
            format!("must be {{ \"count\": 1…{MAX_DIRECTIONS} }} or {{ \"azimuths_deg\": [...] }}"),
        )
    };
    let Some(v) = v else {
        return Ok((0..16).map(|k| 22.5 * k as f64).collect());
    };
    let m = v.as_object().ok_or_else(bad)?;
    match (m.get("count"), m.get("azimuths_deg"), m.len()) {
        (Some(n), None, 1) => {
            // A whole number, `8` or `8.0` (JSON Schema's `integer` is both).
            let n = n
                .as_f64()
                .filter(|n| n.fract() == 0.0 && (1.0..=MAX_DIRECTIONS as f64).contains(n))
                .map(|n| n as u64);
            let n = n.ok_or_else(|| {
                ServiceError::field(
                    "directions.count",
                    format!("must be a whole number in [1, {MAX_DIRECTIONS}]"),
                )
            })?;
            Ok((0..n).map(|k| k as f64 * 360.0 / n as f64).collect())
        }
        (None, Some(Value::Array(a)), 1) if (1..=MAX_DIRECTIONS).contains(&a.len()) => a
            .iter()
            .enumerate()
            .map(|(i, x)| {
                x.as_f64()
                    .filter(|x| x.is_finite())
                    .map(|x| x.rem_euclid(360.0))
                    .ok_or_else(|| {
                        ServiceError::field(
                            format!("directions.azimuths_deg[{i}]"),
                            "must be a finite number of degrees",
                        )
                    })
            })
            .collect(),
        (None, Some(_), 1) => Err(ServiceError::field(
            "directions.azimuths_deg",
            format!("must be an array of 1 to {MAX_DIRECTIONS} azimuths"),
        )),
        _ => Err(bad()),
    }
}

/// `"exact"` or `{ "slope_deg": s, "heading_deg": h }` (default 0.1°, 1°).
fn lattice(v: Option<Value>) -> Result<Lattice, ServiceError> {
    let Some(v) = v else {
        return Ok(Lattice::default_rounded());
    };
    if v == json!("exact") {
        return Ok(Lattice::Exact);
    }
    let m = v.as_object().ok_or_else(|| {
        ServiceError::field(
            "lattice",
            "must be \"exact\" or { \"slope_deg\": …, \"heading_deg\": … }",
        )
    })?;
    if let Some(k) = m.keys().find(|k| *k != "slope_deg" && *k != "heading_deg") {
        return Err(ServiceError::field(
            format!("lattice.{k}"),
            "unknown field, expected slope_deg, heading_deg",
        ));
    }
    let step = |k: &str, default: f64, max: f64| match m.get(k) {
        None => Ok(default),
        Some(x) => x.as_f64().filter(|x| *x > 0.0 && *x <= max).ok_or_else(|| {
            ServiceError::field(format!("lattice.{k}"), format!("must be in (0, {max}]"))
        }),
    };
    Ok(Lattice::Rounded {
        slope_step_deg: step("slope_deg", 0.1, 5.0)?,
        heading_step_deg: step("heading_deg", 1.0, 45.0)?,
    })
}

fn outputs(v: Option<Value>) -> Result<Outputs, ServiceError> {
    let Some(v) = v else {
        return Ok(Outputs {
            summary: true,
            layers: true,
            geometry: true,
        });
    };
    let a = v.as_array().ok_or_else(|| {
        ServiceError::field("outputs", "must be an array of summary, layers, geometry")
    })?;
    let mut o = Outputs {
        summary: false,
        layers: false,
        geometry: false,
    };
    for (i, x) in a.iter().enumerate() {
        match x.as_str() {
            Some("summary") => o.summary = true,
            Some("layers") => o.layers = true,
            Some("geometry") => o.geometry = true,
            _ => {
                return Err(ServiceError::field(
                    format!("outputs[{i}]"),
                    "must be one of summary, layers, geometry",
                ));
            }
        }
    }
    Ok(o)
}

/// The operating point of every cell: exactly one of `curvature_per_m` (default 0: straight
/// travel) and `articulation_deg`, plus speed, acceleration and turn; heading per point.
fn motion(v: Option<Value>) -> Result<Map<String, Value>, ServiceError> {
    let mut m = match v {
        None => Map::new(),
        Some(Value::Object(m)) => m,
        Some(_) => return Err(ServiceError::field("motion", "must be an object")),
    };
    if let Some(k) = m.keys().find(|k| !MOTION_KEYS.contains(&k.as_str())) {
        return Err(ServiceError::field(
            format!("motion.{k}"),
            format!("unknown field, expected one of {}", MOTION_KEYS.join(", ")),
        ));
    }
    if !m.contains_key("curvature_per_m") && !m.contains_key("articulation_deg") {
        m.insert("curvature_per_m".into(), json!(0.0));
    }
    m.insert("heading_deg".into(), json!(0.0));
    Ok(m)
}

/// The grid block of the answer.
#[derive(Debug, Clone, PartialEq, Serialize, utoipa::ToSchema)]
pub struct GridOut {
    /// Rows, north to south.
    pub rows: usize,
    /// Columns, west to east.
    pub cols: usize,
    /// `[x_west, y_north]`, CRS units.
    pub origin: [f64; 2],
    /// `[dx, dy]`, CRS units.
    pub cell_size_m: [f64; 2],
    /// `EPSG:<code>` when known.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub crs: Option<String>,
    /// Cell size in metres at the middle row (a geographic grid's varies by row, §2).
    pub metric_cell_size: [f64; 2],
    /// Geographic grids: the metric cell size of every row, north row first.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub metric_cell_size_by_row: Option<Vec<[f64; 2]>>,
}

impl From<&Grid> for GridOut {
    fn from(g: &Grid) -> Self {
        GridOut {
            rows: g.rows,
            cols: g.cols,
            origin: g.origin,
            cell_size_m: g.cell_size,
            crs: g.crs.clone(),
            metric_cell_size: g.metric_cell_size(g.rows / 2),
            metric_cell_size_by_row: (g.units == Units::Degrees)
                .then(|| (0..g.rows).map(|r| g.metric_cell_size(r)).collect()),
        }
    }
}

/// How the map was computed.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, utoipa::ToSchema)]
pub struct MapStats {
    /// Cells of the grid.
    pub cells: usize,
    /// Distinct lattice points.
    pub lattice_points: usize,
    /// Lattice points solved for this request.
    pub solved: usize,
    /// Lattice points answered from the equilibrium cache.
    pub cache_hits: usize,
    /// Lattice points at or beyond the model's 60° slope range (`slide` without a solve).
    pub beyond_slope_range: usize,
    /// Wall time, ms.
    pub ms: f64,
}

/// The map's answer before encoding: what every format is made of.
#[derive(Debug, Clone, PartialEq)]
pub struct MapAnswer {
    /// The request (grid, directions, cost).
    pub request: MapRequest,
    /// Geometry and lattice.
    pub plan: MapPlan,
    /// The answer of each lattice point (`answers[k]` for `plan.problems[k]`).
    pub answers: Vec<PointAnswer>,
    /// Counts.
    pub summary: Summary,
    /// How it was computed.
    pub stats: MapStats,
}

impl MapAnswer {
    /// One layer per direction, in `directions_deg` order.
    pub fn layers(&self) -> Vec<Layer<'_>> {
        crate::terrain::map::layers(&self.plan, &self.answers)
    }
}

fn rounded(x: f64) -> f64 {
    (x * 1e9).round() / 1e9
}

/// An angle in degrees as every map answer states it (to 1e-9°).
pub fn rounded_deg(rad: f64) -> f64 {
    rounded(rad.to_degrees())
}

/// The `application/json` answer (terrain §4): row-major, north row first, `null` for
/// unknown.
pub fn map_json(a: &MapAnswer) -> Value {
    let r = &a.request;
    let mut out = Map::new();
    out.insert("grid".into(), json!(GridOut::from(&r.grid)));
    out.insert("directions_deg".into(), json!(r.directions_deg));
    out.insert(
        "lattice".into(),
        match r.lattice {
            Lattice::Exact => json!("exact"),
            Lattice::Rounded {
                slope_step_deg,
                heading_step_deg,
            } => json!({ "slope_deg": slope_step_deg, "heading_deg": heading_step_deg }),
        },
    );
    out.insert("cost".into(), json!(r.cost.name()));
    if r.outputs.geometry {
        let slope: Vec<Option<f64>> = a
            .plan
            .cells
            .iter()
            .map(|c| c.map(|c| rounded(c.slope.to_degrees())))
            .collect();
        let aspect: Vec<Option<f64>> = a
            .plan
            .cells
            .iter()
            .map(|c| c.map(|c| rounded(c.aspect.to_degrees())))
            .collect();
        out.insert("slope_deg".into(), json!(slope));
        out.insert("aspect_deg".into(), json!(aspect));
    }
    if r.outputs.layers {
        let layers: Vec<Value> = a
            .layers()
            .iter()
            .map(|l| {
                let status: Vec<Option<&str>> = l.statuses().map(|s| s.map(Status::name)).collect();
                let cost: Vec<Option<f64>> = l.costs().collect();
                json!({ "direction_deg": l.direction_deg, "status": status, "cost": cost })
            })
            .collect();
        out.insert("layers".into(), Value::Array(layers));
    }
    if r.outputs.summary {
        let s = &a.summary;
        let counts: Map<String, Value> = s
            .status_counts
            .iter()
            .map(|(st, n)| (st.name().to_string(), json!(n)))
            .collect();
        let mut m = json!({
            "known_cells": s.known_cells,
            "unknown_cells": a.stats.cells - s.known_cells,
            "passable_any_direction": s.passable_any,
            "passable_all_directions": s.passable_all,
            "feasible_per_direction": s.feasible_per_direction,
            "status_counts": counts,
        });
        if let Some(x) = s.max_slope_deg {
            m["max_slope_deg"] = json!(rounded(x));
        }
        if let Some((lo, hi)) = s.cost_range {
            m["cost_range"] = json!([lo, hi]);
        }
        out.insert("summary".into(), m);
    }
    out.insert("stats".into(), json!(a.stats));
    Value::Object(out)
}

/// The formats of a map answer (terrain §4), one list for every face.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum MapFormat {
    /// `application/json`.
    Json,
    /// `image/tiff`, float32 costs per direction.
    CostTiff,
    /// `image/tiff`, uint8 status codes per direction.
    StatusTiff,
    /// `application/zip`, nav2 map_server maps.
    Nav2Zip,
    /// `image/png`, the `any` layer for people.
    Png,
}

impl MapFormat {
    /// The media type.
    pub fn media_type(self) -> &'static str {
        match self {
            MapFormat::Json => "application/json",
            MapFormat::CostTiff | MapFormat::StatusTiff => "image/tiff",
            MapFormat::Nav2Zip => "application/zip",
            MapFormat::Png => "image/png",
        }
    }

    /// The answer in this format (JSON compact, as the HTTP answer).
    pub fn encode(self, a: &MapAnswer) -> Result<Vec<u8>, ServiceError> {
        match self {
            MapFormat::Json => serde_json::to_vec(&map_json(a))
                .map_err(|e| ServiceError::new(super::ErrorKind::Internal, e.to_string())),
            MapFormat::CostTiff => map_geotiff(a, false),
            MapFormat::StatusTiff => map_geotiff(a, true),
            MapFormat::Nav2Zip => map_nav2_zip(a),
            MapFormat::Png => map_png(a),
        }
    }
}

/// A DEM file (GeoTIFF) as a grid; errors name `part` (the multipart part, the file).
pub fn decode_dem(bytes: &[u8], part: &str, max_cells: usize) -> Result<Grid, ServiceError> {
    crate::terrain::geotiff::decode(bytes, part, max_cells)
        .map_err(|e| ServiceError::field(part, e.to_string()))
}

/// A soil map file (uint8 GeoTIFF of classes) as a grid of classes; errors name `part`.
pub fn decode_soil_map(bytes: &[u8], part: &str, max_cells: usize) -> Result<Grid, ServiceError> {
    crate::terrain::geotiff::decode_soil_classes(bytes, part, max_cells)
        .map_err(|e| ServiceError::field(part, e.to_string()))
}

/// No data in the float32 cost GeoTIFF (terrain §4).
pub const COST_NODATA: f32 = -9999.0;

/// The `image/tiff` answer (terrain §4): one band per direction with the DEM's
/// georeferencing, float32 costs (NoData −9999 where infeasible or unknown), or with `status`
/// the uint8 status codes (255 unknown).
pub fn map_geotiff(a: &MapAnswer, status: bool) -> Result<Vec<u8>, ServiceError> {
    use crate::terrain::geotiff_out::{Strips, encode_strips, strips_of};
    use crate::terrain::map::{status_code, status_codes};
    let internal = |e: String| ServiceError::new(super::ErrorKind::Internal, e);
    let g = &a.request.grid;
    let layers = a.layers();
    let n = layers.len();
    // The pixels straight from the layers, strip by strip (no per-band copy of the map),
    // through one table per lattice point: each pixel is one index and one table read, not
    // the layer's status or cost and its conversion (16 M pixels for a million cells).
    if status {
        let codes = status_codes(&a.answers);
        let strips = strips_of(g, n, |k, i| {
            layers[k]
                .point(i)
                .map_or(status_code(None), |p| codes[p as usize])
        });
        encode_strips(g, n, &Strips::U8(strips), Some(255.0)).map_err(internal)
    } else {
        let costs: Vec<f32> = a
            .answers
            .iter()
            .map(|p| p.cost.map_or(COST_NODATA, |c| c as f32))
            .collect();
        let strips = strips_of(g, n, |k, i| {
            layers[k]
                .point(i)
                .map_or(COST_NODATA, |p| costs[p as usize])
        });
        encode_strips(g, n, &Strips::F32(strips), Some(COST_NODATA as f64)).map_err(internal)
    }
}

/// A layer's cells for nav2 and the picture: the cost where feasible, lethal where a solve
/// said no (or gave no cost), unknown where the cell has no slope.
fn nav2_cells(l: &Layer) -> Vec<crate::terrain::nav2::Cell> {
    use crate::terrain::nav2::Cell;
    l.statuses()
        .zip(l.costs())
        .map(|(s, c)| match (s, c) {
            (None, _) => Cell::Unknown,
            (Some(_), Some(c)) => Cell::Cost(c),
            (Some(_), None) => Cell::Lethal,
        })
        .collect()
}

/// The `application/zip` answer (terrain §4): nav2 map_server maps, `dir_NNN.pgm/.yaml` per
/// direction (NNN its index in `directions_deg`), `any` and `all`, costs scaled to 0–99 over
/// the request's feasible range (all layers alike), 100 lethal, 255 unknown.
pub fn map_nav2_zip(a: &MapAnswer) -> Result<Vec<u8>, ServiceError> {
    use crate::terrain::nav2::{all_layer, any_layer, pgm, raw_values, yaml};
    use std::io::Write;
    let g = &a.request.grid;
    // The YAML needs square metric cells in a projected grid: check before building anything.
    yaml(g, "x.pgm").map_err(|e| ServiceError::field("dem", e.to_string()))?;
    let layers: Vec<Vec<crate::terrain::nav2::Cell>> = a.layers().iter().map(nav2_cells).collect();
    let (lo, hi) = a.summary.cost_range.unwrap_or((0.0, 0.0));
    let mut named: Vec<(String, Vec<crate::terrain::nav2::Cell>)> = layers
        .iter()
        .enumerate()
        .map(|(k, l)| (format!("dir_{k:03}"), l.clone()))
        .collect();
    named.push(("any".into(), any_layer(&layers)));
    named.push(("all".into(), all_layer(&layers)));
    let internal = |e: String| ServiceError::new(super::ErrorKind::Internal, e);
    let mut zip = zip::ZipWriter::new(std::io::Cursor::new(Vec::new()));
    let opts = zip::write::SimpleFileOptions::default()
        .compression_method(zip::CompressionMethod::Deflated);
    for (name, cells) in &named {
        let image = format!("{name}.pgm");
        let y = yaml(g, &image).map_err(|e| ServiceError::field("dem", e.to_string()))?;
        zip.start_file(&image, opts)
            .map_err(|e| internal(e.to_string()))?;
        zip.write_all(&pgm(g.rows, g.cols, &raw_values(cells, lo, hi)))
            .map_err(|e| internal(e.to_string()))?;
        zip.start_file(format!("{name}.yaml"), opts)
            .map_err(|e| internal(e.to_string()))?;
        zip.write_all(y.as_bytes())
            .map_err(|e| internal(e.to_string()))?;
    }
    let out = zip.finish().map_err(|e| internal(e.to_string()))?;
    Ok(out.into_inner())
}

/// The `image/png` answer (terrain §4): the `any` layer coloured for people, with a legend.
pub fn map_png(a: &MapAnswer) -> Result<Vec<u8>, ServiceError> {
    let layers: Vec<Vec<crate::terrain::nav2::Cell>> = a.layers().iter().map(nav2_cells).collect();
    let any = crate::terrain::nav2::any_layer(&layers);
    let g = &a.request.grid;
    crate::terrain::picture::png(
        g.rows,
        g.cols,
        &any,
        a.summary.cost_range,
        a.request.cost.name(),
    )
    .map_err(|e| ServiceError::new(super::ErrorKind::Internal, e))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn request(extra: Value) -> Value {
        let mut r = json!({
            "vehicle": { "preset": "bv206_class" },
            "soil": { "preset": "dry_sand" },
            "model": { "preset": "physical", "shear_law": "fjh" },
            "dem": { "rows": 3, "cols": 3, "cell_size_m": [10, 10], "origin": [0, 30],
                     "elevation_m": [1, 2, 3, 4, 5, 6, 7, 8, 9] }
        });
        for (k, v) in extra.as_object().unwrap() {
            r[k] = v.clone();
        }
        r
    }

    fn field(v: Value) -> String {
        parse_map_request(v, None, None, None, 1 << 26)
            .unwrap_err()
            .violations[0]
            .field
            .clone()
    }

    /// Every pixel of both GeoTIFF answers is its layer's cost or status code (NoData and 255
    /// where unknown): a bumpy grid with holes, 5 directions, answers of every status with and
    /// without costs, decoded back by the `tiff` crate.
    #[test]
    fn geotiff_pixels_are_the_layers() {
        use crate::model::Status;
        use crate::terrain::map;
        let (rows, cols) = (37, 29);
        let z: Vec<Value> = (0..rows * cols)
            .map(|i| {
                let (r, c) = ((i / cols) as f64, (i % cols) as f64);
                if i % 53 == 7 {
                    Value::Null
                } else {
                    json!(20.0 * (0.2 * r).sin() * (0.15 * c).cos() + 0.5 * r)
                }
            })
            .collect();
        let v = request(json!({
            "dem": { "rows": rows, "cols": cols, "cell_size_m": [10, 10], "origin": [0, 370],
                     "crs": "EPSG:32616", "elevation_m": z },
            "directions": { "count": 5 }
        }));
        let request = parse_map_request(v, None, None, None, 1 << 26).unwrap();
        let plan = map::plan(
            &request.grid,
            None,
            &request.base,
            &request.azimuths(),
            request.lattice,
        );
        let answers: Vec<map::PointAnswer> = (0..plan.problems.len())
            .map(|k| {
                let status = Status::ALL[k % 7];
                map::PointAnswer {
                    status,
                    cost: (status == Status::Ok && k % 3 != 0).then_some(0.01 * k as f64),
                }
            })
            .collect();
        let summary = map::summary(&plan, &map::layers(&plan, &answers));
        let a = MapAnswer {
            request,
            plan,
            answers,
            summary,
            stats: MapStats {
                cells: rows * cols,
                lattice_points: 0,
                solved: 0,
                cache_hits: 0,
                beyond_slope_range: 0,
                ms: 0.0,
            },
        };
        let layers = a.layers();
        assert!(a.answers.len() > 50, "{} points", a.answers.len());
        let (mut unknown, mut costed, mut checked) = (0, 0, 0);
        for status in [false, true] {
            let bytes = map_geotiff(&a, status).unwrap();
            let mut dec = tiff::decoder::Decoder::new(std::io::Cursor::new(bytes)).unwrap();
            assert_eq!(dec.dimensions().unwrap(), (cols as u32, rows as u32));
            let pixels = dec.read_image().unwrap();
            for i in 0..rows * cols {
                for (k, l) in layers.iter().enumerate() {
                    let at = i * layers.len() + k;
                    match &pixels {
                        tiff::decoder::DecodingResult::F32(p) if !status => {
                            let want = l.cost(i).map_or(COST_NODATA, |c| c as f32);
                            assert_eq!(p[at].to_bits(), want.to_bits(), "cell {i} band {k}");
                            costed += usize::from(l.cost(i).is_some());
                        }
                        tiff::decoder::DecodingResult::U8(p) if status => {
                            assert_eq!(p[at], map::status_code(l.status(i)), "cell {i} band {k}");
                            unknown += usize::from(l.status(i).is_none());
                        }
                        _ => panic!("status {status}: wrong sample type"),
                    }
                    checked += 1;
                }
            }
        }
        assert_eq!(checked, 2 * rows * cols * 5);
        assert!(
            unknown > 5 * (rows + cols) && costed > 100,
            "{unknown} {costed}"
        );
    }

    #[test]
    fn defaults_and_choices() {
        let m = parse_map_request(request(json!({})), None, None, None, 1 << 26).unwrap();
        assert_eq!(m.directions_deg.len(), 16);
        assert_eq!(m.directions_deg[1], 22.5);
        assert_eq!(m.cost, CostKind::TractionEffort);
        assert_eq!(m.lattice, Lattice::default_rounded());
        assert_eq!(
            m.base.operating_point.steer,
            crate::model::Steer::Curvature(0.0)
        );
        let m = parse_map_request(
            request(
                json!({ "directions": { "azimuths_deg": [10, 370] }, "lattice": "exact",
                            "motion": { "articulation_deg": 20, "turn": "right" },
                            "cost": "energy_j_per_m", "outputs": ["summary"] }),
            ),
            None,
            None,
            None,
            1 << 26,
        )
        .unwrap();
        assert_eq!(m.directions_deg, [10.0, 10.0]);
        assert_eq!(m.lattice, Lattice::Exact);
        assert!(m.outputs.summary && !m.outputs.layers);
    }

    #[test]
    fn errors_name_the_field() {
        assert_eq!(
            field(request(json!({ "directions": { "count": 73 } }))),
            "directions.count"
        );
        assert_eq!(
            field(request(
                json!({ "directions": { "azimuths_deg": [1, "x"] } })
            )),
            "directions.azimuths_deg[1]"
        );
        assert_eq!(field(request(json!({ "cost": "fuel" }))), "cost");
        assert_eq!(
            field(request(json!({ "lattice": { "slope_deg": 0 } }))),
            "lattice.slope_deg"
        );
        assert_eq!(field(request(json!({ "outputs": ["png"] }))), "outputs[0]");
        assert_eq!(
            field(request(json!({ "motion": { "radius_m": 9 } }))),
            "motion.radius_m"
        );
        assert_eq!(
            field(request(json!({ "motion": { "curvature_per_m": -1 } }))),
            "motion.curvature_per_m"
        );
        assert_eq!(
            field(request(json!({ "model": { "preset": "physical" } }))),
            "model.shear_law",
            "straight travel needs fjh or mcjh"
        );
        assert_eq!(
            field(request(json!({ "soil": { "preset": "mud" } }))),
            "soil.preset"
        );
        assert_eq!(field(request(json!({ "colour": 1 }))), "colour");
        let mut no_dem = request(json!({}));
        no_dem.as_object_mut().unwrap().remove("dem");
        assert_eq!(field(no_dem), "dem");
        let e = parse_map_request(request(json!({})), None, None, None, 100).unwrap_err();
        assert!(e.violations[0].reason.contains("--max-map-cells"), "{e:?}");
    }
}
