//! Traversability verdicts for planners (docs/api.md "Traversability"): per cell, whether the
//! steady turn can be held, the binding constraint when it cannot, the margins of model §5.6 and
//! the effort it costs; and batches of cells solved in parallel.

use std::sync::Arc;

use rayon::prelude::*;

use crate::model::error::ModelError;
use crate::model::inputs::{Problem, Steer};
use crate::model::output::{Margins, Solution, Status, Warning};
use crate::model::solver::newton::Termination;
use crate::model::solver::solve::{SolveOptions, WarmStart, solve_with};

/// The answer for one cell: a summary of its [`Solution`] for a planner.
#[derive(Debug, Clone, PartialEq)]
pub struct Verdict {
    /// Status (model §5.6).
    pub status: Status,
    /// `status == Ok`.
    pub feasible: bool,
    /// The binding constraint: `None` when feasible, else the failed status (the first check of
    /// model §5.6 that fired; later ones that also hold are in `warnings`).
    pub limiting_factor: Option<Status>,
    /// Warnings of the solve.
    pub warnings: Vec<Warning>,
    /// Margins to each failure, positive = reserve (model §5.6).
    pub margins: Margins,
    /// Steering pressure needed `p_req`, Pa (absent when no equilibrium was found).
    pub steering_pressure: Option<f64>,
    /// `ΣF_T`, N: + the vehicle must drive, − it must brake.
    pub total_tractive_force: Option<f64>,
    /// `Σ F_T,i v_i`, W.
    pub drive_power: Option<f64>,
    /// Total weight `(m_1 + m_2) g`, N, to normalise forces into a cost.
    pub weight: f64,
    /// When the cold solve did not converge and a neighbouring cell's equilibrium was used as the
    /// starting point: that cell's index in the batch.
    pub warm_start_cell: Option<usize>,
}

impl Verdict {
    /// The verdict of a solved cell of `problem`.
    pub fn of(problem: &Problem, sol: &Solution) -> Verdict {
        let v = &problem.vehicle;
        Verdict {
            status: sol.status,
            feasible: sol.feasible,
            limiting_factor: (!sol.feasible).then_some(sol.status),
            warnings: sol.warnings.clone(),
            margins: sol.margins,
            steering_pressure: sol.vehicle.hydraulics.map(|h| h.pressure),
            total_tractive_force: sol.vehicle.total_tractive_force,
            drive_power: sol.vehicle.drive_power,
            weight: (v.front.mass + v.rear.mass) * crate::model::inputs::GRAVITY,
            warm_start_cell: None,
        }
    }

    /// Traction effort `|ΣF_T| / W` (dimensionless, ≥ 0): the default cost of a feasible cell;
    /// `None` for an infeasible one (lethal).
    pub fn effort(&self) -> Option<f64> {
        if !self.feasible {
            return None;
        }
        self.total_tractive_force.map(|f| f.abs() / self.weight)
    }
}

/// Cells per independent batch chunk. A chunk is the neighbourhood searched for a warm start
/// when a cell does not converge cold; fixed chunks keep the answer independent of threads.
pub const CELL_CHUNK: usize = 256;

/// How many of the nearest converged cells are tried as warm starts for a failed one.
const RESCUE_TRIES: usize = 3;

/// Distance between two cells for choosing a warm start: slope, heading (on the circle) and
/// steer input in degrees-like units, speed and acceleration in m/s and m/s². `None` when they
/// cannot share a start (other steer mode or turn, other vehicle, soil or model).
fn distance(a: &Problem, b: &Problem) -> Option<f64> {
    let (oa, ob) = (&a.operating_point, &b.operating_point);
    if oa.turn != ob.turn
        || a.vehicle != b.vehicle
        || a.terrain.soil != b.terrain.soil
        || a.model != b.model
    {
        return None;
    }
    let steer = match (oa.steer, ob.steer) {
        (Steer::Articulation(x), Steer::Articulation(y)) => (x - y).to_degrees(),
        // Radii compared relatively (10 % ~ 1 unit).
        (Steer::Radius(x), Steer::Radius(y)) => 10.0 * (x / y).ln(),
        // Curvatures the same way, with straight travel as a radius of 1 km.
        (Steer::Curvature(x), Steer::Curvature(y)) => 10.0 * ((x + 1e-3) / (y + 1e-3)).ln(),
        _ => return None,
    };
    let dh = (oa.heading - ob.heading).rem_euclid(std::f64::consts::TAU);
    let dh = dh.min(std::f64::consts::TAU - dh).to_degrees();
    let ds = (a.terrain.slope - b.terrain.slope).to_degrees();
    Some(
        (ds * ds
            + dh * dh
            + steer * steer
            + (oa.speed - ob.speed).powi(2)
            + (oa.acceleration - ob.acceleration).powi(2))
        .sqrt(),
    )
}

/// A cold solve: the answer and, when it converged, its warm start. This is what a single solve
/// gives for the cell, whatever else was asked before (the service caches exactly this).
pub type ColdSolve = crate::model::Solved;

/// Solves the cells of one chunk: each cold, exactly as a single solve (so batch answers equal
/// single answers); a cell that ends `no_convergence` is retried from the equilibria of its
/// nearest converged neighbours in the chunk, and keeps the first answer that is not
/// `no_convergence`. Returns each answer with the index (in `problems`) of the neighbour used.
pub fn solve_cells(
    problems: &[Problem],
    opts: &SolveOptions,
) -> Vec<Result<(Solution, Option<usize>), ModelError>> {
    let cold = cold_solves(problems, vec![None; problems.len()], opts);
    rescue(problems, &cold, opts)
}

/// The cold solve of every cell; a cell whose cold solve is already `known` (from a cache) is
/// taken as given, which changes nothing since cold solves are deterministic.
pub fn cold_solves(
    problems: &[Problem],
    known: Vec<Option<Arc<ColdSolve>>>,
    opts: &SolveOptions,
) -> Vec<Result<Arc<ColdSolve>, ModelError>> {
    problems
        .iter()
        .zip(known)
        .map(|(p, k)| match k {
            Some(c) => Ok(c),
            None => solve_with(p, opts, None).map(Arc::new),
        })
        .collect()
}

/// Each cell's answer from the chunk's cold solves (see [`solve_cells`]): the neighbourhood of
/// a rescue is every cell of the chunk, so the answer depends on the request alone.
pub fn rescue(
    problems: &[Problem],
    cold: &[Result<Arc<ColdSolve>, ModelError>],
    opts: &SolveOptions,
) -> Vec<Result<(Solution, Option<usize>), ModelError>> {
    let mut out = Vec::with_capacity(problems.len());
    for (i, r) in cold.iter().enumerate() {
        let sol = match r {
            Ok(c) => &c.solution,
            Err(e) => {
                out.push(Err(e.clone()));
                continue;
            }
        };
        if sol.status != Status::NoConvergence {
            out.push(Ok((sol.clone(), None)));
            continue;
        }
        let mut near: Vec<(f64, usize, &WarmStart)> = cold
            .iter()
            .enumerate()
            .filter_map(|(j, r)| {
                let c = r.as_ref().ok()?;
                let w = c.warm_start.as_ref()?;
                (j != i && c.solution.solver.termination == Some(Termination::Converged))
                    .then_some(())?;
                Some((distance(&problems[i], &problems[j])?, j, w))
            })
            .collect();
        near.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
        let mut best = (sol.clone(), None);
        for (_, j, w) in near.into_iter().take(RESCUE_TRIES) {
            if let Ok(crate::model::Solved { solution: s, .. }) =
                solve_with(&problems[i], opts, Some(w))
                && s.status != Status::NoConvergence
            {
                best = (s, Some(j));
                break;
            }
        }
        out.push(Ok(best));
    }
    out
}

/// Verdicts of `problems`, in order: fixed chunks of [`CELL_CHUNK`] solved by [`solve_cells`],
/// in parallel on the rayon pool when `parallel` (the answer is the same either way).
pub fn verdicts(
    problems: &[Problem],
    opts: &SolveOptions,
    parallel: bool,
) -> Vec<Result<Verdict, ModelError>> {
    let chunk = |(c, ps): (usize, &[Problem])| {
        solve_cells(ps, opts)
            .into_iter()
            .zip(ps)
            .map(move |(r, p)| {
                r.map(|(s, j)| Verdict {
                    warm_start_cell: j.map(|j| c * CELL_CHUNK + j),
                    ..Verdict::of(p, &s)
                })
            })
            .collect::<Vec<_>>()
    };
    if parallel {
        problems
            .par_chunks(CELL_CHUNK)
            .enumerate()
            .flat_map_iter(chunk)
            .collect()
    } else {
        problems
            .chunks(CELL_CHUNK)
            .enumerate()
            .flat_map(chunk)
            .collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::inputs::Turn;
    use crate::model::presets;

    fn cell(slope: f64, heading: f64, beta: f64) -> Problem {
        presets::reference_problem(slope, heading, beta)
    }

    #[test]
    fn distance_is_circular_in_heading_and_refuses_other_modes() {
        let a = cell(10.0, 355.0, 20.0);
        let b = cell(10.0, 5.0, 20.0);
        assert!((distance(&a, &b).expect("same mode") - 10.0).abs() < 1e-9);
        let mut c = b;
        c.operating_point.steer = Steer::Radius(10.0);
        assert_eq!(distance(&a, &c), None);
        let mut d = b;
        d.operating_point.turn = Turn::Right;
        assert_eq!(distance(&a, &d), None);
    }

    #[test]
    fn batch_equals_single_and_parallel_equals_sequential() {
        let cells: Vec<Problem> = (0..40)
            .map(|k| {
                cell(
                    (k % 8) as f64 * 4.0,
                    (k * 37 % 360) as f64,
                    10.0 + (k % 3) as f64 * 10.0,
                )
            })
            .collect();
        let seq = verdicts(&cells, &SolveOptions::default(), false);
        let par = verdicts(&cells, &SolveOptions::default(), true);
        assert_eq!(seq, par);
        for (p, v) in cells.iter().zip(&seq) {
            let single = crate::model::solve(p).expect("valid");
            assert_eq!(v.as_ref().expect("valid"), &Verdict::of(p, &single));
        }
    }

    #[test]
    fn effort_is_lethal_when_infeasible() {
        let p = cell(40.0, 90.0, 20.0);
        let v = Verdict::of(&p, &crate::model::solve(&p).expect("valid"));
        assert!(!v.feasible);
        assert_eq!(v.effort(), None);
        let p = cell(5.0, 0.0, 20.0);
        let v = Verdict::of(&p, &crate::model::solve(&p).expect("valid"));
        assert!(v.feasible && v.effort().expect("feasible") > 0.0);
    }
}
