//! Criterion benchmarks of the physics core: one equilibrium (paper preset,
//! RV-5), one with FJH shear, the reference quadrature path, and a 360-point heading sweep on one
//! and on two threads.

use criterion::{Criterion, criterion_group, criterion_main};
use slopesteer::model::physics::friction;
use slopesteer::model::planning::sweep::{SweepParameter, SweepValue, sweep};
use slopesteer::model::*;
use std::hint::black_box;

fn rv5() -> Problem {
    presets::reference_problem(10.0, 60.0, 20.0)
}

fn single(c: &mut Criterion) {
    let p = rv5();
    c.bench_function("solve/rv5_paper_coulomb_closed_form", |b| {
        b.iter(|| solve(black_box(&p)).unwrap())
    });
    let mut f = p;
    f.model.shear_law = ShearLaw::Fjh;
    c.bench_function("solve/rv5_fjh_quadrature", |b| {
        b.iter(|| solve(black_box(&f)).unwrap())
    });
    let quad = SolveOptions {
        quadrature: Some(friction::quadrature::Resolution::REFERENCE),
        ..SolveOptions::default()
    };
    c.bench_function("solve/rv5_paper_coulomb_quadrature_64x6", |b| {
        b.iter(|| solve_with(black_box(&p), &quad, None).unwrap())
    });
    let mut phys = p;
    phys.model = presets::model("physical").unwrap();
    c.bench_function("solve/rv5_physical_preset", |b| {
        b.iter(|| solve(black_box(&phys)).unwrap())
    });
    // Curvature mode (terrain §1): straight travel on a side slope (closed-form FJH), and
    // the curvature-mode turn next to the mode-B solve it replaces.
    for preset in ["paper", "physical"] {
        let mut s = presets::reference_problem(15.0, 90.0, 20.0);
        s.model = presets::model(preset).unwrap();
        s.model.shear_law = ShearLaw::Fjh;
        s.operating_point.steer = Steer::Curvature(0.0);
        c.bench_function(
            &format!("solve/straight_fjh_{preset}_15deg_side_slope"),
            |b| b.iter(|| solve(black_box(&s)).unwrap()),
        );
    }
    let mut by_radius = p;
    by_radius.operating_point.steer = Steer::Radius(25.0);
    let mut by_curvature = p;
    by_curvature.operating_point.steer = Steer::Curvature(1.0 / 25.0);
    c.bench_function("solve/rv5_radius_25m_coulomb", |b| {
        b.iter(|| solve(black_box(&by_radius)).unwrap())
    });
    c.bench_function("solve/rv5_curvature_0.04_coulomb", |b| {
        b.iter(|| solve(black_box(&by_curvature)).unwrap())
    });
    // The same pair with the `physical` preset and FJH (no closed-form Jacobian: the coarse
    // quadrature's chord), on a tight and on a wide turn.
    for radius in [25.0, 1000.0] {
        let mut r = p;
        r.model = presets::model("physical").unwrap();
        r.model.shear_law = ShearLaw::Fjh;
        r.operating_point.steer = Steer::Radius(radius);
        let mut k = r;
        k.operating_point.steer = Steer::Curvature(1.0 / radius);
        c.bench_function(&format!("solve/physical_fjh_radius_{radius}m"), |b| {
            b.iter(|| solve(black_box(&r)).unwrap())
        });
        c.bench_function(
            &format!("solve/physical_fjh_curvature_1_over_{radius}m"),
            |b| b.iter(|| solve(black_box(&k)).unwrap()),
        );
    }
}

/// A route's chunk of samples (terrain §5) along a wide bend on a slope, chained as the
/// route check solves them, against the same samples solved cold.
fn chains(c: &mut Criterion) {
    let problems: Vec<Problem> = (0..planning::chain::CHAIN)
        .map(|i| {
            let t = i as f64 / planning::chain::CHAIN as f64;
            let mut q = presets::reference_problem(8.0 + 4.0 * t, 40.0 + 30.0 * t, 0.0);
            q.model = presets::model("physical").unwrap();
            q.model.shear_law = ShearLaw::Fjh;
            q.operating_point.speed = 3.0;
            q.operating_point.steer = Steer::Curvature(0.001 + 0.002 * t);
            q
        })
        .collect();
    let opts = SolveOptions::default();
    c.bench_function("chain/route_chunk_128_samples_chained", |b| {
        b.iter(|| planning::chain::solve_chunk(black_box(&problems), &opts))
    });
    c.bench_function("chain/route_chunk_128_samples_cold", |b| {
        b.iter(|| {
            problems
                .iter()
                .map(|q| solve(black_box(q)).unwrap())
                .collect::<Vec<_>>()
        })
    });
}

fn sweeps(c: &mut Criterion) {
    let p = rv5();
    let values: Vec<SweepValue> = (0..360)
        .map(|d| SweepValue::Number((d as f64).to_radians()))
        .collect();
    let opts = SolveOptions::default();
    for threads in [1usize, 2] {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap();
        c.bench_function(&format!("sweep/heading_360x1deg_{threads}_threads"), |b| {
            b.iter(|| {
                pool.install(|| sweep(black_box(&p), SweepParameter::Heading, &values, &opts, true))
            })
        });
    }
}

criterion_group!(benches, single, chains, sweeps);
criterion_main!(benches);
