//! Shear resultants on straight travel in closed form (terrain.md §1, spec §4.3–4.4).
//!
//! At `κ = 0` the sliding velocity `V = (u, w − ν)` is the same at every point of the track, so
//! the stress points along `−V/|V|` everywhere and only its magnitude varies, with the distance
//! `σ = |y − y_in|` from the entry end: the shear displacement is `j = |V| σ / |ν|` (the
//! rigid-rotation formula of §4.3 in the limit). With the linear pressure the stress is
//! `τ = (P + Q σ)(1 − e^(−c σ))`, `c = |V|/(|ν| K)`, and the resultants are moments of
//! `σⁿ (1 − e^(−c σ))`, n = 0…2, over `[0, L_c]`: exponentials of a linear function, integrated
//! exactly ([`mobilised_moment`]).

use super::{Friction, Law, Patch, Slip};

/// `E_n(c, L) = ∫₀ᴸ σⁿ (1 − e^(−c σ)) dσ` for n = 0, 1, 2 at once, without cancellation: by
/// the power series while `x = c L < 1/2`, else from `∫ σⁿ e^(−cσ)` in closed form (one
/// exponential for all three; at `x = 1/2` the closed form keeps 14 digits). `c = ∞` (fully
/// mobilised) gives `Lⁿ⁺¹/(n+1)`.
pub fn mobilised_moments(c: f64, l: f64) -> [f64; 3] {
    let full = [l, l * l / 2.0, l * l * l / 3.0];
    let x = c * l;
    if x >= 0.5 {
        if x.is_infinite() {
            return full;
        }
        let e = (-x).exp();
        // ∫₀ᴸ σⁿ e^(−cσ) dσ = Lⁿ⁺¹ gₙ(x).
        let g0 = -(-x).exp_m1() / x;
        let g1 = (1.0 - e * (1.0 + x)) / (x * x);
        let g2 = (2.0 - e * (2.0 + x * (2.0 + x))) / (x * x * x);
        return [
            full[0] - l * g0,
            full[1] - l * l * g1,
            full[2] - l * l * l * g2,
        ];
    }
    // 1 − e^(−cσ) = Σ_{m≥1} (−1)^(m+1) (cσ)^m / m!, integrated term by term against σⁿ:
    // E_n = Lⁿ⁺¹ Σ (−1)^(m+1) x^m / (m! (n + m + 1)); x^m/m! < 1e-18 by m = 17.
    let mut sum = [0.0; 3];
    let mut term = 1.0; // (−1)^(m+1) x^m / m!
    for m in 1..=24 {
        term *= if m == 1 { x } else { -x / m as f64 };
        for (n, s) in sum.iter_mut().enumerate() {
            *s += term / (n + m + 1) as f64;
        }
        if term.abs() < 1e-18 * sum[0].abs() {
            break;
        }
    }
    [l * sum[0], l * l * sum[1], l * l * l * sum[2]]
}

/// One of [`mobilised_moments`], `E_n` for n = 0, 1, 2.
pub fn mobilised_moment(n: usize, c: f64, l: f64) -> f64 {
    mobilised_moments(c, l)[n.min(2)]
}

/// Shear resultants of one track on straight travel (`slip.kappa == 0`), any law, ground on
/// track in unit axes. `m_ic` is 0: the IC is at infinity. No sliding (`V = 0`) is no stress.
///
/// COULOMB is answered too (a uniform stress `μ p` against `V`) so that the function is total,
/// but a straight-travel solve never uses it: the force split is then statically indeterminate
/// and the request is refused (terrain.md §1).
pub fn straight(patch: &Patch, law: &Law, slip: &Slip) -> Friction {
    debug_assert!(slip.kappa == 0.0, "uniform slip needs κ = 0");
    let [vx, vy] = slip.velocity_at(0.0, 0.0);
    let speed = vx.hypot(vy);
    if !(speed > 0.0) {
        return Friction::default();
    }
    let (e_x, e_y) = (-vx / speed, -vy / speed);
    let [lo, hi] = patch.y;
    let l = (hi - lo).max(0.0);
    let b = patch.x[1] - patch.x[0];
    let x_c = 0.5 * (patch.x[0] + patch.x[1]);
    // τ₀(y) = A + B y without the mobilisation, per unit area.
    let (a, bb, k) = match *law {
        Law::Coulomb { mu } => (mu * patch.p0, mu * patch.p1, None),
        Law::Fjh { mu, k } => (mu * patch.p0, mu * patch.p1, Some(k)),
        Law::Mcjh { c, tan_phi, k } => (c + tan_phi * patch.p0, tan_phi * patch.p1, Some(k)),
    };
    // Entry end and the direction σ runs in: y = y_in + sgn σ.
    let (y_in, sgn) = if slip.nu >= 0.0 {
        (hi, -1.0)
    } else {
        (lo, 1.0)
    };
    let c = match k {
        None => f64::INFINITY,
        Some(_) if slip.nu.abs() <= 1e-12 => f64::INFINITY,
        Some(k) => speed / (slip.nu.abs() * k),
    };
    let big_p = a + bb * y_in;
    let q = sgn * bb;
    let [e0, e1, e2] = mobilised_moments(c, l);
    // ∫ τ dy and ∫ τ y dy over the contact, per unit width.
    let i0 = big_p * e0 + q * e1;
    let i1 = y_in * i0 + sgn * (big_p * e1 + q * e2);
    let (f, fy_moment) = (b * i0, b * i1);
    Friction {
        fx: e_x * f,
        fy: e_y * f,
        m_o: e_y * x_c * f - e_x * fy_moment,
        m_ic: 0.0,
    }
}

#[cfg(test)]
mod tests {
    use super::super::quadrature::{Resolution, integrate};
    use super::*;

    #[test]
    fn mobilised_moments_match_quadrature_on_both_branches() {
        let gl = gauss_quad::GaussLegendre::new(std::num::NonZeroUsize::new(200).unwrap());
        for (c, l) in [
            (1e-9, 3.0),
            (0.05, 3.0),
            (0.16, 3.0),
            (0.17, 3.0),
            (0.6, 3.0),
            (40.0, 3.0),
            (900.0, 1.2),
        ] {
            for n in 0..3 {
                // Split near the entry where the exponential varies fastest.
                let f = |s: f64| s.powi(n as i32) * -(-c * s).exp_m1();
                let split = (5.0 / c).min(l);
                let q = gl.integrate(0.0, split, f) + gl.integrate(split, l, f);
                let e = mobilised_moment(n, c, l);
                assert!(
                    (e - q).abs() <= 1e-12 * q.abs().max(1e-300),
                    "n {n} c {c}: {e} vs {q}"
                );
            }
        }
        assert_eq!(mobilised_moment(2, f64::INFINITY, 3.0), 9.0);
        // Small c: E_0 = c L²/2 − c² L³/6 + … (the linear, elastic end of the law).
        let e = mobilised_moment(0, 1e-12, 2.0);
        assert!((e - (2e-12 - 8e-24 / 6.0)).abs() < 1e-12 * 2e-12);
    }

    fn patch(x: f64, p0: f64, p1: f64) -> Patch {
        Patch {
            x: [x - 0.31, x + 0.31],
            y: [-1.8, 1.7],
            p0,
            p1,
        }
    }

    /// The closed form equals a fine quadrature of the same integrals (the quadrature takes
    /// the same uniform field at κ = 0), for both Janosi–Hanamoto laws, sliding sideways,
    /// forward and backward, belts running either way.
    #[test]
    fn closed_form_matches_quadrature_at_zero_curvature() {
        let res = Resolution {
            y_points: 256,
            x_points: 8,
        };
        let laws = [
            Law::Fjh { mu: 0.6, k: 0.025 },
            Law::Mcjh {
                c: 1040.0,
                tan_phi: 28f64.to_radians().tan(),
                k: 0.04,
            },
        ];
        for law in laws {
            for (u, w, nu) in [
                (0.04, 0.999, 1.06),
                (-0.2, 0.98, 0.95),
                (0.0, 1.0, 1.3),
                (0.01, 1.0, -0.2),
                (0.5, 0.0, 0.0),
            ] {
                for pt in [patch(-0.625, 12e3, 3e3), patch(0.625, 9e3, -4e3)] {
                    let slip = Slip {
                        kappa: 0.0,
                        u,
                        w,
                        nu,
                    };
                    let cf = straight(&pt, &law, &slip);
                    let q = integrate(&pt, &law, &slip, res);
                    let scale = cf.fx.hypot(cf.fy).max(1.0);
                    for (a, b, what) in [(cf.fx, q.fx, "fx"), (cf.fy, q.fy, "fy")] {
                        assert!(
                            (a - b).abs() <= 1e-6 * scale,
                            "{what} {law:?} {slip:?}: {a} vs {b}"
                        );
                    }
                    assert!((cf.m_o - q.m_o).abs() <= 1e-6 * scale * 2.0, "m_o");
                    assert_eq!(q.m_ic, 0.0);
                }
            }
        }
    }

    /// No sliding, no stress; the stress opposes the sliding; nearly rolling, the force is
    /// linear in the sliding speed (the elastic end of the law, smooth through zero).
    #[test]
    fn straight_travel_stress_opposes_sliding_and_vanishes_without_it() {
        let law = Law::Fjh { mu: 0.6, k: 0.025 };
        let pt = patch(0.625, 12e3, 0.0);
        let at = |u: f64, nu: f64| {
            straight(
                &pt,
                &law,
                &Slip {
                    kappa: 0.0,
                    u,
                    w: 1.0,
                    nu,
                },
            )
        };
        assert_eq!(at(0.0, 1.0), Friction::default());
        let f = at(0.02, 1.05);
        // V = (0.02, −0.05): ground pushes toward −x and +y (traction).
        assert!(f.fx < 0.0 && f.fy > 0.0);
        assert!((f.fx / f.fy - (-0.02 / 0.05)).abs() < 1e-12);
        let (a, b) = (at(1e-7, 1.0), at(2e-7, 1.0));
        // (F ∝ |V| (1 − c L/3 + …), c L ≈ 1.4e-5 here.)
        assert!((b.fx / a.fx - 2.0).abs() < 2e-5);
        // Fully mobilised far out: the Coulomb limit μ F.
        let far = at(0.0, 50.0);
        let load = 12e3 * 0.62 * 3.5;
        assert!((far.fy - 0.6 * load).abs() < 0.01 * 0.6 * load);
    }
}
