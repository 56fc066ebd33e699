//! Gauss–Legendre quadrature of the shear resultants (model §4.4): the reference path, and the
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

/// Lines that the line arrays hold on the stack for the reference setting and coarser (64 in
/// `y`, split or not); finer settings take [`MAX_LINES`].
const REFERENCE_LINES: usize = 64;

/// Most `y` lines: two halves of at most 256 points each.
const MAX_LINES: usize = 2 * 256;

/// The per-line parts of [`integrate`] and the per-line sums, for at most `CAP` lines (sized at
/// compile time so that the reference setting zeroes 6 kB a track, not the 49 kB of the finest).
struct Lines<const CAP: usize> {
    n: usize,
    /// `y`, m.
    y: [f64; CAP],
    /// `τ_max(y) · w_y`, Pa m.
    tw: [f64; CAP],
    /// `u − κ y`: the lateral sliding velocity, the same across the track.
    vx: [f64; CAP],
    /// The shear displacement's line coefficients `j = (o x + a, s x + b)` (§4.3).
    o: [f64; CAP],
    s: [f64; CAP],
    a: [f64; CAP],
    b: [f64; CAP],
    /// Each line's sums over the `x` nodes of `dw = τ w / ρ` times `V_x`, `V_y`, the moment
    /// arm `x V_y − y V_x` and `|V|²`.
    fx: [f64; CAP],
    fy: [f64; CAP],
    mo: [f64; CAP],
    mic: [f64; CAP],
}

/// Shear resultants of one track by quadrature, for any shear law and any slip state (the
/// velocity form of [`Slip`]: exact for every curvature, straight travel included).
///
/// The sliding velocity at `(x, y)` is `(u − κ y, w − ν + κ x)`: its first part belongs to the
/// line, its second to the `x` node. So the loop runs over `x` nodes outside and over the lines
/// inside, each line summing its own points (`accumulate_lines`); the lines' sums are added up at the
/// end. This loop is most of the cost of a Janosi–Hanamoto turn (a route's samples):
/// four tracks × 384 points of two square roots, an exponential and a division per evaluation.
pub fn integrate(patch: &Patch, law: &Law, slip: &Slip, res: Resolution) -> Friction {
    let (_, ny) = split(
        patch.y[0],
        patch.y[1],
        slip.centre().map_or(f64::INFINITY, |c| c.1),
    );
    if ny * rule(res.y_points / ny).len() <= REFERENCE_LINES {
        integrate_on::<REFERENCE_LINES>(patch, law, slip, res)
    } else {
        integrate_on::<MAX_LINES>(patch, law, slip, res)
    }
}

/// [`integrate_in`] compiled for the CPU's widest vectors. The lines are independent, each sums
/// its own points in the same order whatever the width, and nothing is fused (no FMA), so both
/// builds give the same bits (`both_builds_of_the_line_loops_agree_bit_for_bit`). std's
/// feature test and `#[target_feature]` are all the dispatch there is; a multiversioning crate
/// would hide the baseline build from that test.
fn integrate_on<const CAP: usize>(
    patch: &Patch,
    law: &Law,
    slip: &Slip,
    res: Resolution,
) -> Friction {
    #[cfg(target_arch = "x86_64")]
    if std::arch::is_x86_feature_detected!("avx2") {
        // SAFETY: the CPU has AVX2, checked just above.
        return unsafe { integrate_avx2::<CAP>(patch, law, slip, res) };
    }
    integrate_in::<CAP>(patch, law, slip, res)
}

/// [`integrate_in`] with 256-bit vectors (four lines at once instead of two).
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
fn integrate_avx2<const CAP: usize>(
    patch: &Patch,
    law: &Law,
    slip: &Slip,
    res: Resolution,
) -> Friction {
    integrate_in::<CAP>(patch, law, slip, res)
}

/// [`integrate`] with line arrays for at most `CAP` lines: the lines' own parts in loops over
/// all lines (each vectorises), then [`accumulate_lines`].
#[inline(always)]
fn integrate_in<const CAP: usize>(
    patch: &Patch,
    law: &Law,
    slip: &Slip,
    res: Resolution,
) -> Friction {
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
    // The law's parts that do not change along a line: `τ = (τ0 + τ1 p) · mobilised`, and the
    // shear displacement scale `1/K` (none for Coulomb).
    let (tau0, tau1, inv_k) = match *law {
        Law::Coulomb { mu } => (0.0, mu, None),
        Law::Fjh { mu, k } => (0.0, mu, Some(1.0 / k)),
        Law::Mcjh { c, tan_phi, k } => (c, tan_phi, Some(1.0 / k)),
    };
    // `ν = 0`: every element has been in contact for ever; the shear is fully mobilised.
    let inv_k = inv_k.filter(|_| slip.nu.abs() > 1e-12);
    let mut lines = Lines::<CAP> {
        n: 0,
        y: [0.0; CAP],
        tw: [0.0; CAP],
        vx: [0.0; CAP],
        o: [0.0; CAP],
        s: [0.0; CAP],
        a: [0.0; CAP],
        b: [0.0; CAP],
        fx: [0.0; CAP],
        fy: [0.0; CAP],
        mo: [0.0; CAP],
        mic: [0.0; CAP],
    };
    // The lines' `y` and weights (with their Jacobian), kept in `tw` until the stress bound.
    for sy in 0..ny {
        let (ya, yb) = (ys[sy], ys[sy + 1]);
        let (hy, cy) = (0.5 * (yb - ya), 0.5 * (yb + ya));
        for &(ty, wy) in y_rule {
            lines.y[lines.n] = cy + hy * ty;
            lines.tw[lines.n] = wy * hy;
            lines.n += 1;
        }
    }
    let n = lines.n;
    for ((y, tw), vx) in lines.y[..n]
        .iter()
        .zip(&mut lines.tw[..n])
        .zip(&mut lines.vx[..n])
    {
        let p = (patch.p0 + patch.p1 * y).max(0.0);
        *tw *= tau0 + tau1 * p;
        *vx = slip.u - kappa * y;
    }
    // The shear displacement matters to the Janosi–Hanamoto laws only. Where every line's
    // half-angle is below `small_sin_cos`'s polynomial range (a wide turn's track), its
    // polynomial alone gives the same bits and keeps the loop free of libm calls.
    if inv_k.is_some() {
        let half_angle = 0.5 * kappa * (patch.y[1] - patch.y[0]) / slip.nu.abs();
        let polynomial = half_angle < SMALL_ANGLE;
        let mut set = |l: usize, j: Displacement| {
            (lines.o[l], lines.s[l], lines.a[l], lines.b[l]) = (j.o, j.s, j.a, j.b);
        };
        if polynomial {
            for l in 0..n {
                set(
                    l,
                    Displacement::with(slip, lines.y[l], y_in, taylor_sin_cos),
                );
            }
        } else {
            for l in 0..n {
                set(l, Displacement::at(slip, lines.y[l], y_in));
            }
        }
    }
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
    let along = Along {
        vy0: -slip.excess,
        kappa,
        // Friction direction regularised by ε (§4.2), in velocity units: κ ε.
        eps2: (kappa * EPS) * (kappa * EPS),
        inv_k,
    };
    accumulate_lines(&mut lines, &x_nodes[..nxn], &along);
    let sum = |a: &[f64; CAP]| a[..n].iter().sum::<f64>();
    // (x − ξ, y − D) = (V_y, −V_x)/κ.
    let inv_kappa = if kappa > 0.0 { 1.0 / kappa } else { 0.0 };
    Friction {
        fx: sum(&lines.fx),
        fy: sum(&lines.fy),
        m_o: sum(&lines.mo),
        m_ic: sum(&lines.mic) * inv_kappa,
    }
}

/// What the points of a line share besides the line's own parts.
struct Along {
    /// `w − ν`: the longitudinal sliding velocity at `x = 0`.
    vy0: f64,
    kappa: f64,
    /// `(κ ε)²`.
    eps2: f64,
    /// `1/K` of a Janosi–Hanamoto law (none: the shear fully mobilised).
    inv_k: Option<f64>,
}

/// The point loop: for each `x` node, every line at once (the compiler's vectors take the
/// lines two or four at a time: square roots, divisions and the exponential all vectorise,
/// which the libm call of a point-by-point loop did not).
#[inline(always)]
fn accumulate_lines<const CAP: usize>(
    lines: &mut Lines<CAP>,
    x_nodes: &[(f64, f64)],
    along: &Along,
) {
    let n = lines.n;
    let (y, tw, vxs) = (&lines.y[..n], &lines.tw[..n], &lines.vx[..n]);
    let (o, s, a, b) = (&lines.o[..n], &lines.s[..n], &lines.a[..n], &lines.b[..n]);
    let (fx, fy) = (&mut lines.fx[..n], &mut lines.fy[..n]);
    let (mo, mic) = (&mut lines.mo[..n], &mut lines.mic[..n]);
    for &(x, wx) in x_nodes {
        let vy = along.vy0 + along.kappa * x;
        for i in 0..n {
            let vx = vxs[i];
            let v2 = vx * vx + vy * vy;
            let rho = (v2 + along.eps2).sqrt();
            let tau = match along.inv_k {
                Some(ik) => {
                    let jx = o[i] * x + a[i];
                    let jy = s[i] * x + b[i];
                    // `1 − e^(−j/K)`.
                    tw[i] * wx * (1.0 - exp_nonpositive(-(jx * jx + jy * jy).sqrt() * ik))
                }
                None => tw[i] * wx,
            };
            // No sliding and no regularisation (straight travel, pure rolling): no stress.
            let dw = if rho == 0.0 { 0.0 } else { tau / rho };
            // Ground on track: against the sliding velocity.
            fx[i] -= dw * vx;
            fy[i] -= dw * vy;
            mo[i] -= dw * (x * vy - y[i] * vx);
            mic[i] -= dw * v2;
        }
    }
}

/// `e^z` for `z ≤ 0` (NaN stays NaN): Cody–Waite reduction `z = r ln 2 + t`, `|t| ≤ ln 2 / 2`,
/// with fdlibm's split of ln 2, then the Taylor polynomial of degree 13 (truncation below 5e-18
/// relative; evaluated by Estrin's scheme) and `2^r` built in the exponent bits. Below
/// `z = −708` it returns `e^−708` (3e-308), which leaves `1 − e^z` at exactly 1 as the true
/// value does. Written out because libm's `exp` is a call that keeps the line loop scalar, and
/// a SIMD crate's `exp` is fixed at the build's baseline vectors and pays for the whole `f64`
/// range (overflow, subnormals, infinities) that this loop never sees. Within 2 ulp of libm
/// (test).
#[inline(always)]
fn exp_nonpositive(z: f64) -> f64 {
    // fdlibm's ln2_hi (its low 32 bits zero, so `r · LN2_HI` is exact) and ln2_lo.
    const LN2_HI: f64 = f64::from_bits(0x3fe6_2e42_fee0_0000);
    const LN2_LO: f64 = f64::from_bits(0x3dea_39ef_3579_3c76);
    // 1.5 · 2^52: adding it rounds to an integer, kept in the low mantissa bits.
    const ROUND: f64 = 6_755_399_441_055_744.0;
    let z = if z < -708.0 { -708.0 } else { z };
    let shifted = z * std::f64::consts::LOG2_E + ROUND;
    let r = shifted - ROUND;
    let t = (z - r * LN2_HI) - r * LN2_LO;
    // Estrin's scheme: pairs, then pairs of pairs (a dependency chain of five multiply-and-add
    // steps instead of Horner's thirteen, which left the line loop waiting on latency).
    let c = |k: f64| 1.0 / k;
    let t2 = t * t;
    let t4 = t2 * t2;
    let t8 = t4 * t4;
    let q0 = 1.0 + t;
    let q1 = c(2.0) + c(6.0) * t;
    let q2 = c(24.0) + c(120.0) * t;
    let q3 = c(720.0) + c(5_040.0) * t;
    let q4 = c(40_320.0) + c(362_880.0) * t;
    let q5 = c(3_628_800.0) + c(39_916_800.0) * t;
    let q6 = c(479_001_600.0) + c(6_227_020_800.0) * t;
    let p = ((q0 + q1 * t2) + (q2 + q3 * t2) * t4) + ((q4 + q5 * t2) + q6 * t4) * t8;
    // r ∈ [−1022, 0]: the biased exponent r + 1023 is a normal one.
    let r_bits = shifted.to_bits().wrapping_sub(ROUND.to_bits());
    p * f64::from_bits(r_bits.wrapping_add(1023) << 52)
}

/// Below this `|x|` [`small_sin_cos`] takes its Taylor polynomials.
const SMALL_ANGLE: f64 = 0.05;

/// `(sin x, cos x)`: by their Taylor polynomials where `|x| < 0.05` (every line of a wide
/// turn: `Φ/2 = κ τ/2` stays below 0.02 for `κ ≤ 0.01 /m`), to within an ulp of libm (the
/// first omitted terms, `x¹¹/11!` and `x¹²/12!`, are below 1e-20 of the result), at a
/// fraction of the cost of the libm call the route check made 256 times per evaluation.
#[inline]
fn small_sin_cos(x: f64) -> (f64, f64) {
    if x.abs() >= SMALL_ANGLE {
        return x.sin_cos();
    }
    taylor_sin_cos(x)
}

/// The Taylor polynomials of [`small_sin_cos`], for `|x| < 0.05`.
#[inline(always)]
fn taylor_sin_cos(x: f64) -> (f64, f64) {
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
/// `j = r − R(−Φ) r_in` of §4.3 term for term; at `κ = 0` it is `τ V_s` (terrain §1).
#[derive(Debug, Clone, Copy)]
struct Displacement {
    o: f64,
    s: f64,
    a: f64,
    b: f64,
}

impl Displacement {
    /// For a running belt, `|ν| > 1e-12` (at `ν = 0` the element has been in contact for ever,
    /// and [`integrate`] takes the shear as fully mobilised without asking).
    fn at(slip: &Slip, y: f64, y_in: f64) -> Displacement {
        Displacement::with(slip, y, y_in, small_sin_cos)
    }

    /// [`Displacement::at`] with the sine and cosine of `Φ/2` from `sin_cos`.
    #[inline(always)]
    fn with(slip: &Slip, y: f64, y_in: f64, sin_cos: impl Fn(f64) -> (f64, f64)) -> Displacement {
        let tau = (y_in - y) / slip.nu;
        let phi = slip.kappa * tau;
        // sin Φ and 1 − cos Φ from one sin_cos of Φ/2 (no cancellation in the second).
        let (sh, ch) = sin_cos(0.5 * phi);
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
        }
    }

    /// Mobilised fraction `1 − e^(−j/K)` at `x`, for `inv_k = 1/K`. (As `1 − e^(−z)`: where
    /// it loses relative precision, `z` tiny, the stress itself is tiny, and only its absolute
    /// error, ≤ 1e-16 τ_max, enters the integrals; `exp` costs half of `exp_m1`.)
    #[cfg(test)]
    fn mobilised(&self, x: f64, inv_k: f64) -> f64 {
        let jx = self.o * x + self.a;
        let jy = self.s * x + self.b;
        1.0 - (-(jx * jx + jy * jy).sqrt() * inv_k).exp()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The spec's sum (§4.4) taken one point at a time, in the order the points come: the
    /// reference for the lane-wise loop of [`integrate`].
    fn point_by_point(patch: &Patch, law: &Law, slip: &Slip, res: Resolution) -> Friction {
        let (xi, d) = slip.centre().unwrap_or((f64::INFINITY, f64::INFINITY));
        let (ys, ny) = split(patch.y[0], patch.y[1], d);
        let (xs, nx) = split(patch.x[0], patch.x[1], xi);
        let y_in = if slip.nu >= 0.0 {
            patch.y[1]
        } else {
            patch.y[0]
        };
        let eps2 = (slip.kappa * EPS).powi(2);
        let (tau0, tau1, inv_k) = match *law {
            Law::Coulomb { mu } => (0.0, mu, None),
            Law::Fjh { mu, k } => (0.0, mu, Some(1.0 / k)),
            Law::Mcjh { c, tan_phi, k } => (c, tan_phi, Some(1.0 / k)),
        };
        let mut out = Friction::default();
        for sy in 0..ny {
            let (hy, cy) = (0.5 * (ys[sy + 1] - ys[sy]), 0.5 * (ys[sy + 1] + ys[sy]));
            for &(ty, wy) in rule(res.y_points / ny) {
                let y = cy + hy * ty;
                let p = (patch.p0 + patch.p1 * y).max(0.0);
                for sx in 0..nx {
                    let (hx, cx) = (0.5 * (xs[sx + 1] - xs[sx]), 0.5 * (xs[sx + 1] + xs[sx]));
                    for &(tx, wx) in rule(res.x_points) {
                        let x = cx + hx * tx;
                        let [vx, vy] = slip.velocity_at(x, y);
                        let rho = (vx * vx + vy * vy + eps2).sqrt();
                        if rho == 0.0 {
                            continue;
                        }
                        let mobilised = match inv_k {
                            Some(ik) if slip.nu.abs() > 1e-12 => {
                                Displacement::at(slip, y, y_in).mobilised(x, ik)
                            }
                            _ => 1.0,
                        };
                        let dw = (tau0 + tau1 * p) * mobilised * wx * hx * wy * hy / rho;
                        out.fx -= dw * vx;
                        out.fy -= dw * vy;
                        out.m_o -= dw * (x * vy - y * vx);
                        if let Some((xi, d)) = slip.centre() {
                            out.m_ic -= dw * ((x - xi) * vy - (y - d) * vx);
                        }
                    }
                }
            }
        }
        out
    }

    /// A track patch, the three laws and slips from tight turns to straight travel.
    fn cases() -> (Patch, [Law; 3], [Slip; 8]) {
        let patch = Patch {
            x: [0.62, 1.24],
            y: [-1.8, 1.7],
            p0: 2.1e4,
            p1: -3.0e3,
        };
        let laws = [
            Law::Coulomb { mu: 0.6 },
            Law::Fjh { mu: 0.7, k: 0.025 },
            Law::Mcjh {
                c: 2.0e3,
                tan_phi: 0.55,
                k: 0.04,
            },
        ];
        let slips = [
            Slip::from_centre(-6.0, 0.4, 6.3),
            Slip::from_centre(-900.0, 0.1, 899.2),
            Slip::from_centre(0.9, 0.3, 1.0),
            Slip::from_centre(-3.0, -2.5, -0.5),
            Slip::new(0.002, 0.003, 1.0, 1.004),
            Slip::new(0.0, 0.03, 0.998, 1.07),
            Slip::new(0.0, 0.0, 1.0, 1.0),
            Slip::new(0.0, 0.02, 1.0, 0.0),
        ];
        (patch, laws, slips)
    }

    /// The line-wise loops give the point-by-point sum to round-off: every law, tight and wide
    /// turns, straight travel (with and without sliding, belts either way), the IC inside the
    /// track in `x`, in `y` or both, and resolutions that fill whole vectors, leave a remainder
    /// or take the large line arrays.
    #[test]
    fn vectorised_sum_is_the_point_by_point_sum() {
        let (patch, laws, slips) = cases();
        let resolutions = [(64, 6), (16, 2), (10, 3), (256, 16), (7, 1)];
        let mut compared = 0;
        for law in &laws {
            for slip in &slips {
                for &(y_points, x_points) in &resolutions {
                    let res = Resolution { y_points, x_points };
                    let (a, b) = (
                        integrate(&patch, law, slip, res),
                        point_by_point(&patch, law, slip, res),
                    );
                    let scale = 1.0 + b.fx.abs() + b.fy.abs() + b.m_o.abs() + b.m_ic.abs();
                    for (u, v) in [(a.fx, b.fx), (a.fy, b.fy), (a.m_o, b.m_o), (a.m_ic, b.m_ic)] {
                        assert!(
                            (u - v).abs() <= 1e-12 * scale,
                            "{law:?} {slip:?} {res:?}: {a:?} vs {b:?}"
                        );
                    }
                    compared += 1;
                }
            }
        }
        assert_eq!(compared, 120);
        // Pure rolling on straight travel: no sliding anywhere, no stress.
        let rolling = integrate(&patch, &laws[1], &slips[6], Resolution::REFERENCE);
        assert_eq!(rolling, Friction::default());
    }

    /// The line loop's exponential is libm's to 2 ulp over the whole range it takes, is exactly
    /// 1 at 0, keeps NaN, and below −708 stays at e^−708, where `1 − e^z` is exactly 1.
    #[test]
    fn exp_nonpositive_is_libms_to_two_ulp() {
        let mut worst = 0.0f64;
        let mut checked = 0;
        for k in 0..=200_000 {
            for z in [-708.0 * k as f64 / 200_000.0, -1e-3 * k as f64 / 200_000.0] {
                let (got, want) = (exp_nonpositive(z), z.exp());
                worst = worst.max((got - want).abs() / want);
                checked += 1;
            }
        }
        assert_eq!(checked, 400_002);
        assert!(
            worst <= 2.0 * f64::EPSILON,
            "worst relative error {worst:e}"
        );
        assert_eq!(exp_nonpositive(0.0), 1.0);
        assert_eq!(exp_nonpositive(-0.0), 1.0);
        assert!(exp_nonpositive(f64::NAN).is_nan());
        for z in [-708.5, -745.2, -1e6, f64::NEG_INFINITY] {
            assert_eq!(exp_nonpositive(z), exp_nonpositive(-708.0));
            assert_eq!(1.0 - exp_nonpositive(z), 1.0);
        }
    }

    /// The dispatched loop (256-bit vectors where the CPU has AVX2) and the baseline build
    /// give the same bits, on every law and slip of the point-by-point test.
    #[test]
    fn both_builds_of_the_line_loops_agree_bit_for_bit() {
        let (patch, laws, slips) = cases();
        let mut compared = 0;
        for law in &laws {
            for slip in &slips {
                for res in [
                    Resolution::REFERENCE,
                    Resolution {
                        y_points: 10,
                        x_points: 3,
                    },
                ] {
                    let wide = integrate(&patch, law, slip, res);
                    let base = integrate_in::<REFERENCE_LINES>(&patch, law, slip, res);
                    let bits = |f: Friction| [f.fx, f.fy, f.m_o, f.m_ic].map(f64::to_bits);
                    assert_eq!(bits(wide), bits(base), "{law:?} {slip:?} {res:?}");
                    compared += 1;
                }
            }
        }
        assert_eq!(compared, 48);
    }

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

    /// The cancellation-free displacement equals the rigid-rotation formula of model §4.3 as the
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
    /// (terrain §1: `j = |V_s| (y_in − y)/ν`).
    #[test]
    fn straight_travel_displacement_is_time_times_sliding_velocity() {
        let slip = Slip::new(0.0, 0.03, 0.998, 1.07);
        let v = slip.velocity_at(0.4, -0.2);
        let (y_in, y) = (1.8, -0.6);
        let d = Displacement::at(&slip, y, y_in);
        let t = (y_in - y) / slip.nu;
        assert!((d.o * 0.4 + d.a - t * v[0]).abs() < 1e-15);
        assert!((d.s * 0.4 + d.b - t * v[1]).abs() < 1e-15);
    }
}
