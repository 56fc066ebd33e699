//! The route check on the wire (terrain §5): `{ vehicle, soil, model, dem, route,
//! speed_m_per_s?, sample_spacing_m?, curvature_window_m? }` in, a GeoJSON FeatureCollection out.

use serde::Deserialize;
use serde_json::{Map, Value, json};

use super::error::ServiceError;
use super::request::{OperatingPointDto, TurnDto, default_speed, typed};
use super::response::MarginsOut;
use super::shared::{limiting_name, object};
use super::terrain::terrain_request;
use crate::model::planning::traverse::Verdict;
use crate::model::{Problem, ShearLaw, Status, Turn};
use crate::terrain::grid::Grid;
use crate::terrain::path::PathError;
use crate::terrain::route::RouteSample;
use crate::terrain::soil_map::SoilMap;

/// Default curvature window, m (the terrain §5 example's).
pub const DEFAULT_WINDOW_M: f64 = 30.0;

/// The GeoJSON type `LineString`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Deserialize, utoipa::ToSchema)]
#[schema(as = LineStringType)]
pub enum LineStringType {
    /// LineString.
    #[default]
    LineString,
}

/// A GeoJSON LineString (terrain §5), in the DEM's CRS.
#[derive(Debug, Clone, PartialEq, Default, Deserialize, utoipa::ToSchema)]
#[serde(deny_unknown_fields)]
#[schema(as = RouteGeometry)]
pub struct RouteGeometryDto {
    /// `LineString`.
    #[serde(rename = "type")]
    #[schema(rename = "type")]
    pub geometry_type: LineStringType,
    /// `[x, y]` pairs, at least 2.
    #[schema(value_type = Vec<[f64; 2]>, min_items = 2)]
    pub coordinates: Vec<Vec<f64>>,
}

terrain_request! {
    /// Route check (terrain §5) as JSON, the DEM inline (multipart as for the map).
    #[schema(as = TerrainRouteRequest)]
    RouteRequestDto {
        /// The route.
        route: RouteGeometryDto,
        /// Speed, m/s, in [0, 10.3]; default 2.
        #[serde(default)]
        #[schema(minimum = 0.0, maximum = 10.3)]
        speed_m_per_s: Option<f64>,
        /// Resampling distance, m, > 0; default half a cell.
        #[serde(default)]
        #[schema(exclusive_minimum = 0.0)]
        sample_spacing_m: Option<f64>,
        /// Window of the tangent and curvature, m, > 0; default 30.
        #[serde(default)]
        #[schema(exclusive_minimum = 0.0)]
        curvature_window_m: Option<f64>,
    }
}

/// A parsed, validated route check.
#[derive(Debug, Clone, PartialEq)]
pub struct RouteRequest {
    /// Vehicle, soil, model and speed (slope, heading and curvature per sample).
    pub base: Problem,
    /// The elevation grid.
    pub grid: Grid,
    /// Soil per cell, when the request has a soil map (else `base`'s soil everywhere).
    pub soils: Option<SoilMap>,
    /// Route vertices, CRS units.
    pub coordinates: Vec<[f64; 2]>,
    /// Sample spacing, m.
    pub spacing: f64,
    /// Curvature window, m.
    pub window: f64,
}

/// A length of the request, m: absent, or a finite number > 0.
fn length(x: Option<f64>, field: &str) -> Result<Option<f64>, ServiceError> {
    match x {
        Some(x) if !(x > 0.0 && x.is_finite()) => {
            Err(ServiceError::field(field, "must be a number > 0 (metres)"))
        }
        x => Ok(x),
    }
}

/// Parses a route check from its JSON; `dem` is the grid when it came as a file, `soil_file`
/// the soil map's classes. `max_samples` bounds the number of samples.
pub fn parse_route_value(
    v: Value,
    dem: Option<Grid>,
    soil_file: Option<Grid>,
    max_samples: usize,
) -> Result<RouteRequest, ServiceError> {
    parse_route_request(
        typed(Value::Object(object(v)?))?,
        dem,
        soil_file,
        max_samples,
    )
}

/// The validated route check of a typed one (both transports); see [`parse_route_value`].
pub fn parse_route_request(
    mut r: RouteRequestDto,
    dem: Option<Grid>,
    soil_file: Option<Grid>,
    max_samples: usize,
) -> Result<RouteRequest, ServiceError> {
    let mut sections = r.sections();
    let grid = sections.grid(dem)?;
    let coordinates = route(&r.route.coordinates)?;
    let spacing = length(r.sample_spacing_m, "sample_spacing_m")?;
    let window = length(r.curvature_window_m, "curvature_window_m")?.unwrap_or(DEFAULT_WINDOW_M);
    let op = OperatingPointDto {
        heading_deg: Some(0.0),
        articulation_deg: None,
        radius_m: None,
        curvature_per_m: Some(0.0),
        speed_m_per_s: r.speed_m_per_s.unwrap_or_else(default_speed),
        acceleration_m_per_s2: 0.0,
        turn: TurnDto::Left,
    };
    let (base, soils) = sections.resolve(&grid, soil_file, op, "")?;
    if base.model.shear_law == ShearLaw::Coulomb {
        // Routes run straight in places; a route check needs the law every sample can use.
        return Err(ServiceError::field(
            "model.shear_law",
            "route checks need a slip-dependent shear law, fjh or mcjh: with coulomb straight \
             travel is statically indeterminate (terrain §1)",
        ));
    }
    if !crate::terrain::route::meets_extent(&grid, &coordinates) {
        return Err(off_the_dem(&grid, &coordinates));
    }
    // Default spacing: half the smallest metric cell side.
    let spacing = spacing.unwrap_or_else(|| {
        let [dx, dy] = grid.metric_cell_size(grid.rows / 2);
        0.5 * dx.min(dy)
    });
    // The length in metres decides the sample count (geographic routes in their local frame).
    let frame = crate::terrain::route::Frame::new(&grid, coordinates[0]);
    let metric: Vec<[f64; 2]> = coordinates.iter().map(|p| frame.to_metres(*p)).collect();
    let length = crate::terrain::path::Polyline::new(&metric)
        .map_err(path_error)?
        .length();
    let samples = (length / spacing).ceil() + 1.0;
    if !(samples <= max_samples as f64) {
        return Err(ServiceError::field(
            "sample_spacing_m",
            format!(
                "{samples} samples over {length:.1} m is more than this server's {max_samples}; \
                 space them wider"
            ),
        ));
    }
    Ok(RouteRequest {
        base,
        grid,
        soils,
        coordinates,
        spacing,
        window,
    })
}

/// The error of a route that lies entirely outside its DEM, with the DEM's extent, and a hint
/// when a projected DEM was given what look like longitudes and latitudes.
fn off_the_dem(grid: &Grid, coordinates: &[[f64; 2]]) -> ServiceError {
    let [x0, x1, y0, y1] = grid.extent();
    let units = match grid.units {
        crate::terrain::grid::Units::Metres => "m",
        crate::terrain::grid::Units::Degrees => "°",
    };
    let crs = grid.crs.as_deref().unwrap_or("the DEM's CRS");
    let mut reason = format!(
        "the route lies entirely outside the DEM, whose extent in {crs} is x {x0} … {x1} {units}, \
         y {y0} … {y1} {units}"
    );
    let lon_lat = coordinates
        .iter()
        .all(|p| p[0].abs() <= 180.0 && p[1].abs() <= 90.0);
    if grid.units == crate::terrain::grid::Units::Metres && lon_lat {
        reason.push_str(
            ": these look like longitudes and latitudes; give the route in the DEM's projected \
             coordinates",
        );
    }
    ServiceError::field("route.coordinates", reason)
}

/// A route error naming `route.coordinates[i]` (or `route.coordinates`).
pub fn path_error(e: PathError) -> ServiceError {
    let field = match &e {
        PathError::NotFinite(i) => format!("route.coordinates[{i}]"),
        _ => "route.coordinates".to_string(),
    };
    let text = e.to_string();
    let reason = text.split_once(": ").map_or(text.as_str(), |(_, r)| r);
    ServiceError::field(field, reason)
}

/// The vertices of the LineString: at least 2, each `[x, y]` or `[x, y, z]` of finite numbers.
fn route(c: &[Vec<f64>]) -> Result<Vec<[f64; 2]>, ServiceError> {
    if c.len() < 2 {
        return Err(ServiceError::field(
            "route.coordinates",
            format!("at least 2 points are needed, got {}", c.len()),
        ));
    }
    c.iter()
        .enumerate()
        .map(|(i, p)| match p.as_slice() {
            [x, y] | [x, y, _] if x.is_finite() && y.is_finite() => Ok([*x, *y]),
            _ => Err(ServiceError::field(
                format!("route.coordinates[{i}]"),
                "must be [x, y] of finite numbers (a third value, elevation, is ignored)",
            )),
        })
        .collect()
}

/// One sample with its answer (`None`: unknown ground, or at or beyond the model's 60°).
#[derive(Debug, Clone)]
pub struct AnsweredSample {
    /// The sample.
    pub sample: RouteSample,
    /// The verdict of the solve there.
    pub verdict: Option<std::sync::Arc<Verdict>>,
}

/// The GeoJSON FeatureCollection of terrain §5.
pub fn route_geojson(req: &RouteRequest, samples: &[AnsweredSample]) -> Value {
    let mut features = Vec::with_capacity(samples.len() + 1);
    let mut first_infeasible = None;
    let mut worst: Vec<(String, usize)> = Vec::new();
    let mut max_effort: Option<f64> = None;
    let mut energy = 0.0;
    let mut energy_known = true;
    let mut last: Option<(f64, Option<f64>)> = None;
    for a in samples {
        let s = &a.sample;
        let mut props = Map::new();
        props.insert("distance_m".into(), json!(s.distance));
        let (status, feasible, energy_per_m) = match (&s.ground, s.problem, &a.verdict) {
            (Some(g), Some(p), sol) => {
                props.insert("elevation_m".into(), json!(g.elevation));
                props.insert("slope_deg".into(), json!(g.slope.slope.to_degrees()));
                props.insert("aspect_deg".into(), json!(g.slope.aspect.to_degrees()));
                props.insert(
                    "heading_deg".into(),
                    json!(s.heading.unwrap_or(0.0).to_degrees()),
                );
                props.insert("curvature_per_m".into(), json!(s.curvature));
                props.insert("turn".into(), json!(turn_name(s.turn)));
                match sol {
                    Some(v) => {
                        sample_verdict(&mut props, v);
                        let e = v.drive_power.map(|w| w / p.operating_point.speed);
                        if let Some(effort) = props.get("traction_effort").and_then(Value::as_f64) {
                            max_effort = Some(max_effort.map_or(effort, |m: f64| m.max(effort)));
                        }
                        (v.status.name().to_string(), v.feasible, e)
                    }
                    None => {
                        // At or beyond the model's 60° slope range.
                        props.insert("status".into(), json!(Status::Slide.name()));
                        props.insert("feasible".into(), json!(false));
                        props.insert("limiting_factor".into(), json!(Status::Slide.name()));
                        (Status::Slide.name().to_string(), false, None)
                    }
                }
            }
            _ => {
                props.insert("curvature_per_m".into(), json!(s.curvature));
                props.insert("turn".into(), json!(turn_name(s.turn)));
                props.insert("status".into(), json!("unknown"));
                props.insert("feasible".into(), json!(false));
                props.insert("limiting_factor".into(), json!("unknown"));
                ("unknown".to_string(), false, None)
            }
        };
        if !feasible {
            first_infeasible.get_or_insert(s.distance);
            match worst.iter_mut().find(|(n, _)| *n == status) {
                Some(w) => w.1 += 1,
                None => worst.push((status.clone(), 1)),
            }
        }
        // Energy: the trapezoid rule over the drive energy per metre between samples.
        if let Some((d0, e0)) = last {
            match (e0, energy_per_m) {
                (Some(a), Some(b)) => energy += 0.5 * (a + b) * (s.distance - d0),
                _ => energy_known = false,
            }
        }
        last = Some((s.distance, energy_per_m));
        features.push(json!({
            "type": "Feature",
            "geometry": { "type": "Point", "coordinates": s.point },
            "properties": props,
        }));
    }
    let feasible = first_infeasible.is_none();
    let length = samples.last().map_or(0.0, |a| a.sample.distance);
    let mut props = json!({
        "feasible": feasible,
        "length_m": length,
        "samples": samples.len(),
        "worst_limiting_factor": worst
            .iter()
            .max_by_key(|(_, n)| *n)
            .map_or("none".to_string(), |(s, _)| s.clone()),
    });
    if let Some(d) = first_infeasible {
        props["first_infeasible_distance_m"] = json!(d);
    }
    if let Some(m) = max_effort {
        props["max_traction_effort"] = json!(m);
    }
    if energy_known {
        props["energy_j"] = json!(energy);
    }
    features.push(json!({
        "type": "Feature",
        "geometry": { "type": "LineString", "coordinates": req.coordinates },
        "properties": props,
    }));
    json!({ "type": "FeatureCollection", "features": features })
}

fn turn_name(t: Turn) -> &'static str {
    match t {
        Turn::Left => "left",
        Turn::Right => "right",
    }
}

fn sample_verdict(props: &mut Map<String, Value>, v: &Verdict) {
    props.insert("status".into(), json!(v.status.name()));
    props.insert("feasible".into(), json!(v.feasible));
    props.insert(
        "limiting_factor".into(),
        json!(limiting_name(v.limiting_factor)),
    );
    props.insert("margins".into(), json!(MarginsOut::from(&v.margins)));
    if let Some(x) = v.steering_pressure {
        props.insert("steering_pressure_pa".into(), json!(x));
    }
    if let Some(e) = v.effort() {
        props.insert("traction_effort".into(), json!(e));
    }
    if let Some(w) = v.drive_power {
        props.insert("drive_power_w".into(), json!(w));
    }
}
