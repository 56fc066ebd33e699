//! The heading × slope cost layer, as JSON or as the binary float32 grid (docs/api.md "Sweeps,
//! traversability, envelope").

use super::error::ServiceError;
use serde::{Deserialize, Serialize};
use serde_json::{Value, json};

use super::request::{TerrainInput, parse_json, typed};
use super::response::finite_or_none;
use super::sweep::grid;
use crate::model::Problem;
use crate::model::planning::costgrid::{CostGrid, CostKind};

use super::shared::*;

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
        self.slopes_deg
            .iter()
            .map(|s| crate::wire::request::slope_radians(*s))
            .collect()
    }
}

/// Cost of a cost-layer cell.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize, utoipa::ToSchema)]
#[serde(rename_all = "snake_case")]
#[schema(as = CostgridCost)]
pub enum CostgridCostDto {
    /// `|ΣF_T| / (m g)` (default).
    TractionEffort,
    /// `p_req / p_max`.
    SteeringPressureRatio,
}

top_level_request! {
    /// Cost layer (heading × slope grid) for planners. The operating point is given at the top
    /// level: exactly one of the three steer inputs.
    #[schema(as = CostmapRequest)]
    CostmapRequest {
        /// The soil (the slopes are the grid's columns).
        terrain: TerrainInput,
        /// Rows: headings, degrees; default 0 to 355 in steps of 5.
        #[serde(default)]
        headings: Option<GridDto>,
        /// Columns: slopes, degrees, each in [0, 60); default 0 to 30 in steps of 1.
        #[serde(default)]
        slopes: Option<GridDto>,
        /// Cost; default `traction_effort`.
        #[serde(default)]
        cost: Option<CostgridCostDto>,
    }
}

/// Parses a cost-layer request (JSON text; at most `max_cells` cells).
pub fn parse_costgrid_request(
    text: &[u8],
    max_cells: usize,
) -> Result<ParsedCostGrid, ServiceError> {
    parse_costgrid_value(parse_json(text)?, max_cells)
}

/// [`parse_costgrid_request`] of an already parsed JSON value.
pub fn parse_costgrid_value(v: Value, max_cells: usize) -> Result<ParsedCostGrid, ServiceError> {
    parse_costgrid(typed(Value::Object(object(v)?))?, max_cells)
}

/// The validated cost layer of a typed request (both transports).
pub fn parse_costgrid(r: CostmapRequest, max_cells: usize) -> Result<ParsedCostGrid, ServiceError> {
    no_terrain_slope(
        &r.terrain,
        "the grid's columns are the slopes; give slopes instead",
    )?;
    let kind = match r.cost {
        None => CostKind::default(),
        Some(CostgridCostDto::TractionEffort) => CostKind::TractionEffort,
        Some(CostgridCostDto::SteeringPressureRatio) => CostKind::SteeringPressure,
    };
    let headings_deg = headings(r.headings, MAX_HEADINGS)?;
    let slopes_deg = match r.slopes {
        None => grid("slopes", 0.0, 30.0, 1.0, max_cells)?,
        Some(g) => grid("slopes", g.from, g.to, g.step, max_cells)?,
    };
    if let Some((i, s)) = slopes_deg
        .iter()
        .enumerate()
        .find(|(_, s)| !(**s >= 0.0 && **s < 60.0))
    {
        return Err(ServiceError::field(
            "slopes",
            format!("every slope must be in [0, 60); value {i} is {s}"),
        ));
    }
    if headings_deg.len() * slopes_deg.len() > max_cells {
        return Err(ServiceError::field(
            "slopes",
            format!("headings × slopes must not exceed {max_cells} cells"),
        ));
    }
    let op = r.operating_point();
    let base = Sections::resolve(r.vehicle, r.terrain.soil, "terrain.soil", r.model)?
        .problem(0.0, op)
        .map_err(|e| rename(e, "slopes", ""))?;
    Ok(ParsedCostGrid {
        base,
        headings_deg,
        slopes_deg,
        kind,
    })
}

/// One cost-layer cell.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, utoipa::ToSchema)]
pub struct CostCellOut {
    /// Row heading, degrees.
    pub heading_deg: f64,
    /// Column slope, degrees.
    pub slope_deg: f64,
    /// Feasible.
    pub feasible: bool,
    /// Outcome: `ok` or the model §5.6 status that makes the turn infeasible (docs/api.md names).
    #[schema(schema_with = super::schema::status)]
    pub status: String,
    /// `none` or the infeasible status.
    #[schema(schema_with = super::schema::limiting_factor)]
    pub limiting_factor: String,
    /// Cost (absent = lethal).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub cost: Option<f64>,
}

/// The cost layer as JSON.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, utoipa::ToSchema)]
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
            cost: finite_or_none(*c),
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
#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn binary_costgrid_round_trips() {
        let req = ParsedCostGrid {
            base: crate::wire::solve::parse_solve_request(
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
        let g = crate::model::planning::costgrid::cost_grid(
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
