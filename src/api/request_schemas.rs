//! The OpenAPI shapes of the map and route requests and answers, whose members other than the
//! typed sections the parsers read from JSON by hand (and a map's layers, a route's GeoJSON):
//! they exist for their schemas, which the handlers' `#[utoipa::path]` annotations name and
//! [`super::openapi`] completes. Every other request's schema is derived from its own typed
//! request.

#![allow(dead_code)] // The types below exist for their schemas; nothing constructs them.

use serde_json::{Value, json};
use utoipa::ToSchema;
use utoipa::openapi::RefOr;
use utoipa::openapi::schema::Schema;

use crate::wire::request::TurnDto;
use crate::wire::response::MarginsOut;
use crate::wire::terrain::InlineDemDto;
use crate::wire::terrain_map::{GridOut, MapStats};

use crate::wire::schema::{model_input, soil_input, vehicle_input};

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
