//! The map lattice (terrain §4): every (cell, direction) is answered by the solution at its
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
    /// The default lattice of terrain §4: 0.1° of slope, 1° of heading.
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
    let s = Step::new(step);
    let k = s.index(x);
    (k, s.value(k))
}

/// `x.round() as i64` (ties away from zero) without a call and without a branch on the
/// fraction: the baseline x86-64 build has no rounding instruction, so `round` is a libm
/// call, and a map rounds 16 M headings whose fractions are as good as random (a branch on
/// them mispredicts every other time). Below 2^52 the truncation by `as` and the fraction
/// `x − trunc(x)` are exact.
fn round_half_away(x: f64) -> i64 {
    if x.abs() < 4_503_599_627_370_496.0 {
        let t = x as i64;
        let f = x - t as f64;
        t + i64::from(f >= 0.5) - i64::from(f <= -0.5)
    } else {
        x.round() as i64
    }
}

/// One lattice step, its parts that do not depend on the value rounded worked out once.
/// [`round_to`] in two halves: the index (per pair of a map) and the value (per new point).
#[derive(Debug, Clone, Copy)]
struct Step {
    step: f64,
    /// `1 / step` where it is a whole number.
    whole: Option<f64>,
}

impl Step {
    fn new(step: f64) -> Step {
        let inv = 1.0 / step;
        Step {
            step,
            whole: ((inv - inv.round()).abs() < 1e-9).then(|| inv.round()),
        }
    }

    /// The index of the multiple nearest `x`.
    fn index(&self, x: f64) -> i64 {
        round_half_away(x / self.step)
    }

    /// The multiple of index `k`, degrees.
    fn value(&self, k: i64) -> f64 {
        match self.whole {
            Some(w) => k as f64 / w,
            None => k as f64 * self.step,
        }
    }

    /// The least heading index whose value is 360° (within 1e-9°, where the heading folds to
    /// 0°), `None` where no index reaches it: `value` never decreases as `k` grows, so a
    /// bisection over every `i64 ≥ 0` finds it in at most 64 steps.
    fn full_turn(&self) -> Option<i64> {
        let turned = |k: i64| self.value(k) >= 360.0 - 1e-9;
        if !turned(i64::MAX) {
            return None;
        }
        // value(0) = 0 is not a full turn.
        let (mut lo, mut hi) = (0i64, i64::MAX);
        while hi - lo > 1 {
            let mid = lo + (hi - lo) / 2;
            if turned(mid) { hi = mid } else { lo = mid }
        }
        Some(hi)
    }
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
    let heading_step = match lattice {
        Lattice::Rounded {
            heading_step_deg, ..
        } => Some(Step::new(heading_step_deg)),
        Lattice::Exact => None,
    };
    let full_turn = heading_step.and_then(|s| s.full_turn());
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
            let id = match heading_step {
                Some(step) => {
                    let (ks, s) = slopes[i];
                    let mut kh = step.index(theta.to_degrees());
                    // 360° is 0°.
                    if full_turn.is_some_and(|t| kh >= t) {
                        kh = 0;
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
                                heading_deg: step.value(kh),
                                soil,
                            },
                        ));
                        (points.len() - 1) as u32
                    })
                }
                None => {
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

    /// The rounding as it was first written, with libm's `round` and the value worked out
    /// per call: the reference for the split rounding of [`Step`].
    fn plain_round_to(x: f64, step: f64) -> f64 {
        let k = (x / step).round() as i64;
        let inv = 1.0 / step;
        if (inv - inv.round()).abs() < 1e-9 {
            k as f64 / inv.round()
        } else {
            k as f64 * step
        }
    }

    /// `round_half_away` is `round() as i64`: ties of both signs and their neighbours, the
    /// edges of the fast range, zeros, NaN, infinities, and 300 000 values of every scale.
    #[test]
    fn round_half_away_is_rounds_index() {
        let edges = [
            0.5,
            1.5,
            2.5,
            1e6 + 0.5,
            4_503_599_627_370_495.5,
            4_503_599_627_370_496.0,
        ];
        let xs = super::super::edge_values(1e300, &edges, 300_000, |r| {
            [1.0, 10.0, 360.0, 1e6, 1e16][(r % 5) as usize]
        });
        let n = xs.len();
        for x in xs {
            assert_eq!(round_half_away(x), x.round() as i64, "{x:e}");
        }
        assert!(n > 300_000);
    }

    /// The index of a full turn is where the value first reaches 360° (less 1e-9°), for the
    /// default step, whole inverses, other steps up to the wire's 45° and steps so fine that
    /// the index saturates: below it no index folds, at and above it every index does.
    #[test]
    fn full_turn_is_where_the_heading_folds() {
        let mut folded = 0;
        for step in [
            1.0,
            0.1,
            0.25,
            0.2,
            1.0 / 3.0,
            0.7,
            7.0,
            22.5,
            45.0,
            1e-7,
            3e-9,
            1e-300,
        ] {
            let s = Step::new(step);
            let turned = |k: i64| s.value(k) >= 360.0 - 1e-9;
            match s.full_turn() {
                Some(t) => {
                    assert!(turned(t) && !turned(t - 1), "step {step}: {t}");
                    for k in [
                        t - 3,
                        t - 2,
                        t - 1,
                        t,
                        t + 1,
                        t + 2,
                        t / 2,
                        t.saturating_mul(2),
                    ] {
                        assert_eq!(k >= t, turned(k), "step {step}, k {k}");
                    }
                    folded += 1;
                }
                None => assert!(!turned(i64::MAX), "step {step}"),
            }
            // Every index a heading in [0°, 360°) can round to agrees with the plain rule.
            for x in [
                0.0,
                0.4,
                179.5,
                359.4,
                359.5,
                359.6,
                359.999_999_999,
                359.999_999_999_9,
            ] {
                let k = s.index(x);
                let plain = plain_round_to(x, step);
                assert_eq!(s.value(k).to_bits(), plain.to_bits(), "step {step}, {x}");
                assert_eq!(
                    s.full_turn().is_some_and(|t| k >= t),
                    plain >= 360.0 - 1e-9,
                    "step {step}, {x}"
                );
            }
        }
        assert_eq!(folded, 11, "every step but 1e-300 reaches a full turn");
    }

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
                                let s = plain_round_to(c.slope.to_degrees(), slope_step_deg);
                                let mut h = plain_round_to(theta.to_degrees(), heading_step_deg);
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
