//! Vertical loads of the two tracks of a unit and their pressure distribution (model §3).

/// Contact type of one track (model §3.4).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Contact {
    /// Full contact, trapezoidal pressure (`|e| ≤ L/6`).
    Trapezoid,
    /// Partial contact, triangle at the front end (`L/6 < e < L/2`).
    FrontTriangle,
    /// Partial contact, triangle at the rear end (`−L/2 < e < −L/6`).
    RearTriangle,
}

/// Paper's pressure distribution style of a unit (model §3.4): I both trapezoid, II only the
/// lighter track partial, III both partial.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum PressureStyle {
    /// Both tracks in full contact.
    I,
    /// Only the lighter track partial.
    II,
    /// Both tracks partial.
    III,
}

/// Linear pressure of one track along its length: `p(y) = p0 + p1·y` on `[y_lo, y_hi]`, Pa
/// (uniform across the width). Spec §3.4.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Pressure {
    /// Normal load `F_z`, N.
    pub load: f64,
    /// Longitudinal offset `e` of the load resultant from the track centre, + = forward, m.
    pub offset: f64,
    /// Contact type.
    pub contact: Contact,
    /// Rear end of the contact interval, m (unit axes).
    pub y_lo: f64,
    /// Front end of the contact interval, m.
    pub y_hi: f64,
    /// Pressure at `y = 0` of the linear law, Pa.
    pub p0: f64,
    /// Pressure gradient `dp/dy`, Pa/m.
    pub p1: f64,
}

impl Pressure {
    /// Contact length `L_c`, m.
    pub fn contact_length(&self) -> f64 {
        self.y_hi - self.y_lo
    }
    /// Pressure at `y` (0 outside the contact), Pa.
    pub fn at(&self, y: f64) -> f64 {
        if y < self.y_lo || y > self.y_hi {
            0.0
        } else {
            (self.p0 + self.p1 * y).max(0.0)
        }
    }
    /// Mean pressure over the contact `F/(b L_c)`, Pa.
    pub fn mean(&self, width: f64) -> f64 {
        self.load / (width * self.contact_length())
    }
}

/// Why a unit has no admissible load distribution (model §5.6).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum LoadFailure {
    /// A track load `F_z ≤ 0` (0 = inner, 1 = outer): the unit rolls over.
    Lateral(usize),
    /// `|c_y| ≥ L/2`: the unit pitches over.
    Pitch,
}

/// Loads of one unit (model §3.3).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct UnitLoads {
    /// Normal force `N_k = m g cos α`, N.
    pub normal: f64,
    /// Lateral pressure-centre position `c_x`, m (+ right).
    pub cx: f64,
    /// Longitudinal pressure-centre position `c_y`, m (+ forward).
    pub cy: f64,
    /// Inner (left) and outer (right) track loads `(F_z,in, F_z,out)` from (L2), N.
    pub track_loads: [f64; 2],
}

/// Pressure-centre position and the (L2) roll split. `f` is the in-plane effective gravity per
/// unit mass (m/s²), `joint` the joint force on the unit in its axes times `χ` (N).
///
/// `c_x = c_x0 + (h m f_x + χ h_J J_x)/N`, `c_y = c_y0 + (h m f_y + χ h_J J_y)/N`,
/// `F_in = N/2 − N c_x / B`, `F_out = N/2 + N c_x / B`.
#[allow(clippy::too_many_arguments)]
pub fn unit_loads(
    mass: f64,
    g_normal: f64,
    h: f64,
    c0: [f64; 2],
    f: [f64; 2],
    joint_moment_force: [f64; 2],
    joint_height: f64,
    gauge: f64,
) -> UnitLoads {
    let normal = mass * g_normal;
    let cx = c0[0] + (h * mass * f[0] + joint_height * joint_moment_force[0]) / normal;
    let cy = c0[1] + (h * mass * f[1] + joint_height * joint_moment_force[1]) / normal;
    let f_in = normal / 2.0 - normal * cx / gauge;
    let f_out = normal / 2.0 + normal * cx / gauge;
    UnitLoads {
        normal,
        cx,
        cy,
        track_loads: [f_in, f_out],
    }
}

/// Offset `e(F, G)` of a track with load `F` under the common pressure gradient `G` (L3), m.
#[inline]
fn offset(load: f64, g: f64, b: f64, l: f64) -> f64 {
    if g.abs() * l / 2.0 <= load / (b * l) {
        g * b * l * l * l / (12.0 * load)
    } else {
        let lc = (2.0 * load / (b * g.abs())).sqrt();
        g.signum() * (l / 2.0 - lc / 3.0)
    }
}

/// Solves (L3) for the common gradient `G` and returns the two tracks' pressures (model §3.3–3.4).
///
/// `F_in e(F_in, G) + F_out e(F_out, G) = N c_y`; the left side is continuous and strictly
/// increasing in `G`, so a safeguarded bisection on a bracket always converges.
pub fn pressures(loads: &UnitLoads, b: f64, l: f64) -> Result<[Pressure; 2], LoadFailure> {
    for (i, f) in loads.track_loads.iter().enumerate() {
        if !(*f > 0.0) {
            return Err(LoadFailure::Lateral(i));
        }
    }
    if !(loads.cy.abs() < l / 2.0) {
        return Err(LoadFailure::Pitch);
    }
    let [fa, fb] = loads.track_loads;
    let target = loads.normal * loads.cy;
    // Both trapezoids: equal pitching moments, closed form.
    let mut g = 6.0 * target / (b * l * l * l);
    let fmin = fa.min(fb);
    if g.abs() * l / 2.0 > fmin / (b * l) {
        let h = |g: f64| fa * offset(fa, g, b, l) + fb * offset(fb, g, b, l) - target;
        // Bracket [lo, hi] on the side of the sign of c_y; h(0) = −target.
        let (mut lo, mut hi) = if target > 0.0 { (0.0, g) } else { (g, 0.0) };
        let mut grow = 0;
        while h(lo) > 0.0 && grow < 200 {
            lo *= 2.0;
            grow += 1;
        }
        while h(hi) < 0.0 && grow < 200 {
            hi *= 2.0;
            grow += 1;
        }
        // Bisection to the last bit: bounded at 200 halvings.
        for _ in 0..200 {
            let mid = 0.5 * (lo + hi);
            if mid <= lo || mid >= hi {
                break;
            }
            if h(mid) < 0.0 {
                lo = mid;
            } else {
                hi = mid;
            }
        }
        g = 0.5 * (lo + hi);
    }
    Ok([track_pressure(fa, g, b, l), track_pressure(fb, g, b, l)])
}

/// Linear pressure of one track from its load and the unit gradient (model §3.4).
pub fn track_pressure(load: f64, g: f64, b: f64, l: f64) -> Pressure {
    let e = offset(load, g, b, l);
    if e.abs() <= l / 6.0 {
        let mean = load / (b * l);
        Pressure {
            load,
            offset: e,
            contact: Contact::Trapezoid,
            y_lo: -l / 2.0,
            y_hi: l / 2.0,
            p0: mean,
            p1: mean * 12.0 * e / (l * l),
        }
    } else {
        let lc = 3.0 * (l / 2.0 - e.abs());
        let peak = 2.0 * load / (b * lc);
        let slope = peak / lc;
        if e > 0.0 {
            let y_lo = l / 2.0 - lc;
            Pressure {
                load,
                offset: e,
                contact: Contact::FrontTriangle,
                y_lo,
                y_hi: l / 2.0,
                p0: -slope * y_lo,
                p1: slope,
            }
        } else {
            let y_hi = -l / 2.0 + lc;
            Pressure {
                load,
                offset: e,
                contact: Contact::RearTriangle,
                y_lo: -l / 2.0,
                y_hi,
                p0: slope * y_hi,
                p1: -slope,
            }
        }
    }
}

/// The paper's style of a unit from its two tracks (model §3.4).
pub fn style(p: &[Pressure; 2]) -> PressureStyle {
    let partial = |q: &Pressure| q.contact != Contact::Trapezoid;
    match (partial(&p[0]), partial(&p[1])) {
        (false, false) => PressureStyle::I,
        (true, true) => PressureStyle::III,
        _ => PressureStyle::II,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn loads(cx: f64, cy: f64) -> UnitLoads {
        let normal = 28_398.2;
        UnitLoads {
            normal,
            cx,
            cy,
            track_loads: [
                normal / 2.0 - normal * cx / 1.25,
                normal / 2.0 + normal * cx / 1.25,
            ],
        }
    }

    #[test]
    fn pressures_integrate_to_load_and_moment() {
        for (cx, cy) in [
            (0.0, -0.24),
            (-0.24, 0.0),
            (0.2, 0.3),
            (-0.3, -0.5),
            (0.1, 0.9),
        ] {
            let l = loads(cx, cy);
            let p = pressures(&l, 0.62, 1.9).unwrap();
            let mut moment = 0.0;
            for q in &p {
                // Exact integrals of the linear law over the contact.
                let (a, b) = (q.y_lo, q.y_hi);
                let f = 0.62 * (q.p0 * (b - a) + q.p1 * (b * b - a * a) / 2.0);
                let m =
                    0.62 * (q.p0 * (b * b - a * a) / 2.0 + q.p1 * (b * b * b - a * a * a) / 3.0);
                assert!((f - q.load).abs() < 1e-8 * q.load, "{f} vs {}", q.load);
                assert!((m - q.load * q.offset).abs() < 1e-8 * q.load);
                assert!(q.at(a) >= -1e-9 && q.at(b) >= -1e-9);
                moment += m;
            }
            assert!(
                (moment - l.normal * cy).abs() < 1e-7 * l.normal,
                "(L3) moment"
            );
        }
    }

    #[test]
    fn tipped_units_have_no_distribution() {
        assert_eq!(
            pressures(&loads(0.7, 0.0), 0.62, 1.9),
            Err(LoadFailure::Lateral(0))
        );
        assert_eq!(
            pressures(&loads(-0.7, 0.0), 0.62, 1.9),
            Err(LoadFailure::Lateral(1))
        );
        assert_eq!(
            pressures(&loads(0.0, 0.95), 0.62, 1.9),
            Err(LoadFailure::Pitch)
        );
    }
}
