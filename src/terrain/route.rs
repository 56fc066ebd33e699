//! The route check's pure part (terrain §5): the samples along a route over a DEM, and at
//! each the problem to solve in curvature mode.

use crate::model::{Problem, Steer, Turn};

use super::geometry::{PointSample, Side, heading, sample_at};
use super::grid::{Grid, Units};
use super::path::{PathError, Polyline};
use super::soil_map::SoilMap;

/// The row-major index of the cell holding `p` (CRS units), if any.
fn cell_of(grid: &Grid, p: [f64; 2]) -> Option<usize> {
    let col = ((p[0] - grid.origin[0]) / grid.cell_size[0]).floor();
    let row = ((grid.origin[1] - p[1]) / grid.cell_size[1]).floor();
    let inside = (0.0..grid.cols as f64).contains(&col) && (0.0..grid.rows as f64).contains(&row);
    inside.then(|| row as usize * grid.cols + col as usize)
}

/// True when some part of the polyline `route` (CRS units) lies on `grid`'s extent: the
/// segments clipped to the extent's rectangle (Liang–Barsky), so a route whose vertices all lie
/// outside but which crosses the DEM counts.
pub fn meets_extent(grid: &Grid, route: &[[f64; 2]]) -> bool {
    let [x0, x1, y0, y1] = grid.extent();
    let inside = |p: &[f64; 2]| (x0..=x1).contains(&p[0]) && (y0..=y1).contains(&p[1]);
    if route.iter().any(inside) {
        return true;
    }
    route.windows(2).any(|w| {
        let (a, b) = (w[0], w[1]);
        let d = [b[0] - a[0], b[1] - a[1]];
        let (mut t0, mut t1) = (0.0f64, 1.0f64);
        // Each edge: p·t ≤ q for t in the part of the segment inside it.
        for (p, q) in [
            (-d[0], a[0] - x0),
            (d[0], x1 - a[0]),
            (-d[1], a[1] - y0),
            (d[1], y1 - a[1]),
        ] {
            if p == 0.0 {
                if q < 0.0 {
                    return false;
                }
            } else if p < 0.0 {
                t0 = t0.max(q / p);
            } else {
                t1 = t1.min(q / p);
            }
        }
        t0 <= t1
    })
}

/// Below this |κ| a sample is straight travel (terrain §5), 1/m.
pub const STRAIGHT_CURVATURE: f64 = 1e-6;

/// Metres per degree of latitude and of longitude at the equator (terrain §2).
const M_PER_DEG_LAT: f64 = 110_574.0;
const M_PER_DEG_LON: f64 = 111_320.0;

/// Route coordinates in metres: projected CRSs as they are; geographic ones (lon, lat in
/// degrees, the RFC 7946 order) in a local equirectangular frame about the first point, whose
/// scale error over a route of tens of kilometres is far below a DEM cell.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Frame {
    origin: [f64; 2],
    /// Metres per CRS unit along x and y.
    scale: [f64; 2],
}

impl Frame {
    /// The frame for `grid`'s CRS about `first` (CRS units).
    pub fn new(grid: &Grid, first: [f64; 2]) -> Frame {
        match grid.units {
            Units::Metres => Frame {
                origin: first,
                scale: [1.0, 1.0],
            },
            Units::Degrees => Frame {
                origin: first,
                scale: [M_PER_DEG_LON * first[1].to_radians().cos(), M_PER_DEG_LAT],
            },
        }
    }

    /// CRS → metres.
    pub fn to_metres(&self, p: [f64; 2]) -> [f64; 2] {
        [
            (p[0] - self.origin[0]) * self.scale[0],
            (p[1] - self.origin[1]) * self.scale[1],
        ]
    }

    /// Metres → CRS.
    pub fn to_crs(&self, m: [f64; 2]) -> [f64; 2] {
        [
            self.origin[0] + m[0] / self.scale[0],
            self.origin[1] + m[1] / self.scale[1],
        ]
    }
}

/// One sample of the route.
#[derive(Debug, Clone, PartialEq)]
pub struct RouteSample {
    /// Distance along the route, m.
    pub distance: f64,
    /// Position, CRS units.
    pub point: [f64; 2],
    /// Elevation and slope there; `None` off the DEM's interior or next to no data (unknown).
    pub ground: Option<PointSample>,
    /// Travel azimuth, rad clockwise from grid north.
    pub azimuth: f64,
    /// Signed curvature, 1/m (left turn > 0); 0 where `|κ| <` [`STRAIGHT_CURVATURE`].
    pub curvature: f64,
    /// The side of the turn (left for straight travel).
    pub turn: Turn,
    /// The spec heading there, rad; `None` where the ground is unknown.
    pub heading: Option<f64>,
    /// The problem to solve; `None` where the ground is unknown.
    pub problem: Option<Problem>,
}

/// The samples of `route` (CRS coordinates) every `spacing` m, with the travel azimuth and
/// curvature from the points `window` m apart, and `base`'s vehicle, soil, model, speed and
/// acceleration at each sample's slope, heading and curvature.
pub fn samples(
    grid: &Grid,
    soils: Option<&SoilMap>,
    route: &[[f64; 2]],
    spacing: f64,
    window: f64,
    base: &Problem,
) -> Result<Vec<RouteSample>, PathError> {
    // Check the coordinates before the frame reads the first one.
    Polyline::new(route)?;
    let frame = Frame::new(grid, route[0]);
    let metric: Vec<[f64; 2]> = route.iter().map(|p| frame.to_metres(*p)).collect();
    let line = Polyline::new(&metric)?;
    let mut out = Vec::new();
    for s in line.sample_distances(spacing) {
        let point = frame.to_crs(line.point_at(s));
        let (azimuth, k) = line.azimuth_and_curvature(s, window);
        let (curvature, turn) = if k.abs() < STRAIGHT_CURVATURE {
            (0.0, Turn::Left)
        } else if k > 0.0 {
            (k, Turn::Left)
        } else {
            (k, Turn::Right)
        };
        let side = if turn == Turn::Right {
            Side::Right
        } else {
            Side::Left
        };
        let ground = sample_at(grid, point);
        let heading = ground.map(|g| heading(&g.slope, azimuth, side));
        // With a soil map, the soil of the cell the sample lies in (unknown soil: no problem).
        let soil = match soils {
            None => Some(base.terrain.soil),
            Some(m) => cell_of(grid, point)
                .and_then(|i| m.cell_soil[i])
                .map(|k| m.soils[k as usize]),
        };
        let problem = ground.zip(heading).zip(soil).map(|((g, h), soil)| {
            let mut p = *base;
            p.terrain.soil = soil;
            p.terrain.slope = g.slope.slope;
            p.operating_point.heading = h;
            p.operating_point.steer = Steer::Curvature(curvature.abs());
            p.operating_point.turn = turn;
            p
        });
        out.push(RouteSample {
            distance: s,
            point,
            ground,
            azimuth,
            curvature,
            turn,
            heading,
            problem,
        });
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::{ShearLaw, presets};

    fn plane(rows: usize, cols: usize, rise_north: f64) -> Grid {
        let mut elevation = Vec::new();
        for r in 0..rows {
            for _ in 0..cols {
                elevation.push(Some(rise_north * (-(r as f64) * 10.0)));
            }
        }
        Grid {
            rows,
            cols,
            cell_size: [10.0, 10.0],
            origin: [0.0, 10.0 * rows as f64],
            crs: None,
            units: Units::Metres,
            elevation,
        }
    }

    fn base() -> Problem {
        let mut p = presets::reference_problem(0.0, 0.0, 20.0);
        p.model.shear_law = ShearLaw::Fjh;
        p
    }

    #[test]
    fn a_straight_route_on_a_plane_is_straight_uphill_travel() {
        let g = plane(40, 40, 0.1);
        // South to north through the middle: straight uphill.
        let s = samples(
            &g,
            None,
            &[[200.0, 30.0], [200.0, 370.0]],
            5.0,
            30.0,
            &base(),
        )
        .unwrap();
        assert_eq!(s.len(), 69);
        for x in &s {
            assert_eq!(x.curvature, 0.0);
            assert_eq!(x.turn, Turn::Left);
            let p = x.problem.expect("inside the DEM");
            assert_eq!(p.operating_point.steer, Steer::Curvature(0.0));
            assert!((p.terrain.slope - 0.1f64.atan()).abs() < 1e-12);
            assert!(x.heading.unwrap() < 1e-9 || x.heading.unwrap() > std::f64::consts::TAU - 1e-9);
        }
        // Off the DEM: unknown.
        let off = samples(
            &g,
            None,
            &[[200.0, 300.0], [200.0, 900.0]],
            50.0,
            30.0,
            &base(),
        )
        .unwrap();
        assert!(off.first().unwrap().problem.is_some());
        assert!(off.last().unwrap().problem.is_none());
    }

    #[test]
    fn a_circle_gives_its_curvature_and_side() {
        let g = plane(60, 60, 0.05);
        let (cx, cy, r) = (300.0, 300.0, 150.0);
        // Counter-clockwise (a left turn), vertices every 0.5° (chords of 1.3 m, a 23rd of
        // the window: the three-point curvature of a polygon is the circle's to 1 % only with
        // chords that short, terrain §5).
        let pts: Vec<[f64; 2]> = (0..=360)
            .map(|k| {
                let a = (0.5 * k as f64).to_radians();
                [cx + r * a.cos(), cy + r * a.sin()]
            })
            .collect();
        let s = samples(&g, None, &pts, 10.0, 30.0, &base()).unwrap();
        // Away from the ends the three-point curvature is the circle's to 1 %.
        for x in s.iter().filter(|x| x.distance > 20.0 && x.distance < 440.0) {
            assert!((x.curvature - 1.0 / r).abs() < 0.01 / r, "{}", x.curvature);
            assert_eq!(x.turn, Turn::Left);
        }
        let back: Vec<[f64; 2]> = pts.iter().rev().cloned().collect();
        let s = samples(&g, None, &back, 10.0, 30.0, &base()).unwrap();
        assert!(
            s.iter()
                .filter(|x| x.distance > 20.0 && x.distance < 440.0)
                .all(|x| { x.turn == Turn::Right && (x.curvature + 1.0 / r).abs() < 0.01 / r })
        );
    }

    #[test]
    fn a_route_meets_the_extent_when_a_vertex_or_a_segment_is_on_it() {
        // 10 × 10 cells of 10 m: x 0…100, y 0…100.
        let g = plane(10, 10, 0.1);
        assert_eq!(g.extent(), [0.0, 100.0, 0.0, 100.0]);
        assert!(meets_extent(&g, &[[10.0, 10.0], [500.0, 10.0]]));
        // Both ends outside, the segment across.
        assert!(meets_extent(&g, &[[-50.0, 50.0], [150.0, 50.0]]));
        assert!(meets_extent(&g, &[[-50.0, 150.0], [150.0, -50.0]]));
        // Outside: beside it, and a diagonal that passes a corner.
        assert!(!meets_extent(&g, &[[140.0, 10.0], [140.0, 90.0]]));
        assert!(!meets_extent(&g, &[[-60.0, 90.0], [10.0, 160.0]]));
        // Longitude and latitude on a projected DEM far from the origin.
        let mut far = plane(10, 10, 0.1);
        far.origin = [500_000.0, 4_100_000.0];
        assert!(!meets_extent(&far, &[[-86.5, 34.7], [-86.49, 34.71]]));
    }

    #[test]
    fn geographic_routes_are_measured_in_metres() {
        let mut g = plane(30, 30, 0.0);
        g.units = Units::Degrees;
        g.cell_size = [0.0001, 0.0001];
        g.origin = [10.0, 46.003];
        // 0.001° of latitude north: 110.574 m.
        let s = samples(
            &g,
            None,
            &[[10.0015, 46.0005], [10.0015, 46.0015]],
            10.0,
            30.0,
            &base(),
        )
        .unwrap();
        let len = s.last().unwrap().distance;
        assert!((len - 110.574).abs() < 1e-6, "{len}");
        assert!(s[0].azimuth.abs() < 1e-9);
    }
}
