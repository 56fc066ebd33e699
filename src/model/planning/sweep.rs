//! Sweeps: a sequence of neighbouring questions solved with warm starts (model §5.5(4)), in
//! parallel chunks whose results are identical to the sequential run.

use rayon::prelude::*;

use crate::model::error::ModelError;
use crate::model::inputs::{Problem, Soil, Steer};
use crate::model::output::Solution;
use crate::model::solver::solve::{SolveOptions, WarmStart, solve_with};

/// Points per independent chunk. Each chunk starts cold and warm-starts point to point, so the
/// answer depends only on the chunking, never on the thread count: parallel = sequential, bit
/// for bit.
pub const CHUNK: usize = 24;

/// A swept input (docs/api.md "Sweeps"). Numbers are SI (radians for angles).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum SweepParameter {
    /// Heading θ, rad.
    Heading,
    /// Slope α, rad.
    Slope,
    /// Articulation β (mode A), rad.
    Articulation,
    /// Front radius `R_1` (mode B), m.
    Radius,
    /// Path curvature `κ = 1/R_1` (mode B by curvature), 1/m.
    Curvature,
    /// CG height of both units, m.
    CgHeight,
    /// Track contact length `L`, m.
    ContactLength,
    /// Track width `b`, m.
    Width,
    /// Gauge `B`, m.
    Gauge,
    /// Tangential acceleration, m/s².
    Acceleration,
    /// Speed, m/s.
    Speed,
    /// Soil (values are soils).
    Soil,
}

/// One swept value.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum SweepValue {
    /// A number in SI units.
    Number(f64),
    /// A soil.
    Soil(Soil),
}

impl SweepParameter {
    /// `base` with this parameter set to `value`. A soil value keeps the base's `μ1`.
    pub fn apply(self, base: &Problem, value: SweepValue) -> Problem {
        let mut p = *base;
        match (self, value) {
            (SweepParameter::Soil, SweepValue::Soil(s)) => {
                p.terrain.soil = Soil {
                    track_friction: base.terrain.soil.track_friction,
                    ..s
                }
            }
            (_, SweepValue::Soil(_)) | (SweepParameter::Soil, _) => {}
            (param, SweepValue::Number(x)) => match param {
                SweepParameter::Heading => p.operating_point.heading = x,
                SweepParameter::Slope => p.terrain.slope = x,
                SweepParameter::Articulation => p.operating_point.steer = Steer::Articulation(x),
                SweepParameter::Radius => p.operating_point.steer = Steer::Radius(x),
                SweepParameter::Curvature => p.operating_point.steer = Steer::Curvature(x),
                SweepParameter::CgHeight => {
                    p.vehicle.front.cg_height = x;
                    p.vehicle.rear.cg_height = x;
                }
                SweepParameter::ContactLength => p.vehicle.track.contact_length = x,
                SweepParameter::Width => p.vehicle.track.width = x,
                SweepParameter::Gauge => p.vehicle.track.gauge = x,
                SweepParameter::Acceleration => p.operating_point.acceleration = x,
                SweepParameter::Speed => p.operating_point.speed = x,
                SweepParameter::Soil => {}
            },
        }
        p
    }
}

fn solve_chunk(problems: &[Problem], opts: &SolveOptions) -> Vec<Result<Solution, ModelError>> {
    let mut warm: Option<WarmStart> = None;
    problems
        .iter()
        .map(|p| {
            let crate::model::Solved {
                solution: sol,
                warm_start: next,
            } = solve_with(p, opts, warm.as_ref())?;
            if next.is_some() {
                warm = next;
            }
            Ok(sol)
        })
        .collect()
}

/// Solves `problems` in order, each warm-started from its predecessor in its chunk of
/// [`CHUNK`]; chunks run in parallel on the rayon pool when `parallel`.
pub fn solve_all(
    problems: &[Problem],
    opts: &SolveOptions,
    parallel: bool,
) -> Vec<Result<Solution, ModelError>> {
    if parallel {
        problems
            .par_chunks(CHUNK)
            .flat_map_iter(|c| solve_chunk(c, opts))
            .collect()
    } else {
        problems
            .chunks(CHUNK)
            .flat_map(|c| solve_chunk(c, opts))
            .collect()
    }
}

/// A sweep of one parameter over `values` from `base`, in order.
pub fn sweep(
    base: &Problem,
    parameter: SweepParameter,
    values: &[SweepValue],
    opts: &SolveOptions,
    parallel: bool,
) -> Vec<Result<Solution, ModelError>> {
    let problems: Vec<Problem> = values.iter().map(|v| parameter.apply(base, *v)).collect();
    solve_all(&problems, opts, parallel)
}
