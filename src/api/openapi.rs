//! The OpenAPI 3.1 document of the HTTP API: the paths come from the handlers'
//! `#[utoipa::path]` annotations in `http`, the schemas from the wire DTOs' `ToSchema` derives
//! (field doc comments are the descriptions, with units and ranges), plus the request shapes
//! that the parsers read from JSON without a DTO of their own, declared here.
//!
//! Two things are added after generation (see [`document`]):
//! - the `*Input` schemas of what a request may send for `vehicle`, `soil` and `model`: the full
//!   DTO's properties, none required, plus `preset` (docs/api.md: the named preset is the base and
//!   every field given overrides it, RFC 7396). They are derived from the full schemas, so both
//!   stay one list of fields;
//! - the docs/api.md examples (the files under `examples/`) as the request bodies' examples.

#![allow(dead_code)] // The types below exist for their schemas; nothing constructs them.

use serde_json::{Map, Value, json};
use utoipa::ToSchema;
use utoipa::openapi::RefOr;
use utoipa::openapi::schema::{Ref, Schema};

use crate::wire::batch::CellDto;
use crate::wire::envelope::Quantity;
use crate::wire::request::{OperatingPointDto, TurnDto, preset_names};
use crate::wire::response::MarginsOut;
use crate::wire::shared::GridDto;
use crate::wire::sweep::SweepSpec;
use crate::wire::terrain::InlineDemDto;
use crate::wire::terrain_map::{GridOut, MapStats};
use crate::wire::uncertainty::UncertaintyDto;

fn input_ref(name: &str) -> RefOr<Schema> {
    Ref::from_schema_name(name).into()
}
fn vehicle_input() -> RefOr<Schema> {
    input_ref("VehicleInput")
}
fn soil_input() -> RefOr<Schema> {
    input_ref("SoilInput")
}
fn model_input() -> RefOr<Schema> {
    input_ref("ModelInput")
}

/// What a request's `terrain` holds on `/v1/solve` and `/v1/sweep`.
#[derive(ToSchema)]
#[schema(as = TerrainInput)]
pub(crate) struct TerrainInput {
    /// Slope angle, degrees, in [0, 60); may be omitted when swept.
    #[schema(minimum = 0.0, exclusive_maximum = 60.0)]
    slope_deg: Option<f64>,
    /// Soil.
    #[schema(schema_with = soil_input)]
    soil: (),
}

/// What a request's `terrain` holds where the slopes come from elsewhere (cells, envelopes,
/// cost layers): the soil, and on envelopes with `quantity: min_radius` the slope.
#[derive(ToSchema, serde::Serialize)]
#[schema(as = SoilTerrainInput)]
pub(crate) struct SoilTerrainInput {
    /// Slope angle, degrees, in [0, 60): only on envelopes with `quantity: min_radius`.
    #[schema(minimum = 0.0, exclusive_maximum = 60.0)]
    slope_deg: Option<f64>,
    /// Soil.
    #[schema(schema_with = soil_input)]
    soil: (),
}

/// SolveRequest (docs/api.md): one steady turn on a plane slope.
#[derive(ToSchema)]
#[schema(as = SolveRequest)]
pub(crate) struct SolveRequest {
    /// Vehicle: a preset and overrides, or every field.
    #[schema(schema_with = vehicle_input)]
    vehicle: (),
    /// Slope and soil.
    terrain: TerrainInput,
    /// Heading, steer input, speed, acceleration, turn side.
    operating_point: OperatingPointDto,
    /// Model switches: a preset and overrides, or every field.
    #[schema(schema_with = model_input)]
    model: (),
}

/// A SolveRequest plus `sweep` (docs/api.md): the swept value replaces the one in the base request,
/// which may then omit it.
#[derive(ToSchema)]
#[schema(as = SweepRequest)]
pub(crate) struct SweepRequest {
    /// Vehicle.
    #[schema(schema_with = vehicle_input)]
    vehicle: (),
    /// Slope and soil.
    terrain: TerrainInput,
    /// Operating point.
    operating_point: OperatingPointDto,
    /// Model switches.
    #[schema(schema_with = model_input)]
    model: (),
    /// What to sweep.
    sweep: SweepSpec,
}

/// `invalid_cells`: what an invalid cell does to a batch.
#[derive(ToSchema)]
#[schema(as = InvalidCells)]
pub(crate) enum InvalidCellsName {
    /// The whole request is refused (400, every violation listed).
    #[schema(rename = "reject")]
    Reject,
    /// The invalid cell is answered `{ status: invalid, violations }`, the rest are solved.
    #[schema(rename = "report")]
    Report,
}

/// Batch traversability (docs/api.md): one vehicle, soil and model, many cells; answers in request
/// order.
#[derive(ToSchema)]
#[schema(as = TraversabilityRequest)]
pub(crate) struct TraversabilityRequest {
    /// Vehicle.
    #[schema(schema_with = vehicle_input)]
    vehicle: (),
    /// The soil (slopes are per cell).
    terrain: SoilTerrainInput,
    /// Model switches.
    #[schema(schema_with = model_input)]
    model: (),
    /// The cells, at most 100 000 by default (`--max-cells`).
    cells: Vec<CellDto>,
    /// Uncertain soil (optional).
    soil_uncertainty: Option<UncertaintyDto>,
    /// `reject` (default) or `report`.
    invalid_cells: Option<InvalidCellsName>,
}

/// The operating point of envelope and cost-layer requests, given at the top level: exactly one
/// of the three steer inputs (none with an envelope's `quantity: min_radius`).
#[derive(ToSchema, serde::Serialize)]
#[schema(as = TopLevelOperatingPoint)]
pub(crate) struct TopLevelOperatingPoint {
    /// Articulation (mode A), degrees, in (0, 89).
    #[schema(exclusive_minimum = 0.0, exclusive_maximum = 89.0)]
    articulation_deg: Option<f64>,
    /// Radius (mode B), m, in (0, 10000].
    #[schema(exclusive_minimum = 0.0, maximum = 10000.0)]
    radius_m: Option<f64>,
    /// Curvature, 1/m, in [0, 10] (0: straight travel, fjh or mcjh only).
    #[schema(minimum = 0.0, maximum = 10.0)]
    curvature_per_m: Option<f64>,
    /// Speed, m/s, in [0, 10.3]; default 2.
    #[schema(minimum = 0.0, maximum = 10.3)]
    speed_m_per_s: Option<f64>,
    /// Acceleration, m/s², in [−3, 3]; default 0.
    #[schema(minimum = -3.0, maximum = 3.0)]
    acceleration_m_per_s2: Option<f64>,
    /// Turn side; default left.
    turn: Option<TurnDto>,
}

/// Envelope (docs/api.md): per heading, the largest feasible slope (`max_slope`, default) or the
/// smallest feasible radius on the given slope (`min_radius`).
#[derive(ToSchema, serde::Serialize)]
#[schema(as = EnvelopeRequest)]
pub(crate) struct EnvelopeRequest {
    /// Vehicle.
    #[schema(schema_with = vehicle_input)]
    vehicle: (),
    /// The soil; `slope_deg` only with `quantity: min_radius`.
    terrain: SoilTerrainInput,
    /// Model switches.
    #[schema(schema_with = model_input)]
    model: (),
    /// The turn held at every heading (and slope).
    #[serde(flatten)]
    operating_point: TopLevelOperatingPoint,
    /// Headings, degrees; default 0 to 355 in steps of 5 (at most 3600).
    headings: Option<GridDto>,
    /// `max_slope` (default) or `min_radius`.
    quantity: Option<Quantity>,
    /// `[min, max]` radius scanned with `min_radius`, m, 0 < min < max ≤ 10000.
    #[schema(min_items = 2, max_items = 2)]
    radius_range_m: Option<Vec<f64>>,
}

/// Cost of a cost-layer cell.
#[derive(ToSchema, serde::Serialize)]
#[schema(as = CostgridCost)]
pub(crate) enum CostgridCost {
    /// `|ΣF_T| / (m g)` (default).
    #[schema(rename = "traction_effort")]
    TractionEffort,
    /// `p_req / p_max`.
    #[schema(rename = "steering_pressure_ratio")]
    SteeringPressureRatio,
}

/// Cost layer (heading × slope grid) for planners.
#[derive(ToSchema, serde::Serialize)]
#[schema(as = CostmapRequest)]
pub(crate) struct CostmapRequest {
    /// Vehicle.
    #[schema(schema_with = vehicle_input)]
    vehicle: (),
    /// The soil (the slopes are the grid's columns).
    terrain: SoilTerrainInput,
    /// Model switches.
    #[schema(schema_with = model_input)]
    model: (),
    /// The turn held at every heading (and slope).
    #[serde(flatten)]
    operating_point: TopLevelOperatingPoint,
    /// Rows: headings, degrees; default 0 to 355 in steps of 5.
    headings: Option<GridDto>,
    /// Columns: slopes, degrees, each in [0, 60); default 0 to 30 in steps of 1.
    slopes: Option<GridDto>,
    /// Cost.
    cost: Option<CostgridCost>,
}

/// Travel directions of a map: `{ count }` (azimuths k · 360/N) or `{ azimuths_deg }`; default
/// 16 directions.
#[derive(ToSchema)]
#[schema(as = MapDirections)]
pub(crate) struct MapDirections {
    /// N in [1, 72]: azimuths k · 360/N.
    #[schema(minimum = 1, maximum = 72)]
    count: Option<u32>,
    /// Travel azimuths, degrees clockwise from grid north (at most 72).
    #[schema(max_items = 72)]
    azimuths_deg: Option<Vec<f64>>,
}

/// The turn held in every cell: exactly one of `curvature_per_m` (default 0, straight travel)
/// and `articulation_deg`.
#[derive(ToSchema)]
#[schema(as = MapMotion)]
pub(crate) struct MapMotion {
    /// Curvature, 1/m, in [0, 10]; default 0.
    #[schema(minimum = 0.0, maximum = 10.0)]
    curvature_per_m: Option<f64>,
    /// Articulation, degrees, in (0, 89).
    #[schema(exclusive_minimum = 0.0, exclusive_maximum = 89.0)]
    articulation_deg: Option<f64>,
    /// Speed, m/s, in [0, 10.3]; default 2.
    #[schema(minimum = 0.0, maximum = 10.3)]
    speed_m_per_s: Option<f64>,
    /// Acceleration, m/s², in [−3, 3]; default 0.
    #[schema(minimum = -3.0, maximum = 3.0)]
    acceleration_m_per_s2: Option<f64>,
    /// Turn side; default left.
    turn: Option<TurnDto>,
}

/// The rounding lattice: each (cell, direction) is answered by the solution at its slope and
/// heading rounded to these steps (defaults 0.1° and 1°); or the string `exact`.
#[derive(ToSchema)]
#[schema(as = MapLattice)]
pub(crate) struct MapLattice {
    /// Slope step, degrees, in (0, 5].
    #[schema(exclusive_minimum = 0.0, maximum = 5.0)]
    slope_deg: Option<f64>,
    /// Heading step, degrees, in (0, 45].
    #[schema(exclusive_minimum = 0.0, maximum = 45.0)]
    heading_deg: Option<f64>,
}

fn lattice_schema() -> RefOr<Schema> {
    let v = json!({
        "description": "`exact` (every cell solved as it is) or the rounding steps.",
        "oneOf": [
            { "type": "string", "enum": ["exact"] },
            { "$ref": "#/components/schemas/MapLattice" }
        ]
    });
    serde_json::from_value(v).expect("static schema")
}

fn outputs_schema() -> RefOr<Schema> {
    let v = json!({
        "type": "array",
        "description": "What the JSON answer carries besides grid, directions and stats (default: summary and layers).",
        "items": { "type": "string", "enum": ["summary", "layers", "geometry"] }
    });
    serde_json::from_value(v).expect("static schema")
}

fn soil_classes_schema() -> RefOr<Schema> {
    let v = json!({
        "type": "object",
        "description": "Soil legend: class code (1–255, as a string key; 0 and no data are unknown soil) → soil, with `soil_map`; instead of `soil`.",
        "additionalProperties": { "$ref": "#/components/schemas/SoilInput" }
    });
    serde_json::from_value(v).expect("static schema")
}

/// Cost of a map cell.
#[derive(ToSchema)]
#[schema(as = MapCost)]
pub(crate) enum MapCost {
    /// `|ΣF_T| / (m g)` (default).
    #[schema(rename = "traction_effort")]
    TractionEffort,
    /// `p_req / p_max`.
    #[schema(rename = "steering_pressure_ratio")]
    SteeringPressureRatio,
    /// Drive power / speed, J/m.
    #[schema(rename = "energy_j_per_m")]
    EnergyJPerM,
}

/// Map query (terrain §4) as JSON, the DEM inline. As multipart/form-data, the part
/// `request` holds this object without `dem`, the part `dem` a GeoTIFF and the optional part
/// `soil_map` a uint8 GeoTIFF of soil classes.
#[derive(ToSchema)]
#[schema(as = TerrainMapRequest)]
pub(crate) struct TerrainMapRequest {
    /// Vehicle.
    #[schema(schema_with = vehicle_input)]
    vehicle: (),
    /// One soil everywhere (or `soil_classes` with `soil_map`).
    #[schema(schema_with = soil_input)]
    soil: Option<()>,
    /// Soil legend.
    #[schema(schema_with = soil_classes_schema)]
    soil_classes: Option<()>,
    /// Soil class per cell, row-major, north row first (`null` = the DEM's own NoData rule).
    soil_map: Option<Vec<Option<u8>>>,
    /// Model switches (straight travel needs shear law fjh or mcjh).
    #[schema(schema_with = model_input)]
    model: (),
    /// The elevation grid (JSON form only).
    dem: Option<InlineDemDto>,
    /// Directions.
    directions: Option<MapDirections>,
    /// Motion.
    motion: Option<MapMotion>,
    /// Cost.
    cost: Option<MapCost>,
    /// Lattice.
    #[schema(schema_with = lattice_schema)]
    lattice: Option<()>,
    /// JSON outputs.
    #[schema(schema_with = outputs_schema)]
    outputs: Option<()>,
}

/// A map request with its DEM as a file.
#[derive(ToSchema)]
#[schema(as = TerrainMapMultipart)]
pub(crate) struct TerrainMapMultipart {
    /// The map request JSON, without `dem`.
    #[schema(value_type = String)]
    request: String,
    /// The DEM: a single-band GeoTIFF (int16/uint16/int32/float32/float64, stripped or tiled,
    /// none/LZW/Deflate, NoData).
    #[schema(value_type = String, format = Binary)]
    dem: Vec<u8>,
    /// Soil classes per cell: a uint8 GeoTIFF on the DEM's grid.
    #[schema(value_type = Option<String>, format = Binary)]
    soil_map: Option<Vec<u8>>,
}

/// Map answer as JSON (terrain §4): row-major, north row first, `null` for unknown.
#[derive(ToSchema)]
#[schema(as = TerrainMapResponse)]
pub(crate) struct TerrainMapResponse {
    /// Grid.
    grid: GridOut,
    /// Travel azimuths, degrees clockwise from grid north.
    directions_deg: Vec<f64>,
    /// The lattice used.
    #[schema(schema_with = lattice_schema)]
    lattice: (),
    /// The cost definition.
    cost: MapCost,
    /// Slope per cell, degrees (with `outputs: [geometry]`).
    slope_deg: Option<Vec<Option<f64>>>,
    /// Aspect per cell, degrees clockwise from north, downhill direction.
    aspect_deg: Option<Vec<Option<f64>>>,
    /// Per direction (with `layers`).
    layers: Option<Vec<MapLayer>>,
    /// Summary (with `summary`).
    summary: Option<MapSummary>,
    /// Stats.
    stats: MapStats,
}

fn map_status_schema() -> RefOr<Schema> {
    let mut names: Vec<Value> = crate::model::Status::ALL
        .iter()
        .map(|s| json!(s.name()))
        .collect();
    names.push(json!("unknown"));
    names.retain(|n| n != "unknown");
    names.push(Value::Null);
    let v = json!({
        "type": "array",
        "description": "Status per cell; `null` where unknown (NoData, or the DEM's edge).",
        "items": { "type": ["string", "null"], "enum": names }
    });
    serde_json::from_value(v).expect("static schema")
}

/// One direction's layers.
#[derive(ToSchema)]
#[schema(as = MapLayer)]
pub(crate) struct MapLayer {
    /// Travel azimuth, degrees.
    direction_deg: f64,
    /// Status per cell.
    #[schema(schema_with = map_status_schema)]
    status: (),
    /// Cost per cell where feasible, else `null`.
    cost: Vec<Option<f64>>,
}

/// Map summary.
#[derive(ToSchema)]
#[schema(as = MapSummary)]
pub(crate) struct MapSummary {
    /// Cells with a known slope.
    known_cells: usize,
    /// Cells without (NoData, edge).
    unknown_cells: usize,
    /// Cells passable in at least one direction.
    passable_any_direction: usize,
    /// Cells passable in every direction.
    passable_all_directions: usize,
    /// Feasible cells per direction.
    feasible_per_direction: Vec<usize>,
    /// Cell-directions per status.
    status_counts: std::collections::BTreeMap<String, usize>,
    /// Largest slope, degrees.
    max_slope_deg: Option<f64>,
    /// `[least, greatest]` cost over the feasible cell-directions.
    #[schema(min_items = 2, max_items = 2)]
    cost_range: Option<Vec<f64>>,
}

/// A GeoJSON LineString (terrain §5), in the DEM's CRS.
#[derive(ToSchema)]
#[schema(as = RouteGeometry)]
pub(crate) struct RouteGeometry {
    /// `LineString`.
    #[schema(rename = "type")]
    geometry_type: LineStringType,
    /// `[x, y]` pairs, at least 2.
    #[schema(min_items = 2)]
    coordinates: Vec<[f64; 2]>,
}

/// The GeoJSON type `LineString`.
#[derive(ToSchema)]
#[schema(as = LineStringType)]
pub(crate) enum LineStringType {
    /// LineString.
    LineString,
}

/// Route check (terrain §5) as JSON, the DEM inline (multipart as for the map).
#[derive(ToSchema)]
#[schema(as = TerrainRouteRequest)]
pub(crate) struct TerrainRouteRequest {
    /// Vehicle.
    #[schema(schema_with = vehicle_input)]
    vehicle: (),
    /// One soil everywhere (or `soil_classes` with `soil_map`).
    #[schema(schema_with = soil_input)]
    soil: Option<()>,
    /// Soil legend.
    #[schema(schema_with = soil_classes_schema)]
    soil_classes: Option<()>,
    /// Soil class per cell.
    soil_map: Option<Vec<Option<u8>>>,
    /// Model switches (fjh or mcjh: routes run straight in places).
    #[schema(schema_with = model_input)]
    model: (),
    /// The elevation grid (JSON form only).
    dem: Option<InlineDemDto>,
    /// The route.
    route: RouteGeometry,
    /// Speed, m/s, in [0, 10.3]; default 2.
    #[schema(minimum = 0.0, maximum = 10.3)]
    speed_m_per_s: Option<f64>,
    /// Resampling distance, m, > 0; default half a cell.
    #[schema(exclusive_minimum = 0.0)]
    sample_spacing_m: Option<f64>,
    /// Window of the tangent and curvature, m, > 0; default 30.
    #[schema(exclusive_minimum = 0.0)]
    curvature_window_m: Option<f64>,
}

/// A route request with its DEM as a file.
#[derive(ToSchema)]
#[schema(as = TerrainRouteMultipart)]
pub(crate) struct TerrainRouteMultipart {
    /// The route request JSON, without `dem`.
    request: String,
    /// The DEM GeoTIFF.
    #[schema(value_type = String, format = Binary)]
    dem: Vec<u8>,
    /// Soil classes per cell: a uint8 GeoTIFF on the DEM's grid.
    #[schema(value_type = Option<String>, format = Binary)]
    soil_map: Option<Vec<u8>>,
}

fn sample_status_schema() -> RefOr<Schema> {
    let mut names: Vec<Value> = crate::model::Status::ALL
        .iter()
        .map(|s| json!(s.name()))
        .collect();
    names.push(json!("unknown"));
    serde_json::from_value(json!({
        "type": "string",
        "description": "Status at the sample (`unknown`: off the DEM or on NoData).",
        "enum": names
    }))
    .expect("static schema")
}

fn sample_limiting_schema() -> RefOr<Schema> {
    let mut names: Vec<Value> = vec![json!("none")];
    names.extend(
        crate::model::Status::ALL
            .iter()
            .filter(|s| **s != crate::model::Status::Ok)
            .map(|s| json!(s.name())),
    );
    names.push(json!("unknown"));
    serde_json::from_value(json!({
        "type": "string",
        "description": "`none` when feasible, else the infeasible status (`unknown` off the DEM).",
        "enum": names
    }))
    .expect("static schema")
}

/// Properties of one route sample.
#[derive(ToSchema)]
#[schema(as = RouteSampleProperties)]
pub(crate) struct RouteSampleProperties {
    /// Distance along the route, m.
    distance_m: f64,
    /// Elevation (bilinear), m.
    elevation_m: Option<f64>,
    /// Slope, degrees.
    slope_deg: Option<f64>,
    /// Aspect (downhill azimuth), degrees clockwise from north.
    aspect_deg: Option<f64>,
    /// Heading on the slope (spec convention), degrees.
    heading_deg: Option<f64>,
    /// Path curvature, 1/m (magnitude; the side is `turn`).
    curvature_per_m: f64,
    /// Turn side.
    turn: TurnDto,
    /// Status.
    #[schema(schema_with = sample_status_schema)]
    status: (),
    /// Feasible.
    feasible: bool,
    /// Limiting factor.
    #[schema(schema_with = sample_limiting_schema)]
    limiting_factor: (),
    /// Margins.
    margins: Option<MarginsOut>,
    /// Steering pressure needed, Pa.
    steering_pressure_pa: Option<f64>,
    /// `|ΣF_T| / (m g)`.
    traction_effort: Option<f64>,
    /// Drive power, W.
    drive_power_w: Option<f64>,
}

/// Properties of the route's own feature.
#[derive(ToSchema)]
#[schema(as = RouteSummaryProperties)]
pub(crate) struct RouteSummaryProperties {
    /// Every sample feasible.
    feasible: bool,
    /// Route length, m.
    length_m: f64,
    /// Samples.
    samples: usize,
    /// The most frequent infeasible status (`none` when feasible).
    worst_limiting_factor: String,
    /// First infeasible sample's distance, m (omitted when feasible).
    first_infeasible_distance_m: Option<f64>,
    /// Largest traction effort.
    max_traction_effort: Option<f64>,
    /// Drive energy along the route, J (omitted when a sample has none).
    energy_j: Option<f64>,
}

fn route_feature_collection() -> RefOr<Schema> {
    serde_json::from_value(json!({
        "type": "object",
        "description": "GeoJSON FeatureCollection (RFC 7946): one Point feature per sample, then the route's LineString feature.",
        "required": ["type", "features"],
        "properties": {
            "type": { "type": "string", "enum": ["FeatureCollection"] },
            "features": {
                "type": "array",
                "items": { "oneOf": [
                    {
                        "type": "object",
                        "required": ["type", "geometry", "properties"],
                        "properties": {
                            "type": { "type": "string", "enum": ["Feature"] },
                            "geometry": {
                                "type": "object",
                                "required": ["type", "coordinates"],
                                "properties": {
                                    "type": { "type": "string", "enum": ["Point"] },
                                    "coordinates": { "type": "array", "items": { "type": "number" }, "minItems": 2, "maxItems": 2 }
                                }
                            },
                            "properties": { "$ref": "#/components/schemas/RouteSampleProperties" }
                        }
                    },
                    {
                        "type": "object",
                        "required": ["type", "geometry", "properties"],
                        "properties": {
                            "type": { "type": "string", "enum": ["Feature"] },
                            "geometry": { "$ref": "#/components/schemas/RouteGeometry" },
                            "properties": { "$ref": "#/components/schemas/RouteSummaryProperties" }
                        }
                    }
                ] }
            }
        }
    }))
    .expect("static schema")
}

/// Route answer (GeoJSON). Written by hand: its schema is the FeatureCollection itself, which
/// no DTO of ours describes (the answer is built as GeoJSON in `wire::terrain_route`).
pub(crate) struct TerrainRouteResponse;

impl utoipa::PartialSchema for TerrainRouteResponse {
    fn schema() -> RefOr<Schema> {
        route_feature_collection()
    }
}

impl ToSchema for TerrainRouteResponse {
    fn name() -> std::borrow::Cow<'static, str> {
        "TerrainRouteResponse".into()
    }
}

fn preset_map() -> RefOr<Schema> {
    serde_json::from_value(json!({
        "type": "object",
        "description": "Preset name → its values (every field of the kind's schema).",
        "additionalProperties": { "type": "object" }
    }))
    .expect("static schema")
}

/// Every preset's values.
#[derive(ToSchema)]
#[schema(as = PresetsResponse)]
pub(crate) struct PresetsResponse {
    /// Vehicle presets (fields of `Vehicle`).
    #[schema(schema_with = preset_map)]
    vehicle: (),
    /// Soil presets (fields of `Soil`).
    #[schema(schema_with = preset_map)]
    soil: (),
    /// Model presets (fields of `Model`).
    #[schema(schema_with = preset_map)]
    model: (),
}

/// Health and readiness.
#[derive(ToSchema)]
#[schema(as = HealthStatus)]
pub(crate) struct HealthStatus {
    /// `ok` (healthz), `ready` or `draining` (readyz).
    status: String,
}

/// The `*Input` schemas derived from the full ones: (full, input, preset kind).
const INPUTS: [(&str, &str, Option<&str>); 7] = [
    ("Vehicle", "VehicleInput", Some("vehicle")),
    ("Unit", "UnitInput", None),
    ("Track", "TrackInput", None),
    ("Joint", "JointInput", None),
    ("Steering", "SteeringInput", None),
    ("Soil", "SoilInput", Some("soil")),
    ("Model", "ModelInput", Some("model")),
];

/// The rules between a vehicle's fields that a JSON Schema cannot state (model §1), as the
/// vehicle's description says them; `tests/openapi/schemathesis_hooks.py` keeps schemathesis'
/// positive cases within them.
const CROSS_FIELD_RULES: &str = " Rules between fields, on the vehicle after the merge (model §1): \
     `track.width_m < track.gauge_m`; for each unit `|cg_lateral_offset_m| < track.gauge_m / 2`, \
     `|cg_longitudinal_offset_m| < track.contact_length_m / 2` and \
     `track.contact_length_m / 2 < joint_distance_m ≤ 20`; `steering.rod_m < steering.bore_m`. \
     A request that breaks one is answered 400 naming the field.";

/// Rewrites `$ref`s to the full schemas into their `*Input` forms.
fn to_input_refs(v: &mut Value) {
    match v {
        Value::Object(m) => {
            if let Some(Value::String(r)) = m.get_mut("$ref") {
                for (full, input, _) in INPUTS {
                    if r == &format!("#/components/schemas/{full}") {
                        *r = format!("#/components/schemas/{input}");
                    }
                }
            }
            m.values_mut().for_each(to_input_refs);
        }
        Value::Array(a) => a.iter_mut().for_each(to_input_refs),
        _ => {}
    }
}

fn add_inputs(schemas: &mut Map<String, Value>) {
    for (full, input, preset) in INPUTS {
        let Some(mut s) = schemas.get(full).cloned() else {
            continue;
        };
        let Some(obj) = s.as_object_mut() else {
            continue;
        };
        obj.remove("required");
        let mut text = format!(
            "`{full}` as a request gives it: every field of `{full}` is optional here, and a \
             field given overrides the base (RFC 7396 merge patch)."
        );
        if let Some(kind) = preset {
            text.push_str(
                " The base is the preset named by `preset`; without a preset every field of the \
                 full schema is required.",
            );
            let names = preset_names(kind);
            if let Some(Value::Object(props)) = obj.get_mut("properties") {
                props.insert(
                    "preset".into(),
                    json!({
                        "type": "string",
                        "enum": names,
                        "description": format!("The {kind} preset to start from (GET /v1/presets/{kind}/{{name}} shows its values)."),
                    }),
                );
            }
        }
        if full == "Vehicle" {
            text.push_str(CROSS_FIELD_RULES);
        }
        if full == "Soil" {
            text.push_str(
                " Rule between fields, on the soil after the merge (model §1.3): \
                 `shoe_friction_angle_deg ≤ friction_angle_deg` and their sum below 90.",
            );
        }
        obj.insert("description".into(), json!(text));
        to_input_refs(&mut s);
        if preset.is_some() {
            // What the server enforces: a preset, or every field of the full schema.
            s["anyOf"] = json!([
                { "required": ["preset"] },
                { "$ref": format!("#/components/schemas/{full}") },
            ]);
        }
        schemas.insert(input.into(), s);
    }
}

/// The docs/api.md examples as the request bodies' examples: (path, example).
fn examples() -> Vec<(&'static str, Value)> {
    let file = |text: &str| serde_json::from_str::<Value>(text).expect("examples/ is JSON");
    let solve = file(include_str!("../../examples/solve_request.json"));
    let mut sweep = solve.clone();
    sweep["operating_point"]
        .as_object_mut()
        .expect("operating point")
        .remove("heading_deg");
    sweep["sweep"] = json!({ "parameter": "heading_deg", "from": 0, "to": 360, "step": 30 });
    let mut map = file(include_str!("../../examples/terrain/map_request.json"));
    map["dem"] = json!({
        "rows": 3, "cols": 3, "cell_size_m": [10.0, 10.0], "origin": [0.0, 30.0],
        "elevation_m": [3.6, 3.6, 3.6, 1.8, 1.8, 1.8, 0.0, 0.0, 0.0]
    });
    map["outputs"] = json!(["summary", "layers"]);
    // The grids of the envelope and cost-layer examples are coarser than the files' (30° and
    // 5° steps): what Swagger's "try it out" sends should answer at once.
    let mut envelope = file(include_str!("../../examples/envelope_request.json"));
    envelope["headings"] = json!({ "from": 0, "to": 330, "step": 30 });
    let mut costmap = file(include_str!("../../examples/costmap_request.json"));
    costmap["headings"] = json!({ "from": 0, "to": 330, "step": 30 });
    costmap["slopes"] = json!({ "from": 0, "to": 30, "step": 5 });
    let mut route = file(include_str!("../../examples/terrain/route_request.json"));
    route["dem"] = map["dem"].clone();
    route["route"]["coordinates"] = json!([[5.0, 5.0], [25.0, 25.0]]);
    route["sample_spacing_m"] = json!(5.0);
    route["curvature_window_m"] = json!(10.0);
    vec![
        ("/v1/solve", solve),
        ("/v1/sweep", sweep),
        (
            "/v1/traversability",
            file(include_str!("../../examples/traverse_request.json")),
        ),
        ("/v1/envelope", envelope),
        ("/v1/costmap", costmap),
        ("/v1/terrain/map", map),
        ("/v1/terrain/route", route),
    ]
}

/// The example request body of `path` (the one the document shows), for tests and clients.
pub fn example(path: &str) -> Option<Value> {
    examples()
        .into_iter()
        .find(|(p, _)| *p == path)
        .map(|e| e.1)
}

/// Binary answers (GeoTIFF, zip, PNG, the cost grid) as what they are: a byte string of their
/// media type (OpenAPI 3.1 §4.8.14), not the array of integers utoipa writes for `Vec<u8>`.
fn binary_media(doc: &mut Value) {
    let Some(Value::Object(paths)) = doc.get_mut("paths") else {
        return;
    };
    for op in paths.values_mut().filter_map(Value::as_object_mut) {
        for op in op.values_mut() {
            let Some(Value::Object(responses)) = op.get_mut("responses") else {
                continue;
            };
            for r in responses.values_mut() {
                let Some(Value::Object(content)) = r.get_mut("content") else {
                    continue;
                };
                for (media, body) in content.iter_mut() {
                    if !media.contains("json") && media != "text/plain" {
                        body["schema"] = json!({
                            "type": "string",
                            "format": "binary",
                            "contentMediaType": media,
                        });
                    }
                }
            }
        }
    }
}

/// The `request` part of the multipart map and route bodies as what it is: the JSON request
/// without `dem` (which is the `dem` part), sent as `application/json`.
fn multipart_parts(doc: &mut Value) {
    for (multipart, json_request) in [
        ("TerrainMapMultipart", "TerrainMapRequest"),
        ("TerrainRouteMultipart", "TerrainRouteRequest"),
    ] {
        let Some(mut request) = doc
            .pointer(&format!("/components/schemas/{json_request}"))
            .cloned()
        else {
            continue;
        };
        if let Some(Value::Object(props)) = request.get_mut("properties") {
            props.remove("dem");
        }
        if let Some(Value::Array(required)) = request.get_mut("required") {
            required.retain(|r| r != "dem");
        }
        request["description"] = json!("The request JSON without `dem` (the `dem` part).");
        if let Some(part) = doc.pointer_mut(&format!(
            "/components/schemas/{multipart}/properties/request"
        )) {
            *part = request;
        }
    }
    let Some(Value::Object(paths)) = doc.get_mut("paths") else {
        return;
    };
    for path in ["/v1/terrain/map", "/v1/terrain/route"] {
        if let Some(media) = paths
            .get_mut(path)
            .and_then(|p| p.pointer_mut("/post/requestBody/content/multipart~1form-data"))
        {
            media["encoding"] = json!({ "request": { "contentType": "application/json" } });
        }
    }
}

/// A property schema without `null` among its types: `[T, "null"]` → `T`, and a `oneOf` or
/// `anyOf` of `{ "type": "null" }` and one other → that other.
fn not_null(p: &mut Value) {
    if let Some(Value::Array(types)) = p.get_mut("type") {
        types.retain(|t| t != "null");
        if types.len() == 1 {
            p["type"] = types[0].clone();
        }
        return;
    }
    for key in ["oneOf", "anyOf"] {
        if let Some(Value::Array(alts)) = p.get(key) {
            let rest: Vec<Value> = alts
                .iter()
                .filter(|a| a.get("type").and_then(Value::as_str) != Some("null"))
                .cloned()
                .collect();
            if rest.len() == 1 && alts.len() == 2 {
                let obj = p.as_object_mut().expect("object");
                obj.remove(key);
                let keep = rest.into_iter().next().expect("one");
                for (k, v) in keep.as_object().cloned().unwrap_or_default() {
                    obj.entry(k).or_insert(v);
                }
            }
        }
    }
}

/// The soil legend's keys as a pattern (class codes 1–255), on every legend in `v` (utoipa's
/// `Schema` has no `propertyNames`).
fn legend_keys(v: &mut Value) {
    match v {
        Value::Object(m) => {
            let legend = m
                .get("additionalProperties")
                .and_then(|a| a.get("$ref"))
                .and_then(Value::as_str)
                == Some("#/components/schemas/SoilInput");
            if legend {
                m.insert(
                    "propertyNames".into(),
                    json!({ "pattern": "^(25[0-5]|2[0-4][0-9]|1[0-9][0-9]|[1-9][0-9]?)$" }),
                );
            }
            m.values_mut().for_each(legend_keys);
        }
        Value::Array(a) => a.iter_mut().for_each(legend_keys),
        _ => {}
    }
}

/// The `allOf` of object schemas `name` is made of, as one object schema that refuses unknown
/// members (`additionalProperties: false` inside an `allOf` part would refuse the other parts'
/// members).
fn flatten(schemas: &mut Map<String, Value>, name: &str) {
    let Some(Value::Array(parts)) = schemas.get(name).and_then(|s| s.get("allOf")).cloned() else {
        return;
    };
    let (mut props, mut required) = (Map::new(), Vec::new());
    for part in parts {
        let part = match part.get("$ref").and_then(Value::as_str) {
            Some(r) => r
                .strip_prefix("#/components/schemas/")
                .and_then(|n| schemas.get(n))
                .cloned()
                .unwrap_or_default(),
            None => part,
        };
        if let Some(Value::Object(p)) = part.get("properties") {
            props.extend(p.clone());
        }
        if let Some(Value::Array(r)) = part.get("required") {
            required.extend(r.iter().cloned());
        }
    }
    let s = schemas.get_mut(name).expect("present");
    let obj = s.as_object_mut().expect("object");
    obj.remove("allOf");
    obj.insert("type".into(), json!("object"));
    obj.insert("properties".into(), Value::Object(props));
    obj.insert("required".into(), Value::Array(required));
    obj.insert("additionalProperties".into(), json!(false));
}

/// What the server enforces of the requests, said in the schema where JSON Schema can say it
/// without conditionals (which schemathesis does not generate from). The rest is said in
/// words: between a vehicle's fields and its preset ([`CROSS_FIELD_RULES`]), and between a
/// request's members ([`MEMBER_RULES`]); `tests/openapi/schemathesis_hooks.py` keeps the
/// positive cases within them.
/// - in the nested objects of the hand-read requests (`directions`, `motion`, a route), a
///   member is absent or a value, never `null`;
/// - a solve's `terrain.slope_deg` and `operating_point.heading_deg` are required, and a solve
///   has exactly one of `articulation_deg`, `radius_m` and `curvature_per_m`;
/// - a multipart body has no parts but `request`, `dem` and `soil_map`;
/// - a map's `directions` has exactly one of `count` and `azimuths_deg`;
/// - the JSON form of a map or route has its `dem`, whose `cell_size_m` and `origin` are pairs;
///   a route vertex is `[x, y]` or `[x, y, z]`;
/// - a batch has at least one cell;
/// - the soil ranges of model §1.3 (they hold for a rigid soil's record too), and a soil legend's
///   keys are class codes;
/// - a count (`dem.rows`, `dem.cols`, `directions.count`, `soil_uncertainty.samples`) may be
///   written `52.0`, which JSON Schema's `integer` includes.
fn request_rules(doc: &mut Value) {
    legend_keys(doc);
    let Some(Value::Object(out)) = doc.pointer_mut("/components/schemas") else {
        return;
    };
    for name in ["MapDirections", "MapMotion", "MapLattice", "RouteGeometry"] {
        if let Some(Value::Object(props)) = out.get_mut(name).and_then(|s| s.get_mut("properties"))
        {
            props.values_mut().for_each(not_null);
        }
    }
    if let Some(r) = out.get_mut("SolveRequest") {
        r["properties"]["terrain"] = json!({
            "allOf": [
                { "$ref": "#/components/schemas/TerrainInput" },
                { "required": ["slope_deg"], "properties": { "slope_deg": {
                    "type": "number", "minimum": 0.0, "exclusiveMaximum": 60.0 } } },
            ],
            "description": "Slope and soil.",
        });
    }
    // `required` of a typed request's member means a number too: `null` is its absence.
    let given = |k: &str| json!({ "required": [k], "properties": { k: { "type": "number" } } });
    let one_steer = json!([
        given("articulation_deg"),
        given("radius_m"),
        given("curvature_per_m"),
    ]);
    if let Some(r) = out.get_mut("SolveRequest") {
        r["properties"]["operating_point"] = json!({
            "allOf": [
                { "$ref": "#/components/schemas/OperatingPoint" },
                { "allOf": [given("heading_deg")], "oneOf": one_steer },
            ],
            "description": "Heading, exactly one steer input, speed, acceleration, turn side.",
        });
    }
    // The typed and the hand-read requests refuse members they do not know.
    for name in [
        "SolveRequest",
        "SweepRequest",
        "TraversabilityRequest",
        "TerrainMapRequest",
        "TerrainRouteRequest",
        "VehicleInput",
        "UnitInput",
        "TrackInput",
        "JointInput",
        "SteeringInput",
        "SoilInput",
        "ModelInput",
        "TerrainInput",
        "SoilTerrainInput",
        "OperatingPoint",
        "InlineDemDto",
        "MapDirections",
        "MapMotion",
        "MapLattice",
        "RouteGeometry",
        "ValueGrid",
        "SweepSpec",
    ] {
        if let Some(r) = out.get_mut(name) {
            r["additionalProperties"] = json!(false);
        }
    }
    for name in ["TerrainMapMultipart", "TerrainRouteMultipart"] {
        if let Some(r) = out
            .get_mut(name)
            .and_then(|m| m.pointer_mut("/properties/request"))
        {
            r["additionalProperties"] = json!(false);
        }
    }
    if let Some(Value::Object(props)) = out
        .get_mut("InlineDemDto")
        .and_then(|d| d.get_mut("properties"))
    {
        for pair in ["cell_size_m", "origin"] {
            if let Some(p) = props.get_mut(pair) {
                p["minItems"] = json!(2);
                p["maxItems"] = json!(2);
            }
        }
        if let Some(items) = props
            .get_mut("cell_size_m")
            .and_then(|p| p.get_mut("items"))
        {
            items["exclusiveMinimum"] = json!(0.0);
        }
    }
    for name in ["TerrainMapMultipart", "TerrainRouteMultipart"] {
        if let Some(m) = out.get_mut(name) {
            m["additionalProperties"] = json!(false);
        }
    }
    for (name, rules) in MEMBER_RULES {
        if let Some(Value::Object(r)) = out.get_mut(name) {
            let d = r.entry("description").or_insert_with(|| json!(""));
            let text = format!(
                "{} Rules between members: {rules}",
                d.as_str().unwrap_or("")
            );
            *d = json!(text.trim_start());
        }
    }
    for name in ["TerrainMapRequest", "TerrainRouteRequest"] {
        if let Some(r) = out.get_mut(name) {
            if let Some(Value::Array(req)) = r.get_mut("required") {
                req.push(json!("dem"));
            }
            if let Some(d) = r.pointer_mut("/properties/dem") {
                not_null(d);
            }
        }
    }
    if let Some(r) = out.get_mut("TraversabilityRequest") {
        r["properties"]["cells"]["minItems"] = json!(1);
    }
    if let Some(d) = out.get_mut("MapDirections") {
        // `oneOf`: exactly one branch holds, so not both.
        d["oneOf"] = json!([{ "required": ["count"] }, { "required": ["azimuths_deg"] }]);
        d["properties"]["azimuths_deg"]["minItems"] = json!(1);
    }
    if let Some(c) = out.get_mut("RouteGeometry") {
        c["properties"]["coordinates"]["items"] = json!({
            "type": "array", "items": { "type": "number" }, "minItems": 2, "maxItems": 3,
            "description": "[x, y] in the DEM's CRS (a third value, elevation, is ignored)."
        });
    }
    if let Some(p) = out
        .get_mut("SoilUncertainty")
        .and_then(|u| u.pointer_mut("/properties/parameters"))
    {
        p["minProperties"] = json!(1);
        let names = crate::model::planning::uncertain::SOIL_PARAMETERS.map(|(_, n)| n);
        p["propertyNames"] = json!({ "enum": names });
    }
    for name in ["TerrainInput", "SoilTerrainInput"] {
        if let Some(p) = out
            .get_mut(name)
            .and_then(|t| t.pointer_mut("/properties/slope_deg"))
        {
            not_null(p);
        }
    }
    for name in ["CostmapRequest", "EnvelopeRequest"] {
        flatten(out, name);
    }
    for name in ["Soil", "SoilInput"] {
        let Some(Value::Object(props)) = out.get_mut(name).and_then(|s| s.get_mut("properties"))
        else {
            continue;
        };
        for (field, range) in [
            ("n", json!({ "minimum": 0.1, "maximum": 2.0 })),
            ("kc", json!({ "minimum": 0.0, "maximum": 1e9 })),
            ("kphi", json!({ "exclusiveMinimum": 0.0, "maximum": 1e12 })),
            ("cohesion_pa", json!({ "minimum": 0.0, "maximum": 1e6 })),
            (
                "friction_angle_deg",
                json!({ "minimum": 0.0, "maximum": 50.0 }),
            ),
            (
                "unit_weight_n_per_m3",
                json!({ "minimum": 1000.0, "maximum": 25000.0 }),
            ),
            // At most `friction_angle_deg`: a rule between fields (see `MEMBER_RULES`).
            ("shoe_friction_angle_deg", json!({ "minimum": 0.0 })),
        ] {
            if let (Some(Value::Object(p)), Value::Object(r)) = (props.get_mut(field), range) {
                p.extend(r);
            }
        }
    }
}

/// The rules between a request's members that the schema leaves to words (they depend on
/// another member's value), by request schema.
const MEMBER_RULES: [(&str, &str); 6] = [
    (
        "SweepRequest",
        "`terrain.slope_deg` and `operating_point.heading_deg` are required unless swept; \
         `operating_point` has exactly one of `articulation_deg`, `radius_m` and \
         `curvature_per_m`, or none when one of them is swept.",
    ),
    (
        "EnvelopeRequest",
        "with `quantity: max_slope` (the default) no `terrain.slope_deg` and exactly one of \
         `articulation_deg`, `radius_m` and `curvature_per_m`; with `min_radius` \
         `terrain.slope_deg` and none of them; `headings` has at most 3 600 values.",
    ),
    (
        "CostmapRequest",
        "no `terrain.slope_deg` (the columns are the slopes); exactly one of \
         `articulation_deg`, `radius_m` and `curvature_per_m`.",
    ),
    (
        "TraversabilityRequest",
        "no `terrain.slope_deg` (each cell has its slope); with `invalid_cells: reject` (the \
         default) every cell is valid (the operating point's ranges, a slope in [0, 60), \
         exactly one of `articulation_deg`, `radius_m` and `curvature_per_m`), with `report` an \
         invalid cell is answered `invalid` in its place.",
    ),
    (
        "TerrainMapRequest",
        "either `soil`, or `soil_classes` with `soil_map`; straight travel (`motion` without \
         a turn) needs `model.shear_law` fjh or mcjh.",
    ),
    (
        "TerrainRouteRequest",
        "either `soil`, or `soil_classes` with `soil_map`; the route meets the DEM; \
         `model.shear_law` is fjh or mcjh (a route runs straight in places).",
    ),
];

/// The finished document as JSON (built once per process).
pub fn document() -> &'static Value {
    static DOC: std::sync::OnceLock<Value> = std::sync::OnceLock::new();
    DOC.get_or_init(|| {
        use utoipa::OpenApi;
        let mut doc = serde_json::to_value(super::http::ApiDoc::openapi())
            .expect("the OpenAPI document serialises");
        if let Some(Value::Object(schemas)) = doc.pointer_mut("/components/schemas") {
            add_inputs(schemas);
        }
        binary_media(&mut doc);
        multipart_parts(&mut doc);
        request_rules(&mut doc);
        for (path, example) in examples() {
            if let Some(Value::Object(media)) = doc.pointer_mut(&format!(
                "/paths/{}/post/requestBody/content/application~1json",
                path.replace('/', "~1")
            )) {
                media.insert("example".into(), example);
            }
        }
        doc
    })
}
