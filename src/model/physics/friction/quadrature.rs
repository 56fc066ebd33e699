//! Gauss–Legendre quadrature of the shear resultants (spec §4.4): the reference path, and the
//! path for the Janosi–Hanamoto laws with the exact rigid-rotation shear displacement (§4.3).

use std::sync::OnceLock;

use gauss_quad::GaussLegendre;

use super::{EPS, Friction, Law, Patch, Slip};

/// Quadrature resolution: points in `y` over the whole contact (split in halves at `D` when it
/// falls inside) and points per `x` sub-interval (split at `ξ`). Reference: 64 × 6.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Resolution {
    /// Points along the track, total.
    pub y_points: usize,
    /// Points across the track per sub-interval (at most [`MAX_X_POINTS`]).
    pub x_points: usize,
}

impl Resolution {
    /// The spec's reference setting, 64 × 6.
    pub const REFERENCE: Resolution = Resolution {
        y_points: 64,
        x_points: 6,
    };
}

/// Most points across a track per sub-interval (more are taken as this many): the nodes of
/// one line sit on the stack.
pub const MAX_X_POINTS: usize = 64;

/// Gauss–Legendre nodes and weights on [−1, 1] (from the gauss-quad crate, cached per degree;
/// degrees 2–256).
pub(crate) fn rule(n: usize) -> &'static [(f64, f64)] {
    static RULES: OnceLock<Vec<Vec<(f64, f64)>>> = OnceLock::new();
    let rules = RULES.get_or_init(|| {
        (0..=256)
            .map(|k| match std::num::NonZeroUsize::new(k) {
                Some(nz) if k >= 2 => GaussLegendre::new(nz).as_node_weight_pairs().to_vec(),
                _ => Vec::new(),
            })
            .collect()
    });
    &rules[n.clamp(2, 256)]
}

/// Splits `[a, b]` at `s` when `s` lies strictly inside.
fn split(a: f64, b: f64, s: f64) -> ([f64; 3], usize) {
    if s > a && s < b {
        ([a, s, b], 2)
    } else {
        ([a, b, b], 1)
    }
}

/// Shear resultants of one track by quadrature, for any shear law and any slip state (the
/// velocity form of [`Slip`]: exact for every curvature, straight travel included).
pub fn integrate(patch: &Patch, law: &Law, slip: &Slip, res: Resolution) -> Friction {
    // The integrand has kinks on the IC's lines (only where the IC is at a finite distance).
    let (xi, d) = slip.centre().unwrap_or((f64::INFINITY, f64::INFINITY));
    let (ys, ny) = split(patch.y[0], patch.y[1], d);
    let (xs, nx) = split(patch.x[0], patch.x[1], xi);
    let y_rule = rule(res.y_points / ny);
    let x_rule = rule(res.x_points.min(MAX_X_POINTS));
    let kappa = slip.kappa;
    // The belt element entered contact at the leading end of the interval (§4.3).
    let y_in = if slip.nu >= 0.0 {
        patch.y[1]
    } else {
        patch.y[0]
    };
    // Friction direction regularised by ε (§4.2), in velocity units: κ ε.
    let eps2 = (kappa * EPS) * (kappa * EPS);
    // The law's parts that do not change along a line: `τ = (τ0 + τ1 p) · mobilised`, and the
    // shear displacement scale `1/K` (none for Coulomb).
    let (tau0, tau1, inv_k) = match *law {
        Law::Coulomb { mu } => (0.0, mu, None),
        Law::Fjh { mu, k } => (0.0, mu, Some(1.0 / k)),
        Law::Mcjh { c, tan_phi, k } => (c, tan_phi, Some(1.0 / k)),
    };
    // The x nodes and weights (with their Jacobian) are the same on every line.
    let mut x_nodes = [(0.0, 0.0); 2 * MAX_X_POINTS];
    let mut nxn = 0;
    for sx in 0..nx {
        let (xa, xb) = (xs[sx], xs[sx + 1]);
        let (hx, cx) = (0.5 * (xb - xa), 0.5 * (xb + xa));
        for &(tx, wx) in x_rule {
            x_nodes[nxn] = (cx + hx * tx, wx * hx);
            nxn += 1;
        }
    }
    let x_nodes = &x_nodes[..nxn];
    let inv_kappa = if kappa > 0.0 { 1.0 / kappa } else { 0.0 };
    let mut out = Friction::default();
    for sy in 0..ny {
        let (ya, yb) = (ys[sy], ys[sy + 1]);
        let (hy, cy) = (0.5 * (yb - ya), 0.5 * (yb + ya));
        for &(ty, wy) in y_rule {
            let y = cy + hy * ty;
            let p = (patch.p0 + patch.p1 * y).max(0.0);
            let tau_max = tau0 + tau1 * p;
            // The shear displacement matters to the Janosi–Hanamoto laws only.
            let shear = inv_k.map(|ik| (Displacement::at(slip, y, y_in), ik));
            let wy = wy * hy;
            // Sliding velocity along the line: `(u − κ y, w − ν + κ x)`.
            let vx = slip.u - kappa * y;
            let vy0 = slip.w - slip.nu;
            let (mut fx, mut fy, mut mo, mut mic) = (0.0, 0.0, 0.0, 0.0);
            for &(x, wx) in x_nodes {
                let vy = vy0 + kappa * x;
                let v2 = vx * vx + vy * vy;
                let rho = (v2 + eps2).sqrt();
                if rho == 0.0 {
                    // No sliding and no regularisation (straight travel, pure rolling).
                    continue;
                }
                let tau = match &shear {
                    None => tau_max,
                    Some((d, ik)) => tau_max * d.mobilised(x, *ik),
                };
                let dw = tau * wx / rho;
                // Ground on track: against the sliding velocity.
                fx -= dw * vx;
                fy -= dw * vy;
                mo -= dw * (x * vy - y * vx);
                mic -= dw * v2;
            }
            out.fx += wy * fx;
            out.fy += wy * fy;
            out.m_o += wy * mo;
            // (x − ξ, y − D) = (V_y, −V_x)/κ.
            out.m_ic += wy * mic * inv_kappa;
        }
    }
    out
}

/// `(sin x, cos x)`: by their Taylor polynomials where `|x| < 0.05` (every line of a wide
/// turn: `Φ/2 = κ τ/2` stays below 0.02 for `κ ≤ 0.01 /m`), to within an ulp of libm (the
/// first omitted terms, `x¹¹/11!` and `x¹²/12!`, are below 1e-20 of the result), at a
/// fraction of the cost of the libm call the route check made 256 times per evaluation.
#[inline]
fn small_sin_cos(x: f64) -> (f64, f64) {
    if x.abs() >= 0.05 {
        return x.sin_cos();
    }
    let x2 = x * x;
    let s = x + x
        * x2
        * (-1.0 / 6.0 + x2 * (1.0 / 120.0 + x2 * (-1.0 / 5040.0 + x2 * (1.0 / 362_880.0))));
    let c = 1.0
        + x2 * (-0.5
            + x2 * (1.0 / 24.0
                + x2 * (-1.0 / 720.0 + x2 * (1.0 / 40_320.0 - x2 * (1.0 / 3_628_800.0)))));
    (s, c)
}

/// The shear displacement of §4.3 along one line `y` of the contact, in a form without
/// cancellation for any curvature: `j(x) = (o x + a, s x + b)` with `o = 1 − cos Φ`,
/// `s = sin Φ`, `Φ = κ τ`, `τ = (y_in − y)/ν` (the reference distance travelled since the
/// element entered contact). With `(X_k, Y_k) = (−w, u)/κ` this is the rigid-rotation formula
/// `j = r − R(−Φ) r_in` of §4.3 term for term; at `κ = 0` it is `τ V_s` (terrain.md §1).
#[derive(Debug, Clone, Copy)]
struct Displacement {
    o: f64,
    s: f64,
    a: f64,
    b: f64,
    /// `ν = 0`: the element has been in contact for ever; the shear is fully mobilised.
    long_contact: bool,
}

impl Displacement {
    fn at(slip: &Slip, y: f64, y_in: f64) -> Displacement {
        if slip.nu.abs() <= 1e-12 {
            return Displacement {
                o: 0.0,
                s: 0.0,
                a: 0.0,
                b: 0.0,
                long_contact: true,
            };
        }
        let tau = (y_in - y) / slip.nu;
        let phi = slip.kappa * tau;
        // sin Φ and 1 − cos Φ from one sin_cos of Φ/2 (no cancellation in the second).
        let (sh, ch) = small_sin_cos(0.5 * phi);
        let s = 2.0 * sh * ch;
        let o = 2.0 * sh * sh;
        // τ sin Φ/Φ and τ (1 − cos Φ)/Φ, by their series where Φ is small.
        let (ts, tc) = if phi.abs() < 1e-4 {
            let p2 = phi * phi;
            (tau * (1.0 - p2 / 6.0), tau * phi * (0.5 - p2 / 24.0))
        } else {
            (s / slip.kappa, o / slip.kappa)
        };
        Displacement {
            o,
            s,
            a: tc * slip.w + ts * slip.u - s * y_in,
            b: -slip.nu * tau + o * y_in + ts * slip.w - tc * slip.u,
            long_contact: false,
        }
    }

    /// Mobilised fraction `1 − e^(−j/K)` at `x`, for `inv_k = 1/K`. (As `1 − e^(−z)`: where
    /// it loses relative precision, `z` tiny, the stress itself is tiny, and only its absolute
    /// error, ≤ 1e-16 τ_max, enters the integrals; `exp` costs half of `exp_m1`.)
    #[inline]
    fn mobilised(&self, x: f64, inv_k: f64) -> f64 {
        if self.long_contact {
            return 1.0;
        }
        let jx = self.o * x + self.a;
        let jy = self.s * x + self.b;
        1.0 - (-(jx * jx + jy * jy).sqrt() * inv_k).exp()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The small-angle sine and cosine agree with libm to an ulp over the whole range where
    /// they apply, both signs and the tiny angles included, and are libm's beyond it.
    #[test]
    fn small_sin_cos_is_libms_to_an_ulp() {
        let mut checked = 0;
        for k in -5000..=5000 {
            for x in [k as f64 * 1e-5, k as f64 * 1e-9] {
                let (s, c) = small_sin_cos(x);
                let (ws, wc) = x.sin_cos();
                assert!(
                    (s - ws).abs() <= f64::EPSILON * ws.abs(),
                    "sin {x}: {s} vs {ws}"
                );
                assert!((c - wc).abs() <= f64::EPSILON, "cos {x}: {c} vs {wc}");
                checked += 1;
            }
        }
        assert_eq!(checked, 20002);
        assert_eq!(small_sin_cos(0.3), 0.3f64.sin_cos());
        assert_eq!(small_sin_cos(-0.05), (-0.05f64).sin_cos());
    }

    /// The cancellation-free displacement equals the rigid-rotation formula of spec §4.3 as the
    /// spec writes it, on tight and wide turns and for belts running either way.
    #[test]
    fn displacement_is_the_rigid_rotation_formula() {
        for (x_k, y_k, lambda) in [
            (-6.0, 0.4, 6.3),
            (-25.0, -0.7, 24.1),
            (-3.0, 1.2, -0.5),
            (-900.0, 0.1, 899.2),
        ] {
            let slip = Slip::from_centre(x_k, y_k, lambda);
            let y_in = if lambda >= 0.0 { 1.8 } else { -1.8 };
            for y in [-1.7, -0.3, 0.9] {
                let d = Displacement::at(&slip, y, y_in);
                for x in [-0.9, -0.62, 0.31] {
                    let phi: f64 = (y_in - y) / lambda;
                    let (sf, cf) = phi.sin_cos();
                    let (ax, ay) = (x - x_k, y_in - y_k);
                    let jx = ax - (cf * ax + sf * ay);
                    let jy = (y - y_k) - (-sf * ax + cf * ay);
                    let (gx, gy) = (d.o * x + d.a, d.s * x + d.b);
                    let scale = 1e-12 * (1.0 + x_k.abs() + lambda.abs());
                    assert!((gx - jx).abs() < scale && (gy - jy).abs() < scale);
                }
            }
        }
    }

    /// At κ = 0 the displacement is the distance travelled times the uniform sliding velocity
    /// (terrain.md §1: `j = |V_s| (y_in − y)/ν`).
    #[test]
    fn straight_travel_displacement_is_time_times_sliding_velocity() {
        let slip = Slip {
            kappa: 0.0,
            u: 0.03,
            w: 0.998,
            nu: 1.07,
        };
        let v = slip.velocity_at(0.4, -0.2);
        let (y_in, y) = (1.8, -0.6);
        let d = Displacement::at(&slip, y, y_in);
        let t = (y_in - y) / slip.nu;
        assert!((d.o * 0.4 + d.a - t * v[0]).abs() < 1e-15);
        assert!((d.s * 0.4 + d.b - t * v[1]).abs() < 1e-15);
    }
}
