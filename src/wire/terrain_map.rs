//! The map query on the wire (terrain §4): `{ vehicle, soil, model, dem, directions,
//! motion, cost, lattice, outputs }` in, the JSON answer out (the binary formats are built from
//! the same layers).

use serde::{Deserialize, Serialize};
use serde_json::{Map, Value, json};
use utoipa::openapi::RefOr;
use utoipa::openapi::schema::Schema;

use super::error::ServiceError;
use super::input::present;
use super::request::{OperatingPointDto, TurnDto, default_speed, typed};
use super::shared::object;
use super::terrain::terrain_request;
use crate::model::{Problem, Status};
use crate::terrain::grid::{Grid, Units};
use crate::terrain::lattice::Lattice;
use crate::terrain::map::{CostKind, Layer, MapPlan, PointAnswer, Summary};
use crate::terrain::soil_map::SoilMap;

/// Most directions of one map.
pub const MAX_DIRECTIONS: usize = 72;
/// Most cell-directions of a JSON answer (terrain §4); larger maps use the binary formats.
pub const MAX_JSON_CELL_DIRECTIONS: usize = 1_000_000;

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

/// Travel directions of a map: `{ count }` (azimuths k · 360/N) or `{ azimuths_deg }`; default
/// 16 directions.
#[derive(Debug, Clone, PartialEq, Default, Deserialize, utoipa::ToSchema)]
#[serde(deny_unknown_fields)]
#[schema(as = MapDirections)]
pub struct DirectionsDto {
    /// N in [1, 72]: azimuths k · 360/N.
    #[serde(default, deserialize_with = "present")]
    #[schema(value_type = Option<u32>, minimum = 1, maximum = 72)]
    pub count: Option<f64>,
    /// Travel azimuths, degrees clockwise from grid north (at most 72).
    #[serde(default, deserialize_with = "present")]
    #[schema(max_items = 72)]
    pub azimuths_deg: Option<Vec<f64>>,
}

/// The turn held in every cell: exactly one of `curvature_per_m` (default 0, straight travel)
/// and `articulation_deg`.
#[derive(Debug, Clone, Copy, PartialEq, Default, Deserialize, utoipa::ToSchema)]
#[serde(deny_unknown_fields)]
#[schema(as = MapMotion)]
pub struct MotionDto {
    /// Curvature, 1/m, in [0, 10]; default 0.
    #[serde(default, deserialize_with = "present")]
    #[schema(minimum = 0.0, maximum = 10.0)]
    pub curvature_per_m: Option<f64>,
    /// Articulation, degrees, in (0, 89).
    #[serde(default, deserialize_with = "present")]
    #[schema(exclusive_minimum = 0.0, exclusive_maximum = 89.0)]
    pub articulation_deg: Option<f64>,
    /// Speed, m/s, in [0, 10.3]; default 2.
    #[serde(default, deserialize_with = "present")]
    #[schema(minimum = 0.0, maximum = 10.3)]
    pub speed_m_per_s: Option<f64>,
    /// Acceleration, m/s², in [−3, 3]; default 0.
    #[serde(default, deserialize_with = "present")]
    #[schema(minimum = -3.0, maximum = 3.0)]
    pub acceleration_m_per_s2: Option<f64>,
    /// Turn side; default left.
    #[serde(default, deserialize_with = "present")]
    pub turn: Option<TurnDto>,
}

impl MotionDto {
    /// The operating point of every lattice point before its heading: straight travel unless
    /// a curvature or an articulation is given.
    pub fn operating_point(self) -> OperatingPointDto {
        let straight = self.curvature_per_m.is_none() && self.articulation_deg.is_none();
        OperatingPointDto {
            heading_deg: Some(0.0),
            articulation_deg: self.articulation_deg,
            radius_m: None,
            curvature_per_m: if straight {
                Some(0.0)
            } else {
                self.curvature_per_m
            },
            speed_m_per_s: self.speed_m_per_s.unwrap_or_else(default_speed),
            acceleration_m_per_s2: self.acceleration_m_per_s2.unwrap_or(0.0),
            turn: self.turn.unwrap_or_default(),
        }
    }
}

/// The rounding lattice: each (cell, direction) is answered by the solution at its slope and
/// heading rounded to these steps (defaults 0.1° and 1°); or the string `exact`.
#[derive(Debug, Clone, Copy, PartialEq, Default, Deserialize, utoipa::ToSchema)]
#[serde(deny_unknown_fields)]
#[schema(as = MapLattice)]
pub struct LatticeStepsDto {
    /// Slope step, degrees, in (0, 5].
    #[serde(default, deserialize_with = "present")]
    #[schema(exclusive_minimum = 0.0, maximum = 5.0)]
    pub slope_deg: Option<f64>,
    /// Heading step, degrees, in (0, 45].
    #[serde(default, deserialize_with = "present")]
    #[schema(exclusive_minimum = 0.0, maximum = 45.0)]
    pub heading_deg: Option<f64>,
}

/// `lattice`: the string `exact`, or the rounding steps.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum LatticeDto {
    /// Every cell solved as it is.
    Exact,
    /// Slope and heading rounded to these steps.
    Steps(LatticeStepsDto),
}

impl<'de> Deserialize<'de> for LatticeDto {
    /// By the JSON type (serde's untagged enums would lose the steps' own errors).
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        struct Form;
        impl<'de> serde::de::Visitor<'de> for Form {
            type Value = LatticeDto;
            fn expecting(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
                f.write_str("\"exact\" or { \"slope_deg\": …, \"heading_deg\": … }")
            }
            fn visit_str<E: serde::de::Error>(self, s: &str) -> Result<LatticeDto, E> {
                match s {
                    "exact" => Ok(LatticeDto::Exact),
                    _ => Err(E::invalid_value(serde::de::Unexpected::Str(s), &self)),
                }
            }
            fn visit_map<A: serde::de::MapAccess<'de>>(self, m: A) -> Result<LatticeDto, A::Error> {
                LatticeStepsDto::deserialize(serde::de::value::MapAccessDeserializer::new(m))
                    .map(LatticeDto::Steps)
            }
        }
        d.deserialize_any(Form)
    }
}

pub(crate) fn lattice_schema() -> RefOr<Schema> {
    let v = json!({
        "description": "`exact` (every cell solved as it is) or the rounding steps.",
        "oneOf": [
            { "type": "string", "enum": ["exact"] },
            { "$ref": "#/components/schemas/MapLattice" }
        ]
    });
    serde_json::from_value(v).expect("static schema")
}

/// What the JSON answer carries besides grid, directions and stats.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize, utoipa::ToSchema)]
#[serde(rename_all = "snake_case")]
pub enum OutputDto {
    /// `summary`.
    Summary,
    /// `layers`.
    Layers,
    /// `geometry`.
    Geometry,
}

fn outputs_schema() -> RefOr<Schema> {
    let v = json!({
        "type": "array",
        "description": "What the JSON answer carries besides grid, directions and stats (default: summary and layers).",
        "items": { "type": "string", "enum": ["summary", "layers", "geometry"] }
    });
    serde_json::from_value(v).expect("static schema")
}

/// Cost of a map cell.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize, utoipa::ToSchema)]
#[serde(rename_all = "snake_case")]
#[schema(as = MapCost)]
pub enum MapCostDto {
    /// `|ΣF_T| / (m g)` (default).
    TractionEffort,
    /// `p_req / p_max`.
    SteeringPressureRatio,
    /// Drive power / speed, J/m.
    #[serde(rename = "energy_j_per_m")]
    #[schema(rename = "energy_j_per_m")]
    EnergyJPerM,
}

impl From<MapCostDto> for CostKind {
    fn from(c: MapCostDto) -> Self {
        match c {
            MapCostDto::TractionEffort => CostKind::TractionEffort,
            MapCostDto::SteeringPressureRatio => CostKind::SteeringPressureRatio,
            MapCostDto::EnergyJPerM => CostKind::EnergyPerMetre,
        }
    }
}

terrain_request! {
    /// Map query (terrain §4) as JSON, the DEM inline. As multipart/form-data, the part
    /// `request` holds this object without `dem`, the part `dem` a GeoTIFF and the optional part
    /// `soil_map` a uint8 GeoTIFF of soil classes.
    #[schema(as = TerrainMapRequest)]
    MapRequestDto {
        /// Directions.
        #[serde(default)]
        directions: Option<DirectionsDto>,
        /// Motion.
        #[serde(default)]
        motion: Option<MotionDto>,
        /// Cost.
        #[serde(default)]
        cost: Option<MapCostDto>,
        /// Lattice.
        #[serde(default)]
        #[schema(schema_with = lattice_schema)]
        lattice: Option<LatticeDto>,
        /// JSON outputs.
        #[serde(default)]
        #[schema(schema_with = outputs_schema)]
        outputs: Option<Vec<OutputDto>>,
    }
}

/// Parses a map request from its JSON; `dem` is the grid when it came as a file (multipart
/// part, CLI path), the JSON then must not carry one; `soil_file` likewise the soil map's
/// classes. `max_cells` bounds cells × directions.
pub fn parse_map_value(
    v: Value,
    dem: Option<Grid>,
    soil_file: Option<Grid>,
    max_cells: usize,
) -> Result<MapRequest, ServiceError> {
    parse_map_request(typed(Value::Object(object(v)?))?, dem, soil_file, max_cells)
}

/// The validated map request of a typed one (both transports); see [`parse_map_value`].
pub fn parse_map_request(
    mut r: MapRequestDto,
    dem: Option<Grid>,
    soil_file: Option<Grid>,
    max_cells: usize,
) -> Result<MapRequest, ServiceError> {
    let mut sections = r.sections();
    let grid = sections.grid(dem)?;
    let directions_deg = directions(r.directions)?;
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
    let cost = r.cost.map_or(CostKind::TractionEffort, CostKind::from);
    let lattice = lattice(r.lattice)?;
    let outputs = outputs(r.outputs.as_deref());
    let op = r.motion.unwrap_or_default().operating_point();
    let (base, soils) = sections.resolve(&grid, soil_file, op, "motion")?;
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

/// `{ "count": N }` (azimuths `k · 360/N`) or `{ "azimuths_deg": [...] }`; default 16.
fn directions(d: Option<DirectionsDto>) -> Result<Vec<f64>, ServiceError> {
    let Some(d) = d else {
        return Ok((0..16).map(|k| 22.5 * k as f64).collect());
    };
    match (d.count, d.azimuths_deg) {
        (Some(n), None) => {
            // A whole number, `8` or `8.0` (JSON Schema's `integer` is both).
            if !(n.fract() == 0.0 && (1.0..=MAX_DIRECTIONS as f64).contains(&n)) {
                return Err(ServiceError::field(
                    "directions.count",
                    format!("must be a whole number in [1, {MAX_DIRECTIONS}]"),
                ));
            }
            let n = n as u64;
            Ok((0..n).map(|k| k as f64 * 360.0 / n as f64).collect())
        }
        (None, Some(a)) if (1..=MAX_DIRECTIONS).contains(&a.len()) => a
            .iter()
            .enumerate()
            .map(|(i, x)| {
                if x.is_finite() {
                    Ok(x.rem_euclid(360.0))
                } else {
                    Err(ServiceError::field(
                        format!("directions.azimuths_deg[{i}]"),
                        "must be a finite number of degrees",
                    ))
                }
            })
            .collect(),
        (None, Some(_)) => Err(ServiceError::field(
            "directions.azimuths_deg",
            format!("must be an array of 1 to {MAX_DIRECTIONS} azimuths"),
        )),
        _ => Err(ServiceError::field(
            "directions",
            format!("must be {{ \"count\": 1…{MAX_DIRECTIONS} }} or {{ \"azimuths_deg\": [...] }}"),
        )),
    }
}

/// The lattice of `lattice` (default 0.1°, 1°).
fn lattice(l: Option<LatticeDto>) -> Result<Lattice, ServiceError> {
    let steps = match l {
        None => return Ok(Lattice::default_rounded()),
        Some(LatticeDto::Exact) => return Ok(Lattice::Exact),
        Some(LatticeDto::Steps(s)) => s,
    };
    let step = |k: &str, x: Option<f64>, default: f64, max: f64| match x {
        None => Ok(default),
        Some(x) if x > 0.0 && x <= max => Ok(x),
        Some(_) => Err(ServiceError::field(
            format!("lattice.{k}"),
            format!("must be in (0, {max}]"),
        )),
    };
    Ok(Lattice::Rounded {
        slope_step_deg: step("slope_deg", steps.slope_deg, 0.1, 5.0)?,
        heading_step_deg: step("heading_deg", steps.heading_deg, 1.0, 45.0)?,
    })
}

/// The outputs asked for (default all).
fn outputs(o: Option<&[OutputDto]>) -> Outputs {
    let Some(o) = o else {
        return Outputs {
            summary: true,
            layers: true,
            geometry: true,
        };
    };
    Outputs {
        summary: o.contains(&OutputDto::Summary),
        layers: o.contains(&OutputDto::Layers),
        geometry: o.contains(&OutputDto::Geometry),
    }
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
        parse_map_value(v, None, None, 1 << 26)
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
        let request = parse_map_value(v, None, None, 1 << 26).unwrap();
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
        let m = parse_map_value(request(json!({})), None, None, 1 << 26).unwrap();
        assert_eq!(m.directions_deg.len(), 16);
        assert_eq!(m.directions_deg[1], 22.5);
        assert_eq!(m.cost, CostKind::TractionEffort);
        assert_eq!(m.lattice, Lattice::default_rounded());
        assert_eq!(
            m.base.operating_point.steer,
            crate::model::Steer::Curvature(0.0)
        );
        let m = parse_map_value(
            request(
                json!({ "directions": { "azimuths_deg": [10, 370] }, "lattice": "exact",
                            "motion": { "articulation_deg": 20, "turn": "right" },
                            "cost": "energy_j_per_m", "outputs": ["summary"] }),
            ),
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
        // Inside `directions`, `motion` and `lattice` a member is absent or a value, never
        // `null` (as the OpenAPI document says); at the top level `null` is absent.
        for (body, at) in [
            (
                json!({ "directions": { "count": null } }),
                "directions.count",
            ),
            (
                json!({ "motion": { "speed_m_per_s": null } }),
                "motion.speed_m_per_s",
            ),
            (json!({ "motion": { "turn": null } }), "motion.turn"),
            (
                json!({ "lattice": { "slope_deg": null } }),
                "lattice.slope_deg",
            ),
        ] {
            let e = parse_map_value(request(body), None, None, 1 << 26).unwrap_err();
            assert_eq!(e.violations[0].field, at);
            assert!(e.violations[0].reason.contains("null"), "{e:?}");
        }
        let m = parse_map_value(
            request(json!({ "directions": null, "motion": null, "lattice": null })),
            None,
            None,
            1 << 26,
        )
        .unwrap();
        assert_eq!(m.directions_deg.len(), 16);
        // serde's words for an object and an enum, in the wire's.
        let e = parse_map_value(request(json!({ "motion": 5 })), None, None, 1 << 26).unwrap_err();
        assert_eq!(
            e.violations[0].reason,
            "invalid type: integer `5`, expected an object"
        );
        let e = parse_map_value(request(json!({ "cost": 5 })), None, None, 1 << 26).unwrap_err();
        assert_eq!(
            e.violations[0].reason,
            "invalid type: integer `5`, expected a string"
        );
        let mut no_dem = request(json!({}));
        no_dem.as_object_mut().unwrap().remove("dem");
        assert_eq!(field(no_dem), "dem");
        let e = parse_map_value(request(json!({})), None, None, 100).unwrap_err();
        assert!(e.violations[0].reason.contains("--max-map-cells"), "{e:?}");
    }
}
