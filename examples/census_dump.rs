//! One line per random valid request (the census generator of `tests/common/domain.rs`): the
//! request and the answer's status, warnings, solver termination and headline numbers, as JSON.
//! Two binaries' dumps of the same `N SEED` compared line by line show every changed answer.
//!
//! `cargo run --release --example census_dump -- [N=3000] [SEED=38] > answers.ndjson`

#[path = "../tests/common/domain.rs"]
mod domain;

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use serde_json::json;
use slopesteer::model::solve;
use slopesteer::wire::solve::parse_solve_request;

fn main() {
    let mut args = std::env::args().skip(1);
    let n: usize = args.next().and_then(|a| a.parse().ok()).unwrap_or(3000);
    let seed: u64 = args.next().and_then(|a| a.parse().ok()).unwrap_or(38);
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    for i in 0..n {
        let req = domain::random_request(&mut rng);
        let text = req.to_string();
        let line = match parse_solve_request(text.as_bytes()) {
            Err(e) => json!({ "i": i, "request": req, "wire_error": format!("{e:?}") }),
            Ok(p) => match std::panic::catch_unwind(|| solve(&p)) {
                Err(_) => json!({ "i": i, "request": req, "panic": true }),
                Ok(Err(e)) => json!({ "i": i, "request": req, "core_error": format!("{e:?}") }),
                Ok(Ok(s)) => json!({
                    "i": i,
                    "request": req,
                    "status": s.status.name(),
                    "warnings": s.warnings.iter().map(|w| format!("{w:?}")).collect::<Vec<_>>(),
                    "termination": format!("{:?}", s.solver.termination),
                    "evaluations": s.solver.evaluations,
                    "steering_moment": s.vehicle.steering_moment,
                    "articulation": s.vehicle.articulation,
                    "radius": s.vehicle.radius,
                    "tractive": s.vehicle.total_tractive_force,
                    "loads": s.tracks.iter().map(|t| t.vertical_load).collect::<Vec<_>>(),
                    "bulldozing": s.tracks.iter().map(|t| t.forces.map(|f| f.bulldozing_force)).collect::<Vec<_>>(),
                    "drift": s.units.iter().map(|u| u.side_slip).collect::<Vec<_>>(),
                }),
            },
        };
        println!("{line}");
    }
}
