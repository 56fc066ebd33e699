//! The articulated vehicle's equilibrium system: unknowns, residuals (model §5.1–5.3) and the
//! whole-vehicle balance post-check (§5.5(5)). Canonical left turn.

use crate::model::inputs::{AzimuthMode, Closure, GRAVITY, Problem, Steer, Turn};
use crate::model::physics::friction::{Friction, Law, Slip};
use crate::model::physics::kinematics::{
    self, cg_acceleration_of, rear_velocity, rear_velocity_by, rot, rot_by,
};
use crate::model::physics::loads::LoadFailure;
use crate::model::physics::track::{self, TrackForces, UnitModel, UnitState};
use crate::model::solver::newton::{MAX_DIM, Matrix, NewtonConfig, System, Vector};

/// Why one evaluation of the residuals failed (model §5.5(2)): the iterate is rejected.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum EvalFailure {
    /// Unit `k` (0 front, 1 rear) has no admissible load distribution.
    Load(usize, LoadFailure),
    /// Mode B: `|Y_1| ≥ R` (no front-unit position on the circle); curvature mode: a drift
    /// angle `|δ_1| ≥ 89°` (the vehicle slides sideways); either: `|β| ≥ 89°` (the units would
    /// fold onto each other: no physical articulated pair; without this a warm start from a
    /// distant radius can converge to a spurious `β` near 180° + the true one).
    Geometry,
}

/// How far (in each unknown's scale) the iterate may move from where the β column's load part
/// was differenced before it is taken afresh (`EquilibriumSystem::difference_beta_column`).
/// Measured on the straight FJH `paper` solve (exact azimuth, the bench's problem over side slopes
/// of 10–20°, the mean of 5 000 solves): a reach of 0.1, 0.3, 1 and 3 took 13.9, 13.9, 12.9 and 12.8
/// evaluations a solve, against 15.9 with Broyden's update alone and 21.7 with the part
/// differenced at every Jacobian.
pub const BETA_LOAD_PART_REACH: f64 = 1.0;

/// The steer input, canonical sign (β > 0).
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Mode {
    /// β given, rad.
    Articulation(f64),
    /// `R_1` given, m.
    Radius(f64),
    /// Curvature `κ = 1/R_1 ≥ 0` given, 1/m (terrain §1; 0 is straight travel). Unknowns
    /// `β`, the drift angle `δ_1` and belt speeds per unit speed less 1, `ν_i − 1 = v_i/v − 1`
    /// (SLIP: the slip).
    Curvature(f64),
}

/// The equilibrium system of one solve (model §5): everything fixed for it, resolved from a
/// [`Problem`] (mirrored for right turns), with its unknowns, residuals and Jacobian.
#[derive(Debug, Clone)]
pub struct EquilibriumSystem {
    /// The canonical (left-turn) problem.
    pub problem: Problem,
    /// The two units' constants.
    pub units: [UnitModel; 2],
    /// Heading `θ` in [0, 2π), rad.
    pub theta: f64,
    /// Steer input.
    pub mode: Mode,
    /// `g cos α`, m/s².
    pub g_normal: f64,
    /// `g sin α`, m/s².
    pub g_slope: f64,
    /// `J`, `M_J` eliminated from the front-unit equations (possible when χ = 0).
    pub eliminate: bool,
    /// Number of closure parameters in the unknown vector.
    pub closure_params: usize,
    /// Number of unknowns.
    pub dim: usize,
    /// Kinematic front radius at the input β (mode A) or the given radius (mode B), m.
    pub r_ref: f64,
    /// Load state of each unit when it does not depend on the unknowns.
    pub fixed: [Option<Result<UnitState, LoadFailure>>; 2],
    /// Use the Coulomb closed-form Jacobian as an approximate Jacobian for the Janosi–Hanamoto
    /// laws (a chord iteration: each step costs one quadrature evaluation).
    pub approximate_jacobian: bool,
    /// Difference every column of the Jacobian even where a closed form applies (the
    /// solver's fallback where the closed form's Newton did not converge).
    pub differenced_jacobian: bool,
    /// The last load state of each unit with the loads it was computed from (bits of
    /// `f` and the joint force): Newton's finite-difference columns that move only slip
    /// unknowns (drift, belt speeds) leave the loads as they were, and the state (pressures,
    /// sinkage, the bulldozing wedge's minimum) is the dearest part of an evaluation.
    /// (`RefCell`, not `Cell`: a `Cell` of it is read by copying it whole, about 380 bytes,
    /// to compare a key of 32; profiles of the straight solve had such copies at 17 %.)
    state_memo: [std::cell::RefCell<Option<StateMemo>>; 2],
    /// The last evaluation with the bits of the iterate it was taken at: a solve ends by
    /// evaluating its converged point, which Newton's line search has just evaluated (one
    /// whole quadrature of four tracks saved per Janosi–Hanamoto solve). A clone starts
    /// without it: clones are made to change settings (the coarse quadrature, the chord's
    /// Jacobian), and a clone's evaluations must be its own.
    eval_memo: EvalMemo,
    /// `sin β`, `cos β` of the last articulation asked, with its bits: an evaluation rotates
    /// by the same β in the decoding, the loads, the residuals and every Jacobian column
    /// (about ten `sin_cos` of one angle). A pure function of its key, so a clone
    /// may keep it.
    beta_trig: std::cell::Cell<(u64, f64, f64)>,
    /// In-plane gravity of each unit with the bits of the heading it was taken at: the
    /// headings change only with β, and not at all in mode A or with the paper's azimuth.
    gravity_memo: [std::cell::Cell<(u64, [f64; 2])>; 2],
    /// Evaluations made inside the Jacobian so far ([`System::jacobian_evaluations`]).
    jacobian_evaluations: std::cell::Cell<usize>,
    /// The β column's load part (its central difference less the closed form's column, whose
    /// rear loads stood still) and the iterate where it was differenced
    /// (`EquilibriumSystem::difference_beta_column`).
    beta_load_part: std::cell::Cell<Option<(Vector, Vector)>>,
}

/// The one-entry memo of [`EquilibriumSystem::evaluate`]: the iterate's bits and its
/// evaluation. Cloning gives an empty memo. A `RefCell`, so that the key is compared and the
/// residuals read in place: a `Cell` is read by copying the whole entry (1.3 kB) and written
/// by swapping it out, three copies of it per evaluation.
#[derive(Debug, Default)]
struct EvalMemo(std::cell::RefCell<Option<([u64; MAX_DIM], Eval)>>);

impl Clone for EvalMemo {
    fn clone(&self) -> Self {
        EvalMemo::default()
    }
}

/// A unit's load state with the bits of the loads (`f`, joint force) it was computed from.
type StateMemo = ([u64; 4], UnitState);

/// The turn the unknowns describe: its kinematics, belt speeds and joint forces.
///
/// The kinematics are kept in the velocity form of terrain §1, finite at every curvature:
/// the turning centre `(X_k, Y_k) = (−ŵ_k, û_k)/κ` and the belts' `λ_i = ν_i/κ` exist only for
/// `κ > 0` ([`TurnState::centre`], [`TurnState::lambda`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TurnState {
    /// Curvature of the path of `O_1`, `κ = 1/R_1`, 1/m (0: straight travel).
    pub kappa: f64,
    /// Velocity of each unit's centre `O_k` per unit speed of `O_1`, unit-k axes:
    /// `(û_k, ŵ_k) = κ (Y_k, −X_k)`; the front unit's is `(sin δ_1, cos δ_1)`.
    pub velocity: [[f64; 2]; 2],
    /// Articulation β, rad.
    pub beta: f64,
    /// Belt speeds per unit speed of `O_1`, `ν_i = v_i/v = κ λ_i`, tracks 1–4.
    pub belt: [f64; 4],
    /// Each belt's speed over that of its unit's centre along the unit's axis, `ν_i − ŵ_k`,
    /// per unit speed of `O_1`, kept to its own digits ([`Slip::excess`]).
    pub excess: [f64; 4],
    /// Joint force on the front unit `J`, front axes, N.
    pub joint: [f64; 2],
    /// Steering moment on the front unit `M_J`, N m.
    pub m_j: f64,
}

impl TurnState {
    /// Turning centre `(X_k, Y_k)` of unit `k` in its axes, m; `None` on straight travel.
    pub fn centre(&self, k: usize) -> Option<[f64; 2]> {
        let [u, w] = self.velocity[k];
        (self.kappa > 0.0).then(|| [-w / self.kappa, u / self.kappa])
    }

    /// Front radius `R_1 = 1/κ`, m; `None` on straight travel.
    pub fn radius(&self) -> Option<f64> {
        (self.kappa > 0.0).then(|| 1.0 / self.kappa)
    }

    /// `λ_i = v_i/Ω` of track `i`, m; `None` on straight travel.
    pub fn lambda(&self, i: usize) -> Option<f64> {
        (self.kappa > 0.0).then(|| self.belt[i] / self.kappa)
    }

    /// Drift angle `δ_k` of unit `k`: the direction of `O_k`'s velocity from the unit's
    /// forward axis, + to the right (model §6.2 `side_slip_deg`), rad.
    pub fn drift(&self, k: usize) -> f64 {
        let [u, w] = self.velocity[k];
        u.atan2(w)
    }

    /// Slip state of track `i` (0–3) per unit speed of `O_1`.
    pub fn slip(&self, i: usize) -> Slip {
        let [u, w] = self.velocity[i / 2];
        Slip {
            kappa: self.kappa,
            u,
            w,
            nu: self.belt[i],
            excess: self.excess[i],
        }
    }
}

/// The inputs of the unit loads at one configuration (see [`EquilibriumSystem::load_inputs`]).
#[derive(Debug, Clone, Copy)]
pub struct LoadInputs {
    /// Yaw rate Ω, rad/s.
    pub omega: f64,
    /// Yaw acceleration ε, rad/s².
    pub eps: f64,
    /// Unit headings used for gravity `ψ_k`, rad.
    pub psi: [f64; 2],
    /// CG accelerations used in the loads (model), unit axes, m/s².
    pub a_g: [[f64; 2]; 2],
    /// Effective in-plane gravity per unit mass `f = g − a_G`, unit axes, m/s².
    pub f: [[f64; 2]; 2],
    /// Joint force entering each unit's loads (zero without joint load transfer), unit axes, N.
    pub joint: [[f64; 2]; 2],
}

/// One full evaluation at an iterate.
#[derive(Debug, Clone, Copy)]
pub struct Eval {
    /// Decoded unknowns (with `J`, `M_J` from the elimination where used).
    pub cfg: TurnState,
    /// Unit headings used for gravity `ψ_k`, rad.
    pub psi: [f64; 2],
    /// Yaw rate Ω and yaw acceleration ε.
    pub omega: f64,
    /// Yaw acceleration ε, rad/s².
    pub eps: f64,
    /// CG accelerations used in the loads (model), unit axes, m/s².
    pub a_g: [[f64; 2]; 2],
    /// Load-dependent states.
    pub states: [UnitState; 2],
    /// Ground forces on tracks 1–4.
    pub tracks: [TrackForces; 4],
    /// External in-plane force on each unit without the joint, unit axes, N.
    pub external: [[f64; 3]; 2],
    /// Scaled residuals.
    pub residual: Vector,
}

impl EquilibriumSystem {
    /// Resolves a validated problem (mirroring right turns, model §2.6).
    pub fn new(p: &Problem) -> EquilibriumSystem {
        let mut problem = *p;
        if matches!(p.operating_point.steer, Steer::Curvature(k) if k == 0.0) {
            // Straight travel has no side to turn to: the left convention (terrain §1).
            problem.operating_point.turn = Turn::Left;
        }
        if problem.operating_point.turn == Turn::Right {
            problem.vehicle = p.vehicle.mirrored();
        }
        let v = &problem.vehicle;
        let m = &problem.model;
        let soil = problem.terrain.soil;
        let alpha = problem.terrain.slope;
        let unit = |u: &crate::model::inputs::UnitParams| UnitModel {
            mass: u.mass,
            yaw_inertia: u.yaw_inertia,
            cg_height: u.cg_height,
            cg_offset: [u.cg_lateral_offset, u.cg_longitudinal_offset],
            length: v.track.contact_length,
            width: v.track.width,
            gauge: v.track.gauge,
            mu2: v.track.internal_resistance,
            joint_height: if m.joint_load_transfer {
                v.joint.height
            } else {
                0.0
            },
            soil,
            law: track::law(m.shear_law, &soil),
            bulldozing: m.bulldozing && !soil.rigid,
            compaction: m.compaction && !soil.rigid,
            sinkage_mode: m.sinkage_mode,
            wedge_blend: if matches!(p.operating_point.steer, Steer::Curvature(k) if k == 0.0) {
                track::STRAIGHT_WEDGE_BLEND
            } else {
                track::WEDGE_DRIFT_BLEND
            },
            quadrature: None,
        };
        let units = [unit(&v.front), unit(&v.rear)];
        let theta = p.operating_point.heading.rem_euclid(std::f64::consts::TAU);
        let (l1, l2) = (v.front.joint_distance, v.rear.joint_distance);
        let (mode, r_ref) = match p.operating_point.steer {
            Steer::Articulation(b) => (
                Mode::Articulation(b),
                kinematics::kinematic_radius(b, l1, l2),
            ),
            Steer::Radius(r) => (Mode::Radius(r), r),
            Steer::Curvature(k) => (
                Mode::Curvature(k),
                if k > 0.0 { 1.0 / k } else { f64::INFINITY },
            ),
        };
        let eliminate = !m.joint_load_transfer;
        let closure_params = match m.closure {
            Closure::Diff => 3,
            _ => 1,
        };
        let dim = 2 + closure_params + if eliminate { 0 } else { 3 };
        let mut s = EquilibriumSystem {
            problem,
            units,
            theta,
            mode,
            g_normal: GRAVITY * alpha.cos(),
            g_slope: GRAVITY * alpha.sin(),
            eliminate,
            closure_params,
            dim,
            r_ref,
            fixed: [None, None],
            approximate_jacobian: false,
            differenced_jacobian: false,
            state_memo: Default::default(),
            eval_memo: Default::default(),
            beta_trig: std::cell::Cell::new((f64::NAN.to_bits(), f64::NAN, f64::NAN)),
            gravity_memo: std::array::from_fn(|_| {
                std::cell::Cell::new((f64::NAN.to_bits(), [f64::NAN; 2]))
            }),
            jacobian_evaluations: std::cell::Cell::new(0),
            beta_load_part: std::cell::Cell::new(None),
        };
        // Loads are fixed when nothing in them depends on the unknowns.
        let op = &problem.operating_point;
        let loads_fixed = op.acceleration == 0.0 && !m.centripetal && !m.joint_load_transfer;
        if loads_fixed {
            let psi2_fixed =
                matches!(mode, Mode::Articulation(_)) || m.azimuth_mode == AzimuthMode::Paper;
            let beta = match mode {
                Mode::Articulation(b) => b,
                Mode::Radius(_) | Mode::Curvature(_) => 0.0,
            };
            let psi = s.headings(beta);
            s.fixed[0] = Some(s.units[0].state(s.g_normal, s.gravity(psi[0]), [0.0; 2]));
            if psi2_fixed {
                s.fixed[1] = Some(s.units[1].state(s.g_normal, s.gravity(psi[1]), [0.0; 2]));
            }
        }
        s
    }

    /// Joint distances `(l1, l2)`, m.
    pub fn arms(&self) -> (f64, f64) {
        (
            self.problem.vehicle.front.joint_distance,
            self.problem.vehicle.rear.joint_distance,
        )
    }

    /// Headings used for gravity (model §2.1).
    pub fn headings(&self, beta: f64) -> [f64; 2] {
        kinematics::headings(
            self.theta,
            beta,
            self.problem.model.azimuth_mode == AzimuthMode::Exact,
        )
    }

    /// In-plane gravity per unit mass in unit axes at heading ψ, (L1), m/s².
    pub fn gravity(&self, psi: f64) -> [f64; 2] {
        let (s, c) = psi.sin_cos();
        [-self.g_slope * s, -self.g_slope * c]
    }

    /// [`EquilibriumSystem::gravity`] of unit `k` at `psi`, kept for the next call at the same
    /// heading (the same bits: the value is the function's).
    fn unit_gravity(&self, k: usize, psi: f64) -> [f64; 2] {
        let (key, g) = self.gravity_memo[k].get();
        if key == psi.to_bits() {
            return g;
        }
        let g = self.gravity(psi);
        self.gravity_memo[k].set((psi.to_bits(), g));
        g
    }

    /// `(sin β, cos β)`, kept for the next call with the same β (the same bits).
    fn beta_sin_cos(&self, beta: f64) -> (f64, f64) {
        let (key, s, c) = self.beta_trig.get();
        if key == beta.to_bits() {
            return (s, c);
        }
        let (s, c) = beta.sin_cos();
        self.beta_trig.set((beta.to_bits(), s, c));
        (s, c)
    }

    /// Kinematic initial guess (model §5.5(1)); in curvature mode no drift (`δ_1 = 0`) and the
    /// belts at the no-skid speeds, so straight travel starts from pure rolling.
    pub fn initial_guess(&self) -> Vector {
        let (l1, l2) = self.arms();
        let mut u = [0.0; MAX_DIM];
        let kinematic_beta = |r: f64| {
            kinematics::kinematic_articulation(r, l1, l2)
                .unwrap_or(crate::model::inputs::MAX_ARTICULATION_INPUT)
        };
        let (kappa, beta) = match self.mode {
            Mode::Articulation(b) => {
                u[0] = -self.r_ref;
                (1.0 / self.r_ref, b)
            }
            Mode::Radius(r) => {
                let b = kinematic_beta(r);
                u[0] = b;
                (1.0 / r, b)
            }
            Mode::Curvature(k) => {
                let b = if k > 0.0 {
                    kinematic_beta(1.0 / k)
                } else {
                    0.0
                };
                u[0] = b;
                (k, b)
            }
        };
        u[1] = 0.0;
        // The closure's unknowns at the no-skid belt speeds `ν_i = κ x_i + ŵ_k` (λ_i = ν_i/κ).
        let half_b = self.problem.vehicle.track.gauge / 2.0;
        let w1 = 1.0;
        let w2 = rear_velocity([0.0, 1.0], kappa, beta, l1, l2)[1];
        // Curvature mode's unknowns are `ν_i − 1` ([`EquilibriumSystem::decode`]); the rear
        // no-skid speed less 1 is `−(1 − ŵ_2)`, here at δ_1 = 0.
        let (sb, cb) = self.beta_sin_cos(beta);
        let w2_less_1 = -(sb * sb / (1.0 + cb) - kappa * l1 * sb);
        let per = |nu: f64, nu_less_1: f64| match self.mode {
            Mode::Curvature(_) => nu_less_1,
            _ => nu / kappa,
        };
        match self.problem.model.closure {
            Closure::Lock => u[2] = per(w1, 0.0),
            Closure::Diff => {
                u[2] = per(w1 - kappa * half_b, -kappa * half_b);
                u[3] = per(w1 + kappa * half_b, kappa * half_b);
                u[4] = per(w2 - kappa * half_b, w2_less_1 - kappa * half_b);
            }
            Closure::Slip => u[2] = 0.0,
            Closure::Prescribed(_) => u[2] = per(w1 - kappa * half_b, -kappa * half_b),
        }
        u
    }

    /// PRESCRIBED belt ratios: the kinematic guess with each track in turn at its no-skid
    /// speed `ν_i = κ x_i + ŵ_k` (the first is [`EquilibriumSystem::initial_guess`]), and the
    /// others following their ratios; empty for the other closures. Under COULOMB the
    /// tracks that slide by a finite fraction of the speed give their whole `μ W` whatever the
    /// slip, so from a start where the wrong tracks slide the residual is flat in the belt
    /// speed over the whole range between, and Newton cannot cross it.
    pub fn prescribed_starts(&self) -> Vec<Vector> {
        let Closure::Prescribed(rho) = self.problem.model.closure else {
            return Vec::new();
        };
        let guess = self.initial_guess();
        let (l1, _) = self.arms();
        let kappa = match self.mode {
            Mode::Articulation(_) | Mode::Radius(_) => 1.0 / self.r_ref,
            Mode::Curvature(k) => k,
        };
        let (sb, cb) = self.beta_sin_cos(guess[0]);
        let beta_guess = !matches!(self.mode, Mode::Articulation(_));
        // ŵ_k − 1 at the kinematic guess (δ_1 = 0), as in `initial_guess`.
        let w_less_1 = [
            0.0,
            if beta_guess {
                -(sb * sb / (1.0 + cb) - kappa * l1 * sb)
            } else {
                0.0
            },
        ];
        let lines = track::track_lines(self.problem.vehicle.track.gauge);
        let ratio = [1.0, rho[0], rho[1], rho[2]];
        (0..4)
            .map(|i| {
                let mut u = guess;
                // ν_1 = ν_i/ρ_i; curvature mode carries ν_1 − 1, modes A and B λ_1 = ν_1/κ.
                let less_1 = (w_less_1[i / 2] + kappa * lines[i % 2] + (1.0 - ratio[i])) / ratio[i];
                u[2] = match self.mode {
                    Mode::Curvature(_) => less_1,
                    _ => (1.0 + less_1) / kappa,
                };
                u
            })
            .collect()
    }

    /// PRESCRIBED belt ratios: the kinematic guess with the belts' common speed (the first
    /// track's, `u[2]`) where the whole vehicle's tractive and resisting forces balance along
    /// the front unit's axis, found between the [`EquilibriumSystem::prescribed_starts`] (and
    /// as far beyond them as they spread) by regula falsi; `None` for the other closures or
    /// where the balance has no sign change there. The sum grows with the belt speed, every
    /// track pulling harder as its belt runs faster, so the balance picks which tracks run near
    /// their no-skid speed and which slide by the fraction of the speed the ratios impose:
    /// under COULOMB both happen, and Newton cannot cross from one to the other (see
    /// `prescribed_starts`).
    /// Returns the start (if any) and the evaluations it took.
    pub fn prescribed_balanced_start(&self) -> (Option<Vector>, usize) {
        let evaluations = std::cell::Cell::new(0);
        let start = self.balanced_start(&evaluations);
        (start, evaluations.get())
    }

    fn balanced_start(&self, evaluations: &std::cell::Cell<usize>) -> Option<Vector> {
        let starts = self.prescribed_starts();
        let first = *starts.first()?;
        let (lo, hi) = starts
            .iter()
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), u| {
                (a.min(u[2]), b.max(u[2]))
            });
        let widen = (hi - lo).max(1e-6 * self.scale_of(2));
        let at = |x: f64| {
            let mut u = first;
            u[2] = x;
            u
        };
        let balance = |x: f64| -> Option<f64> {
            evaluations.set(evaluations.get() + 1);
            let ev = self.evaluate(&at(x)).ok()?;
            let rear = rot_by(
                (-ev.cfg.beta.sin(), ev.cfg.beta.cos()),
                [ev.external[1][0], ev.external[1][1]],
            );
            Some(ev.external[0][1] + rear[1])
        };
        // Regula falsi with the Illinois halving (a bracketing scalar root of a monotone,
        // piecewise smooth function in a dozen evaluations; no crate here offers it).
        let (mut a, mut b) = (lo - widen, hi + widen);
        let (mut fa, mut fb) = (balance(a)?, balance(b)?);
        if fa * fb > 0.0 {
            return None;
        }
        // A millimetre of the tracks' IC offsets: `κ` mm of belt speed per unit speed in
        // curvature mode, a millimetre of `λ` in modes A and B.
        let l = self.units[0].length;
        let tol = match self.mode {
            Mode::Curvature(k) => 1e-3 * k * l,
            _ => 1e-3 * l,
        }
        .max(4.0 * f64::EPSILON * a.abs().max(b.abs()));
        let mut side = 0;
        for _ in 0..40 {
            let x = (a * fb - b * fa) / (fb - fa);
            let fx = balance(x)?;
            if fx * fb < 0.0 {
                (a, fa) = (b, fb);
                side = 0;
            } else {
                fa *= if side == 1 { 0.5 } else { 1.0 };
                side = 1;
            }
            (b, fb) = (x, fx);
            if (b - a).abs() <= tol || fx == 0.0 {
                break;
            }
        }
        Some(at(b))
    }

    /// Typical magnitude of unknown `j` (model §5.5(2)). In curvature mode the drift and the
    /// belt speeds are per unit speed: with COULOMB the tracks' ICs stay at the vehicle's own
    /// distances as the radius grows (the Steeds result), so `δ_1` and the slips scale with
    /// `κ L`; the Janosi–Hanamoto laws keep a finite drift and slip at `κ = 0`.
    pub fn scale_of(&self, j: usize) -> f64 {
        let mg = self.units[0].mass * GRAVITY;
        let l = self.units[0].length;
        let r = self.r_ref.max(l);
        let closure = j >= 2 && j < 2 + self.closure_params;
        // COULOMB's slip scale in curvature mode: κ L where the belts follow the turn, and no
        // less than the spread of PRESCRIBED belt ratios, which make the tracks slip by that
        // fraction of the speed however wide the turn.
        let coulomb_scale = |k: f64| {
            let spread = match self.problem.model.closure {
                Closure::Prescribed(rho) => rho.iter().fold(0.0f64, |m, r| m.max((r - 1.0).abs())),
                _ => 0.0,
            };
            (k * l).max(spread).max(1e-12)
        };
        match (self.mode, j) {
            (_, j) if j == 2 + self.closure_params + 2 => mg * l,
            (_, j) if j >= 2 + self.closure_params => mg,
            (Mode::Articulation(_), 0) => r,
            // Under COULOMB a wide turn's articulation, like its drift, is of order κ L: on
            // the scale 0.1 a difference step would move the rear unit's IC by metres, and the
            // convergence test would let β err by a millimetre of IC per 1e-7 1/m.
            (Mode::Curvature(k), 0)
                if self.problem.model.shear_law == crate::model::inputs::ShearLaw::Coulomb =>
            {
                coulomb_scale(k).min(0.1)
            }
            (Mode::Radius(_) | Mode::Curvature(_), 0) => 0.1,
            (Mode::Curvature(k), _) => {
                let coulomb =
                    self.problem.model.shear_law == crate::model::inputs::ShearLaw::Coulomb;
                if coulomb {
                    coulomb_scale(k)
                } else if closure {
                    (k * l).clamp(0.05, 1.0)
                } else {
                    (k * l).clamp(0.05, 0.1)
                }
            }
            (_, 1) => l,
            _ if self.problem.model.closure == Closure::Slip => 1.0,
            _ => r,
        }
    }

    /// Kinematics and belt speeds from the unknowns; an iterate with no physical articulated
    /// pair (mode B: `|Y_1| ≥ R`; curvature mode: `|δ_1| ≥ 89°`; `|β| ≥ 89°`) is an
    /// evaluation failure.
    pub fn decode(&self, u: &Vector) -> Result<TurnState, EvalFailure> {
        let max = crate::model::inputs::MAX_ARTICULATION_INPUT;
        let ok = match self.mode {
            Mode::Radius(r) => u[1].abs() < r && u[0].abs() < max,
            Mode::Curvature(_) => u[1].abs() < max && u[0].abs() < max,
            Mode::Articulation(_) => u[0] != 0.0 || u[1] != 0.0,
        };
        if !ok {
            return Err(EvalFailure::Geometry);
        }
        Ok(self.decode_unchecked(u))
    }

    /// The configuration of the kinematic guess (model §5.5(1)). Always defined, also where the
    /// guess is no physical pair (mode B with `β_kin ≥ 89°`): the pre-checks read loads from it.
    pub fn kinematic_state(&self) -> TurnState {
        self.decode_unchecked(&self.initial_guess())
    }

    /// `1 − ŵ_k` of each unit in curvature mode, without cancellation: the front's is
    /// `1 − cos δ_1`, the rear's (G1: `ŵ_2 = ŵ_1 cos β + (û_1 + κ l_1) sin β`)
    /// `(1 − cos δ_1) + cos δ_1 (1 − cos β) − (û_1 + κ l_1) sin β`.
    fn one_less_w(&self, velocity: &[[f64; 2]; 2], beta: f64, kappa: f64) -> [f64; 2] {
        let (l1, _) = self.arms();
        let [u1, w1] = velocity[0];
        let (sb, cb) = self.beta_sin_cos(beta);
        // 1 − cos x = sin² x/(1 + cos x), for |x| < 90°.
        let front = u1 * u1 / (1.0 + w1);
        let rear = front + w1 * (sb * sb / (1.0 + cb)) - (u1 + kappa * l1) * sb;
        [front, rear]
    }

    fn decode_unchecked(&self, u: &Vector) -> TurnState {
        let (l1, l2) = self.arms();
        // (κ, β, front velocity per unit speed); modes A and B from the turning centre.
        let (kappa, beta, front) = match self.mode {
            Mode::Articulation(b) => {
                let (x1, y1) = (u[0], u[1]);
                let k = 1.0 / x1.hypot(y1);
                (k, b, [k * y1, -k * x1])
            }
            Mode::Radius(r) => {
                let y1 = u[1];
                let x1 = -(r * r - y1 * y1).max(0.0).sqrt();
                let k = 1.0 / r;
                (k, u[0], [k * y1, -k * x1])
            }
            Mode::Curvature(k) => {
                let (s, c) = u[1].sin_cos();
                (k, u[0], [s, c])
            }
        };
        let velocity = [
            front,
            rear_velocity_by(front, kappa, self.beta_sin_cos(beta), l1, l2),
        ];
        let lines = track::track_lines(self.problem.vehicle.track.gauge);
        let w = [velocity[0][1], velocity[1][1]];
        let unit_of = |i: usize| i / 2;
        let line_of = |i: usize| lines[i % 2];
        let (belt, excess) = match (self.mode, self.problem.model.closure) {
            (_, Closure::Slip) => {
                // Equal slip: ν_i = (1 + s)(κ x_i + ŵ_k), the no-skid speed times (1 + s), so
                // ν_i − ŵ_k = s ŵ_k + (1 + s) κ x_i.
                let s = u[2];
                let belt =
                    std::array::from_fn(|i| (1.0 + s) * (kappa * line_of(i) + w[unit_of(i)]));
                let excess =
                    std::array::from_fn(|i| s * w[unit_of(i)] + (1.0 + s) * kappa * line_of(i));
                (belt, excess)
            }
            (Mode::Curvature(_), closure) => {
                // The unknowns are `ν_i − 1` (per unit speed of O_1, whose speed is 1): near
                // straight travel the belts run at about 1 while they slip by about κ L, and
                // `ν_i − ŵ_k = (ν_i − 1) + (1 − ŵ_k)` keeps its digits ([`Slip::excess`]).
                let less_1: [f64; 4] = match closure {
                    Closure::Lock => [u[2]; 4],
                    Closure::Diff => [u[2], u[3], u[4], u[2] + u[3] - u[4]],
                    Closure::Prescribed(rho) => {
                        let a = u[2];
                        [
                            a,
                            rho[0] * a + (rho[0] - 1.0),
                            rho[1] * a + (rho[1] - 1.0),
                            rho[2] * a + (rho[2] - 1.0),
                        ]
                    }
                    Closure::Slip => unreachable!("matched above"),
                };
                let one_less_w = self.one_less_w(&velocity, beta, kappa);
                (
                    less_1.map(|e| 1.0 + e),
                    std::array::from_fn(|i| less_1[i] + one_less_w[unit_of(i)]),
                )
            }
            (_, closure) => {
                // λ_i (modes A, B), ν = κ λ.
                let belt: [f64; 4] = match closure {
                    Closure::Lock => [kappa * u[2]; 4],
                    Closure::Diff => {
                        let [a, b, c] = [u[2], u[3], u[4]].map(|x| kappa * x);
                        [a, b, c, a + b - c]
                    }
                    Closure::Prescribed(rho) => {
                        let a = kappa * u[2];
                        [a, rho[0] * a, rho[1] * a, rho[2] * a]
                    }
                    Closure::Slip => unreachable!("matched above"),
                };
                (belt, std::array::from_fn(|i| belt[i] - w[unit_of(i)]))
            }
        };
        let j0 = 2 + self.closure_params;
        let (joint, m_j) = if self.eliminate {
            ([0.0; 2], 0.0)
        } else {
            ([u[j0], u[j0 + 1]], u[j0 + 2])
        };
        TurnState {
            kappa,
            velocity,
            beta,
            belt,
            excess,
            joint,
            m_j,
        }
    }

    /// What the unit loads depend on at `cfg` (model §3.1–3.3): yaw rate and acceleration, the
    /// gravity headings, each unit's CG acceleration, its effective in-plane gravity per unit
    /// mass `f = g − a_G` and the joint force that enters its loads. The one place these are
    /// assembled, for the residuals and for the classification of a failed solve alike.
    pub fn load_inputs(&self, cfg: &TurnState) -> LoadInputs {
        let op = &self.problem.operating_point;
        let m = &self.problem.model;
        let omega = op.speed * cfg.kappa;
        let eps = op.acceleration * cfg.kappa;
        let psi = self.headings(cfg.beta);
        let joint_on = [
            cfg.joint,
            neg(rot_by(self.beta_sin_cos(cfg.beta), cfg.joint)),
        ];
        let mut a_g = [[0.0; 2]; 2];
        let mut f = [[0.0; 2]; 2];
        let mut joint = [[0.0; 2]; 2];
        for k in 0..2 {
            let um = &self.units[k];
            a_g[k] = cg_acceleration_of(
                um.cg_offset,
                cfg.velocity[k],
                cfg.kappa,
                op.speed,
                op.acceleration,
                m.centripetal,
            );
            let g = self.unit_gravity(k, psi[k]);
            f[k] = [g[0] - a_g[k][0], g[1] - a_g[k][1]];
            if m.joint_load_transfer {
                joint[k] = joint_on[k];
            }
        }
        LoadInputs {
            omega,
            eps,
            psi,
            a_g,
            f,
            joint,
        }
    }

    /// Unit `k`'s load state for the load inputs `li`: the fixed one, or solved (and kept for
    /// the next call with the same loads).
    fn unit_state(&self, k: usize, li: &LoadInputs) -> Result<UnitState, EvalFailure> {
        if let Some(fixed) = &self.fixed[k] {
            return match fixed {
                Ok(st) => Ok(*st),
                Err(f) => Err(EvalFailure::Load(k, *f)),
            };
        }
        let (f, j) = (li.f[k], li.joint[k]);
        let key = [
            f[0].to_bits(),
            f[1].to_bits(),
            j[0].to_bits(),
            j[1].to_bits(),
        ];
        if let Some((seen, st)) = &*self.state_memo[k].borrow()
            && *seen == key
        {
            return Ok(*st);
        }
        let st = self.units[k]
            .state(self.g_normal, f, j)
            .map_err(|e| EvalFailure::Load(k, e))?;
        *self.state_memo[k].borrow_mut() = Some((key, st));
        Ok(st)
    }

    /// How far the ground falls short of holding the whole vehicle at `cfg`'s loads, N (spec
    /// §5.5(5), §5.6). The tracks' shear `S`, the bulldozing forces `b_k x̂_k` (lateral to each
    /// unit, `|b_k| ≤` [`track::GroundCapacity::bulldozing`]) and the in-plane load `V` (compaction
    /// resistances, gravity and inertia of both units; the joint cancels) sum to zero at every
    /// equilibrium, so `|S| ≥ dist(V, {b_1 x̂_1 + b_2 x̂_2})`, and `|S|` is at most the shear
    /// capacity. This returns that distance minus the capacity: positive means no slip state
    /// balances these loads. `None` when a unit has no admissible pressure distribution at
    /// `cfg` (a tip).
    pub fn ground_deficit(&self, cfg: &TurnState) -> Option<f64> {
        let li = self.load_inputs(cfg);
        let mut load = [[0.0; 2]; 2];
        let mut shear = 0.0;
        let mut wedge = [0.0; 2];
        for (k, um) in self.units.iter().enumerate() {
            let st = um.state(self.g_normal, li.f[k], li.joint[k]).ok()?;
            let cap = um.ground_capacity(&st);
            shear += cap.shear;
            wedge[k] = cap.bulldozing;
            let rc: f64 = st.compaction.iter().sum();
            load[k] = [um.mass * li.f[k][0], um.mass * li.f[k][1] - rc];
        }
        // In rear-unit axes (`rot_by(β)` takes front-unit axes to rear-unit axes).
        let sc = self.beta_sin_cos(cfg.beta);
        let front = rot_by(sc, load[0]);
        let v = [front[0] + load[1][0], front[1] + load[1][1]];
        let sides = [rot_by(sc, [wedge[0], 0.0]), [wedge[1], 0.0]];
        Some(distance_to_parallelogram(v, sides) - shear)
    }

    /// How far the ground falls short of holding a turn at `cfg`'s loads, N m (model §4.5, §5.6),
    /// or `None` on straight travel, without the wedge, or where a unit has no admissible
    /// pressure distribution (a tip). Positive means that no slip state holds the turn.
    ///
    /// On a turn (`Ω > 0`) the wedge pushes each strip of a track toward `+x` ahead of the line
    /// `y = Y_k` where its unit's lateral sliding changes sign and toward `−x` behind it: a
    /// lateral force `Σ w sgn(y − Y_k)` (strip weights `w = R'_b dy`,
    /// [`UnitModel::ground_strips`]) with the moment `−Σ w (y − P_y) sgn(y − Y_k)` about a
    /// point `P`. The wedge cannot both cancel its own lateral force and leave the turn free: a
    /// line `Y_k` in the middle of a deep rut resists the rotation with the rut's whole moment,
    /// one beyond it pushes the unit sideways with its whole force. The shear opposes the
    /// sliding (model §4.2, every law): its lateral part changes side on the same line as the
    /// wedge, and its longitudinal part keeps one side along a whole track (the side of
    /// `ξ_i − x_i`, also across the track's width), each at most `τ_max b dy` a strip
    /// ([`UnitModel::ground_strips`]). The joint cancels; gravity, inertia and compaction come
    /// with the loads. So at an equilibrium, for some lines `Y_0`, `Y_1` and sides of the four
    /// tracks' longitudinal shear, the moment about every point `P` of the loads, the wedge and
    /// the shear balances with lateral shears in `[0, τ_max b dy]` on the wedge's side and
    /// longitudinal ones in `[0, τ_max b dy]` on the track's side (the longitudinal arm give or
    /// take `b/2`).
    ///
    /// The search: each unit's `Y_k` runs over the cells between its strips, sorted along the
    /// unit (a line inside a strip is a mixture of the cell's two ends, a smoothed sign a
    /// mixture of steps), and the tracks' sides over their 16 choices; for each, the largest
    /// shortfall over a grid of points `P` (the track lines and beside them, from a contact
    /// length ahead of the vehicle to one behind it, and far points in 16 directions for the
    /// forces), less 2 % of the interval and the loads' moment, which clears the quadrature's
    /// error. The answer is the smallest over the choices. The lines, the sides and each
    /// strip's share of lateral and longitudinal shear are taken free, so this is a necessary
    /// condition of an equilibrium only: positive proves that none exists. (A disc `α² + γ² ≤
    /// 1` for the shares in place of the box barely moves the bound on the census cases and
    /// costs a table per side choice.)
    pub fn turning_deficit(&self, cfg: &TurnState) -> Option<f64> {
        const STRIPS: usize = 2 * track::GROUND_STRIPS;
        if cfg.kappa <= 0.0 || !self.units.iter().any(|u| u.bulldozing && !u.soil.rigid) {
            return None;
        }
        let li = self.load_inputs(cfg);
        let (l1, l2) = self.arms();
        let sc = self.beta_sin_cos(cfg.beta);
        // Unit-2 vectors into unit-1 axes, and O_2 from O_1 (as in `balance_check`).
        let back = (-sc.0, sc.1);
        let r12 = {
            let d = rot_by(back, [0.0, -l2]);
            [d[0], -l1 + d[1]]
        };
        let mut strips = [[track::GroundStrip::default(); STRIPS]; 2];
        let mut given_force = [0.0; 2];
        let mut given_moment = 0.0; // about O_1
        for (k, um) in self.units.iter().enumerate() {
            let st = um.state(self.g_normal, li.f[k], li.joint[k]).ok()?;
            strips[k] = um.ground_strips(&st);
            strips[k].sort_by(|a, b| a.at[1].total_cmp(&b.at[1]));
            // The unit's external load with no shear and no wedge: gravity, inertia and
            // compaction.
            let compaction_only = [0, 1].map(|i| TrackForces {
                rc: st.compaction[i],
                ..TrackForces::default()
            });
            let [fx, fy, moment] = um.external(&st, &compaction_only, li.eps);
            let force = [fx, fy];
            let (force, o) = if k == 0 {
                (force, [0.0, 0.0])
            } else {
                (rot_by(back, force), r12)
            };
            given_force[0] += force[0];
            given_force[1] += force[1];
            given_moment += moment + o[0] * force[1] - o[1] * force[0];
        }
        // The points P, in unit-1 axes.
        const ACROSS: usize = 7;
        const ALONG: usize = 33;
        const FAR: usize = 16;
        const POINTS: usize = ACROSS * ALONG + FAR;
        let lc = self.units[0].length.max(self.units[1].length);
        let gauge = self.problem.vehicle.track.gauge;
        let half_b = 0.5 * self.problem.vehicle.track.width;
        let (y_top, y_bottom) = (lc, -(l1 + l2) - lc);
        let far = 1e4 * (l1 + l2 + lc);
        let point = |n: usize| {
            if n < ACROSS * ALONG {
                let (ix, iy) = ((n / ALONG) as f64 - 3.0, (n % ALONG) as f64);
                [
                    ix * gauge / 2.0,
                    y_top + (y_bottom - y_top) * iy / (ALONG - 1) as f64,
                ]
            } else {
                let a = std::f64::consts::TAU * (n - ACROSS * ALONG) as f64 / FAR as f64;
                [far * a.cos(), far * a.sin()]
            }
        };
        // Per point: the given loads' moment; per unit and line position `a` (strips `j < a`
        // behind the line, the rest ahead), the interval of the lateral forces' moment (the
        // wedge `w`, plus a lateral shear between 0 and `τ_max b dy` the same way); per track,
        // its longitudinal shear's moment `(x_i − P_x) Σ τ_max b dy` (the shear along a track
        // has one sign: `ξ_i − x_i`'s) and the width's slack `Σ τ_max b dy · b/2`.
        let mut given = [0.0; POINTS];
        let mut lateral = vec![[[(0.0, 0.0); STRIPS + 1]; 2]; POINTS];
        let mut along = vec![[[(0.0, 0.0); 2]; 2]; POINTS];
        for n in 0..POINTS {
            let p = point(n);
            given[n] = given_moment - (p[0] * given_force[1] - p[1] * given_force[0]);
            for (k, unit) in strips.iter().enumerate() {
                let pk = if k == 0 {
                    p
                } else {
                    rot_by(sc, [p[0] - r12[0], p[1] - r12[1]])
                };
                let lines = track::track_lines(self.units[k].gauge);
                // A strip pushed +x (ahead of the line) gives −(y − P_y) c, c ∈ [w, w + T].
                let ends = |s: &track::GroundStrip| {
                    let arm = -(s.at[1] - pk[1]);
                    let (e1, e2) = (arm * s.wedge, arm * (s.wedge + s.shear));
                    (e1.min(e2), e1.max(e2))
                };
                let (mut lo, mut hi) = (0.0, 0.0);
                for s in unit {
                    let (a, b) = ends(s);
                    lo += a;
                    hi += b;
                }
                // Moving the line past strip j turns its push from +x to −x.
                lateral[n][k][0] = (lo, hi);
                for (j, s) in unit.iter().enumerate() {
                    let (a, b) = ends(s);
                    lo += -b - a;
                    hi += -a - b;
                    lateral[n][k][j + 1] = (lo, hi);
                }
                for (i, line) in lines.iter().enumerate() {
                    let t: f64 = unit
                        .iter()
                        .filter(|s| s.at[0] == *line)
                        .map(|s| s.shear)
                        .sum();
                    along[n][k][i] = ((line - pk[0]) * t, t * half_b);
                }
            }
        }
        // The shortfall of line cells `a`, `b` and shear signs at point `n`.
        let shortfall = |a: usize, b: usize, signs: u32, n: usize| {
            let cell = |k: usize, c: usize| {
                let (x, y) = (lateral[n][k][c], lateral[n][k][c + 1]);
                (x.0.min(y.0), x.1.max(y.1))
            };
            let (f, r) = (cell(0, a), cell(1, b));
            let (mut lo, mut hi) = (f.0 + r.0, f.1 + r.1);
            for track in 0..4 {
                let (v, slack) = along[n][track / 2][track % 2];
                let v = if signs >> track & 1 == 1 { v } else { -v };
                lo += v.min(0.0) - slack;
                hi += v.max(0.0) + slack;
            }
            let need = -given[n];
            let gap = (lo - need).max(need - hi).max(0.0);
            gap - 0.02 * (hi - lo + given[n].abs())
        };
        let mut least = f64::INFINITY;
        // The point that refuted the last choice is tried first: neighbouring choices are
        // mostly refuted by the same point, and a choice stops at the first point whose
        // shortfall reaches the smallest so far (the order changes no result).
        let mut hint = 0;
        for a in 0..STRIPS {
            for b in 0..STRIPS {
                for signs in 0..16u32 {
                    // The largest shortfall of these line cells and shear signs over the points.
                    let mut most = f64::NEG_INFINITY;
                    let first = hint;
                    let order = std::iter::once(first).chain((0..POINTS).filter(|&m| m != first));
                    for n in order {
                        let s = shortfall(a, b, signs, n);
                        if s > most {
                            most = s;
                            hint = n;
                        }
                        if most >= least {
                            break;
                        }
                    }
                    if most <= 0.0 {
                        return Some(most);
                    }
                    least = least.min(most);
                }
            }
        }
        Some(least)
    }

    /// Evaluates every force and the scaled residuals at `u` (model §5.2, Appendix A).
    pub fn evaluate(&self, u: &Vector) -> Result<Eval, EvalFailure> {
        let key = u.map(f64::to_bits);
        if let Some((seen, ev)) = &*self.eval_memo.0.borrow()
            && *seen == key
        {
            return Ok(*ev);
        }
        let ev = self.evaluate_afresh(u)?;
        *self.eval_memo.0.borrow_mut() = Some((key, ev));
        Ok(ev)
    }

    /// The scaled residuals of [`EquilibriumSystem::evaluate`] at `u` into `r`, the evaluation
    /// kept in the memo (read there in place: Newton needs only the residuals).
    fn residual_into(&self, u: &Vector, r: &mut Vector) -> Result<(), EvalFailure> {
        let key = u.map(f64::to_bits);
        if let Some((seen, ev)) = &*self.eval_memo.0.borrow()
            && *seen == key
        {
            *r = ev.residual;
            return Ok(());
        }
        let ev = self.evaluate_afresh(u)?;
        *r = ev.residual;
        *self.eval_memo.0.borrow_mut() = Some((key, ev));
        Ok(())
    }

    /// [`EquilibriumSystem::evaluate`] and, where the closed-form Coulomb Jacobian applies
    /// ([`EquilibriumSystem::fused_jacobian`]), that Jacobian at `u` into `jac[..dim, ..dim]` in
    /// the same pass (returns `true`): the closed form's gradient carries the friction values
    /// (bit for bit those of the plain evaluation), so a Newton step's trial point, once
    /// accepted, has its Jacobian for little more than its residuals (the evaluation
    /// and the Jacobian were each about 45 % of an uncached solve, computing the same corner
    /// functions twice). With `false`, `jac` is not to be read.
    pub fn evaluate_with_jacobian(
        &self,
        u: &Vector,
        jac: &mut Matrix,
    ) -> Result<(Eval, bool), EvalFailure> {
        if !self.fused_jacobian() {
            return Ok((self.evaluate(u)?, false));
        }
        let key = u.map(f64::to_bits);
        let seen = match &*self.eval_memo.0.borrow() {
            Some((seen, ev)) if *seen == key => Some(*ev),
            _ => None,
        };
        if let Some(ev) = seen {
            return Ok((ev, self.jacobian_into(u, jac)));
        }
        let mut friction = [Friction::default(); 4];
        if !self.track_jacobian(u, jac, &mut friction) {
            return Ok((self.evaluate(u)?, false));
        }
        let ev = self.evaluate_afresh_given(u, Some(&friction))?;
        *self.eval_memo.0.borrow_mut() = Some((key, ev));
        self.add_joint_turning(&ev, jac);
        Ok((ev, true))
    }

    /// Whether [`EquilibriumSystem::evaluate_with_jacobian`] fuses: the closed-form Jacobian
    /// applies and it is exact (Coulomb in closed form on both units, so the gradient's values
    /// are the evaluation's forces).
    pub fn fused_jacobian(&self) -> bool {
        self.analytic_jacobian()
            && !self.rear_loads_turn_with_beta()
            && self
                .units
                .iter()
                .all(|u| matches!(u.law, Law::Coulomb { .. }) && u.quadrature.is_none())
    }

    /// [`EquilibriumSystem::evaluate`] without the memo.
    fn evaluate_afresh(&self, u: &Vector) -> Result<Eval, EvalFailure> {
        self.evaluate_afresh_given(u, None)
    }

    /// [`EquilibriumSystem::evaluate_afresh`] with the four tracks' friction resultants given
    /// (from the closed form's gradient) instead of computed.
    fn evaluate_afresh_given(
        &self,
        u: &Vector,
        friction: Option<&[Friction; 4]>,
    ) -> Result<Eval, EvalFailure> {
        let mut cfg = self.decode(u)?;
        let li = self.load_inputs(&cfg);
        let (omega, eps, psi, a_g) = (li.omega, li.eps, li.psi, li.a_g);
        // Built in place and read by reference: each `UnitState` is 344 bytes, and copies of
        // it (by value into an `Option`, out again for each track) were most of the `memcpy`
        // that profiles of the straight solve showed at 17 %.
        let states = [self.unit_state(0, &li)?, self.unit_state(1, &li)?];
        let mut tracks = [TrackForces::default(); 4];
        let mut external = [[0.0; 3]; 2];
        for (k, st) in states.iter().enumerate() {
            let um = &self.units[k];
            let given = friction.map(|f| [f[2 * k], f[2 * k + 1]]);
            let tf = um.forces_given(st, [cfg.slip(2 * k), cfg.slip(2 * k + 1)], given);
            let e = um.external(st, &tf, eps);
            external[k] = e;
            tracks[2 * k] = tf[0];
            tracks[2 * k + 1] = tf[1];
        }
        let ft = [0, 1, 2, 3].map(|i| tracks[i].friction.fy + states[i / 2].internal[i % 2]);
        let (residual, joint, m_j) = self.assemble(&external, &ft, cfg.joint, cfg.m_j, cfg.beta);
        cfg.joint = joint;
        cfg.m_j = m_j;
        Ok(Eval {
            cfg,
            psi,
            omega,
            eps,
            a_g,
            states,
            tracks,
            external,
            residual,
        })
    }

    /// Scaled residuals from the units' external loads and the tracks' tractive forces
    /// (model §5.2–5.3). Linear in `(external, ft)` when `J`, `M_J` are eliminated, so the same
    /// code maps Jacobian columns. Returns the residuals and the joint force and moment.
    fn assemble(
        &self,
        external: &[[f64; 3]; 2],
        ft: &[f64; 4],
        joint: [f64; 2],
        m_j: f64,
        beta: f64,
    ) -> (Vector, [f64; 2], f64) {
        let (l1, l2) = self.arms();
        let (joint, m_j) = if self.eliminate {
            let j = [-external[0][0], -external[0][1]];
            (j, -(external[0][2] + l1 * j[0]))
        } else {
            (joint, m_j)
        };
        let j2 = neg(rot_by(self.beta_sin_cos(beta), joint));
        let mut residual = [0.0; MAX_DIM];
        let mut n = 0;
        let s = |k: usize| {
            let um = &self.units[k];
            (um.mass * GRAVITY, um.mass * GRAVITY * um.length)
        };
        if !self.eliminate {
            let (f, mm) = s(0);
            residual[0] = (external[0][0] + joint[0]) / f;
            residual[1] = (external[0][1] + joint[1]) / f;
            residual[2] = (external[0][2] + l1 * joint[0] + m_j) / mm;
            n = 3;
        }
        let (f, mm) = s(1);
        residual[n] = (external[1][0] + j2[0]) / f;
        residual[n + 1] = (external[1][1] + j2[1]) / f;
        residual[n + 2] = (external[1][2] - l2 * j2[0] - m_j) / mm;
        n += 3;
        if let Closure::Diff = self.problem.model.closure {
            residual[n] = (ft[0] - ft[1]) / s(0).0;
            residual[n + 1] = (ft[2] - ft[3]) / s(1).0;
        }
        (residual, joint, m_j)
    }

    /// True when the closed-form Jacobian applies: the loads fixed (or, on straight travel,
    /// only the rear unit's turning with β, below), `J` and `M_J` eliminated, the sinkage
    /// MEAN, and the shear COULOMB in closed form, in every steer mode: mode A, mode B and
    /// curvature-mode turns (`κ > 0`, terrain §1); or, on straight travel (`κ = 0`), a
    /// Janosi–Hanamoto law in its uniform-field closed form. In modes B and curvature the loads
    /// are fixed only with the paper's azimuth (model §2.1): with the exact one the rear unit's
    /// gravity heading `θ − β`, so its loads, turn with `β`. On straight travel the β column
    /// alone is then differenced ([`EquilibriumSystem::rear_loads_turn_with_beta`]); turns
    /// difference every column (a closed form with only β differenced moved a COULOMB turn at
    /// R = 363 m, census seed 12, from `ok` to `slide`). (In mode A the Janosi–Hanamoto laws
    /// may take the Coulomb Jacobian as an approximate one,
    /// [`EquilibriumSystem::approximate_jacobian`]; on turns in the other modes, whose wide
    /// turns those laws solve far from their Coulomb limit, they do not.)
    pub fn analytic_jacobian(&self) -> bool {
        use crate::model::physics::friction::Law;
        let mode_a = matches!(self.mode, Mode::Articulation(_));
        let straight = matches!(self.mode, Mode::Curvature(k) if k == 0.0);
        let turning = match self.mode {
            Mode::Articulation(_) => false,
            Mode::Radius(_) => true,
            Mode::Curvature(k) => k > 0.0,
        };
        (mode_a || turning || straight)
            && !self.differenced_jacobian
            && self.eliminate
            && (self.fixed.iter().all(|f| matches!(f, Some(Ok(_))))
                || straight && self.rear_loads_turn_with_beta())
            && self.units.iter().all(|u| {
                let coulomb = matches!(u.law, Law::Coulomb { .. });
                let closed_form = if straight {
                    // The uniform field's closed form (terrain §1), exact: not for COULOMB,
                    // whose straight travel is indeterminate.
                    !coulomb
                } else {
                    coulomb || mode_a && self.approximate_jacobian
                };
                closed_form
                    && u.quadrature.is_none()
                    && u.sinkage_mode == crate::model::inputs::SinkageMode::Mean
            })
    }

    /// Closed-form Jacobian (see [`EquilibriumSystem::analytic_jacobian`]): chain rule from the
    /// tracks' `∂(F_x, F_y, M_O)/∂(ξ, D)` and the wedge's `∂/∂(X_k, D)` through the geometry
    /// and the closure's `λ` (mode A) or `ν = κ λ` (curvature mode) map; in curvature mode also
    /// the articulation's own term, the rear unit's joint load `−R(β) J` turning with `β`.
    fn jacobian_into(&self, u: &Vector, jac: &mut Matrix) -> bool {
        let mut friction = [Friction::default(); 4];
        if !self.track_jacobian(u, jac, &mut friction) {
            return false;
        }
        if !matches!(self.mode, Mode::Articulation(_)) {
            // The joint term needs the front unit's forces at `u`: Newton has just evaluated
            // `u`, so this is the memo's.
            let Ok(ev) = self.evaluate(u) else {
                return false;
            };
            self.add_joint_turning(&ev, jac);
        }
        !self.rear_loads_turn_with_beta() || self.difference_beta_column(u, jac)
    }

    /// Whether the loads are fixed but for the rear unit's, which turn with β: the exact
    /// azimuth (rear gravity heading `θ − β`, model §2.1) in modes B and curvature, at rest or
    /// at steady speed without centripetal loads or joint load transfer. On straight travel
    /// the closed form then holds for every column of the Jacobian but β's, whose load part
    /// (pressures, sinkage, the wedge's minimum) has none: it is differenced
    /// (`difference_beta_column`). Turns then difference every column.
    pub fn rear_loads_turn_with_beta(&self) -> bool {
        matches!(self.fixed, [Some(Ok(_)), None])
    }

    /// The Jacobian's β column (`u[0]`) with the rear loads' turn with β in it, on top of the
    /// closed form's column, whose rear loads stood still. Its load part (the difference of
    /// the two) is taken by central differences of the residuals with Newton's step
    /// (`h = 1e-6 × scale`): two evaluations, counted in [`System::jacobian_evaluations`],
    /// that leave the evaluation memo alone; it is kept and reused while every unknown stays
    /// within [`BETA_LOAD_PART_REACH`] of its scale from where it was taken, and taken afresh
    /// beyond. So the Jacobian is approximate there (`jacobian_is_exact` false) and Newton
    /// keeps it, Broyden-updated, while its steps contract. (Central, not one-sided: the
    /// wedge's blend band curves the residuals on the scale of 1e-4 rad, and a forward
    /// difference was 3 % off on a 400 m turn.) `false` where a neighbour cannot be evaluated
    /// (Newton then differences every column, one-sided where it must).
    fn difference_beta_column(&self, u: &Vector, jac: &mut Matrix) -> bool {
        if let Some((at, load)) = self.beta_load_part.get() {
            let moved = (0..self.dim)
                .map(|j| ((u[j] - at[j]) / self.scale_of(j)).abs())
                .fold(0.0, f64::max);
            if moved <= BETA_LOAD_PART_REACH {
                for i in 0..self.dim {
                    jac[(i, 0)] += load[i];
                }
                return true;
            }
        }
        let Some(d) = self.central_difference(u, 0) else {
            return false;
        };
        let mut load = [0.0; MAX_DIM];
        for i in 0..self.dim {
            load[i] = d[i] - jac[(i, 0)];
            jac[(i, 0)] = d[i];
        }
        self.beta_load_part.set(Some((*u, load)));
        true
    }

    /// Column `j` of the Jacobian at `u` by central differences of the residuals with
    /// Newton's step (`h = fd_step × scale`): two evaluations, counted in
    /// [`System::jacobian_evaluations`], that leave the evaluation memo alone. `None` where a
    /// neighbour cannot be evaluated or a difference is not finite.
    fn central_difference(&self, u: &Vector, j: usize) -> Option<Vector> {
        let h = NewtonConfig::default().fd_step * self.scale_of(j);
        let (mut up, mut dn) = (*u, *u);
        up[j] += h;
        dn[j] -= h;
        self.jacobian_evaluations
            .set(self.jacobian_evaluations.get() + 2);
        let (ep, em) = (
            self.evaluate_afresh(&up).ok()?,
            self.evaluate_afresh(&dn).ok()?,
        );
        let mut d = [0.0; MAX_DIM];
        for i in 0..self.dim {
            d[i] = (ep.residual[i] - em.residual[i]) / (2.0 * h);
            if !d[i].is_finite() {
                return None;
            }
        }
        Some(d)
    }

    /// Straight travel (`κ = 0`) with joint load transfer (`J`, `M_J` unknowns, model §3.3):
    /// the loads move with `J` and, under the exact azimuth, with β (and with `δ_1` under an
    /// acceleration, whose `a_G` follows the velocity), but not with the slip unknowns. So the
    /// uniform field's closed form holds for the slip columns at the iterate's loads, `M_J`'s
    /// column is linear, and only the load-moving columns are differenced
    /// (`EquilibriumSystem::straight_joint_load_jacobian`): 6 evaluations a Jacobian
    /// instead of 16 for DIFF's 8 unknowns (the map's `physical` + FJH solve).
    /// Janosi–Hanamoto laws in their closed form, MEAN sinkage, not after the fallback.
    pub fn straight_with_joint_loads(&self) -> bool {
        use crate::model::physics::friction::Law;
        matches!(self.mode, Mode::Curvature(k) if k == 0.0)
            && !self.eliminate
            && !self.differenced_jacobian
            && self.units.iter().all(|u| {
                !matches!(u.law, Law::Coulomb { .. })
                    && u.quadrature.is_none()
                    && u.sinkage_mode == crate::model::inputs::SinkageMode::Mean
            })
    }

    /// The Jacobian of [`EquilibriumSystem::straight_with_joint_loads`] at `u`: the slip
    /// columns by [`EquilibriumSystem::straight_track_jacobian`] at the loads of `u`, `M_J`'s
    /// in closed form (it enters the two moment residuals alone), and the columns of β, `J`
    /// (and `δ_1` under an acceleration) by central differences of the residuals with
    /// Newton's step, counted in [`System::jacobian_evaluations`]. `false` where a track has
    /// no derivative or a neighbour cannot be evaluated (Newton then differences every
    /// column, one-sided where it must).
    fn straight_joint_load_jacobian(&self, u: &Vector, jac: &mut Matrix) -> bool {
        let Ok(cfg) = self.decode(u) else {
            return false;
        };
        let li = self.load_inputs(&cfg);
        let (Ok(front), Ok(rear)) = (self.unit_state(0, &li), self.unit_state(1, &li)) else {
            return false;
        };
        if !self.straight_track_jacobian(u, &cfg, [&front, &rear], jac) {
            return false;
        }
        let j0 = 2 + self.closure_params;
        // M_J: `+M_J` in the front moment residual, `−M_J` in the rear one (model §5.2).
        let moment = |k: usize| {
            let um = &self.units[k];
            um.mass * GRAVITY * um.length
        };
        // (`straight_track_jacobian` left the column zero: no track moves with `M_J`.)
        jac[(2, j0 + 2)] = 1.0 / moment(0);
        jac[(5, j0 + 2)] = -1.0 / moment(1);
        let accelerating = self.problem.operating_point.acceleration != 0.0;
        let differenced = [Some(0), accelerating.then_some(1), Some(j0), Some(j0 + 1)];
        for j in differenced.into_iter().flatten() {
            let Some(d) = self.central_difference(u, j) else {
                return false;
            };
            for i in 0..self.dim {
                jac[(i, j)] = d[i];
            }
        }
        true
    }

    /// The tracks' part of [`EquilibriumSystem::jacobian_into`] (everything but the joint
    /// load's turn with `β`), with the closed form's friction values at `u` into `friction`
    /// (the Coulomb-equivalent ones for the Janosi–Hanamoto laws' approximate Jacobian; none on straight travel, which never fuses).
    fn track_jacobian(&self, u: &Vector, jac: &mut Matrix, friction: &mut [Friction; 4]) -> bool {
        if !self.analytic_jacobian() {
            return false;
        }
        let Ok(cfg) = self.decode(u) else {
            return false;
        };
        let n = self.dim;
        let (sb, cb) = self.beta_sin_cos(cfg.beta);
        let curvature = matches!(self.mode, Mode::Curvature(_));
        let Some(Ok(front)) = &self.fixed[0] else {
            return false;
        };
        // The rear state at `u` where it turns with β (the memo's: Newton has just evaluated
        // `u`); its own β derivative is differenced afterwards.
        let rear = match &self.fixed[1] {
            Some(Ok(rear)) => *rear,
            Some(Err(_)) => return false,
            None => match self.unit_state(1, &self.load_inputs(&cfg)) {
                Ok(rear) => rear,
                Err(_) => return false,
            },
        };
        let rear = &rear;
        let states = [front, rear];
        if cfg.kappa == 0.0 {
            // (No friction values: straight travel never fuses, `fused_jacobian` being COULOMB's.)
            return self.straight_track_jacobian(u, &cfg, [front, rear], jac);
        }
        // ∂(X_k, Y_k)/∂(u0, u1) (dxy[k][0] = ∂X_k, dxy[k][1] = ∂Y_k).
        let dxy = if let Mode::Radius(r) = self.mode {
            // u = (β, Y_1), X_1 = −sqrt(R² − Y_1²); the rear from (G1) with β variable.
            let (l1, _) = self.arms();
            let [x1, y1] = cfg.centre(0).unwrap_or([-r, 0.0]);
            let dx1 = -y1 / x1;
            [
                [[0.0, dx1], [0.0, 1.0]],
                [
                    [-x1 * sb - (y1 + l1) * cb, dx1 * cb - sb],
                    [x1 * cb - (y1 + l1) * sb, dx1 * sb + cb],
                ],
            ]
        } else if curvature {
            // u = (β, δ_1): front velocity (sin δ, cos δ), rear from it by rear_velocity, and
            // (X_k, Y_k) = (−ŵ_k, û_k)/κ.
            let k = cfg.kappa;
            let (l1, _) = self.arms();
            let [u1, w1] = cfg.velocity[0];
            let lateral = u1 + k * l1;
            // ∂(û_1, ŵ_1)/∂δ = (ŵ_1, −û_1); the rear's: the rotation of that, and ∂/∂β.
            let (du1, dw1) = (w1, -u1);
            let du2 = [-lateral * sb - w1 * cb, cb * du1 - sb * dw1];
            let dw2 = [-w1 * sb + lateral * cb, sb * du1 + cb * dw1];
            [
                [[0.0, -dw1 / k], [0.0, du1 / k]],
                [[-dw2[0] / k, -dw2[1] / k], [du2[0] / k, du2[1] / k]],
            ]
        } else {
            // Identity for the front unit, (G1) rotation for the rear.
            [[[1.0, 0.0], [0.0, 1.0]], [[cb, -sb], [sb, cb]]]
        };
        // Closure unknowns per unit of λ: 1 (modes A, B), 1/κ (curvature mode, ν = κ λ).
        let per_lambda = if curvature { 1.0 / cfg.kappa } else { 1.0 };
        let lines = track::track_lines(self.problem.vehicle.track.gauge);
        let closure = self.problem.model.closure;
        let mut dext = [[[0.0; MAX_DIM]; 3]; 2];
        let mut dft = [[0.0; MAX_DIM]; 4];
        for k in 0..2 {
            let st = states[k];
            let um = &self.units[k];
            let Some([xk, _]) = cfg.centre(k) else {
                return false;
            };
            for i in 0..2 {
                let idx = 2 * k + i;
                // Coulomb-equivalent μ (exact for Coulomb; the fully mobilised limit otherwise).
                let mu = match um.law {
                    crate::model::physics::friction::Law::Coulomb { mu }
                    | crate::model::physics::friction::Law::Fjh { mu, .. } => mu,
                    crate::model::physics::friction::Law::Mcjh { c, tan_phi, .. } => {
                        tan_phi + c / st.pressure[i].mean(um.width)
                    }
                };
                // The centre as the evaluation's forces take it (`Slip::centre`), so that the
                // values are theirs bit for bit; `D = Y_k`.
                let Some((xi, d)) = cfg.slip(idx).centre() else {
                    return false;
                };
                let [value, gx, gd] =
                    crate::model::physics::friction::closed_form::coulomb_with_gradient(
                        &st.patch[i],
                        mu,
                        xi,
                        d,
                    );
                friction[idx] = value;
                // The wedge moves with the unit centre (X_k, D = Y_k), not with ξ.
                let [db_d, db_x] = if um.bulldozing {
                    track::bulldozing_mean_gradient(
                        st.bulldoze[i],
                        st.patch[i].y,
                        &cfg.slip(idx),
                        um.wedge_blend,
                    )
                } else {
                    [[0.0; 2]; 2]
                };
                let dq_xi = [gx.fx, gx.fy, gx.m_o];
                let dq_d = [gd.fx + db_d[0], gd.fy, gd.m_o + db_d[1]];
                let dq_x = [db_x[0], 0.0, db_x[1]];
                for j in 0..n {
                    let dx = if j < 2 { dxy[k][0][j] } else { 0.0 };
                    let dy = if j < 2 { dxy[k][1][j] } else { 0.0 };
                    let dlam = match closure {
                        Closure::Lock => f64::from(j == 2) * per_lambda,
                        Closure::Diff => {
                            per_lambda
                                * match (idx, j) {
                                    (0, 2) | (1, 3) | (2, 4) | (3, 2) | (3, 3) => 1.0,
                                    (3, 4) => -1.0,
                                    _ => 0.0,
                                }
                        }
                        Closure::Slip => {
                            if j == 2 {
                                lines[i] - xk
                            } else {
                                -(1.0 + u[2]) * dx
                            }
                        }
                        Closure::Prescribed(rho) => {
                            if j == 2 {
                                per_lambda * if idx == 0 { 1.0 } else { rho[idx - 1] }
                            } else {
                                0.0
                            }
                        }
                    };
                    let dxi = dx + dlam;
                    for c in 0..3 {
                        dext[k][c][j] += dq_xi[c] * dxi + dq_d[c] * dy + dq_x[c] * dx;
                    }
                    dft[idx][j] = gx.fy * dxi + gd.fy * dy;
                }
            }
        }
        self.assemble_columns(&dext, &dft, cfg.beta, jac);
        true
    }

    /// The Jacobian's columns from the derivatives of the units' external loads (`dext[k][c][j]`:
    /// unit `k`, component x, y, moment, unknown `j`) and of the tracks' tractive forces
    /// (`dft[i][j]`), through [`EquilibriumSystem::assemble`], which is linear in them with the
    /// joint force and moment eliminated.
    fn assemble_columns(
        &self,
        dext: &[[[f64; MAX_DIM]; 3]; 2],
        dft: &[[f64; MAX_DIM]; 4],
        beta: f64,
        jac: &mut Matrix,
    ) {
        let n = self.dim;
        for j in 0..n {
            let ext = [0, 1].map(|k| [dext[k][0][j], dext[k][1][j], dext[k][2][j]]);
            let ft = [0, 1, 2, 3].map(|i| dft[i][j]);
            let (col, _, _) = self.assemble(&ext, &ft, [0.0; 2], 0.0, beta);
            for r in 0..n {
                jac[(r, j)] = col[r];
            }
        }
    }

    /// [`EquilibriumSystem::track_jacobian`] on straight travel (terrain §1): the uniform
    /// field's closed form ([`straight_gradient`](crate::model::physics::friction::uniform::straight_gradient)) and the wedge's side
    /// ([`track::bulldozing_straight_gradient`]) in each track's slip state `(u_k, w_k, ν_i)`,
    /// chained through the unknowns `(β, δ_1, closure)`: the front unit's velocity is
    /// `(sin δ_1, cos δ_1)`, the rear's the same turned by β, `(sin(δ_1 − β), cos(δ_1 − β))`,
    /// and the belts follow the closure. `false` where a track has no derivative (pure
    /// rolling with the belt at rest).
    fn straight_track_jacobian(
        &self,
        u: &Vector,
        cfg: &TurnState,
        states: [&UnitState; 2],
        jac: &mut Matrix,
    ) -> bool {
        use crate::model::physics::friction::uniform;
        let n = self.dim;
        // ∂(û_k, ŵ_k)/∂(β, δ_1): (ŵ, −û) in δ_1 for both, the rear's opposite in β.
        let dvel = |k: usize| {
            let [uk, wk] = cfg.velocity[k];
            let sign_beta = if k == 0 { 0.0 } else { -1.0 };
            [[sign_beta * wk, wk], [-sign_beta * uk, -uk]]
        };
        let closure = self.problem.model.closure;
        let mut dext = [[[0.0; MAX_DIM]; 3]; 2];
        let mut dft = [[0.0; MAX_DIM]; 4];
        for k in 0..2 {
            let st = states[k];
            let um = &self.units[k];
            let dv = dvel(k);
            for i in 0..2 {
                let idx = 2 * k + i;
                let slip = cfg.slip(idx);
                let Some(g) = uniform::straight_gradient(&st.patch[i], &um.law, &slip) else {
                    return false;
                };
                let db = if um.bulldozing {
                    track::bulldozing_straight_gradient(
                        st.bulldoze[i],
                        st.patch[i].y,
                        &slip,
                        um.wedge_blend,
                    )
                } else {
                    [[0.0; 2]; 2]
                };
                // ∂(external x, y, moment)/∂(u, w, ν) of this track.
                let dq = [
                    [g[0][0] + db[0][0], g[0][1], g[0][2] + db[0][1]],
                    [g[1][0] + db[1][0], g[1][1], g[1][2] + db[1][1]],
                    g[2],
                ];
                for j in 0..n {
                    let (du, dw) = if j < 2 {
                        (dv[0][j], dv[1][j])
                    } else {
                        (0.0, 0.0)
                    };
                    let dnu = match closure {
                        Closure::Lock => f64::from(j == 2),
                        Closure::Diff => match (idx, j) {
                            (0, 2) | (1, 3) | (2, 4) | (3, 2) | (3, 3) => 1.0,
                            (3, 4) => -1.0,
                            _ => 0.0,
                        },
                        // ν_i = (1 + s) ŵ_k at κ = 0.
                        Closure::Slip => {
                            if j == 2 {
                                cfg.velocity[k][1]
                            } else {
                                (1.0 + u[2]) * dw
                            }
                        }
                        Closure::Prescribed(rho) => {
                            if j == 2 {
                                if idx == 0 { 1.0 } else { rho[idx - 1] }
                            } else {
                                0.0
                            }
                        }
                    };
                    for c in 0..3 {
                        dext[k][c][j] += dq[0][c] * du + dq[1][c] * dw + dq[2][c] * dnu;
                    }
                    dft[idx][j] = g[0][1] * du + g[1][1] * dw + g[2][1] * dnu;
                }
            }
        }
        self.assemble_columns(&dext, &dft, cfg.beta, jac);
        true
    }

    /// The rest of the closed-form Jacobian on a turn (modes B and curvature), from the
    /// evaluation `ev` at the same iterate: β = u0 also turns the joint load onto the rear unit,
    /// `J_2 = −R(β) J` with `J = −(front external force)`: ∂J_2/∂β = −R(β + π/2) J, into the
    /// rear's three residuals (assemble's rows with J, M_J eliminated; M_J does not turn).
    /// Nothing in mode A, where β is given.
    fn add_joint_turning(&self, ev: &Eval, jac: &mut Matrix) {
        if matches!(self.mode, Mode::Articulation(_)) {
            return;
        }
        let e0 = ev.external[0];
        let joint = [-e0[0], -e0[1]];
        let dj2 = neg(rot(ev.cfg.beta + std::f64::consts::FRAC_PI_2, joint));
        let (l2, m2) = (self.arms().1, &self.units[1]);
        let (f, mm) = (m2.mass * GRAVITY, m2.mass * GRAVITY * m2.length);
        jac[(0, 0)] += dj2[0] / f;
        jac[(1, 0)] += dj2[1] / f;
        jac[(2, 0)] -= l2 * dj2[0] / mm;
    }

    /// Whole-vehicle in-plane balance in front-unit (slope-rotated) axes, where the joint terms
    /// cancel (model §5.5(5)): `max(|ΣF|, |ΣM|/L)`, N.
    ///
    /// The spec takes the moments about `O_s`. Once the forces balance the point does not
    /// matter, but about `O_s` every force carries the arm `R`: at `R` = 10 km, forces of 10 kN
    /// give moments of 1e8 N m, whose round-off alone exceeds the tolerance `1e-6 m g` times
    /// `L`. So the moments are taken about `O_1`, where the arms are the vehicle's own
    /// dimensions (a test pins the two equal on a tight turn and this one clean on a wide one).
    pub fn balance_check(&self, ev: &Eval) -> f64 {
        let (l1, l2) = self.arms();
        let beta = ev.cfg.beta;
        let [ex1, ey1, m1] = ev.external[0];
        let [ex2, ey2, m2] = ev.external[1];
        // Unit-2 components back into unit-1 axes: v1 = Rz(−β) v2.
        let f2 = rot(-beta, [ex2, ey2]);
        // O_2 from O_1 in unit-1 axes: to the joint (0, −l1), then −l2 along unit 2's axis.
        let r12 = {
            let d = rot(-beta, [0.0, -l2]);
            [d[0], -l1 + d[1]]
        };
        let fx = ex1 + f2[0];
        let fy = ey1 + f2[1];
        let mz = m1 + m2 + r12[0] * f2[1] - r12[1] * f2[0];
        fx.hypot(fy).max(mz.abs() / self.units[0].length)
    }

    /// The same balance with the moments about `O_s`, as model §5.5(5) writes it (for tests).
    pub fn balance_about_turning_centre(&self, ev: &Eval) -> f64 {
        let mut fx = 0.0;
        let mut fy = 0.0;
        let mut mz = 0.0;
        for k in 0..2 {
            let [ex, ey, m_ok] = ev.external[k];
            let Some(c) = ev.cfg.centre(k) else {
                return f64::NAN;
            };
            // Moment about O_s: M about O_k plus r(O_s→O_k) × F with r = (−X_k, −Y_k).
            mz += m_ok - c[0] * ey + c[1] * ex;
            let v = if k == 0 {
                [ex, ey]
            } else {
                rot(-ev.cfg.beta, [ex, ey])
            };
            fx += v[0];
            fy += v[1];
        }
        fx.hypot(fy).max(mz.abs() / self.units[0].length)
    }
}

fn neg(v: [f64; 2]) -> [f64; 2] {
    [-v[0], -v[1]]
}

impl System for EquilibriumSystem {
    type Failure = EvalFailure;
    fn dim(&self) -> usize {
        self.dim
    }
    fn scale(&self, j: usize) -> f64 {
        self.scale_of(j)
    }
    fn residual(&self, u: &Vector, r: &mut Vector) -> Result<(), EvalFailure> {
        self.residual_into(u, r)
    }
    fn jacobian(&self, u: &Vector, jac: &mut Matrix) -> bool {
        if self.straight_with_joint_loads() {
            return self.straight_joint_load_jacobian(u, jac);
        }
        self.jacobian_into(u, jac)
    }
    fn jacobian_evaluations(&self) -> usize {
        self.jacobian_evaluations.get()
    }
    /// Not where the β column's load part is reused
    /// (`EquilibriumSystem::difference_beta_column`).
    /// Nor where straight travel's load columns are differenced
    /// (`EquilibriumSystem::straight_with_joint_loads`): Newton then keeps and Broyden-updates
    /// that Jacobian as it does an all-differenced one.
    fn jacobian_is_exact(&self) -> bool {
        !self.rear_loads_turn_with_beta() && !self.straight_with_joint_loads()
    }
    fn residual_with_jacobian(
        &self,
        u: &Vector,
        r: &mut Vector,
        jac: &mut Matrix,
    ) -> Result<bool, EvalFailure> {
        if !self.fused_jacobian() {
            // Without the fused closed form this is the plain residual (read in the memo).
            self.residual_into(u, r)?;
            return Ok(false);
        }
        let (ev, fused) = self.evaluate_with_jacobian(u, jac)?;
        *r = ev.residual;
        Ok(fused)
    }
}

/// Distance from `p` to the parallelogram `{t_1 a_1 + t_2 a_2 : |t_k| ≤ 1}` (centred on the
/// origin; it may be flat), in the plane. Zero inside; else the nearest of its four edges.
fn distance_to_parallelogram(p: [f64; 2], [a1, a2]: [[f64; 2]; 2]) -> f64 {
    let det = a1[0] * a2[1] - a1[1] * a2[0];
    if det != 0.0 {
        let t1 = (p[0] * a2[1] - p[1] * a2[0]) / det;
        let t2 = (a1[0] * p[1] - a1[1] * p[0]) / det;
        if t1.abs() <= 1.0 && t2.abs() <= 1.0 {
            return 0.0;
        }
    }
    let segment = |c: [f64; 2], h: [f64; 2]| {
        // Distance from p to the segment c ± h.
        let d = [p[0] - c[0], p[1] - c[1]];
        let hh = h[0] * h[0] + h[1] * h[1];
        let t = if hh > 0.0 {
            ((d[0] * h[0] + d[1] * h[1]) / hh).clamp(-1.0, 1.0)
        } else {
            0.0
        };
        (d[0] - t * h[0]).hypot(d[1] - t * h[1])
    };
    let neg = |a: [f64; 2]| [-a[0], -a[1]];
    segment(a1, a2)
        .min(segment(neg(a1), a2))
        .min(segment(a2, a1))
        .min(segment(neg(a2), a1))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::inputs::*;
    use crate::model::presets;

    /// Every closure, the prescribed one with unequal ratios.
    const CLOSURES: [Closure; 4] = [
        Closure::Lock,
        Closure::Diff,
        Closure::Slip,
        Closure::Prescribed([1.05, 0.98, 1.02]),
    ];

    fn problem(closure: Closure) -> Problem {
        let mut p = presets::reference_problem(12.0, 75.0, 22.0);
        p.model.closure = closure;
        p
    }

    /// The Jacobian tests' problems: every closure in mode A, and in curvature mode and mode B
    /// on a tight left and a wide right turn under the paper's and the exact azimuth; each with
    /// an offset of the drift unknown off the kinematic point (rad in mode A and curvature
    /// mode, m of `Y_1` in mode B) so that every term is exercised.
    fn jacobian_cases() -> Vec<(Problem, f64)> {
        let closures = CLOSURES;
        let mut cases = Vec::new();
        for closure in closures {
            cases.push((problem(closure), 0.13));
            for (k, turn) in [(1.0 / 9.0, Turn::Left), (1.0 / 400.0, Turn::Right)] {
                for azimuth in [AzimuthMode::Paper, AzimuthMode::Exact] {
                    let mut p = problem(closure);
                    p.operating_point.steer = Steer::Curvature(k);
                    p.operating_point.turn = turn;
                    p.model.azimuth_mode = azimuth;
                    cases.push((p, 0.04));
                    p.operating_point.steer = Steer::Radius(1.0 / k);
                    cases.push((p, 0.3));
                }
            }
        }
        cases
    }

    /// The parallelogram distance by hand: inside and on the boundary zero; beyond an edge the
    /// perpendicular gap; beyond a corner the distance to it; a flat one (parallel sides, the
    /// units in line) is the segment of their summed lengths.
    #[test]
    fn parallelogram_distance_by_hand() {
        let square = [[1.0, 0.0], [0.0, 2.0]];
        assert_eq!(distance_to_parallelogram([0.5, -1.5], square), 0.0);
        assert_eq!(distance_to_parallelogram([1.0, 2.0], square), 0.0);
        assert!((distance_to_parallelogram([0.3, 5.0], square) - 3.0).abs() < 1e-15);
        assert!((distance_to_parallelogram([-4.0, 0.0], square) - 3.0).abs() < 1e-15);
        assert!((distance_to_parallelogram([4.0, 6.0], square) - 5.0).abs() < 1e-15);
        // Sheared: sides (1, 0) and (1, 1), corners (±2, ±1) and (0, ±1); (0, 3) is 2 above the
        // top edge y = 1, x ∈ [0, 2].
        let sheared = [[1.0, 0.0], [1.0, 1.0]];
        assert!((distance_to_parallelogram([0.0, 3.0], sheared) - 2.0).abs() < 1e-15);
        assert_eq!(distance_to_parallelogram([1.9, 0.95], sheared), 0.0);
        // (3, 0): right edge from (2, 1) to (0, −1), the line x − y = 1: distance 2/√2.
        assert!((distance_to_parallelogram([3.0, 0.0], sheared) - 2f64.sqrt()).abs() < 1e-15);
        let flat = [[2.0, 0.0], [1.0, 0.0]];
        assert_eq!(distance_to_parallelogram([-3.0, 0.0], flat), 0.0);
        assert!((distance_to_parallelogram([1.0, 0.5], flat) - 0.5).abs() < 1e-15);
        assert!((distance_to_parallelogram([6.0, 4.0], flat) - 5.0).abs() < 1e-15);
        let none = [[0.0, 0.0], [0.0, 0.0]];
        assert!((distance_to_parallelogram([3.0, 4.0], none) - 5.0).abs() < 1e-15);
    }

    /// The closed-form Jacobian equals central differences of the residuals, every closure, in
    /// mode A, mode B and curvature mode (tight and wide turns, both turn directions, the
    /// paper's azimuth; under the exact one, whose rear loads turn with β, turns have no
    /// closed form: straight travel's hybrid is in the next test).
    #[test]
    fn analytic_jacobian_matches_finite_differences() {
        let cases = jacobian_cases();
        let mut differenced = 0;
        for (p, off) in cases {
            let closure = p.model.closure;
            let s = EquilibriumSystem::new(&p);
            let mut u = s.initial_guess();
            u[1] = off; // off the kinematic point so every term is exercised
            u[0] *= 1.08;
            let mut jac = Matrix::identity();
            // The exact azimuth turns the rear loads with β in modes B and curvature: turns
            // there have no closed form (every column differenced by Newton).
            let turning_rear = p.model.azimuth_mode == AzimuthMode::Exact
                && !matches!(p.operating_point.steer, Steer::Articulation(_));
            assert_eq!(s.rear_loads_turn_with_beta(), turning_rear);
            let before = s.jacobian_evaluations();
            let analytic = s.jacobian(&u, &mut jac);
            assert_eq!(
                analytic, !turning_rear,
                "{closure:?} {:?}",
                p.operating_point.steer
            );
            assert_eq!(s.jacobian_evaluations(), before);
            if turning_rear {
                differenced += 1;
                continue;
            }
            // Central differences at several steps (of each unknown's scale), and the analytic
            // entry must match the best of them: on curvature mode's wide turn the closed form's
            // round-off with the ICs 400 m away (about 1e-12 of the residual) swamps steps of
            // 1e-6 in the drift and belt columns, while the β column (curved on the scale of
            // 1e-3) needs small ones (measured over steps 1e-6 … 1e-1).
            let what = format!("{closure:?} {:?}", p.operating_point.steer);
            assert_jacobian_is_differences(&s, &u, &jac, &[1e-6, 1e-5, 1e-4, 1e-3], &what);
        }
        assert_eq!(differenced, 16);
    }

    /// Each entry of `jac` (at `u`) within 1e-6 (relative to 1 + the entry) of the closest of
    /// the residuals' central differences at `steps` (of each unknown's scale).
    fn assert_jacobian_is_differences(
        s: &EquilibriumSystem,
        u: &Vector,
        jac: &Matrix,
        steps: &[f64],
        what: &str,
    ) {
        for j in 0..s.dim {
            let fd_at = |step: &f64| {
                let h = step * s.scale_of(j);
                let (mut up, mut dn) = (*u, *u);
                up[j] += h;
                dn[j] -= h;
                let rp = s.evaluate(&up).unwrap().residual;
                let rm = s.evaluate(&dn).unwrap().residual;
                (0..s.dim)
                    .map(|i| (rp[i] - rm[i]) / (2.0 * h))
                    .collect::<Vec<_>>()
            };
            let fds: Vec<Vec<f64>> = steps.iter().map(fd_at).collect();
            for i in 0..s.dim {
                let (err, fd) = fds
                    .iter()
                    .map(|f| ((jac[(i, j)] - f[i]).abs(), f[i]))
                    .fold((f64::INFINITY, 0.0), |a, b| if b.0 < a.0 { b } else { a });
                assert!(
                    err < 1e-6 * (1.0 + fd.abs()),
                    "{what} u {u:?} [{i},{j}]: {} vs {fd}",
                    jac[(i, j)]
                );
            }
        }
    }

    /// Straight travel's closed-form Jacobian (terrain §1) equals central differences of
    /// the residuals: FJH and MCJH, every closure, with and without the bulldozing wedge, at
    /// pure rolling (where a solve starts, `V = 0`), with the drift inside the wedge's blend
    /// band and well outside it, and with the articulation and the belts off their rolling
    /// values; under the paper's azimuth and the exact one, whose rear loads turn with β (that
    /// column differenced, two evaluations counted).
    #[test]
    fn straight_travel_jacobian_matches_finite_differences() {
        let closures = CLOSURES;
        let mut checked = 0;
        for law in [ShearLaw::Fjh, ShearLaw::Mcjh] {
            for closure in closures {
                for (bulldozing, azimuth) in [false, true]
                    .into_iter()
                    .flat_map(|b| [(b, AzimuthMode::Paper), (b, AzimuthMode::Exact)])
                {
                    let mut p = presets::reference_problem(14.0, 70.0, 22.0);
                    p.terrain.soil = presets::soil("sandy_loam_22").unwrap();
                    p.model.shear_law = law;
                    p.model.closure = closure;
                    p.model.bulldozing = bulldozing;
                    p.model.azimuth_mode = azimuth;
                    p.operating_point.steer = Steer::Curvature(0.0);
                    let closure_params = EquilibriumSystem::new(&p).closure_params;
                    let rolling = EquilibriumSystem::new(&p).initial_guess();
                    // (β, δ_1, closure offset): rolling, drift in the blend (±1e-4 rad), out of
                    // it with β and the belts moved.
                    for (beta, drift, belt) in [
                        (0.0, 0.0, 0.0),
                        (0.0, 4e-5, 0.0),
                        (0.03, 0.05, 0.04),
                        (-0.02, -0.1, -0.03),
                    ] {
                        let mut u = rolling;
                        u[0] = beta;
                        u[1] = drift;
                        for j in 2..2 + closure_params {
                            u[j] += belt * (1.0 + 0.3 * j as f64);
                        }
                        // A fresh system: no load part of the β column kept from elsewhere.
                        let s = EquilibriumSystem::new(&p);
                        let mut jac = Matrix::identity();
                        assert!(s.jacobian(&u, &mut jac), "{law:?} {closure:?} {u:?}");
                        let exact = azimuth == AzimuthMode::Exact;
                        assert_eq!(s.rear_loads_turn_with_beta(), exact);
                        assert_eq!(System::jacobian_is_exact(&s), !exact);
                        assert_eq!(s.jacobian_evaluations(), if exact { 2 } else { 0 });
                        // The blend band is 1e-4 rad wide: small steps there.
                        let what = format!("{law:?} {closure:?} bulldozing {bulldozing}");
                        let steps = [1e-9, 1e-8, 1e-7, 1e-6, 1e-5];
                        assert_jacobian_is_differences(&s, &u, &jac, &steps, &what);
                        checked += 1;
                    }
                }
            }
        }
        assert_eq!(checked, 2 * 4 * 4 * 4);
    }

    /// Straight travel with joint load transfer (the map's `physical` preset): the closed
    /// form's slip columns, `M_J`'s linear one and the differenced load columns (β, `J`, and
    /// `δ_1` under an acceleration) together are the residuals' differences, for both
    /// Janosi–Hanamoto laws, every closure, both azimuths, at rest and accelerating, at points
    /// off rolling with a joint force and moment; 2 evaluations per differenced column.
    #[test]
    fn straight_travel_with_joint_loads_jacobian_matches_finite_differences() {
        let closures = CLOSURES;
        let mut checked = 0;
        for law in [ShearLaw::Fjh, ShearLaw::Mcjh] {
            for closure in closures {
                for azimuth in [AzimuthMode::Paper, AzimuthMode::Exact] {
                    for acceleration in [0.0, 0.4] {
                        let mut p = presets::reference_problem(14.0, 70.0, 22.0);
                        p.model = presets::model("physical").unwrap();
                        p.terrain.soil = presets::soil("sandy_loam_22").unwrap();
                        p.model.shear_law = law;
                        p.model.closure = closure;
                        p.model.azimuth_mode = azimuth;
                        p.operating_point.steer = Steer::Curvature(0.0);
                        p.operating_point.acceleration = acceleration;
                        let s = EquilibriumSystem::new(&p);
                        assert!(s.straight_with_joint_loads());
                        assert!(!s.analytic_jacobian());
                        let j0 = 2 + s.closure_params;
                        let mut u = s.initial_guess();
                        u[0] = 0.02;
                        u[1] = 0.04;
                        for j in 2..j0 {
                            u[j] += 0.03 * (1.0 + 0.3 * j as f64);
                        }
                        let mg = s.units[0].mass * GRAVITY;
                        u[j0] = 0.08 * mg;
                        u[j0 + 1] = -0.05 * mg;
                        u[j0 + 2] = 0.02 * mg * s.units[0].length;
                        let mut jac = Matrix::identity();
                        assert!(System::jacobian(&s, &u, &mut jac), "{law:?} {closure:?}");
                        assert!(!System::jacobian_is_exact(&s));
                        let columns = if acceleration != 0.0 { 4 } else { 3 };
                        assert_eq!(s.jacobian_evaluations(), 2 * columns);
                        let what = format!("{law:?} {closure:?} {azimuth:?} a = {acceleration}");
                        let steps = [1e-9, 1e-8, 1e-7, 1e-6, 1e-5];
                        assert_jacobian_is_differences(&s, &u, &jac, &steps, &what);
                        // After the fallback's switch every column is differenced by Newton.
                        let mut fd = s.clone();
                        fd.differenced_jacobian = true;
                        assert!(!fd.straight_with_joint_loads());
                        assert!(!System::jacobian(&fd, &u, &mut jac));
                        checked += 1;
                    }
                }
            }
        }
        assert_eq!(checked, 2 * 4 * 2 * 2);
    }

    /// The map's solve on that Jacobian converges to the all-differenced Newton's
    /// equilibrium (same status, each unknown to 1e-7 of its scale) from the same start, in
    /// fewer evaluations.
    #[test]
    fn straight_travel_with_joint_loads_solves_as_the_differenced_newton() {
        let mut fewer = 0;
        for (slope, heading) in [(6.0, 0.0), (14.0, 70.0), (18.0, 150.0), (22.0, 250.0)] {
            let mut p = presets::reference_problem(slope, heading, 22.0);
            p.model = presets::model("physical").unwrap();
            p.model.shear_law = ShearLaw::Fjh;
            p.terrain.soil = presets::soil("dry_sand").unwrap();
            p.operating_point.steer = Steer::Curvature(0.0);
            let s = EquilibriumSystem::new(&p);
            let mut fd = s.clone();
            fd.differenced_jacobian = true;
            let u0 = s.initial_guess();
            let cfg = NewtonConfig::default();
            let a = crate::model::solver::newton::solve(&s, &u0, &cfg);
            let b = crate::model::solver::newton::solve(&fd, &u0, &cfg);
            let what = format!("slope {slope} heading {heading}");
            assert_eq!(a.termination, b.termination, "{what}");
            assert_eq!(
                a.termination,
                crate::model::solver::newton::Termination::Converged,
                "{what}"
            );
            for j in 0..s.dim {
                let d = (a.u[j] - b.u[j]).abs() / s.scale_of(j);
                assert!(d < 1e-7, "{what}: unknown {j} {} vs {}", a.u[j], b.u[j]);
            }
            fewer += usize::from(a.evaluations < b.evaluations);
        }
        assert_eq!(fewer, 4);
    }

    /// Under the exact azimuth, straight travel's β column keeps its load part (the rear
    /// loads' turn with β) while the iterate stays within `BETA_LOAD_PART_REACH` scales of
    /// where it was differenced: no evaluations, the closed form's columns those of a fresh
    /// system, and the β column the fresh system's closed-form part plus the kept load part.
    /// Beyond the reach it is differenced afresh and is the residuals' differences again.
    #[test]
    fn straight_travel_beta_load_part_is_kept_within_its_reach() {
        let mut kept_cases = 0;
        for law in [ShearLaw::Fjh, ShearLaw::Mcjh] {
            for closure in [Closure::Lock, Closure::Slip, Closure::Diff] {
                let mut p = presets::reference_problem(14.0, 70.0, 22.0);
                p.terrain.soil = presets::soil("sandy_loam_22").unwrap();
                p.model.shear_law = law;
                p.model.closure = closure;
                p.model.azimuth_mode = AzimuthMode::Exact;
                p.operating_point.steer = Steer::Curvature(0.0);
                let s = EquilibriumSystem::new(&p);
                let mut u = s.initial_guess();
                u[0] = 0.01;
                u[1] = 0.02;
                let mut jac = Matrix::identity();
                assert!(s.jacobian(&u, &mut jac));
                assert_eq!(s.jacobian_evaluations(), 2);
                let (_, kept) = s.beta_load_part.get().unwrap();
                // Within the reach: every unknown moved by half of it.
                let mut near = u;
                for j in 0..s.dim {
                    near[j] += 0.5 * BETA_LOAD_PART_REACH * s.scale_of(j);
                }
                let mut reused = Matrix::identity();
                assert!(s.jacobian(&near, &mut reused));
                assert_eq!(s.jacobian_evaluations(), 2, "{law:?} {closure:?}: kept");
                let fresh_sys = EquilibriumSystem::new(&p);
                let mut fresh = Matrix::identity();
                assert!(fresh_sys.jacobian(&near, &mut fresh));
                let (_, own) = fresh_sys.beta_load_part.get().unwrap();
                for i in 0..s.dim {
                    for j in 1..s.dim {
                        assert_eq!(reused[(i, j)].to_bits(), fresh[(i, j)].to_bits());
                    }
                    let closed_form = fresh[(i, 0)] - own[i];
                    let want = closed_form + kept[i];
                    assert!(
                        (reused[(i, 0)] - want).abs() <= 1e-9 * (1.0 + want.abs()),
                        "{law:?} {closure:?} [{i},0]: {} vs {want}",
                        reused[(i, 0)]
                    );
                }
                // The kept part is not the fresh one there (else this checked nothing).
                assert!((0..s.dim).any(|i| (kept[i] - own[i]).abs() > 1e-9 * (1.0 + own[i].abs())));
                kept_cases += 1;
                // Beyond the reach (β alone moved by 1.5 of it): differenced afresh.
                let mut far = u;
                far[0] += 1.5 * BETA_LOAD_PART_REACH * s.scale_of(0);
                let mut again = Matrix::identity();
                assert!(s.jacobian(&far, &mut again));
                assert_eq!(s.jacobian_evaluations(), 4, "{law:?} {closure:?}: afresh");
                let what = format!("{law:?} {closure:?} beyond the reach");
                assert_jacobian_is_differences(&s, &far, &again, &[1e-7, 1e-6, 1e-5], &what);
            }
        }
        assert_eq!(kept_cases, 6);
    }

    /// The fused evaluation ([`EquilibriumSystem::evaluate_with_jacobian`]) gives, bit for bit,
    /// the plain evaluation and the separate closed-form Jacobian of a fresh system, every
    /// closure in modes A, B and curvature; it fuses exactly where the Coulomb closed form
    /// applies (not with the exact azimuth's turning rear loads, nor with a Janosi–Hanamoto law).
    #[test]
    fn fused_evaluation_is_the_plain_one_bit_for_bit() {
        let mut cases: Vec<Problem> = jacobian_cases().into_iter().map(|(p, _)| p).collect();
        let mut fjh = problem(Closure::Lock);
        fjh.model.shear_law = ShearLaw::Fjh;
        cases.push(fjh);
        let mut fused_cases = 0;
        for p in cases {
            let fused_sys = EquilibriumSystem::new(&p);
            let mut u = fused_sys.initial_guess();
            u[0] *= 1.08;
            let mut jac = Matrix::identity();
            let (ev, fused) = fused_sys.evaluate_with_jacobian(&u, &mut jac).unwrap();
            let plain_sys = EquilibriumSystem::new(&p);
            let plain = plain_sys.evaluate(&u).unwrap();
            let what = format!("{:?} {:?}", p.model.closure, p.operating_point.steer);
            assert_eq!(
                ev.residual.map(f64::to_bits),
                plain.residual.map(f64::to_bits),
                "{what}"
            );
            for (a, b) in ev.tracks.iter().zip(&plain.tracks) {
                let f = |t: &TrackForces| {
                    [t.friction.fx, t.friction.fy, t.friction.m_o, t.fbx, t.mb].map(f64::to_bits)
                };
                assert_eq!(f(a), f(b), "{what}");
            }
            let exact_rear = p.model.azimuth_mode == AzimuthMode::Exact
                && !matches!(p.operating_point.steer, Steer::Articulation(_));
            let coulomb = p.model.shear_law == ShearLaw::Coulomb;
            assert_eq!(fused, !exact_rear && coulomb, "{what}");
            if !fused {
                continue;
            }
            fused_cases += 1;
            let mut separate = Matrix::identity();
            assert!(plain_sys.jacobian(&u, &mut separate), "{what}");
            for i in 0..fused_sys.dim {
                for j in 0..fused_sys.dim {
                    assert_eq!(
                        jac[(i, j)].to_bits(),
                        separate[(i, j)].to_bits(),
                        "{what} [{i},{j}]"
                    );
                }
            }
            // The memo's path (the iterate evaluated already) gives the same again.
            let mut again = Matrix::identity();
            let (ev2, fused2) = fused_sys.evaluate_with_jacobian(&u, &mut again).unwrap();
            assert!(fused2);
            assert_eq!(ev2.residual, ev.residual);
            assert_eq!(again, jac, "{what}");
        }
        assert_eq!(fused_cases, 20);
    }

    /// The trigonometry and gravity memos answer each angle with that angle's own values,
    /// whatever was asked before (per unit for gravity).
    #[test]
    fn trig_and_gravity_memos_answer_their_own_key() {
        let s = EquilibriumSystem::new(&presets::reference_problem(12.0, 75.0, 22.0));
        let bits = |(a, b): (f64, f64)| (a.to_bits(), b.to_bits());
        for beta in [0.3, 0.3, -0.1, 0.3, 0.0, -0.0, 1e-300, 0.3] {
            assert_eq!(bits(s.beta_sin_cos(beta)), bits(beta.sin_cos()), "{beta}");
        }
        for (k, psi) in [(0, 1.0), (1, 1.2), (0, 1.0), (1, 1.0), (0, 1.2), (1, 1.2)] {
            assert_eq!(s.unit_gravity(k, psi), s.gravity(psi), "{k} {psi}");
        }
        assert_ne!(s.gravity(1.0), s.gravity(1.2));
    }

    /// The evaluation memo answers the same iterate with the same evaluation, and a clone with
    /// another quadrature evaluates afresh (it must not see its original's memo).
    #[test]
    fn evaluation_memo_stays_with_its_system() {
        let mut p = presets::reference_problem(12.0, 75.0, 22.0);
        p.model.shear_law = ShearLaw::Fjh;
        p.operating_point.steer = Steer::Curvature(1.0 / 30.0);
        let s = EquilibriumSystem::new(&p);
        let u = s.initial_guess();
        let first = s.evaluate(&u).unwrap().residual;
        assert_eq!(s.evaluate(&u).unwrap().residual, first);
        let mut coarse = s.clone();
        let mut fresh = EquilibriumSystem::new(&p);
        let res = crate::model::physics::friction::quadrature::Resolution {
            y_points: 16,
            x_points: 2,
        };
        for sys in [&mut coarse, &mut fresh] {
            for unit in &mut sys.units {
                unit.quadrature = Some(res);
            }
        }
        let c = coarse.evaluate(&u).unwrap().residual;
        assert_eq!(c, fresh.evaluate(&u).unwrap().residual);
        assert_ne!(c, first, "the coarse quadrature gives other residuals");
        // And the original still answers with its own.
        let mut v = u;
        v[0] *= 1.01;
        let other = s.evaluate(&v).unwrap().residual;
        assert_ne!(other, first);
        assert_eq!(s.evaluate(&u).unwrap().residual, first);
    }
}
