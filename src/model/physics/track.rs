//! One unit's two tracks: load-dependent state (pressures, sinkage, wedge) and the ground forces
//! for a given slip state (model §3–§4). Shared by the articulated and single-unit systems.

use crate::model::inputs::{ShearLaw, SinkageMode, Soil};
use crate::model::physics::friction::{
    self, Friction, Law, Patch, Slip, quadrature, quadrature::Resolution,
};
use crate::model::physics::loads::{self, LoadFailure, Pressure, UnitLoads};
use crate::model::physics::soil;

/// Constants of one unit and its tracks, resolved from the inputs (canonical left turn).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct UnitModel {
    /// Mass, kg.
    pub mass: f64,
    /// Yaw inertia, kg m².
    pub yaw_inertia: f64,
    /// CG height, m.
    pub cg_height: f64,
    /// Static CG offsets `(c_x0, c_y0)`, m.
    pub cg_offset: [f64; 2],
    /// Contact length `L`, m.
    pub length: f64,
    /// Shoe width `b`, m.
    pub width: f64,
    /// Gauge `B`, m.
    pub gauge: f64,
    /// Internal resistance `μ2`.
    pub mu2: f64,
    /// Joint height used for load transfer (`χ h_J`), m.
    pub joint_height: f64,
    /// Soil.
    pub soil: Soil,
    /// Shear law with its parameters.
    pub law: Law,
    /// Bulldozing on (and soil not rigid).
    pub bulldozing: bool,
    /// Compaction on (and soil not rigid).
    pub compaction: bool,
    /// Sinkage model.
    pub sinkage_mode: SinkageMode,
    /// Force the quadrature path even for Coulomb (reference/testing).
    pub quadrature: Option<Resolution>,
    /// Drift blend of the wedge's side, rad ([`WEDGE_DRIFT_BLEND`]; the solver widens it only
    /// on the way to an answer, never in one).
    pub wedge_blend: f64,
}

/// Track centre-lines `x_i`: inner (left) `−B/2`, outer (right) `+B/2`.
pub fn track_lines(gauge: f64) -> [f64; 2] {
    [-gauge / 2.0, gauge / 2.0]
}

/// Shear law parameters from the soil (model §4.3).
pub fn law(shear: ShearLaw, s: &Soil) -> Law {
    match shear {
        ShearLaw::Coulomb => Law::Coulomb {
            mu: s.track_friction,
        },
        ShearLaw::Fjh => Law::Fjh {
            mu: s.track_friction,
            k: s.shear_modulus,
        },
        // A rigid surface has no soil to shear: the rubber–ground contact is the Coulomb
        // friction of the tracks, `c = 0`, `φ = atan μ1` (model §7.4), whatever the soil
        // record's (ignored) cohesion and friction angle.
        ShearLaw::Mcjh if s.rigid => Law::Mcjh {
            c: 0.0,
            tan_phi: s.track_friction,
            k: s.shear_modulus,
        },
        ShearLaw::Mcjh => Law::Mcjh {
            c: s.cohesion,
            tan_phi: s.friction_angle.tan(),
            k: s.shear_modulus,
        },
    }
}

/// Load-dependent state of a unit: everything that depends on its effective gravity and joint
/// load, not on the slip state.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct UnitState {
    /// In-plane effective gravity per unit mass `f = g − a_G`, unit axes, m/s².
    pub f: [f64; 2],
    /// Loads and pressure centre (model §3.3).
    pub loads: UnitLoads,
    /// Pressure of the inner and outer track (model §3.4).
    pub pressure: [Pressure; 2],
    /// Friction patches.
    pub patch: [Patch; 2],
    /// Bekker `k_eq` per track.
    pub k_eq: [f64; 2],
    /// Sinkage per track (MEAN: from the mean pressure; LOCAL: the deepest rut), m.
    pub sinkage: [f64; 2],
    /// Bulldozing resistance per unit length `R'_b` (MEAN mode), N/m.
    pub bulldoze: [f64; 2],
    /// Compaction resistance `R_c` (0 when off), N.
    pub compaction: [f64; 2],
    /// Internal resistance `F_R = μ2 F_z`, N.
    pub internal: [f64; 2],
}

/// Ground forces on one track for a slip state (model §4.4–4.6).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct TrackForces {
    /// Shear resultants.
    pub friction: Friction,
    /// Bulldozing lateral force `F_bx`, N.
    pub fbx: f64,
    /// Bulldozing moment about the unit centre `M_b`, N m.
    pub mb: f64,
    /// Compaction resistance `R_c`, N (acts along −y).
    pub rc: f64,
}

/// Gauss points per track of [`UnitModel::ground_strips`].
pub const GROUND_STRIPS: usize = 16;

/// One strip of a track's contact ([`UnitModel::ground_strips`]).
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct GroundStrip {
    /// Centre of the strip on the track line, unit axes, m.
    pub at: [f64; 2],
    /// Shear capacity `τ_max b dy`, N.
    pub shear: f64,
    /// Wedge weight `R'_b dy`, N (the wedge pushes it `±x`).
    pub wedge: f64,
}

/// Upper bounds on what the ground gives one unit in its plane ([`UnitModel::ground_capacity`]), N.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct GroundCapacity {
    /// `Σ ∫ τ_max dA` over both tracks: no slip state shears more.
    pub shear: f64,
    /// `Σ R'_b L_c`: no wedge side pushes more (0 without bulldozing).
    pub bulldozing: f64,
}

impl UnitModel {
    /// Loads (L2) only, without the pressure distribution: always defined.
    pub fn loads(&self, g_normal: f64, f: [f64; 2], joint: [f64; 2]) -> UnitLoads {
        loads::unit_loads(
            self.mass,
            g_normal,
            self.cg_height,
            self.cg_offset,
            f,
            joint,
            self.joint_height,
            self.gauge,
        )
    }

    /// Full load-dependent state; fails when the unit tips (model §5.6).
    pub fn state(
        &self,
        g_normal: f64,
        f: [f64; 2],
        joint: [f64; 2],
    ) -> Result<UnitState, LoadFailure> {
        let loads = self.loads(g_normal, f, joint);
        let pressure = loads::pressures(&loads, self.width, self.length)?;
        let lines = track_lines(self.gauge);
        let mut st = UnitState {
            f,
            loads,
            pressure,
            patch: [Patch {
                x: [0.0; 2],
                y: [0.0; 2],
                p0: 0.0,
                p1: 0.0,
            }; 2],
            k_eq: [0.0; 2],
            sinkage: [0.0; 2],
            bulldoze: [0.0; 2],
            compaction: [0.0; 2],
            internal: [0.0; 2],
        };
        for i in 0..2 {
            let p = &pressure[i];
            st.patch[i] = Patch {
                x: [lines[i] - self.width / 2.0, lines[i] + self.width / 2.0],
                y: [p.y_lo, p.y_hi],
                p0: p.p0,
                p1: p.p1,
            };
            st.internal[i] = self.mu2 * p.load;
            if self.soil.rigid {
                continue;
            }
            let lc = p.contact_length();
            let k_eq = soil::equivalent_modulus(&self.soil, self.width, lc);
            st.k_eq[i] = k_eq;
            st.sinkage[i] = match self.sinkage_mode {
                SinkageMode::Mean => soil::sinkage(&self.soil, k_eq, p.mean(self.width)),
                // The rut is as deep as the largest local pressure pushed it.
                SinkageMode::Local => {
                    soil::sinkage(&self.soil, k_eq, p.at(p.y_lo).max(p.at(p.y_hi)))
                }
            };
            if self.bulldozing && self.sinkage_mode == SinkageMode::Mean {
                st.bulldoze[i] = soil::bulldozing_per_length(&self.soil, st.sinkage[i]);
            }
            if self.compaction {
                st.compaction[i] =
                    soil::compaction_resistance(&self.soil, self.width, k_eq, st.sinkage[i]);
            }
        }
        Ok(st)
    }

    /// Ground forces on both tracks (inner, outer) in the slip states `slip` (model §4.4–4.6,
    /// terrain §1 for straight travel).
    pub fn forces(&self, st: &UnitState, slip: [Slip; 2]) -> [TrackForces; 2] {
        self.forces_given(st, slip, None)
    }

    /// [`UnitModel::forces`] with the tracks' friction resultants already known when given
    /// (the solver's fused evaluation has them from the closed form's gradient, bit for bit).
    pub fn forces_given(
        &self,
        st: &UnitState,
        slip: [Slip; 2],
        friction: Option<[Friction; 2]>,
    ) -> [TrackForces; 2] {
        let mut out = [TrackForces::default(); 2];
        for i in 0..2 {
            let slip = &slip[i];
            let patch = &st.patch[i];
            let fr = match (friction, self.law, self.quadrature, slip.centre()) {
                (Some(given), ..) => given[i],
                (None, Law::Coulomb { mu }, None, Some((xi, d))) => {
                    friction::closed_form::coulomb(patch, mu, xi, d)
                }
                // Straight travel only at κ = 0 exactly: a track whose κ is below zero (an
                // iterate of a near-straight turn) has no centre on its side either, and is
                // integrated.
                (None, law, None, None) if slip.kappa == 0.0 => {
                    friction::uniform::straight(patch, &law, slip)
                }
                (None, law, res, _) => friction::quadrature::integrate(
                    patch,
                    &law,
                    slip,
                    res.unwrap_or(Resolution::REFERENCE),
                ),
            };
            let (fbx, mb) = if !self.bulldozing || self.soil.rigid {
                (0.0, 0.0)
            } else {
                match self.sinkage_mode {
                    SinkageMode::Mean => {
                        bulldozing_mean(st.bulldoze[i], patch.y, slip, self.wedge_blend)
                    }
                    SinkageMode::Local => self.bulldozing_local(st, i, slip),
                }
            };
            out[i] = TrackForces {
                friction: fr,
                fbx,
                mb,
                rc: st.compaction[i],
            };
        }
        out
    }

    /// What the ground can give this unit at most, whatever the slip (model §4.3–4.5), N: the
    /// tracks' shear capacity `Σ ∫ τ_max dA` (COULOMB and FJH `μ1 F_z`, MCJH `c b L_c + F_z tan φ`:
    /// `1 − e^(−j/K) < 1`) and a bound on the bulldozing force, `Σ R'_b(z0) L_c` (the wedge side
    /// is at most 1 in magnitude; the deepest rut bounds LOCAL sinkage, `R'_b` growing with `z0`).
    pub fn ground_capacity(&self, st: &UnitState) -> GroundCapacity {
        let mut cap = GroundCapacity::default();
        for (i, p) in st.pressure.iter().enumerate() {
            let lc = p.contact_length();
            cap.shear += match self.law {
                Law::Coulomb { mu } | Law::Fjh { mu, .. } => mu * p.load,
                Law::Mcjh { c, tan_phi, .. } => c * self.width * lc + tan_phi * p.load,
            };
            if self.bulldozing && !self.soil.rigid {
                let rb = match self.sinkage_mode {
                    SinkageMode::Mean => st.bulldoze[i],
                    SinkageMode::Local => soil::bulldozing_per_length(&self.soil, st.sinkage[i]),
                };
                cap.bulldozing += rb * lc;
            }
        }
        cap
    }

    /// What the ground can give this unit along its tracks, element by element (model §4.3–4.5),
    /// for bounds on the moments it can resist ([`GROUND_STRIPS`] Gauss points per track over
    /// its contact): each strip's position `(x_i, y)` in unit axes, its shear capacity `τ_max b
    /// dy` (N, the [`UnitModel::ground_capacity`] integrand) and its wedge weight `R'_b(z) dy`
    /// (N, 0 without bulldozing; LOCAL sinkage at the strip's own pressure).
    pub fn ground_strips(&self, st: &UnitState) -> [GroundStrip; 2 * GROUND_STRIPS] {
        let lines = track_lines(self.gauge);
        let wedge = self.bulldozing && !self.soil.rigid;
        let mut out = [GroundStrip::default(); 2 * GROUND_STRIPS];
        for (i, p) in st.pressure.iter().enumerate() {
            let (h, c) = (0.5 * p.contact_length(), 0.5 * (p.y_lo + p.y_hi));
            for (j, &(t, w)) in quadrature::rule(GROUND_STRIPS).iter().enumerate() {
                let y = c + h * t;
                let q = p.at(y);
                let dy = w * h;
                let tau = match self.law {
                    Law::Coulomb { mu } | Law::Fjh { mu, .. } => mu * q,
                    Law::Mcjh { c, tan_phi, .. } => c + tan_phi * q,
                };
                let rb = match (wedge, self.sinkage_mode) {
                    (false, _) => 0.0,
                    (true, SinkageMode::Mean) => st.bulldoze[i],
                    (true, SinkageMode::Local) => soil::bulldozing_per_length(
                        &self.soil,
                        soil::sinkage(&self.soil, st.k_eq[i], q),
                    ),
                };
                out[i * GROUND_STRIPS + j] = GroundStrip {
                    at: [lines[i], y],
                    shear: tau * self.width * dy,
                    wedge: rb * dy,
                };
            }
        }
        out
    }

    /// External in-plane load on the unit without the joint, about its centre (model §5.2):
    /// `(Σ(F_x + F_bx) + m f_x, Σ(F_y − R_c) + m f_y, Σ(M_O + M_b − x_i R_c) + m(c_x0 f_y − c_y0 f_x) − I ε)`.
    pub fn external(&self, st: &UnitState, tf: &[TrackForces; 2], eps: f64) -> [f64; 3] {
        let lines = track_lines(self.gauge);
        let mut e = [0.0; 3];
        for i in 0..2 {
            let t = &tf[i];
            e[0] += t.friction.fx + t.fbx;
            e[1] += t.friction.fy - t.rc;
            e[2] += t.friction.m_o + t.mb - lines[i] * t.rc;
        }
        let (m, f, c) = (self.mass, st.f, self.cg_offset);
        e[0] += m * f[0];
        e[1] += m * f[1];
        e[2] += m * (c[0] * f[1] - c[1] * f[0]) - self.yaw_inertia * eps;
        e
    }

    /// LOCAL sinkage: `∫ R'_b(z(y)) side(y) dy` by Gauss–Legendre, with the side of
    /// [`WedgeSide`] (the contact cut where the side starts and ends its blend, model §4.5).
    fn bulldozing_local(&self, st: &UnitState, i: usize, slip: &Slip) -> (f64, f64) {
        let p = &st.pressure[i];
        let side = WedgeSide::of(slip, self.wedge_blend);
        let (cuts, n) = side.pieces(p.y_lo, p.y_hi);
        let mut fx = 0.0;
        let mut m = 0.0;
        for k in 0..n {
            let (a, b) = (cuts[k], cuts[k + 1]);
            let (h, c) = (0.5 * (b - a), 0.5 * (a + b));
            for &(t, w) in quadrature::rule(16) {
                let y = c + h * t;
                let z = soil::sinkage(&self.soil, st.k_eq[i], p.at(y));
                let rb = soil::bulldozing_per_length(&self.soil, z) * side.at(y);
                fx += rb * w * h;
                m -= rb * y * w * h;
            }
        }
        (fx, m)
    }
}

/// Drift angle (lateral sliding over longitudinal velocity) over which a turn's wedge side is
/// blended besides its band ([`WEDGE_BAND`]), rad \[D\]: none, so the band of a turn is `ε`
/// at every radius and the wedge is model §4.5's `sgn(y − D)` at full value on every valid turn
/// (a parameter of [`WedgeSide`] all the same: the solver's homotopy widens it on its way to
/// an answer).
pub const WEDGE_DRIFT_BLEND: f64 = 0.0;

/// Drift blend of the wedge on straight travel, rad \[D\]. At `κ = 0` the lateral sliding is
/// one number per unit, so the side is one number too, `sgn` of the drift, set-valued where the
/// drift is zero: a unit whose wedge holds it without sliding (a side inside `(−1, 1)`) is then
/// statically indeterminate, as COULOMB straight travel is (terrain §1, and for the same
/// reason: the wedge depends on the direction of sliding only). The blend picks the member in
/// which the wedge adds no yaw moment, so that level straight travel carries no lateral force;
/// the `κ → 0+` limit of turns, whose wedge resists their rotation with its full moment however
/// wide they are, is another member, and the answer says so (`wedge_held`).
pub const STRAIGHT_WEDGE_BLEND: f64 = 1e-4;

/// Half-width of the band about the line `y = D` of a turn over which the side is blended, m
/// \[D\] (model §4.5's smoothed sign, a length and not a drift: the bulldozing force of a turn
/// is the spec's `sgn(y − D)` wedge whatever the radius).
pub const WEDGE_BAND: f64 = 1e-3;

/// The C¹ sign of the blend: `sgn t` for `|t| ≥ 1`, `t (3 − t²)/2` inside.
#[inline]
fn blended_sign(t: f64) -> f64 {
    if t.abs() >= 1.0 {
        t.signum()
    } else {
        0.5 * t * (3.0 - t * t)
    }
}

/// The derivative of [`blended_sign`]: `3 (1 − t²)/2` inside, 0 outside.
#[inline]
fn blended_sign_slope(t: f64) -> f64 {
    if t.abs() >= 1.0 {
        0.0
    } else {
        1.5 * (1.0 - t * t)
    }
}

/// The side the wedge pushes along a track (model §4.5): `+1` toward `+x` where the track slides
/// toward `−x` (ahead of the IC on a left turn), `−1` where it slides toward `+x` (behind it).
///
/// Spec §4.5 writes it as `sgn(y − D)` on a turn; its LOCAL note allows a smoothed sign. Here
/// the sign is of the lateral sliding velocity `V_x = u − κ y` itself, blended over
/// `|V_x| < s = δ₀ ŵ + κ ε`: `side(y) = −S((u − κ y)/s)`, `ŵ = max(|w|, 1e-3)`,
/// `δ₀` the unit's drift blend ([`WEDGE_DRIFT_BLEND`]), `ε` = [`WEDGE_BAND`], `S` the
/// `blended_sign`. On a turn of radius `R` the blend is the band `|y − D| < ε + δ₀ R` (1 mm with
/// the model's `δ₀ = 0`), and the force is the spec's to round-off while the band lies inside the contact,
/// the blend being odd about `D`: the wedge does not fade as the radius grows. Straight travel
/// blends in the drift alone ([`STRAIGHT_WEDGE_BLEND`]).
#[derive(Debug, Clone, Copy)]
pub struct WedgeSide {
    t0: f64,
    c: f64,
}

impl WedgeSide {
    /// The side of `slip`'s track, with the drift blend `blend` (rad, [`WEDGE_DRIFT_BLEND`]).
    pub fn of(slip: &Slip, blend: f64) -> WedgeSide {
        let scale = 1.0 / Self::width(slip, blend);
        WedgeSide {
            t0: slip.u * scale,
            c: slip.kappa * scale,
        }
    }

    /// The blend's half-width in the lateral sliding velocity, `s = δ₀ ŵ + κ ε` (per unit
    /// reference speed).
    #[inline]
    fn width(slip: &Slip, blend: f64) -> f64 {
        (blend * slip.w.abs().max(1e-3) + slip.kappa * WEDGE_BAND).max(f64::MIN_POSITIVE)
    }

    /// Blend coordinate `t` at `y`.
    #[inline]
    fn t(&self, y: f64) -> f64 {
        self.t0 - self.c * y
    }

    /// `side(y)`, in [−1, 1].
    #[inline]
    pub fn at(&self, y: f64) -> f64 {
        -blended_sign(self.t(y))
    }

    /// `[lo, hi]` cut where `t = ±1` (up to three pieces, each either all outside the blend,
    /// where the side is constant, or all inside it, where it is a cubic in `y`). Returns the
    /// cut points and the number of pieces.
    fn pieces(&self, lo: f64, hi: f64) -> ([f64; 4], usize) {
        let mut cuts = [lo, hi, hi, hi];
        let mut n = 1;
        if self.c > 0.0 {
            // t falls with y: t = +1 first, then t = −1.
            for y in [(self.t0 - 1.0) / self.c, (self.t0 + 1.0) / self.c] {
                if y > cuts[n - 1] && y < hi {
                    cuts[n] = y;
                    n += 1;
                    cuts[n] = hi;
                }
            }
        }
        (cuts, n)
    }

    /// Whether the piece `[a, b]` lies inside the blend (its side varies).
    #[inline]
    fn blends(&self, a: f64, b: f64) -> bool {
        self.t(0.5 * (a + b)).abs() < 1.0
    }
}

/// Gauss–Legendre points on the blend band: three are exact for its polynomials (degree ≤ 5).
const BAND_POINTS: usize = 3;

/// Uniform-sinkage bulldozing force and moment about the unit centre (model §4.5): `R'_b ∫ side`
/// and `−R'_b ∫ y side` over the contact, with the side of [`WedgeSide`]: exactly the spec's
/// `F_bx = R'_b((a2 − a1) − (b2 − b1))` and `M_b` outside the blend band (by pieces, in closed
/// form), the blend band's cubic by three-point Gauss–Legendre (exact).
pub fn bulldozing_mean(rb: f64, y: [f64; 2], slip: &Slip, blend: f64) -> (f64, f64) {
    let side = WedgeSide::of(slip, blend);
    let (cuts, n) = side.pieces(y[0], y[1]);
    let (mut f, mut m) = (0.0, 0.0);
    for k in 0..n {
        let (a, b) = (cuts[k], cuts[k + 1]);
        if side.blends(a, b) {
            let (h, c) = (0.5 * (b - a), 0.5 * (a + b));
            for &(t, w) in quadrature::rule(BAND_POINTS) {
                let yy = c + h * t;
                let s = side.at(yy) * w * h;
                f += s;
                m += s * yy;
            }
        } else {
            let s = side.at(0.5 * (a + b));
            f += s * (b - a);
            m += s * (b * b - a * a) / 2.0;
        }
    }
    (rb * f, -rb * m)
}

/// `∂(F_bx, M_b)/∂D` and `∂(F_bx, M_b)/∂X` of [`bulldozing_mean`] on a turn whose unit centre
/// `(X, D)` moves at fixed `κ` (`u = κ D`, `w = −κ X`), for the closed-form Jacobian: nonzero only on the
/// blend band, integrated there exactly by three-point Gauss–Legendre. Outside the band the
/// side is constant, so with the band inside the contact `∂F_bx/∂D = −2 R'_b` and
/// `∂M_b/∂D = 2 R'_b D` (the spec's full-contact formulas differentiated).
pub fn bulldozing_mean_gradient(rb: f64, y: [f64; 2], slip: &Slip, blend: f64) -> [[f64; 2]; 2] {
    let side = WedgeSide::of(slip, blend);
    let (cuts, n) = side.pieces(y[0], y[1]);
    // ŵ = |w| = κ |X| unless clamped; t = κ (D − y)/s, s = δ₀ ŵ + κ ε: ∂t/∂D = c and
    // ∂t/∂X = −(t/s) ∂s/∂X = t δ₀ κ sgn(w)/s.
    let w_free = slip.w.abs() > 1e-3;
    let dt_dx = blend * slip.kappa * slip.w.signum() / WedgeSide::width(slip, blend);
    let mut g = [[0.0; 2]; 2];
    for k in 0..n {
        let (a, b) = (cuts[k], cuts[k + 1]);
        if !side.blends(a, b) {
            continue;
        }
        let (h, c) = (0.5 * (b - a), 0.5 * (a + b));
        for &(t, w) in quadrature::rule(BAND_POINTS) {
            let yy = c + h * t;
            let tt = side.t(yy);
            // ∂side/∂t = −S'(t).
            let ds = -blended_sign_slope(tt) * w * h;
            let dt = [side.c, if w_free { tt * dt_dx } else { 0.0 }];
            for q in 0..2 {
                g[q][0] += rb * ds * dt[q];
                g[q][1] -= rb * ds * dt[q] * yy;
            }
        }
    }
    g
}

/// `∂(F_bx, M_b)/∂u` and `∂(F_bx, M_b)/∂w` of [`bulldozing_mean`] on straight travel
/// (`κ = 0`, for the closed-form Jacobian of terrain §1): the side `−S(t0)` is one number
/// for the whole track, `t0 = u/(δ₀ ŵ)` with `ŵ = max(|w|, 1e-3)` ([`WedgeSide`] at `κ = 0`), so `F_bx = R'_b side L_c` and
/// `M_b = −R'_b side (y_hi² − y_lo²)/2`, and only the blend's slope `S'(t0)` moves them.
pub fn bulldozing_straight_gradient(
    rb: f64,
    y: [f64; 2],
    slip: &Slip,
    blend: f64,
) -> [[f64; 2]; 2] {
    debug_assert!(slip.kappa == 0.0, "straight travel has κ = 0");
    let side = WedgeSide::of(slip, blend);
    let t0 = side.t0;
    // ∂side/∂t0 = −S'(t0); ∂t0/∂u = 1/(δ₀ ŵ), ∂t0/∂w = −t0 sgn(w)/|w| unless ŵ is clamped.
    let ds = -blended_sign_slope(t0);
    let dt = [
        1.0 / WedgeSide::width(slip, blend),
        if slip.w.abs() > 1e-3 {
            -t0 * slip.w.signum() / slip.w.abs()
        } else {
            0.0
        },
    ];
    let (len, first) = (y[1] - y[0], (y[1] * y[1] - y[0] * y[0]) / 2.0);
    dt.map(|d| [rb * ds * d * len, -rb * ds * d * first])
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A drift blend for the unit tests of straight travel's uniform side, rad.
    const B: f64 = 1e-6;

    #[test]
    fn bulldozing_full_contact_closed_form() {
        // Full contact, |D| ≤ L/2: F_bx = −2 R'_b D, M_b = −R'_b (L²/4 − D²) (model §4.5). The
        // blend band |y − D| < h, h = ε + δ₀ |X| (1.009 mm here), leaves the force exact (the blend
        // is odd about D) and adds to the moment exactly −R'_b ∫ s (S(s/h) − sgn s) ds =
        // 0.2 R'_b h² (hand integral: ∫₀¹ τ (3τ − τ³)/2 dτ = 0.4 against ∫₀¹ τ dτ = 0.5).
        let (rb, l) = (73.38, 1.9);
        let h = WEDGE_BAND + WEDGE_DRIFT_BLEND * 9.0;
        for d in [-0.9, -0.3, 0.0, 0.42] {
            let (f, m) = bulldozing_mean(
                rb,
                [-l / 2.0, l / 2.0],
                &Slip::from_centre(-9.0, d, 9.0),
                WEDGE_DRIFT_BLEND,
            );
            assert!((f + 2.0 * rb * d).abs() < 1e-12);
            let spec = -rb * (l * l / 4.0 - d * d);
            assert!((m - spec - 0.2 * rb * h * h).abs() < 1e-12, "{m} vs {spec}");
        }
        // IC outside the contact: the whole track slides one way.
        let (f, _) = bulldozing_mean(
            rb,
            [-l / 2.0, l / 2.0],
            &Slip::from_centre(-9.0, 2.0, 9.0),
            WEDGE_DRIFT_BLEND,
        );
        assert!((f + rb * l).abs() < 1e-12);
        // Straight travel drifting toward +x (u > 0) is the limit D → +∞: all behind the IC.
        let straight = |u: f64| Slip::new(0.0, u, 1.0, 1.02);
        let far = Slip::from_centre(-1e9, 1e7, 1e9);
        let (f0, m0) = bulldozing_mean(rb, [-l / 2.0, l / 2.0], &straight(0.05), B);
        let (f1, m1) = bulldozing_mean(rb, [-l / 2.0, l / 2.0], &far, B);
        assert!((f0 - f1).abs() < 1e-12 * rb && (m0 - m1).abs() < 1e-12 * rb);
        assert!((f0 + rb * l).abs() < 1e-12 * rb);
        // No drift, no wedge; and the blend is odd in the drift.
        assert_eq!(
            bulldozing_mean(rb, [-l / 2.0, l / 2.0], &straight(0.0), B).0,
            0.0
        );
        let (fp, _) = bulldozing_mean(rb, [-l / 2.0, l / 2.0], &straight(3e-7), B);
        let (fm, _) = bulldozing_mean(rb, [-l / 2.0, l / 2.0], &straight(-3e-7), B);
        assert!(fp < 0.0 && (fp + fm).abs() < 1e-12 && fp.abs() < rb * l);
    }

    /// The closed-form Jacobian's wedge derivatives are the derivatives of [`bulldozing_mean`]:
    /// against central differences in `D` and `X`, with the blend band inside the contact, at
    /// its end, and (a wide turn) over the whole contact.
    #[test]
    fn bulldozing_gradient_matches_differences() {
        let (rb, y) = (73.38, [-0.95, 0.95]);
        let mut checked = 0;
        for (x, d) in [
            (-9.0, 0.2),
            (-9.0, 0.9495),
            (-400.0, 0.93),
            (-3000.0, 0.1),
            (-3000.0, -1.0),
            (5000.0, 0.4),
        ] {
            let g =
                bulldozing_mean_gradient(rb, y, &Slip::from_centre(x, d, 9.0), WEDGE_DRIFT_BLEND);
            let at = |x: f64, d: f64| {
                bulldozing_mean(rb, y, &Slip::from_centre(x, d, 9.0), WEDGE_DRIFT_BLEND)
            };
            let band = WEDGE_BAND + WEDGE_DRIFT_BLEND * x.abs();
            let h = 1e-6 * band;
            let fd = |q: usize| {
                let (dx, dd) = if q == 0 { (0.0, h) } else { (h, 0.0) };
                let (p, m) = (at(x + dx, d + dd), at(x - dx, d - dd));
                [(p.0 - m.0) / (2.0 * h), (p.1 - m.1) / (2.0 * h)]
            };
            for q in 0..2 {
                let n = fd(q);
                for c in 0..2 {
                    let scale = rb / band;
                    assert!(
                        (g[q][c] - n[c]).abs() <= 1e-5 * scale,
                        "X {x} D {d} q {q} c {c}: {} vs {}",
                        g[q][c],
                        n[c]
                    );
                    checked += usize::from(n[c].abs() > 1e-3 * rb);
                }
            }
        }
        assert!(checked >= 8, "{checked} derivatives were not zero");
    }

    /// The wedge of a near-straight turn is model §4.5's whatever the radius (it does not fade
    /// as `R` grows): with the IC at `D = u/κ` on the track `F_bx = −2 R'_b D` and
    /// `M_b = −R'_b (L²/4 − D²)`, off it the whole track slides one way (`∓R'_b L`); and the
    /// force is continuous in the drift, a ramp across the contact.
    #[test]
    fn near_straight_wedge_is_the_spec_wedge_at_any_radius() {
        let (rb, l) = (73.38, 1.9);
        let y = [-l / 2.0, l / 2.0];
        for kappa in [1e-3, 2.4e-6, 1e-7] {
            let slip = |d: f64| Slip::new(kappa, kappa * d, 1.0, 1.02);
            for d in [-0.9, -0.3, 0.0, 0.42, 0.9] {
                let (f, m) = bulldozing_mean(rb, y, &slip(d), WEDGE_DRIFT_BLEND);
                assert!(
                    (f + 2.0 * rb * d).abs() <= 1e-9 * rb,
                    "κ {kappa} D {d}: {f}"
                );
                let spec = -rb * (l * l / 4.0 - d * d);
                // The 1 mm band's own moment, 0.2 R'_b ε² (see the full-contact test).
                let band = 0.2 * rb * WEDGE_BAND * WEDGE_BAND;
                assert!((m - spec - band).abs() <= 1e-9 * rb, "κ {kappa} D {d}: {m}");
            }
            for d in [-5.0, 1.5, 1e4] {
                let (f, _) = bulldozing_mean(rb, y, &slip(d), WEDGE_DRIFT_BLEND);
                assert!(
                    (f + rb * l * f64::signum(d)).abs() <= 1e-9 * rb,
                    "κ {kappa} D {d}"
                );
            }
            // Continuous: across the contact in steps of 1 cm of D the force moves by at
            // most 2 R'_b × 1 cm.
            let mut last = bulldozing_mean(rb, y, &slip(-1.2), WEDGE_DRIFT_BLEND).0;
            for k in 1..=240 {
                let now =
                    bulldozing_mean(rb, y, &slip(-1.2 + 0.01 * k as f64), WEDGE_DRIFT_BLEND).0;
                assert!(
                    (now - last).abs() <= 2.0 * rb * 0.01 * (1.0 + 1e-9),
                    "κ {kappa}"
                );
                last = now;
            }
        }
    }
}
