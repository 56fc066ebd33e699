//! Property tests over random valid inputs: no panic, finite outputs, residual and
//! balance at tolerance whenever the status is `ok`, mirror symmetry, θ-independence at α = 0,
//! and parallel sweeps identical to sequential ones.

mod common;
use common::*;
use proptest::prelude::*;
use slopesteer::model::planning::sweep::{SweepParameter, SweepValue, solve_all, sweep};
use slopesteer::model::solver::equilibrium::EquilibriumSystem;
use slopesteer::model::solver::newton::Termination;
use slopesteer::model::*;
use slopesteer::wire::response::SolveResponse;

/// A random valid problem over the whole validated domain (see `common::domain`): both
/// vehicles with random geometry and high CGs, every soil, model preset, switch, closure and
/// shear law, modes A and B down to 0.5 m, slopes up to 60°, left and right.
fn problem() -> impl Strategy<Value = Problem> {
    any::<u64>().prop_map(|seed| {
        use rand::SeedableRng;
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
        let req = common::domain::random_request(&mut rng);
        slopesteer::wire::solve::parse_solve_request(req.to_string().as_bytes())
            .expect("the generator makes valid requests")
    })
}

/// Every number in the JSON answer is finite (serde_json writes NaN/∞ as `null`).
fn assert_finite_json(v: &serde_json::Value, path: &str) {
    match v {
        serde_json::Value::Null => panic!("null at {path}"),
        serde_json::Value::Number(n) => assert!(n.as_f64().unwrap().is_finite(), "{path}"),
        serde_json::Value::Array(a) => a
            .iter()
            .enumerate()
            .for_each(|(i, x)| assert_finite_json(x, &format!("{path}[{i}]"))),
        serde_json::Value::Object(o) => o
            .iter()
            .for_each(|(k, x)| assert_finite_json(x, &format!("{path}.{k}"))),
        _ => {}
    }
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 256, ..ProptestConfig::default() })]

    #[test]
    fn answers_are_finite_and_converged_when_ok(p in problem()) {
        let s = solve(&p).expect("valid input");
        // Finiteness on the core's own values, before any wire code could drop a NaN.
        prop_assert_eq!(common::domain::non_finite(&format!("{s:?}")), None);
        let json = serde_json::to_value(SolveResponse::from(&s)).unwrap();
        assert_finite_json(&json, "");
        prop_assert_eq!(s.feasible, s.status == Status::Ok);
        if s.status == Status::Ok {
            let mg = (p.vehicle.front.mass + p.vehicle.rear.mass) * 9.8;
            prop_assert!(s.solver.residual_inf.unwrap() <= 1e-9, "{:?}", s.solver);
            prop_assert!(s.solver.balance_check.unwrap() <= 1e-6 * mg, "{:?}", s.solver);
            for t in &s.tracks {
                prop_assert!(t.vertical_load > 0.0);
                match t.forces.unwrap().resisting_moment {
                    Some(m) => prop_assert!(m >= 0.0),
                    // The IC is at infinity on straight travel: no moment about it.
                    None => prop_assert_eq!(p.operating_point.steer, Steer::Curvature(0.0)),
                }
            }
        }
    }

    #[test]
    fn right_turn_mirrors_left_turn(p in problem()) {
        let mut left = p;
        left.operating_point.turn = Turn::Left;
        let mut right = left;
        right.operating_point.turn = Turn::Right;
        right.vehicle.front.cg_lateral_offset = -left.vehicle.front.cg_lateral_offset;
        right.vehicle.rear.cg_lateral_offset = -left.vehicle.rear.cg_lateral_offset;
        if p.operating_point.steer == Steer::Curvature(0.0) {
            // Straight travel has no side (terrain §1: `turn` is ignored); its mirror image
            // is the mirrored vehicle on the mirrored heading.
            right.operating_point.heading = -left.operating_point.heading;
            // Not with PRESCRIBED belt speeds: v_i = ρ_i v_1 (model §5) is written relative to
            // track 1, so the mirror (ρ' = (1/ρ_2, ρ_4/ρ_2, ρ_3/ρ_2)) starts Newton elsewhere,
            // and straight travel with prescribed speeds can hold several equilibria (seen:
            // track loads 15.7 and 13.8 kN, articulation −0.07° and −5.8°, each at residual
            // 1e-11); the mirror rule is about one equilibrium. The symmetric closures start
            // from mirrored points and stay on mirrored branches.
            prop_assume!(!matches!(left.model.closure, Closure::Prescribed(_)));
        }
        let (l, r) = (solve(&left).unwrap(), solve(&right).unwrap());
        prop_assert_eq!(l.status, r.status);
        // A mirrored turn keeps inner and outer and is the same floating-point computation (the
        // core normalises the turn to the left), so it agrees to rounding. Mirrored straight travel
        // swaps left and right and runs on another heading, a different computation: the two
        // agree to the solver's tolerance, the force balance it certifies (1e-6 m g, as in
        // `answers_are_finite_and_converged_when_ok`), when both converged.
        let straight = p.operating_point.steer == Steer::Curvature(0.0);
        let converged = |s: &Solution| s.solver.termination == Some(Termination::Converged);
        if straight && !(converged(&l) && converged(&r)) {
            return Ok(());
        }
        // Straight travel is the limit of left turns (terrain §1). Where a wedge holds a
        // unit without sliding (its drift exactly 0, the switch point on the track), the
        // rigid-plastic wedge at zero sliding is set-valued, and the mirror image of the left
        // turns' limit is the right turns' limit, another member of that set, not the mirrored
        // question's own left-turn limit. The rule holds where every unit slides.
        let held = |s: &Solution| s.units.iter().any(|u| u.side_slip == Some(0.0));
        let wedge = p.model.bulldozing && !p.terrain.soil.rigid;
        if straight && wedge && (held(&l) || held(&r)) {
            return Ok(());
        }
        let mg = (p.vehicle.front.mass + p.vehicle.rear.mass) * 9.8;
        let tol = |x: f64| if straight { 1e-6 * mg } else { 1e-9 * x.abs().max(1.0) };
        let partner = |i: usize| if straight { i ^ 1 } else { i };
        for (i, a) in l.tracks.iter().enumerate() {
            let b = &r.tracks[partner(i)];
            prop_assert!((a.vertical_load - b.vertical_load).abs() <= tol(a.vertical_load), "track {} load {} vs {}", i, a.vertical_load, b.vertical_load);
            if let (Some(fa), Some(fb)) = (a.forces, b.forces) {
                prop_assert!((fa.tractive_force - fb.tractive_force).abs() <= tol(fa.tractive_force), "track {} tractive {} vs {}", i, fa.tractive_force, fb.tractive_force);
                prop_assert!((fa.lateral_force + fb.lateral_force).abs() <= tol(fa.lateral_force), "track {} lateral {} vs {}", i, fa.lateral_force, fb.lateral_force);
            }
        }
    }

    /// At every equilibrium the tracks' shear balances compaction, gravity, inertia and
    /// bulldozing, so it never asks more than the ground's capacity: the bound behind the
    /// `slide` answer of a failed solve whose loads outgrow the ground
    /// (`EquilibriumSystem::ground_deficit`) never fires on an answer that exists.
    #[test]
    fn converged_answers_ask_no_more_than_the_ground_gives(p in problem()) {
        let slopesteer::model::Solved { solution: s, warm_start: warm } = solve_with(&p, &SolveOptions::default(), None).unwrap();
        if let Some(w) = warm {
            let setup = EquilibriumSystem::new(&p);
            let cfg = setup.decode(w.unknowns()).expect("a converged state decodes");
            let deficit = setup.ground_deficit(&cfg).expect("a converged state has loads");
            let mg = (p.vehicle.front.mass + p.vehicle.rear.mass) * 9.8;
            prop_assert!(deficit <= 1e-6 * mg, "deficit {} N, status {:?}", deficit, s.status);
        }
    }

    #[test]
    fn level_ground_does_not_depend_on_heading(p in problem(), h2 in 0.0..360.0f64) {
        let mut a = p;
        a.terrain.slope = 0.0;
        let mut b = a;
        b.operating_point.heading = h2.to_radians();
        let (sa, sb) = (solve(&a).unwrap(), solve(&b).unwrap());
        prop_assert_eq!(sa.status, sb.status);
        if let (Some(ra), Some(rb)) = (sa.vehicle.radius, sb.vehicle.radius) {
            prop_assert!((ra - rb).abs() <= 1e-8 * ra);
            let (ta, tb) = (sa.vehicle.total_tractive_force.unwrap(), sb.vehicle.total_tractive_force.unwrap());
            prop_assert!((ta - tb).abs() <= 1e-6 * ta.abs().max(1.0), "{} vs {}", ta, tb);
        }
    }
}

/// Parallel chunks give the same answers as the sequential run, bit for bit, and warm starts
/// agree with cold solves to solver tolerance.
#[test]
fn parallel_sweep_equals_sequential() {
    let base = reference(12.0, 0.0, 20.0);
    let values: Vec<SweepValue> = (0..100)
        .map(|d| SweepValue::Number((d as f64 * 3.6).to_radians()))
        .collect();
    let opts = SolveOptions::default();
    let seq = sweep(&base, SweepParameter::Heading, &values, &opts, false);
    let par = sweep(&base, SweepParameter::Heading, &values, &opts, true);
    assert_eq!(seq.len(), 100);
    for (i, (a, b)) in seq.iter().zip(&par).enumerate() {
        assert_eq!(a.as_ref().unwrap(), b.as_ref().unwrap(), "point {i}");
        let cold = solve(&SweepParameter::Heading.apply(&base, values[i])).unwrap();
        let (x, y) = (
            a.as_ref().unwrap().vehicle.total_tractive_force.unwrap(),
            cold.vehicle.total_tractive_force.unwrap(),
        );
        assert!(
            (x - y).abs() < 1e-5 * x.abs().max(1.0),
            "point {i}: {x} vs {y}"
        );
    }
    // A sweep across an infeasible stretch keeps going and keeps order.
    let slopes: Vec<Problem> = (0..40)
        .map(|d| SweepParameter::Slope.apply(&base, SweepValue::Number((d as f64).to_radians())))
        .collect();
    let out = solve_all(&slopes, &opts, true);
    assert_eq!(out.len(), 40);
    assert_eq!(out[0].as_ref().unwrap().status, Status::Ok);
    assert_eq!(out[39].as_ref().unwrap().status, Status::Slide);
}
