//! Terrain for planners (docs/terrain.md): elevation grids and their geometry, on top of the model.
//! Pure and synchronous like `crate::model`.
//!
//! - `grid`: the elevation grid, its georeferencing and metric cell sizes (§2);
//! - `geometry`: Horn slope and aspect per cell, travel azimuth → spec heading (§3);
//! - `geotiff`: GeoTIFF DEMs in (§2); `geotiff_out`: GeoTIFF bands out (§4);
//! - `lattice`: (cell, direction) pairs rounded to the distinct points to solve (§4);
//! - `map`: a map's plan (geometry, lattice, problems) and its layers and summary (§4);
//! - `nav2`: nav2 map_server PGM + YAML maps out (§4);
//! - `path`: route polylines, points by distance, azimuth and signed curvature (§5);
//! - `picture`: the PNG picture of a map (§4); `route`: a route's samples and problems (§5);
//! - `soil_map`: soil per cell from a class raster and its legend (§3).

pub mod geometry;
pub mod geotiff;
pub mod geotiff_out;
pub mod grid;
pub mod lattice;
pub mod map;
pub mod nav2;
pub mod path;
pub mod picture;
pub mod route;
pub mod soil_map;

/// Inputs of the bit-for-bit checks of the terrain's fast paths (`geometry::rem_turn`,
/// `lattice::round_half_away`): zeros of both signs, NaN, both infinities and `±extra`; each
/// of `edges` with both signs and two neighbouring doubles on each side; then `random`
/// xorshift values `(2u − 1) · scale(r)`, `u` uniform in [0, 1) and `r` the generator's state.
#[cfg(test)]
pub(crate) fn edge_values(
    extra: f64,
    edges: &[f64],
    random: usize,
    scale: impl Fn(u64) -> f64,
) -> Vec<f64> {
    let up = |x: f64| f64::from_bits(x.to_bits() + 1);
    let down = |x: f64| f64::from_bits(x.to_bits() - 1);
    let mut xs = vec![
        0.0,
        -0.0,
        f64::NAN,
        f64::INFINITY,
        -f64::INFINITY,
        extra,
        -extra,
    ];
    for &e in edges {
        for x in [e, -e] {
            xs.extend([x, up(x), down(x), up(up(x)), down(down(x))]);
        }
    }
    let mut r = 0x9e37_79b9_7f4a_7c15u64;
    for _ in 0..random {
        r ^= r << 13;
        r ^= r >> 7;
        r ^= r << 17;
        xs.push((2.0 * ((r >> 11) as f64 / (1u64 << 53) as f64) - 1.0) * scale(r));
    }
    xs
}
