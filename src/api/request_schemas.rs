//! The OpenAPI shapes of what has no typed value of its own: the multipart forms of the map
//! and route requests, a map's JSON answer, a route's GeoJSON, the presets and health answers.
//! They exist for their schemas, which the handlers' `#[utoipa::path]` annotations name and
//! [`super::openapi`] completes. Every request's schema is derived from its own typed request.

#![allow(dead_code)] // The types below exist for their schemas; nothing constructs them.

use serde_json::{Value, json};
use utoipa::ToSchema;
use utoipa::openapi::RefOr;
use utoipa::openapi::schema::Schema;

use crate::wire::request::TurnDto;
use crate::wire::response::MarginsOut;
use crate::wire::terrain_map::{GridOut, MapCostDto as MapCost, MapStats, lattice_schema};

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

/// The wire names of the statuses (`ok` first unless `feasible` names it `none`), then
/// `last` (`unknown`, or `null` in a map layer).
fn status_names(feasible: Option<&str>, last: Value) -> Vec<Value> {
    let mut names: Vec<Value> = feasible.map(|n| json!(n)).into_iter().collect();
    let statuses = crate::model::Status::ALL.iter();
    names.extend(
        statuses
            .filter(|s| feasible.is_none() || **s != crate::model::Status::Ok)
            .map(|s| json!(s.name())),
    );
    names.push(last);
    names
}

/// A schema from its JSON form.
fn schema(v: Value) -> RefOr<Schema> {
    serde_json::from_value(v).expect("static schema")
}

fn map_status_schema() -> RefOr<Schema> {
    schema(json!({
        "type": "array",
        "description": "Status per cell; `null` where unknown (NoData, or the DEM's edge).",
        "items": { "type": ["string", "null"], "enum": status_names(None, Value::Null) }
    }))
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
    schema(json!({
        "type": "string",
        "description": "Status at the sample (`unknown`: off the DEM or on NoData).",
        "enum": status_names(None, json!("unknown"))
    }))
}

fn sample_limiting_schema() -> RefOr<Schema> {
    schema(json!({
        "type": "string",
        "description": "`none` when feasible, else the infeasible status (`unknown` off the DEM).",
        "enum": status_names(Some("none"), json!("unknown"))
    }))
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
