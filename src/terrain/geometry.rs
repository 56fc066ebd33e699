//! Geometry per cell (terrain §3): Horn's 3×3 slope and aspect, as `gdaldem slope` and
//! `gdaldem aspect` compute them, and the spec heading of a travel azimuth.

use super::grid::Grid;

/// Slope and aspect of one cell.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SlopeAspect {
    /// Slope α, rad.
    pub slope: f64,
    /// Aspect: the downhill azimuth, rad clockwise from grid north, in [0, 2π) (GDAL's
    /// convention). Meaningless on flat cells (see [`FLAT_SLOPE`]).
    pub aspect: f64,
    /// Rise toward east and toward north, m/m (`g_E`, `g_N`).
    pub gradient: [f64; 2],
}

/// Below this slope a cell is flat: heading 0 (terrain §3), rad (0.01°).
pub const FLAT_SLOPE: f64 = 0.01 * std::f64::consts::PI / 180.0;

/// `x.rem_euclid(2π)`, bit for bit, without its `fmod` where `|x| < 4π` (every heading and
/// aspect of a map: a map asks 16 M of them, and the software `fmod` was a tenth of a
/// cached map's lattice). In that range `fmod(x, 2π)` is `x` or `x ∓ 2π`, and the
/// subtraction is exact (Sterbenz's lemma: `2π ≤ |x| < 4π` is within a factor 2 of `2π`);
/// the sign of a zero is kept as `fmod` keeps it.
pub fn rem_turn(x: f64) -> f64 {
    use std::f64::consts::TAU;
    let a = x.abs();
    let r = if a < TAU {
        x
    } else if a < 2.0 * TAU {
        // fmod's result takes the sign of x: −(|x| − 2π) for negative x (−0 at x = −2π).
        if x > 0.0 { x - TAU } else { -(a - TAU) }
    } else {
        return x.rem_euclid(TAU);
    };
    if r < 0.0 { r + TAU } else { r }
}

/// Slope and aspect from the rise toward east and north, m/m.
pub fn slope_aspect(g_e: f64, g_n: f64) -> SlopeAspect {
    let slope = g_e.hypot(g_n).atan();
    let aspect = rem_turn((-g_e).atan2(-g_n));
    SlopeAspect {
        slope,
        aspect,
        gradient: [g_e, g_n],
    }
}

/// Horn's method over the 3×3 window around `(row, col)` (terrain §3):
/// `g_E = ((c + 2f + i) − (a + 2d + g)) / (8 dx)`, `g_N = ((a + 2b + c) − (g + 2h + i)) / (8 dy)`
/// with the window `a b c / d e f / g h i`, north row first. `None` on the grid's edge and
/// where the window touches no data (`unknown`).
pub fn horn(grid: &Grid, row: usize, col: usize) -> Option<SlopeAspect> {
    if row == 0 || col == 0 || row + 1 >= grid.rows || col + 1 >= grid.cols {
        return None;
    }
    let z = |dr: usize, dc: usize| grid.at(row + dr - 1, col + dc - 1);
    let [a, b, c] = [z(0, 0)?, z(0, 1)?, z(0, 2)?];
    let [d, f] = [z(1, 0)?, z(1, 2)?];
    let [g, h, i] = [z(2, 0)?, z(2, 1)?, z(2, 2)?];
    // The centre takes no part in Horn's gradient, but a centre without data has no slope.
    z(1, 1)?;
    let [dx, dy] = grid.metric_cell_size(row);
    let g_e = ((c + 2.0 * f + i) - (a + 2.0 * d + g)) / (8.0 * dx);
    let g_n = ((a + 2.0 * b + c) - (g + 2.0 * h + i)) / (8.0 * dy);
    Some(slope_aspect(g_e, g_n))
}

/// Elevation and slope at a point of the grid (a route sample, terrain §5).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PointSample {
    /// Elevation, m: bilinear between the four surrounding cell centres.
    pub elevation: f64,
    /// Slope and aspect from the bilinear Horn gradients of those four cells.
    pub slope: SlopeAspect,
}

/// The elevation and slope at CRS point `[x, y]`: bilinear over the four cell centres around
/// it, elevation from their values and the gradient from their Horn gradients. `None` outside
/// the centres' hull of the interior cells, or where any of the four has no data or no slope.
pub fn sample_at(grid: &Grid, p: [f64; 2]) -> Option<PointSample> {
    // Fractional (row, col) of the point, cell centres at integers.
    let fc = (p[0] - grid.origin[0]) / grid.cell_size[0] - 0.5;
    let fr = (grid.origin[1] - p[1]) / grid.cell_size[1] - 0.5;
    if !(fc.is_finite() && fr.is_finite()) || fc < 0.0 || fr < 0.0 {
        return None;
    }
    let (r0, c0) = (fr.floor() as usize, fc.floor() as usize);
    // A point exactly on the last centre uses the cell before it.
    let r0 = r0.min(grid.rows.saturating_sub(2));
    let c0 = c0.min(grid.cols.saturating_sub(2));
    let (tr, tc) = (fr - r0 as f64, fc - c0 as f64);
    if tr > 1.0 || tc > 1.0 {
        return None;
    }
    let mut z = 0.0;
    let mut g = [0.0; 2];
    for (dr, dc, w) in [
        (0, 0, (1.0 - tr) * (1.0 - tc)),
        (0, 1, (1.0 - tr) * tc),
        (1, 0, tr * (1.0 - tc)),
        (1, 1, tr * tc),
    ] {
        let (r, c) = (r0 + dr, c0 + dc);
        let h = horn(grid, r, c)?;
        z += w * grid.at(r, c)?;
        g[0] += w * h.gradient[0];
        g[1] += w * h.gradient[1];
    }
    Some(PointSample {
        elevation: z,
        slope: slope_aspect(g[0], g[1]),
    })
}

/// Which way a turn bends (the spec's mirror rule, §2.6).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Side {
    /// Straight travel or a left turn.
    Left,
    /// A right turn.
    Right,
}

/// The spec heading θ (rad, counter-clockwise from up-slope, in [0, 2π)) of travel along
/// azimuth `a` (rad clockwise from grid north) on a cell: with the uphill azimuth
/// `U = aspect + π`, `θ = (U − A) mod 2π` for straight travel and left turns and
/// `θ = (A − U) mod 2π` for right turns; 0 on flat cells (terrain §3).
pub fn heading(cell: &SlopeAspect, azimuth: f64, side: Side) -> f64 {
    if cell.slope < FLAT_SLOPE {
        return 0.0;
    }
    let uphill = cell.aspect + std::f64::consts::PI;
    let theta = match side {
        Side::Left => uphill - azimuth,
        Side::Right => azimuth - uphill,
    };
    // rem_euclid can return 2π itself for a tiny negative input; fold it to 0.
    let t = rem_turn(theta);
    if t >= std::f64::consts::TAU { 0.0 } else { t }
}

#[cfg(test)]
mod tests {
    use super::super::grid::Units;
    use super::*;
    use std::f64::consts::{PI, TAU};

    /// `rem_turn` is `rem_euclid(2π)` bit for bit: edges of its ranges and their neighbours,
    /// zeros of both signs, NaN and infinities, and 200 000 values spread over ±5π.
    #[test]
    fn rem_turn_is_rem_euclid_bit_for_bit() {
        let xs =
            super::super::edge_values(1e-300, &[PI, TAU, 2.0 * TAU, 3.0 * TAU], 200_000, |_| {
                5.0 * PI
            });
        let mut checked = 0;
        for x in xs {
            let (got, want) = (rem_turn(x), x.rem_euclid(TAU));
            assert!(
                got.to_bits() == want.to_bits() || (got.is_nan() && want.is_nan()),
                "{x:e}: {got:e} against {want:e}"
            );
            checked += 1;
        }
        assert!(checked > 200_000);
    }

    /// A `rows × cols` grid of the plane `z = z0 + s_e x + s_n y` (x east, y north, metres).
    fn plane(rows: usize, cols: usize, cell: [f64; 2], s_e: f64, s_n: f64) -> Grid {
        let mut z = Vec::new();
        for r in 0..rows {
            for c in 0..cols {
                let x = (c as f64 + 0.5) * cell[0];
                let y = -(r as f64 + 0.5) * cell[1];
                z.push(Some(250.0 + s_e * x + s_n * y));
            }
        }
        Grid {
            rows,
            cols,
            cell_size: cell,
            origin: [500_000.0, 4_000_000.0],
            crs: Some("EPSG:32616".into()),
            units: Units::Metres,
            elevation: z,
        }
        .checked("dem")
        .unwrap()
    }

    /// terrain §6: a tilted plane of any aspect gives every interior cell the plane's slope
    /// and aspect to 1e-9°.
    #[test]
    fn tilted_planes_of_every_aspect() {
        for k in 0..24 {
            let down = k as f64 * TAU / 24.0; // downhill azimuth
            let tan_slope = 0.05 + 0.03 * k as f64;
            // Rise toward east and north: opposite to the downhill direction.
            let (s_e, s_n) = (-tan_slope * down.sin(), -tan_slope * down.cos());
            let g = plane(7, 9, [10.0, 12.5], s_e, s_n);
            for r in 0..7 {
                for c in 0..9 {
                    let h = horn(&g, r, c);
                    if r == 0 || c == 0 || r == 6 || c == 8 {
                        assert!(h.is_none(), "edge cell ({r}, {c}) has no slope");
                        continue;
                    }
                    let h = h.unwrap();
                    let want_slope = tan_slope.atan();
                    assert!((h.slope - want_slope).to_degrees().abs() < 1e-9, "k {k}");
                    let da = (h.aspect - down + PI).rem_euclid(TAU) - PI;
                    assert!(
                        da.to_degrees().abs() < 1e-9,
                        "k {k}: {} vs {}",
                        h.aspect,
                        down
                    );
                }
            }
        }
    }

    /// On a tilted plane, a point anywhere between interior cell centres has the plane's
    /// elevation, slope and aspect; off the interior, or next to no data, it has none.
    #[test]
    fn point_samples_on_a_plane() {
        let (s_e, s_n) = (0.12, -0.07);
        let mut g = plane(8, 10, [10.0, 10.0], s_e, s_n);
        let want_slope = s_e.hypot(s_n).atan();
        let z = |x: f64, y: f64| 250.0 + s_e * (x - 500_000.0) + s_n * (y - 4_000_000.0);
        for (x, y) in [
            (500_021.0, 3_999_977.0),
            (500_043.3, 3_999_951.9),
            (500_015.0, 3_999_945.0),
        ] {
            let p = sample_at(&g, [x, y]).expect("interior");
            assert!((p.elevation - z(x, y)).abs() < 1e-9, "{x}, {y}");
            assert!((p.slope.slope - want_slope).abs() < 1e-12);
        }
        // Edge cells have no slope, so the band between the first and second centres has none.
        assert!(sample_at(&g, [500_009.0, 3_999_950.0]).is_none());
        assert!(
            sample_at(&g, [499_990.0, 3_999_950.0]).is_none(),
            "west of the grid"
        );
        assert!(
            sample_at(&g, [500_050.0, 4_000_010.0]).is_none(),
            "north of the grid"
        );
        // No data at (3, 4) removes the samples that need it.
        g.elevation[3 * 10 + 4] = None;
        assert!(sample_at(&g, [500_042.0, 3_999_962.0]).is_none());
        assert!(sample_at(&g, [500_072.0, 3_999_942.0]).is_some());
    }

    #[test]
    fn gdal_aspect_convention() {
        // Rising toward east: downhill is west, aspect 270°.
        let a = slope_aspect(0.1, 0.0);
        assert!((a.aspect.to_degrees() - 270.0).abs() < 1e-12);
        // Rising toward north: downhill is south, 180°.
        assert!((slope_aspect(0.0, 0.1).aspect.to_degrees() - 180.0).abs() < 1e-12);
        // Rising toward south: downhill is north, 0°.
        assert!(slope_aspect(0.0, -0.1).aspect.to_degrees().abs() < 1e-12);
        // Rising toward west: downhill east, 90°.
        assert!((slope_aspect(-0.1, 0.0).aspect.to_degrees() - 90.0).abs() < 1e-12);
    }

    #[test]
    fn no_data_in_the_window_makes_the_cell_unknown() {
        let mut g = plane(5, 5, [10.0, 10.0], 0.1, 0.0);
        g.elevation[6] = None; // (1, 1) of a 5-column grid
        // Every cell whose window holds (1, 1) is unknown; (3, 3) is not.
        for (r, c) in [(1, 1), (1, 2), (2, 1), (2, 2)] {
            assert!(horn(&g, r, c).is_none(), "({r}, {c})");
        }
        assert!(horn(&g, 3, 3).is_some());
    }

    #[test]
    fn headings_from_azimuths() {
        // Downhill to the south (aspect 180°): uphill is north.
        let cell = slope_aspect(0.0, 0.2);
        let deg = |a: f64| a.to_radians();
        let h = |a: f64, side| heading(&cell, deg(a), side).to_degrees();
        assert!(h(0.0, Side::Left).abs() < 1e-9, "straight uphill is θ = 0");
        assert!((h(180.0, Side::Left) - 180.0).abs() < 1e-9, "downhill");
        // Travelling west (azimuth 270°) with uphill north: uphill is on the right, so the
        // vehicle faces 90° counter-clockwise from up-slope.
        assert!((h(270.0, Side::Left) - 90.0).abs() < 1e-9);
        assert!((h(90.0, Side::Left) - 270.0).abs() < 1e-9);
        // Right turns mirror.
        assert!((h(270.0, Side::Right) - 270.0).abs() < 1e-9);
        // Flat cells: 0.
        let flat = slope_aspect(1e-6, 0.0);
        assert_eq!(heading(&flat, deg(123.0), Side::Left), 0.0);
        // Always in [0, 360).
        for a in 0..720 {
            let t = heading(&cell, deg(a as f64 * 0.5), Side::Left);
            assert!((0.0..TAU).contains(&t), "{t}");
        }
    }
}
