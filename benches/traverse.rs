//! Criterion benchmarks of the planner queries on the core (uncached by construction):
//! a 10 000-cell batch, a 72-heading slope envelope, a 72-heading radius envelope, and an
//! uncertain-soil batch. Threads = the rayon pool (all cores) unless named `1_thread`.

use criterion::{Criterion, criterion_group, criterion_main};
use slopesteer::model::planning::envelope::{EnvelopeOptions, radius_envelope, slope_envelope};
use slopesteer::model::planning::traverse::verdicts;
use slopesteer::model::planning::uncertain;
use slopesteer::model::planning::uncertain::{
    Distribution, Sampling, SoilParameter, SoilUncertainty,
};
use slopesteer::model::*;
use std::hint::black_box;
use std::time::Duration;

/// 72 headings × 139 slopes (0–27.6° by 0.2°) = 10 008 cells, β = 20°: feasible and sliding.
fn cells() -> Vec<Problem> {
    let mut out = Vec::with_capacity(10_008);
    for h in 0..72 {
        for s in 0..139 {
            out.push(presets::reference_problem(
                s as f64 * 0.2,
                h as f64 * 5.0,
                20.0,
            ));
        }
    }
    out
}

fn headings() -> Vec<f64> {
    (0..72).map(|k| (k as f64 * 5.0).to_radians()).collect()
}

fn batch(c: &mut Criterion) {
    let cells = cells();
    let opts = SolveOptions::default();
    let mut g = c.benchmark_group("traverse");
    g.sample_size(10).measurement_time(Duration::from_secs(8));
    g.bench_function("10k_cells", |b| {
        b.iter(|| verdicts(black_box(&cells), &opts, true))
    });
    g.bench_function("10k_cells_1_thread", |b| {
        b.iter(|| verdicts(black_box(&cells), &opts, false))
    });
    let u = SoilUncertainty {
        parameters: vec![
            (
                SoilParameter::TrackFriction,
                Distribution::Uniform { min: 0.4, max: 0.6 },
            ),
            (
                SoilParameter::FrictionAngle,
                Distribution::Normal {
                    mean: 28f64.to_radians(),
                    sd: 2f64.to_radians(),
                    min: 0.0,
                    max: 50f64.to_radians(),
                },
            ),
        ],
        samples: 63,
        seed: 1,
        method: Sampling::LatinHypercube,
    };
    let few: Vec<Problem> = cells.iter().step_by(64).copied().collect();
    g.bench_function("uncertain_157_cells_x64_solves", |b| {
        b.iter(|| uncertain::probabilities(black_box(&few), &u, &opts, true).unwrap())
    });
    g.finish();
}

fn envelopes(c: &mut Criterion) {
    let base = presets::reference_problem(0.0, 0.0, 20.0);
    let h = headings();
    let opts = EnvelopeOptions::default();
    let mut g = c.benchmark_group("envelope");
    g.sample_size(10).measurement_time(Duration::from_secs(5));
    g.bench_function("max_slope_72_headings", |b| {
        b.iter(|| slope_envelope(black_box(&base), &h, &opts, true).unwrap())
    });
    g.bench_function("max_slope_72_headings_1_thread", |b| {
        b.iter(|| slope_envelope(black_box(&base), &h, &opts, false).unwrap())
    });
    let on_slope = presets::reference_problem(10.0, 0.0, 20.0);
    g.bench_function("min_radius_72_headings", |b| {
        b.iter(|| radius_envelope(black_box(&on_slope), &h, &opts, true).unwrap())
    });
    g.finish();
}

/// Straight travel of the reference vehicle on dry sand (`physical` + FJH) at every 5° of
/// heading and slopes `from`, `from + 0.2`, … (11 slopes): 792 cells.
fn straight_cells(from: f64) -> Vec<Problem> {
    let mut model = presets::model("physical").expect("the physical preset");
    model.shear_law = ShearLaw::Fjh;
    let soil = presets::soil("dry_sand").expect("the dry sand preset");
    let mut out = Vec::with_capacity(792);
    for h in 0..72 {
        for s in 0..11 {
            let mut p = presets::reference_problem(from + s as f64 * 0.2, h as f64 * 5.0, 20.0);
            p.model = model;
            p.terrain.soil = soil;
            p.operating_point.steer = Steer::Curvature(0.0);
            out.push(p);
        }
    }
    out
}

/// The cost per cell of straight travel where it starts to slide (24–26°) against a gentle
/// slope (8–10°), every heading, one thread (the ratio is the figure; terrain maps of mountain
/// DEMs have a quarter of their cells in that band).
fn straight_band(c: &mut Criterion) {
    let opts = SolveOptions::default();
    let mut g = c.benchmark_group("straight");
    g.sample_size(10).measurement_time(Duration::from_secs(8));
    for from in [8.0, 24.0] {
        let cells = straight_cells(from);
        g.bench_function(
            format!("792_cells_{from}_to_{}_deg_1_thread", from + 2.0),
            |b| b.iter(|| verdicts(black_box(&cells), &opts, false)),
        );
    }
    g.finish();
}

criterion_group!(benches, batch, envelopes, straight_band);
criterion_main!(benches);
