//! The map lattice (terrain.md §4): every (cell, direction) is answered by the solution at its
//! slope rounded to `slope_step` and its heading rounded to `heading_step`, so a map of a
//! million cells needs only the distinct lattice points solved (and the equilibrium cache
//! keeps them for the next map). `exact` solves every cell as it is.

use std::collections::HashMap;

use super::geometry::{Side, SlopeAspect, heading};

/// How (cell, direction) pairs become solves.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Lattice {
    /// Round the slope and the heading to these steps, rad.
    Rounded {
        /// Slope step, rad (default 0.1°).
        slope_step: f64,
        /// Heading step, rad (default 1°).
        heading_step: f64,
    },
    /// Every pair as it is.
    Exact,
}

impl Lattice {
    /// The default lattice of terrain.md §4: 0.1° of slope, 1° of heading.
    pub fn default_rounded() -> Lattice {
        Lattice::Rounded {
            slope_step: 0.1_f64.to_radians(),
            heading_step: 1.0_f64.to_radians(),
        }
    }
}

/// One point to solve: slope and heading, rad.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LatticePoint {
    /// Slope α, rad.
    pub slope: f64,
    /// Spec heading θ in [0, 2π), rad.
    pub heading: f64,
}

/// The points to solve and, per direction and cell, the index of its point (`None`: unknown).
#[derive(Debug, Clone, PartialEq)]
pub struct LatticeMap {
    /// Distinct points, in first-seen order (row-major over cells, direction by direction).
    pub points: Vec<LatticePoint>,
    /// `index[d][cell]`: the point answering direction `d` at `cell`.
    pub index: Vec<Vec<Option<u32>>>,
}

/// Rounds `x` to a multiple of `step` (ties away from zero), keeping exact multiples exact.
fn round_to(x: f64, step: f64) -> (i64, f64) {
    let k = (x / step).round() as i64;
    (k, k as f64 * step)
}

/// Builds the lattice of `cells` (slope and aspect per cell, `None` = unknown) for travel along
/// `azimuths` (rad clockwise from grid north) on the given turn side.
pub fn build(
    cells: &[Option<SlopeAspect>],
    azimuths: &[f64],
    side: Side,
    lattice: Lattice,
) -> LatticeMap {
    let mut points = Vec::new();
    let mut seen: HashMap<(i64, i64), u32> = HashMap::new();
    let mut exact_seen: HashMap<(u64, u64), u32> = HashMap::new();
    let tau = std::f64::consts::TAU;
    let index = azimuths
        .iter()
        .map(|&a| {
            cells
                .iter()
                .map(|c| {
                    let c = c.as_ref()?;
                    let theta = heading(c, a, side);
                    let id = match lattice {
                        Lattice::Rounded {
                            slope_step,
                            heading_step,
                        } => {
                            let (ks, s) = round_to(c.slope, slope_step);
                            let (mut kh, mut h) = round_to(theta, heading_step);
                            // 360° is 0°.
                            if h >= tau - 1e-12 {
                                (kh, h) = (0, 0.0);
                            }
                            *seen.entry((ks, kh)).or_insert_with(|| {
                                points.push(LatticePoint {
                                    slope: s,
                                    heading: h,
                                });
                                (points.len() - 1) as u32
                            })
                        }
                        Lattice::Exact => *exact_seen
                            .entry((c.slope.to_bits(), theta.to_bits()))
                            .or_insert_with(|| {
                                points.push(LatticePoint {
                                    slope: c.slope,
                                    heading: theta,
                                });
                                (points.len() - 1) as u32
                            }),
                    };
                    Some(id)
                })
                .collect()
        })
        .collect();
    LatticeMap { points, index }
}

#[cfg(test)]
mod tests {
    use super::super::geometry::slope_aspect;
    use super::*;

    #[test]
    fn cells_share_their_lattice_points() {
        // Three cells of about 10° facing south, one a bit steeper, one unknown.
        let c = |tan: f64| Some(slope_aspect(0.0, tan));
        let cells = [c(0.1763), c(0.1765), c(0.2000), None];
        let az: Vec<f64> = [0.0, 90.0, 180.0, 270.0]
            .iter()
            .map(|d: &f64| d.to_radians())
            .collect();
        let m = build(&cells, &az, Side::Left, Lattice::default_rounded());
        // The first two round to the same slope (10.0°): 2 slopes × 4 headings.
        assert_eq!(m.points.len(), 8);
        for d in 0..4 {
            assert_eq!(m.index[d][0], m.index[d][1], "direction {d}");
            assert_ne!(m.index[d][0], m.index[d][2]);
            assert_eq!(m.index[d][3], None);
        }
        let p = m.points[m.index[0][0].unwrap() as usize];
        assert!(
            (p.slope.to_degrees() - 10.0).abs() < 1e-9,
            "{}",
            p.slope.to_degrees()
        );
        // Travelling north on a south-facing slope is straight uphill: θ = 0.
        assert_eq!(p.heading, 0.0);
        let east = m.points[m.index[1][0].unwrap() as usize];
        assert!((east.heading.to_degrees() - 270.0).abs() < 1e-9);
        // Exact: every distinct (slope, heading) is its own point.
        let e = build(&cells, &az, Side::Left, Lattice::Exact);
        assert_eq!(e.points.len(), 12);
    }

    #[test]
    fn headings_near_360_fold_to_0() {
        let cells = [Some(slope_aspect(0.0, 0.2))];
        // Travelling at azimuth 0.3° on a south-facing slope: θ = 359.7° → rounds to 360° = 0°.
        let m = build(
            &cells,
            &[0.3_f64.to_radians()],
            Side::Left,
            Lattice::default_rounded(),
        );
        assert_eq!(m.points[0].heading, 0.0);
    }
}
