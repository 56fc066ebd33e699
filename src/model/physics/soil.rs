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

/// Passive Coulomb wedge force `P(η)` per unit track length at failure-plane angle `η`, N/m:
/// `[½ γ z0² cot η sin(η + φ) + c z0 cos φ / sin η] / cos(η + φ + φ_w)`.
fn wedge(soil: &Soil, z0: f64, eta: f64) -> f64 {
    let (phi, phiw) = (soil.friction_angle, soil.shoe_friction_angle);
    let (se, ce) = eta.sin_cos();
    (0.5 * soil.unit_weight * z0 * z0 * (ce / se) * (eta + phi).sin()
        + soil.cohesion * z0 * phi.cos() / se)
        / (eta + phi + phiw).cos()
}

/// Lateral bulldozing resistance per unit length `R'_b(z0) = cos φ_w · min_η P(η)`, N/m
/// (spec §4.5), with the critical (minimising) wedge angle.
///
/// The minimum is found by Brent's method (golden section with parabolic steps) on
/// `η ∈ (0, π/2 − φ − φ_w)`, where `P` is unimodal. Written by hand because it runs in the solver's
/// hot path and a general optimiser crate (argmin) allocates an executor per call.
pub fn bulldozing_per_length(soil: &Soil, z0: f64) -> f64 {
    if soil.rigid || z0 <= 0.0 {
        return 0.0;
    }
    let hi = std::f64::consts::FRAC_PI_2 - soil.friction_angle - soil.shoe_friction_angle;
    let (_, p) = brent_min(|e| wedge(soil, z0, e), 1e-9 * hi, hi * (1.0 - 1e-9), 1e-8);
    soil.shoe_friction_angle.cos() * p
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

    #[test]
    fn rigid_surface_has_no_sinkage_or_wedge() {
        let s = presets::soil("hard_surface").unwrap();
        assert_eq!(sinkage(&s, 1.0, 1e5), 0.0);
        assert_eq!(bulldozing_per_length(&s, 0.1), 0.0);
        assert_eq!(compaction_resistance(&s, 0.6, 1.0, 0.1), 0.0);
    }
}
