//! One unit's two tracks: load-dependent state (pressures, sinkage, wedge) and the ground forces
//! for a given slip state (spec §3–§4). Shared by the articulated and single-unit systems.

use crate::model::inputs::{ShearLaw, SinkageMode, Soil};
use crate::model::physics::friction::{self, Friction, Law, Patch, Slip, quadrature::Resolution};
use crate::model::physics::loads::{self, LoadFailure, Pressure, UnitLoads};
use crate::model::physics::soil;

/// Constants of one unit and its tracks, resolved from the inputs (canonical left turn).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct UnitModel {
    /// Mass, kg.
    pub mass: f64,
    /// Yaw inertia, kg m².
    pub yaw_inertia: f64,
    /// CG height, m.
    pub cg_height: f64,
    /// Static CG offsets `(c_x0, c_y0)`, m.
    pub cg_offset: [f64; 2],
    /// Contact length `L`, m.
    pub length: f64,
    /// Shoe width `b`, m.
    pub width: f64,
    /// Gauge `B`, m.
    pub gauge: f64,
    /// Internal resistance `μ2`.
    pub mu2: f64,
    /// Joint height used for load transfer (`χ h_J`), m.
    pub joint_height: f64,
    /// Soil.
    pub soil: Soil,
    /// Shear law with its parameters.
    pub law: Law,
    /// Bulldozing on (and soil not rigid).
    pub bulldozing: bool,
    /// Compaction on (and soil not rigid).
    pub compaction: bool,
    /// Sinkage model.
    pub sinkage_mode: SinkageMode,
    /// Force the quadrature path even for Coulomb (reference/testing).
    pub quadrature: Option<Resolution>,
}

/// Track centre-lines `x_i`: inner (left) `−B/2`, outer (right) `+B/2`.
pub fn track_lines(gauge: f64) -> [f64; 2] {
    [-gauge / 2.0, gauge / 2.0]
}

/// Shear law parameters from the soil (spec §4.3).
pub fn law(shear: ShearLaw, s: &Soil) -> Law {
    match shear {
        ShearLaw::Coulomb => Law::Coulomb {
            mu: s.track_friction,
        },
        ShearLaw::Fjh => Law::Fjh {
            mu: s.track_friction,
            k: s.shear_modulus,
        },
        ShearLaw::Mcjh => Law::Mcjh {
            c: s.cohesion,
            tan_phi: s.friction_angle.tan(),
            k: s.shear_modulus,
        },
    }
}

/// Load-dependent state of a unit: everything that depends on its effective gravity and joint
/// load, not on the slip state.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct UnitState {
    /// In-plane effective gravity per unit mass `f = g − a_G`, unit axes, m/s².
    pub f: [f64; 2],
    /// Loads and pressure centre (spec §3.3).
    pub loads: UnitLoads,
    /// Pressure of the inner and outer track (spec §3.4).
    pub pressure: [Pressure; 2],
    /// Friction patches.
    pub patch: [Patch; 2],
    /// Bekker `k_eq` per track.
    pub k_eq: [f64; 2],
    /// Sinkage per track (MEAN: from the mean pressure; LOCAL: the deepest rut), m.
    pub sinkage: [f64; 2],
    /// Bulldozing resistance per unit length `R'_b` (MEAN mode), N/m.
    pub bulldoze: [f64; 2],
    /// Compaction resistance `R_c` (0 when off), N.
    pub compaction: [f64; 2],
    /// Internal resistance `F_R = μ2 F_z`, N.
    pub internal: [f64; 2],
}

/// Ground forces on one track for a slip state (spec §4.4–4.6).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct TrackForces {
    /// Shear resultants.
    pub friction: Friction,
    /// Bulldozing lateral force `F_bx`, N.
    pub fbx: f64,
    /// Bulldozing moment about the unit centre `M_b`, N m.
    pub mb: f64,
    /// Compaction resistance `R_c`, N (acts along −y).
    pub rc: f64,
}

impl UnitModel {
    /// Loads (L2) only, without the pressure distribution: always defined.
    pub fn loads(&self, g_normal: f64, f: [f64; 2], joint: [f64; 2]) -> UnitLoads {
        loads::unit_loads(
            self.mass,
            g_normal,
            self.cg_height,
            self.cg_offset,
            f,
            joint,
            self.joint_height,
            self.gauge,
        )
    }

    /// Full load-dependent state; fails when the unit tips (spec §5.6).
    pub fn state(
        &self,
        g_normal: f64,
        f: [f64; 2],
        joint: [f64; 2],
    ) -> Result<UnitState, LoadFailure> {
        let loads = self.loads(g_normal, f, joint);
        let pressure = loads::pressures(&loads, self.width, self.length)?;
        let lines = track_lines(self.gauge);
        let mut st = UnitState {
            f,
            loads,
            pressure,
            patch: [Patch {
                x: [0.0; 2],
                y: [0.0; 2],
                p0: 0.0,
                p1: 0.0,
            }; 2],
            k_eq: [0.0; 2],
            sinkage: [0.0; 2],
            bulldoze: [0.0; 2],
            compaction: [0.0; 2],
            internal: [0.0; 2],
        };
        for i in 0..2 {
            let p = &pressure[i];
            st.patch[i] = Patch {
                x: [lines[i] - self.width / 2.0, lines[i] + self.width / 2.0],
                y: [p.y_lo, p.y_hi],
                p0: p.p0,
                p1: p.p1,
            };
            st.internal[i] = self.mu2 * p.load;
            if self.soil.rigid {
                continue;
            }
            let lc = p.contact_length();
            let k_eq = soil::equivalent_modulus(&self.soil, self.width, lc);
            st.k_eq[i] = k_eq;
            st.sinkage[i] = match self.sinkage_mode {
                SinkageMode::Mean => soil::sinkage(&self.soil, k_eq, p.mean(self.width)),
                // The rut is as deep as the largest local pressure pushed it.
                SinkageMode::Local => {
                    soil::sinkage(&self.soil, k_eq, p.at(p.y_lo).max(p.at(p.y_hi)))
                }
            };
            if self.bulldozing && self.sinkage_mode == SinkageMode::Mean {
                st.bulldoze[i] = soil::bulldozing_per_length(&self.soil, st.sinkage[i]);
            }
            if self.compaction {
                st.compaction[i] =
                    soil::compaction_resistance(&self.soil, self.width, k_eq, st.sinkage[i]);
            }
        }
        Ok(st)
    }

    /// Ground forces on both tracks (inner, outer) in the slip states `slip` (spec §4.4–4.6,
    /// terrain.md §1 for straight travel).
    pub fn forces(&self, st: &UnitState, slip: [Slip; 2]) -> [TrackForces; 2] {
        let mut out = [TrackForces::default(); 2];
        for i in 0..2 {
            let slip = &slip[i];
            let patch = &st.patch[i];
            let fr = match (self.law, self.quadrature, slip.centre()) {
                (Law::Coulomb { mu }, None, Some((xi, d))) => {
                    friction::closed_form::coulomb(patch, mu, xi, d)
                }
                (law, None, None) => friction::uniform::straight(patch, &law, slip),
                (law, res, _) => friction::quadrature::integrate(
                    patch,
                    &law,
                    slip,
                    res.unwrap_or(Resolution::REFERENCE),
                ),
            };
            let (fbx, mb) = if !self.bulldozing || self.soil.rigid {
                (0.0, 0.0)
            } else {
                match self.sinkage_mode {
                    SinkageMode::Mean => bulldozing_mean(st.bulldoze[i], patch.y, slip),
                    SinkageMode::Local => self.bulldozing_local(st, i, slip),
                }
            };
            out[i] = TrackForces {
                friction: fr,
                fbx,
                mb,
                rc: st.compaction[i],
            };
        }
        out
    }

    /// External in-plane load on the unit without the joint, about its centre (spec §5.2):
    /// `(Σ(F_x + F_bx) + m f_x, Σ(F_y − R_c) + m f_y, Σ(M_O + M_b − x_i R_c) + m(c_x0 f_y − c_y0 f_x) − I ε)`.
    pub fn external(&self, st: &UnitState, tf: &[TrackForces; 2], eps: f64) -> [f64; 3] {
        let lines = track_lines(self.gauge);
        let mut e = [0.0; 3];
        for i in 0..2 {
            let t = &tf[i];
            e[0] += t.friction.fx + t.fbx;
            e[1] += t.friction.fy - t.rc;
            e[2] += t.friction.m_o + t.mb - lines[i] * t.rc;
        }
        let (m, f, c) = (self.mass, st.f, self.cg_offset);
        e[0] += m * f[0];
        e[1] += m * f[1];
        e[2] += m * (c[0] * f[1] - c[1] * f[0]) - self.yaw_inertia * eps;
        e
    }

    /// LOCAL sinkage: `∫ R'_b(z(y)) s(y) dy` by Gauss–Legendre, with the wedge side `s` of
    /// [`wedge_side`] (split at `D` where the IC is at a finite distance, spec §4.5).
    fn bulldozing_local(&self, st: &UnitState, i: usize, slip: &Slip) -> (f64, f64) {
        let p = &st.pressure[i];
        let (lo, hi) = (p.y_lo, p.y_hi);
        let mut fx = 0.0;
        let mut m = 0.0;
        let d = slip.centre().map_or(f64::INFINITY, |(_, d)| d);
        let pieces = if d > lo && d < hi {
            vec![(lo, d), (d, hi)]
        } else {
            vec![(lo, hi)]
        };
        for (a, b) in pieces {
            let sign = wedge_side(slip, 0.5 * (a + b));
            let (h, c) = (0.5 * (b - a), 0.5 * (a + b));
            for &(t, w) in gauss16() {
                let y = c + h * t;
                let z = soil::sinkage(&self.soil, st.k_eq[i], p.at(y));
                let rb = soil::bulldozing_per_length(&self.soil, z);
                fx += sign * rb * w * h;
                m -= sign * rb * y * w * h;
            }
        }
        (fx, m)
    }
}

/// Drift angle (lateral over longitudinal velocity) below which the straight-travel wedge
/// builds up smoothly, rad [D]. The rigid-plastic wedge switches sides with the sign of the
/// lateral sliding; on straight travel that sign is one number for the whole track, and at
/// exactly zero drift (level ground, centred loads) the wedge force is set-valued. Blending it
/// over ±1e-4 rad (0.006°) with a C¹ cubic keeps the equations smooth for Newton; beyond the
/// blend the wedge is exactly the rigid-plastic one, so κ → 0+ meets κ = 0 there.
pub const WEDGE_DRIFT_BLEND: f64 = 1e-4;

/// Side the wedge pushes at `y` (spec §4.5): `+1` toward `+x` where the track slides toward
/// `−x`, and `−1` where it slides toward `+x`. On a turn that is ahead of / behind the IC; on
/// straight travel (`κ = 0`) the lateral sliding `u` is uniform and the side is `−sgn u`,
/// blended as `−t (3 − t²)/2` for `|t| < 1`, `t = u/(δ₀ |w|)`, `δ₀` = [`WEDGE_DRIFT_BLEND`].
fn wedge_side(slip: &Slip, y: f64) -> f64 {
    match slip.centre() {
        Some((_, d)) => {
            if y > d {
                1.0
            } else {
                -1.0
            }
        }
        None => {
            let t = slip.u / (WEDGE_DRIFT_BLEND * slip.w.abs().max(1e-3));
            if t.abs() >= 1.0 {
                -t.signum()
            } else {
                -0.5 * t * (3.0 - t * t)
            }
        }
    }
}

fn gauss16() -> &'static [(f64, f64)] {
    static RULE: std::sync::OnceLock<Vec<(f64, f64)>> = std::sync::OnceLock::new();
    RULE.get_or_init(|| {
        gauss_quad::GaussLegendre::new(std::num::NonZeroUsize::new(16).expect("16 > 0"))
            .as_node_weight_pairs()
            .to_vec()
    })
}

/// Uniform-sinkage bulldozing force and moment about the unit centre (spec §4.5): the part ahead
/// of the IC (`y > D`) is pushed toward `+x`, the part behind toward `−x`; on straight travel
/// the whole contact is pushed to one side ([`wedge_side`]).
pub fn bulldozing_mean(rb: f64, y: [f64; 2], slip: &Slip) -> (f64, f64) {
    let (lo, hi) = (y[0], y[1]);
    let Some((_, d)) = slip.centre() else {
        let side = wedge_side(slip, 0.0);
        return (
            side * rb * (hi - lo),
            -side * rb * (hi * hi - lo * lo) / 2.0,
        );
    };
    let (a1, a2) = (d.max(lo), hi);
    let (b1, b2) = (lo, d.min(hi));
    let ahead = if a2 > a1 {
        (a2 - a1, (a2 * a2 - a1 * a1) / 2.0)
    } else {
        (0.0, 0.0)
    };
    let behind = if b2 > b1 {
        (b2 - b1, (b2 * b2 - b1 * b1) / 2.0)
    } else {
        (0.0, 0.0)
    };
    (rb * (ahead.0 - behind.0), -rb * (ahead.1 - behind.1))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn bulldozing_full_contact_closed_form() {
        // Full contact, |D| ≤ L/2: F_bx = −2 R'_b D, M_b = −R'_b (L²/4 − D²) (spec §4.5).
        let (rb, l) = (73.38, 1.9);
        for d in [-0.9, -0.3, 0.0, 0.42] {
            let (f, m) = bulldozing_mean(rb, [-l / 2.0, l / 2.0], &Slip::from_centre(-9.0, d, 9.0));
            assert!((f + 2.0 * rb * d).abs() < 1e-12);
            assert!((m + rb * (l * l / 4.0 - d * d)).abs() < 1e-12);
        }
        // IC outside the contact: the whole track slides one way.
        let (f, _) = bulldozing_mean(rb, [-l / 2.0, l / 2.0], &Slip::from_centre(-9.0, 2.0, 9.0));
        assert!((f + rb * l).abs() < 1e-12);
        // Straight travel drifting toward +x (u > 0) is the limit D → +∞: all behind the IC.
        let straight = |u: f64| Slip {
            kappa: 0.0,
            u,
            w: 1.0,
            nu: 1.02,
        };
        let far = Slip::from_centre(-1e9, 1e7, 1e9);
        let (f0, m0) = bulldozing_mean(rb, [-l / 2.0, l / 2.0], &straight(0.05));
        let (f1, m1) = bulldozing_mean(rb, [-l / 2.0, l / 2.0], &far);
        assert!((f0 - f1).abs() < 1e-12 * rb && (m0 - m1).abs() < 1e-12 * rb);
        assert!((f0 + rb * l).abs() < 1e-12 * rb);
        // No drift, no wedge; and the blend is odd in the drift.
        assert_eq!(
            bulldozing_mean(rb, [-l / 2.0, l / 2.0], &straight(0.0)).0,
            0.0
        );
        let (fp, _) = bulldozing_mean(rb, [-l / 2.0, l / 2.0], &straight(3e-5));
        let (fm, _) = bulldozing_mean(rb, [-l / 2.0, l / 2.0], &straight(-3e-5));
        assert!(fp < 0.0 && (fp + fm).abs() < 1e-12 && fp.abs() < rb * l);
    }
}
