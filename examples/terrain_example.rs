//! Writes the README's example DEM, `examples/terrain/dem.tif`: 120 × 160 cells of 10 m in
//! UTM zone 33N, a valley between two hills with a steep flank, as float32 (deterministic, so
//! the committed file can be checked: `cargo run --example terrain_example` rewrites it).

use slopesteer::terrain::geotiff_out::{Bands, encode};
use slopesteer::terrain::grid::{Grid, Units};

fn main() {
    let (rows, cols) = (120, 160);
    let mut z = Vec::with_capacity(rows * cols);
    for r in 0..rows {
        for c in 0..cols {
            let (x, y) = (c as f64 * 10.0, r as f64 * 10.0);
            let hill = |x0: f64, y0: f64, h: f64, s: f64| {
                h * (-((x - x0).powi(2) + (y - y0).powi(2)) / (2.0 * s * s)).exp()
            };
            let v = 420.0
                + 0.04 * x
                + hill(400.0, 450.0, 180.0, 190.0)
                + hill(1150.0, 700.0, 240.0, 150.0)
                - 30.0 * ((x - 800.0) / 400.0).cos() * (y / 600.0).sin();
            z.push(v as f32);
        }
    }
    let grid = Grid {
        rows,
        cols,
        cell_size: [10.0, 10.0],
        origin: [431_000.0, 5_251_200.0],
        crs: Some("EPSG:32633".into()),
        units: Units::Metres,
        elevation: z.iter().map(|v| Some(*v as f64)).collect(),
    };
    let bytes = encode(&grid, Bands::F32(&[z]), None).expect("encode");
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/examples/terrain/dem.tif");
    std::fs::write(path, &bytes).expect("write the DEM");
    println!("wrote {path} ({} bytes)", bytes.len());
}
