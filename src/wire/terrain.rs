//! Terrain wire forms (terrain §2, §3): the inline elevation grid
//! `"dem": { "rows", "cols", "cell_size_m": [dx, dy], "origin": [x_west, y_north], "crs"?,
//! "elevation_m": [row-major, north row first, null = no data] }` (§2).

use serde::{Deserialize, Serialize};
use serde_json::Value;

use std::collections::BTreeMap;

use super::error::ServiceError;
use super::input::{ModelInput, SoilInput, VehicleInput};
use super::request::{OperatingPointDto, typed};
use super::shared::{Sections, rename};
use crate::model::{Problem, Soil};
use crate::terrain::grid::{Grid, GridError, Units};
use crate::terrain::soil_map::SoilMap;

/// A count as JSON Schema's `integer` has it: `52` or `52.0` (serde's `usize` takes only the
/// first).
pub(crate) fn integral<'de, D: serde::Deserializer<'de>>(d: D) -> Result<usize, D::Error> {
    let x = f64::deserialize(d)?;
    if x >= 0.0 && x.fract() == 0.0 && x <= u32::MAX as f64 {
        Ok(x as usize)
    } else {
        Err(serde::de::Error::custom(format!(
            "must be a whole number ≥ 0, got {x}"
        )))
    }
}

/// The inline grid as sent.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, utoipa::ToSchema)]
#[serde(deny_unknown_fields)]
pub struct InlineDemDto {
    /// Rows, north to south.
    #[serde(deserialize_with = "integral")]
    pub rows: usize,
    /// Columns, west to east.
    #[serde(deserialize_with = "integral")]
    pub cols: usize,
    /// `[dx, dy]`, CRS units (metres, or degrees for a geographic CRS).
    pub cell_size_m: [f64; 2],
    /// `[x_west, y_north]` of the grid's north-west corner, CRS units.
    pub origin: [f64; 2],
    /// `EPSG:<code>`; absent: a local metric grid.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub crs: Option<String>,
    /// Elevations, m, row-major, north row first; `null` = no data.
    pub elevation_m: Vec<Option<f64>>,
}

/// Geographic CRSs given by EPSG code (degrees): WGS 84 and the common datums. Any other code is
/// taken as projected in metres, which is what the inline form is for (tests, web clients).
const GEOGRAPHIC_EPSG: [&str; 4] = ["EPSG:4326", "EPSG:4258", "EPSG:4269", "EPSG:4283"];

/// Parses the inline `dem` object into a checked grid; errors name `dem.<field>`.
pub fn parse_inline_dem(v: Value) -> Result<Grid, ServiceError> {
    inline_grid(typed(v).map_err(|e| e.within("dem"))?)
}

/// The inline grid as a checked grid; errors name `dem.<field>`.
pub fn inline_grid(d: InlineDemDto) -> Result<Grid, ServiceError> {
    let units = match d.crs.as_deref() {
        Some(c) if GEOGRAPHIC_EPSG.iter().any(|g| g.eq_ignore_ascii_case(c)) => Units::Degrees,
        Some(c) if !c.to_ascii_uppercase().starts_with("EPSG:") => {
            return Err(ServiceError::field(
                "dem.crs",
                format!("`{c}` is not an EPSG code (EPSG:<number>)"),
            ));
        }
        _ => Units::Metres,
    };
    Grid {
        rows: d.rows,
        cols: d.cols,
        cell_size: d.cell_size_m,
        origin: d.origin,
        crs: d.crs,
        units,
        elevation: d.elevation_m,
    }
    .checked("dem")
    .map_err(grid_error)
}

/// Most classes of a soil legend (uint8 classes, 0 = unknown).
pub const MAX_SOIL_CLASSES: usize = 255;

/// Each class of a soil map (1–255) with its validated soil.
pub type SoilLegend = Vec<(u8, Soil)>;

/// The OpenAPI shape of a soil legend (its keys' pattern is added by the document).
pub(crate) fn soil_classes_schema() -> utoipa::openapi::RefOr<utoipa::openapi::schema::Schema> {
    let v = serde_json::json!({
        "type": "object",
        "description": "Soil legend: class code (1–255, as a string key; 0 and no data are unknown soil) → soil, with `soil_map`; instead of `soil`.",
        "additionalProperties": { "$ref": "#/components/schemas/SoilInput" }
    });
    serde_json::from_value(v).expect("static schema")
}

/// What every map and route request carries besides its own members (terrain §2, §3): the
/// `vehicle`, the soil (one `soil` for the whole DEM, or the legend `soil_classes` of a
/// `soil_map`), `model` and the inline `dem` (a DEM has no one slope, so there is no
/// `terrain` object). Both transports build it: HTTP by deserialising the request, gRPC from
/// the protobuf messages.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct TerrainSections {
    /// Vehicle.
    pub vehicle: VehicleInput,
    /// Model switches.
    pub model: ModelInput,
    /// One soil for the whole DEM.
    pub soil: Option<SoilInput>,
    /// The soil of each class of the soil map, by class number (1–255).
    pub soil_classes: Option<BTreeMap<String, SoilInput>>,
    /// The inline soil map: a class per cell, row-major, north row first (`None` or 0:
    /// unknown).
    pub soil_map: Option<Vec<Option<f64>>>,
    /// The inline elevation grid.
    pub dem: Option<InlineDemDto>,
}

/// A map or route request struct: `vehicle`, `model`, the soil, the soil map and the inline
/// DEM ([`TerrainSections`]), plus the members listed; `sections` takes the first out and
/// `with_sections` puts them in.
macro_rules! terrain_request {
    ($(#[$meta:meta])* $name:ident { $($members:tt)* }) => {
        crate::wire::request::sectioned_request! { $(#[$meta])* #[derive(Default)] $name {
            /// One soil everywhere (or `soil_classes` with `soil_map`).
            #[serde(default)]
            #[schema(schema_with = crate::wire::schema::soil_input)]
            soil: Option<crate::wire::input::SoilInput>,
            /// Soil legend.
            #[serde(default)]
            #[schema(schema_with = crate::wire::terrain::soil_classes_schema)]
            soil_classes: Option<std::collections::BTreeMap<String, crate::wire::input::SoilInput>>,
            /// Soil class per cell, row-major, north row first (`null` or 0: unknown soil).
            #[serde(default)]
            #[schema(value_type = Option<Vec<Option<u8>>>)]
            soil_map: Option<Vec<Option<f64>>>,
            /// The elevation grid (JSON form only).
            #[serde(default)]
            dem: Option<crate::wire::terrain::InlineDemDto>,
            $($members)*
        } }

        impl $name {
            /// Takes the sections every terrain request carries out of the request.
            pub fn sections(&mut self) -> crate::wire::terrain::TerrainSections {
                crate::wire::terrain::TerrainSections {
                    vehicle: std::mem::take(&mut self.vehicle),
                    model: std::mem::take(&mut self.model),
                    soil: self.soil.take(),
                    soil_classes: self.soil_classes.take(),
                    soil_map: self.soil_map.take(),
                    dem: self.dem.take(),
                }
            }

            /// The request with `sections` in place of its own.
            pub fn with_sections(self, s: crate::wire::terrain::TerrainSections) -> Self {
                $name {
                    vehicle: s.vehicle,
                    model: s.model,
                    soil: s.soil,
                    soil_classes: s.soil_classes,
                    soil_map: s.soil_map,
                    dem: s.dem,
                    ..self
                }
            }
        }
    };
}
pub(crate) use terrain_request;

impl TerrainSections {
    /// The DEM: the inline `dem`, or `file` when it came as one (multipart part, gRPC bytes,
    /// CLI path); both, or neither, is an error naming `dem`.
    pub fn grid(&mut self, file: Option<Grid>) -> Result<Grid, ServiceError> {
        match (self.dem.take(), file) {
            (Some(_), Some(_)) => Err(ServiceError::field(
                "dem",
                "given twice: as a file and in the request; send one",
            )),
            (Some(d), None) => inline_grid(d),
            (None, Some(g)) => Ok(g),
            (None, None) => Err(ServiceError::field("dem", "missing field")),
        }
    }

    /// The base problem at the operating point `op` (its errors named under `op_prefix`) and,
    /// with a legend, the soil map on `dem` (the inline `soil_map` or the decoded classes of
    /// `soil_file`), each class's soil validated as the request's `soil` would be; the base
    /// problem then takes the first class's soil (every lattice point or sample takes its
    /// cell's). Errors name `soil.…`, `soil_classes.<class>.…` or `soil_map…`.
    pub fn resolve(
        self,
        dem: &Grid,
        soil_file: Option<Grid>,
        op: OperatingPointDto,
        op_prefix: &str,
    ) -> Result<(Problem, Option<SoilMap>), ServiceError> {
        let TerrainSections {
            vehicle,
            model,
            soil,
            soil_classes,
            soil_map,
            dem: _,
        } = self;
        let problem = |soil: SoilInput, at: &str| {
            Sections::resolve(vehicle.clone(), soil, at, model.clone())?
                .problem(0.0, op)
                .map_err(|e| rename(e, at, op_prefix))
        };
        let legend = match (soil, soil_classes) {
            (Some(_), Some(_)) => {
                return Err(ServiceError::field(
                    "soil",
                    "give either one soil for the whole map or soil_classes with a soil_map, not both",
                ));
            }
            (None, None) => return Err(ServiceError::field("soil", "missing field")),
            (Some(soil), None) => {
                let base = problem(soil, "soil")?;
                if soil_map.is_some() || soil_file.is_some() {
                    return Err(ServiceError::field(
                        "soil_classes",
                        "missing: a soil_map needs its legend, soil_classes",
                    ));
                }
                return Ok((base, None));
            }
            (None, Some(legend)) => legend,
        };
        if legend.is_empty() || legend.len() > MAX_SOIL_CLASSES {
            return Err(ServiceError::field(
                "soil_classes",
                format!("must name 1 to {MAX_SOIL_CLASSES} classes"),
            ));
        }
        let mut base = None;
        let mut classes = Vec::with_capacity(legend.len());
        for (k, soil) in legend {
            let at = format!("soil_classes.{k}");
            let class = k
                .parse::<u8>()
                .ok()
                .filter(|c| *c >= 1 && k == c.to_string())
                .ok_or_else(|| {
                    ServiceError::field(
                        &at,
                        "must be a class number 1–255 (0 and no data are unknown soil)",
                    )
                })?;
            let p = problem(soil, &at)?;
            classes.push((class, p.terrain.soil));
            base.get_or_insert(p);
        }
        let base = base.expect("a legend has a class");
        Ok((base, Some(soil_map_of(dem, soil_map, soil_file, &classes)?)))
    }
}

/// The soil map of a request with a legend on the DEM's grid: the inline classes or the
/// decoded GeoTIFF `file`, exactly one of them.
fn soil_map_of(
    dem: &Grid,
    inline: Option<Vec<Option<f64>>>,
    file: Option<Grid>,
    legend: &[(u8, Soil)],
) -> Result<SoilMap, ServiceError> {
    use crate::terrain::soil_map::{classes_map, soil_map};
    let as_wire = |e: crate::terrain::soil_map::SoilMapError| {
        ServiceError::field(e.field(), {
            let t = e.to_string();
            t.split_once(": ").map_or(t.clone(), |(_, r)| r.to_string())
        })
    };
    match (inline, file) {
        (Some(_), Some(_)) => Err(ServiceError::field(
            "soil_map",
            "given twice: as a file and in the request; send one",
        )),
        (None, None) => Err(ServiceError::field(
            "soil_map",
            "missing: soil_classes needs a soil_map (a uint8 GeoTIFF part, or an array of classes)",
        )),
        (None, Some(g)) => soil_map(dem, &g, legend).map_err(as_wire),
        (Some(values), None) => {
            let n = dem.rows * dem.cols;
            if values.len() != n {
                return Err(ServiceError::field(
                    "soil_map",
                    format!(
                        "{} classes for the DEM's {} × {} = {n} cells",
                        values.len(),
                        dem.rows,
                        dem.cols
                    ),
                ));
            }
            classes_map(&values, legend).map_err(as_wire)
        }
    }
}

/// A grid error as a wire error naming its field.
pub fn grid_error(e: GridError) -> ServiceError {
    let field = match &e {
        GridError::TooSmall { .. } => "dem.rows".to_string(),
        GridError::WrongLength { .. } => "dem.elevation_m".to_string(),
        GridError::BadCellSize { .. } => "dem.cell_size_m".to_string(),
        GridError::NotFinite { field } => field.clone(),
        GridError::Polar { .. } => "dem.origin".to_string(),
    };
    ServiceError::field(field, e.to_string())
}

#[cfg(test)]
mod tests {
    use super::*;
    use serde_json::json;

    fn dem(extra: Value) -> Value {
        let mut d = json!({ "rows": 3, "cols": 3, "cell_size_m": [10, 10], "origin": [0, 30],
                            "elevation_m": [1, 2, 3, 4, 5, 6, 7, null, 9] });
        for (k, v) in extra.as_object().unwrap() {
            d[k] = v.clone();
        }
        d
    }

    #[test]
    fn inline_grids_parse_and_errors_name_the_field() {
        let g = parse_inline_dem(dem(json!({}))).unwrap();
        assert_eq!((g.rows, g.cols), (3, 3));
        assert_eq!(g.at(2, 1), None);
        assert_eq!(g.at(2, 2), Some(9.0));
        assert_eq!(g.units, Units::Metres);
        let g = parse_inline_dem(dem(
            json!({ "crs": "EPSG:4326", "cell_size_m": [0.001, 0.001] }),
        ))
        .unwrap();
        assert_eq!(g.units, Units::Degrees);
        let field = |v: Value| parse_inline_dem(v).unwrap_err().violations[0].field.clone();
        assert_eq!(
            field(dem(json!({ "rows": 2, "elevation_m": [1, 2, 3, 4, 5, 6] }))),
            "dem.rows"
        );
        assert_eq!(
            field(dem(json!({ "elevation_m": [1, 2] }))),
            "dem.elevation_m"
        );
        assert_eq!(
            field(dem(json!({ "cell_size_m": [0, 10] }))),
            "dem.cell_size_m"
        );
        assert_eq!(field(dem(json!({ "crs": "UTM 16N" }))), "dem.crs");
        assert_eq!(field(dem(json!({ "colour": "red" }))), "dem.colour");
        assert_eq!(
            field(dem(json!({ "elevation_m": [1, 2, 3, 4, "x", 6, 7, 8, 9] }))),
            "dem.elevation_m[4]"
        );
    }
}
