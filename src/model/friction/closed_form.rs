//! Coulomb friction over a rectangle with linear pressure, in closed form (spec §4.4).
//!
//! With `u = x − ξ`, `w = y − D`, `ρ = sqrt(u² + w² + ε²)` and `p = P + p1 w` (`P = p0 + p1 D`):
//! `F_x = μ ∬ p w/ρ`, `F_y = −μ ∬ p u/ρ`, `M_IC = −μ ∬ p (u² + w²)/ρ`,
//! `M_O = M_IC + ξ F_y − D F_x`. Each double integral is a sum of a corner function `G(u, w)`
//! with `∂²G/∂u∂w = integrand` over the four corners of the patch: sqrt/log/atan terms.

use super::{EPS, Friction, Patch};

/// `ln(s + sqrt(s² + a2))` without cancellation for negative `s`.
#[inline]
fn ln_plus(s: f64, r: f64, a2: f64) -> f64 {
    if s >= 0.0 {
        (s + r).ln()
    } else {
        (a2 / (r - s)).ln()
    }
}

/// Corner-function values of the seven base integrands at `(u, w)`, in the order
/// `[w/ρ, w²/ρ, u/ρ, uw/ρ, (u²+w²)/ρ, (u²+w²)w/ρ]`.
#[inline]
fn corner(u: f64, w: f64) -> [f64; 6] {
    let e2 = EPS * EPS;
    let a2w = w * w + e2; // for ln(u + ρ)
    let a2u = u * u + e2; // for ln(w + ρ)
    let r = (u * u + a2w).sqrt();
    let lw = ln_plus(u, r, a2w); // ln(u + ρ)
    let lu = ln_plus(w, r, a2u); // ln(w + ρ)
    let g1 = u * lu + w * lw - EPS * (u * w / (EPS * r)).atan(); // 1/ρ
    let gw = 0.5 * (u * r + a2w * lw); // w/ρ
    let gu = 0.5 * (w * r + a2u * lu); // u/ρ
    let guw = r * r * r / 3.0; // uw/ρ
    let grho = (u * w * r + 0.5 * u * a2u * lu + 0.5 * w * a2w * lw + e2 * g1) / 3.0; // ρ
    let gw2 = w * gw - grho; // w²/ρ
    let gwrho = ((u / 8.0) * (2.0 * u * u + 5.0 * a2w) * r + 0.375 * a2w * a2w * lw) / 3.0; // wρ
    [gw, gw2, gu, guw, grho - e2 * g1, gwrho - e2 * gw]
}

/// Coulomb (`τ = μ p`) friction resultants of one track with IC at `(xi, d)`.
pub fn coulomb(patch: &Patch, mu: f64, xi: f64, d: f64) -> Friction {
    let (u1, u2) = (patch.x[0] - xi, patch.x[1] - xi);
    let (w1, w2) = (patch.y[0] - d, patch.y[1] - d);
    let c22 = corner(u2, w2);
    let c12 = corner(u1, w2);
    let c21 = corner(u2, w1);
    let c11 = corner(u1, w1);
    let mut i = [0.0; 6];
    for k in 0..6 {
        i[k] = c22[k] - c12[k] - c21[k] + c11[k];
    }
    let big_p = patch.p0 + patch.p1 * d;
    let p1 = patch.p1;
    let fx = mu * (big_p * i[0] + p1 * i[1]);
    let fy = -mu * (big_p * i[2] + p1 * i[3]);
    let m_ic = -mu * (big_p * i[4] + p1 * i[5]);
    Friction {
        fx,
        fy,
        m_o: m_ic + xi * fy - d * fx,
        m_ic,
    }
}
