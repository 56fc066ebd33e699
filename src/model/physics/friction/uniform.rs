//! Shear resultants on straight travel in closed form (terrain §1, model §4.3–4.4).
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
/// and the request is refused (terrain §1).
pub fn straight(patch: &Patch, law: &Law, slip: &Slip) -> Friction {
    debug_assert!(slip.kappa == 0.0, "uniform slip needs κ = 0");
    let [vx, vy] = slip.velocity_at(0.0, 0.0);
    let speed = vx.hypot(vy);
    if !(speed > 0.0) {
        return Friction::default();
    }
    let (e_x, e_y) = (-vx / speed, -vy / speed);
    let t = Uniform::new(patch, law, slip.nu);
    let c = t.nu_k.map_or(f64::INFINITY, |nu_k| speed / nu_k);
    let (f, fy_moment) = t.integrals(mobilised_moments(c, t.l));
    Friction {
        fx: e_x * f,
        fy: e_y * f,
        m_o: e_y * t.x_c * f - e_x * fy_moment,
        m_ic: 0.0,
    }
}

/// What [`straight`] and [`straight_gradient`] take from the contact, the law and the belt,
/// whatever the sliding: the stress bound along the distance `σ = |y − y_in|` from the entry
/// end, `τ₀ = P + Q σ` per unit area, and `|ν| K`, the sliding speed per unit `c`.
struct Uniform {
    /// Contact length `L_c`, width `b` and lateral centre `x_c`, m.
    l: f64,
    b: f64,
    x_c: f64,
    /// Entry end, m, and the direction σ runs in: `y = y_in + sgn σ`.
    y_in: f64,
    sgn: f64,
    /// `P`, Pa, and `Q`, Pa/m.
    big_p: f64,
    q: f64,
    /// `|ν| K`, m (none: fully mobilised at any sliding, COULOMB or a belt at rest).
    nu_k: Option<f64>,
}

impl Uniform {
    fn new(patch: &Patch, law: &Law, nu: f64) -> Uniform {
        let [lo, hi] = patch.y;
        // τ₀(y) = A + B y without the mobilisation, per unit area.
        let (a, bb, k) = match *law {
            Law::Coulomb { mu } => (mu * patch.p0, mu * patch.p1, None),
            Law::Fjh { mu, k } => (mu * patch.p0, mu * patch.p1, Some(k)),
            Law::Mcjh { c, tan_phi, k } => (c + tan_phi * patch.p0, tan_phi * patch.p1, Some(k)),
        };
        let (y_in, sgn) = if nu >= 0.0 { (hi, -1.0) } else { (lo, 1.0) };
        Uniform {
            l: (hi - lo).max(0.0),
            b: patch.x[1] - patch.x[0],
            x_c: 0.5 * (patch.x[0] + patch.x[1]),
            y_in,
            sgn,
            big_p: a + bb * y_in,
            q: sgn * bb,
            nu_k: k.filter(|_| nu.abs() > 1e-12).map(|k| nu.abs() * k),
        }
    }

    /// `(b I_0, b I_1)`: the force magnitude `∫ τ dA` and its first moment `∫ τ y dA` from the
    /// moments `E_0..E_2` of the mobilisation (or, for their `c`-derivatives, `G_1..G_3`).
    fn integrals(&self, e: [f64; 3]) -> (f64, f64) {
        let i0 = self.big_p * e[0] + self.q * e[1];
        let i1 = self.y_in * i0 + self.sgn * (self.big_p * e[1] + self.q * e[2]);
        (self.b * i0, self.b * i1)
    }
}

/// `G_m(c, L) = ∫₀ᴸ σᵐ e^(−c σ) dσ` for m = 1, 2, 3 (the `c`-derivatives of
/// [`mobilised_moments`]: `∂E_n/∂c = G_(n+1)`): by the series while `x = c L < 2`, else
/// `m!/c^(m+1) (1 − e^(−x) Σ_(j≤m) x^j/j!)`; 0 at `c = ∞`.
pub fn exponential_moments(c: f64, l: f64) -> [f64; 3] {
    let x = c * l;
    if x.is_infinite() {
        return [0.0; 3];
    }
    if x >= 2.0 {
        let e = (-x).exp();
        let (x2, x3) = (x * x, x * x * x);
        let part = [1.0 + x, 1.0 + x + x2 / 2.0, 1.0 + x + x2 / 2.0 + x3 / 6.0];
        let fact = [1.0, 2.0, 6.0];
        return std::array::from_fn(|i| fact[i] / c.powi(i as i32 + 2) * (1.0 - e * part[i]));
    }
    // e^(−cσ) = Σ (−x)^k/k! (σ/L)^k: G_m = L^(m+1) Σ (−x)^k / (k! (m + k + 1)); at x < 2 the
    // terms fall below 1e-18 of the sum by k = 30.
    let mut sum = [0.0; 3];
    let mut term = 1.0; // (−x)^k / k!
    for k in 0..40 {
        if k > 0 {
            term *= -x / k as f64;
        }
        for (m, s) in sum.iter_mut().enumerate() {
            *s += term / (m + 1 + k + 1) as f64;
        }
        if term.abs() < 1e-18 * sum[2].abs() {
            break;
        }
    }
    [l * l * sum[0], l.powi(3) * sum[1], l.powi(4) * sum[2]]
}

/// `∂(F_x, F_y, M_O)/∂(u, w, ν)` of [`straight`] (rows: the slip state's `u`, `w`, `ν`;
/// columns: `F_x`, `F_y`, `M_O`), for the closed-form Jacobian of straight travel. With
/// `V = (u, w − ν)`, `s = |V|`, `e = −V/s` and `c = s/(|ν| K)`, the resultants are `e F(c)`
/// and `e_y x_c F(c) − e_x M(c)` (`F = b I_0`, `M = b I_1` of [`straight`]), whose
/// `c`-derivatives come from [`exponential_moments`]. At `V = 0` (pure rolling, where a
/// straight solve starts) it is the elastic limit `F ≈ s F'(0)`, smooth through zero: the
/// force is linear in `V` there. `None` where no derivative exists: no sliding and no
/// Janosi–Hanamoto rate (COULOMB, or a belt at rest), where the force jumps.
pub fn straight_gradient(patch: &Patch, law: &Law, slip: &Slip) -> Option<[[f64; 3]; 3]> {
    let [vx, vy] = slip.velocity_at(0.0, 0.0);
    let s = vx.hypot(vy);
    let t = Uniform::new(patch, law, slip.nu);
    let (l, x_c) = (t.l, t.x_c);
    // c per unit sliding speed, 1/m.
    let rate = t.nu_k.map(|nu_k| 1.0 / nu_k);
    // Derivatives along (V_x, V_y), then `∂/∂ν = −∂/∂V_y` plus the rate's own `|ν|`.
    let (d_vx, d_vy, d_nu) = if s == 0.0 {
        let r = rate?;
        // E_n ≈ c L^(n+2)/(n+2) as c → 0.
        let (k0, k1) = t.integrals([l * l / 2.0, l.powi(3) / 3.0, l.powi(4) / 4.0]);
        let (k0, k1) = (r * k0, r * k1);
        // F_x = −k0 V_x, F_y = −k0 V_y, M_O = −x_c k0 V_y + k1 V_x; the rate's `|ν|` enters
        // multiplied by s = 0.
        ([-k0, 0.0, k1], [0.0, -k0, -x_c * k0], [0.0; 3])
    } else {
        let c = t.nu_k.map_or(f64::INFINITY, |nu_k| s / nu_k);
        let (f, m) = t.integrals(mobilised_moments(c, l));
        let (df, dm) = t.integrals(exponential_moments(c, l));
        let (ex, ey) = (-vx / s, -vy / s);
        let s3 = s * s * s;
        // ∂e/∂V_x, ∂e/∂V_y.
        let de = [[-vy * vy / s3, vx * vy / s3], [vx * vy / s3, -vx * vx / s3]];
        // ∂c/∂V_x, ∂c/∂V_y, and ∂c/∂ν through |ν| (0 when fully mobilised).
        let dc = rate.map_or([0.0; 3], |r| {
            [
                r * vx / s,
                r * vy / s,
                -c * slip.nu.signum() / slip.nu.abs(),
            ]
        });
        let column = |dex: f64, dey: f64, dc: f64| {
            [
                dex * f + ex * df * dc,
                dey * f + ey * df * dc,
                x_c * (dey * f + ey * df * dc) - dex * m - ex * dm * dc,
            ]
        };
        (
            column(de[0][0], de[0][1], dc[0]),
            column(de[1][0], de[1][1], dc[1]),
            column(0.0, 0.0, dc[2]),
        )
    };
    Some([d_vx, d_vy, std::array::from_fn(|i| d_nu[i] - d_vy[i])])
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

    /// An FJH and an MCJH law of the tests.
    fn janosi_laws() -> [Law; 2] {
        [
            Law::Fjh { mu: 0.6, k: 0.025 },
            Law::Mcjh {
                c: 1040.0,
                tan_phi: 28f64.to_radians().tan(),
                k: 0.04,
            },
        ]
    }

    /// Slip states `(u, w, ν)` of the tests: sliding sideways, forward and backward, belts
    /// running either way.
    const SLIPS: [(f64, f64, f64); 4] = [
        (0.04, 0.999, 1.06),
        (-0.2, 0.98, 0.95),
        (0.0, 1.0, 1.3),
        (0.01, 1.0, -0.2),
    ];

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
        let laws = janosi_laws();
        for law in laws {
            for (u, w, nu) in SLIPS.into_iter().chain([(0.5, 0.0, 0.0)]) {
                for pt in [patch(-0.625, 12e3, 3e3), patch(0.625, 9e3, -4e3)] {
                    let slip = Slip::new(0.0, u, w, nu);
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

    /// `G_m = ∫ σᵐ e^(−cσ)` against a fine quadrature on both branches (series below
    /// `x = c L = 2`, closed form above), and as the `c`-derivative of [`mobilised_moments`]
    /// (central differences); 0 when fully mobilised.
    #[test]
    fn exponential_moments_match_quadrature_and_differences() {
        let gl = gauss_quad::GaussLegendre::new(std::num::NonZeroUsize::new(200).unwrap());
        let mut differenced = 0;
        for (c, l) in [
            (1e-9, 3.0),
            (0.05, 3.0),
            (0.6, 3.0),
            (0.66, 3.0),
            (0.7, 3.0),
            (40.0, 3.0),
            (900.0, 1.2),
        ] {
            let g = exponential_moments(c, l);
            for m in 1..4 {
                let f = |s: f64| s.powi(m) * (-c * s).exp();
                let split = (5.0 / c).min(l);
                let q = gl.integrate(0.0, split, f) + gl.integrate(split, l, f);
                let e = g[m as usize - 1];
                assert!((e - q).abs() <= 1e-12 * q.abs(), "m {m} c {c}: {e} vs {q}");
                // E_n = ∫ σⁿ (1 − e^(−cσ)), so ∂E_n/∂c = ∫ σⁿ⁺¹ e^(−cσ) = G_(n+1).
                // (Where G is below 1e-9 of E's scale Lᵐ, the difference of two E's is all
                // round-off: the quadrature above is the check there.)
                if e > 1e-9 * l.powi(m) {
                    let h = 1e-4 * c;
                    let d = (mobilised_moment(m as usize - 1, c + h, l)
                        - mobilised_moment(m as usize - 1, c - h, l))
                        / (2.0 * h);
                    assert!(
                        (d - e).abs() <= 1e-5 * e.abs(),
                        "dE/dc m {m} c {c}: {d} vs {e}"
                    );
                    differenced += 1;
                }
            }
        }
        assert_eq!(differenced, 7 * 3 - 1);
        assert_eq!(exponential_moments(f64::INFINITY, 2.0), [0.0; 3]);
    }

    /// [`straight_gradient`] equals central differences of [`straight`] in `u`, `w` and `ν`:
    /// FJH and MCJH, sliding every way, belts running either way, and at pure rolling
    /// (`V = 0`, the elastic limit; the differences straddle it, where the force is linear).
    /// COULOMB at rest and a resting belt without sliding have none.
    #[test]
    fn straight_gradient_matches_differences() {
        let laws = janosi_laws();
        let mut checked = 0;
        for law in laws {
            for (u, w, nu) in SLIPS.into_iter().chain([(0.0, 1.0, 1.0), (3e-3, 0.9, 0.9)]) {
                for pt in [patch(-0.625, 12e3, 3e3), patch(0.625, 9e3, -4e3)] {
                    let slip = Slip::new(0.0, u, w, nu);
                    let g = straight_gradient(&pt, &law, &slip).unwrap();
                    for var in 0..3 {
                        let at = |h: f64| {
                            let mut s = slip;
                            match var {
                                0 => s.u += h,
                                1 => s.w += h,
                                _ => s.nu += h,
                            }
                            s.excess = s.nu - s.w;
                            let f = straight(&pt, &law, &s);
                            [f.fx, f.fy, f.m_o]
                        };
                        let h = 1e-7;
                        let (p, m) = (at(h), at(-h));
                        for c in 0..3 {
                            let d = (p[c] - m[c]) / (2.0 * h);
                            assert!(
                                (g[var][c] - d).abs() <= 1e-5 * (1.0 + d.abs()),
                                "{law:?} {slip:?} var {var} comp {c}: {} vs {d}",
                                g[var][c]
                            );
                        }
                        checked += 1;
                    }
                }
            }
        }
        assert_eq!(checked, 2 * 6 * 2 * 3);
        let rolling = Slip::new(0.0, 0.0, 1.0, 1.0);
        let pt = patch(0.625, 9e3, 0.0);
        assert!(straight_gradient(&pt, &Law::Coulomb { mu: 0.5 }, &rolling).is_none());
        let resting = Slip::new(0.0, 0.0, 0.0, 0.0);
        assert!(straight_gradient(&pt, &laws[0], &resting).is_none());
    }

    /// No sliding, no stress; the stress opposes the sliding; nearly rolling, the force is
    /// linear in the sliding speed (the elastic end of the law, smooth through zero).
    #[test]
    fn straight_travel_stress_opposes_sliding_and_vanishes_without_it() {
        let law = Law::Fjh { mu: 0.6, k: 0.025 };
        let pt = patch(0.625, 12e3, 0.0);
        let at = |u: f64, nu: f64| straight(&pt, &law, &Slip::new(0.0, u, 1.0, nu));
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
