//! The map query's pure part (terrain §4): which problems a DEM map asks, and the per-cell,
//! per-direction layers made of their answers. The solving itself (through the equilibrium
//! cache, on the solver pool) belongs to the service.

use crate::model::{GRAVITY, Problem, Solution, Status, Steer, Turn};

use super::geometry::{Side, SlopeAspect, horn};
use super::grid::Grid;
use super::lattice::{self, Lattice, LatticeMap};
use super::soil_map::SoilMap;

/// What a map cell costs (terrain §4), where the turn is feasible.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum CostKind {
    /// `|Σ F_T| / (m g)`: the traction the tracks must develop, per unit weight (default).
    TractionEffort,
    /// `p_req / p_max`: the steering pressure's share of the circuit's maximum.
    SteeringPressureRatio,
    /// Drive power over speed, J/m: the energy to travel one metre.
    EnergyPerMetre,
}

impl CostKind {
    /// The wire name.
    pub fn name(self) -> &'static str {
        match self {
            CostKind::TractionEffort => "traction_effort",
            CostKind::SteeringPressureRatio => "steering_pressure_ratio",
            CostKind::EnergyPerMetre => "energy_j_per_m",
        }
    }
}

/// Everything a map asks before any solve.
#[derive(Debug, Clone, PartialEq)]
pub struct MapPlan {
    /// Slope and aspect per cell, row-major, north row first (`None`: unknown, §3).
    pub cells: Vec<Option<SlopeAspect>>,
    /// Travel azimuths, rad clockwise from grid north.
    pub azimuths: Vec<f64>,
    /// The distinct points and which answers which (cell, direction).
    pub lattice: LatticeMap,
    /// One problem per lattice point: the request's vehicle, soil, model and motion at the
    /// point's slope and heading.
    pub problems: Vec<Problem>,
}

/// The side the map's turn bends to: straight travel uses the left convention (terrain §1).
pub fn side_of(base: &Problem) -> Side {
    let straight = matches!(base.operating_point.steer, Steer::Curvature(k) if k == 0.0);
    if base.operating_point.turn == Turn::Right && !straight {
        Side::Right
    } else {
        Side::Left
    }
}

/// Slope and aspect of every cell, row-major (Horn, §3), on the rayon pool (each cell reads
/// only its 3 × 3 window, so the order of work does not matter).
pub fn geometry(grid: &Grid) -> Vec<Option<SlopeAspect>> {
    use rayon::prelude::*;
    let cols = grid.cols;
    (0..grid.rows * cols)
        .into_par_iter()
        .map(|i| horn(grid, i / cols, i % cols))
        .collect()
}

/// The plan of a map over `grid` for travel along `azimuths` (rad) with `base`'s vehicle,
/// soil, model and motion (its slope and heading are replaced per lattice point, and its soil
/// by the cell's where a soil map is given).
pub fn plan(
    grid: &Grid,
    soils: Option<&SoilMap>,
    base: &Problem,
    azimuths: &[f64],
    lattice_kind: Lattice,
) -> MapPlan {
    let cells = geometry(grid);
    let cell_soil = soils.map(|s| s.cell_soil.as_slice());
    let lattice = lattice::build(&cells, cell_soil, azimuths, side_of(base), lattice_kind);
    let problems = lattice
        .points
        .iter()
        .map(|pt| {
            let mut p = *base;
            p.terrain.slope = pt.slope();
            p.operating_point.heading = pt.heading();
            if let Some(s) = soils {
                p.terrain.soil = s.soils[pt.soil as usize];
            }
            p
        })
        .collect();
    MapPlan {
        cells,
        azimuths: azimuths.to_vec(),
        lattice,
        problems,
    }
}

/// The cost of one answer (`None` where it is not feasible: no cost to travel there).
pub fn cost_of(p: &Problem, s: &Solution, kind: CostKind) -> Option<f64> {
    let v = &s.vehicle;
    cost_from(
        p,
        s.feasible,
        v.total_tractive_force,
        v.hydraulics.map(|h| h.pressure),
        v.drive_power,
        kind,
    )
}

/// The cost from what it is made of: `|ΣF_T|` (N), `p_req` (Pa), the drive power (W).
pub fn cost_from(
    p: &Problem,
    feasible: bool,
    total_tractive_force: Option<f64>,
    steering_pressure: Option<f64>,
    drive_power: Option<f64>,
    kind: CostKind,
) -> Option<f64> {
    if !feasible {
        return None;
    }
    let c = match kind {
        CostKind::TractionEffort => {
            let mg = (p.vehicle.front.mass + p.vehicle.rear.mass) * GRAVITY;
            total_tractive_force?.abs() / mg
        }
        CostKind::SteeringPressureRatio => steering_pressure? / p.vehicle.steering.max_pressure,
        CostKind::EnergyPerMetre => drive_power? / p.operating_point.speed,
    };
    c.is_finite().then_some(c)
}

/// What one lattice point contributes to the layers: its status and, where feasible, cost.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PointAnswer {
    /// The solve's status.
    pub status: Status,
    /// The cost where feasible.
    pub cost: Option<f64>,
}

impl PointAnswer {
    /// From the solve of `p`.
    pub fn of(p: &Problem, s: &Solution, kind: CostKind) -> PointAnswer {
        PointAnswer {
            status: s.status,
            cost: cost_of(p, s, kind),
        }
    }

    /// A cell at or beyond the model's slope range (60°): `slide` without a solve, which is
    /// what the model's own pre-check answers there (`tan α ≥ √3 > μ1` for every valid `μ1`).
    pub const BEYOND_SLOPE_RANGE: PointAnswer = PointAnswer {
        status: Status::Slide,
        cost: None,
    };
}

/// The status code of the GeoTIFF status band (terrain §4); 255 is unknown.
pub fn status_code(s: Option<Status>) -> u8 {
    match s {
        Some(Status::Ok) => 0,
        Some(Status::TipLateral) => 1,
        Some(Status::TipPitch) => 2,
        Some(Status::Slide) => 3,
        Some(Status::SteerAngleLimit) => 4,
        Some(Status::SteerPressure) => 5,
        Some(Status::NoConvergence) => 6,
        None => 255,
    }
}

/// The status code of each lattice point's answer (`answers[k]` for point `k`).
pub fn status_codes(answers: &[PointAnswer]) -> Vec<u8> {
    answers
        .iter()
        .map(|a| status_code(Some(a.status)))
        .collect()
}

/// One direction's layer: status and cost per cell, row-major (`None`: unknown / no cost), as a
/// view of the plan's lattice index and the lattice points' answers. Nothing is stored per
/// (cell, direction) beyond the index the plan already holds: a million-cell map in 16
/// directions would otherwise hold 16 M statuses and costs (288 MB) a second time.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Layer<'a> {
    /// Travel azimuth, degrees clockwise from grid north.
    pub direction_deg: f64,
    index: &'a [Option<u32>],
    answers: &'a [PointAnswer],
}

impl<'a> Layer<'a> {
    /// Cells.
    pub fn len(&self) -> usize {
        self.index.len()
    }

    /// No cells.
    pub fn is_empty(&self) -> bool {
        self.index.is_empty()
    }

    /// The lattice point answering `cell` (its index into the answers), `None` where it is
    /// unknown: for passes over many cells that look each point's value up in a table of
    /// their own ([`status_codes`], a cost per point).
    pub fn point(&self, cell: usize) -> Option<u32> {
        self.index[cell]
    }

    /// Status of `cell`; `None` where it is unknown (no slope, or no soil).
    pub fn status(&self, cell: usize) -> Option<Status> {
        self.index[cell].map(|k| self.answers[k as usize].status)
    }

    /// Cost of `cell` where feasible.
    pub fn cost(&self, cell: usize) -> Option<f64> {
        self.index[cell].and_then(|k| self.answers[k as usize].cost)
    }

    /// Status per cell, row-major.
    pub fn statuses(&self) -> impl Iterator<Item = Option<Status>> + 'a {
        let answers = self.answers;
        self.index
            .iter()
            .map(move |k| k.map(|k| answers[k as usize].status))
    }

    /// Cost per cell, row-major.
    pub fn costs(&self) -> impl Iterator<Item = Option<f64>> + 'a {
        let answers = self.answers;
        self.index
            .iter()
            .map(move |k| k.and_then(|k| answers[k as usize].cost))
    }
}

/// The layers of a plan from the answers of its problems (`answers[i]` for `problems[i]`).
pub fn layers<'a>(plan: &'a MapPlan, answers: &'a [PointAnswer]) -> Vec<Layer<'a>> {
    plan.azimuths
        .iter()
        .zip(&plan.lattice.index)
        .map(|(a, index)| Layer {
            direction_deg: a.to_degrees(),
            index,
            answers,
        })
        .collect()
}

/// What a map found, in numbers (the JSON answer's `summary`).
#[derive(Debug, Clone, PartialEq)]
pub struct Summary {
    /// Cells with a slope and a soil (not unknown).
    pub known_cells: usize,
    /// Known cells passable in at least one direction.
    pub passable_any: usize,
    /// Known cells passable in every direction.
    pub passable_all: usize,
    /// Per direction: feasible (cell) count.
    pub feasible_per_direction: Vec<usize>,
    /// Per status: how many (cell, direction) pairs have it, in [`Status`] order of codes.
    pub status_counts: Vec<(Status, usize)>,
    /// Steepest known slope, degrees.
    pub max_slope_deg: Option<f64>,
    /// Least and greatest cost over feasible (cell, direction) pairs.
    pub cost_range: Option<(f64, f64)>,
}

/// Counts over the layers, in one pass over the (cell, direction) pairs, on the rayon pool in
/// blocks of cells (the counts merge in any order to the same numbers). Each pair reads its
/// lattice point's status code from one small per-point table and adds to counters of its own
/// direction, without a branch on the answer: consecutive pairs are other directions, so no
/// counter waits on the one before, and feasibility (code 0) is as good as random. The cost
/// range is taken over the lattice points, each of which answers at least one pair.
pub fn summary(plan: &MapPlan, layers: &[Layer]) -> Summary {
    use rayon::prelude::*;
    const BLOCK: usize = 4096;
    let n = plan.cells.len();
    let answers = layers.first().map_or(&[][..], |l| l.answers);
    let codes = status_codes(answers);
    let part = |b: usize| {
        let mut p = Counts::new(layers.len());
        for i in b * BLOCK..((b + 1) * BLOCK).min(n) {
            // Known: a slope and (with a soil map) a soil, so every direction has an answer.
            let known = match plan.lattice.index.first() {
                Some(ix) => ix[i].is_some(),
                None => plan.cells[i].is_some(),
            };
            let mut ok = 0;
            for ((l, statuses), feasible) in layers
                .iter()
                .zip(p.statuses.iter_mut())
                .zip(p.feasible_per_direction.iter_mut())
            {
                let Some(k) = l.index[i] else { continue };
                let code = codes[k as usize];
                statuses[usize::from(code & 7)] += 1;
                let f = usize::from(code == 0);
                *feasible += f;
                ok += f;
            }
            if known {
                p.known_cells += 1;
                p.passable_any += usize::from(ok > 0);
                p.passable_all += usize::from(ok == layers.len() && !layers.is_empty());
            }
        }
        p
    };
    let c = (0..n.div_ceil(BLOCK))
        .into_par_iter()
        .map(part)
        .reduce(|| Counts::new(layers.len()), Counts::merge);
    let mut statuses = [0usize; 8];
    for d in &c.statuses {
        for (a, b) in statuses.iter_mut().zip(d) {
            *a += b;
        }
    }
    Summary {
        known_cells: c.known_cells,
        passable_any: c.passable_any,
        passable_all: c.passable_all,
        feasible_per_direction: c.feasible_per_direction,
        status_counts: Status::ALL
            .iter()
            .map(|s| (*s, statuses[status_code(Some(*s)) as usize]))
            .collect(),
        max_slope_deg: plan
            .cells
            .par_iter()
            .flatten()
            .map(|c| c.slope.to_degrees())
            .reduce_with(f64::max),
        cost_range: answers.iter().filter_map(|a| a.cost).fold(None, |r, c| {
            Some(r.map_or((c, c), |(lo, hi): (f64, f64)| (lo.min(c), hi.max(c))))
        }),
    }
}

/// A block's share of a [`Summary`].
struct Counts {
    known_cells: usize,
    passable_any: usize,
    passable_all: usize,
    feasible_per_direction: Vec<usize>,
    /// Per direction, pairs by status code (0–6; 7 unused, so that the code masked to 3 bits
    /// indexes it without a bound check).
    statuses: Vec<[usize; 8]>,
}

impl Counts {
    fn new(directions: usize) -> Counts {
        Counts {
            known_cells: 0,
            passable_any: 0,
            passable_all: 0,
            feasible_per_direction: vec![0; directions],
            statuses: vec![[0; 8]; directions],
        }
    }

    fn merge(mut self, o: Counts) -> Counts {
        self.known_cells += o.known_cells;
        self.passable_any += o.passable_any;
        self.passable_all += o.passable_all;
        for (a, b) in self
            .feasible_per_direction
            .iter_mut()
            .zip(o.feasible_per_direction)
        {
            *a += b;
        }
        for (a, b) in self.statuses.iter_mut().zip(o.statuses) {
            for (x, y) in a.iter_mut().zip(b) {
                *x += y;
            }
        }
        self
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::presets;
    use crate::terrain::grid::Units;

    /// A plane rising `rise` m/m toward azimuth `up` (rad), 6 × 5 cells of 10 m.
    fn plane(rise: f64, up: f64) -> Grid {
        let (rows, cols) = (6, 5);
        let mut elevation = Vec::new();
        for r in 0..rows {
            for c in 0..cols {
                let (x, y) = (10.0 * c as f64, -10.0 * r as f64);
                elevation.push(Some(100.0 + rise * (x * up.sin() + y * up.cos())));
            }
        }
        Grid {
            rows,
            cols,
            cell_size: [10.0, 10.0],
            origin: [0.0, 0.0],
            crs: None,
            units: Units::Metres,
            elevation,
        }
    }

    #[test]
    fn a_tilted_plane_asks_one_point_per_direction() {
        let mut base = presets::reference_problem(0.0, 0.0, 20.0);
        base.model.shear_law = crate::model::ShearLaw::Fjh;
        base.operating_point.steer = Steer::Curvature(0.0);
        let azimuths: Vec<f64> = (0..8).map(|k| (45.0 * k as f64).to_radians()).collect();
        let up = 30f64.to_radians();
        let p = plan(
            &plane(0.2, up),
            None,
            &base,
            &azimuths,
            Lattice::default_rounded(),
        );
        // Interior cells: 4 × 3; every one has the plane's slope, so 8 lattice points.
        assert_eq!(p.cells.iter().flatten().count(), 12);
        assert_eq!(p.problems.len(), 8);
        let slope = 0.2f64.atan().to_degrees();
        for q in &p.problems {
            assert!((q.terrain.slope.to_degrees() - slope).abs() <= 0.05 + 1e-9);
        }
        // Travelling uphill (azimuth 30°, not on the direction grid) is never asked; travel
        // toward azimuth 0 is 30° clockwise of… uphill counter-clockwise: θ = U − A = 30°.
        let north = p.lattice.index[0].iter().flatten().next().unwrap();
        assert_eq!(p.lattice.points[*north as usize].heading_deg, 30.0);
        // Edge cells are unknown in every direction.
        assert!(
            p.lattice
                .index
                .iter()
                .all(|d| d[0].is_none() && d[4].is_none())
        );
    }

    /// The summary counted block by block in parallel is the one pass over every (cell,
    /// direction) pair written out plainly, on a bumpy grid with holes spanning several blocks
    /// and answers of every status, with and without costs.
    #[test]
    fn summary_is_the_plain_count_over_the_pairs() {
        let (rows, cols) = (90, 91);
        let mut g = plane(0.0, 0.0);
        g.rows = rows;
        g.cols = cols;
        g.elevation = (0..rows * cols)
            .map(|i| {
                let (r, c) = ((i / cols) as f64, (i % cols) as f64);
                (i % 97 != 5).then(|| 30.0 * (0.07 * r).sin() * (0.05 * c).cos() + 0.3 * r)
            })
            .collect();
        let mut base = presets::reference_problem(0.0, 0.0, 20.0);
        base.model.shear_law = crate::model::ShearLaw::Fjh;
        base.operating_point.steer = Steer::Curvature(0.0);
        let azimuths: Vec<f64> = (0..16).map(|k| (22.5 * k as f64).to_radians()).collect();
        let p = plan(&g, None, &base, &azimuths, Lattice::default_rounded());
        assert!(p.problems.len() > 100, "{} points", p.problems.len());
        let answers: Vec<PointAnswer> = (0..p.problems.len())
            .map(|k| {
                // Gentle points feasible; the others of scattered statuses (1 in 7 feasible).
                let scatter = (k as u64).wrapping_mul(2_654_435_761) >> 7;
                let status = if p.problems[k].terrain.slope < 4f64.to_radians() {
                    Status::Ok
                } else {
                    Status::ALL[(scatter % 7) as usize]
                };
                PointAnswer {
                    status,
                    cost: (status == Status::Ok && k % 5 != 0).then_some(0.01 * k as f64),
                }
            })
            .collect();
        let layers = layers(&p, &answers);
        let got = summary(&p, &layers);
        let n = p.cells.len();
        let mut counts = [0usize; 7];
        let mut feasible = vec![0usize; layers.len()];
        let mut ok_per_cell = vec![0usize; n];
        let mut range: Option<(f64, f64)> = None;
        for (d, l) in layers.iter().enumerate() {
            for (i, s) in l.statuses().enumerate() {
                let Some(s) = s else { continue };
                counts[status_code(Some(s)) as usize] += 1;
                if s == Status::Ok {
                    feasible[d] += 1;
                    ok_per_cell[i] += 1;
                }
            }
            for c in l.costs().flatten() {
                range = Some(range.map_or((c, c), |(lo, hi)| (lo.min(c), hi.max(c))));
            }
        }
        let known: Vec<usize> = (0..n)
            .filter(|&i| p.lattice.index[0][i].is_some())
            .collect();
        assert!(
            known.len() > 7000 && known.len() < n,
            "{} known",
            known.len()
        );
        assert_eq!(got.known_cells, known.len());
        let any = known.iter().filter(|&&i| ok_per_cell[i] > 0).count();
        let all = known.iter().filter(|&&i| ok_per_cell[i] == 16).count();
        assert!(any > all && all > 0, "any {any}, all {all}");
        let one = known.iter().filter(|&&i| ok_per_cell[i] == 1).count();
        assert!(one > 0 && any < known.len(), "one {one}, any {any}");
        assert_eq!((got.passable_any, got.passable_all), (any, all));
        assert_eq!(got.feasible_per_direction, feasible);
        let want: Vec<(Status, usize)> = Status::ALL
            .iter()
            .map(|s| (*s, counts[status_code(Some(*s)) as usize]))
            .collect();
        assert_eq!(got.status_counts, want);
        assert!(want.iter().all(|(_, c)| *c > 0), "{want:?}");
        assert_eq!(got.cost_range, range);
        let steepest = p.cells.iter().flatten().map(|c| c.slope.to_degrees());
        assert_eq!(got.max_slope_deg, steepest.reduce(f64::max));
    }

    #[test]
    fn codes_and_costs() {
        assert_eq!(status_code(Some(Status::Slide)), 3);
        assert_eq!(status_code(None), 255);
        let p = presets::reference_problem(10.0, 60.0, 20.0);
        let s = crate::model::solve(&p).unwrap();
        let c = cost_of(&p, &s, CostKind::TractionEffort).unwrap();
        let mg = 5500.0 * GRAVITY;
        assert!((c - s.vehicle.total_tractive_force.unwrap().abs() / mg).abs() < 1e-15);
        let e = cost_of(&p, &s, CostKind::EnergyPerMetre).unwrap();
        assert!((e - s.vehicle.drive_power.unwrap() / 2.0).abs() < 1e-9);
        let steep = presets::reference_problem(40.0, 90.0, 20.0);
        let s = crate::model::solve(&steep).unwrap();
        assert!(!s.feasible && cost_of(&steep, &s, CostKind::TractionEffort).is_none());
    }
}
