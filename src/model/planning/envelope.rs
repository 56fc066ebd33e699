//! Envelopes (docs/api.md "Envelope"): per heading, the largest slope on which a turn is
//! still feasible, and the smallest feasible radius on a given slope.
//!
//! Each heading is scanned on a coarse grid from the easy end (level ground, large radius) to
//! the hard end, every point warm-started from its feasible predecessor (continuation in slope
//! or radius, model §5.5(4)); every feasible band found is refined by bisection at its edges. The
//! whole grid is scanned, so a boundary that is not monotonic (feasible again above an
//! infeasible slope) is reported, not hidden. On level ground the answer does not depend on the
//! heading, so it is solved once and starts every heading (continuation in heading).

use rayon::prelude::*;

use crate::model::error::ModelError;
use crate::model::inputs::{MAX_RADIUS, MAX_SLOPE, Problem, Steer};
use crate::model::output::Status;
use crate::model::physics::kinematics;
use crate::model::solver::solve::{SolveOptions, WarmStart, solve_with};

/// Resolution of an envelope search.
#[derive(Debug, Clone, PartialEq)]
pub struct EnvelopeOptions {
    /// Coarse slope step, rad (default 1°). Feasible bands narrower than this may be missed.
    pub slope_step: f64,
    /// Slope tolerance, rad (default 0.1°): the true boundary lies within this above the
    /// reported slope.
    pub slope_tolerance: f64,
    /// Largest radius scanned, m (default 200).
    pub radius_max: f64,
    /// Smallest radius scanned, m; `None` = 0.6 × the kinematic radius at `β_max`.
    pub radius_min: Option<f64>,
    /// Ratio between neighbouring radii of the coarse scan (default 0.85).
    pub radius_ratio: f64,
    /// Relative radius tolerance (default 0.01).
    pub radius_tolerance: f64,
    /// Solver options of every point.
    pub solve: SolveOptions,
}

impl Default for EnvelopeOptions {
    fn default() -> Self {
        EnvelopeOptions {
            slope_step: 1f64.to_radians(),
            slope_tolerance: 0.1f64.to_radians(),
            radius_max: 200.0,
            radius_min: None,
            radius_ratio: 0.85,
            radius_tolerance: 0.01,
            solve: SolveOptions::default(),
        }
    }
}

/// A closed interval of the scanned parameter on which the turn is feasible (refined edges).
pub type Band = [f64; 2];

/// The boundary along one heading.
#[derive(Debug, Clone, PartialEq)]
pub struct Boundary {
    /// Heading θ, rad.
    pub heading: f64,
    /// The limit: the largest slope (rad) such that every slope from level up to it is feasible,
    /// or the smallest radius (m) such that every radius from the largest scanned down to it is
    /// feasible. `None` when the easy end itself is infeasible.
    pub limit: Option<f64>,
    /// The status just beyond the limit (within the tolerance), or at the easy end when it is
    /// infeasible; `None` when the whole scanned range is feasible.
    pub limiting_factor: Option<Status>,
    /// Feasible again beyond an infeasible point of the scan.
    pub non_monotonic: bool,
    /// Every feasible band of the scan, from the easy end, with refined edges.
    pub bands: Vec<Band>,
    /// Articulation angle at the limit (signed as the answer's), rad.
    pub articulation_at_limit: Option<f64>,
    /// Solves spent on this heading.
    pub solves: usize,
}

/// One point of a scan.
#[derive(Clone)]
struct Point {
    x: f64,
    status: Status,
    articulation: Option<f64>,
    warm: Option<WarmStart>,
}

/// A one-parameter scan of a base problem.
struct Scan<'a> {
    base: Problem,
    set: &'a (dyn Fn(&mut Problem, f64) + Sync),
    opts: &'a SolveOptions,
    /// Start from the neighbour's equilibrium first (slope steps: it saves about 40 % of the
    /// evaluations), or only when the cold start does not converge (radius steps: the unknowns
    /// scale with the radius, and the kinematic guess is the better start).
    warm_first: bool,
    solves: usize,
}

/// Something that answers "which status at `x`" (the solver, or a test's synthetic boundary).
trait Probe {
    fn at(&mut self, x: f64, warm: Option<&WarmStart>) -> Result<Point, ModelError>;
    fn solves(&self) -> usize;
}

impl Probe for Scan<'_> {
    fn solves(&self) -> usize {
        self.solves
    }

    fn at(&mut self, x: f64, warm: Option<&WarmStart>) -> Result<Point, ModelError> {
        let mut p = self.base;
        (self.set)(&mut p, x);
        self.solves += 1;
        let mut solved = solve_with(&p, self.opts, warm.filter(|_| self.warm_first))?;
        if !self.warm_first && solved.solution.status == Status::NoConvergence && warm.is_some() {
            self.solves += 1;
            solved = solve_with(&p, self.opts, warm)?;
        }
        let crate::model::Solved {
            solution: sol,
            warm_start: w,
        } = solved;
        Ok(Point {
            x,
            status: sol.status,
            articulation: sol.vehicle.articulation,
            warm: w,
        })
    }
}

/// Bisects between a feasible and an infeasible point until `done(ok, bad)`; returns the last
/// feasible and the first infeasible point.
fn refine(
    probe: &mut dyn Probe,
    mut ok: Point,
    mut bad: Point,
    mid: &dyn Fn(f64, f64) -> f64,
    done: &dyn Fn(f64, f64) -> bool,
) -> Result<(Point, Point), ModelError> {
    // Bounded: each step halves the interval; 60 halvings exhaust an f64.
    for _ in 0..60 {
        if done(ok.x, bad.x) {
            break;
        }
        let m = probe.at(mid(ok.x, bad.x), ok.warm.as_ref())?;
        if m.status == Status::Ok {
            ok = m;
        } else {
            bad = m;
        }
    }
    Ok((ok, bad))
}

/// Scans `grid` (easy end first); `first` is the already-solved easy end, if any; `past_end` is
/// the status known to hold just beyond the grid's hard end, if any.
#[allow(clippy::too_many_arguments)]
fn boundary(
    scan: &mut dyn Probe,
    heading: f64,
    grid: &[f64],
    first: Option<Point>,
    past_end: Option<Status>,
    mid: &dyn Fn(f64, f64) -> f64,
    done: &dyn Fn(f64, f64) -> bool,
) -> Result<Boundary, ModelError> {
    let mut pts: Vec<Point> = Vec::with_capacity(grid.len());
    for (k, &x) in grid.iter().enumerate() {
        let p = match (&first, k) {
            (Some(f), 0) => f.clone(),
            _ => {
                let warm = pts
                    .iter()
                    .rev()
                    .find(|p| p.status == Status::Ok)
                    .and_then(|p| p.warm);
                scan.at(x, warm.as_ref())?
            }
        };
        pts.push(p);
    }
    let feasible = |k: usize| pts[k].status == Status::Ok;
    let mut bands = Vec::new();
    let mut limit = None;
    let mut limiting_factor = if feasible(0) {
        None
    } else {
        Some(pts[0].status)
    };
    let mut articulation_at_limit = None;
    let mut k = 0;
    while k < pts.len() {
        if !feasible(k) {
            k += 1;
            continue;
        }
        let start = k;
        while k + 1 < pts.len() && feasible(k + 1) {
            k += 1;
        }
        let lo = if start == 0 {
            pts[0].x
        } else {
            let (ok, _) = refine(scan, pts[start].clone(), pts[start - 1].clone(), mid, done)?;
            ok.x
        };
        let (hi, beyond) = if k + 1 < pts.len() {
            let (ok, bad) = refine(scan, pts[k].clone(), pts[k + 1].clone(), mid, done)?;
            (ok, Some(bad.status))
        } else {
            (pts[k].clone(), past_end)
        };
        if start == 0 {
            limit = Some(hi.x);
            limiting_factor = beyond;
            articulation_at_limit = hi.articulation;
        }
        bands.push([lo, hi.x]);
        k += 1;
    }
    let first_bad = (0..pts.len()).find(|&k| !feasible(k));
    let non_monotonic = first_bad.is_some_and(|b| (b + 1..pts.len()).any(feasible));
    Ok(Boundary {
        heading,
        limit,
        limiting_factor,
        non_monotonic,
        bands,
        articulation_at_limit,
        solves: scan.solves(),
    })
}

/// The slopes scanned: level, then steps up to the friction limit `atan μ1` (beyond which the
/// slope alone makes the vehicle slide, model §5.6) or the valid range, the end included; and the
/// status known beyond the end (`slide` at the friction limit, none at the end of the range).
fn slope_grid(base: &Problem, step: f64, tolerance: f64) -> (Vec<f64>, Option<Status>) {
    let friction = base.terrain.soil.track_friction.atan();
    let end = MAX_SLOPE - tolerance / 2.0;
    let (top, past) = if friction < end {
        (friction, Some(Status::Slide))
    } else {
        (end, None)
    };
    let n = (top / step).floor() as usize;
    let mut g: Vec<f64> = (0..=n).map(|k| k as f64 * step).collect();
    if top - g[n] > 1e-9 {
        g.push(top);
    }
    (g, past)
}

fn bisect_mid(a: f64, b: f64) -> f64 {
    0.5 * (a + b)
}

/// Largest feasible slope at each heading for `base`'s vehicle, soil, model and steer input
/// (its slope and heading are ignored). Headings run in parallel when `parallel`; each heading
/// is computed on its own, so the answer does not depend on it.
pub fn slope_envelope(
    base: &Problem,
    headings: &[f64],
    opts: &EnvelopeOptions,
    parallel: bool,
) -> Result<Vec<Boundary>, ModelError> {
    let (grid, past_end) = slope_grid(base, opts.slope_step, opts.slope_tolerance);
    let set = |p: &mut Problem, a: f64| p.terrain.slope = a;
    let tol = opts.slope_tolerance;
    let done = move |a: f64, b: f64| (a - b).abs() <= tol;
    // Level ground is the same at every heading: solve it once.
    let mut level = Scan {
        base: *base,
        set: &set,
        opts: &opts.solve,
        warm_first: true,
        solves: 0,
    };
    let level = level.at(0.0, None)?;
    per_heading(base, headings, opts, true, &set, parallel, |scan, h| {
        boundary(
            scan,
            h,
            &grid,
            Some(level.clone()),
            past_end,
            &bisect_mid,
            &done,
        )
    })
}

/// Runs `f` on a fresh scan of `base` at each heading, in parallel when `parallel`; each
/// heading is computed on its own, so the answer does not depend on it.
fn per_heading(
    base: &Problem,
    headings: &[f64],
    opts: &EnvelopeOptions,
    warm_first: bool,
    set: &(dyn Fn(&mut Problem, f64) + Sync),
    parallel: bool,
    f: impl Fn(&mut Scan<'_>, f64) -> Result<Boundary, ModelError> + Sync,
) -> Result<Vec<Boundary>, ModelError> {
    let one = |&h: &f64| {
        let mut b = *base;
        b.operating_point.heading = h;
        let mut scan = Scan {
            base: b,
            set,
            opts: &opts.solve,
            warm_first,
            solves: 0,
        };
        f(&mut scan, h)
    };
    if parallel {
        headings.par_iter().map(one).collect()
    } else {
        headings.iter().map(one).collect()
    }
}

/// Smallest feasible radius `R_1` (mode B) at each heading on `base`'s slope, scanned from
/// `radius_max` down to `radius_min` on a geometric grid and refined to `radius_tolerance`.
pub fn radius_envelope(
    base: &Problem,
    headings: &[f64],
    opts: &EnvelopeOptions,
    parallel: bool,
) -> Result<Vec<Boundary>, ModelError> {
    let v = &base.vehicle;
    let (l1, l2) = (v.front.joint_distance, v.rear.joint_distance);
    let r_lo = opts
        .radius_min
        .unwrap_or_else(|| 0.6 * kinematics::kinematic_radius(v.joint.max_articulation, l1, l2))
        .max(1e-3);
    let r_hi = opts.radius_max.min(MAX_RADIUS);
    let ratio = opts.radius_ratio.clamp(0.1, 0.99);
    let mut grid = vec![r_hi];
    // Bounded by the ratio: at most ln(r_hi/r_lo)/ln(1/ratio) + 1 points.
    while let Some(&r) = grid.last() {
        let next = r * ratio;
        if next <= r_lo {
            if r > r_lo {
                grid.push(r_lo);
            }
            break;
        }
        grid.push(next);
    }
    let set = |p: &mut Problem, r: f64| p.operating_point.steer = Steer::Radius(r);
    let tol = opts.radius_tolerance;
    let done = move |a: f64, b: f64| (a / b).ln().abs() <= tol;
    let mid = |a: f64, b: f64| (a * b).sqrt();
    per_heading(base, headings, opts, false, &set, parallel, |scan, h| {
        boundary(scan, h, &grid, None, None, &mid, &done)
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::presets;

    fn base(beta_deg: f64) -> Problem {
        presets::reference_problem(0.0, 0.0, beta_deg)
    }

    /// Feasible on `[0, 10.37] ∪ [20.52, 24]` (degrees), sliding elsewhere.
    struct TwoBands(usize);

    impl Probe for TwoBands {
        fn at(&mut self, x: f64, _: Option<&WarmStart>) -> Result<Point, ModelError> {
            self.0 += 1;
            let ok = x <= 10.37 || (20.52..=24.0).contains(&x);
            Ok(Point {
                x,
                status: if ok { Status::Ok } else { Status::Slide },
                articulation: None,
                warm: None,
            })
        }
        fn solves(&self) -> usize {
            self.0
        }
    }

    #[test]
    fn a_second_feasible_band_is_reported_not_hidden() {
        let grid: Vec<f64> = (0..=30).map(f64::from).collect();
        let done = |a: f64, b: f64| (a - b).abs() <= 0.1;
        let b = boundary(&mut TwoBands(0), 0.0, &grid, None, None, &bisect_mid, &done)
            .expect("synthetic");
        let lim = b.limit.expect("level is feasible");
        assert!(lim <= 10.37 && lim > 10.27, "{lim}");
        assert!(b.non_monotonic);
        assert_eq!(b.limiting_factor, Some(Status::Slide));
        assert_eq!(b.bands.len(), 2);
        let [lo, hi] = b.bands[1];
        assert!((20.52..20.62).contains(&lo), "{lo}");
        assert!(hi <= 24.0 && hi > 23.9, "{hi}");
        // A monotone boundary is not flagged.
        let g: Vec<f64> = (0..=15).map(f64::from).collect();
        let b = boundary(&mut TwoBands(0), 0.0, &g, None, None, &bisect_mid, &done).expect("ok");
        assert!(!b.non_monotonic && b.bands.len() == 1);
    }

    #[test]
    fn slope_grid_ends_at_the_friction_limit() {
        let (g, past) = slope_grid(&base(20.0), 1f64.to_radians(), 0.1f64.to_radians());
        assert_eq!(past, Some(Status::Slide));
        assert_eq!(g[0], 0.0);
        assert!((g[g.len() - 1] - 0.5f64.atan()).abs() < 1e-12);
        assert!(g.windows(2).all(|w| w[1] > w[0]));
    }

    #[test]
    fn the_limit_is_feasible_and_just_beyond_it_is_not() {
        let b = base(20.0);
        let heads: Vec<f64> = [0.0f64, 60.0, 90.0, 180.0, 270.0]
            .iter()
            .map(|d| d.to_radians())
            .collect();
        let env = slope_envelope(&b, &heads, &EnvelopeOptions::default(), false).expect("valid");
        for e in &env {
            let lim = e.limit.expect("level ground is feasible");
            let mut p = b;
            p.operating_point.heading = e.heading;
            p.terrain.slope = lim;
            let at = crate::model::solve(&p).expect("valid");
            assert_eq!(at.status, Status::Ok, "heading {}", e.heading.to_degrees());
            p.terrain.slope = lim + 0.1f64.to_radians();
            let beyond = crate::model::solve(&p).expect("valid");
            assert_ne!(
                beyond.status,
                Status::Ok,
                "heading {}",
                e.heading.to_degrees()
            );
            assert!(e.limiting_factor.is_some());
            assert_eq!(e.bands[0][0], 0.0);
        }
    }
}
