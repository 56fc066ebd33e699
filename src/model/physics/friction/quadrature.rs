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
    /// Points across the track per sub-interval.
    pub x_points: usize,
}

impl Resolution {
    /// The spec's reference setting, 64 × 6.
    pub const REFERENCE: Resolution = Resolution {
        y_points: 64,
        x_points: 6,
    };
}

/// Gauss–Legendre nodes and weights on [−1, 1] (from the gauss-quad crate, cached per degree).
fn rule(n: usize) -> &'static [(f64, f64)] {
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

/// Shear resultants of one track by quadrature, for any shear law.
pub fn integrate(patch: &Patch, law: &Law, slip: &Slip, res: Resolution) -> Friction {
    let (ys, ny) = split(patch.y[0], patch.y[1], slip.d);
    let (xs, nx) = split(patch.x[0], patch.x[1], slip.xi);
    let y_rule = rule(res.y_points / ny);
    let x_rule = rule(res.x_points);
    // The belt element entered contact at the leading end of the interval (§4.3).
    let y_in = if slip.lambda >= 0.0 {
        patch.y[1]
    } else {
        patch.y[0]
    };
    let mut out = Friction::default();
    for sy in 0..ny {
        let (ya, yb) = (ys[sy], ys[sy + 1]);
        let (hy, cy) = (0.5 * (yb - ya), 0.5 * (yb + ya));
        for &(ty, wy) in y_rule {
            let y = cy + hy * ty;
            let p = (patch.p0 + patch.p1 * y).max(0.0);
            // Rotation since entering contact, Φ = (y_in − y)/λ (a function of y only).
            let (sin_f, cos_f, long_contact) = if slip.lambda.abs() > 1e-12 {
                let phi = (y_in - y) / slip.lambda;
                let (s, c) = phi.sin_cos();
                (s, c, false)
            } else {
                (0.0, 1.0, true)
            };
            let wy = wy * hy;
            let w = y - slip.d;
            for sx in 0..nx {
                let (xa, xb) = (xs[sx], xs[sx + 1]);
                let (hx, cx) = (0.5 * (xb - xa), 0.5 * (xb + xa));
                for &(tx, wx) in x_rule {
                    let x = cx + hx * tx;
                    let u = x - slip.xi;
                    let rho = (u * u + w * w + EPS * EPS).sqrt();
                    let tau = match *law {
                        Law::Coulomb { mu } => mu * p,
                        Law::Fjh { mu, k } => {
                            mu * p * mobilised(x, y, y_in, slip, sin_f, cos_f, long_contact, k)
                        }
                        Law::Mcjh { c, tan_phi, k } => {
                            (c + p * tan_phi)
                                * mobilised(x, y, y_in, slip, sin_f, cos_f, long_contact, k)
                        }
                    };
                    let dw = tau * wy * wx * hx / rho;
                    let (ex, ey) = (w, -u);
                    out.fx += dw * ex;
                    out.fy += dw * ey;
                    out.m_o += dw * (x * ey - y * ex);
                    out.m_ic += dw * (u * ey - w * ex);
                }
            }
        }
    }
    out
}

/// Mobilised fraction `1 − e^(−j/K)` with the exact rigid-rotation shear displacement (§4.3).
#[allow(clippy::too_many_arguments)]
#[inline]
fn mobilised(
    x: f64,
    y: f64,
    y_in: f64,
    slip: &Slip,
    sin_f: f64,
    cos_f: f64,
    long_contact: bool,
    k: f64,
) -> f64 {
    if long_contact {
        // λ = 0: the element has been in contact for ever; the shear is fully mobilised.
        return 1.0;
    }
    // The turning-centre offset D = Y_k is the same for both tracks of the unit.
    let y_k = slip.d;
    let ax = x - slip.x_k;
    let ay = y_in - y_k;
    let jx = ax - (cos_f * ax + sin_f * ay);
    let jy = (y - y_k) - (-sin_f * ax + cos_f * ay);
    let j = (jx * jx + jy * jy).sqrt();
    1.0 - (-j / k).exp()
}
