//! Sinkage (model §4.1), Coulomb-wedge bulldozing (§4.5) and compaction resistance (§4.6).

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

/// The passive Coulomb wedge of one sinkage (model §4.5) in the variable `u = cot η`.
///
/// With `a = ½ γ z0²`, `b = c z0 cos φ` and `ψ = φ + φ_w`, multiplying numerator and
/// denominator of `P(η)` by `sin η` turns it into a quadratic over a linear function,
/// `P(u) = (A u² + B u + C) / (E u − F)`, `A = a sin φ + b`, `B = a cos φ`, `C = b`,
/// `E = cos ψ`, `F = sin ψ`, on the admissible range `η ∈ (0, π/2 − ψ)` ⇔ `u > tan ψ`
/// (where `E u − F > 0`).
struct Wedge {
    a2: f64,
    b1: f64,
    c0: f64,
    e: f64,
    f: f64,
}

impl Wedge {
    fn new(soil: &Soil, z0: f64) -> Wedge {
        let (sin_phi, cos_phi) = soil.friction_angle.sin_cos();
        let a = 0.5 * soil.unit_weight * z0 * z0;
        let b = soil.cohesion * z0 * cos_phi;
        let (f, e) = (soil.friction_angle + soil.shoe_friction_angle).sin_cos();
        Wedge {
            a2: a * sin_phi + b,
            b1: a * cos_phi,
            c0: b,
            e,
            f,
        }
    }

    /// `P(u)`, N/m.
    #[inline]
    fn at(&self, u: f64) -> f64 {
        (self.a2 * u * u + self.b1 * u + self.c0) / (self.e * u - self.f)
    }

    /// The critical `u* = cot η*` and `min P = P(u*)`.
    ///
    /// `dP/du = 0` is the quadratic `A E u² − 2 A F u − (B F + C E) = 0`, whose one root
    /// above `tan ψ` is `u* = t + sqrt(t² + (B F + C E)/(A E))`, `t = F/E ≥ 0` (no
    /// cancellation: both terms are non-negative). `P` tends to infinity at both ends of the
    /// range when `A > 0`, so this is its minimum. `A = 0` only when `φ = c = 0` (then
    /// `φ_w = 0` too and `P ≡ a`); the infimum is then the limit `B/E` at `u → ∞`.
    fn minimum(&self) -> (f64, f64) {
        if self.a2 <= 0.0 {
            return (f64::INFINITY, self.b1 / self.e);
        }
        let t = self.f / self.e;
        let u = t + (t * t + (self.b1 * self.f + self.c0 * self.e) / (self.a2 * self.e)).sqrt();
        (u, self.at(u))
    }
}

/// Lateral bulldozing resistance per unit length `R'_b(z0) = cos φ_w · min_η P(η)`, N/m
/// (model §4.5).
///
/// The spec names golden-section search for the minimum; in `u = cot η` the wedge force is a
/// quadratic over a linear function (`Wedge`), so its minimum has the closed form of
/// `Wedge::minimum`, exact to rounding (the tests compare it with Brent's minimiser on the
/// formula as the spec writes it). It runs four times per evaluation when the loads move,
/// so the closed form replaced an iterative search (6–9 `sin_cos` per call).
pub fn bulldozing_per_length(soil: &Soil, z0: f64) -> f64 {
    if soil.rigid || z0 <= 0.0 {
        return 0.0;
    }
    soil.shoe_friction_angle.cos() * Wedge::new(soil, z0).minimum().1
}

/// The wedge force by the formula of model §4.5 as written (for tests of [`Wedge`]).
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
/// Returns `(x_min, f(x_min))`. The tests' independent reference for the wedge minimum.
#[cfg(test)]
fn brent_min(f: impl Fn(f64) -> f64, mut a: f64, mut b: f64, tol: f64) -> (f64, f64) {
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
        // φ_w = 0: min P = ½ γ z0² K_p + 2 c z0 sqrt(K_p), K_p = tan²(45° + φ/2) (model §4.5).
        let mut s = presets::soil("dry_sand").unwrap();
        s.shoe_friction_angle = 0.0;
        let z0 = 0.01224;
        let kp = (std::f64::consts::FRAC_PI_4 + s.friction_angle / 2.0)
            .tan()
            .powi(2);
        let want = 0.5 * s.unit_weight * z0 * z0 * kp + 2.0 * s.cohesion * z0 * kp.sqrt();
        let got = bulldozing_per_length(&s, z0);
        assert!((got - want).abs() < 1e-12 * want, "{got} vs {want}");
    }

    #[test]
    fn coulomb_limit_without_cohesion() {
        // c = 0: min P = ½ γ z0² K_p with Coulomb's passive K_p (model §4.5); R'_b = cos φ_w · min P.
        let mut s = presets::soil("dry_sand").unwrap();
        s.cohesion = 0.0;
        let (phi, w) = (s.friction_angle, s.shoe_friction_angle);
        let z0 = 0.05;
        let kp = phi.cos().powi(2)
            / (w.cos() * (1.0 - ((phi + w).sin() * phi.sin() / w.cos()).sqrt()).powi(2));
        let want = w.cos() * 0.5 * s.unit_weight * z0 * z0 * kp;
        let got = bulldozing_per_length(&s, z0);
        assert!((got - want).abs() < 1e-12 * want, "{got} vs {want}");
    }

    /// The closed-form minimum is the one Brent's minimiser finds on the formula as the spec
    /// writes it, for every soil preset over three decades of sinkage.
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
                // The rational form is the written formula at `u = cot η`, and the critical
                // angle is a stationary point of the written formula.
                let w = Wedge::new(&s, z0);
                for eta in [0.1 * hi, 0.5 * hi, 0.9 * hi] {
                    let p = w.at(1.0 / eta.tan());
                    let q = wedge_as_written(&s, z0, eta);
                    assert!((p - q).abs() <= 1e-12 * q, "{name}: {p} vs {q}");
                }
                let (u, _) = w.minimum();
                let eta = (1.0 / u).atan();
                assert!(eta > 0.0 && eta < hi, "{name}: η* {eta} outside (0, {hi})");
                let d = 1e-5;
                let slope = (wedge_as_written(&s, z0, eta + d) - wedge_as_written(&s, z0, eta - d))
                    / (2.0 * d);
                assert!(
                    slope.abs() <= 1e-6 * want,
                    "{name} z0 {z0}: dP/dη = {slope}"
                );
                checked += 1;
            }
        }
        assert!(checked >= 60);
        // A flat wedge (no strength terms, `A = 0`): `P ≡ ½ γ z0²`.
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

    /// Over the whole validated soil domain (φ 0–50°, φ_w from 0 to min(φ, 90° − φ), c 0–1 MPa,
    /// γ 1–25 kN/m³) and four decades of sinkage, corners included, the closed form is the
    /// minimum Brent's minimiser finds on the formula as written, and its angle is admissible.
    #[test]
    fn wedge_minimum_holds_over_the_validated_domain() {
        let mut checked = 0;
        for phi_deg in [0.0f64, 0.5, 10.0, 28.0, 44.9, 50.0] {
            for frac in [0.0, 0.5, 1.0] {
                let phiw_deg = (frac * phi_deg).min(89.99 - phi_deg);
                for c in [0.0, 1e3, 1e5, 1e6] {
                    for gamma in [1e3, 25e3] {
                        for z0 in [1e-4, 1e-2, 0.3, 1.0] {
                            let mut s = presets::soil("dry_sand").unwrap();
                            s.friction_angle = f64::to_radians(phi_deg);
                            s.shoe_friction_angle = f64::to_radians(phiw_deg);
                            s.cohesion = c;
                            s.unit_weight = gamma;
                            let hi = std::f64::consts::FRAC_PI_2
                                - s.friction_angle
                                - s.shoe_friction_angle;
                            let (_, p) = brent_min(
                                |e| wedge_as_written(&s, z0, e),
                                1e-9 * hi,
                                hi * (1.0 - 1e-9),
                                1e-12,
                            );
                            let want = s.shoe_friction_angle.cos() * p;
                            let got = bulldozing_per_length(&s, z0);
                            assert!(
                                got.is_finite() && (got - want).abs() <= 1e-9 * want,
                                "φ {phi_deg} φw {phiw_deg} c {c} γ {gamma} z0 {z0}: {got} vs {want}"
                            );
                            let (u, _) = Wedge::new(&s, z0).minimum();
                            if u.is_finite() {
                                let eta = (1.0 / u).atan();
                                assert!(eta > 0.0 && eta < hi, "η* {eta} outside (0, {hi})");
                            }
                            checked += 1;
                        }
                    }
                }
            }
        }
        assert_eq!(checked, 6 * 3 * 4 * 2 * 4);
    }

    #[test]
    fn critical_angle_without_wall_friction_is_rankines() {
        // φ_w = 0: η* = 45° − φ/2 (model §4.5 check), for cohesive and cohesionless soils.
        for (name, c) in [("dry_sand", 0.0), ("clayey_soil_38", 4.0e3)] {
            let mut s = presets::soil(name).unwrap();
            s.shoe_friction_angle = 0.0;
            s.cohesion = c;
            let (u, _) = Wedge::new(&s, 0.03).minimum();
            let want = std::f64::consts::FRAC_PI_4 - s.friction_angle / 2.0;
            assert!(((1.0 / u).atan() - want).abs() < 1e-12, "{name}");
        }
    }

    #[test]
    fn rigid_surface_has_no_sinkage_or_wedge() {
        let s = presets::soil("hard_surface").unwrap();
        assert_eq!(sinkage(&s, 1.0, 1e5), 0.0);
        assert_eq!(bulldozing_per_length(&s, 0.1), 0.0);
        assert_eq!(compaction_resistance(&s, 0.6, 1.0, 0.1), 0.0);
    }
}
