//! How long the solves that run on a request's own thread take: random valid
//! requests over the whole validated domain (the census generator), those that
//! `service::is_short` sends inline, each solved cold once; prints, per steer mode, fixed loads
//! and closure, the count, median, p99 and slowest solve time, then the whole set's median,
//! p99, p99.9 and slowest, and the slowest request. A benchmark run, not a test (it chose the
//! rule: the other COULOMB cases reached 5 ms at p99 and 16 ms at worst).
//!
//! `cargo run --release --example inline_solves -- [N=20000] [SEED=5]`

#[path = "../tests/common/domain.rs"]
mod domain;

use rand::SeedableRng;

fn main() {
    let mut args = std::env::args().skip(1);
    let n: usize = args.next().and_then(|a| a.parse().ok()).unwrap_or(20_000);
    let seed: u64 = args.next().and_then(|a| a.parse().ok()).unwrap_or(5);
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
    let mut times = Vec::new();
    let mut slowest = (0.0f64, String::new());
    let mut by = std::collections::BTreeMap::new();
    for _ in 0..n {
        let req = domain::random_request(&mut rng);
        let Ok(p) = slopesteer::wire::request::parse_solve_value(req.clone()) else {
            continue;
        };
        if !slopesteer::service::is_short(&p) {
            continue;
        }
        let t0 = std::time::Instant::now();
        let r = slopesteer::model::solve(&p);
        let us = t0.elapsed().as_secs_f64() * 1e6;
        std::hint::black_box(&r);
        if us > slowest.0 {
            slowest = (us, req.to_string());
        }
        times.push(us);
        let steer = match p.operating_point.steer {
            slopesteer::model::Steer::Articulation(_) => "articulation",
            slopesteer::model::Steer::Radius(_) => "radius",
            slopesteer::model::Steer::Curvature(_) => "curvature",
        };
        let fixed = p.operating_point.acceleration == 0.0 && !p.model.centripetal;
        by.entry((
            steer,
            fixed,
            format!("{:?}", p.model.closure)
                .chars()
                .take(4)
                .collect::<String>(),
        ))
        .or_insert_with(Vec::new)
        .push(us);
    }
    for (k, mut v) in by {
        v.sort_by(f64::total_cmp);
        println!(
            "{k:?}: {} solves, median {:.1} µs, p99 {:.1} µs, max {:.1} µs",
            v.len(),
            v[v.len() / 2],
            v[((v.len() - 1) as f64 * 0.99) as usize],
            v[v.len() - 1]
        );
    }
    times.sort_by(f64::total_cmp);
    let q = |f: f64| times[((times.len() - 1) as f64 * f) as usize];
    println!(
        "{} inline solves of {n} requests: median {:.1} µs, p99 {:.1} µs, p99.9 {:.1} µs, slowest {:.1} µs",
        times.len(),
        q(0.5),
        q(0.99),
        q(0.999),
        slowest.0
    );
    println!("slowest request: {}", slowest.1);
}
