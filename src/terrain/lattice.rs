//! The map lattice (terrain.md §4): every (cell, direction) is answered by the solution at its
//! slope rounded to `slope_step` and its heading rounded to `heading_step`, so a map of a
//! million cells needs only the distinct lattice points solved (and the equilibrium cache
//! keeps them for the next map). `exact` solves every cell as it is.

use std::collections::HashMap;

use super::geometry::{Side, SlopeAspect, heading};

/// How (cell, direction) pairs become solves.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Lattice {
    /// Round the slope and the heading to these steps, degrees (the wire's unit, so that a
    /// point sent to `/v1/solve` as it is reported is the same problem, bit for bit).
    Rounded {
        /// Slope step, degrees (default 0.1°).
        slope_step_deg: f64,
        /// Heading step, degrees (default 1°).
        heading_step_deg: f64,
    },
    /// Every pair as it is.
    Exact,
}

impl Lattice {
    /// The default lattice of terrain.md §4: 0.1° of slope, 1° of heading.
    pub fn default_rounded() -> Lattice {
        Lattice::Rounded {
            slope_step_deg: 0.1,
            heading_step_deg: 1.0,
        }
    }
}

/// One point to solve: slope and heading in degrees, as the wire states them, and the soil.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LatticePoint {
    /// Slope α, degrees.
    pub slope_deg: f64,
    /// Spec heading θ in [0, 360), degrees.
    pub heading_deg: f64,
    /// The soil: an index into the soil map's legend (0 with one soil for the whole map).
    pub soil: u8,
}

impl LatticePoint {
    /// Slope, rad, converted as the wire converts `slope_deg`.
    pub fn slope(&self) -> f64 {
        self.slope_deg.to_radians()
    }

    /// Heading, rad, converted as the wire converts `heading_deg`.
    pub fn heading(&self) -> f64 {
        self.heading_deg.rem_euclid(360.0).to_radians()
    }
}

/// The points to solve and, per direction and cell, the index of its point (`None`: unknown).
#[derive(Debug, Clone, PartialEq)]
pub struct LatticeMap {
    /// Distinct points, in first-seen order (row-major over cells, direction by direction).
    pub points: Vec<LatticePoint>,
    /// `index[d][cell]`: the point answering direction `d` at `cell`.
    pub index: Vec<Vec<Option<u32>>>,
}

/// Rounds `x` to a multiple of `step` (ties away from zero). Steps that are the inverse of a
/// whole number (0.1, 0.25, 1) divide instead of multiplying, so that 123 × 0.1° is the
/// double nearest 12.3 and prints as `12.3`.
fn round_to(x: f64, step: f64) -> (i64, f64) {
    let k = (x / step).round() as i64;
    let inv = 1.0 / step;
    let value = if (inv - inv.round()).abs() < 1e-9 {
        k as f64 / inv.round()
    } else {
        k as f64 * step
    };
    (k, value)
}

/// The lattice points seen so far by (slope index, heading index): a table where the lattice
/// is coarse enough (slopes 0–90° × headings 0–360° in at most 4 M entries; a map of a million
/// cells asks 16 M pairs, and hashing each cost more than the rest of the map), else a map.
enum Seen {
    Table { headings: usize, ids: Vec<u32> },
    Map(HashMap<(i64, i64), u32>),
}

impl Seen {
    const EMPTY: u32 = u32::MAX;

    fn new(lattice: Lattice) -> Seen {
        if let Lattice::Rounded {
            slope_step_deg,
            heading_step_deg,
        } = lattice
        {
            let slopes = (90.0 / slope_step_deg).ceil() + 2.0;
            let headings = (360.0 / heading_step_deg).ceil() + 2.0;
            if slopes * headings <= 4.0e6 {
                return Seen::Table {
                    headings: headings as usize,
                    ids: vec![Self::EMPTY; (slopes * headings) as usize],
                };
            }
        }
        Seen::Map(HashMap::new())
    }

    fn get_or_insert(&mut self, ks: i64, kh: i64, new: impl FnOnce() -> u32) -> u32 {
        match self {
            Seen::Table { headings, ids } => {
                let k = ks as usize * *headings + kh as usize;
                if ids[k] == Self::EMPTY {
                    ids[k] = new();
                }
                ids[k]
            }
            Seen::Map(m) => *m.entry((ks, kh)).or_insert_with(new),
        }
    }
}

/// Soils with a lookup table of their own; further soils of a map share hash maps (a table
/// of the default lattice is 1.3 MB).
const SOIL_TABLES: usize = 8;

/// What identifies a lattice point: its soil and its slope and heading indices (rounded
/// lattice) or bits (exact).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
struct Key(u8, i64, i64);

/// The points of one direction in first-seen order, with their keys, and the direction's
/// index into them.
struct DirectionPoints {
    points: Vec<(Key, LatticePoint)>,
    index: Vec<Option<u32>>,
}

/// Builds the lattice of `cells` (slope and aspect per cell, `None` = unknown) for travel along
/// `azimuths` (rad clockwise from grid north) on the given turn side. `soils`, when the map has
/// a soil map, gives each cell's soil (`None`: unknown soil, so the cell is unknown).
///
/// The directions are built in parallel (each with tables of its own) and then merged in
/// direction order, which gives the points in the same first-seen order, and so the same
/// answer, as one pass over the directions in turn.
pub fn build(
    cells: &[Option<SlopeAspect>],
    soils: Option<&[Option<u8>]>,
    azimuths: &[f64],
    side: Side,
    lattice: Lattice,
) -> LatticeMap {
    use rayon::prelude::*;
    // The slope's lattice index and value of each cell (the same in every direction).
    let slopes: Vec<(i64, f64)> = match lattice {
        Lattice::Rounded { slope_step_deg, .. } => cells
            .par_iter()
            .map(|c| c.map_or((0, 0.0), |c| round_to(c.slope.to_degrees(), slope_step_deg)))
            .collect(),
        Lattice::Exact => Vec::new(),
    };
    let per_direction: Vec<DirectionPoints> = azimuths
        .par_iter()
        .map(|&a| one_direction(cells, soils, &slopes, a, side, lattice))
        .collect();
    let mut points = Vec::new();
    let mut global: HashMap<Key, u32> = HashMap::new();
    let maps: Vec<Vec<u32>> = per_direction
        .iter()
        .map(|d| {
            d.points
                .iter()
                .map(|(key, pt)| {
                    *global.entry(*key).or_insert_with(|| {
                        points.push(*pt);
                        (points.len() - 1) as u32
                    })
                })
                .collect()
        })
        .collect();
    let index = per_direction
        .into_par_iter()
        .zip(maps)
        .map(|(d, map)| {
            let mut index = d.index;
            for id in index.iter_mut().flatten() {
                *id = map[*id as usize];
            }
            index
        })
        .collect();
    LatticeMap { points, index }
}

/// The lattice points of one direction, in first-seen order over the cells.
fn one_direction(
    cells: &[Option<SlopeAspect>],
    soils: Option<&[Option<u8>]>,
    slopes: &[(i64, f64)],
    a: f64,
    side: Side,
    lattice: Lattice,
) -> DirectionPoints {
    let mut points = Vec::new();
    let mut seen: Vec<Option<Seen>> = (0..256).map(|_| None).collect();
    let mut tables = 0;
    let mut exact_seen: HashMap<Key, u32> = HashMap::new();
    let index = cells
        .iter()
        .enumerate()
        .map(|(i, c)| {
            let c = c.as_ref()?;
            let soil = match soils {
                None => 0,
                Some(s) => s[i]?,
            };
            let theta = heading(c, a, side);
            let id = match lattice {
                Lattice::Rounded {
                    heading_step_deg, ..
                } => {
                    let (ks, s) = slopes[i];
                    let (mut kh, mut h) = round_to(theta.to_degrees(), heading_step_deg);
                    // 360° is 0°.
                    if h >= 360.0 - 1e-9 {
                        (kh, h) = (0, 0.0);
                    }
                    let seen = seen[soil as usize].get_or_insert_with(|| {
                        tables += 1;
                        if tables <= SOIL_TABLES {
                            Seen::new(lattice)
                        } else {
                            Seen::Map(HashMap::new())
                        }
                    });
                    seen.get_or_insert(ks, kh, || {
                        points.push((
                            Key(soil, ks, kh),
                            LatticePoint {
                                slope_deg: s,
                                heading_deg: h,
                                soil,
                            },
                        ));
                        (points.len() - 1) as u32
                    })
                }
                Lattice::Exact => {
                    let key = Key(soil, c.slope.to_bits() as i64, theta.to_bits() as i64);
                    *exact_seen.entry(key).or_insert_with(|| {
                        points.push((
                            key,
                            LatticePoint {
                                slope_deg: c.slope.to_degrees(),
                                heading_deg: theta.to_degrees(),
                                soil,
                            },
                        ));
                        (points.len() - 1) as u32
                    })
                }
            };
            Some(id)
        })
        .collect();
    DirectionPoints { points, index }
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
        let m = build(&cells, None, &az, Side::Left, Lattice::default_rounded());
        // The first two round to the same slope (10.0°): 2 slopes × 4 headings.
        assert_eq!(m.points.len(), 8);
        for d in 0..4 {
            assert_eq!(m.index[d][0], m.index[d][1], "direction {d}");
            assert_ne!(m.index[d][0], m.index[d][2]);
            assert_eq!(m.index[d][3], None);
        }
        let p = m.points[m.index[0][0].unwrap() as usize];
        assert_eq!(p.slope_deg, 10.0);
        assert_eq!(p.slope(), 10f64.to_radians());
        // Travelling north on a south-facing slope is straight uphill: θ = 0.
        assert_eq!(p.heading_deg, 0.0);
        let east = m.points[m.index[1][0].unwrap() as usize];
        assert_eq!(east.heading_deg, 270.0);
        // Exact: every distinct (slope, heading) is its own point.
        let e = build(&cells, None, &az, Side::Left, Lattice::Exact);
        assert_eq!(e.points.len(), 12);
    }

    /// A lattice too fine for the table keeps its points in a hash map, with the same answer
    /// a table gives (the first cells of `cells_share_their_lattice_points`, at 1e-4° steps).
    #[test]
    fn fine_lattices_use_the_map_and_agree() {
        let c = |tan: f64| Some(slope_aspect(0.0, tan));
        let cells = [c(0.1763), c(0.1763), c(0.2000), None];
        let az = [0.0, std::f64::consts::FRAC_PI_2];
        let fine = Lattice::Rounded {
            slope_step_deg: 1e-4,
            heading_step_deg: 1e-4,
        };
        assert!(matches!(Seen::new(fine), Seen::Map(_)));
        assert!(matches!(
            Seen::new(Lattice::default_rounded()),
            Seen::Table { .. }
        ));
        let m = build(&cells, None, &az, Side::Left, fine);
        assert_eq!(m.points.len(), 4);
        for d in 0..2 {
            assert_eq!(m.index[d][0], m.index[d][1]);
            assert_ne!(m.index[d][0], m.index[d][2]);
            assert_eq!(m.index[d][3], None);
        }
        let p = m.points[m.index[0][2].unwrap() as usize];
        assert!((p.slope_deg - 0.2f64.atan().to_degrees()).abs() <= 0.5e-4 + 1e-12);
    }

    /// The parallel build equals one sequential pass over the directions in turn (the order
    /// of first sight, the points and every index), rounded and exact, with soils and unknowns.
    #[test]
    fn parallel_build_is_the_sequential_one() {
        let mut x = 0x9e37_79b9_7f4a_7c15u64;
        let mut next = move || {
            x ^= x << 13;
            x ^= x >> 7;
            x ^= x << 17;
            (x >> 11) as f64 / (1u64 << 53) as f64
        };
        let n = 3000;
        let cells: Vec<Option<SlopeAspect>> = (0..n)
            .map(|_| {
                let r = next();
                (r > 0.05).then(|| slope_aspect(0.4 * (next() - 0.5), 0.4 * (next() - 0.5)))
            })
            .collect();
        let soils: Vec<Option<u8>> = (0..n)
            .map(|_| {
                let r = next();
                (r > 0.05).then_some((r * 11.0) as u8)
            })
            .collect();
        let az: Vec<f64> = (0..16).map(|k| (k as f64 * 22.5).to_radians()).collect();
        for lattice in [Lattice::default_rounded(), Lattice::Exact] {
            for soil_map in [None, Some(soils.as_slice())] {
                let got = build(&cells, soil_map, &az, Side::Right, lattice);
                // The reference: one pass, one table of keys.
                let mut points = Vec::new();
                let mut seen: HashMap<(u8, u64, u64), u32> = HashMap::new();
                let mut index = Vec::new();
                for &a in &az {
                    let mut col = Vec::new();
                    for (i, c) in cells.iter().enumerate() {
                        let (Some(c), Some(soil)) = (c, soil_map.map_or(Some(0), |s| s[i])) else {
                            col.push(None);
                            continue;
                        };
                        let theta = heading(c, a, Side::Right);
                        let pt = match lattice {
                            Lattice::Rounded {
                                slope_step_deg,
                                heading_step_deg,
                            } => {
                                let s = round_to(c.slope.to_degrees(), slope_step_deg).1;
                                let mut h = round_to(theta.to_degrees(), heading_step_deg).1;
                                if h >= 360.0 - 1e-9 {
                                    h = 0.0;
                                }
                                LatticePoint {
                                    slope_deg: s,
                                    heading_deg: h,
                                    soil,
                                }
                            }
                            Lattice::Exact => LatticePoint {
                                slope_deg: c.slope.to_degrees(),
                                heading_deg: theta.to_degrees(),
                                soil,
                            },
                        };
                        let key = (soil, pt.slope_deg.to_bits(), pt.heading_deg.to_bits());
                        let id = *seen.entry(key).or_insert_with(|| {
                            points.push(pt);
                            (points.len() - 1) as u32
                        });
                        col.push(Some(id));
                    }
                    index.push(col);
                }
                assert!(points.len() > 100, "{lattice:?}: {}", points.len());
                assert_eq!(got.points, points, "{lattice:?}");
                assert_eq!(got.index, index, "{lattice:?}");
            }
        }
    }

    #[test]
    fn headings_near_360_fold_to_0() {
        let cells = [Some(slope_aspect(0.0, 0.2))];
        // Travelling at azimuth 0.3° on a south-facing slope: θ = 359.7° → rounds to 360° = 0°.
        let m = build(
            &cells,
            None,
            &[0.3_f64.to_radians()],
            Side::Left,
            Lattice::default_rounded(),
        );
        assert_eq!(m.points[0].heading_deg, 0.0);
    }

    #[test]
    fn cells_of_other_soils_have_points_of_their_own() {
        // Four cells of the same slope: soils 0, 1, 0 and unknown.
        let cells = [Some(slope_aspect(0.0, 0.2)); 4];
        let soils = [Some(0), Some(1), Some(0), None];
        let az = [0.0, 1.0];
        for lattice in [Lattice::default_rounded(), Lattice::Exact] {
            let m = build(&cells, Some(&soils), &az, Side::Left, lattice);
            assert_eq!(m.points.len(), 4, "2 soils × 2 headings");
            for d in 0..2 {
                let i = |c: usize| m.index[d][c];
                assert_eq!(i(0), i(2));
                assert_ne!(i(0), i(1));
                assert_eq!(i(3), None, "unknown soil is an unknown cell");
                assert_eq!(m.points[i(1).unwrap() as usize].soil, 1);
                assert_eq!(m.points[i(0).unwrap() as usize].soil, 0);
            }
        }
    }
}
