//! Census of random valid requests over the whole validated domain: panics, errors,
//! non-finite numbers, statuses, and solve vs slope-sweep agreement.
//!
//! `cargo run --release --example census -- [N=2000] [SEED=9]`; prints the summary and every
//! finding (with its request) and exits 1 when anything was found.

#[path = "../tests/common/domain.rs"]
mod domain;

fn main() {
    let mut args = std::env::args().skip(1);
    let n = args.next().and_then(|a| a.parse().ok()).unwrap_or(2000);
    let seed = args.next().and_then(|a| a.parse().ok()).unwrap_or(9);
    let started = std::time::Instant::now();
    let c = domain::census(n, seed);
    for (what, list) in [
        ("panic", &c.panics),
        ("error", &c.errors),
        ("non-finite", &c.non_finite),
        ("null", &c.nulls),
        ("contradiction", &c.contradictions),
        ("solve != sweep", &c.disagreements),
        ("distinct equilibria", &c.distinct_equilibria),
        ("no_convergence", &c.no_convergence),
    ] {
        for x in list {
            println!("{what}: {x}");
        }
    }
    println!("{} ({:.1} s)", c.summary(), started.elapsed().as_secs_f64());
    let found = c.panics.len()
        + c.errors.len()
        + c.non_finite.len()
        + c.nulls.len()
        + c.contradictions.len()
        + c.disagreements.len();
    std::process::exit(i32::from(found > 0));
}
