//! Criterion benchmarks of the physics core (issue 2 targets): one equilibrium (paper preset,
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
    // Curvature mode (terrain.md §1): straight travel on a side slope (closed-form FJH), and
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

criterion_group!(benches, single, sweeps);
criterion_main!(benches);
