//! Sinkage (spec §4.1), Coulomb-wedge bulldozing (§4.5) and compaction resistance (§4.6).

use crate::model::inputs::Soil;

/// Bekker equivalent modulus `k_eq = k_c / min(b, L_c) + k_φ`, N/m^(n+2).
pub fn equivalent_modulus(soil: &Soil, width: f64, contact_length: f64) -> f64 {
    soil.kc / width.min(contact_length) + soil.kphi
}

/// Bekker sinkage `z = (p / k_eq)^(1/n)` under pressure `p`, m (0 on a rigid surface).
pub fn sinkage(soil: &Soil, k_eq: f64, p: f64) -> f64 {
    if soil.rigid || p <= 0.0 {
        0.0
    } else {
        (p / k_eq).powf(1.0 / soil.n)
    }
}

/// The passive Coulomb wedge of one sinkage (spec §4.5): `P(η)` per unit track length at
/// failure-plane angle `η`, N/m,
/// `P = N/D`, `N = ½ γ z0² cot η sin(η + φ) + c z0 cos φ / sin η`, `D = cos(η + φ + φ_w)`,
/// with the angle sums expanded so that one `sin_cos(η)` serves a whole evaluation.
struct Wedge {
    /// `½ γ z0²`.
    a: f64,
    /// `c z0 cos φ`.
    b: f64,
    /// `sin φ`, `cos φ`.
    phi: (f64, f64),
    /// `sin(φ + φ_w)`, `cos(φ + φ_w)`.
    phi_w: (f64, f64),
    /// Upper end of the admissible angles `π/2 − φ − φ_w`.
    hi: f64,
}

impl Wedge {
    fn new(soil: &Soil, z0: f64) -> Wedge {
        let phi = soil.friction_angle;
        Wedge {
            a: 0.5 * soil.unit_weight * z0 * z0,
            b: soil.cohesion * z0 * phi.cos(),
            phi: phi.sin_cos(),
            phi_w: (phi + soil.shoe_friction_angle).sin_cos(),
            hi: std::f64::consts::FRAC_PI_2 - phi - soil.shoe_friction_angle,
        }
    }

    /// `(P(η), h(η))` with `h = N' D − N D'`, the numerator of `dP/dη = h/D²`.
    #[inline]
    fn at(&self, eta: f64) -> (f64, f64) {
        let (s, c) = eta.sin_cos();
        let (sp, cp) = (
            s * self.phi.1 + c * self.phi.0,
            c * self.phi.1 - s * self.phi.0,
        );
        let (spsi, cpsi) = (
            s * self.phi_w.1 + c * self.phi_w.0,
            c * self.phi_w.1 - s * self.phi_w.0,
        );
        let n = (self.a * c * sp + self.b) / s;
        let dn = (self.a * (s * c * cp - sp) - self.b * c) / (s * s);
        (n / cpsi, dn * cpsi + n * spsi)
    }
}

/// Lateral bulldozing resistance per unit length `R'_b(z0) = cos φ_w · min_η P(η)`, N/m
/// (spec §4.5).
///
/// `P` is unimodal on `η ∈ (0, π/2 − φ − φ_w)` and tends to infinity at both ends, so its
/// minimum is the one root of `dP/dη`. The secant method from the middle of the range (where
/// the critical angle of every preset soil lies within 0.05 rad) finds it to 1e-14 rad in 6–9
/// evaluations; should an iterate leave the range or not settle in 20 steps, the Illinois
/// method (regula falsi halving a stale end) on the whole bracket takes over; where no sign
/// change is seen (a degenerate soil such as `c = φ = φ_w = 0`, where `P` is flat) Brent's
/// minimiser does. Written by hand because it runs in the solver's hot path (four times per
/// evaluation when the loads move) and a general optimiser crate (argmin) allocates an
/// executor per call.
pub fn bulldozing_per_length(soil: &Soil, z0: f64) -> f64 {
    if soil.rigid || z0 <= 0.0 {
        return 0.0;
    }
    let w = Wedge::new(soil, z0);
    let cos_w = soil.shoe_friction_angle.cos();
    if let Some(p) = secant_minimum(&w) {
        return cos_w * p;
    }
    let (mut lo, mut hi) = (1e-6 * w.hi, w.hi * (1.0 - 1e-6));
    let (_, mut h_lo) = w.at(lo);
    let (_, mut h_hi) = w.at(hi);
    if !(h_lo < 0.0 && h_hi > 0.0) {
        let (_, p) = brent_min(|e| w.at(e).0, 1e-9 * w.hi, w.hi * (1.0 - 1e-9), 1e-8);
        return cos_w * p;
    }
    let mut side = 0;
    let mut eta = 0.5 * (lo + hi);
    for _ in 0..200 {
        eta = (lo * h_hi - hi * h_lo) / (h_hi - h_lo);
        let (_, h) = w.at(eta);
        if h == 0.0 {
            break;
        }
        if h < 0.0 {
            (lo, h_lo) = (eta, h);
            if side == -1 {
                h_hi *= 0.5;
            }
            side = -1;
        } else {
            (hi, h_hi) = (eta, h);
            if side == 1 {
                h_lo *= 0.5;
            }
            side = 1;
        }
        if hi - lo < 1e-13 {
            break;
        }
    }
    cos_w * w.at(eta).0
}

/// The secant method on `dP/dη` from the middle of the admissible range: `min P`, or `None`
/// when an iterate leaves the range or the iteration does not settle.
fn secant_minimum(w: &Wedge) -> Option<f64> {
    let mut x0 = 0.5 * w.hi;
    let mut x1 = 0.99 * x0;
    let (_, mut h0) = w.at(x0);
    let (mut p1, mut h1) = w.at(x1);
    for _ in 0..20 {
        if h1 == h0 {
            return (h1 == 0.0).then_some(p1);
        }
        let x2 = x1 - h1 * (x1 - x0) / (h1 - h0);
        if !(x2 > 0.0 && x2 < w.hi) {
            return None;
        }
        (x0, h0) = (x1, h1);
        x1 = x2;
        (p1, h1) = w.at(x1);
        if (x1 - x0).abs() < 1e-14 {
            return Some(p1);
        }
    }
    None
}

/// The wedge force by the formula of spec §4.5 as written (for tests of [`Wedge`]).
#[cfg(test)]
fn wedge_as_written(soil: &Soil, z0: f64, eta: f64) -> f64 {
    let (phi, phiw) = (soil.friction_angle, soil.shoe_friction_angle);
    let (se, ce) = eta.sin_cos();
    (0.5 * soil.unit_weight * z0 * z0 * (ce / se) * (eta + phi).sin()
        + soil.cohesion * z0 * phi.cos() / se)
        / (eta + phi + phiw).cos()
}

/// Bekker compaction resistance of a track `R_c = b k_eq z0^(n+1)/(n+1)`, N.
pub fn compaction_resistance(soil: &Soil, width: f64, k_eq: f64, z0: f64) -> f64 {
    if soil.rigid || z0 <= 0.0 {
        0.0
    } else {
        width * k_eq * z0.powf(soil.n + 1.0) / (soil.n + 1.0)
    }
}

/// Brent's minimiser on `[a, b]` to absolute tolerance `tol` (at most 100 iterations).
/// Returns `(x_min, f(x_min))`.
pub fn brent_min(f: impl Fn(f64) -> f64, mut a: f64, mut b: f64, tol: f64) -> (f64, f64) {
    const CGOLD: f64 = 0.381_966_011_250_105_1;
    let mut x = a + CGOLD * (b - a);
    let (mut w, mut v) = (x, x);
    let mut fx = f(x);
    let (mut fw, mut fv) = (fx, fx);
    let (mut d, mut e) = (0.0f64, 0.0f64);
    for _ in 0..100 {
        let xm = 0.5 * (a + b);
        let tol1 = tol + 1e-10 * x.abs();
        let tol2 = 2.0 * tol1;
        if (x - xm).abs() <= tol2 - 0.5 * (b - a) {
            break;
        }
        let mut golden = true;
        if e.abs() > tol1 {
            let r = (x - w) * (fx - fv);
            let mut q = (x - v) * (fx - fw);
            let mut p = (x - v) * q - (x - w) * r;
            q = 2.0 * (q - r);
            if q > 0.0 {
                p = -p;
            }
            q = q.abs();
            let etemp = e;
            e = d;
            if p.abs() < (0.5 * q * etemp).abs() && p > q * (a - x) && p < q * (b - x) {
                d = p / q;
                let u = x + d;
                if u - a < tol2 || b - u < tol2 {
                    d = tol1.copysign(xm - x);
                }
                golden = false;
            }
        }
        if golden {
            e = if x >= xm { a - x } else { b - x };
            d = CGOLD * e;
        }
        let u = if d.abs() >= tol1 {
            x + d
        } else {
            x + tol1.copysign(d)
        };
        let fu = f(u);
        if fu <= fx {
            if u >= x {
                a = x;
            } else {
                b = x;
            }
            (v, fv, w, fw, x, fx) = (w, fw, x, fx, u, fu);
        } else {
            if u < x {
                a = u;
            } else {
                b = u;
            }
            if fu <= fw || w == x {
                (v, fv, w, fw) = (w, fw, u, fu);
            } else if fu <= fv || v == x || v == w {
                (v, fv) = (u, fu);
            }
        }
    }
    (x, fx)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::presets;

    #[test]
    fn rankine_limit_without_wall_friction() {
        // φ_w = 0: min P = ½ γ z0² K_p + 2 c z0 sqrt(K_p), K_p = tan²(45° + φ/2) (spec §4.5).
        let mut s = presets::soil("dry_sand").unwrap();
        s.shoe_friction_angle = 0.0;
        let z0 = 0.01224;
        let kp = (std::f64::consts::FRAC_PI_4 + s.friction_angle / 2.0)
            .tan()
            .powi(2);
        let want = 0.5 * s.unit_weight * z0 * z0 * kp + 2.0 * s.cohesion * z0 * kp.sqrt();
        let got = bulldozing_per_length(&s, z0);
        assert!((got - want).abs() < 1e-9 * want, "{got} vs {want}");
    }

    #[test]
    fn coulomb_limit_without_cohesion() {
        // c = 0: min P = ½ γ z0² K_p with Coulomb's passive K_p (spec §4.5); R'_b = cos φ_w · min P.
        let mut s = presets::soil("dry_sand").unwrap();
        s.cohesion = 0.0;
        let (phi, w) = (s.friction_angle, s.shoe_friction_angle);
        let z0 = 0.05;
        let kp = phi.cos().powi(2)
            / (w.cos() * (1.0 - ((phi + w).sin() * phi.sin() / w.cos()).sqrt()).powi(2));
        let want = w.cos() * 0.5 * s.unit_weight * z0 * z0 * kp;
        let got = bulldozing_per_length(&s, z0);
        assert!((got - want).abs() < 1e-9 * want, "{got} vs {want}");
    }

    /// The root of `dP/dη` is the minimum that Brent's minimiser finds on the formula as the
    /// spec writes it, for every soil preset over three decades of sinkage; `h` is `dP/dη · D²`.
    #[test]
    fn wedge_minimum_matches_brent_on_the_written_formula() {
        let mut checked = 0;
        for name in presets::soil_names() {
            let s = presets::soil(name).unwrap();
            if s.rigid {
                continue;
            }
            for z0 in [1e-4, 1e-3, 0.0122, 0.05, 0.17, 0.4] {
                let hi = std::f64::consts::FRAC_PI_2 - s.friction_angle - s.shoe_friction_angle;
                let (_, want) = brent_min(
                    |e| wedge_as_written(&s, z0, e),
                    1e-9 * hi,
                    hi * (1.0 - 1e-9),
                    1e-10,
                );
                let got = bulldozing_per_length(&s, z0);
                let want = s.shoe_friction_angle.cos() * want;
                assert!(
                    (got - want).abs() <= 1e-11 * want,
                    "{name} z0 {z0}: {got} vs {want}"
                );
                let w = Wedge::new(&s, z0);
                for eta in [0.1 * hi, 0.5 * hi, 0.9 * hi] {
                    let (p, h) = w.at(eta);
                    assert!((p - wedge_as_written(&s, z0, eta)).abs() <= 1e-12 * p);
                    let d = 1e-6;
                    let fd = (wedge_as_written(&s, z0, eta + d)
                        - wedge_as_written(&s, z0, eta - d))
                        / (2.0 * d);
                    let cpsi = (eta + s.friction_angle + s.shoe_friction_angle).cos();
                    assert!(
                        (h / (cpsi * cpsi) - fd).abs() <= 1e-5 * (fd.abs() + p),
                        "{name}"
                    );
                }
                checked += 1;
            }
        }
        assert!(checked >= 60);
        // The bracketing fallback finds the same minimum as the secant path.
        let s = presets::soil("snow_us").unwrap();
        let w = Wedge::new(&s, 0.17);
        let p = secant_minimum(&w).expect("the secant settles on a preset soil");
        let (_, want) = brent_min(|e| w.at(e).0, 1e-9 * w.hi, w.hi * (1.0 - 1e-9), 1e-10);
        assert!((p - want).abs() <= 1e-12 * want);
        // A flat wedge (no strength terms): no root, the fallback answers ½ γ z0².
        let mut flat = presets::soil("dry_sand").unwrap();
        flat.cohesion = 0.0;
        flat.friction_angle = 0.0;
        flat.shoe_friction_angle = 0.0;
        let got = bulldozing_per_length(&flat, 0.1);
        assert!(
            (got - 0.5 * flat.unit_weight * 0.01).abs() < 1e-9 * got,
            "{got}"
        );
    }

    #[test]
    fn rigid_surface_has_no_sinkage_or_wedge() {
        let s = presets::soil("hard_surface").unwrap();
        assert_eq!(sinkage(&s, 1.0, 1e5), 0.0);
        assert_eq!(bulldozing_per_length(&s, 0.1), 0.0);
        assert_eq!(compaction_resistance(&s, 0.6, 1.0, 0.1), 0.0);
    }
}
