//! Chains of neighbouring problems: a route's samples (terrain §5), each a little way on
//! from the one before in slope, heading and curvature.
//!
//! A chain is solved in order in chunks of [`CHAIN`]: the first problem of a chunk cold (what
//! `/v1/solve` answers, bit for bit), each next one from its predecessor's converged state and
//! last Newton matrix ([`solve_chained`]), so that most samples cost one or two evaluations
//! instead of a cold cascade. A chained answer is the same equilibrium to the solver's
//! tolerance (`‖r‖∞ ≤ 1e-9`, residuals scaled by `m g`), not the same bits; it depends only on
//! the chunk it is in, never on the thread count or on what was asked before.

use crate::model::error::ModelError;
use crate::model::inputs::Problem;
use crate::model::output::Solution;
use crate::model::solver::solve::{ChainStart, SolveOptions, solve_chained};

/// Problems per chunk: each chunk starts cold, and chunks are independent (they are the unit
/// of parallel work).
pub const CHAIN: usize = 128;

/// Solves one chunk in order, each problem from the linear extrapolation of its two
/// predecessors' states (the inputs change smoothly along a route). A problem equal to its
/// predecessor gets the predecessor's answer. Stops after a cancellation.
pub fn solve_chunk(problems: &[Problem], opts: &SolveOptions) -> Vec<Result<Solution, ModelError>> {
    let mut prev: Option<ChainStart> = None;
    let mut before: Option<ChainStart> = None;
    let mut out: Vec<Result<Solution, ModelError>> = Vec::with_capacity(problems.len());
    for (i, p) in problems.iter().enumerate() {
        if i > 0 && problems[i - 1] == *p {
            let again = out[i - 1].clone();
            out.push(again);
            continue;
        }
        let start = match (&prev, &before) {
            (Some(a), Some(b)) => Some(a.extrapolated(b)),
            _ => prev,
        };
        match solve_chained(p, opts, start.as_ref()) {
            Ok((sol, next)) => {
                // A sample without a converged state (tipped, sliding) leaves the last one.
                if next.is_some() {
                    before = prev;
                    prev = next;
                } else {
                    before = None;
                }
                out.push(Ok(sol));
            }
            Err(e) => {
                let stop = matches!(e, ModelError::Cancelled);
                out.push(Err(e));
                if stop {
                    break;
                }
            }
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::inputs::{ShearLaw, Steer, Turn};
    use crate::model::presets;
    use crate::model::solver::solve::solve;

    /// A wide S-bend on a slope: slope, heading and curvature change a little per sample.
    fn bend(n: usize) -> Vec<Problem> {
        let base = presets::reference_problem(10.0, 0.0, 0.0);
        (0..n)
            .map(|k| {
                let t = k as f64 / n as f64;
                let mut p = base;
                p.model = presets::model("physical").expect("preset");
                p.model.shear_law = ShearLaw::Fjh;
                p.terrain.soil = presets::soil("dry_sand").expect("preset");
                p.operating_point.speed = 3.0;
                p.terrain.slope = (8.0 + 6.0 * (3.0 * t).sin()).to_radians();
                p.operating_point.heading = (40.0 + 90.0 * t).to_radians();
                let kappa = 0.004 * (5.0 * t).sin();
                p.operating_point.steer = Steer::Curvature(kappa.abs());
                p.operating_point.turn = if kappa < 0.0 { Turn::Right } else { Turn::Left };
                p
            })
            .collect()
    }

    /// Chained answers are the cold answers to the solver's tolerance (status, forces and the
    /// steering pressure), and the first of the chunk is the cold answer bit for bit.
    #[test]
    fn chained_answers_are_the_cold_ones() {
        let problems = bend(40);
        let opts = SolveOptions::default();
        let chained = solve_chunk(&problems, &opts);
        assert_eq!(chained.len(), problems.len());
        for (i, (p, c)) in problems.iter().zip(&chained).enumerate() {
            let c = c.as_ref().expect("valid problem");
            let cold = solve(p).expect("valid problem");
            if i == 0 {
                assert_eq!(*c, cold);
            }
            assert_eq!(c.status, cold.status, "sample {i}");
            let w = p.vehicle.front.mass + p.vehicle.rear.mass;
            let scale = w * crate::model::inputs::GRAVITY;
            for (a, b) in c.tracks.iter().zip(&cold.tracks) {
                let (a, b) = (a.forces.expect("solved"), b.forces.expect("solved"));
                assert!(
                    (a.lateral_force - b.lateral_force).abs() < 1e-6 * scale,
                    "{i}"
                );
                assert!(
                    (a.tractive_force - b.tractive_force).abs() < 1e-6 * scale,
                    "{i}"
                );
            }
            let pressure = |s: &Solution| s.vehicle.hydraulics.expect("solved").pressure;
            let (a, b) = (pressure(c), pressure(&cold));
            assert!((a - b).abs() <= 1e-6 * b.abs().max(1.0), "{i}: {a} vs {b}");
        }
    }

    /// The chain earns its keep: far fewer evaluations than cold solves of the same samples.
    #[test]
    fn chained_solves_take_fewer_evaluations() {
        let problems = bend(40);
        let opts = SolveOptions::default();
        let chained: usize = solve_chunk(&problems, &opts)
            .iter()
            .map(|s| s.as_ref().unwrap().solver.evaluations)
            .sum();
        let cold: usize = problems
            .iter()
            .map(|p| solve(p).unwrap().solver.evaluations)
            .sum();
        assert!(3 * chained < cold, "chained {chained} vs cold {cold}");
    }

    /// Equal neighbours get equal answers; a cancelled chain stops.
    #[test]
    fn repeats_are_copied() {
        let mut problems = bend(3);
        problems.insert(1, problems[0]);
        let out = solve_chunk(&problems, &SolveOptions::default());
        assert_eq!(out.len(), 4);
        assert_eq!(out[0].as_ref().unwrap(), out[1].as_ref().unwrap());
        let cancel = crate::model::solver::cancel::Cancel::new();
        cancel.cancel();
        let opts = SolveOptions {
            cancel: Some(cancel),
            ..SolveOptions::default()
        };
        let out = solve_chunk(&bend(5), &opts);
        assert_eq!(out.len(), 1);
        assert_eq!(out[0], Err(ModelError::Cancelled));
    }
}
