//! Cost layer: a heading × slope grid of verdicts for one vehicle, soil, model and
//! steer input, with a scalar cost per cell for costmap planners (lethal = infeasible).

use rayon::prelude::*;

use crate::model::error::ModelError;
use crate::model::inputs::Problem;
use crate::model::planning::sweep::solve_all;
use crate::model::planning::traverse::Verdict;
use crate::model::solver::solve::SolveOptions;

/// What a feasible cell costs.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default)]
pub enum CostKind {
    /// Traction effort `|ΣF_T| / W` (dimensionless): the drive (or braking) force per weight.
    #[default]
    TractionEffort,
    /// Steering pressure ratio `p_req / p_max` (dimensionless, < 1 when feasible).
    SteeringPressure,
}

impl CostKind {
    /// Wire name.
    pub fn name(self) -> &'static str {
        match self {
            CostKind::TractionEffort => "traction_effort",
            CostKind::SteeringPressure => "steering_pressure_ratio",
        }
    }

    /// The cost of a cell of `p`; `None` = lethal (infeasible, or the quantity is missing).
    pub fn of(self, p: &Problem, v: &Verdict) -> Option<f64> {
        if !v.feasible {
            return None;
        }
        match self {
            CostKind::TractionEffort => v.effort(),
            CostKind::SteeringPressure => v
                .steering_pressure
                .map(|x| x / p.vehicle.steering.max_pressure),
        }
    }
}

/// The grid: rows are headings, columns slopes; `cells` is row-major.
#[derive(Debug, Clone, PartialEq)]
pub struct CostGrid {
    /// Row headings θ, rad.
    pub headings: Vec<f64>,
    /// Column slopes α, rad.
    pub slopes: Vec<f64>,
    /// The verdicts, `cells[r * slopes.len() + c]`.
    pub cells: Vec<Verdict>,
    /// Cost per cell (same order), `None` = lethal.
    pub costs: Vec<Option<f64>>,
    /// The cost's definition.
    pub kind: CostKind,
}

/// Solves the grid: each heading row is a slope sweep with warm starts (continuation in slope),
/// rows in parallel when `parallel` (the answer does not depend on it).
pub fn cost_grid(
    base: &Problem,
    headings: &[f64],
    slopes: &[f64],
    kind: CostKind,
    opts: &SolveOptions,
    parallel: bool,
) -> Result<CostGrid, ModelError> {
    let row = |&h: &f64| -> Result<Vec<(Problem, Verdict)>, ModelError> {
        let problems: Vec<Problem> = slopes
            .iter()
            .map(|&a| {
                let mut p = *base;
                p.operating_point.heading = h;
                p.terrain.slope = a;
                p
            })
            .collect();
        solve_all(&problems, opts, false)
            .into_iter()
            .zip(&problems)
            .map(|(r, p)| r.map(|s| (*p, Verdict::of(p, &s))))
            .collect()
    };
    let rows: Vec<Result<Vec<(Problem, Verdict)>, ModelError>> = if parallel {
        headings.par_iter().map(row).collect()
    } else {
        headings.iter().map(row).collect()
    };
    let mut cells = Vec::with_capacity(headings.len() * slopes.len());
    let mut costs = Vec::with_capacity(cells.capacity());
    for r in rows {
        for (p, v) in r? {
            costs.push(kind.of(&p, &v));
            cells.push(v);
        }
    }
    Ok(CostGrid {
        headings: headings.to_vec(),
        slopes: slopes.to_vec(),
        cells,
        costs,
        kind,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::presets;

    #[test]
    fn grid_is_row_major_and_lethal_where_infeasible() {
        let base = presets::reference_problem(0.0, 0.0, 20.0);
        let h: Vec<f64> = [0.0f64, 90.0, 180.0]
            .iter()
            .map(|d| d.to_radians())
            .collect();
        let a: Vec<f64> = [0.0f64, 10.0, 30.0]
            .iter()
            .map(|d| d.to_radians())
            .collect();
        let g = cost_grid(
            &base,
            &h,
            &a,
            CostKind::TractionEffort,
            &SolveOptions::default(),
            true,
        )
        .expect("valid");
        assert_eq!(g.cells.len(), 9);
        for r in 0..3 {
            for c in 0..3 {
                let k = r * 3 + c;
                let mut p = base;
                p.operating_point.heading = h[r];
                p.terrain.slope = a[c];
                let single = crate::model::solve(&p).expect("valid");
                assert_eq!(g.cells[k].status, single.status);
                assert_eq!(g.costs[k].is_none(), !single.feasible);
            }
        }
        // 30° > atan(0.5): slides at every heading.
        assert!((0..3).all(|r| g.costs[r * 3 + 2].is_none()));
    }
}
