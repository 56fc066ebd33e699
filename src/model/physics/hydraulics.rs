//! Steering hydraulics: cylinder arms from the anchor geometry, capacities and the pressure the
//! steering moment needs (model §6.4, paper formulas 1–2).

use crate::model::inputs::{Cylinder, SteeringParams};
use std::f64::consts::PI;

/// Geometry of the two cylinders at one articulation angle (canonical left turn, front axes,
/// joint at the origin).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CylinderGeometry {
    /// Lengths of the inner (left) and outer (right) cylinders, m.
    pub lengths: [f64; 2],
    /// Unit vectors from the front anchor to the rear anchor, inner and outer.
    pub directions: [[f64; 2]; 2],
    /// Arm of the inner cylinder in tension, `h1 = m_T,L`, m.
    pub h1: f64,
    /// Arm of the outer cylinder in compression, `h2 = −m_T,R`, m.
    pub h2: f64,
}

/// Anchor geometry at articulation `β ≥ 0` (model §6.4): front anchors `(∓c_w, c_f)`, rear anchors
/// `Rz(−β)(∓c_w, −c_r)`; the tension moment arm is `m_T = P_f,x u_y − P_f,y u_x`.
pub fn geometry(s: &SteeringParams, beta: f64) -> CylinderGeometry {
    let (sb, cb) = beta.sin_cos();
    let mut lengths = [0.0; 2];
    let mut directions = [[0.0; 2]; 2];
    let mut arms = [0.0; 2];
    for (i, side) in [-1.0, 1.0].into_iter().enumerate() {
        let pf = [side * s.anchor_lateral, s.anchor_front];
        let q = [side * s.anchor_lateral, -s.anchor_rear];
        // Rz(−β) q
        let pr = [cb * q[0] + sb * q[1], -sb * q[0] + cb * q[1]];
        let d = [pr[0] - pf[0], pr[1] - pf[1]];
        let len = d[0].hypot(d[1]);
        let u = [d[0] / len, d[1] / len];
        lengths[i] = len;
        directions[i] = u;
        arms[i] = pf[0] * u[1] - pf[1] * u[0];
    }
    CylinderGeometry {
        lengths,
        directions,
        h1: arms[0],
        h2: -arms[1],
    }
}

fn piston(c: &Cylinder) -> f64 {
    PI / 4.0 * c.bore * c.bore
}
fn annulus(c: &Cylinder) -> f64 {
    PI / 4.0 * (c.bore * c.bore - c.rod * c.rod)
}

/// Moment per unit pressure, m³: turn direction `C_turn = A_a,in h1 + A_p,out h2` (inner rod
/// side, outer piston side) and counter direction `C_counter = A_p,in h1 + A_a,out h2`.
/// `inner`/`outer` are the cylinders on the inner and outer side of the turn.
pub fn capacities_per_pa(g: &CylinderGeometry, inner: &Cylinder, outer: &Cylinder) -> (f64, f64) {
    (
        annulus(inner) * g.h1 + piston(outer) * g.h2,
        piston(inner) * g.h1 + annulus(outer) * g.h2,
    )
}

/// What the steering circuit must do to hold the steering moment (model §6.4).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SteeringDemand {
    /// Required pressure `p_req`, Pa.
    pub pressure: f64,
    /// True when the cylinders hold the fold in the turn direction (`M_J` has the turn's sign).
    pub turn_direction: bool,
    /// Net cylinder force on the front unit at `p_req`, front axes, N.
    pub cylinder_force: [f64; 2],
    /// Capacity in the turn direction at `p_max` (paper M1 for a left turn), N m.
    pub capacity_turn: f64,
    /// Capacity in the counter direction at `p_max`, N m.
    pub capacity_counter: f64,
    /// Cylinder geometry at the solved articulation.
    pub geometry: CylinderGeometry,
}

/// Pressure needed for the steering moment `m_j` (canonical left turn, `+` = counter-clockwise on
/// the front unit) at articulation `beta`. `inner`/`outer` are the cylinders on each side.
pub fn demand(
    s: &SteeringParams,
    inner: &Cylinder,
    outer: &Cylinder,
    beta: f64,
    m_j: f64,
) -> SteeringDemand {
    let g = geometry(s, beta);
    let (c_turn, c_counter) = capacities_per_pa(&g, inner, outer);
    let turn_direction = m_j >= 0.0;
    let pressure = m_j.abs() / if turn_direction { c_turn } else { c_counter };
    let [ui, uo] = g.directions;
    // Tension pulls the front anchor along +u, compression pushes it along −u.
    let (fi, fo) = if turn_direction {
        (pressure * annulus(inner), -pressure * piston(outer))
    } else {
        (-pressure * piston(inner), pressure * annulus(outer))
    };
    SteeringDemand {
        pressure,
        turn_direction,
        cylinder_force: [fi * ui[0] + fo * uo[0], fi * ui[1] + fo * uo[1]],
        capacity_turn: c_turn * s.max_pressure,
        capacity_counter: c_counter * s.max_pressure,
        geometry: g,
    }
}

/// [`demand`] at a signed articulation (canonical left turn): at `β < 0` (counter-steer, the
/// joint folded against the turn) the arrangement is the mirror image of the one at `|β|`, so the
/// cylinders swap roles, `M_J` changes sign and lateral components flip. Lengths stay in
/// (left, right) order; `turn_direction` then means "the cylinders hold the fold in the
/// direction of the articulation".
pub fn demand_signed(s: &SteeringParams, beta: f64, m_j: f64) -> SteeringDemand {
    if beta >= 0.0 {
        return demand(s, &s.left, &s.right, beta, m_j);
    }
    let mut d = demand(s, &s.right, &s.left, -beta, -m_j);
    d.cylinder_force[0] = -d.cylinder_force[0];
    let g = &mut d.geometry;
    g.lengths.swap(0, 1);
    g.directions.swap(0, 1);
    for u in &mut g.directions {
        u[0] = -u[0];
    }
    d
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::presets;

    /// H12: the capacity table of model §7.3, to 1 N m, and lengths/arms to 1e-4 m.
    #[test]
    fn h12_capacity_table_reproduces() {
        let s = presets::bv206_class().steering;
        let rows = [
            (0.0, 0.7000, 0.7000, 0.2500, 0.2500, 18_453.0, 18_453.0),
            (10.0, 0.6538, 0.7409, 0.2796, 0.2185, 17_972.0, 18_794.0),
            (20.0, 0.6025, 0.7762, 0.3070, 0.1854, 17_354.0, 18_992.0),
            (35.0, 0.5172, 0.8180, 0.3437, 0.1332, 16_182.0, 19_017.0),
        ];
        for (b, ll, lr, h1, h2, m1, mc) in rows {
            let d = demand(&s, &s.left, &s.right, f64::to_radians(b), 1000.0);
            let g = d.geometry;
            assert!(
                (g.lengths[0] - ll).abs() < 1e-4 && (g.lengths[1] - lr).abs() < 1e-4,
                "{b}"
            );
            assert!(
                (g.h1 - h1).abs() < 1e-4 && (g.h2 - h2).abs() < 1e-4,
                "{b}: {g:?}"
            );
            assert!(
                (d.capacity_turn - m1).abs() <= 1.0,
                "{b}: {}",
                d.capacity_turn
            );
            assert!(
                (d.capacity_counter - mc).abs() <= 1.0,
                "{b}: {}",
                d.capacity_counter
            );
        }
    }

    /// H12: at p = p_req the cylinder moment about the joint reproduces |M_J|, both directions.
    #[test]
    fn h12_required_pressure_reproduces_moment() {
        let s = presets::bv206_class().steering;
        for m_j in [3249.4, -1271.0] {
            let beta = 20f64.to_radians();
            let d = demand(&s, &s.left, &s.right, beta, m_j);
            // Moment of the two cylinder forces at their front anchors.
            let g = d.geometry;
            let pf = [
                [-s.anchor_lateral, s.anchor_front],
                [s.anchor_lateral, s.anchor_front],
            ];
            let (fi, fo) = if d.turn_direction {
                (
                    d.pressure * annulus(&s.left),
                    -d.pressure * piston(&s.right),
                )
            } else {
                (
                    -d.pressure * piston(&s.left),
                    d.pressure * annulus(&s.right),
                )
            };
            let mut m = 0.0;
            for (k, f) in [fi, fo].into_iter().enumerate() {
                let u = g.directions[k];
                m += pf[k][0] * f * u[1] - pf[k][1] * f * u[0];
            }
            assert!((m - m_j).abs() < 1e-9 * m_j.abs(), "{m} vs {m_j}");
        }
    }
}
