//! Damped Newton solver with a backtracking line search (model §5.5).
//!
//! Written for systems of at most [`MAX_DIM`] unknowns on fixed-size nalgebra storage (no
//! allocation per iteration). Non-convergence is a reported [`Termination`], never a panic.

use nalgebra::{SMatrix, SVector};

/// Largest system the solver handles (mode A, DIFF, full joint unknowns: 8; 9 is the spec's max).
pub const MAX_DIM: usize = 9;

/// Fixed-size state vector; entries past `dim` are unused.
pub type Vector = [f64; MAX_DIM];

/// A square nonlinear system `r(u) = 0` (scaled residuals).
pub trait System {
    /// Why one evaluation has no value (e.g. a track load ≤ 0 at this iterate).
    type Failure: Copy;
    /// Number of unknowns and equations.
    fn dim(&self) -> usize;
    /// Typical magnitude of each unknown: finite-difference steps and the step test use it.
    fn scale(&self, j: usize) -> f64;
    /// Scaled residuals at `u` into `r[..dim]`.
    fn residual(&self, u: &Vector, r: &mut Vector) -> Result<(), Self::Failure>;
    /// The Jacobian `∂r/∂u` at `u` into `jac[..dim, ..dim]` when the system has it in closed
    /// form; `false` (the default) falls back to central differences.
    fn jacobian(&self, _u: &Vector, _jac: &mut Matrix) -> bool {
        false
    }
    /// Residuals at `u` as [`System::residual`], and, where the system gets its closed-form
    /// Jacobian at `u` for little more in the same pass, that Jacobian into `jac[..dim, ..dim]`
    /// (returns `true`; the Jacobian must be the one [`System::jacobian`] gives at `u`). With
    /// `false` (the default) Newton does not read `jac` and asks [`System::jacobian`] when it
    /// needs one.
    fn residual_with_jacobian(
        &self,
        u: &Vector,
        r: &mut Vector,
        _jac: &mut Matrix,
    ) -> Result<bool, Self::Failure> {
        self.residual(u, r).map(|()| false)
    }
    /// Whether [`System::jacobian`] is exact (taken afresh at every iterate) or an
    /// approximation that Newton may keep and update like a finite-difference one.
    fn jacobian_is_exact(&self) -> bool {
        true
    }
    /// Residual evaluations that [`System::jacobian`] has made so far, all calls together (a
    /// closed form with a column differenced); Newton counts the ones made during its solve
    /// into [`Report::evaluations`].
    fn jacobian_evaluations(&self) -> usize {
        0
    }
}

/// Fixed-size Newton matrix; rows/columns past `dim` stay identity.
pub type Matrix = SMatrix<f64, MAX_DIM, MAX_DIM>;

/// Solver settings (model §5.5 defaults).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct NewtonConfig {
    /// Convergence: `‖r‖∞ ≤ tol` and `‖Δ/scale‖∞ ≤ tol`.
    pub tol: f64,
    /// Iteration cap.
    pub max_iterations: usize,
    /// Relative finite-difference step (`h_j = fd_step × scale_j`).
    pub fd_step: f64,
    /// Smallest line-search fraction before giving up.
    pub min_step: f64,
    /// Keep the finite-difference Jacobian, with Broyden's rank-one update after each step,
    /// while full steps contract the residual at least twofold; for systems whose evaluations
    /// are expensive (each step then costs one evaluation instead of `2n + 1`).
    pub reuse_jacobian: bool,
}

impl Default for NewtonConfig {
    fn default() -> Self {
        Self {
            tol: 1e-9,
            max_iterations: 50,
            fd_step: 1e-6,
            min_step: 1e-3,
            reuse_jacobian: false,
        }
    }
}

/// Why the iteration stopped.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Termination {
    /// Residual and step below tolerance.
    Converged,
    /// Iteration cap reached.
    MaxIterations,
    /// The line search found no acceptable step.
    Stalled,
    /// The Newton matrix could not be factorised.
    SingularJacobian,
    /// The starting point itself could not be evaluated.
    InvalidStart,
}

/// Outcome of one Newton solve.
#[derive(Debug, Clone, Copy)]
pub struct Report<F> {
    /// Last accepted iterate.
    pub u: Vector,
    /// Scaled residual at `u`.
    pub r: Vector,
    /// `‖r‖∞`.
    pub residual_inf: f64,
    /// Newton iterations taken.
    pub iterations: usize,
    /// Residual evaluations, including the Jacobian's.
    pub evaluations: usize,
    /// Why it stopped.
    pub termination: Termination,
    /// The last evaluation failure met (rejected trial points), if any.
    pub last_failure: Option<F>,
}

fn norm_inf(r: &Vector, n: usize) -> f64 {
    r[..n].iter().fold(0.0f64, |m, x| m.max(x.abs()))
}
fn norm2(r: &Vector, n: usize) -> f64 {
    r[..n].iter().map(|x| x * x).sum::<f64>().sqrt()
}

/// Solves `sys` from `u0` by damped Newton with a central-difference Jacobian.
pub fn solve<S: System>(sys: &S, u0: &Vector, cfg: &NewtonConfig) -> Report<S::Failure> {
    solve_seeded(sys, u0, None, cfg).0
}

/// [`solve`] with `seed` as the first Newton matrix when given (a neighbouring solve's last
/// one): with `reuse_jacobian` it is kept and Broyden-updated like a finite-difference one while
/// full steps contract. Returns the report and the last Newton matrix.
pub fn solve_seeded<S: System>(
    sys: &S,
    u0: &Vector,
    seed: Option<&Matrix>,
    cfg: &NewtonConfig,
) -> (Report<S::Failure>, Matrix) {
    let mut jac = seed.copied().unwrap_or_else(Matrix::identity);
    let r = solve_inner(sys, u0, &mut jac, seed.is_some(), cfg);
    (r, jac)
}

fn solve_inner<S: System>(
    sys: &S,
    u0: &Vector,
    jac: &mut Matrix,
    seeded: bool,
    cfg: &NewtonConfig,
) -> Report<S::Failure> {
    let n = sys.dim();
    debug_assert!((1..=MAX_DIM).contains(&n));
    let mut u = *u0;
    let mut r = [0.0; MAX_DIM];
    let mut evaluations = 1;
    let mut last_failure = None;
    let in_jacobians = sys.jacobian_evaluations();
    let report = |u: Vector, r: Vector, it, ev: usize, t, lf| Report {
        u,
        r,
        residual_inf: norm_inf(&r, n),
        iterations: it,
        evaluations: ev + (sys.jacobian_evaluations() - in_jacobians),
        termination: t,
        last_failure: lf,
    };
    // An exact Jacobian is taken afresh at every iterate, so Newton asks the system for it
    // with the residuals (one pass where the system fuses the two) whenever the next
    // iteration will take one: always, unless the matrix in hand may still be kept (a seed,
    // or an approximation, with `reuse_jacobian`).
    let exact = sys.jacobian_is_exact();
    let mut next_jac = Matrix::identity();
    let start = if exact && !(seeded && cfg.reuse_jacobian) {
        sys.residual_with_jacobian(&u, &mut r, &mut next_jac)
    } else {
        sys.residual(&u, &mut r).map(|()| false)
    };
    let mut next_ready = match start {
        Ok(ready) => ready,
        Err(f) => {
            return report(
                u,
                [f64::INFINITY; MAX_DIM],
                0,
                1,
                Termination::InvalidStart,
                Some(f),
            );
        }
    };
    if r[..n].iter().any(|x| !x.is_finite()) {
        return report(u, r, 0, 1, Termination::InvalidStart, None);
    }
    let mut fresh_needed = !seeded;
    // Whether the matrix in `jac` may be kept (finite differences, a seed, or an approximate
    // Jacobian); an exact closed form is taken afresh at every iterate.
    let mut keepable = seeded;
    for it in 0..cfg.max_iterations {
        // Closed-form Jacobian when the system has one; else central differences, one-sided
        // where a neighbour cannot be evaluated (or the previous one, when it still contracts).
        let reuse = keepable && cfg.reuse_jacobian && !fresh_needed;
        let analytic = !reuse
            && if next_ready {
                *jac = next_jac;
                true
            } else {
                sys.jacobian(&u, jac)
            };
        next_ready = false;
        keepable = reuse || !analytic || !sys.jacobian_is_exact();
        fresh_needed = true;
        for j in (0..n).filter(|_| !analytic && !reuse) {
            let h = cfg.fd_step * sys.scale(j);
            let col = difference_column(sys, &u, j, h, &mut || Some(r), &mut evaluations);
            for i in 0..n {
                jac[(i, j)] = col.map_or(f64::NAN, |c| c[i]);
            }
        }
        let mut rhs = SVector::<f64, MAX_DIM>::zeros();
        for i in 0..n {
            rhs[i] = -r[i];
        }
        let delta = match solve_leading_block(jac, &rhs, n) {
            Some(d) if d.iter().all(|x| x.is_finite()) => d,
            _ => {
                return report(
                    u,
                    r,
                    it,
                    evaluations,
                    Termination::SingularJacobian,
                    last_failure,
                );
            }
        };
        let step_inf = (0..n)
            .map(|j| (delta[j] / sys.scale(j)).abs())
            .fold(0.0, f64::max);
        // Converged: the residual is at tolerance and the Newton correction is negligible.
        if norm_inf(&r, n) <= cfg.tol && step_inf <= cfg.tol {
            return report(u, r, it, evaluations, Termination::Converged, last_failure);
        }
        // Backtracking: t = 1, ½, ¼, … accepted on sufficient decrease of ‖r‖₂.
        let r0 = norm2(&r, n);
        let mut t = 1.0;
        let mut accepted = false;
        // Whether the next iteration takes a fresh Jacobian whatever this step does.
        let fuse = exact && !(keepable && cfg.reuse_jacobian);
        while t >= cfg.min_step {
            let mut trial = u;
            for j in 0..n {
                trial[j] += t * delta[j];
            }
            let mut rt = [0.0; MAX_DIM];
            evaluations += 1;
            let eval = if fuse {
                sys.residual_with_jacobian(&trial, &mut rt, &mut next_jac)
            } else {
                sys.residual(&trial, &mut rt).map(|()| false)
            };
            match eval {
                Ok(ready) if rt[..n].iter().all(|x| x.is_finite()) => {
                    let rn = norm2(&rt, n);
                    if rn <= (1.0 - 1e-4 * t) * r0 {
                        // A full step that halved the residual: the Jacobian, updated with
                        // what the step saw, still describes the system well enough.
                        fresh_needed = !(t == 1.0 && rn <= 0.5 * r0);
                        if !fresh_needed && cfg.reuse_jacobian && keepable {
                            broyden_update(sys, jac, &delta, &r, &rt, n);
                        }
                        u = trial;
                        r = rt;
                        next_ready = ready;
                        accepted = true;
                        break;
                    }
                }
                Ok(_) => {}
                Err(f) => last_failure = Some(f),
            }
            t *= 0.5;
        }
        if !accepted {
            // At round-off level the line search can fail although the point is a solution.
            let t = if norm_inf(&r, n) <= cfg.tol && step_inf <= 1e3 * cfg.tol {
                Termination::Converged
            } else {
                Termination::Stalled
            };
            return report(u, r, it + 1, evaluations, t, last_failure);
        }
        if norm_inf(&r, n) <= cfg.tol && t * step_inf <= cfg.tol {
            return report(
                u,
                r,
                it + 1,
                evaluations,
                Termination::Converged,
                last_failure,
            );
        }
    }
    report(
        u,
        r,
        cfg.max_iterations,
        evaluations,
        Termination::MaxIterations,
        last_failure,
    )
}

/// Solves `jac δ = rhs` on the leading `n × n` block by nalgebra's LU with partial pivoting,
/// at that block's own fixed size (one instance per dimension). The padded `MAX_DIM` matrix
/// gives the same `δ` (its identity rows and columns past `n` take no pivot and no
/// elimination), but its LU did the whole 9 × 9 work: 2 600 instructions a step for the
/// 3 unknowns of a LOCK solve, about a tenth of the solve. `None` when the block
/// is singular or `n` is out of range.
fn solve_leading_block(
    jac: &Matrix,
    rhs: &SVector<f64, MAX_DIM>,
    n: usize,
) -> Option<SVector<f64, MAX_DIM>> {
    // One arm per size: nalgebra's LU bounds (`DimMin`, `ToTypenum`) hold for each literal
    // size but cannot be written for a generic `const N`.
    macro_rules! at {
        ($n:literal) => {{
            let a: SMatrix<f64, $n, $n> = jac.fixed_view::<$n, $n>(0, 0).into_owned();
            let b: SVector<f64, $n> = rhs.fixed_rows::<$n>(0).into_owned();
            let x = a.lu().solve(&b)?;
            let mut out = SVector::<f64, MAX_DIM>::zeros();
            out.fixed_rows_mut::<$n>(0).copy_from(&x);
            Some(out)
        }};
    }
    match n {
        1 => at!(1),
        2 => at!(2),
        3 => at!(3),
        4 => at!(4),
        5 => at!(5),
        6 => at!(6),
        7 => at!(7),
        8 => at!(8),
        9 => at!(9),
        _ => None,
    }
}

/// A chord system (model §5.5 \[D\]): the residuals of `fine`, and as its Jacobian the central
/// differences of `coarse`, a cheaper model of the same equations in the same unknowns (for the
/// Janosi–Hanamoto laws: the same integrals on a coarse quadrature). Newton on it converges
/// linearly at the rate of the two Jacobians' relative difference, at one `fine` evaluation per
/// step. When a `coarse` column cannot be evaluated on either side, it reports no Jacobian and
/// Newton takes `fine`'s differences for that step.
pub struct Chord<'a, F, C> {
    /// The system whose root is sought.
    pub fine: &'a F,
    /// Its cheap model, which gives the Jacobian.
    pub coarse: &'a C,
    /// Relative finite-difference step for `coarse`.
    pub fd_step: f64,
    /// `coarse` evaluations so far.
    pub coarse_evaluations: std::cell::Cell<usize>,
}

impl<'a, F, C> Chord<'a, F, C> {
    /// The chord system of `fine` on `coarse`'s differences with step `fd_step`.
    pub fn new(fine: &'a F, coarse: &'a C, fd_step: f64) -> Self {
        Chord {
            fine,
            coarse,
            fd_step,
            coarse_evaluations: std::cell::Cell::new(0),
        }
    }
}

impl<F: System, C: System> System for Chord<'_, F, C> {
    type Failure = F::Failure;
    fn dim(&self) -> usize {
        self.fine.dim()
    }
    fn scale(&self, j: usize) -> f64 {
        self.fine.scale(j)
    }
    fn residual(&self, u: &Vector, r: &mut Vector) -> Result<(), F::Failure> {
        self.fine.residual(u, r)
    }
    fn jacobian_is_exact(&self) -> bool {
        false
    }
    fn jacobian(&self, u: &Vector, jac: &mut Matrix) -> bool {
        if self.coarse.jacobian(u, jac) {
            return true;
        }
        let n = self.coarse.dim();
        // The coarse residual at `u` itself, evaluated once and only if a column needs it.
        let mut r0: Option<Option<Vector>> = None;
        let mut evaluations = 0;
        let mut ok = true;
        for j in 0..n {
            let h = self.fd_step * self.coarse.scale(j);
            let mut centre = || {
                *r0.get_or_insert_with(|| {
                    evaluations += 1;
                    let mut r = [0.0; MAX_DIM];
                    self.coarse.residual(u, &mut r).ok().map(|_| r)
                })
            };
            let mut evals = 0;
            let col = difference_column(self.coarse, u, j, h, &mut centre, &mut evals);
            evaluations += evals;
            let Some(col) = col else {
                ok = false;
                break;
            };
            for i in 0..n {
                jac[(i, j)] = col[i];
            }
        }
        self.coarse_evaluations
            .set(self.coarse_evaluations.get() + evaluations);
        ok
    }
}

/// Column `j` of `sys`'s Jacobian at `u` by central differences with step `h`, one-sided
/// against `centre()` (the residual at `u`) where one neighbour cannot be evaluated; `None`
/// where neither can, or the centre is needed and cannot be. `evaluations` counts the
/// neighbours' residual calls (the centre's are the caller's to count).
fn difference_column<S: System>(
    sys: &S,
    u: &Vector,
    j: usize,
    h: f64,
    centre: &mut dyn FnMut() -> Option<Vector>,
    evaluations: &mut usize,
) -> Option<Vector> {
    let mut up = *u;
    up[j] += h;
    let mut dn = *u;
    dn[j] -= h;
    let (mut rp, mut rm) = ([0.0; MAX_DIM], [0.0; MAX_DIM]);
    let okp = sys.residual(&up, &mut rp).is_ok();
    let okm = sys.residual(&dn, &mut rm).is_ok();
    *evaluations += 2;
    let (a, b, step) = match (okp, okm) {
        (true, true) => (rp, rm, 2.0 * h),
        (false, false) => return None,
        (true, false) => (rp, centre()?, h),
        (false, true) => (centre()?, rm, h),
    };
    let mut col = [0.0; MAX_DIM];
    for i in 0..sys.dim() {
        col[i] = (a[i] - b[i]) / step;
    }
    Some(col)
}

/// Broyden's ("good") rank-one update after the step `Δu` (residual `r` → `rt`), in the
/// scaled unknowns so that angles and forces weigh alike:
/// `J ← J + (Δr − J Δu) (W Δu)ᵀ / (Δuᵀ W Δu)`, `W = diag(1/scale²)`.
fn broyden_update<S: System>(
    sys: &S,
    jac: &mut Matrix,
    delta: &SVector<f64, MAX_DIM>,
    r: &Vector,
    rt: &Vector,
    n: usize,
) {
    let w: Vec<f64> = (0..n)
        .map(|j| 1.0 / (sys.scale(j) * sys.scale(j)))
        .collect();
    let denom: f64 = (0..n).map(|j| w[j] * delta[j] * delta[j]).sum();
    if !(denom > 0.0 && denom.is_finite()) {
        return;
    }
    for i in 0..n {
        let jd: f64 = (0..n).map(|j| jac[(i, j)] * delta[j]).sum();
        let miss = (rt[i] - r[i]) - jd;
        for j in 0..n {
            jac[(i, j)] += miss * w[j] * delta[j] / denom;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    struct Rosen;
    impl System for Rosen {
        type Failure = ();
        fn dim(&self) -> usize {
            2
        }
        fn scale(&self, _: usize) -> f64 {
            1.0
        }
        fn residual(&self, u: &Vector, r: &mut Vector) -> Result<(), ()> {
            r[0] = 10.0 * (u[1] - u[0] * u[0]);
            r[1] = 1.0 - u[0];
            Ok(())
        }
    }

    #[test]
    fn converges_on_rosenbrock_system() {
        let mut u0 = [0.0; MAX_DIM];
        u0[0] = -1.2;
        u0[1] = 1.0;
        let rep = solve(&Rosen, &u0, &NewtonConfig::default());
        assert_eq!(rep.termination, Termination::Converged);
        assert!((rep.u[0] - 1.0).abs() < 1e-9 && (rep.u[1] - 1.0).abs() < 1e-9);
    }

    /// Rosenbrock's system with its exact Jacobian, fused with the residuals or not, counting
    /// the separate Jacobian calls.
    struct RosenExact {
        fused: bool,
        jacobian_calls: std::cell::Cell<usize>,
    }
    impl RosenExact {
        fn jac_at(u: &Vector, jac: &mut Matrix) {
            jac[(0, 0)] = -20.0 * u[0];
            jac[(0, 1)] = 10.0;
            jac[(1, 0)] = -1.0;
            jac[(1, 1)] = 0.0;
        }
    }
    impl System for RosenExact {
        type Failure = ();
        fn dim(&self) -> usize {
            2
        }
        fn scale(&self, _: usize) -> f64 {
            1.0
        }
        fn residual(&self, u: &Vector, r: &mut Vector) -> Result<(), ()> {
            Rosen.residual(u, r)
        }
        fn jacobian(&self, u: &Vector, jac: &mut Matrix) -> bool {
            self.jacobian_calls.set(self.jacobian_calls.get() + 1);
            Self::jac_at(u, jac);
            true
        }
        fn residual_with_jacobian(
            &self,
            u: &Vector,
            r: &mut Vector,
            jac: &mut Matrix,
        ) -> Result<bool, ()> {
            Rosen.residual(u, r)?;
            if self.fused {
                Self::jac_at(u, jac);
            }
            Ok(self.fused)
        }
    }

    /// A system that gives its Jacobian with the residuals is never asked for it separately,
    /// and Newton takes exactly the iterates it takes with separate Jacobians.
    #[test]
    fn fused_jacobian_is_used_and_changes_no_iterate() {
        let mut u0 = [0.0; MAX_DIM];
        u0[0] = -1.2;
        u0[1] = 1.0;
        let run = |fused| {
            let sys = RosenExact {
                fused,
                jacobian_calls: std::cell::Cell::new(0),
            };
            let rep = solve(&sys, &u0, &NewtonConfig::default());
            (rep, sys.jacobian_calls.get())
        };
        let (plain, plain_calls) = run(false);
        let (fused, fused_calls) = run(true);
        assert_eq!(plain.termination, Termination::Converged);
        assert_eq!(fused_calls, 0, "the fused Jacobian was not used");
        assert_eq!(plain_calls, plain.iterations + 1);
        assert_eq!(fused.iterations, plain.iterations);
        assert_eq!(fused.evaluations, plain.evaluations);
        assert_eq!(fused.u.map(f64::to_bits), plain.u.map(f64::to_bits));
        // A seed kept with `reuse_jacobian` is not replaced by a fused one.
        let sys = RosenExact {
            fused: true,
            jacobian_calls: std::cell::Cell::new(0),
        };
        let mut seed = Matrix::identity();
        RosenExact::jac_at(&u0, &mut seed);
        let cfg = NewtonConfig {
            reuse_jacobian: true,
            ..NewtonConfig::default()
        };
        let (rep, _) = solve_seeded(&sys, &u0, Some(&seed), &cfg);
        assert_eq!(rep.termination, Termination::Converged);
    }

    /// Evaluations a system makes inside its Jacobian count in the report: a Rosenbrock
    /// system that says each Jacobian cost three evaluations reports three more per Jacobian
    /// than the same system without them, over the same iterates; and a count the system had
    /// before the solve is not charged to it.
    #[test]
    fn evaluations_inside_jacobians_are_counted() {
        struct Charged(RosenExact, usize);
        impl System for Charged {
            type Failure = ();
            fn dim(&self) -> usize {
                2
            }
            fn scale(&self, _: usize) -> f64 {
                1.0
            }
            fn residual(&self, u: &Vector, r: &mut Vector) -> Result<(), ()> {
                self.0.residual(u, r)
            }
            fn jacobian(&self, u: &Vector, jac: &mut Matrix) -> bool {
                self.0.jacobian(u, jac)
            }
            fn jacobian_evaluations(&self) -> usize {
                self.1 + 3 * self.0.jacobian_calls.get()
            }
        }
        let mut u0 = [0.0; MAX_DIM];
        u0[0] = -1.2;
        u0[1] = 1.0;
        let exact = || RosenExact {
            fused: false,
            jacobian_calls: std::cell::Cell::new(0),
        };
        let plain = solve(&exact(), &u0, &NewtonConfig::default());
        let sys = Charged(exact(), 40);
        let charged = solve(&sys, &u0, &NewtonConfig::default());
        let calls = sys.0.jacobian_calls.get();
        assert_eq!(charged.termination, Termination::Converged);
        assert!(calls > 0);
        assert_eq!(charged.u.map(f64::to_bits), plain.u.map(f64::to_bits));
        assert_eq!(charged.evaluations, plain.evaluations + 3 * calls);
    }

    /// The leading block's solve is the padded matrix's solve: the same `δ` for every
    /// dimension, with pivoting (a zero leading entry), and `None` for a singular block.
    #[test]
    fn leading_block_solve_matches_the_padded_lu() {
        for n in 1..=MAX_DIM {
            let mut jac = Matrix::identity();
            let mut rhs = SVector::<f64, MAX_DIM>::zeros();
            for i in 0..n {
                rhs[i] = 1.0 + i as f64 * 0.37;
                for j in 0..n {
                    // Diagonally weak, zero at (0, 0): row exchanges are needed.
                    jac[(i, j)] = if i == 0 && j == 0 {
                        0.0
                    } else {
                        ((i * 7 + j * 3) % 11) as f64 - 4.5 + if i == j { 0.5 } else { 0.0 }
                    };
                }
            }
            let block = solve_leading_block(&jac, &rhs, n);
            let padded = jac.lu().solve(&rhs);
            match (block, padded) {
                (Some(b), Some(p)) => {
                    for i in 0..MAX_DIM {
                        assert!(
                            (b[i] - p[i]).abs() <= 1e-12 * (1.0 + p[i].abs()),
                            "{n}: {i}"
                        );
                    }
                    // And it solves the system.
                    let r = jac * b - rhs;
                    assert!(r.amax() < 1e-10, "{n}: residual {}", r.amax());
                }
                (None, None) => assert_eq!(n, 1, "only the 1 x 1 zero block is singular"),
                (b, p) => panic!("{n}: {b:?} vs {p:?}"),
            }
        }
        let mut singular = Matrix::identity();
        for i in 0..3 {
            for j in 0..3 {
                singular[(i, j)] = (i + j) as f64;
            }
        }
        let rhs = SVector::<f64, MAX_DIM>::repeat(1.0);
        assert!(solve_leading_block(&singular, &rhs, 3).is_none());
        assert!(solve_leading_block(&singular, &rhs, 0).is_none());
        assert!(solve_leading_block(&singular, &rhs, 10).is_none());
    }

    struct NoRoot;
    impl System for NoRoot {
        type Failure = ();
        fn dim(&self) -> usize {
            1
        }
        fn scale(&self, _: usize) -> f64 {
            1.0
        }
        fn residual(&self, u: &Vector, r: &mut Vector) -> Result<(), ()> {
            r[0] = u[0] * u[0] + 1.0;
            Ok(())
        }
    }

    #[test]
    fn reports_failure_without_panicking() {
        let rep = solve(&NoRoot, &[0.5; MAX_DIM], &NewtonConfig::default());
        assert_ne!(rep.termination, Termination::Converged);
        assert!(rep.iterations <= 50);
    }
}
