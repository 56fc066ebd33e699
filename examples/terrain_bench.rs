//! Terrain speed figures (a benchmark run, not a test): straight-travel maps in 16 directions
//! (`physical` + `fjh`, default lattice) through the same path as `slopesteer map` (GeoTIFF
//! decode, map, GeoTIFF encode), uncached and then cached, of two DEMs: synthetic rolling hills
//! of `N × N` cells (default 1000) and real mountain terrain (`examples/terrain/tujunga_600.tif`,
//! 600 × 600 cells of 30 m of SRTM, slopes to 64°); and a route of 10 000 samples over the hills.
//!
//! `cargo run --release --example terrain_bench [-- N]`

use std::time::Instant;

#[path = "common/bench_terrain.rs"]
mod bench_terrain;

use serde_json::json;
use slopesteer::config::ServeConfig;
use slopesteer::service::Service;
use slopesteer::wire::terrain_map::{decode_dem, map_geotiff, parse_map_value};

/// The real DEM of the figures.
const MOUNTAIN_DEM: &str = concat!(
    env!("CARGO_MANIFEST_DIR"),
    "/examples/terrain/tujunga_600.tif"
);

/// The straight-travel map of `tiff` in 16 directions, uncached and then cached.
fn map_figures(
    svc: &Service,
    rt: &tokio::runtime::Runtime,
    label: &str,
    tiff: &[u8],
    threads: usize,
) {
    let request = json!({
        "vehicle": { "preset": "bv206_class" },
        "soil": { "preset": "dry_sand" },
        "model": { "preset": "physical", "shear_law": "fjh" },
        "directions": { "count": 16 },
        "motion": { "curvature_per_m": 0 },
        "outputs": ["summary"]
    });
    for pass in ["uncached", "cached"] {
        let t0 = Instant::now();
        let dem = decode_dem(tiff, "dem", 1 << 26).unwrap();
        let t_decode = t0.elapsed();
        let req = parse_map_value(request.clone(), Some(dem), None, 1 << 26).unwrap();
        let answer = rt
            .block_on(svc.terrain_map(req, std::time::Duration::from_secs(3600)))
            .unwrap();
        let t_map = t0.elapsed();
        let out = map_geotiff(&answer, false).unwrap();
        eprintln!(
            "  decode {:?}, to map end {:?}, encode {:?}",
            t_decode,
            t_map - t_decode,
            t0.elapsed() - t_map
        );
        let s = answer.stats;
        println!(
            "map {label}, 16 directions, {pass}: {:.2} s all in (decode + map + encode {} MB); \
             {} lattice points, {} solved, {} cache hits, map {:.0} ms; {threads} solver threads",
            t0.elapsed().as_secs_f64(),
            out.len() / 1_000_000,
            s.lattice_points,
            s.solved,
            s.cache_hits,
            s.ms
        );
    }
}

fn main() {
    let n: usize = std::env::args()
        .nth(1)
        .and_then(|a| a.parse().ok())
        .unwrap_or(1000);
    let tiff = bench_terrain::hills_geotiff(n);
    let config = ServeConfig::default_for_tests();
    let threads = config.solver_threads();
    let svc = Service::new(config);
    let rt = tokio::runtime::Runtime::new().unwrap();
    map_figures(&svc, &rt, &format!("hills {n}×{n}"), &tiff, threads);
    let mountain = std::fs::read(MOUNTAIN_DEM).expect("the mountain DEM");
    // Its own service: the hills' answers must not be its cache.
    let svc_m = Service::new(ServeConfig::default_for_tests());
    map_figures(
        &svc_m,
        &rt,
        "tujunga 600×600 (SRTM, 30 m)",
        &mountain,
        threads,
    );
    // A 10 000-sample route: a gentle S-curve across the DEM.
    for pass in ["uncached", "cached"] {
        let dem = decode_dem(&tiff, "dem", 1 << 26).unwrap();
        let req = bench_terrain::s_curve_route(n, dem);
        let t0 = Instant::now();
        let (_, samples) = rt
            .block_on(svc.route_check(req, std::time::Duration::from_secs(3600)))
            .unwrap();
        let straight = samples.iter().filter(|s| s.sample.curvature == 0.0).count();
        println!(
            "route, {} samples ({straight} straight), {pass}: {:.0} ms",
            samples.len(),
            t0.elapsed().as_secs_f64() * 1e3
        );
    }
}
