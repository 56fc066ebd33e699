//! Track–soil shear forces and moments of one track (spec §4.2–4.4).
//!
//! Ground-on-track forces in unit axes for the friction direction of §4.2 (opposite to the
//! sliding velocity about the track's instantaneous centre `(ξ, D)`, regularised by `ε`).
//! `closed_form` evaluates the Coulomb law over the linear pressure exactly; `quadrature` is the
//! spec's Gauss–Legendre reference and the only path for the Janosi–Hanamoto laws.

pub mod closed_form;
pub mod quadrature;

/// Regularisation of the friction direction `ε`, m (spec §4.2).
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

/// Instantaneous centre of a track and, for the shear displacement, the unit's turning centre
/// and the belt's `λ = v_i/Ω` (spec §2.5, §4.3). m.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Slip {
    /// Lateral IC position `ξ_i = X_k + λ_i`.
    pub xi: f64,
    /// Longitudinal IC position `D_i = Y_k`.
    pub d: f64,
    /// Turning centre `X_k` in unit axes.
    pub x_k: f64,
    /// `λ_i = v_i / Ω`.
    pub lambda: f64,
}

/// Resultants of the shear stress on one track (spec §4.4), ground on track, unit axes.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Friction {
    /// Lateral force `F_x`, N.
    pub fx: f64,
    /// Longitudinal force `F_y` (+ traction), N.
    pub fy: f64,
    /// Yaw moment about the unit centre `M_O`, N m.
    pub m_o: f64,
    /// Yaw moment about the track's IC `M_IC` (≤ 0), N m.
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
