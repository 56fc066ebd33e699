//! Traversability, envelope and cost-layer requests and answers (api.md "Sweeps,
//! traversability, envelope"; issue 4). Degrees and wire names here, SI in the core.

use std::collections::BTreeMap;

use serde::{Deserialize, Serialize};
use serde_json::{Map, Value, json};

use super::error::WireError;
use super::request::{SolveRequestDto, TurnDto, parse_json, typed};
use super::response::{MarginsOut, fin, fino};
use super::sweep::grid;
use crate::model::costgrid::{CostGrid, CostKind};
use crate::model::envelope::{Boundary, EnvelopeOptions};
use crate::model::traverse::Verdict;
use crate::model::uncertain::{
    CellProbability, Distribution, SOIL_PARAMETERS, Sampling, SoilUncertainty,
};
use crate::model::{Problem, Status, Steer, Turn};

/// Default cap on the cells of one traversability request (and on `cells × (samples + 1)`).
pub const DEFAULT_MAX_CELLS: usize = 100_000;
/// Most soil samples per cell.
pub const MAX_SAMPLES: usize = 1000;
/// Most headings of one envelope.
pub const MAX_HEADINGS: usize = 3600;

/// One cell of a traversability request.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CellDto {
    /// Slope, degrees.
    pub slope_deg: f64,
    /// Heading from up-slope, degrees (modulo 360).
    pub heading_deg: f64,
    /// Mode A, degrees.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub articulation_deg: Option<f64>,
    /// Mode B, m.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub radius_m: Option<f64>,
    /// Default 2 m/s.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub speed_m_per_s: Option<f64>,
    /// Default 0.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub acceleration_m_per_s2: Option<f64>,
    /// Default left.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub turn: Option<TurnDto>,
}

/// The request's top-level object.
fn object(v: Value) -> Result<Map<String, Value>, WireError> {
    match v {
        Value::Object(m) => Ok(m),
        _ => Err(WireError::field("", "the request must be a JSON object")),
    }
}

/// Renames core field paths of the operating point to the request's own (`cells[3].slope_deg`,
/// or top-level `articulation_deg`).
fn rename(e: WireError, slope: &str, op_prefix: &str) -> WireError {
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
fn base_problem(
    mut root: Map<String, Value>,
    slope_deg: f64,
    op: Map<String, Value>,
    allowed: &str,
) -> Result<Problem, WireError> {
    let vehicle = root.remove("vehicle").unwrap_or(Value::Null);
    let mut terrain = match root.remove("terrain") {
        Some(Value::Object(t)) => t,
        Some(_) => return Err(WireError::field("terrain", "must be an object")),
        None => return Err(WireError::field("terrain", "missing field")),
    };
    let model = root.remove("model").unwrap_or(Value::Null);
    if let Some(k) = root.keys().next() {
        return Err(WireError::field(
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
fn no_terrain_slope(root: &Map<String, Value>, why: &str) -> Result<(), WireError> {
    if root
        .get("terrain")
        .and_then(|t| t.get("slope_deg"))
        .is_some()
    {
        return Err(WireError::field("terrain.slope_deg", why));
    }
    Ok(())
}

// ---------------------------------------------------------------------------------------------
// Soil uncertainty

#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
enum MethodDto {
    #[default]
    LatinHypercube,
    MonteCarlo,
}

#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct DistDto {
    #[serde(default)]
    min: Option<f64>,
    #[serde(default)]
    max: Option<f64>,
    #[serde(default)]
    mean: Option<f64>,
    #[serde(default)]
    sd: Option<f64>,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct UncertaintyDto {
    #[serde(default)]
    method: MethodDto,
    samples: usize,
    #[serde(default)]
    seed: u64,
    parameters: BTreeMap<String, DistDto>,
}

/// Parses `soil_uncertainty` (degrees for `*_deg` parameters). Normal distributions are
/// truncated to the parameter's valid range unless `min`/`max` narrow it.
pub fn parse_uncertainty(
    v: Value,
    cells: usize,
    max_cells: usize,
) -> Result<SoilUncertainty, WireError> {
    let dto: UncertaintyDto = typed(v).map_err(|e| e.within("soil_uncertainty"))?;
    if !(1..=MAX_SAMPLES).contains(&dto.samples) {
        return Err(WireError::field(
            "soil_uncertainty.samples",
            format!("must be in [1, {MAX_SAMPLES}]"),
        ));
    }
    if cells.saturating_mul(dto.samples + 1) > max_cells {
        return Err(WireError::field(
            "soil_uncertainty.samples",
            format!("cells × (samples + 1) must not exceed {max_cells} (here {cells} cells)"),
        ));
    }
    if dto.parameters.is_empty() {
        return Err(WireError::field(
            "soil_uncertainty.parameters",
            "must name at least one soil parameter",
        ));
    }
    let names: Vec<&str> = SOIL_PARAMETERS.iter().map(|(_, n)| *n).collect();
    let mut parameters = Vec::new();
    for (name, d) in &dto.parameters {
        let field = format!("soil_uncertainty.parameters.{name}");
        let Some((p, _)) = SOIL_PARAMETERS.iter().find(|(_, n)| n == name) else {
            return Err(WireError::field(
                field,
                format!("unknown soil parameter; known: {}", names.join(", ")),
            ));
        };
        let conv = |x: f64| {
            if name.ends_with("_deg") {
                x.to_radians()
            } else {
                x
            }
        };
        let (lo, hi) = p.valid_range();
        let dist = match (d.mean, d.sd, d.min, d.max) {
            (None, None, Some(a), Some(b)) => Distribution::Uniform {
                min: conv(a),
                max: conv(b),
            },
            (Some(m), Some(s), a, b) => Distribution::Normal {
                mean: conv(m),
                sd: conv(s),
                min: a.map_or(lo, conv),
                max: b.map_or(hi, conv),
            },
            _ => {
                return Err(WireError::field(
                    field,
                    "give either min and max (uniform), or mean and sd (normal, optionally truncated by min and max)",
                ));
            }
        };
        parameters.push((*p, dist));
    }
    let u = SoilUncertainty {
        parameters,
        samples: dto.samples,
        seed: dto.seed,
        method: match dto.method {
            MethodDto::LatinHypercube => Sampling::LatinHypercube,
            MethodDto::MonteCarlo => Sampling::MonteCarlo,
        },
    };
    u.validate()?;
    Ok(u)
}

// ---------------------------------------------------------------------------------------------
// Traversability

/// The shared part of a traversability request (everything but the cells).
#[derive(Debug, Clone, PartialEq)]
pub struct TraversabilitySetup {
    /// Vehicle, soil and model (its slope and operating point are placeholders).
    pub base: Problem,
    /// Uncertain soil, when given.
    pub uncertainty: Option<SoilUncertainty>,
}

/// A parsed, validated traversability request.
#[derive(Debug, Clone, PartialEq)]
pub struct ParsedTraversability {
    /// Shared setup.
    pub setup: TraversabilitySetup,
    /// One problem per cell, in request order.
    pub cells: Vec<Problem>,
}

const TRAVERSE_KEYS: &str = "vehicle, terrain, model, cells, soil_uncertainty";

/// Parses the shared setup of a traversability request object (no `cells` key expected;
/// `cells` is the number of cells it will serve, for the sampling bound).
pub fn parse_traversability_setup(
    mut root: Map<String, Value>,
    cells: usize,
    max_cells: usize,
) -> Result<TraversabilitySetup, WireError> {
    no_terrain_slope(&root, "slopes are given per cell")?;
    let uncertainty = root
        .remove("soil_uncertainty")
        .map(|u| parse_uncertainty(u, cells, max_cells))
        .transpose()?;
    let mut op = Map::new();
    op.insert("heading_deg".into(), json!(0.0));
    op.insert("articulation_deg".into(), json!(10.0));
    let base = base_problem(root, 0.0, op, TRAVERSE_KEYS)?;
    Ok(TraversabilitySetup { base, uncertainty })
}

/// The problems of a `cells` array; errors name `cells[i].…` with `first` added to `i`.
pub fn parse_cells(base: &Problem, cells: Value, first: usize) -> Result<Vec<Problem>, WireError> {
    let dtos: Vec<CellDto> = typed(cells).map_err(|e| {
        // serde_path_to_error writes `[3].slope_deg`.
        e.map_fields(|field| {
            let f = field.trim_start_matches('.');
            match f.strip_prefix('[').and_then(|r| r.split_once(']')) {
                Some((i, rest)) => {
                    let i = i.parse::<usize>().map_or(0, |i| i + first);
                    format!("cells[{i}]{rest}")
                }
                None if f.is_empty() => "cells".into(),
                None => format!("cells.{f}"),
            }
        })
    })?;
    let mut out = Vec::with_capacity(dtos.len());
    for (k, c) in dtos.iter().enumerate() {
        let i = k + first;
        let at = format!("cells[{i}]");
        let steer = match (c.articulation_deg, c.radius_m) {
            (Some(b), None) => Steer::Articulation(b.to_radians()),
            (None, Some(r)) => Steer::Radius(r),
            _ => {
                return Err(WireError::field(
                    at,
                    "exactly one of articulation_deg and radius_m is required",
                ));
            }
        };
        let mut p = *base;
        p.terrain.slope = c.slope_deg.to_radians();
        p.operating_point.heading = if c.heading_deg.is_finite() {
            c.heading_deg.rem_euclid(360.0).to_radians()
        } else {
            c.heading_deg
        };
        p.operating_point.steer = steer;
        p.operating_point.speed = c.speed_m_per_s.unwrap_or(2.0);
        p.operating_point.acceleration = c.acceleration_m_per_s2.unwrap_or(0.0);
        p.operating_point.turn = match c.turn.unwrap_or_default() {
            TurnDto::Left => Turn::Left,
            TurnDto::Right => Turn::Right,
        };
        p.validate()
            .map_err(|e| rename(e.into(), &format!("{at}.slope_deg"), &at))?;
        out.push(p);
    }
    Ok(out)
}

/// Parses a traversability request: `{ vehicle, terrain: { soil }, model, cells, soil_uncertainty? }`.
pub fn parse_traversability_request(
    text: &[u8],
    max_cells: usize,
) -> Result<ParsedTraversability, WireError> {
    parse_traversability_admitted(text, max_cells, |_| Ok::<(), WireError>(())).map(|(p, ())| p)
}

/// [`parse_traversability_request`] that calls `admit` with the cell count as soon as it is
/// known, before the cells are parsed into problems (the bulk of the memory): a batch that the
/// service sheds costs only its JSON tree.
pub fn parse_traversability_admitted<T, E: From<WireError>>(
    text: &[u8],
    max_cells: usize,
    admit: impl FnOnce(usize) -> Result<T, E>,
) -> Result<(ParsedTraversability, T), E> {
    let mut root = object(parse_json(text)?)?;
    let cells = root
        .remove("cells")
        .ok_or_else(|| WireError::field("cells", "missing field"))?;
    let n = match &cells {
        Value::Array(a) if a.is_empty() => {
            return Err(WireError::field("cells", "must not be empty").into());
        }
        Value::Array(a) => a.len(),
        _ => return Err(WireError::field("cells", "must be an array of cells").into()),
    };
    if n > max_cells {
        return Err(WireError::field("cells", format!("at most {max_cells} cells")).into());
    }
    let admitted = admit(n)?;
    let setup = parse_traversability_setup(root, n, max_cells)?;
    let cells = parse_cells(&setup.base, cells, 0)?;
    Ok((ParsedTraversability { setup, cells }, admitted))
}

/// The wire name of a limiting factor (`none` when feasible).
pub fn limiting_name(s: Option<Status>) -> &'static str {
    s.map_or("none", Status::name)
}

/// One answered cell.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct CellOut {
    /// Position in the request (or in the stream).
    pub index: usize,
    /// Feasible (at the mean soil when the soil is uncertain).
    pub feasible: bool,
    /// Status.
    pub status: String,
    /// `none` or the infeasible status.
    pub limiting_factor: String,
    /// Warnings.
    pub warnings: Vec<String>,
    /// Margins (spec §5.6).
    pub margins: MarginsOut,
    /// `p_req`, Pa.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub steering_pressure_pa: Option<f64>,
    /// `ΣF_T`, N (+ drive, − brake).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub total_tractive_force_n: Option<f64>,
    /// `Σ F_T,i v_i`, W.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub drive_power_w: Option<f64>,
    /// `|ΣF_T| / W`, the cost-layer cost (feasible cells only).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub traction_effort: Option<f64>,
    /// Index of the neighbouring cell whose equilibrium started this one, when the cold solve
    /// did not converge.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub warm_start_cell: Option<usize>,
    /// Uncertain soil: fraction of the samples that are feasible.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub probability_feasible: Option<f64>,
    /// Its 95 % Wilson interval.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub probability_interval: Option<[f64; 2]>,
    /// Samples solved.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub samples: Option<usize>,
    /// Samples per status.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub sample_statuses: Option<BTreeMap<String, usize>>,
}

impl CellOut {
    /// A deterministic verdict.
    pub fn of(index: usize, v: &Verdict) -> CellOut {
        CellOut {
            index,
            feasible: v.feasible,
            status: v.status.name().into(),
            limiting_factor: limiting_name(v.limiting_factor).into(),
            warnings: v.warnings.iter().map(|w| w.name().to_string()).collect(),
            margins: MarginsOut::from(&v.margins),
            steering_pressure_pa: fino(v.steering_pressure),
            total_tractive_force_n: fino(v.total_tractive_force),
            drive_power_w: fino(v.drive_power),
            traction_effort: fino(v.effort()),
            warm_start_cell: v.warm_start_cell,
            probability_feasible: None,
            probability_interval: None,
            samples: None,
            sample_statuses: None,
        }
    }

    /// A verdict under uncertain soil.
    pub fn of_probability(index: usize, c: &CellProbability) -> CellOut {
        CellOut {
            probability_feasible: fin(c.probability),
            probability_interval: Some(c.interval),
            samples: Some(c.samples),
            sample_statuses: Some(
                c.statuses
                    .iter()
                    .map(|(s, n)| (s.name().to_string(), *n))
                    .collect(),
            ),
            ..CellOut::of(index, &c.at_mean)
        }
    }
}

/// The whole traversability answer.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TraversabilityResponse {
    /// Cells in request order.
    pub cells: Vec<CellOut>,
}

// ---------------------------------------------------------------------------------------------
// Envelope

/// What an envelope bounds.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum Quantity {
    /// Largest feasible slope per heading (for a steer input).
    #[default]
    MaxSlope,
    /// Smallest feasible radius per heading (on a slope).
    MinRadius,
}

#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct GridDto {
    from: f64,
    to: f64,
    step: f64,
}

/// A parsed envelope request.
#[derive(Debug, Clone, PartialEq)]
pub struct ParsedEnvelope {
    /// Vehicle, soil, model, steer input (max slope) or slope (min radius), speed, turn.
    pub base: Problem,
    /// Headings, degrees as given (after modulo 360 for the solve).
    pub headings_deg: Vec<f64>,
    /// The bounded quantity.
    pub quantity: Quantity,
    /// Search settings.
    pub options: EnvelopeOptions,
}

/// Heading grid, default 0–355° in 5° steps (72 headings, 360 ≡ 0).
fn headings(root: &mut Map<String, Value>, max: usize) -> Result<Vec<f64>, WireError> {
    match root.remove("headings") {
        None => grid("headings", 0.0, 355.0, 5.0, max),
        Some(v) => {
            let g: GridDto = typed(v).map_err(|e| e.within("headings"))?;
            grid("headings", g.from, g.to, g.step, max)
        }
    }
}

/// Moves the operating-point keys of an envelope or cost-layer request into an operating point.
fn top_level_op(root: &mut Map<String, Value>, keys: &[&str]) -> Map<String, Value> {
    let mut op = Map::new();
    for k in keys {
        if let Some(v) = root.remove(*k) {
            op.insert((*k).into(), v);
        }
    }
    op.insert("heading_deg".into(), json!(0.0));
    op
}

const OP_KEYS: [&str; 5] = [
    "articulation_deg",
    "radius_m",
    "speed_m_per_s",
    "acceleration_m_per_s2",
    "turn",
];

/// Parses an envelope request: `{ vehicle, terrain: { soil, slope_deg? }, model,
/// articulation_deg | radius_m, speed_m_per_s?, acceleration_m_per_s2?, turn?, headings?,
/// quantity?: max_slope | min_radius, radius_range_m?: [min, max] }`.
pub fn parse_envelope_request(text: &[u8]) -> Result<ParsedEnvelope, WireError> {
    let mut root = object(parse_json(text)?)?;
    let quantity: Quantity = root
        .remove("quantity")
        .map(|q| typed(q).map_err(|e| WireError::field("quantity", e.message)))
        .transpose()?
        .unwrap_or_default();
    let headings_deg = headings(&mut root, MAX_HEADINGS)?;
    let mut options = EnvelopeOptions::default();
    if let Some(r) = root.remove("radius_range_m") {
        if quantity != Quantity::MinRadius {
            return Err(WireError::field(
                "radius_range_m",
                "only with quantity min_radius",
            ));
        }
        let [lo, hi]: [f64; 2] = typed(r).map_err(|e| e.within("radius_range_m"))?;
        if !(lo > 0.0 && lo < hi && hi <= crate::model::MAX_RADIUS) {
            return Err(WireError::field(
                "radius_range_m",
                format!(
                    "must be [min, max] with 0 < min < max <= {}",
                    crate::model::MAX_RADIUS
                ),
            ));
        }
        options.radius_min = Some(lo);
        options.radius_max = hi;
    }
    let mut op = top_level_op(&mut root, &OP_KEYS);
    let slope = match quantity {
        Quantity::MaxSlope => {
            no_terrain_slope(
                &root,
                "the envelope scans the slope; give it for quantity min_radius",
            )?;
            0.0
        }
        Quantity::MinRadius => {
            if op.contains_key("articulation_deg") || op.contains_key("radius_m") {
                return Err(WireError::field(
                    "radius_m",
                    "quantity min_radius scans the radius; give neither articulation_deg nor radius_m",
                ));
            }
            op.insert("radius_m".into(), json!(options.radius_max));
            let s = root
                .get_mut("terrain")
                .and_then(|t| t.as_object_mut())
                .and_then(|t| t.remove("slope_deg"))
                .ok_or_else(|| {
                    WireError::field("terrain.slope_deg", "required with quantity min_radius")
                })?;
            s.as_f64()
                .ok_or_else(|| WireError::field("terrain.slope_deg", "must be a number"))?
        }
    };
    let keys = "vehicle, terrain, model, articulation_deg, radius_m, speed_m_per_s, acceleration_m_per_s2, turn, headings, quantity, radius_range_m";
    let base =
        base_problem(root, slope, op, keys).map_err(|e| rename(e, "terrain.slope_deg", ""))?;
    Ok(ParsedEnvelope {
        base,
        headings_deg,
        quantity,
        options,
    })
}

impl ParsedEnvelope {
    /// Headings in radians (modulo 360°).
    pub fn headings_rad(&self) -> Vec<f64> {
        self.headings_deg
            .iter()
            .map(|h| h.rem_euclid(360.0).to_radians())
            .collect()
    }
}

/// One envelope point.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct EnvelopePointOut {
    /// Heading, degrees (as requested).
    pub heading_deg: f64,
    /// Largest slope such that every slope from level up to it is feasible, degrees (the true
    /// boundary lies within 0.1° above); absent when level ground is infeasible.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub max_slope_deg: Option<f64>,
    /// Smallest radius such that every radius from the largest scanned down to it is feasible,
    /// m (the true boundary lies within 1 % below); absent when none is.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub min_radius_m: Option<f64>,
    /// Articulation at the limit, degrees, signed.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub articulation_deg: Option<f64>,
    /// Status just beyond the limit (`none` when the whole scanned range is feasible).
    pub limiting_factor: String,
    /// Feasible again beyond an infeasible point of the scan.
    pub non_monotonic: bool,
    /// Every feasible slope band found, `[from, to]` degrees (max slope envelopes).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub feasible_slope_bands_deg: Option<Vec<[f64; 2]>>,
    /// Every feasible radius band found, `[min, max]` m (min radius envelopes).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub feasible_radius_bands_m: Option<Vec<[f64; 2]>>,
    /// Solves spent on this heading.
    pub solves: usize,
}

/// The envelope answer.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct EnvelopeResponse {
    /// `max_slope` or `min_radius`.
    pub quantity: Quantity,
    /// One point per heading, in order.
    pub points: Vec<EnvelopePointOut>,
}

/// Wire form of the core boundaries.
pub fn envelope_response(q: Quantity, headings_deg: &[f64], b: &[Boundary]) -> EnvelopeResponse {
    let points = headings_deg
        .iter()
        .zip(b)
        .map(|(&h, e)| {
            let bands = |f: &dyn Fn(f64) -> f64| -> Vec<[f64; 2]> {
                e.bands
                    .iter()
                    .map(|[a, b]| {
                        let (a, b) = (f(*a), f(*b));
                        [a.min(b), a.max(b)]
                    })
                    .collect()
            };
            let (slope, radius, sb, rb) = match q {
                Quantity::MaxSlope => (
                    e.limit.map(f64::to_degrees),
                    None,
                    Some(bands(&f64::to_degrees)),
                    None,
                ),
                Quantity::MinRadius => (None, e.limit, None, Some(bands(&|x| x))),
            };
            EnvelopePointOut {
                heading_deg: h,
                max_slope_deg: fino(slope),
                min_radius_m: fino(radius),
                articulation_deg: fino(e.articulation_at_limit.map(f64::to_degrees)),
                limiting_factor: limiting_name(e.limiting_factor).into(),
                non_monotonic: e.non_monotonic,
                feasible_slope_bands_deg: sb,
                feasible_radius_bands_m: rb,
                solves: e.solves,
            }
        })
        .collect();
    EnvelopeResponse {
        quantity: q,
        points,
    }
}

// ---------------------------------------------------------------------------------------------
// Cost layer

/// A parsed cost-layer request.
#[derive(Debug, Clone, PartialEq)]
pub struct ParsedCostGrid {
    /// Vehicle, soil, model and operating point (heading and slope are the grid's).
    pub base: Problem,
    /// Row headings, degrees.
    pub headings_deg: Vec<f64>,
    /// Column slopes, degrees.
    pub slopes_deg: Vec<f64>,
    /// The cost.
    pub kind: CostKind,
}

impl ParsedCostGrid {
    /// Headings in radians (modulo 360°).
    pub fn headings_rad(&self) -> Vec<f64> {
        self.headings_deg
            .iter()
            .map(|h| h.rem_euclid(360.0).to_radians())
            .collect()
    }

    /// Slopes in radians.
    pub fn slopes_rad(&self) -> Vec<f64> {
        self.slopes_deg.iter().map(|s| s.to_radians()).collect()
    }
}

/// Parses a cost-layer request: `{ vehicle, terrain: { soil }, model, articulation_deg |
/// radius_m, speed_m_per_s?, acceleration_m_per_s2?, turn?, headings?, slopes?, cost? }`
/// (headings default 0–355° by 5°, slopes 0–30° by 1°; at most `max_cells` cells).
pub fn parse_costgrid_request(text: &[u8], max_cells: usize) -> Result<ParsedCostGrid, WireError> {
    let mut root = object(parse_json(text)?)?;
    no_terrain_slope(
        &root,
        "the grid's columns are the slopes; give slopes instead",
    )?;
    let kind = match root.remove("cost") {
        None => CostKind::default(),
        Some(Value::String(s)) if s == "traction_effort" => CostKind::TractionEffort,
        Some(Value::String(s)) if s == "steering_pressure_ratio" => CostKind::SteeringPressure,
        Some(_) => {
            return Err(WireError::field(
                "cost",
                "must be traction_effort or steering_pressure_ratio",
            ));
        }
    };
    let headings_deg = headings(&mut root, MAX_HEADINGS)?;
    let slopes_deg = match root.remove("slopes") {
        None => grid("slopes", 0.0, 30.0, 1.0, max_cells)?,
        Some(v) => {
            let g: GridDto = typed(v).map_err(|e| e.within("slopes"))?;
            grid("slopes", g.from, g.to, g.step, max_cells)?
        }
    };
    if let Some((i, s)) = slopes_deg
        .iter()
        .enumerate()
        .find(|(_, s)| !(**s >= 0.0 && **s < 60.0))
    {
        return Err(WireError::field(
            "slopes",
            format!("every slope must be in [0, 60); value {i} is {s}"),
        ));
    }
    if headings_deg.len() * slopes_deg.len() > max_cells {
        return Err(WireError::field(
            "slopes",
            format!("headings × slopes must not exceed {max_cells} cells"),
        ));
    }
    let op = top_level_op(&mut root, &OP_KEYS);
    let keys = "vehicle, terrain, model, articulation_deg, radius_m, speed_m_per_s, acceleration_m_per_s2, turn, headings, slopes, cost";
    let base = base_problem(root, 0.0, op, keys).map_err(|e| rename(e, "slopes", ""))?;
    Ok(ParsedCostGrid {
        base,
        headings_deg,
        slopes_deg,
        kind,
    })
}

/// One cost-layer cell.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct CostCellOut {
    /// Row heading, degrees.
    pub heading_deg: f64,
    /// Column slope, degrees.
    pub slope_deg: f64,
    /// Feasible.
    pub feasible: bool,
    /// Status.
    pub status: String,
    /// `none` or the infeasible status.
    pub limiting_factor: String,
    /// Cost (absent = lethal).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub cost: Option<f64>,
}

/// The cost layer as JSON.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct CostGridResponse {
    /// `heading_deg`: rows are headings.
    pub rows: String,
    /// `slope_deg`: columns are slopes.
    pub columns: String,
    /// Row values, degrees.
    pub headings_deg: Vec<f64>,
    /// Column values, degrees.
    pub slopes_deg: Vec<f64>,
    /// Cost definition.
    pub cost: String,
    /// Row-major cells.
    pub cells: Vec<CostCellOut>,
}

/// The JSON cost layer.
pub fn costgrid_response(req: &ParsedCostGrid, g: &CostGrid) -> CostGridResponse {
    let cols = req.slopes_deg.len();
    let cells = g
        .cells
        .iter()
        .zip(&g.costs)
        .enumerate()
        .map(|(k, (v, c))| CostCellOut {
            heading_deg: req.headings_deg[k / cols],
            slope_deg: req.slopes_deg[k % cols],
            feasible: v.feasible,
            status: v.status.name().into(),
            limiting_factor: limiting_name(v.limiting_factor).into(),
            cost: fino(*c),
        })
        .collect();
    CostGridResponse {
        rows: "heading_deg".into(),
        columns: "slope_deg".into(),
        headings_deg: req.headings_deg.clone(),
        slopes_deg: req.slopes_deg.clone(),
        cost: g.kind.name().into(),
        cells,
    }
}

/// Media type of the binary cost grid.
pub const COSTGRID_MEDIA_TYPE: &str = "application/octet-stream";
/// `format` of the binary cost grid's header.
pub const COSTGRID_FORMAT: &str = "slopesteer.costgrid";

/// The binary cost grid: a little-endian `u32` header length `n`, `n` bytes of JSON header,
/// zero padding to a multiple of 4 bytes (`data_offset` in the header), then `rows × cols`
/// little-endian float32 costs, row-major (rows = headings, columns = slopes), NaN = lethal.
pub fn costgrid_binary(req: &ParsedCostGrid, g: &CostGrid) -> Vec<u8> {
    let mut header = costgrid_header(req, g);
    // The offset depends on the header's own length: iterate until it is stable (twice at most,
    // since the number only grows by a digit or two).
    let mut text = header.to_string();
    for _ in 0..4 {
        let offset = (4 + text.len()).div_ceil(4) * 4;
        header["data_offset"] = json!(offset);
        let next = header.to_string();
        if next.len() == text.len() {
            text = next;
            break;
        }
        text = next;
    }
    let offset = (4 + text.len()).div_ceil(4) * 4;
    let mut out = Vec::with_capacity(offset + 4 * g.costs.len());
    out.extend_from_slice(&(text.len() as u32).to_le_bytes());
    out.extend_from_slice(text.as_bytes());
    out.resize(offset, 0);
    for c in &g.costs {
        out.extend_from_slice(&c.map_or(f32::NAN, |x| x as f32).to_le_bytes());
    }
    out
}

/// The JSON header of the cost grid (`data_offset` 0 until [`costgrid_binary`] places it).
pub fn costgrid_header(req: &ParsedCostGrid, g: &CostGrid) -> Value {
    let rows = req.headings_deg.len();
    let cols = req.slopes_deg.len();
    json!({
        "format": COSTGRID_FORMAT,
        "version": 1,
        "rows": rows,
        "cols": cols,
        "row_axis": "heading_deg",
        "row_values": req.headings_deg,
        "col_axis": "slope_deg",
        "col_values": req.slopes_deg,
        "dtype": "float32",
        "byte_order": "little",
        "order": "row_major",
        "lethal": "NaN",
        "cost": g.kind.name(),
        "data_offset": 0,
    })
}

/// Reads a binary cost grid back: the header and the costs (for clients and tests).
pub fn read_costgrid_binary(bytes: &[u8]) -> Result<(Value, Vec<f32>), String> {
    let n = bytes
        .get(..4)
        .ok_or("shorter than its length prefix")?
        .try_into()
        .map(u32::from_le_bytes)
        .map_err(|_| "bad length prefix")? as usize;
    let header: Value = serde_json::from_slice(bytes.get(4..4 + n).ok_or("header truncated")?)
        .map_err(|e| format!("header: {e}"))?;
    let offset = header["data_offset"]
        .as_u64()
        .ok_or("header has no data_offset")? as usize;
    let cells =
        (header["rows"].as_u64().unwrap_or(0) * header["cols"].as_u64().unwrap_or(0)) as usize;
    let data = bytes
        .get(offset..offset + 4 * cells)
        .ok_or("data truncated")?;
    let costs = data
        .chunks_exact(4)
        .map(|c| f32::from_le_bytes([c[0], c[1], c[2], c[3]]))
        .collect();
    Ok((header, costs))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn cells_request(cells: Value) -> Vec<u8> {
        json!({
            "vehicle": { "preset": "bv206_class" },
            "terrain": { "soil": { "preset": "dry_sand" } },
            "model": { "preset": "paper" },
            "cells": cells,
        })
        .to_string()
        .into_bytes()
    }

    #[test]
    fn cell_errors_name_the_cell() {
        let body = cells_request(json!([
            { "slope_deg": 5, "heading_deg": 0, "articulation_deg": 20 },
            { "slope_deg": 75, "heading_deg": 0, "articulation_deg": 20 },
        ]));
        let e = parse_traversability_request(&body, 100).expect_err("slope 75");
        assert_eq!(e.violations[0].field, "cells[1].slope_deg");
        let body = cells_request(json!([{ "slope_deg": 5, "heading_deg": 0 }]));
        let e = parse_traversability_request(&body, 100).expect_err("no steer");
        assert_eq!(e.violations[0].field, "cells[0]");
        let body = cells_request(
            json!([{ "slope_deg": 5, "heading_deg": 0, "articulation_deg": 20, "speed": 1 }]),
        );
        let e = parse_traversability_request(&body, 100).expect_err("unknown");
        assert_eq!(e.violations[0].field, "cells[0].speed");
        let body =
            cells_request(json!([{ "slope_deg": "x", "heading_deg": 0, "articulation_deg": 20 }]));
        let e = parse_traversability_request(&body, 100).expect_err("type");
        assert_eq!(e.violations[0].field, "cells[0].slope_deg");
        let body = cells_request(
            json!([{ "slope_deg": 5, "heading_deg": 0, "articulation_deg": 20, "speed_m_per_s": 11 }]),
        );
        let e = parse_traversability_request(&body, 100).expect_err("speed");
        assert_eq!(e.violations[0].field, "cells[0].speed_m_per_s");
    }

    #[test]
    fn cell_limits_apply() {
        let one = json!({ "slope_deg": 5, "heading_deg": 0, "articulation_deg": 20 });
        let body = cells_request(json!([one, one, one]));
        let e = parse_traversability_request(&body, 2).expect_err("too many");
        assert_eq!(e.violations[0].field, "cells");
        assert!(parse_traversability_request(&body, 3).is_ok());
        let e = parse_traversability_request(&cells_request(json!([])), 3).expect_err("empty");
        assert_eq!(e.violations[0].field, "cells");
    }

    #[test]
    fn uncertainty_is_validated_with_field_paths() {
        let u = |p: Value| json!({ "samples": 10, "seed": 1, "parameters": p });
        let bad = [
            (
                json!({ "friction": { "min": 1, "max": 2 } }),
                "soil_uncertainty.parameters.friction",
            ),
            (
                json!({ "friction_angle_deg": { "min": 20, "max": 70 } }),
                "soil_uncertainty.parameters.friction_angle_deg",
            ),
            (
                json!({ "friction_angle_deg": { "min": 20 } }),
                "soil_uncertainty.parameters.friction_angle_deg",
            ),
            (
                json!({ "track_friction_coefficient": { "mean": 0.5, "sd": -1 } }),
                "soil_uncertainty.parameters.track_friction_coefficient",
            ),
        ];
        for (p, field) in bad {
            let e = parse_uncertainty(u(p), 1, 1000).expect_err("invalid");
            assert_eq!(e.violations[0].field, field);
        }
        let e =
            parse_uncertainty(json!({ "samples": 0, "parameters": {} }), 1, 1000).expect_err("0");
        assert_eq!(e.violations[0].field, "soil_uncertainty.samples");
        let e = parse_uncertainty(
            json!({ "samples": 100, "parameters": { "n": { "min": 1, "max": 1.2 } } }),
            20,
            1000,
        )
        .expect_err("too many solves");
        assert_eq!(e.violations[0].field, "soil_uncertainty.samples");
        let ok = parse_uncertainty(
            json!({ "samples": 8, "method": "monte_carlo", "parameters": { "friction_angle_deg": { "mean": 28, "sd": 2 } } }),
            1,
            1000,
        )
        .expect("valid");
        assert_eq!(ok.method, Sampling::MonteCarlo);
        let Distribution::Normal { mean, max, .. } = ok.parameters[0].1 else {
            panic!("normal")
        };
        assert!((mean - 28f64.to_radians()).abs() < 1e-15);
        assert!((max - 50f64.to_radians()).abs() < 1e-15);
    }

    #[test]
    fn envelope_requests_name_their_fields() {
        let base = json!({
            "vehicle": { "preset": "bv206_class" },
            "terrain": { "soil": { "preset": "dry_sand" } },
            "model": { "preset": "paper" },
        });
        let with = |extra: Value| {
            let mut v = base.clone();
            for (k, x) in extra.as_object().expect("object") {
                v[k] = x.clone();
            }
            v.to_string().into_bytes()
        };
        let ok = parse_envelope_request(&with(json!({ "articulation_deg": 20 }))).expect("valid");
        assert_eq!(ok.headings_deg.len(), 72);
        assert_eq!(ok.quantity, Quantity::MaxSlope);
        let e = parse_envelope_request(&with(json!({}))).expect_err("no steer");
        assert_eq!(e.violations[0].field, "operating_point");
        let e = parse_envelope_request(&with(json!({ "articulation_deg": 95 }))).expect_err("95");
        assert_eq!(e.violations[0].field, "articulation_deg");
        let e = parse_envelope_request(&with(
            json!({ "articulation_deg": 20, "headings": { "from": 0, "to": 10, "step": -1 } }),
        ))
        .expect_err("step");
        assert_eq!(e.violations[0].field, "headings.step");
        let e =
            parse_envelope_request(&with(json!({ "quantity": "min_radius" }))).expect_err("slope");
        assert_eq!(e.violations[0].field, "terrain.slope_deg");
        let mut v = base.clone();
        v["terrain"]["slope_deg"] = json!(10);
        v["quantity"] = json!("min_radius");
        let ok = parse_envelope_request(v.to_string().as_bytes()).expect("valid");
        assert_eq!(ok.base.terrain.slope, 10f64.to_radians());
        assert!(matches!(ok.base.operating_point.steer, Steer::Radius(_)));
        let e = parse_envelope_request(&with(json!({ "articulation_deg": 20, "bogus": 1 })))
            .expect_err("unknown");
        assert_eq!(e.violations[0].field, "bogus");
    }

    #[test]
    fn binary_costgrid_round_trips() {
        let req = ParsedCostGrid {
            base: crate::wire::request::parse_solve_request(
                json!({
                    "vehicle": { "preset": "bv206_class" },
                    "terrain": { "slope_deg": 0, "soil": { "preset": "dry_sand" } },
                    "operating_point": { "heading_deg": 0, "articulation_deg": 20 },
                    "model": { "preset": "paper" },
                })
                .to_string()
                .as_bytes(),
            )
            .expect("valid"),
            headings_deg: vec![0.0, 90.0],
            slopes_deg: vec![0.0, 10.0, 30.0],
            kind: CostKind::TractionEffort,
        };
        let g = crate::model::costgrid::cost_grid(
            &req.base,
            &req.headings_rad(),
            &req.slopes_rad(),
            req.kind,
            &crate::model::SolveOptions::default(),
            false,
        )
        .expect("valid");
        let bytes = costgrid_binary(&req, &g);
        let (h, costs) = read_costgrid_binary(&bytes).expect("readable");
        assert_eq!(h["format"], COSTGRID_FORMAT);
        assert_eq!(h["data_offset"].as_u64().expect("offset") % 4, 0);
        assert_eq!(costs.len(), 6);
        for (c, want) in costs.iter().zip(&g.costs) {
            match want {
                None => assert!(c.is_nan()),
                Some(x) => assert_eq!(*c, *x as f32),
            }
        }
        assert!(costs[2].is_nan() && costs[5].is_nan(), "30° slides");
    }
}
