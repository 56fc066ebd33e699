//! What the batch, envelope, cost-layer, map and route requests share: the top-level object,
//! the merged sections (`vehicle`, the soil, `model`) and the base problem they pose, field
//! renaming, heading grids and the top-level operating point (docs/api.md "Sweeps,
//! traversability, envelope").

use super::error::ServiceError;
use serde::{Deserialize, Serialize};
use serde_json::{Map, Value};

use super::input::{ModelInput, SoilInput, VehicleInput};
use super::request::{
    ModelDto, OperatingPointDto, SoilDto, SolveRequestDto, TerrainDto, TerrainInput, VehicleDto,
};
use super::sweep::grid;
use crate::model::{Problem, Status};

/// Most headings of one envelope.
pub const MAX_HEADINGS: usize = 3600;

/// The request's top-level object, its `null` members removed (a batch, envelope, cost-layer,
/// map or route request may send `null` for any member it means to leave out).
pub(crate) fn object(v: Value) -> Result<Map<String, Value>, ServiceError> {
    match v {
        // A top-level member given as `null` is absent, as in the typed requests (where `null`
        // is `None`) and as the OpenAPI document says (`type: [T, "null"]`).
        Value::Object(mut m) => {
            m.retain(|_, v| !v.is_null());
            Ok(m)
        }
        _ => Err(ServiceError::field("", "the request must be a JSON object")),
    }
}

/// Renames core field paths of the operating point to the request's own (`cells[3].slope_deg`,
/// or top-level `articulation_deg`).
pub(crate) fn rename(e: ServiceError, slope: &str, op_prefix: &str) -> ServiceError {
    e.map_fields(|field| {
        if field == "terrain.slope_deg" {
            return slope.to_string();
        }
        let Some(rest) = field.strip_prefix("operating_point") else {
            return field.to_string();
        };
        let rest = rest.trim_start_matches('.');
        match (op_prefix.is_empty(), rest.is_empty()) {
            (true, true) => "operating_point".into(),
            (true, false) => rest.into(),
            (false, true) => op_prefix.into(),
            (false, false) => format!("{op_prefix}.{rest}"),
        }
    })
}

/// The sections a request shares with every problem it poses: `vehicle`, the soil and
/// `model`, their presets merged.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Sections {
    /// Vehicle.
    pub vehicle: VehicleDto,
    /// Soil.
    pub soil: SoilDto,
    /// Model switches.
    pub model: ModelDto,
}

impl Sections {
    /// Merges the three inputs onto their presets; errors name `vehicle.…`, `soil_at.…` (where
    /// the request holds the soil) and `model.…`.
    pub fn resolve(
        vehicle: VehicleInput,
        soil: SoilInput,
        soil_at: &str,
        model: ModelInput,
    ) -> Result<Sections, ServiceError> {
        Ok(Sections {
            vehicle: vehicle.resolve("vehicle")?,
            soil: soil.resolve(soil_at)?,
            model: model.resolve("model")?,
        })
    }

    /// The validated problem of these sections on slope `slope_deg` at the operating point
    /// `op`; errors name the fields as a SolveRequest does (callers rename them to their own).
    pub fn problem(&self, slope_deg: f64, op: OperatingPointDto) -> Result<Problem, ServiceError> {
        let p = SolveRequestDto {
            vehicle: self.vehicle,
            terrain: TerrainDto {
                slope_deg: Some(slope_deg),
                soil: self.soil,
            },
            operating_point: op,
            model: self.model,
        }
        .to_problem(None)?;
        p.validate()?;
        Ok(p)
    }
}

/// Rejects `terrain.slope_deg` where slopes come from elsewhere (cells, an envelope scan).
pub(crate) fn no_terrain_slope(t: &TerrainInput, why: &str) -> Result<(), ServiceError> {
    if t.slope_deg.is_some() {
        return Err(ServiceError::field("terrain.slope_deg", why));
    }
    Ok(())
}

/// A request that gives its operating point at the top level (envelope, cost layer): `vehicle`,
/// `model`, exactly one steer input, speed, acceleration and turn, plus the fields listed;
/// [`operating_point`](Self) makes them the operating point at heading 0.
macro_rules! top_level_request {
    (
        $(#[$meta:meta])*
        $name:ident { $($(#[$fm:meta])* $f:ident : $t:ty,)* }
    ) => {
        crate::wire::request::sectioned_request! {
        $(#[$meta])*
        $name {
            /// Articulation angle (mode A), degrees, in (0, 89).
            #[serde(default)]
            #[schema(exclusive_minimum = 0.0, exclusive_maximum = 89.0)]
            articulation_deg: Option<f64>,
            /// Turning radius (mode B), m, in (0, 10000].
            #[serde(default)]
            #[schema(exclusive_minimum = 0.0, maximum = 10000.0)]
            radius_m: Option<f64>,
            /// Curvature, 1/m, in [0, 10] (0: straight travel, fjh or mcjh only).
            #[serde(default)]
            #[schema(minimum = 0.0, maximum = 10.0)]
            curvature_per_m: Option<f64>,
            /// Speed, m/s, in [0, 10.3]; default 2.
            #[serde(default)]
            #[schema(minimum = 0.0, maximum = 10.3)]
            speed_m_per_s: Option<f64>,
            /// Tangential acceleration, m/s², in [−3, 3]; default 0.
            #[serde(default)]
            #[schema(minimum = -3.0, maximum = 3.0)]
            acceleration_m_per_s2: Option<f64>,
            /// Turn direction; default left.
            #[serde(default)]
            turn: Option<crate::wire::request::TurnDto>,
            $($(#[$fm])* $f: $t,)*
        }
        }

        impl $name {
            /// The top-level steer input, speed, acceleration and turn as an operating point
            /// at heading 0.
            pub fn operating_point(&self) -> crate::wire::request::OperatingPointDto {
                crate::wire::request::OperatingPointDto {
                    heading_deg: Some(0.0),
                    articulation_deg: self.articulation_deg,
                    radius_m: self.radius_m,
                    curvature_per_m: self.curvature_per_m,
                    speed_m_per_s: self
                        .speed_m_per_s
                        .unwrap_or_else(crate::wire::request::default_speed),
                    acceleration_m_per_s2: self.acceleration_m_per_s2.unwrap_or(0.0),
                    turn: self.turn.unwrap_or_default(),
                }
            }
        }
    };
}
pub(crate) use top_level_request;

#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, utoipa::ToSchema)]
#[serde(deny_unknown_fields)]
#[schema(as = ValueGrid)]
/// A grid of values `from, from + step, …` up to `to` (included when it falls on the grid), in
/// the field's units.
pub struct GridDto {
    /// First value.
    pub from: f64,
    /// Last value (included when on the grid).
    pub to: f64,
    /// Step: finite, non-zero, with the sign of `to − from`.
    pub step: f64,
}

/// Heading grid, default 0–355° in 5° steps (72 headings, 360 ≡ 0).
pub(crate) fn headings(g: Option<GridDto>, max: usize) -> Result<Vec<f64>, ServiceError> {
    match g {
        None => grid("headings", 0.0, 355.0, 5.0, max),
        Some(g) => grid("headings", g.from, g.to, g.step, max),
    }
}

/// The wire name of a limiting factor (`none` when feasible).
pub fn limiting_name(s: Option<Status>) -> &'static str {
    s.map_or("none", Status::name)
}
