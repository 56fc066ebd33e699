//! Per-sample solve cost of the route in `terrain_bench` (a benchmark run, not a test): the
//! same DEM and S-curve, each sample's problem solved cold on one thread (time, residual
//! evaluations and status, binned by curvature), then chained as the route check solves them,
//! and both against a solve to a 1000× tighter tolerance.
//!
//! `cargo run --release --example route_solves [-- N_DEM MAX_SAMPLES]`

use std::time::Instant;

#[path = "common/bench_terrain.rs"]
mod bench_terrain;

use slopesteer::model::planning::chain;
use slopesteer::model::solver::solve::solve;
use slopesteer::wire::terrain_map::decode_dem;

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let n: usize = args.get(1).and_then(|a| a.parse().ok()).unwrap_or(1000);
    let max: usize = args
        .get(2)
        .and_then(|a| a.parse().ok())
        .unwrap_or(usize::MAX);
    let tiff = bench_terrain::hills_geotiff(n);
    let dem = decode_dem(&tiff, "dem", 1 << 26).expect("the DEM");
    let req = bench_terrain::s_curve_route(n, dem);
    let samples = slopesteer::terrain::route::samples(
        &req.grid,
        req.soils.as_ref(),
        &req.coordinates,
        req.spacing,
        req.window,
        &req.base,
    )
    .unwrap();
    // Bins by |κ|: straight, < 1e-3, < 1e-2, larger.
    let names = ["straight", "|k|<1e-3", "|k|<1e-2", "|k|>=1e-2"];
    let mut bins: Vec<Bin> = (0..4).map(|_| Bin::default()).collect();
    let problems: Vec<_> = samples.iter().take(max).filter_map(|s| s.problem).collect();
    let t_all = Instant::now();
    let mut cold = Vec::with_capacity(problems.len());
    for p in &problems {
        let k = match p.operating_point.steer {
            slopesteer::model::Steer::Curvature(k) => k,
            _ => unreachable!("route samples are in curvature mode"),
        };
        let b = if k == 0.0 {
            0
        } else if k < 1e-3 {
            1
        } else if k < 1e-2 {
            2
        } else {
            3
        };
        let t0 = Instant::now();
        let sol = solve(p).expect("valid");
        let dt = t0.elapsed().as_secs_f64();
        let e = &mut bins[b];
        e.count += 1;
        e.seconds += dt;
        e.evaluations += sol.solver.evaluations;
        e.slowest = e.slowest.max(dt);
        *e.statuses.entry(sol.status.name()).or_insert(0) += 1;
        cold.push(sol);
    }
    println!(
        "cold: {:.3} s on one thread for {} samples",
        t_all.elapsed().as_secs_f64(),
        problems.len()
    );
    for (name, b) in names.iter().zip(&bins) {
        if b.count > 0 {
            println!(
                "{name:>10}: {:6} solves, mean {:7.1} µs, slowest {:7.1} µs, {:5.1} evaluations, {:?}",
                b.count,
                b.seconds / b.count as f64 * 1e6,
                b.slowest * 1e6,
                b.evaluations as f64 / b.count as f64,
                b.statuses
            );
        }
    }
    // The same samples chained (the route check's way), in chunks of CHAIN.
    let opts = slopesteer::model::SolveOptions::default();
    let t0 = Instant::now();
    let chained: Vec<_> = problems
        .chunks(chain::CHAIN)
        .flat_map(|c| chain::solve_chunk(c, &opts))
        .collect();
    let dt = t0.elapsed().as_secs_f64();
    let evals: usize = chained
        .iter()
        .map(|s| s.as_ref().expect("valid").solver.evaluations)
        .sum();
    let mut per: Vec<usize> = chained
        .iter()
        .map(|s| s.as_ref().expect("valid").solver.evaluations)
        .collect();
    per.sort_unstable();
    let q = |f: f64| per[((per.len() - 1) as f64 * f) as usize];
    println!(
        "chained evaluations per sample: median {}, p90 {}, p99 {}, most {}",
        q(0.5),
        q(0.9),
        q(0.99),
        q(1.0)
    );
    // Where the evaluations go: the share of all of them in samples above each count, and the
    // samples that take the most (with their place in the chunk and their curvature).
    for cut in [3usize, 6, 20, 100] {
        let above: usize = per.iter().filter(|&&e| e > cut).sum();
        println!(
            "samples with more than {cut} evaluations: {} of {}, {:.0} % of the evaluations",
            per.iter().filter(|&&e| e > cut).count(),
            per.len(),
            100.0 * above as f64 / evals as f64
        );
    }
    let mut worst: Vec<(usize, usize)> = chained
        .iter()
        .enumerate()
        .map(|(i, s)| (s.as_ref().expect("valid").solver.evaluations, i))
        .collect();
    worst.sort_unstable_by(|a, b| b.cmp(a));
    for &(e, i) in worst.iter().take(12) {
        let k = |j: usize| problems[j].operating_point.steer;
        println!(
            "  sample {i} (chunk place {}): {e} evaluations, {}, {:?} {:?} after {:?}",
            i % chain::CHAIN,
            chained[i].as_ref().expect("valid").status.name(),
            k(i),
            problems[i].operating_point.turn,
            k(i.saturating_sub(1)),
        );
    }
    println!(
        "chained: {dt:.3} s on one thread ({:.1} µs and {:.1} evaluations per sample)",
        dt / problems.len() as f64 * 1e6,
        evals as f64 / problems.len() as f64
    );
    // How far each is from the equilibrium solved to a 1000× tighter tolerance, against how
    // far the two are apart: the steering pressure (the least well-conditioned output).
    let mut tight = opts.clone();
    tight.newton.tol = 1e-12;
    let (mut apart, mut cold_off, mut chained_off) = (0.0f64, 0.0f64, 0.0f64);
    let pressure = |s: &slopesteer::model::Solution| s.vehicle.hydraulics.map(|h| h.pressure);
    let mut disagree = 0;
    let mut worst_cold = (0, 0.0, 0.0, 0.0);
    for (i, ((p, c), k)) in problems.iter().zip(&chained).zip(&cold).enumerate() {
        let c = c.as_ref().expect("valid");
        if c.status != k.status {
            disagree += 1;
            println!(
                "sample {i}: chained {} vs cold {} (slope {:.4}°, heading {:.4}°, {:?}, {:?})",
                c.status.name(),
                k.status.name(),
                p.terrain.slope.to_degrees(),
                p.operating_point.heading.to_degrees(),
                p.operating_point.steer,
                p.operating_point.turn
            );
        }
        let t = slopesteer::model::solve_with(p, &tight, None)
            .expect("valid")
            .solution;
        if let (Some(a), Some(b), Some(t)) = (pressure(c), pressure(k), pressure(&t)) {
            let rel = |x: f64, y: f64| (x - y).abs() / y.abs().max(1.0);
            apart = apart.max(rel(a, b));
            if rel(b, t) > cold_off {
                worst_cold = (i, a, b, t);
            }
            cold_off = cold_off.max(rel(b, t));
            chained_off = chained_off.max(rel(a, t));
        }
    }
    println!("statuses that differ: {disagree}");
    let (i, a, b, t) = worst_cold;
    println!(
        "cold solve farthest from the 1e-12 one: sample {i} ({:?}, slope {:.3}°), steering \
         pressure chained {a:.6e}, cold {b:.6e}, 1e-12 {t:.6e} Pa",
        problems[i].operating_point.steer,
        problems[i].terrain.slope.to_degrees()
    );
    println!(
        "steering pressure, worst relative difference: chained vs cold {apart:.1e}; \
         from the 1e-12 solve: cold {cold_off:.1e}, chained {chained_off:.1e}"
    );
}

#[derive(Default)]
struct Bin {
    count: usize,
    seconds: f64,
    evaluations: usize,
    slowest: f64,
    statuses: std::collections::BTreeMap<&'static str, usize>,
}
