//! The synthetic terrain of the terrain speed figures, shared by `terrain_bench` and
//! `route_solves`: rolling hills of `N × N` cells of 10 m (slopes from 0 to about 25°) as a
//! GeoTIFF, and a 10 000-sample S-curve route across them.

use serde_json::{Value, json};
use slopesteer::terrain::geotiff_out::{Bands, encode};
use slopesteer::terrain::grid::{Grid, Units};
use slopesteer::wire::terrain_route::{RouteRequest, parse_route_value};

/// Cell size, m.
pub const CELL: f64 = 10.0;

/// The hills DEM of `n × n` cells, encoded as a float32 GeoTIFF.
pub fn hills_geotiff(n: usize) -> Vec<u8> {
    let mut z = Vec::with_capacity(n * n);
    for r in 0..n {
        for c in 0..n {
            let (x, y) = (c as f64 * CELL, r as f64 * CELL);
            z.push(
                (200.0
                    + 60.0 * (x / 700.0).sin() * (y / 900.0).cos()
                    + 25.0 * (x / 230.0 + y / 310.0).sin()) as f32 as f64,
            );
        }
    }
    let grid = Grid {
        rows: n,
        cols: n,
        cell_size: [CELL, CELL],
        origin: [500_000.0, 4_000_000.0],
        crs: Some("EPSG:32616".into()),
        units: Units::Metres,
        elevation: z.iter().map(|v| Some(*v)).collect(),
    };
    let band: Vec<Vec<f32>> = vec![z.iter().map(|v| *v as f32).collect()];
    encode(&grid, Bands::F32(&band), None).expect("encode the DEM")
}

/// The route request (without its DEM) of a gentle S-curve across the `n × n` DEM, sampled
/// about 10 000 times (`physical` + FJH, 3 m/s, 60 m curvature window).
pub fn s_curve_request(n: usize) -> Value {
    let len = (n as f64 - 4.0) * CELL;
    let coords: Vec<[f64; 2]> = (0..=200)
        .map(|k| {
            let t = k as f64 / 200.0;
            let x = 500_000.0 + 2.0 * CELL + t * len;
            let y = 4_000_000.0 - len / 2.0 - 2.0 * CELL + 0.2 * len * (t * 6.0).sin();
            [x, y]
        })
        .collect();
    let spacing = len / 9_999.0 * 1.2;
    json!({
        "vehicle": { "preset": "bv206_class" },
        "soil": { "preset": "dry_sand" },
        "model": { "preset": "physical", "shear_law": "fjh" },
        "route": { "type": "LineString", "coordinates": coords },
        "speed_m_per_s": 3, "sample_spacing_m": spacing, "curvature_window_m": 60
    })
}

/// The S-curve route check over the `n × n` DEM `dem`, parsed as the service parses it.
pub fn s_curve_route(n: usize, dem: Grid) -> RouteRequest {
    parse_route_value(s_curve_request(n), Some(dem), None, 1 << 20).expect("the route request")
}
