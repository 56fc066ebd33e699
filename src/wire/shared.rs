//! What the batch, envelope and cost-layer requests share: the top-level object, building the
//! base problem from `vehicle`, `terrain.soil` and `model`, field renaming, heading grids and
//! top-level operating-point keys (docs/api.md "Sweeps, traversability, envelope").

use super::error::ServiceError;
use serde::{Deserialize, Serialize};
use serde_json::{Map, Value, json};

use super::request::{SolveRequestDto, typed};
use super::sweep::grid;
use crate::model::{Problem, Status};

/// Most headings of one envelope.
pub const MAX_HEADINGS: usize = 3600;

/// The request's top-level object.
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

/// Builds and validates a problem from the shared `vehicle`, `terrain.soil` and `model` plus
/// an operating point and slope; rejects any other key left in `root`.
pub(crate) fn base_problem(
    mut root: Map<String, Value>,
    slope_deg: f64,
    op: Map<String, Value>,
    allowed: &str,
) -> Result<Problem, ServiceError> {
    let vehicle = root.remove("vehicle").unwrap_or(Value::Null);
    let mut terrain = match root.remove("terrain") {
        Some(Value::Object(t)) => t,
        Some(_) => return Err(ServiceError::field("terrain", "must be an object")),
        None => return Err(ServiceError::field("terrain", "missing field")),
    };
    let model = root.remove("model").unwrap_or(Value::Null);
    if let Some(k) = root.keys().next() {
        return Err(ServiceError::field(
            k.as_str(),
            format!("unknown field `{k}`, expected one of {allowed}"),
        ));
    }
    terrain.insert("slope_deg".into(), json!(slope_deg));
    let mut req = Map::new();
    if !vehicle.is_null() {
        req.insert("vehicle".into(), vehicle);
    }
    req.insert("terrain".into(), Value::Object(terrain));
    req.insert("operating_point".into(), Value::Object(op));
    if !model.is_null() {
        req.insert("model".into(), model);
    }
    let dto = SolveRequestDto::from_value(Value::Object(req))?;
    let p = dto.to_problem(None)?;
    p.validate()?;
    Ok(p)
}

/// Rejects `terrain.slope_deg` where slopes come from elsewhere (cells, an envelope scan).
pub(crate) fn no_terrain_slope(root: &Map<String, Value>, why: &str) -> Result<(), ServiceError> {
    if root
        .get("terrain")
        .and_then(|t| t.get("slope_deg"))
        .is_some()
    {
        return Err(ServiceError::field("terrain.slope_deg", why));
    }
    Ok(())
}

#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, utoipa::ToSchema)]
#[serde(deny_unknown_fields)]
#[schema(as = ValueGrid)]
/// A grid of values `from, from + step, …` up to `to` (included when it falls on the grid), in
/// the field's units.
pub(crate) struct GridDto {
    /// First value.
    pub(crate) from: f64,
    /// Last value (included when on the grid).
    pub(crate) to: f64,
    /// Step: finite, non-zero, with the sign of `to − from`.
    pub(crate) step: f64,
}

/// Heading grid, default 0–355° in 5° steps (72 headings, 360 ≡ 0).
pub(crate) fn headings(
    root: &mut Map<String, Value>,
    max: usize,
) -> Result<Vec<f64>, ServiceError> {
    match root.remove("headings") {
        None => grid("headings", 0.0, 355.0, 5.0, max),
        Some(v) => {
            let g: GridDto = typed(v).map_err(|e| e.within("headings"))?;
            grid("headings", g.from, g.to, g.step, max)
        }
    }
}

/// Moves the operating-point keys of an envelope or cost-layer request into an operating point.
pub(crate) fn top_level_op(root: &mut Map<String, Value>, keys: &[&str]) -> Map<String, Value> {
    let mut op = Map::new();
    for k in keys {
        if let Some(v) = root.remove(*k) {
            op.insert((*k).into(), v);
        }
    }
    op.insert("heading_deg".into(), json!(0.0));
    op
}

pub(crate) const OP_KEYS: [&str; 6] = [
    "articulation_deg",
    "radius_m",
    "curvature_per_m",
    "speed_m_per_s",
    "acceleration_m_per_s2",
    "turn",
];

/// The wire name of a limiting factor (`none` when feasible).
pub fn limiting_name(s: Option<Status>) -> &'static str {
    s.map_or("none", Status::name)
}
