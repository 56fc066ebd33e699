//! Sweep requests (docs/api.md "Sweeps"): a SolveRequest plus `sweep` with a grid or a list.

use super::error::ServiceError;
use serde::{Deserialize, Serialize};
use serde_json::Value;

use super::request::{
    OperatingPointDto, SolveRequestInput, TerrainInput, sectioned_request, typed,
};
use super::response::SolveResponse;
use crate::model::planning::sweep::{SweepParameter, SweepValue};
use crate::model::{Problem, presets};

/// Default cap on the points of one sweep.
pub const DEFAULT_MAX_POINTS: usize = 10_000;

/// The `sweep` object: a grid (`from`, `to`, `step`) or explicit `values`, not both; at most
/// 10 000 points by default.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, utoipa::ToSchema)]
#[serde(deny_unknown_fields)]
#[schema(as = Sweep)]
pub struct SweepSpec {
    /// Parameter name (docs/api.md list): the swept value replaces the one in the base request, in
    /// that field's wire units; `cg_height_m` sets both units, `soil_preset` takes preset names.
    #[schema(schema_with = crate::wire::schema::sweep_parameter)]
    pub parameter: String,
    /// Grid start (wire units).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub from: Option<f64>,
    /// Grid end, included when on the grid.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub to: Option<f64>,
    /// Grid step.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub step: Option<f64>,
    /// Explicit values (numbers, or preset names for `soil_preset`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub values: Option<Vec<Value>>,
}

/// One swept point on the wire: the value as given and the core problem.
#[derive(Debug, Clone, PartialEq)]
pub struct SweepPoint {
    /// The value in wire units (number or preset name).
    pub value: Value,
    /// The problem at this point.
    pub problem: Problem,
}

/// A parsed, validated sweep.
#[derive(Debug, Clone, PartialEq)]
pub struct ParsedSweep {
    /// The parameter's wire name.
    pub parameter: String,
    /// The points in order.
    pub points: Vec<SweepPoint>,
}

/// One answered point.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, utoipa::ToSchema)]
pub struct SweepPointOut {
    /// The swept value.
    pub value: Value,
    /// The answer.
    pub result: SolveResponse,
}

/// The whole sweep answer.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, utoipa::ToSchema)]
pub struct SweepResponse {
    /// Parameter name.
    pub parameter: String,
    /// Points in order.
    pub points: Vec<SweepPointOut>,
}

/// Wire name → core parameter, and whether values are degrees.
fn parameter(name: &str) -> Option<(SweepParameter, bool)> {
    Some(match name {
        "heading_deg" => (SweepParameter::Heading, true),
        "slope_deg" => (SweepParameter::Slope, true),
        "articulation_deg" => (SweepParameter::Articulation, true),
        "radius_m" => (SweepParameter::Radius, false),
        "curvature_per_m" => (SweepParameter::Curvature, false),
        "cg_height_m" => (SweepParameter::CgHeight, false),
        "contact_length_m" => (SweepParameter::ContactLength, false),
        "width_m" => (SweepParameter::Width, false),
        "gauge_m" => (SweepParameter::Gauge, false),
        "acceleration_m_per_s2" => (SweepParameter::Acceleration, false),
        "speed_m_per_s" => (SweepParameter::Speed, false),
        "soil_preset" => (SweepParameter::Soil, false),
        _ => return None,
    })
}

/// The grid `from, from + step, …` up to `to` (included when on the grid, to 1e-9 of a step);
/// errors name `field` (the grid object) and `field.step`.
pub(crate) fn grid(
    field: &str,
    from: f64,
    to: f64,
    step: f64,
    max: usize,
) -> Result<Vec<f64>, ServiceError> {
    if !(from.is_finite() && to.is_finite()) {
        return Err(ServiceError::field(field, "from and to must be finite"));
    }
    if !(step.is_finite() && step != 0.0 && (to - from) * step >= 0.0) {
        return Err(ServiceError::field(
            format!("{field}.step"),
            "must be a finite non-zero number with the sign of to - from",
        ));
    }
    let n = ((to - from) / step + 1e-9).floor();
    if !(n < max as f64) {
        return Err(ServiceError::field(field, format!("at most {max} points")));
    }
    Ok((0..=n as usize).map(|k| from + k as f64 * step).collect())
}

sectioned_request! {
    /// A SolveRequest plus `sweep` (docs/api.md): the swept value replaces the one in the base
    /// request, which may then omit it.
    SweepRequest {
        /// Slope and soil.
        terrain: TerrainInput,
        /// Operating point (the swept value may be left out).
        operating_point: OperatingPointDto,
        /// What to sweep.
        sweep: SweepSpec,
    }
}

/// Parses a sweep request and validates every point (errors name `sweep.values[i]`).
pub fn parse_sweep_request(text: &[u8], max_points: usize) -> Result<ParsedSweep, ServiceError> {
    parse_sweep_value(super::request::parse_json(text)?, max_points)
}

/// [`parse_sweep_request`] of an already parsed JSON value.
pub fn parse_sweep_value(v: Value, max_points: usize) -> Result<ParsedSweep, ServiceError> {
    parse_sweep(typed(v)?, max_points)
}

/// The validated sweep of a typed request (both transports).
pub fn parse_sweep(r: SweepRequest, max_points: usize) -> Result<ParsedSweep, ServiceError> {
    let spec = r.sweep;
    let Some((param, degrees)) = parameter(&spec.parameter) else {
        return Err(ServiceError::field(
            "sweep.parameter",
            format!(
                "must be one of {}",
                super::names::SWEEP_PARAMETERS.join(", ")
            ),
        ));
    };
    let dto = SolveRequestInput {
        vehicle: r.vehicle,
        terrain: r.terrain,
        operating_point: r.operating_point,
        model: r.model,
    }
    .resolve()?;
    let base = dto.to_problem(Some(&spec.parameter))?;
    let raw: Vec<Value> = match (&spec.values, spec.from, spec.to, spec.step) {
        (Some(vals), None, None, None) => {
            if vals.len() > max_points {
                return Err(ServiceError::field(
                    "sweep.values",
                    format!("at most {max_points} points"),
                ));
            }
            if vals.is_empty() {
                return Err(ServiceError::field("sweep.values", "must not be empty"));
            }
            vals.clone()
        }
        (None, Some(f), Some(t), Some(s)) => grid("sweep", f, t, s, max_points)?
            .into_iter()
            .map(Value::from)
            .collect(),
        _ => {
            return Err(ServiceError::field(
                "sweep",
                "give either values, or from, to and step (not both)",
            ));
        }
    };
    let mut points = Vec::with_capacity(raw.len());
    for (i, value) in raw.into_iter().enumerate() {
        let field = format!("sweep.values[{i}]");
        let sv = if param == SweepParameter::Soil {
            let name = value
                .as_str()
                .ok_or_else(|| ServiceError::field(&field, "must be a soil preset name"))?;
            SweepValue::Soil(presets::soil(name).ok_or_else(|| {
                ServiceError::field(&field, format!("unknown soil preset `{name}`"))
            })?)
        } else {
            let x = value
                .as_f64()
                .ok_or_else(|| ServiceError::field(&field, "must be a number"))?;
            let x = if param == SweepParameter::Heading {
                x.rem_euclid(360.0)
            } else {
                x
            };
            SweepValue::Number(if degrees { x.to_radians() } else { x })
        };
        let problem = param.apply(&base, sv);
        problem.validate().map_err(|e| {
            let mut w = ServiceError::from(e);
            for v in &mut w.violations {
                v.reason = format!("{} (at {field})", v.reason);
            }
            w
        })?;
        points.push(SweepPoint { value, problem });
    }
    Ok(ParsedSweep {
        parameter: spec.parameter,
        points,
    })
}
