//! Route geometry (terrain §5): a polyline in the DEM's CRS, its points by distance along
//! it, and at each sample the travel azimuth and signed curvature from the three points
//! `P(s − W/2)`, `P(s)`, `P(s + W/2)` (distances clamped to the route's ends), so that a coarse
//! polygon that follows a circle gives the circle's radius and tangent.

use thiserror::Error;

/// Why a route cannot be used.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum PathError {
    /// Fewer than two coordinates.
    #[error("route.coordinates: at least 2 points are needed, got {0}")]
    TooShort(usize),
    /// A coordinate that is not a finite number.
    #[error("route.coordinates[{0}]: must be finite numbers")]
    NotFinite(usize),
    /// All points coincide: the route has no length.
    #[error("route.coordinates: the route has no length")]
    NoLength,
}

/// A polyline with its cumulative lengths (metres, in a projected CRS).
#[derive(Debug, Clone, PartialEq)]
pub struct Polyline {
    points: Vec<[f64; 2]>,
    /// Distance along the route at each point, m.
    at: Vec<f64>,
}

impl Polyline {
    /// Checks and measures the points (repeated points are dropped).
    pub fn new(points: &[[f64; 2]]) -> Result<Polyline, PathError> {
        if points.len() < 2 {
            return Err(PathError::TooShort(points.len()));
        }
        if let Some(k) = points
            .iter()
            .position(|p| !(p[0].is_finite() && p[1].is_finite()))
        {
            return Err(PathError::NotFinite(k));
        }
        let mut kept: Vec<[f64; 2]> = vec![points[0]];
        let mut at = vec![0.0];
        for p in &points[1..] {
            let q = kept[kept.len() - 1];
            let d = (p[0] - q[0]).hypot(p[1] - q[1]);
            if d > 0.0 {
                at.push(at[at.len() - 1] + d);
                kept.push(*p);
            }
        }
        if kept.len() < 2 {
            return Err(PathError::NoLength);
        }
        Ok(Polyline { points: kept, at })
    }

    /// Length, m.
    pub fn length(&self) -> f64 {
        self.at[self.at.len() - 1]
    }

    /// The point at distance `d` along the route (clamped to its ends).
    pub fn point_at(&self, d: f64) -> [f64; 2] {
        let d = d.clamp(0.0, self.length());
        // The segment holding d: the last point at or before it.
        let k = match self.at.binary_search_by(|x| x.total_cmp(&d)) {
            Ok(k) => return self.points[k],
            Err(k) => k - 1,
        };
        let t = (d - self.at[k]) / (self.at[k + 1] - self.at[k]);
        let (a, b) = (self.points[k], self.points[k + 1]);
        [a[0] + t * (b[0] - a[0]), a[1] + t * (b[1] - a[1])]
    }

    /// Sample distances every `spacing` m from 0, the last one at the route's end.
    pub fn sample_distances(&self, spacing: f64) -> Vec<f64> {
        let len = self.length();
        let n = (len / spacing).ceil() as usize;
        let mut out: Vec<f64> = (0..n).map(|k| k as f64 * spacing).collect();
        out.push(len);
        out
    }

    /// Travel azimuth at distance `s` (rad clockwise from grid north, in [0, 2π)) and signed
    /// curvature (1/m, left turn > 0) from the points `window` m apart around `s`.
    pub fn azimuth_and_curvature(&self, s: f64, window: f64) -> (f64, f64) {
        let p0 = self.point_at(s - window / 2.0);
        let p1 = self.point_at(s);
        let p2 = self.point_at(s + window / 2.0);
        let (dx, dy) = (p2[0] - p0[0], p2[1] - p0[1]);
        let azimuth = dx.atan2(dy).rem_euclid(std::f64::consts::TAU);
        (azimuth, signed_curvature(p0, p1, p2))
    }
}

/// Signed curvature of the circle through three points, 1/m: `κ = 4 · area / (a b c)`,
/// positive when the points turn left (counter-clockwise seen from above, x east, y north);
/// 0 when two points coincide or all three are collinear.
pub fn signed_curvature(p0: [f64; 2], p1: [f64; 2], p2: [f64; 2]) -> f64 {
    let a = (p1[0] - p0[0]).hypot(p1[1] - p0[1]);
    let b = (p2[0] - p1[0]).hypot(p2[1] - p1[1]);
    let c = (p2[0] - p0[0]).hypot(p2[1] - p0[1]);
    let cross = (p1[0] - p0[0]) * (p2[1] - p0[1]) - (p1[1] - p0[1]) * (p2[0] - p0[0]);
    let denom = a * b * c;
    if denom == 0.0 {
        return 0.0;
    }
    // cross = 2 · signed area.
    2.0 * cross / denom
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::f64::consts::{PI, TAU};

    #[test]
    fn bad_routes_name_the_coordinate() {
        assert_eq!(Polyline::new(&[[0.0, 0.0]]), Err(PathError::TooShort(1)));
        let e = Polyline::new(&[[0.0, 0.0], [1.0, f64::NAN]]).unwrap_err();
        assert_eq!(
            e.to_string(),
            "route.coordinates[1]: must be finite numbers"
        );
        assert_eq!(
            Polyline::new(&[[3.0, 4.0], [3.0, 4.0]]),
            Err(PathError::NoLength)
        );
    }

    #[test]
    fn points_by_distance() {
        let p = Polyline::new(&[[0.0, 0.0], [3.0, 4.0], [3.0, 4.0], [3.0, 10.0]]).unwrap();
        assert_eq!(p.length(), 11.0);
        assert_eq!(p.point_at(-1.0), [0.0, 0.0]);
        assert_eq!(p.point_at(5.0), [3.0, 4.0]);
        let q = p.point_at(2.5);
        assert!((q[0] - 1.5).abs() < 1e-12 && (q[1] - 2.0).abs() < 1e-12);
        assert_eq!(p.point_at(8.0), [3.0, 7.0]);
        assert_eq!(p.point_at(99.0), [3.0, 10.0]);
        assert_eq!(p.sample_distances(4.0), vec![0.0, 4.0, 8.0, 11.0]);
        assert_eq!(p.sample_distances(5.5), vec![0.0, 5.5, 11.0]);
    }

    /// terrain §6: a straight line has zero curvature and its own azimuth everywhere.
    #[test]
    fn straight_line() {
        let p = Polyline::new(&[[0.0, 0.0], [100.0, 100.0], [300.0, 300.0]]).unwrap();
        for s in p.sample_distances(10.0) {
            let (az, k) = p.azimuth_and_curvature(s, 30.0);
            assert!((az - PI / 4.0).abs() < 1e-12, "{az}");
            assert!(k.abs() < 1e-12, "{k}");
        }
    }

    /// terrain §6: a circle of radius R, given as a polygon, gives κ = 1/R (±1 %) with the
    /// sign of the turn, and the tangent as the azimuth, when the polygon is fine enough: its
    /// chords lie inside the circle, so the three points are off it. Measured here (R = 40 m,
    /// window 30 m): 1.75 m chords within 1 %, 3.5 m within 1.5 %, 7 m within 3 %.
    #[test]
    fn circle_as_a_polygon() {
        let r = 40.0;
        for (vertices, tolerance) in [(144, 0.01), (72, 0.015), (36, 0.03)] {
            for (sign, turn) in [(1.0, "left"), (-1.0, "right")] {
                circle_case(r, vertices, tolerance, sign, turn);
            }
        }
    }

    fn circle_case(r: f64, vertices: usize, tolerance: f64, sign: f64, turn: &str) {
        {
            // Counter-clockwise for a left turn.
            let pts: Vec<[f64; 2]> = (0..=vertices)
                .map(|k| {
                    let t = sign * k as f64 * TAU / vertices as f64;
                    [r * t.cos(), r * t.sin()]
                })
                .collect();
            let p = Polyline::new(&pts).unwrap();
            let w = 30.0;
            for s in p.sample_distances(5.0) {
                if s < w || s > p.length() - w {
                    continue; // the window is clamped at the ends
                }
                let (az, k) = p.azimuth_and_curvature(s, w);
                assert!(
                    (k * r - sign).abs() < tolerance,
                    "{turn}, {vertices} vertices: κ R = {}",
                    k * r
                );
                // The tangent at P(s): perpendicular to the radius, in the direction of travel.
                let q = p.point_at(s);
                let tangent = [-sign * q[1], sign * q[0]];
                let want = tangent[0].atan2(tangent[1]).rem_euclid(TAU);
                let d = (az - want + PI).rem_euclid(TAU) - PI;
                assert!(d.abs() < 0.02, "{turn}: azimuth off by {d}");
            }
        }
    }
}
