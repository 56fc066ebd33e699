//! Protobuf ↔ wire conversions of the terrain calls (terrain §4, §5): `TerrainMap` and
//! `RouteCheck` requests become the typed requests HTTP deserialises (and the DEM and soil map
//! when they came as files), and go through the same validation; answers are built from the
//! same [`MapAnswer`] and the same GeoJSON route answer, so both transports say the same thing.

use serde_json::Value;

use super::requests::{self, required};
use crate::pb;
use crate::terrain::grid::Grid;
use crate::terrain::lattice::Lattice;
use crate::terrain::map::status_code;
use crate::wire::terrain::{InlineDemDto, TerrainSections};
use crate::wire::terrain_map::{
    DirectionsDto, GridOut, LatticeDto, LatticeStepsDto, MapAnswer, MapFormat, MapRequestDto,
    MotionDto, OutputDto, rounded_deg,
};
use crate::wire::terrain_route::{LineStringType, RouteGeometryDto, RouteRequestDto};
use crate::wire::{ErrorKind, ServiceError};

/// Target size of one row block or file chunk, bytes: well under gRPC's 4 MiB default message
/// limit of clients.
pub const BLOCK_BYTES: usize = 1 << 20;

/// The soil map of a request: `soil_map_geotiff`, or the inline classes.
type SoilMapPb<'a> = (Option<&'a [u8]>, Option<&'a pb::SoilClasses>);

/// A pair of numbers (`cell_size_m`, `origin`); errors name `dem.<field>`.
fn pair(xs: &[f64], field: &str) -> Result<[f64; 2], ServiceError> {
    match xs {
        [a, b] => Ok([*a, *b]),
        _ => Err(ServiceError::field(
            format!("dem.{field}"),
            format!("must be a pair of numbers, got {}", xs.len()),
        )),
    }
}

/// The inline grid as HTTP's (`NaN` elevations are no data, JSON's `null`).
fn inline_dem(d: &pb::InlineDem) -> Result<InlineDemDto, ServiceError> {
    Ok(InlineDemDto {
        rows: d.rows as usize,
        cols: d.cols as usize,
        cell_size_m: pair(&d.cell_size_m, "cell_size_m")?,
        origin: pair(&d.origin, "origin")?,
        crs: d.crs.clone(),
        elevation_m: d
            .elevation_m
            .iter()
            .map(|z| (!z.is_nan()).then_some(*z))
            .collect(),
    })
}

/// The sections of a map or route request ([`TerrainSections`]), and the DEM and the soil map
/// when they came as GeoTIFF files (decoded; errors name `dem_geotiff`, `soil_map_geotiff`).
fn terrain_sections(
    vehicle: &Option<pb::Vehicle>,
    soil: &Option<pb::Soil>,
    model: &Option<pb::Model>,
    legend: &std::collections::HashMap<u32, pb::Soil>,
    dem: (Option<&[u8]>, Option<&pb::InlineDem>),
    soil_map: SoilMapPb<'_>,
    max_cells: usize,
) -> Result<(TerrainSections, Option<Grid>, Option<Grid>), ServiceError> {
    use crate::wire::terrain_map::{decode_dem, decode_soil_map};
    let (dem_file, dem) = match dem {
        (Some(bytes), None) => (Some(decode_dem(bytes, "dem_geotiff", max_cells)?), None),
        (None, Some(g)) => (None, Some(inline_dem(g)?)),
        _ => {
            return Err(ServiceError::field(
                "dem",
                "missing: give dem_geotiff (a GeoTIFF file) or dem_grid",
            ));
        }
    };
    let soil_file = soil_map
        .0
        .map(|bytes| decode_soil_map(bytes, "soil_map_geotiff", max_cells))
        .transpose()?;
    let sections = TerrainSections {
        vehicle: requests::vehicle(required(vehicle, "vehicle")?),
        model: requests::model(required(model, "model")?)?,
        // Neither a soil nor a legend: the soil is missing, named by its first field.
        soil: (soil.is_some() || legend.is_empty())
            .then(|| requests::soil(&soil.clone().unwrap_or_default())),
        soil_classes: (!legend.is_empty()).then(|| {
            legend
                .iter()
                .map(|(k, s)| (k.to_string(), requests::soil(s)))
                .collect()
        }),
        soil_map: soil_map
            .1
            .map(|c| c.classes.iter().map(|k| Some(f64::from(*k))).collect()),
        dem,
    };
    Ok((sections, dem_file, soil_file))
}

/// The sections, DEM and soil map files of a `TerrainMapRequest` or `RouteCheckRequest` (the
/// same fields; prost generates their `dem` and `soil_map` oneofs once per message, in
/// `$module`).
macro_rules! terrain_parts {
    ($r:expr, $module:ident, $max:expr) => {{
        use pb::$module::{Dem, SoilMap};
        let soil_map = match &$r.soil_map {
            Some(SoilMap::SoilMapGeotiff(b)) => (Some(b.as_slice()), None),
            Some(SoilMap::SoilMapClasses(c)) => (None, Some(c)),
            None => (None, None),
        };
        let dem = match &$r.dem {
            Some(Dem::DemGeotiff(b)) => (Some(b.as_slice()), None),
            Some(Dem::DemGrid(g)) => (None, Some(g)),
            None => (None, None),
        };
        terrain_sections(
            &$r.vehicle,
            &$r.soil,
            &$r.model,
            &$r.soil_classes,
            dem,
            soil_map,
            $max,
        )?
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

/// What a terrain request becomes: its typed request, and the DEM and the soil map when they
/// came as files.
pub type TerrainParts<R> = (R, Option<Grid>, Option<Grid>);

/// A `TerrainMapRequest` as the map request, DEM and soil map, with its format and block size.
pub fn map_request(
    r: &pb::TerrainMapRequest,
    max_cells: usize,
) -> Result<(TerrainParts<MapRequestDto>, MapFormat, Option<usize>), ServiceError> {
    let (sections, dem, soil_file) = terrain_parts!(r, terrain_map_request, max_cells);
    let motion = match &r.motion {
        None => None,
        Some(mo) => Some(MotionDto {
            curvature_per_m: mo.curvature_per_m,
            articulation_deg: mo.articulation_deg,
            speed_m_per_s: mo.speed_m_per_s,
            acceleration_m_per_s2: mo.acceleration_m_per_s2,
            turn: requests::turn("motion.turn", mo.turn)?,
        }),
    };
    let lattice = match &r.lattice {
        None => None,
        Some(l) if l.exact => {
            if l.slope_deg.is_some() || l.heading_deg.is_some() {
                return Err(ServiceError::field(
                    "lattice",
                    "exact takes no slope_deg or heading_deg",
                ));
            }
            Some(LatticeDto::Exact)
        }
        Some(l) => Some(LatticeDto::Steps(LatticeStepsDto {
            slope_deg: l.slope_deg,
            heading_deg: l.heading_deg,
        })),
    };
    let request = MapRequestDto {
        directions: r.directions.as_ref().map(|d| DirectionsDto {
            count: d.count.map(f64::from),
            azimuths_deg: (!d.azimuths_deg.is_empty()).then(|| d.azimuths_deg.clone()),
        }),
        motion,
        cost: r
            .cost
            .as_deref()
            .map(|c| requests::from_wire_name("cost", c))
            .transpose()?,
        lattice,
        // Only what a JSON answer would carry anyway: the row blocks hold every layer.
        outputs: Some(vec![
            OutputDto::Summary,
            OutputDto::Layers,
            OutputDto::Geometry,
        ]),
        ..Default::default()
    }
    .with_sections(sections);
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
    Ok(((request, dem, soil_file), format, rows))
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

/// A `RouteCheckRequest` as the route check, DEM and soil map.
pub fn route_request(
    r: &pb::RouteCheckRequest,
    max_cells: usize,
) -> Result<TerrainParts<RouteRequestDto>, ServiceError> {
    let (sections, dem, soil_file) = terrain_parts!(r, route_check_request, max_cells);
    if !r.coordinates.len().is_multiple_of(2) {
        return Err(ServiceError::field(
            "coordinates",
            format!("must be x, y pairs: got {} numbers", r.coordinates.len()),
        ));
    }
    let request = RouteRequestDto {
        route: RouteGeometryDto {
            geometry_type: LineStringType::LineString,
            coordinates: r.coordinates.chunks_exact(2).map(<[f64]>::to_vec).collect(),
        },
        speed_m_per_s: r.speed_m_per_s,
        sample_spacing_m: r.sample_spacing_m,
        curvature_window_m: r.curvature_window_m,
        ..Default::default()
    }
    .with_sections(sections);
    Ok((request, dem, soil_file))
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

#[cfg(test)]
mod tests {
    //! Every member of the map and route requests, given over protobuf and as JSON, makes the
    //! same validated request; the protobuf-only error paths name their fields.
    use super::*;
    use crate::wire::terrain_map::parse_map_value;
    use crate::wire::terrain_route::parse_route_value;
    use serde_json::json;

    const MAX: usize = 1 << 20;

    fn vehicle() -> pb::Vehicle {
        pb::Vehicle {
            preset: Some("bv206_class".into()),
            front: Some(pb::Unit {
                mass_kg: Some(3100.0),
                ..Default::default()
            }),
            ..Default::default()
        }
    }

    fn model() -> pb::Model {
        pb::Model {
            preset: Some("physical".into()),
            shear_law: pb::ShearLaw::Fjh as i32,
            ..Default::default()
        }
    }

    fn soil(preset: &str) -> pb::Soil {
        pb::Soil {
            preset: Some(preset.into()),
            kc: Some(1.5),
            ..Default::default()
        }
    }

    /// A 4 × 4 grid with one NoData cell, over protobuf (NaN) and as JSON (`null`).
    fn dem_pb() -> pb::InlineDem {
        let mut z: Vec<f64> = (0..16).map(|i| f64::from(i % 4 + 2 * (i / 4))).collect();
        z[5] = f64::NAN;
        pb::InlineDem {
            rows: 4,
            cols: 4,
            cell_size_m: vec![10.0, 12.0],
            origin: vec![500.0, 1048.0],
            crs: Some("EPSG:32633".into()),
            elevation_m: z,
        }
    }

    fn dem_json() -> Value {
        let z: Vec<Value> = (0..16)
            .map(|i| {
                if i == 5 {
                    Value::Null
                } else {
                    json!(f64::from(i % 4 + 2 * (i / 4)))
                }
            })
            .collect();
        json!({ "rows": 4, "cols": 4, "cell_size_m": [10.0, 12.0], "origin": [500.0, 1048.0],
                "crs": "EPSG:32633", "elevation_m": z })
    }

    /// The JSON twin of the sections above (the soil `dry_sand`) with `members`.
    fn json_with(members: Value) -> Value {
        let mut a = json!({ "vehicle": { "preset": "bv206_class", "front": { "mass_kg": 3100.0 } },
                "soil": { "preset": "dry_sand", "kc": 1.5 },
                "model": { "preset": "physical", "shear_law": "fjh" }, "dem": dem_json() });
        for (k, v) in members.as_object().unwrap() {
            a[k] = v.clone();
        }
        a
    }

    /// A `$t` (its oneofs in `$module`) with the sections above, the inline grid and `$rest`.
    macro_rules! terrain_pb {
        ($t:ident, $module:ident { $($rest:tt)* }) => {
            pb::$t {
                vehicle: Some(vehicle()),
                soil: Some(soil("dry_sand")),
                model: Some(model()),
                dem: Some(pb::$module::Dem::DemGrid(dem_pb())),
                $($rest)*
            }
        };
    }

    #[test]
    fn maps_agree_member_by_member() {
        let full = terrain_pb!(
            TerrainMapRequest,
            terrain_map_request {
                directions: Some(pb::Directions {
                    count: None,
                    azimuths_deg: vec![10.0, 370.0, -45.0],
                }),
                motion: Some(pb::Motion {
                    curvature_per_m: None,
                    articulation_deg: Some(20.0),
                    speed_m_per_s: Some(2.5),
                    acceleration_m_per_s2: Some(0.1),
                    turn: pb::Turn::Right as i32,
                }),
                cost: Some("energy_j_per_m".into()),
                lattice: Some(pb::Lattice {
                    exact: false,
                    slope_deg: Some(0.5),
                    heading_deg: Some(5.0),
                }),
                ..Default::default()
            }
        );
        let json_of = json_with(json!({
            "directions": { "azimuths_deg": [10.0, 370.0, -45.0] },
            "motion": { "articulation_deg": 20.0, "speed_m_per_s": 2.5,
                        "acceleration_m_per_s2": 0.1, "turn": "right" },
            "cost": "energy_j_per_m", "lattice": { "slope_deg": 0.5, "heading_deg": 5.0 },
            "outputs": ["summary", "layers", "geometry"] }));
        let from_pb = |r: &pb::TerrainMapRequest| {
            let ((req, dem, soils), _, _) = map_request(r, MAX)?;
            crate::wire::terrain_map::parse_map_request(req, dem, soils, MAX)
        };
        let a = from_pb(&full).unwrap();
        assert_eq!(
            a,
            parse_map_value(json_of.clone(), None, None, MAX).unwrap()
        );
        assert_eq!(a.directions_deg, [10.0, 10.0, 315.0]);
        assert_eq!(a.grid.at(1, 1), None);
        // A count, the exact lattice, a curvature, and a soil legend with its inline map.
        let mut legend = std::collections::HashMap::new();
        legend.insert(1, soil("dry_sand"));
        legend.insert(7, soil("snow_us"));
        let classes: Vec<u32> = (0..16).map(|i| [1, 7, 0][i % 3]).collect();
        let other = pb::TerrainMapRequest {
            soil: None,
            soil_classes: legend,
            soil_map: Some(pb::terrain_map_request::SoilMap::SoilMapClasses(
                pb::SoilClasses {
                    classes: classes.clone(),
                },
            )),
            directions: Some(pb::Directions {
                count: Some(6),
                azimuths_deg: vec![],
            }),
            motion: Some(pb::Motion {
                curvature_per_m: Some(0.02),
                ..Default::default()
            }),
            cost: None,
            lattice: Some(pb::Lattice {
                exact: true,
                ..Default::default()
            }),
            ..full.clone()
        };
        let mut other_json = json_with(json!({
            "soil_classes": { "1": { "preset": "dry_sand", "kc": 1.5 },
                              "7": { "preset": "snow_us", "kc": 1.5 } },
            "soil_map": classes, "directions": { "count": 6 },
            "motion": { "curvature_per_m": 0.02 }, "lattice": "exact" }));
        other_json.as_object_mut().unwrap().remove("soil");
        let b = from_pb(&other).unwrap();
        assert_eq!(b, parse_map_value(other_json, None, None, MAX).unwrap());
        assert!(b.soils.is_some() && b.lattice == Lattice::Exact);
        assert_ne!(a, b);
    }

    #[test]
    fn routes_agree_member_by_member() {
        let full = terrain_pb!(
            RouteCheckRequest,
            route_check_request {
                coordinates: vec![505.0, 1040.0, 530.0, 1010.0, 535.0, 1005.0],
                speed_m_per_s: Some(3.0),
                sample_spacing_m: Some(2.0),
                curvature_window_m: Some(12.0),
                ..Default::default()
            }
        );
        let json_of = json_with(json!({
            "route": { "type": "LineString",
                       "coordinates": [[505.0, 1040.0], [530.0, 1010.0], [535.0, 1005.0]] },
            "speed_m_per_s": 3.0, "sample_spacing_m": 2.0, "curvature_window_m": 12.0 }));
        let from_pb = |r: &pb::RouteCheckRequest| {
            let (req, dem, soils) = route_request(r, MAX)?;
            crate::wire::terrain_route::parse_route_request(req, dem, soils, MAX)
        };
        let a = from_pb(&full).unwrap();
        assert_eq!(a, parse_route_value(json_of, None, None, MAX).unwrap());
        assert_eq!((a.spacing, a.window), (2.0, 12.0));
        assert_eq!(a.base.operating_point.speed, 3.0);
    }

    #[test]
    fn protobuf_only_errors_name_their_fields() {
        let field = |e: ServiceError| e.violations[0].field.clone();
        let map = terrain_pb!(
            TerrainMapRequest,
            terrain_map_request {
                ..Default::default()
            }
        );
        let map_err = |r: pb::TerrainMapRequest| {
            let e = map_request(&r, MAX)
                .and_then(|((req, dem, soils), _, _)| {
                    crate::wire::terrain_map::parse_map_request(req, dem, soils, MAX)
                })
                .unwrap_err();
            field(e)
        };
        let mut odd_dem = dem_pb();
        odd_dem.cell_size_m = vec![10.0];
        for (r, want) in [
            (
                pb::TerrainMapRequest {
                    dem: Some(pb::terrain_map_request::Dem::DemGrid(odd_dem)),
                    ..map.clone()
                },
                "dem.cell_size_m",
            ),
            (
                pb::TerrainMapRequest {
                    dem: None,
                    ..map.clone()
                },
                "dem",
            ),
            (
                pb::TerrainMapRequest {
                    format: 99,
                    ..map.clone()
                },
                "format",
            ),
            (
                pb::TerrainMapRequest {
                    rows_per_block: Some(0),
                    ..map.clone()
                },
                "rows_per_block",
            ),
            (
                pb::TerrainMapRequest {
                    motion: Some(pb::Motion {
                        turn: 9,
                        ..Default::default()
                    }),
                    ..map.clone()
                },
                "motion.turn",
            ),
            (
                pb::TerrainMapRequest {
                    lattice: Some(pb::Lattice {
                        exact: true,
                        slope_deg: Some(1.0),
                        heading_deg: None,
                    }),
                    ..map.clone()
                },
                "lattice",
            ),
            (
                pb::TerrainMapRequest {
                    cost: Some("fuel".into()),
                    ..map.clone()
                },
                "cost",
            ),
            (
                pb::TerrainMapRequest {
                    directions: Some(pb::Directions {
                        count: Some(8),
                        azimuths_deg: vec![1.0],
                    }),
                    ..map.clone()
                },
                "directions",
            ),
            (
                pb::TerrainMapRequest {
                    directions: Some(pb::Directions {
                        count: None,
                        azimuths_deg: vec![1.0, f64::NAN],
                    }),
                    ..map.clone()
                },
                "directions.azimuths_deg[1]",
            ),
        ] {
            assert_eq!(map_err(r), want);
        }
        let route = terrain_pb!(
            RouteCheckRequest,
            route_check_request {
                coordinates: vec![505.0, 1040.0, 530.0],
                ..Default::default()
            }
        );
        assert_eq!(
            field(route_request(&route, MAX).unwrap_err()),
            "coordinates"
        );
        let nan = pb::RouteCheckRequest {
            coordinates: vec![505.0, 1040.0, f64::NAN, 1010.0],
            ..route.clone()
        };
        let (req, dem, soils) = route_request(&nan, MAX).unwrap();
        let e = crate::wire::terrain_route::parse_route_request(req, dem, soils, MAX).unwrap_err();
        assert_eq!(field(e), "route.coordinates[1]");
        let no_vehicle = pb::RouteCheckRequest {
            vehicle: None,
            coordinates: vec![505.0, 1040.0, 530.0, 1010.0],
            ..route
        };
        let e = route_request(&no_vehicle, MAX).unwrap_err();
        assert_eq!(e.violations[0].reason, "missing field `vehicle`");
    }
}
