//! One steady slope-steering solve: pre-checks, Newton with continuation, classification
//! (model §5.5–5.6) and the outputs of model §6. The classification and the answer's
//! outputs are in `classify`.

use super::classify::*;
pub use super::classify::{RUNAWAY_DRIFT, SLIDE_RADIUS_FACTOR};
use crate::model::error::ModelError;
use crate::model::inputs::{Closure, Problem, ShearLaw, Steer, Turn};
use crate::model::output::*;
use crate::model::physics::friction::quadrature::Resolution;
use crate::model::solver::equilibrium::{EquilibriumSystem, Eval, Mode};
use crate::model::solver::newton::{self, Matrix, NewtonConfig, Report, Termination, Vector};

/// Solver options beyond the problem itself.
#[derive(Debug, Clone, PartialEq)]
pub struct SolveOptions {
    /// Newton settings.
    pub newton: NewtonConfig,
    /// Use Gauss–Legendre quadrature for the Coulomb law too (the reference path).
    pub quadrature: Option<Resolution>,
    /// Allow continuation in slope and articulation when the direct solve fails (model §5.5(4)).
    pub continuation: bool,
    /// Stop early (an `Err(ModelError::Cancelled)`) once this is cancelled.
    pub cancel: Option<crate::model::solver::cancel::Cancel>,
}

impl SolveOptions {
    /// True once the caller cancelled.
    pub fn cancelled(&self) -> bool {
        self.cancel.as_ref().is_some_and(|c| c.is_cancelled())
    }
}

impl Default for SolveOptions {
    fn default() -> Self {
        Self {
            newton: NewtonConfig::default(),
            quadrature: None,
            continuation: true,
            cancel: None,
        }
    }
}

/// A converged state to start a neighbouring solve from (sweeps, continuation).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct WarmStart {
    u: Vector,
    layout: (usize, u8, bool, bool),
}

impl WarmStart {
    /// The converged unknowns, in [`EquilibriumSystem`]'s layout for the same problem.
    pub fn unknowns(&self) -> &Vector {
        &self.u
    }
}

/// What a warm start must share with the system it starts: the unknowns' meaning.
fn layout(s: &EquilibriumSystem) -> (usize, u8, bool, bool) {
    (
        s.dim,
        match s.mode {
            Mode::Articulation(_) => 0,
            Mode::Radius(_) => 1,
            Mode::Curvature(_) => 2,
        },
        matches!(s.problem.model.closure, Closure::Slip),
        s.eliminate,
    )
}

/// Solves one question with default options.
pub fn solve(p: &Problem) -> Result<Solution, ModelError> {
    solve_with(p, &SolveOptions::default(), None).map(|s| s.solution)
}

/// A solve's answer and, when it converged, the state a neighbouring solve can start from.
#[derive(Debug, Clone)]
pub struct Solved {
    /// The answer.
    pub solution: Solution,
    /// The converged equilibrium as a warm start; `None` when the solve did not converge.
    pub warm_start: Option<WarmStart>,
}

/// Solves one question; `warm` (from a neighbouring solve) replaces the kinematic guess.
/// Returns the answer and, when it converged, a warm start for the next neighbour.
///
/// Order (model §5.6): the checks that need no solve (tips at the kinematic guess, the steer
/// angle, `tan α ≥ μ1`), then the Newton cascade (`equilibrium_search`), then the
/// classification of its outcome (`classify_converged` / `classify_failed`).
pub fn solve_with(
    p: &Problem,
    opts: &SolveOptions,
    warm: Option<&WarmStart>,
) -> Result<Solved, ModelError> {
    let (solution, next) = solve_seeded(p, opts, warm.map(|w| (w, None)))?;
    Ok(Solved {
        solution,
        warm_start: next.map(|c| c.warm),
    })
}

/// A warm start with the last Newton matrix of the solve it came from: a chain of neighbouring
/// solves (a route's samples) starts each Newton from both, so that a step costs one
/// evaluation from the first iteration on.
#[derive(Debug, Clone, Copy)]
pub struct ChainStart {
    /// The converged state.
    pub warm: WarmStart,
    /// The last Newton matrix of its solve, when it had one.
    jacobian: Option<Matrix>,
}

impl ChainStart {
    /// The linear extrapolation `2 self − before` of two successive states of a chain (a
    /// predictor for the next one when inputs change smoothly); `self` when their unknowns
    /// differ in meaning.
    pub fn extrapolated(&self, before: &ChainStart) -> ChainStart {
        if self.warm.layout != before.warm.layout {
            return *self;
        }
        let mut next = *self;
        for (u, b) in next.warm.u.iter_mut().zip(before.warm.u) {
            *u = 2.0 * *u - b;
        }
        next
    }
}

/// [`solve_with`] from a neighbour's [`ChainStart`] (its state and Newton matrix); returns the
/// chain start for the next one. Without `prev` this is the cold solve, bit for bit.
pub fn solve_chained(
    p: &Problem,
    opts: &SolveOptions,
    prev: Option<&ChainStart>,
) -> Result<(Solution, Option<ChainStart>), ModelError> {
    solve_seeded(p, opts, prev.map(|c| (&c.warm, c.jacobian.as_ref())))
}

fn solve_seeded(
    p: &Problem,
    opts: &SolveOptions,
    warm: Option<(&WarmStart, Option<&Matrix>)>,
) -> Result<(Solution, Option<ChainStart>), ModelError> {
    p.validate()?;
    if opts.cancelled() {
        return Err(ModelError::Cancelled);
    }
    let system = equilibrium_system(p, opts);
    if let Some(sol) = pre_check(&system) {
        return Ok((sol, None));
    }
    let seed = warm.and_then(|(w, j)| j.filter(|_| w.layout == layout(&system)));
    let mut search = equilibrium_search(&system, p, opts, warm.map(|(w, _)| w), seed);
    if !search.converged()
        && opts.continuation
        && matches!(system.mode, Mode::Curvature(k) if k == 0.0)
    {
        mirror_fallback(&system, p, opts, &mut search);
    }
    if opts.cancelled() {
        // The search may have been cut short: what it found is no answer.
        return Err(ModelError::Cancelled);
    }
    let mut info = SolverInfo {
        iterations: search.iterations,
        evaluations: search.evaluations,
        residual_inf: search
            .report
            .residual_inf
            .is_finite()
            .then_some(search.report.residual_inf),
        balance_check: None,
        termination: Some(search.report.termination),
        continuation_stages: search.stages,
        continuation_slope: None,
    };
    let ev = (search.report.termination == Termination::Converged)
        .then(|| system.evaluate(&search.report.u).ok())
        .flatten();
    let Some(ev) = ev else {
        let (status, pre) = classify_failed(&system, &search);
        info.continuation_slope = search.fold;
        // A tip comes first; the input's steer-angle rule, when it also holds, is a warning.
        let warnings = if matches!(status, Status::TipLateral | Status::TipPitch)
            && steer_limit_from_input(&system)
        {
            vec![Warning::Also(Status::SteerAngleLimit)]
        } else {
            Vec::new()
        };
        return Ok((build(&system, status, warnings, None, &pre, info), None));
    };
    let (ev, u, second_root) = match second_root(&system, p, opts, &ev, &mut info) {
        Some((other, u_other)) if max_drift(&other) < max_drift(&ev) => (other, u_other, true),
        Some(_) => (ev, search.report.u, true),
        None => (ev, search.report.u, false),
    };
    let balance = system.balance_check(&ev);
    info.balance_check = Some(balance);
    let (status, mut warnings) = classify_converged(&system, &ev, balance);
    if second_root {
        warnings.push(Warning::MultipleRoots);
    }
    if wedge_held(&system, &ev) {
        warnings.push(Warning::WedgeHeld);
    }
    let pre = PreLoads::from_eval(&ev);
    let sol = build(&system, status, warnings, Some(&ev), &pre, info);
    Ok((
        sol,
        Some(ChainStart {
            warm: WarmStart {
                u,
                layout: layout(&system),
            },
            jacobian: search.jacobian,
        }),
    ))
}

/// A near-straight turn's start (curvature mode, `κ > 0`, unknowns β and `δ_1` first) from
/// straight travel's equilibrium `u` of `straight`: its unknowns, but where a unit's wedge
/// holds it there ([`wedge_held`]), that unit turns about an IC on its track, so its drift
/// `κ D` is nearly zero rather than the straight answer's drift inside the blend (which, over
/// `κ`, would put the IC far off the track): β from the drifts and the kinematic part
/// `κ (l1 + l2)` (small angles).
fn near_straight_start(
    system: &EquilibriumSystem,
    straight: &EquilibriumSystem,
    u: &Vector,
) -> Vector {
    let mut out = *u;
    let (Mode::Curvature(k), Ok(ev)) = (system.mode, straight.evaluate(u)) else {
        return out;
    };
    let held = |j: usize| {
        let m = &straight.units[j];
        m.bulldozing && !m.soil.rigid && ev.cfg.drift(j).abs() < 2.0 * m.wedge_blend
    };
    if held(0) || held(1) {
        let drift = |j: usize| if held(j) { 0.0 } else { ev.cfg.drift(j) };
        let (l1, l2) = system.arms();
        out[0] = drift(0) - drift(1) + k * (l1 + l2);
        out[1] = drift(0);
    }
    out
}

/// Mode B's unknowns (`β`, `Y_1`, `λ_i` or the slip, `J`, `M_J`) of the turn whose curvature-mode
/// unknowns (`β`, `δ_1`, `ν_i` or the slip, `J`, `M_J`) at `κ = 1/R` are `u`: `Y_1 = R sin δ_1`
/// (the front velocity per unit speed is `(κ Y_1, κ √(R² − Y_1²))` in mode B, `(sin δ_1, cos δ_1)`
/// in curvature mode) and `λ = ν R` (curvature mode's unknowns are `ν − 1`).
fn radius_unknowns(system: &EquilibriumSystem, u: &Vector) -> Vector {
    let Mode::Radius(r) = system.mode else {
        return *u;
    };
    let mut out = *u;
    out[1] = r * u[1].sin();
    if system.problem.model.closure != Closure::Slip {
        for j in 2..2 + system.closure_params {
            // Curvature mode's unknowns are `ν_i − 1`.
            out[j] = (1.0 + u[j]) * r;
        }
    }
    out
}

/// Straight travel with a unit that its wedge holds without sliding: the wedge on (not
/// rigid), `κ = 0`, and the unit's drift inside the side's blend (twice
/// [`track::STRAIGHT_WEDGE_BLEND`]): the rigid-plastic answer is then one of a set (see
/// `STRAIGHT_WEDGE_BLEND`), and turns however wide carry the wedge's full resisting moment.
fn wedge_held(system: &EquilibriumSystem, ev: &Eval) -> bool {
    matches!(system.mode, Mode::Curvature(k) if k == 0.0)
        && (0..2).any(|k| {
            let u = &system.units[k];
            u.bulldozing && !u.soil.rigid && ev.cfg.drift(k).abs() < 2.0 * u.wedge_blend
        })
}

/// Side slip beyond which a converged answer is checked against the branch that continuation
/// follows from level ground (model §5.6, two roots), rad \[D\]: the reference vehicle's
/// sliding answers stay below it, while a second root far out on the slip (one census input had
/// equilibria at 14° and 81°) lies above.
pub const SECOND_ROOT_PROBE_DRIFT: f64 = 0.5;

/// `max_k |δ_k|` of an evaluation, rad.
fn max_drift(ev: &Eval) -> f64 {
    (0..2).map(|k| ev.cfg.drift(k).abs()).fold(0.0, f64::max)
}

/// Two roots (model §5.6): when the converged answer `ev` slides sideways by more than
/// [`SECOND_ROOT_PROBE_DRIFT`], follows the branch from level ground and the kinematic start
/// (the slope continuation) to the target and returns its equilibrium when that is a different
/// one (its drift differs by more than 1e-6 rad). The caller keeps the root with the smaller
/// `max_k |δ_k|` and warns `multiple_roots`. Counted in `info`.
fn second_root(
    system: &EquilibriumSystem,
    p: &Problem,
    opts: &SolveOptions,
    ev: &Eval,
    info: &mut SolverInfo,
) -> Option<(Eval, Vector)> {
    if !opts.continuation || max_drift(ev) <= SECOND_ROOT_PROBE_DRIFT || opts.cancelled() {
        return None;
    }
    let c = continuation(p, opts);
    info.iterations += c.iterations;
    info.evaluations += c.evaluations;
    info.continuation_stages += c.stages;
    let u = c.reached_target?;
    let r = newton::solve(system, &u, &opts.newton);
    info.iterations += r.iterations;
    info.evaluations += r.evaluations;
    if r.termination != Termination::Converged {
        return None;
    }
    let other = system.evaluate(&r.u).ok()?;
    let distinct = (0..2).any(|k| (other.cfg.drift(k) - ev.cfg.drift(k)).abs() > 1e-6);
    distinct.then_some((other, r.u))
}

fn equilibrium_system(p: &Problem, opts: &SolveOptions) -> EquilibriumSystem {
    let mut s = EquilibriumSystem::new(p);
    if opts.quadrature.is_some() {
        for u in &mut s.units {
            u.quadrature = opts.quadrature;
        }
    }
    s
}

/// Below this curvature (1/m) a Janosi–Hanamoto turn starts from the straight-travel answer
/// (closed form) rather than the Coulomb one, which is far from it on wide turns.
const NEAR_STRAIGHT_CURVATURE: f64 = 1e-2;

/// Quadrature of the coarse model that gives the Janosi–Hanamoto chord its Jacobian: 16 points
/// along each track and 2 across each sub-interval (1/12 of the reference's work).
pub const COARSE_QUADRATURE: Resolution = Resolution {
    y_points: 16,
    x_points: 2,
};

/// `system` with the shear integrals on [`COARSE_QUADRATURE`] (unless it is coarser already).
fn coarse_system(system: &EquilibriumSystem) -> EquilibriumSystem {
    let mut c = system.clone();
    for u in &mut c.units {
        let res = u.quadrature.unwrap_or(Resolution::REFERENCE);
        u.quadrature = Some(Resolution {
            y_points: res.y_points.min(COARSE_QUADRATURE.y_points),
            x_points: res.x_points.min(COARSE_QUADRATURE.x_points),
        });
    }
    c
}

/// Whether the loads do not depend on the unknowns: both units' load states are fixed (no
/// acceleration, centripetal or joint load transfer, and a rear heading that does not turn
/// with an unknown β). Only then are the loads at the kinematic guess the answer's loads.
fn loads_known(system: &EquilibriumSystem) -> bool {
    system.fixed.iter().all(Option::is_some)
}

/// The checks of model §5.6 that come before any solve, where they can be decided there: tips
/// and the steer angle ([`steer_limit_from_input`]) when the loads are known before the solve
/// ([`loads_known`]), and `tan α ≥ μ1`. Returns the answer when one fires. Loads that move
/// with the unknowns are judged where the solve ends (model §5.6: at the converged solution, or
/// the last iterate when it fails), never at the starting guess while a solve could move them:
/// such a question goes to the solve, unless the friction gate shuts it. Past the gate no
/// equilibrium exists and no solve runs, so the kinematic guess is the last (and only) iterate,
/// and a tip there is the answer as on any failed solve.
fn pre_check(system: &EquilibriumSystem) -> Option<Solution> {
    let soil = &system.problem.terrain.soil;
    let gate = system.problem.terrain.slope.tan() >= soil.track_friction;
    if !loads_known(system) && !gate {
        return None;
    }
    let pre = PreLoads::at(system, &system.kinematic_state());
    let mut status = pre.tip_status();
    let mut warnings = Vec::new();
    if steer_limit_from_input(system) {
        match status {
            None => status = Some(Status::SteerAngleLimit),
            Some(_) => warnings.push(Warning::Also(Status::SteerAngleLimit)),
        }
    }
    if gate {
        match status {
            None => status = Some(Status::Slide),
            Some(_) => warnings.push(Warning::Also(Status::Slide)),
        }
    }
    let info = SolverInfo {
        iterations: 0,
        evaluations: 0,
        residual_inf: None,
        balance_check: None,
        termination: None,
        continuation_stages: 0,
        continuation_slope: None,
    };
    status.map(|st| build(system, st, warnings, None, &pre, info))
}

/// Newton on the target problem (model §5.5): from the warm start, then the kinematic guess,
/// then continuation in slope from an anchor that solves cold; Janosi–Hanamoto laws start from
/// the Coulomb answer and a chord iteration first.
fn equilibrium_search(
    system: &EquilibriumSystem,
    p: &Problem,
    opts: &SolveOptions,
    warm: Option<&WarmStart>,
    seed: Option<&Matrix>,
) -> Search {
    let u0 = system.initial_guess();
    let mut start = match warm {
        Some(w) if w.layout == layout(system) => w.u,
        _ => u0,
    };
    let janosi = p.model.shear_law != ShearLaw::Coulomb;
    // Quadrature-based evaluations are expensive: keep a Jacobian while it contracts.
    let opts = &SolveOptions {
        newton: NewtonConfig {
            reuse_jacobian: janosi || opts.quadrature.is_some(),
            ..opts.newton
        },
        ..opts.clone()
    };
    let mut search = Search {
        report: Report {
            u: u0,
            r: [f64::INFINITY; newton::MAX_DIM],
            residual_inf: f64::INFINITY,
            iterations: 0,
            evaluations: 0,
            termination: Termination::InvalidStart,
            last_failure: None,
        },
        fold: None,
        branch_end: None,
        iterations: 0,
        evaluations: 0,
        stages: 0,
        jacobian: None,
    };
    // Janosi–Hanamoto laws approach Coulomb as the shear displacement grows: start from the
    // Coulomb answer (closed form, cheap), then iterate on the Coulomb Jacobian (a chord step
    // costs one quadrature); plain Newton takes over when the chord does not converge.
    // (Not on straight travel: there the COULOMB problem has no unique answer.)
    let straight = matches!(system.mode, Mode::Curvature(k) if k == 0.0);
    let near_straight =
        matches!(system.mode, Mode::Curvature(k) if k > 0.0 && k < NEAR_STRAIGHT_CURVATURE);
    // A wide mode-B turn starts from the same turn in curvature mode (its own near-straight
    // start from straight travel), whose drift and belt speeds per unit speed stay finite as
    // the radius grows, where mode B's IC offset and `λ` grow with it (the chord from the
    // Coulomb answer took 4× the evaluations of R = 100 m at 10 km). Only from a twin that
    // does not crab (`max |δ_k|` within [`SECOND_ROOT_PROBE_DRIFT`]): a crabbing one may lead
    // to another of two roots than the Coulomb start's.
    let twin_radius = match system.mode {
        Mode::Radius(r) if warm.is_none() && 1.0 / r < NEAR_STRAIGHT_CURVATURE => Some(r),
        _ => None,
    };
    let twin_start = twin_radius.and_then(|r| {
        let mut q = system.problem;
        q.operating_point.steer = Steer::Curvature(1.0 / r);
        // `system.problem` is already the canonical left turn (its vehicle mirrored for a right
        // turn, model §2.6): a twin that still said `Right` would be mirrored back and solve
        // the other vehicle.
        q.operating_point.turn = Turn::Left;
        let twin = equilibrium_system(&q, opts);
        let twin_opts = SolveOptions {
            continuation: false,
            ..opts.clone()
        };
        let found = equilibrium_search(&twin, &q, &twin_opts, None, None);
        search.iterations += found.iterations;
        search.evaluations += found.evaluations;
        let ev = found
            .converged()
            .then(|| twin.evaluate(&found.report.u).ok())
            .flatten()?;
        (max_drift(&ev) <= SECOND_ROOT_PROBE_DRIFT)
            .then(|| radius_unknowns(system, &found.report.u))
    });
    if let Some(u) = twin_start {
        start = u;
    } else if let Some(u) = (warm.is_none() && !janosi)
        .then(|| {
            let (u, evaluations) = system.prescribed_balanced_start();
            search.evaluations += evaluations;
            u
        })
        .flatten()
    {
        // PRESCRIBED under COULOMB: the belts where the vehicle's forces balance lengthwise.
        start = u;
    } else if warm.is_none() && janosi && near_straight {
        let mut q = system.problem;
        q.operating_point.steer = Steer::Curvature(0.0);
        let s = EquilibriumSystem::new(&q);
        let r = newton::solve(&s, &s.initial_guess(), &opts.newton);
        search.iterations += r.iterations;
        search.evaluations += r.evaluations;
        if r.termination == Termination::Converged {
            start = near_straight_start(system, &s, &r.u);
        }
    } else if warm.is_none() && janosi && !straight {
        let mut q = *p;
        q.model.shear_law = ShearLaw::Coulomb;
        let r = newton::solve(&EquilibriumSystem::new(&q), &u0, &opts.newton);
        search.iterations += r.iterations;
        search.evaluations += r.evaluations;
        if r.termination == Termination::Converged {
            start = r.u;
        }
    }
    // The Coulomb-Jacobian chord of the Janosi–Hanamoto laws (not built for COULOMB solves,
    // which are the hot path of single requests).
    let chord = janosi.then(|| {
        let mut c = system.clone();
        c.approximate_jacobian = true;
        c
    });
    if janosi && !straight && !chord.as_ref().is_some_and(|c| c.analytic_jacobian()) {
        // No closed-form Jacobian to iterate on (curvature and radius modes, loads that move
        // with the unknowns): solve the same integrals on a coarse quadrature first (cheap, and
        // close to the answer), then iterate on the reference quadrature with the coarse
        // system's Jacobian (one reference evaluation per step). A chained solve starts on the
        // reference quadrature with its neighbour's matrix.
        let coarse = coarse_system(system);
        let from = if seed.is_some() {
            start
        } else {
            let rc = newton::solve(&coarse, &start, &opts.newton);
            search.iterations += rc.iterations;
            search.evaluations += rc.evaluations;
            if rc.termination == Termination::Converged {
                rc.u
            } else {
                start
            }
        };
        let sys = newton::Chord::new(system, &coarse, opts.newton.fd_step);
        let (r, jac) = newton::solve_seeded(&sys, &from, seed, &opts.newton);
        search.evaluations += sys.coarse_evaluations.get();
        search.offer_with(system, r, jac);
    } else if let Some(chord) = &chord {
        let (r, jac) = newton::solve_seeded(chord, &start, seed, &opts.newton);
        search.offer_with(system, r, jac);
    } else {
        let (r, jac) = newton::solve_seeded(system, &start, seed, &opts.newton);
        search.offer_with(system, r, jac);
    }
    if !search.converged()
        && (system.rear_loads_turn_with_beta() && system.analytic_jacobian()
            || system.straight_with_joint_loads())
    {
        // Straight travel under the exact azimuth iterates on the closed form with its β
        // column's load part kept (an approximate Jacobian), and with joint load transfer on
        // the closed form's slip columns beside differenced load columns: both take other
        // paths than the finite differences that solved these before them. Where they fail,
        // the differences get their turn from the same start. (The same hybrid on turns
        // changed census answers twice, see `EquilibriumSystem::analytic_jacobian`; turns no
        // longer take it.)
        let mut fd = system.clone();
        fd.differenced_jacobian = true;
        let (r, jac) = newton::solve_seeded(&fd, &start, seed, &opts.newton);
        search.offer_with(system, r, jac);
    }
    if !janosi && !search.converged() && warm.is_none() {
        // PRESCRIBED under COULOMB: each track in turn at its no-skid speed, the others
        // sliding by the fraction of the speed that the ratios fix (`prescribed_starts`).
        for u in system.prescribed_starts().iter() {
            if search.converged() {
                break;
            }
            if *u == start {
                continue;
            }
            let (r, jac) = newton::solve_seeded(system, u, None, &opts.newton);
            search.offer_with(system, r, jac);
        }
    }
    if janosi && !search.converged() {
        // Plain Newton on the target, from the approximate iteration's last point.
        let from = if system.evaluate(&search.report.u).is_ok() {
            search.report.u
        } else {
            start
        };
        search.offer(system, newton::solve(system, &from, &opts.newton));
    }
    if !search.converged() && system.units.iter().any(|u| u.bulldozing && !u.soil.rigid) {
        blend_homotopy(system, opts, &start, &mut search);
    }

    if !search.converged() && warm.is_some() {
        // A warm start that fails must leave the point no worse off than a cold solve: run the
        // whole cold cascade (with the Coulomb start of the Janosi–Hanamoto laws).
        let cold = equilibrium_search(system, p, opts, None, None);
        search.iterations += cold.iterations;
        search.evaluations += cold.evaluations;
        search.stages += cold.stages;
        search.fold = cold.fold;
        search.branch_end = cold.branch_end;
        search.keep_if_better(system, cold.report);
        return search;
    }
    if !search.converged() && opts.continuation {
        let c = continuation(p, opts);
        search.iterations += c.iterations;
        search.evaluations += c.evaluations;
        search.stages = c.stages;
        if let Some(u) = c.reached_target {
            // Finish on the target problem itself.
            search.offer(system, newton::solve(system, &u, &opts.newton));
        } else if let Some((alpha, u)) = c.branch_end {
            search.fold = Some(alpha);
            search.branch_end = Some(u);
        }
    }
    let op = &p.operating_point;
    if !search.converged() && opts.continuation && (op.speed != 0.0 || op.acceleration != 0.0) {
        let c = motion_continuation(p, opts);
        search.iterations += c.iterations;
        search.evaluations += c.evaluations;
        search.stages += c.stages;
        if let Some(u) = c.reached_target {
            search.offer(system, newton::solve(system, &u, &opts.newton));
            if search.converged() {
                // The branch from rest reaches the target: no fold on it.
                search.fold = None;
                search.branch_end = None;
            }
        }
    }
    search
}

/// Drift blends of the wedge's side that [`blend_homotopy`] solves on, widest first, rad.
const HOMOTOPY_BLENDS: [f64; 4] = [1e-5, 1e-6, 1e-7, 1e-8];

/// The wedge's side is a step in the sliding direction (model §4.5), blended over a band of
/// [`track::WEDGE_BAND`] plus [`track::WEDGE_DRIFT_BLEND`] in the drift: where an equilibrium
/// lies on that steep step (a wedge that holds its unit almost without sliding), Newton may not
/// find it. Solve on wider blends first and narrow them back to the model's, each solve
/// starting from the last ([`HOMOTOPY_BLENDS`]); the answer is Newton's on the model itself
/// from there. Counted in `search`.
fn blend_homotopy(
    system: &EquilibriumSystem,
    opts: &SolveOptions,
    start: &Vector,
    search: &mut Search,
) {
    let mut u = *start;
    for blend in HOMOTOPY_BLENDS {
        if opts.cancelled() {
            return;
        }
        let mut wide = system.clone();
        for unit in &mut wide.units {
            unit.wedge_blend = blend;
        }
        let r = newton::solve(&wide, &u, &opts.newton);
        search.iterations += r.iterations;
        search.evaluations += r.evaluations;
        if r.termination != Termination::Converged {
            return;
        }
        u = r.u;
    }
    search.offer(system, newton::solve(system, &u, &opts.newton));
}

/// Straight travel's last resort (terrain §1). The mirror image of the question (heading
/// `−θ`, the vehicle mirrored: [`mirrored_straight`]) is the same physics, but Newton and the
/// continuation take other paths on it, and one can find the equilibrium that the other misses
/// (seen: a side slope under DIFF with joint load transfer converged at θ = 269.4° after seven
/// continuation stages and stalled at θ = 90.6°). The mirror image's equilibrium, mirrored
/// back ([`mirror_unknowns`]), starts Newton on this question; so a question and its mirror
/// image find an equilibrium alike.
fn mirror_fallback(
    system: &EquilibriumSystem,
    p: &Problem,
    opts: &SolveOptions,
    search: &mut Search,
) {
    let q = mirrored_straight(p);
    if q == *p || opts.cancelled() {
        return;
    }
    let image = equilibrium_system(&q, opts);
    let found = equilibrium_search(&image, &q, opts, None, None);
    search.iterations += found.iterations;
    search.evaluations += found.evaluations;
    search.stages += found.stages;
    if !found.converged() {
        return;
    }
    let u = mirror_unknowns(&image, &found.report.u);
    search.offer(system, newton::solve(system, &u, &opts.newton));
    if search.converged() {
        search.fold = None;
        search.branch_end = None;
    }
}

/// The mirror image of a straight-travel question in the fall line: heading `−θ`, the vehicle
/// [`Vehicle::mirrored`](crate::model::Vehicle::mirrored), and PRESCRIBED ratios re-based on the other front track (`v_i = ρ_i
/// v_1` with the tracks swapped in pairs: `ρ' = (1/ρ_2, ρ_4/ρ_2, ρ_3/ρ_2)`).
fn mirrored_straight(p: &Problem) -> Problem {
    let mut q = *p;
    q.operating_point.heading = -p.operating_point.heading;
    q.vehicle = p.vehicle.mirrored();
    if let Closure::Prescribed([r2, r3, r4]) = p.model.closure {
        q.model.closure = Closure::Prescribed([1.0 / r2, r4 / r2, r3 / r2]);
    }
    q
}

/// A state of the mirror image's system (`image`, straight travel) as the unknowns of the
/// question it mirrors: articulation, drift, lateral joint force and joint moment change sign;
/// belt speeds (as `ν − 1`) swap in pairs (DIFF's `(ν_1, ν_2, ν_3)` becomes `(ν_2, ν_1, ν_4)` with
/// `ν_4 = ν_1 + ν_2 − ν_3`; PRESCRIBED's `ν_1` is the image's `ν_2 = ρ'_2 ν'_1`); the common
/// belt speed (LOCK) and the common slip (SLIP) stay.
fn mirror_unknowns(image: &EquilibriumSystem, u: &Vector) -> Vector {
    let mut m = *u;
    m[0] = -u[0];
    m[1] = -u[1];
    match image.problem.model.closure {
        Closure::Lock | Closure::Slip => {}
        Closure::Diff => {
            m[2] = u[3];
            m[3] = u[2];
            m[4] = u[2] + u[3] - u[4];
        }
        // Curvature mode's unknown is `ν_1 − 1`: `ν'_1 − 1 = ρ_2 (ν_1 − 1) + (ρ_2 − 1)`.
        Closure::Prescribed(rho) => m[2] = rho[0] * u[2] + (rho[0] - 1.0),
    }
    if !image.eliminate {
        let j0 = 2 + image.closure_params;
        m[j0] = -u[j0];
        m[j0 + 2] = -u[j0 + 2];
    }
    m
}

/// Continuation in the motion (model §5.5(4) extended): the centripetal and inertial loads grow
/// with `v²` and `a`, so solve the turn at rest on the target slope first, then scale speed and
/// acceleration up to the target, halving a step that fails. Bounded at 24 stages.
fn motion_continuation(p: &Problem, opts: &SolveOptions) -> Continued {
    const MAX_STAGES: usize = 24;
    let mut c = Continued::default();
    let at = |f: f64| {
        let mut q = *p;
        q.operating_point.speed *= f;
        q.operating_point.acceleration *= f;
        equilibrium_system(&q, opts)
    };
    let rest = at(0.0);
    let r = newton::solve(&rest, &rest.initial_guess(), &opts.newton);
    c.stages += 1;
    c.iterations += r.iterations;
    c.evaluations += r.evaluations;
    if r.termination != Termination::Converged {
        return c;
    }
    let (mut f, mut u, mut step): (f64, Vector, f64) = (0.0, r.u, 0.25);
    while f < 1.0 && c.stages < MAX_STAGES && !opts.cancelled() {
        let next = (f + step).min(1.0);
        let r = newton::solve(&at(next), &u, &opts.newton);
        c.stages += 1;
        c.iterations += r.iterations;
        c.evaluations += r.evaluations;
        if r.termination == Termination::Converged {
            (f, u) = (next, r.u);
            step = (step * 1.5).min(0.5);
        } else {
            step /= 2.0;
            if step < 1.0 / 256.0 {
                break;
            }
        }
    }
    if f >= 1.0 {
        c.reached_target = Some(u);
    }
    c
}

/// Outcome of a continuation run.
#[derive(Default)]
struct Continued {
    /// A converged state at the target slope.
    reached_target: Option<Vector>,
    /// The branch ended (the slope step shrank below its floor, a fold) at this slope with this
    /// converged state.
    branch_end: Option<(f64, Vector)>,
    stages: usize,
    iterations: usize,
    evaluations: usize,
}

/// Slope fractions tried cold as anchors of the continuation, after level ground.
const ANCHORS: [f64; 6] = [0.5, 0.25, 0.75, 0.125, 0.0625, 0.875];

/// Continuation (model §5.5(4)): find an anchor slope that solves cold (level ground first,
/// stepping β up when that fails in mode A; then fractions of the slope: gravity can make a
/// turn easier to find than on level ground; last, level ground reached from the turn at rest),
/// then step the slope up to the target, halving a step that fails. Bounded at 40 stages.
fn continuation(p: &Problem, opts: &SolveOptions) -> Continued {
    const MAX_STAGES: usize = 40;
    let mut c = Continued::default();
    let at = |alpha: f64, steer: Steer| {
        let mut q = *p;
        q.terrain.slope = alpha;
        q.operating_point.steer = steer;
        equilibrium_system(&q, opts)
    };
    let run = |c: &mut Continued, s: &EquilibriumSystem, u: &Vector| {
        if opts.cancelled() {
            return None;
        }
        let r = newton::solve(s, u, &opts.newton);
        c.stages += 1;
        c.iterations += r.iterations;
        c.evaluations += r.evaluations;
        (r.termination == Termination::Converged).then_some(r.u)
    };
    let target = p.terrain.slope;
    let steer = p.operating_point.steer;
    let level = at(0.0, steer);
    let mut anchor = run(&mut c, &level, &level.initial_guess()).map(|u| (0.0, u));
    if anchor.is_none()
        && let Steer::Articulation(b) = steer
    {
        // Articulation stepped up from a gentle turn on level ground.
        let mut u: Option<Vector> = None;
        for k in 1..=4 {
            let s = at(0.0, Steer::Articulation(b * k as f64 / 4.0));
            let start = u.unwrap_or_else(|| s.initial_guess());
            u = run(&mut c, &s, &start);
            if u.is_none() {
                break;
            }
        }
        anchor = u.map(|u| (0.0, u));
    }
    for f in ANCHORS {
        if anchor.is_some() || target == 0.0 {
            break;
        }
        let s = at(f * target, steer);
        anchor = run(&mut c, &s, &s.initial_guess()).map(|u| (f * target, u));
    }
    let op = &p.operating_point;
    if anchor.is_none() && (op.speed != 0.0 || op.acceleration != 0.0) {
        // Last resort: level ground reached from the turn at rest.
        let mut q = *p;
        q.terrain.slope = 0.0;
        let m = motion_continuation(&q, opts);
        c.stages += m.stages;
        c.iterations += m.iterations;
        c.evaluations += m.evaluations;
        anchor = m.reached_target.map(|u| (0.0, u));
    }
    let Some((mut alpha, mut u)) = anchor else {
        return c;
    };
    let mut step = (target - alpha) / 4.0;
    // The last converged step, for the secant predictor: `u` extrapolated along the branch
    // reaches a state that the previous one alone may not (a branch that bends as the slope
    // grows; model §5.5(4)).
    let mut last: Option<(f64, Vector)> = None;
    while alpha < target && c.stages < MAX_STAGES && !opts.cancelled() {
        let next = (alpha + step).min(target);
        let s = at(next, steer);
        let predicted = last.map(|(a0, u0)| {
            let f = (next - alpha) / (alpha - a0);
            let mut v = u;
            for j in 0..v.len() {
                v[j] += f * (u[j] - u0[j]);
            }
            v
        });
        let found = match predicted.filter(|v| s.evaluate(v).is_ok()) {
            Some(v) => run(&mut c, &s, &v).or_else(|| run(&mut c, &s, &u)),
            None => run(&mut c, &s, &u),
        };
        match found {
            Some(v) => {
                last = Some((alpha, u));
                alpha = next;
                u = v;
            }
            None => {
                step /= 2.0;
                if step < target / 256.0 {
                    break;
                }
            }
        }
    }
    if alpha >= target {
        c.reached_target = Some(u);
    } else {
        c.branch_end = Some((alpha, u));
    }
    c
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::inputs::*;
    use crate::model::presets;

    /// The whole-vehicle balance (model §5.5(5)) about `O_1` and about `O_s` both close on a
    /// tight turn; on a near-straight one (`O_s` 9 km away) the moments about `O_s` lose the
    /// tolerance to round-off while those about `O_1` close (the census found such turns
    /// answered `no_convergence`).
    #[test]
    fn balance_check_about_o1_survives_wide_turns() {
        for r in [12.0, 9000.0] {
            let mut p = presets::reference_problem(10.0, 60.0, 20.0);
            p.operating_point.steer = Steer::Radius(r);
            p.operating_point.acceleration = -1.5;
            p.operating_point.speed = 9.5;
            let Solved {
                solution: s,
                warm_start: warm,
            } = solve_with(&p, &SolveOptions::default(), None).unwrap();
            assert_eq!(s.status, Status::Ok, "R {r}");
            let system = EquilibriumSystem::new(&p);
            let ev = system.evaluate(&warm.unwrap().u).unwrap();
            let mg = (p.vehicle.front.mass + p.vehicle.rear.mass) * GRAVITY;
            assert!(system.balance_check(&ev) <= 1e-6 * mg, "R {r}");
            if r < 100.0 {
                assert!(system.balance_about_turning_centre(&ev) <= 1e-6 * mg);
            }
        }
        // Off equilibrium the two differ by the moment of the net force: both see it.
        let p = presets::reference_problem(10.0, 60.0, 20.0);
        let system = EquilibriumSystem::new(&p);
        let mut u = system.initial_guess();
        u[1] = 0.3;
        let ev = system.evaluate(&u).unwrap();
        assert!(system.balance_check(&ev) > 1.0);
        assert!(system.balance_about_turning_centre(&ev) > 1.0);
    }

    /// The CI case of `right_turn_mirrors_left_turn` that answered `slide` one way and
    /// `no_convergence` the other: a 10.9 t rear unit on 0.71 m shoes over a soil with
    /// `n = 0.2` sinks 200 m (Bekker's law taken at its word), so its compaction resistance
    /// (about 16 MN a track) dwarfs what any track can shear (about 110 kN in all). No
    /// equilibrium exists at any heading: the answer is `slide` (model §5.6: the necessary
    /// condition), the same for the mirrored question, on level ground too; never the
    /// numerical `no_convergence`.
    #[test]
    fn a_vehicle_sunk_past_its_shear_strength_slides_in_every_direction() {
        let mut p = presets::reference_problem(0.0, 0.0, 0.0);
        p.vehicle.front = UnitParams {
            mass: 3000.0,
            yaw_inertia: 3060.0,
            cg_height: 0.8450914582024887,
            cg_lateral_offset: 0.0,
            cg_longitudinal_offset: -0.04209692353521095,
            joint_distance: 2.0581824308014576,
        };
        p.vehicle.rear = UnitParams {
            mass: 10888.188661369677,
            yaw_inertia: 2550.0,
            cg_height: 1.0390131701575924,
            cg_lateral_offset: 0.0,
            cg_longitudinal_offset: 0.4209983646780464,
            joint_distance: 2.750304431914942,
        };
        p.vehicle.track.contact_length = 1.2061113928259535;
        p.vehicle.track.width = 0.706897603440576;
        p.vehicle.joint.max_articulation = 0.6108652381980153;
        p.terrain.soil = ci_soil(1.134156380715496);
        p.operating_point = OperatingPoint {
            heading: 3.1664340519915095,
            steer: Steer::Curvature(0.0),
            speed: 1.917918783616392,
            acceleration: 0.0,
            turn: Turn::Left,
        };
        p.model = ModelOptions {
            closure: Closure::Slip,
            shear_law: ShearLaw::Mcjh,
            bulldozing: true,
            compaction: true,
            centripetal: true,
            joint_load_transfer: false,
            azimuth_mode: AzimuthMode::Exact,
            sinkage_mode: SinkageMode::Mean,
        };
        for slope in [0.053894509187455635, 0.0] {
            p.terrain.slope = slope;
            let system = EquilibriumSystem::new(&p);
            // Independent of any iterate: at the kinematic configuration already the rear
            // tracks sink 200 m and the load outgrows the capacity by two orders of magnitude.
            let cfg = system.kinematic_state();
            let rear = system.units[1]
                .state(system.g_normal, system.load_inputs(&cfg).f[1], [0.0; 2])
                .unwrap();
            assert!(rear.sinkage[0] > 100.0, "{:?}", rear.sinkage);
            let cap = system.units[1].ground_capacity(&rear).shear;
            assert!(
                rear.compaction[0] > 100.0 * cap,
                "{} vs {cap}",
                rear.compaction[0]
            );
            assert!(system.ground_deficit(&cfg).unwrap() > 1e7);
            for heading in [0.0, 1.0, 3.1664340519915095, 4.5] {
                let mut left = p;
                left.operating_point.heading = heading;
                let mut right = left;
                right.operating_point.heading = -heading;
                right.operating_point.turn = Turn::Right;
                for q in [left, right] {
                    let s = solve(&q).unwrap();
                    assert_eq!(s.status, Status::Slide, "slope {slope} heading {heading}");
                    assert!(!s.feasible);
                }
            }
        }
    }

    /// Another CI case of `right_turn_mirrors_left_turn`: straight travel across an 8.9° slope
    /// (DIFF, MCJH, joint load transfer, LOCAL sinkage) converged facing one way (θ = 269.4°)
    /// and stalled, answered `slide`, on its mirror image (θ = 90.6°, the vehicle mirrored).
    /// Each now falls back on the other's equilibrium: both hold, with the mirrored loads and
    /// forces (tracks swapped side for side, lateral forces negated) to the certified balance.
    #[test]
    fn straight_travel_falls_back_on_its_mirror_images_equilibrium() {
        let p: Problem = Problem {
            vehicle: Vehicle {
                front: UnitParams {
                    mass: 3000.0,
                    yaw_inertia: 3060.0,
                    cg_height: 1.0610542131780711,
                    cg_lateral_offset: 0.0,
                    cg_longitudinal_offset: -0.5250909828689857,
                    joint_distance: 2.1040917790217675,
                },
                rear: UnitParams {
                    mass: 2500.0,
                    yaw_inertia: 2550.0,
                    cg_height: 0.6278362872075437,
                    cg_lateral_offset: 0.18972498224075623,
                    cg_longitudinal_offset: 0.0,
                    joint_distance: 2.545566685997393,
                },
                track: TrackParams {
                    contact_length: 1.6,
                    width: 0.5198789742726588,
                    gauge: 1.2,
                    sprocket_radius: 0.25,
                    internal_resistance: 0.05,
                },
                joint: JointParams {
                    height: 1.211298944339088,
                    max_articulation: 1.0604579946202268,
                },
                steering: SteeringParams {
                    left: Cylinder {
                        bore: 0.063,
                        rod: 0.035,
                    },
                    right: Cylinder {
                        bore: 0.063,
                        rod: 0.035,
                    },
                    max_pressure: 14000000.0,
                    anchor_lateral: 0.25,
                    anchor_front: 0.35,
                    anchor_rear: 0.35,
                },
            },
            terrain: Terrain {
                slope: 0.15543029339647135,
                soil: ci_soil(1.105899637024771),
            },
            operating_point: OperatingPoint {
                heading: 4.701757621885177,
                steer: Steer::Curvature(0.0),
                speed: 5.560842751928227,
                acceleration: 0.0,
                turn: Turn::Right,
            },
            model: ModelOptions {
                closure: Closure::Diff,
                shear_law: ShearLaw::Mcjh,
                bulldozing: true,
                compaction: true,
                centripetal: true,
                joint_load_transfer: true,
                azimuth_mode: AzimuthMode::Exact,
                sinkage_mode: SinkageMode::Local,
            },
        };
        let mut left = p;
        left.operating_point.turn = Turn::Left;
        let right = mirrored_straight(&left);
        let (l, r) = (solve(&left).unwrap(), solve(&right).unwrap());
        assert_eq!((l.status, r.status), (Status::Ok, Status::Ok));
        let mg = (p.vehicle.front.mass + p.vehicle.rear.mass) * GRAVITY;
        for i in 0..4 {
            let (a, b) = (&l.tracks[i], &r.tracks[i ^ 1]);
            assert!(
                (a.vertical_load - b.vertical_load).abs() <= 1e-6 * mg,
                "track {i}"
            );
            let (fa, fb) = (a.forces.unwrap(), b.forces.unwrap());
            assert!((fa.tractive_force - fb.tractive_force).abs() <= 1e-6 * mg);
            assert!((fa.lateral_force + fb.lateral_force).abs() <= 1e-6 * mg);
        }
        let (bl, br) = (
            l.vehicle.articulation.unwrap(),
            r.vehicle.articulation.unwrap(),
        );
        assert!((bl + br).abs() <= 1e-9, "{bl} {br}");
        // The mirror of the mirror is the question itself.
        assert_eq!(mirrored_straight(&right), left);
    }

    /// The unknowns' mirror is an involution on each closure's layout, and it maps the mirror
    /// image's equilibrium onto the question's: the residuals there vanish as they do on the
    /// image (a PRESCRIBED drive too, whose ratios are re-based on the other track).
    #[test]
    fn mirrored_unknowns_solve_the_question() {
        let mut p = presets::reference_problem(10.0, 60.0, 0.0);
        p.operating_point.steer = Steer::Curvature(0.0);
        p.model.shear_law = ShearLaw::Fjh;
        p.vehicle.rear.cg_lateral_offset = 0.05;
        for closure in [
            Closure::Lock,
            Closure::Diff,
            Closure::Slip,
            Closure::Prescribed([1.02, 0.99, 1.01]),
        ] {
            for transfer in [false, true] {
                p.model.closure = closure;
                p.model.joint_load_transfer = transfer;
                let q = mirrored_straight(&p);
                let image = EquilibriumSystem::new(&q);
                let Solved {
                    solution: s,
                    warm_start: warm,
                } = solve_with(&q, &SolveOptions::default(), None).unwrap();
                assert_eq!(s.status, Status::Ok, "{closure:?} {transfer}");
                let warm = warm.unwrap();
                let u = mirror_unknowns(&image, warm.unknowns());
                let system = EquilibriumSystem::new(&p);
                let r = system.evaluate(&u).unwrap().residual;
                assert!(
                    r.iter().all(|x| x.abs() <= 1e-9),
                    "{closure:?} {transfer}: {r:?}"
                );
                let back = mirror_unknowns(&system, &u);
                let u0 = warm.unknowns();
                for j in 0..system.dim {
                    assert!(
                        (back[j] - u0[j]).abs() <= 1e-12 * u0[j].abs().max(1.0),
                        "{j}"
                    );
                }
            }
        }
    }

    /// The ground's capacity by hand (model §4.3): MCJH `c b L_c + F_z tan φ` per track, COULOMB
    /// and FJH `μ1 F_z`; the bulldozing bound `R'_b L_c` per track, zero when it is off.
    #[test]
    fn ground_capacity_is_the_hand_sum_of_the_tracks() {
        let mut p = presets::reference_problem(10.0, 60.0, 20.0);
        p.model.bulldozing = true;
        p.terrain.soil.rigid = false;
        for law in [ShearLaw::Coulomb, ShearLaw::Fjh, ShearLaw::Mcjh] {
            p.model.shear_law = law;
            let system = EquilibriumSystem::new(&p);
            let cfg = system.kinematic_state();
            let li = system.load_inputs(&cfg);
            for k in 0..2 {
                let um = &system.units[k];
                let st = um.state(system.g_normal, li.f[k], li.joint[k]).unwrap();
                let soil = &p.terrain.soil;
                let (mut shear, mut wedge) = (0.0, 0.0);
                for pr in &st.pressure {
                    let lc = pr.y_hi - pr.y_lo;
                    shear += match law {
                        ShearLaw::Mcjh => {
                            soil.cohesion * p.vehicle.track.width * lc
                                + pr.load * soil.friction_angle.tan()
                        }
                        _ => soil.track_friction * pr.load,
                    };
                    let z0 = (pr.load / (p.vehicle.track.width * lc) / pr_keq(soil, &p, lc))
                        .powf(1.0 / soil.n);
                    wedge += crate::model::physics::soil::bulldozing_per_length(soil, z0) * lc;
                }
                let cap = um.ground_capacity(&st);
                assert!((cap.shear - shear).abs() <= 1e-9 * shear, "{law:?} {k}");
                // The strips of the turning bound sum to the same capacities (MEAN sinkage).
                let strips = um.ground_strips(&st);
                let strip_shear: f64 = strips.iter().map(|s| s.shear).sum();
                let strip_wedge: f64 = strips.iter().map(|s| s.wedge).sum();
                assert!((strip_shear - shear).abs() <= 1e-9 * shear, "{law:?} {k}");
                assert!((strip_wedge - wedge).abs() <= 1e-9 * wedge, "{law:?} {k}");
                assert!(wedge > 0.0);
                assert!(
                    (cap.bulldozing - wedge).abs() <= 1e-9 * wedge,
                    "{law:?} {k}"
                );
            }
        }
        p.model.bulldozing = false;
        let system = EquilibriumSystem::new(&p);
        let cfg = system.kinematic_state();
        let li = system.load_inputs(&cfg);
        let st = system.units[0]
            .state(system.g_normal, li.f[0], li.joint[0])
            .unwrap();
        assert_eq!(system.units[0].ground_capacity(&st).bulldozing, 0.0);
    }

    /// The soil that both CI cases above drew (the property tests' generator: `n = 0.2`, a
    /// cohesive-frictional soil), with their track friction `μ1`.
    fn ci_soil(track_friction: f64) -> Soil {
        Soil {
            n: 0.2,
            kc: 2560.0,
            kphi: 43120.0,
            cohesion: 1380.0,
            friction_angle: 0.6632251157578453,
            shear_modulus: 0.025,
            unit_weight: 17000.0,
            shoe_friction_angle: 0.2617993877991494,
            track_friction,
            rigid: false,
        }
    }

    /// Bekker's `k_eq` (model §4.1) for the hand calculation.
    fn pr_keq(soil: &Soil, p: &Problem, lc: f64) -> f64 {
        soil.kc / p.vehicle.track.width.min(lc) + soil.kphi
    }
}
