//! Track–soil shear forces and moments of one track (model §4.2–4.4).
//!
//! Ground-on-track forces in unit axes for the friction direction of §4.2 (opposite to the
//! sliding velocity about the track's instantaneous centre `(ξ, D)`, regularised by `ε`).
//! `closed_form` evaluates the Coulomb law over the linear pressure exactly; `quadrature` is the
//! spec's Gauss–Legendre reference and the path for the Janosi–Hanamoto laws on a turn;
//! `uniform` is their closed form on straight travel (terrain §1), where the sliding
//! velocity is the same over the whole track.

pub mod closed_form;
pub mod quadrature;
pub mod uniform;

/// Regularisation of the friction direction `ε`, m (model §4.2).
pub const EPS: f64 = 1e-3;

/// Contact patch of one track with its linear pressure `p(y) = p0 + p1 y` (unit axes, m, Pa).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Patch {
    /// Lateral extent `[x_i − b/2, x_i + b/2]`, m.
    pub x: [f64; 2],
    /// Contact interval `[y_lo, y_hi]`, m.
    pub y: [f64; 2],
    /// Pressure at `y = 0`, Pa.
    pub p0: f64,
    /// Pressure gradient, Pa/m.
    pub p1: f64,
}

/// Sliding state of one track in velocity form (model §2.5, §4.2; terrain §1), exact for every
/// path curvature including straight travel.
///
/// The sliding velocity of the contact element at `(x, y)` (unit axes, relative to `O_k`) is
/// `V_s = (u − κ y, w + κ x − ν)`, in units of a reference speed: per unit speed of `O_1` in
/// curvature mode (`κ = 1/R_1`), per unit yaw rate in modes A and B (`κ = 1`, so that
/// `(u, w, ν) = (Y_k, −X_k, λ_i)`: [`Slip::from_centre`]). Nothing below depends on which
/// reference is used. For `κ > 0` the track's instantaneous centre is `(ξ, D) = ((ν − w)/κ, u/κ)`;
/// at `κ = 0` it is at infinity and `V_s` is uniform over the track.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Slip {
    /// Yaw rate per unit reference speed `κ ≥ 0`, 1/m (1 in the IC form).
    pub kappa: f64,
    /// Lateral velocity of `O_k`, `u = κ Y_k`, per unit reference speed.
    pub u: f64,
    /// Longitudinal velocity of `O_k`, `w = −κ X_k`, per unit reference speed.
    pub w: f64,
    /// Belt speed `ν = κ λ_i`, per unit reference speed.
    pub nu: f64,
    /// The belt's speed over that of `O_k` along the unit's axis, `ν − w`, per unit reference
    /// speed. Carried apart from `ν` and `w` because near straight travel both are about 1
    /// while this difference is of order `κ L` under COULOMB: as a difference of the two it
    /// would keep only `2e-16/κ` m of the IC's lateral position `ξ = (ν − w)/κ`, and the
    /// forces of a track whose IC lies within it move by `2 μ W/b` per metre of `ξ`
    /// (terrain §1: the turns must reach their limit at every radius).
    pub excess: f64,
}

impl Slip {
    /// The IC form of modes A and B: turning centre `(X_k, Y_k)` in unit axes and the belt's
    /// `λ = v_i/Ω`, m (reference: unit yaw rate).
    pub fn from_centre(x_k: f64, y_k: f64, lambda: f64) -> Slip {
        Slip {
            kappa: 1.0,
            u: y_k,
            w: -x_k,
            nu: lambda,
            excess: lambda + x_k,
        }
    }

    /// The velocity form from `(κ, u, w, ν)`, with `ν − w` as their difference (exact enough
    /// wherever the slip is not of order `κ L` at `w ≈ 1`; see [`Slip::excess`]).
    pub fn new(kappa: f64, u: f64, w: f64, nu: f64) -> Slip {
        Slip {
            kappa,
            u,
            w,
            nu,
            excess: nu - w,
        }
    }

    /// The track's instantaneous centre `(ξ, D)` in unit axes, m; `None` at `κ = 0`.
    pub fn centre(&self) -> Option<(f64, f64)> {
        (self.kappa > 0.0).then(|| (self.excess / self.kappa, self.u / self.kappa))
    }

    /// Sliding velocity `V_s` at `(x, y)`, per unit reference speed.
    #[inline]
    pub fn velocity_at(&self, x: f64, y: f64) -> [f64; 2] {
        [self.u - self.kappa * y, self.kappa * x - self.excess]
    }
}

/// Resultants of the shear stress on one track (model §4.4), ground on track, unit axes.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Friction {
    /// Lateral force `F_x`, N.
    pub fx: f64,
    /// Longitudinal force `F_y` (+ traction), N.
    pub fy: f64,
    /// Yaw moment about the unit centre `M_O`, N m.
    pub m_o: f64,
    /// Yaw moment about the track's IC `M_IC` (≤ 0), N m; 0 on straight travel, where the IC is
    /// at infinity and the moment about it has no finite value.
    pub m_ic: f64,
}

/// Shear law parameters, already resolved from the soil and options.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Law {
    /// `τ = μ1 p`.
    Coulomb {
        /// `μ1`.
        mu: f64,
    },
    /// `τ = μ1 p (1 − e^(−j/K))`.
    Fjh {
        /// `μ1`.
        mu: f64,
        /// `K`, m.
        k: f64,
    },
    /// `τ = (c + p tan φ)(1 − e^(−j/K))`.
    Mcjh {
        /// Cohesion, Pa.
        c: f64,
        /// `tan φ`.
        tan_phi: f64,
        /// `K`, m.
        k: f64,
    },
}
