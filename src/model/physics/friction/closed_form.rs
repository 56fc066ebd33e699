//! Coulomb friction over a rectangle with linear pressure, in closed form (model §4.4).
//!
//! With `u = x − ξ`, `w = y − D`, `ρ = sqrt(u² + w² + ε²)` and `p = P + p1 w` (`P = p0 + p1 D`):
//! `F_x = μ ∬ p w/ρ`, `F_y = −μ ∬ p u/ρ`, `M_IC = −μ ∬ p (u² + w²)/ρ`,
//! `M_O = M_IC + ξ F_y − D F_x`. Each double integral is a sum of a corner function `G(u, w)`
//! with `∂²G/∂u∂w = integrand` over the four corners of the patch: sqrt/log/atan terms.
//!
//! The corner sums cancel as the IC moves away: each corner value grows like the square of its
//! distance while the resultants stay of the patch's size, so at 100 m the closed form keeps
//! ten digits, at 1 km seven and at 10 km none of the moment's. Where the IC lies beyond
//! [`FAR_FIELD_RATIO`] half-sides from the patch's centre, the integrand is smooth across the
//! patch (its nearest singularity that far away) and an 8 × 8 Gauss–Legendre product rule is
//! exact to round-off, so the resultants come from that rule instead (`far_field`). Wide
//! turns put sliding tracks' ICs there: a belt that slips by 2 % of the speed at `R = 100 km`
//! has its IC 2 km from the track.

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

/// Partial derivatives `∂G/∂u` and `∂G/∂w` of the six corner functions at `(u, w)`: the single
/// integrals of each integrand along `w` and along `u` (same order as [`corner`]). They reuse
/// the corner's square root and logarithms, so the gradient costs little more than the value.
#[inline]
fn corner_with_gradient(u: f64, w: f64) -> ([f64; 6], [f64; 6], [f64; 6]) {
    let e2 = EPS * EPS;
    let a2w = w * w + e2;
    let a2u = u * u + e2;
    let r = (u * u + a2w).sqrt();
    let lw = ln_plus(u, r, a2w); // ln(u + ρ)
    let lu = ln_plus(w, r, a2u); // ln(w + ρ)
    let g1 = u * lu + w * lw - EPS * (u * w / (EPS * r)).atan();
    let gw = 0.5 * (u * r + a2w * lw);
    let gu = 0.5 * (w * r + a2u * lu);
    let guw = r * r * r / 3.0;
    let grho = (u * w * r + 0.5 * u * a2u * lu + 0.5 * w * a2w * lw + e2 * g1) / 3.0;
    let gw2 = w * gw - grho;
    let gwrho = ((u / 8.0) * (2.0 * u * u + 5.0 * a2w) * r + 0.375 * a2w * a2w * lw) / 3.0;
    let value = [gw, gw2, gu, guw, grho - e2 * g1, gwrho - e2 * gw];
    // ∂/∂u = ∫ integrand dw
    let du = [
        r,
        0.5 * (w * r - a2u * lu),
        u * lu,
        u * r,
        0.5 * w * r + 0.5 * (u * u - e2) * lu,
        r * r * r / 3.0 - e2 * r,
    ];
    // ∂/∂w = ∫ integrand du
    let half = 0.5 * u * r + 0.5 * (w * w - e2) * lw;
    let dw = [w * lw, w * w * lw, r, w * r, half, w * half];
    (value, du, dw)
}

/// Distance of the IC from the patch's centre, in the patch's larger half-side, beyond which
/// the resultants come from `far_field`. An `n`-point Gauss rule errs by about `ρ^(−2n)`
/// for an integrand whose singularity (here the IC, off by `ε` into the complex plane) lies
/// at `ρ ≈ 2 a` half-sides (`a` this ratio less one); at 12 and `n = 8`, about `1e-21`. The
/// closed form keeps 13 digits up to it.
pub const FAR_FIELD_RATIO: f64 = 12.0;

/// Points of the far-field Gauss–Legendre rule along each side.
const FAR_FIELD_POINTS: usize = 8;

/// The patch's half-sides `(h_x, h_y)` and centre `(c_x, c_y)`, m.
fn half_sides_and_centre(patch: &Patch) -> ([f64; 2], [f64; 2]) {
    (
        [
            0.5 * (patch.x[1] - patch.x[0]),
            0.5 * (patch.y[1] - patch.y[0]),
        ],
        [
            0.5 * (patch.x[1] + patch.x[0]),
            0.5 * (patch.y[1] + patch.y[0]),
        ],
    )
}

/// Whether the IC `(ξ, D)` lies in the far field of `patch` ([`FAR_FIELD_RATIO`]).
fn is_far(patch: &Patch, xi: f64, d: f64) -> bool {
    let ([hx, hy], [cx, cy]) = half_sides_and_centre(patch);
    (xi - cx).hypot(d - cy) > FAR_FIELD_RATIO * hx.max(hy)
}

/// The resultants and their `ξ`, `D` derivatives (as [`coulomb_with_gradient`]) by an 8 × 8
/// Gauss–Legendre product rule over the patch, the moments taken directly about `O` and the
/// IC: for a far IC the integrand is smooth and the rule exact to round-off, where the
/// corner sums cancel (see the module's notes). Element force `μ p (w, −u)/ρ` with
/// `u = x − ξ`, `w = y − D`, `ρ = √(u² + w² + ε²)`.
fn far_field(patch: &Patch, mu: f64, xi: f64, d: f64) -> [Friction; 3] {
    let rule = super::quadrature::rule(FAR_FIELD_POINTS);
    let ([hx, hy], [cx, cy]) = half_sides_and_centre(patch);
    let e2 = EPS * EPS;
    // Sums of value, ∂/∂ξ and ∂/∂D of (f_x, f_y, x f_y − y f_x, u f_y − w f_x) per μ.
    let mut acc = [[0.0f64; 4]; 3];
    for &(ty, wy) in rule {
        let y = cy + hy * ty;
        let w = y - d;
        let p = patch.p0 + patch.p1 * y;
        for &(tx, wx) in rule {
            let x = cx + hx * tx;
            let u = x - xi;
            let r2 = u * u + w * w + e2;
            let inv = 1.0 / r2.sqrt();
            let inv3 = inv / r2;
            let wt = wx * wy * hx * hy * p;
            // f_x = p w/ρ, f_y = −p u/ρ; ∂u/∂ξ = ∂w/∂D = −1.
            let (fx, fy) = (w * inv, -u * inv);
            let (fx_xi, fy_xi) = (w * u * inv3, inv - u * u * inv3);
            let (fx_d, fy_d) = (-inv + w * w * inv3, -u * w * inv3);
            // Moments about O (x f_y − y f_x) and about the IC (u f_y − w f_x = −(u² + w²)/ρ).
            let mo = x * fy - y * fx;
            let mo_xi = x * fy_xi - y * fx_xi;
            let mo_d = x * fy_d - y * fx_d;
            let q = u * u + w * w;
            let mic = -q * inv;
            let mic_xi = 2.0 * u * inv - q * u * inv3;
            let mic_d = 2.0 * w * inv - q * w * inv3;
            for (a, v) in acc.iter_mut().zip([
                [fx, fy, mo, mic],
                [fx_xi, fy_xi, mo_xi, mic_xi],
                [fx_d, fy_d, mo_d, mic_d],
            ]) {
                for k in 0..4 {
                    a[k] += wt * v[k];
                }
            }
        }
    }
    acc.map(|a| Friction {
        fx: mu * a[0],
        fy: mu * a[1],
        m_o: mu * a[2],
        m_ic: mu * a[3],
    })
}

/// Coulomb resultants and their derivatives with respect to the IC position `ξ` and `D`:
/// `(value, ∂/∂ξ, ∂/∂D)`. Used for the solver's analytic Jacobian.
pub fn coulomb_with_gradient(patch: &Patch, mu: f64, xi: f64, d: f64) -> [Friction; 3] {
    if is_far(patch, xi, d) {
        return far_field(patch, mu, xi, d);
    }
    let (u1, u2) = (patch.x[0] - xi, patch.x[1] - xi);
    let (w1, w2) = (patch.y[0] - d, patch.y[1] - d);
    let c22 = corner_with_gradient(u2, w2);
    let c12 = corner_with_gradient(u1, w2);
    let c21 = corner_with_gradient(u2, w1);
    let c11 = corner_with_gradient(u1, w1);
    // Summed in [`coulomb`]'s order, so the value is its value bit for bit (a fused
    // evaluation takes its forces from here).
    let combine = |c22: [f64; 6], c12: [f64; 6], c21: [f64; 6], c11: [f64; 6]| {
        let mut s = [0.0; 6];
        for k in 0..6 {
            s[k] = c22[k] - c12[k] - c21[k] + c11[k];
        }
        s
    };
    let i = combine(c22.0, c12.0, c21.0, c11.0);
    let di_u = combine(c22.1, c12.1, c21.1, c11.1);
    let di_w = combine(c22.2, c12.2, c21.2, c11.2);
    let big_p = patch.p0 + patch.p1 * d;
    let p1 = patch.p1;
    let fx = mu * (big_p * i[0] + p1 * i[1]);
    let fy = -mu * (big_p * i[2] + p1 * i[3]);
    let m_ic = -mu * (big_p * i[4] + p1 * i[5]);
    let value = Friction {
        fx,
        fy,
        m_o: m_ic + xi * fy - d * fx,
        m_ic,
    };
    // Moving ξ (D) by +h moves u (w) by −h at every corner; P = p0 + p1 D also moves with D.
    let dxi = {
        let fx_ = -mu * (big_p * di_u[0] + p1 * di_u[1]);
        let fy_ = mu * (big_p * di_u[2] + p1 * di_u[3]);
        let mic_ = mu * (big_p * di_u[4] + p1 * di_u[5]);
        Friction {
            fx: fx_,
            fy: fy_,
            m_o: mic_ + fy + xi * fy_ - d * fx_,
            m_ic: mic_,
        }
    };
    let dd = {
        let fx_ = mu * (-big_p * di_w[0] - p1 * di_w[1] + p1 * i[0]);
        let fy_ = -mu * (-big_p * di_w[2] - p1 * di_w[3] + p1 * i[2]);
        let mic_ = -mu * (-big_p * di_w[4] - p1 * di_w[5] + p1 * i[4]);
        Friction {
            fx: fx_,
            fy: fy_,
            m_o: mic_ + xi * fy_ - fx - d * fx_,
            m_ic: mic_,
        }
    };
    [value, dxi, dd]
}

/// Coulomb (`τ = μ p`) friction resultants of one track with IC at `(xi, d)`.
pub fn coulomb(patch: &Patch, mu: f64, xi: f64, d: f64) -> Friction {
    if is_far(patch, xi, d) {
        return far_field(patch, mu, xi, d)[0];
    }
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

#[cfg(test)]
mod tests {
    use super::super::quadrature::{Resolution, integrate};
    use super::super::{Law, Slip};
    use super::*;

    fn patches() -> Vec<(Patch, f64, f64)> {
        let tr = |x: f64, y: [f64; 2], p0: f64, p1: f64| Patch {
            x: [x - 0.31, x + 0.31],
            y,
            p0,
            p1,
        };
        vec![
            (tr(-0.625, [-0.95, 0.95], 12_000.0, 3_000.0), 0.16, -0.07),
            (tr(0.625, [-0.95, 0.95], 8_000.0, -5_000.0), 0.16, 0.42),
            (tr(-0.625, [-0.95, 0.917], 11_000.0, -11_800.0), -0.40, -1.3),
            (tr(0.625, [-0.95, 0.95], 5_000.0, 0.0), 14.0, 0.0),
            (tr(0.625, [-0.95, 0.95], 5_000.0, 900.0), 0.625, 0.0),
        ]
    }

    /// The closed form agrees with a converged quadrature of the same integrals to 1e-6 relative
    /// (closed forms checked against the spec's quadrature).
    #[test]
    fn closed_form_matches_quadrature() {
        let res = Resolution {
            y_points: 256,
            x_points: 64,
        };
        for (patch, xi, d) in patches() {
            let cf = coulomb(&patch, 0.5, xi, d);
            let slip = Slip::from_centre(-12.0, d, xi + 12.0);
            let q = integrate(&patch, &Law::Coulomb { mu: 0.5 }, &slip, res);
            let scale = cf.fx.abs().max(cf.fy.abs()).max(1.0);
            for (a, b, what) in [(cf.fx, q.fx, "fx"), (cf.fy, q.fy, "fy")] {
                assert!(
                    (a - b).abs() <= 1e-6 * scale,
                    "{what}: {a} vs {b} at {xi}, {d}"
                );
            }
            let ms = cf.m_ic.abs().max(1.0);
            assert!(
                (cf.m_ic - q.m_ic).abs() <= 1e-6 * ms,
                "m_ic {} vs {}",
                cf.m_ic,
                q.m_ic
            );
            assert!(
                (cf.m_o - q.m_o).abs() <= 1e-6 * ms,
                "m_o {} vs {}",
                cf.m_o,
                q.m_o
            );
            assert!(cf.m_ic <= 0.0);
        }
    }

    /// An IC from 10 m to 1 000 km off (a sliding track of a wide turn): the resultants keep
    /// their digits (against the reference quadrature to 1e-9 relative; the corner sums alone
    /// lost every digit of the moment at 10 km), are continuous where the far-field rule takes
    /// over, and the far field's gradient is that of its values.
    #[test]
    fn far_ics_keep_their_digits() {
        let res = Resolution {
            y_points: 64,
            x_points: 6,
        };
        let (patch, _, _) = patches()[1];
        for d in [10.0, 1e2, 1e3, 1e4, 1e5, 1e6] {
            for (xi, dd) in [(-d, -0.3 * d), (0.9 * d, 0.5), (0.2, -d)] {
                let cf = coulomb(&patch, 0.5, xi, dd);
                let k = 1e-3;
                let slip = Slip {
                    kappa: k,
                    u: k * dd,
                    w: 1.0,
                    nu: 1.0 + k * xi,
                    excess: k * xi,
                };
                let q = integrate(&patch, &Law::Coulomb { mu: 0.5 }, &slip, res);
                let scale = cf.fx.abs().max(cf.fy.abs());
                for (a, b, what) in [
                    (cf.fx, q.fx, "fx"),
                    (cf.fy, q.fy, "fy"),
                    (cf.m_o, q.m_o, "m_o"),
                ] {
                    assert!(
                        (a - b).abs() <= 1e-9 * scale,
                        "{what}: {a} vs {b} at {xi}, {dd}"
                    );
                }
            }
        }
        // Across the switch to the far-field rule the two evaluations agree to 1e-12.
        let h = 0.5 * (patch.y[1] - patch.y[0]);
        let cx = 0.5 * (patch.x[0] + patch.x[1]);
        let edge = FAR_FIELD_RATIO * h;
        let inside = cx + edge * (1.0 - 1e-9);
        assert!(!is_far(&patch, inside, 0.0));
        assert!(is_far(&patch, cx + edge * (1.0 + 1e-9), 0.0));
        let near = coulomb(&patch, 0.5, inside, 0.0);
        let far = far_field(&patch, 0.5, inside, 0.0)[0];
        for (a, b) in [(near.fx, far.fx), (near.fy, far.fy), (near.m_o, far.m_o)] {
            assert!((a - b).abs() <= 1e-12 * near.fy.abs(), "{a} vs {b}");
        }
        let (xi, d) = (-300.0, 40.0);
        let [v, dxi, dd] = coulomb_with_gradient(&patch, 0.5, xi, d);
        assert_eq!(v, coulomb(&patch, 0.5, xi, d));
        let step = 1e-3;
        for (an, p, m) in [
            (
                dxi,
                coulomb(&patch, 0.5, xi + step, d),
                coulomb(&patch, 0.5, xi - step, d),
            ),
            (
                dd,
                coulomb(&patch, 0.5, xi, d + step),
                coulomb(&patch, 0.5, xi, d - step),
            ),
        ] {
            for (a, pp, mm) in [
                (an.fx, p.fx, m.fx),
                (an.fy, p.fy, m.fy),
                (an.m_o, p.m_o, m.m_o),
            ] {
                let num = (pp - mm) / (2.0 * step);
                assert!((a - num).abs() <= 1e-6 * (1.0 + num.abs()), "{a} vs {num}");
            }
        }
    }

    /// The analytic gradient matches central differences of the closed form.
    #[test]
    fn gradient_matches_finite_differences() {
        for (patch, xi, d) in patches() {
            let [v, dxi, dd] = coulomb_with_gradient(&patch, 0.5, xi, d);
            let c = coulomb(&patch, 0.5, xi, d);
            // Bit for bit: the solver's fused evaluation takes its forces from the gradient's
            // value, and its answers must be those of the plain evaluation.
            for (a, b) in [(v.fx, c.fx), (v.fy, c.fy), (v.m_o, c.m_o), (v.m_ic, c.m_ic)] {
                assert_eq!(a.to_bits(), b.to_bits(), "{a} vs {b} at {xi}, {d}");
            }
            // h large enough that the corner sums' round-off does not swamp the difference.
            let h = 1e-4;
            let fd = |a: Friction, b: Friction| {
                [
                    (a.fx - b.fx) / (2.0 * h),
                    (a.fy - b.fy) / (2.0 * h),
                    (a.m_o - b.m_o) / (2.0 * h),
                ]
            };
            let gx = fd(
                coulomb(&patch, 0.5, xi + h, d),
                coulomb(&patch, 0.5, xi - h, d),
            );
            let gd = fd(
                coulomb(&patch, 0.5, xi, d + h),
                coulomb(&patch, 0.5, xi, d - h),
            );
            for (an, num) in [
                ([dxi.fx, dxi.fy, dxi.m_o], gx),
                ([dd.fx, dd.fy, dd.m_o], gd),
            ] {
                for k in 0..3 {
                    let tol = 1e-5 * (1.0 + num[k].abs());
                    assert!(
                        (an[k] - num[k]).abs() <= tol,
                        "{k}: {} vs {} at {xi}, {d}",
                        an[k],
                        num[k]
                    );
                }
            }
        }
    }
}
