//! Traversability batches: cells in, verdicts (or probabilities) out (docs/api.md "Sweeps,
//! traversability, envelope").

use std::collections::BTreeMap;

use super::error::{ServiceError, ViolationDto};
use serde::{Deserialize, Serialize};
use serde_json::Value;

use super::input::{ModelInput, VehicleInput};
use super::request::{OperatingPointDto, TerrainInput, TurnDto, parse_json, typed};
use super::response::{MarginsOut, finite, finite_or_none};
use crate::model::planning::traverse::Verdict;
use crate::model::planning::uncertain::{CellProbability, SoilUncertainty};
use crate::model::{Problem, Turn};

use super::shared::*;
use super::uncertainty::{UncertaintyDto, parse_uncertainty};

/// Default cap on the cells of one traversability request (and on `cells × (samples + 1)`).
pub const DEFAULT_MAX_CELLS: usize = 100_000;

/// One cell of a traversability request.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, utoipa::ToSchema)]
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
    /// Mode B by curvature, 1/m (0 = straight travel).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub curvature_per_m: Option<f64>,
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

/// The shared part of a traversability request (everything but the cells).
#[derive(Debug, Clone, PartialEq)]
pub struct BatchShared {
    /// Vehicle, soil and model (its slope and operating point are placeholders).
    pub base: Problem,
    /// Uncertain soil, when given.
    pub uncertainty: Option<SoilUncertainty>,
}

impl BatchShared {
    /// Solves each cell costs (see [`solves_per_cell`](crate::model::planning::uncertain::solves_per_cell)).
    pub fn solves_per_cell(&self) -> usize {
        crate::model::planning::uncertain::solves_per_cell(self.uncertainty.as_ref())
    }
}

/// One cell of a batch as parsed: its problem, or (with `"invalid_cells": "report"`) the
/// violations that make it invalid.
pub type CellInput = Result<Problem, Vec<ViolationDto>>;

/// What an invalid cell does to its batch (`invalid_cells`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum InvalidCells {
    /// The whole request is a 400 naming the cell (default).
    #[default]
    Reject,
    /// That cell is answered `{ "status": "invalid", "violations": [...] }`; the rest are solved.
    Report,
}

impl InvalidCells {
    /// From the wire value (absent: reject).
    pub fn of(v: Option<InvalidCellsDto>) -> InvalidCells {
        match v {
            None | Some(InvalidCellsDto::Reject) => InvalidCells::Reject,
            Some(InvalidCellsDto::Report) => InvalidCells::Report,
        }
    }
}

/// `invalid_cells`: what an invalid cell does to a batch.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize, utoipa::ToSchema)]
#[serde(rename_all = "lowercase")]
#[schema(as = InvalidCells)]
pub enum InvalidCellsDto {
    /// The whole request is refused (400, every violation listed).
    Reject,
    /// The invalid cell is answered `{ status: invalid, violations }`, the rest are solved.
    Report,
}

/// Batch traversability (docs/api.md): one vehicle, soil and model, many cells; answers in
/// request order.
#[derive(Debug, Clone, PartialEq, Deserialize, utoipa::ToSchema)]
#[serde(deny_unknown_fields)]
#[schema(as = TraversabilityRequest)]
pub struct TraversabilityRequest {
    /// Vehicle: a preset and overrides, or every field.
    #[schema(schema_with = crate::wire::schema::vehicle_input)]
    pub vehicle: VehicleInput,
    /// The soil (slopes are per cell).
    pub terrain: TerrainInput,
    /// Model switches: a preset and overrides, or every field.
    #[schema(schema_with = crate::wire::schema::model_input)]
    pub model: ModelInput,
    /// The cells, at most 100 000 by default (`--max-cells`). Each is parsed on its own, so
    /// that with `invalid_cells: report` a malformed cell is answered `invalid` alone.
    #[schema(value_type = Vec<CellDto>)]
    pub cells: Vec<Value>,
    /// Uncertain soil (optional).
    #[serde(default)]
    pub soil_uncertainty: Option<UncertaintyDto>,
    /// `reject` (default) or `report`.
    #[serde(default)]
    pub invalid_cells: Option<InvalidCellsDto>,
}

/// A parsed, validated traversability request.
#[derive(Debug, Clone, PartialEq)]
pub struct ParsedTraversability {
    /// What every cell shares: vehicle, soil, model, uncertain soil.
    pub shared: BatchShared,
    /// One problem per cell (or its violations, when reported), in request order.
    pub cells: Vec<CellInput>,
}

impl ParsedTraversability {
    /// The problems of the valid cells, in request order (all of them unless invalid cells
    /// are reported).
    pub fn problems(&self) -> Vec<Problem> {
        self.cells
            .iter()
            .filter_map(|c| c.as_ref().ok().copied())
            .collect()
    }
}

/// The shared part of a traversability request (no `terrain.slope_deg`: slopes are per cell);
/// `cells` is the number of cells it will serve, for the sampling bound.
pub fn parse_batch_shared(
    vehicle: VehicleInput,
    terrain: TerrainInput,
    model: ModelInput,
    uncertainty: Option<UncertaintyDto>,
    cells: usize,
    max_cells: usize,
) -> Result<BatchShared, ServiceError> {
    no_terrain_slope(&terrain, "slopes are given per cell")?;
    let uncertainty = uncertainty
        .map(|u| parse_uncertainty(u, cells, max_cells))
        .transpose()?;
    let sections = Sections::resolve(vehicle, terrain.soil, "terrain.soil", model)?;
    let op = OperatingPointDto {
        heading_deg: Some(0.0),
        articulation_deg: Some(10.0),
        radius_m: None,
        curvature_per_m: None,
        speed_m_per_s: super::request::default_speed(),
        acceleration_m_per_s2: 0.0,
        turn: TurnDto::Left,
    };
    let base = sections.problem(0.0, op)?;
    Ok(BatchShared { base, uncertainty })
}

/// Cell `i` of a JSON request (its index in the request or stream) as its DTO; errors name
/// `cells[i].…`.
pub fn json_cell(cell: Value, i: usize) -> Result<CellDto, ServiceError> {
    let at = format!("cells[{i}]");
    typed(cell).map_err(|e| {
        e.map_fields(|field| {
            let f = field.trim_start_matches('.');
            if f.is_empty() {
                at.clone()
            } else {
                format!("{at}.{f}")
            }
        })
    })
}

/// The problem of cell `i`: `base` at the cell's slope and operating point; errors name
/// `cells[i].…`.
pub fn cell_problem(base: &Problem, c: CellDto, i: usize) -> Result<Problem, ServiceError> {
    let at = format!("cells[{i}]");
    let steer = crate::wire::request::steer_of(
        c.articulation_deg,
        c.radius_m,
        c.curvature_per_m,
        None,
        &at,
    )?;
    let mut p = *base;
    p.terrain.slope = crate::wire::request::slope_radians(c.slope_deg);
    p.operating_point.heading = if c.heading_deg.is_finite() {
        c.heading_deg.rem_euclid(360.0).to_radians()
    } else {
        c.heading_deg
    };
    p.operating_point.steer = steer;
    p.operating_point.speed = c
        .speed_m_per_s
        .unwrap_or_else(crate::wire::request::default_speed);
    p.operating_point.acceleration = c.acceleration_m_per_s2.unwrap_or(0.0);
    p.operating_point.turn = match c.turn.unwrap_or_default() {
        TurnDto::Left => Turn::Left,
        TurnDto::Right => Turn::Right,
    };
    p.validate()
        .map_err(|e| rename(e.into(), &format!("{at}.slope_deg"), &at))?;
    Ok(p)
}

/// The cells of a batch, the first numbered `first`, each made a DTO by `dto` (from JSON or
/// protobuf): with [`InvalidCells::Reject`] the first invalid cell is the error; with
/// [`InvalidCells::Report`] each invalid cell carries its violations.
pub fn parse_cell_inputs<C>(
    base: &Problem,
    cells: Vec<C>,
    first: usize,
    mode: InvalidCells,
    dto: impl Fn(C, usize) -> Result<CellDto, ServiceError>,
) -> Result<Vec<CellInput>, ServiceError> {
    let mut out = Vec::with_capacity(cells.len());
    for (k, c) in cells.into_iter().enumerate() {
        let i = first + k;
        match (dto(c, i).and_then(|c| cell_problem(base, c, i)), mode) {
            (Ok(p), _) => out.push(Ok(p)),
            (Err(e), InvalidCells::Reject) => return Err(e),
            (Err(e), InvalidCells::Report) if e.kind == super::ErrorKind::InvalidArgument => {
                out.push(Err(e.violations))
            }
            (Err(e), InvalidCells::Report) => return Err(e),
        }
    }
    Ok(out)
}

/// Parses a traversability request: `{ vehicle, terrain: { soil }, model, cells, soil_uncertainty? }`.
pub fn parse_traversability_request(
    text: &[u8],
    max_cells: usize,
) -> Result<ParsedTraversability, ServiceError> {
    parse_traversability_admitted(text, max_cells, |_| Ok::<(), ServiceError>(())).map(|(p, ())| p)
}

/// [`parse_traversability_request`] that calls `admit` with the cell count as soon as it is
/// known, before the cells are parsed into problems (the bulk of the memory): a batch that the
/// service sheds costs only its JSON tree.
pub fn parse_traversability_admitted<T, E: From<ServiceError>>(
    text: &[u8],
    max_cells: usize,
    admit: impl FnOnce(usize) -> Result<T, E>,
) -> Result<(ParsedTraversability, T), E> {
    parse_traversability_value(parse_json(text)?, max_cells, admit)
}

/// [`parse_traversability_admitted`] of an already parsed JSON value.
pub fn parse_traversability_value<T, E: From<ServiceError>>(
    v: Value,
    max_cells: usize,
    admit: impl FnOnce(usize) -> Result<T, E>,
) -> Result<(ParsedTraversability, T), E> {
    parse_traversability(typed(Value::Object(object(v)?))?, max_cells, admit)
}

/// The validated batch of a typed JSON request, calling `admit` with the cell count before
/// the cells become problems.
pub fn parse_traversability<T, E: From<ServiceError>>(
    r: TraversabilityRequest,
    max_cells: usize,
    admit: impl FnOnce(usize) -> Result<T, E>,
) -> Result<(ParsedTraversability, T), E> {
    let header = BatchHeader {
        vehicle: r.vehicle,
        terrain: r.terrain,
        model: r.model,
        soil_uncertainty: r.soil_uncertainty,
        invalid_cells: r.invalid_cells,
    };
    parse_batch(header, r.cells, json_cell, max_cells, admit)
}

/// Everything of a batch but its cells (a stream's first message).
#[derive(Debug, Clone, PartialEq)]
pub struct BatchHeader {
    /// Vehicle.
    pub vehicle: VehicleInput,
    /// Soil (no slope: slopes are per cell).
    pub terrain: TerrainInput,
    /// Model switches.
    pub model: ModelInput,
    /// Uncertain soil.
    pub soil_uncertainty: Option<UncertaintyDto>,
    /// What an invalid cell does.
    pub invalid_cells: Option<InvalidCellsDto>,
}

impl BatchHeader {
    /// The shared part, for `cells` cells.
    pub fn shared(self, cells: usize, max_cells: usize) -> Result<BatchShared, ServiceError> {
        parse_batch_shared(
            self.vehicle,
            self.terrain,
            self.model,
            self.soil_uncertainty,
            cells,
            max_cells,
        )
    }
}

/// A validated batch from its header and cells (each made a DTO by `dto`, from JSON or
/// protobuf), calling `admit` with the cell count before the cells become problems.
pub fn parse_batch<C, T, E: From<ServiceError>>(
    header: BatchHeader,
    cells: Vec<C>,
    dto: impl Fn(C, usize) -> Result<CellDto, ServiceError>,
    max_cells: usize,
    admit: impl FnOnce(usize) -> Result<T, E>,
) -> Result<(ParsedTraversability, T), E> {
    let n = cells.len();
    if n == 0 {
        return Err(ServiceError::field("cells", "must not be empty").into());
    }
    if n > max_cells {
        return Err(ServiceError::field("cells", format!("at most {max_cells} cells")).into());
    }
    let admitted = admit(n)?;
    let mode = InvalidCells::of(header.invalid_cells);
    let shared = header.shared(n, max_cells)?;
    let cells = parse_cell_inputs(&shared.base, cells, 0, mode, dto)?;
    Ok((ParsedTraversability { shared, cells }, admitted))
}

/// One answered cell.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, utoipa::ToSchema)]
pub struct CellOut {
    /// Position in the request (or in the stream).
    pub index: usize,
    /// Feasible (at the mean soil when the soil is uncertain).
    pub feasible: bool,
    /// Outcome: `ok` or the model §5.6 status that makes the turn infeasible (docs/api.md names).
    #[schema(schema_with = super::schema::cell_status)]
    pub status: String,
    /// `none` or the infeasible status.
    #[schema(schema_with = super::schema::cell_limiting_factor)]
    pub limiting_factor: String,
    /// Warnings.
    #[schema(schema_with = super::schema::warnings)]
    pub warnings: Vec<String>,
    /// Margins (model §5.6).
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
    /// Status `invalid` (with `"invalid_cells": "report"`): why the cell was not solved.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub violations: Option<Vec<ViolationDto>>,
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
            steering_pressure_pa: finite_or_none(v.steering_pressure),
            total_tractive_force_n: finite_or_none(v.total_tractive_force),
            drive_power_w: finite_or_none(v.drive_power),
            traction_effort: finite_or_none(v.effort()),
            warm_start_cell: v.warm_start_cell,
            probability_feasible: None,
            probability_interval: None,
            samples: None,
            sample_statuses: None,
            violations: None,
        }
    }

    /// An invalid cell (reported, not solved): status and limiting factor `invalid`.
    pub fn invalid(index: usize, violations: Vec<ViolationDto>) -> CellOut {
        CellOut {
            index,
            feasible: false,
            status: "invalid".into(),
            limiting_factor: "invalid".into(),
            warnings: Vec::new(),
            margins: MarginsOut::default(),
            steering_pressure_pa: None,
            total_tractive_force_n: None,
            drive_power_w: None,
            traction_effort: None,
            warm_start_cell: None,
            probability_feasible: None,
            probability_interval: None,
            samples: None,
            sample_statuses: None,
            violations: Some(violations),
        }
    }

    /// A verdict under uncertain soil.
    pub fn of_probability(index: usize, c: &CellProbability) -> CellOut {
        CellOut {
            probability_feasible: finite(c.probability),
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
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, utoipa::ToSchema)]
pub struct TraversabilityResponse {
    /// Cells in request order.
    pub cells: Vec<CellOut>,
}

#[cfg(test)]
mod tests {
    use super::*;
    use serde_json::json;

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
}
