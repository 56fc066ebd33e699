//! The bulldozing wedge of model §4.5 at full value against the sliding direction whatever the
//! radius, and straight travel as the limit of turns (terrain §1): mode B at `R` and
//! curvature mode at `κ = 1/R` agree, the turns from `R` = 1 km to 10 000 km tend to a limit
//! linearly in κ, which is the `κ = 0` answer wherever every unit slides; and no solve of that
//! sweep takes more than three times the evaluations of the same solve at `R` = 100 m. Where a
//! unit's wedge holds it without sliding, straight travel is statically indeterminate (the wedge
//! depends on the direction of sliding only, as COULOMB does), its answer says `wedge_held`, and
//! the turns' limit is another member of that set. Every law and closure, both presets, soft
//! soils with the wedge on.

use slopesteer::model::solver::newton::Termination;
use slopesteer::model::*;

fn mg(p: &Problem) -> f64 {
    (p.vehicle.front.mass + p.vehicle.rear.mass) * GRAVITY
}

/// The reference vehicle on `soil`, the given slope and heading, model preset, law and closure.
fn problem(
    soil: &str,
    preset: &str,
    law: ShearLaw,
    closure: Closure,
    slope: f64,
    heading: f64,
    steer: Steer,
) -> Problem {
    let mut p = presets::reference_problem(slope, heading, 20.0);
    p.terrain.soil = presets::soil(soil).expect("soil preset");
    p.model = presets::model(preset).expect("model preset");
    p.model.shear_law = law;
    p.model.closure = closure;
    p.operating_point.steer = steer;
    p
}

/// Forces and moments (N, N m; `true`) and angles (rad; `false`) of an answer, by name.
fn quantities(s: &Solution) -> Vec<(String, f64, bool)> {
    let v = &s.vehicle;
    let mut out = vec![
        ("beta".to_string(), v.articulation.unwrap(), false),
        ("M_J".to_string(), v.steering_moment.unwrap(), true),
        ("J_x".to_string(), v.joint_force.unwrap()[0], true),
        ("J_y".to_string(), v.joint_force.unwrap()[1], true),
    ];
    for (i, t) in s.tracks.iter().enumerate() {
        let f = t.forces.unwrap();
        out.push((format!("F_z[{i}]"), t.vertical_load, true));
        out.push((format!("F_x[{i}]"), f.lateral_force, true));
        out.push((format!("F_y[{i}]"), f.longitudinal_force, true));
        out.push((format!("F_bx[{i}]"), f.bulldozing_force, true));
        out.push((format!("M_b[{i}]"), f.bulldozing_moment, true));
    }
    out
}

fn converged(s: &Solution) -> bool {
    s.solver.termination == Some(Termination::Converged)
}

const CLOSURES: [Closure; 4] = [
    Closure::Lock,
    Closure::Diff,
    Closure::Slip,
    Closure::Prescribed([1.0, 0.98, 0.98]),
];

/// Snow (Sweden), 5°, heading 90°, `paper` + FJH (an independent solver of the same spec:
/// 1 292, 1 285 and 1 282 N·m at R = 1, 3 and 10 km). The wedge does not fade: the steering
/// moment at 1, 3 and 10 km is that solver's, the turns at 100 km and 10 000 km are the same
/// turn to `O(κ)`, with the front inner track's wedge at −1 618 N. Straight travel there has
/// both units held by their wedges (no drift): one answer of an indeterminate set, which says
/// so.
#[test]
fn wide_turns_keep_the_full_wedge() {
    let at = |steer| {
        let p = problem(
            "snow_sweden",
            "paper",
            ShearLaw::Fjh,
            Closure::Lock,
            5.0,
            90.0,
            steer,
        );
        let s = solve(&p).unwrap();
        assert!(converged(&s), "{steer:?}: {:?}", s.solver);
        s
    };
    for (r, want) in [(1_000.0, 1292.0), (3_000.0, 1285.0), (10_000.0, 1282.0)] {
        let m = at(Steer::Radius(r)).vehicle.steering_moment.unwrap();
        assert!((m - want).abs() <= 2e-3 * want, "R {r}: M_J {m} vs {want}");
    }
    let (a, b) = (at(Steer::Curvature(1e-5)), at(Steer::Curvature(1e-7)));
    let (ma, mb) = (
        a.vehicle.steering_moment.unwrap(),
        b.vehicle.steering_moment.unwrap(),
    );
    assert!((ma - mb).abs() <= 1e-3 * mb.abs(), "{ma} vs {mb}");
    let fbx = b.tracks[0].forces.unwrap().bulldozing_force;
    assert!((fbx + 1618.0).abs() <= 5.0, "front inner wedge {fbx}");
    let straight = at(Steer::Curvature(0.0));
    assert!(
        straight.warnings.contains(&Warning::WedgeHeld),
        "{:?}",
        straight.warnings
    );
    assert!(!a.warnings.contains(&Warning::WedgeHeld));
}

/// Every law and closure, both presets, soft soils: mode B at 1 and 10 km equals curvature mode
/// at `1/R`, and under the slip-dependent laws the turns meet their limit linearly in κ
/// (terrain §1 rates: the difference at 1e-5 1/m at most a fifth of that at 1e-4, and below
/// 1e-3 m g and 0.01°), the limit being straight travel's answer wherever every unit slides.
/// Evaluations of every solve of the sweep stay within 3× those at 100 m.
#[test]
fn turns_agree_across_modes_and_tend_to_straight_travel() {
    let mut compared = 0;
    let mut limits = 0;
    let mut held_cases = 0;
    let worst = std::cell::Cell::new(0.0f64);
    for soil in ["snow_sweden", "dry_sand", "sandy_loam_15"] {
        for preset in ["paper", "physical"] {
            // COULOMB has no κ = 0 answer to tend to (straight travel's force split is
            // indeterminate): `coulomb_turns_agree_across_modes_and_tend_to_their_limit`.
            for law in [ShearLaw::Fjh, ShearLaw::Mcjh] {
                for closure in CLOSURES {
                    for (slope, heading) in [(5.0, 90.0), (12.0, 240.0)] {
                        let mk = |steer| problem(soil, preset, law, closure, slope, heading, steer);
                        let at = format!("{soil} {preset} {law:?} {closure:?} {slope}° {heading}°");
                        let base = solve(&mk(Steer::Curvature(1e-2))).unwrap();
                        // Evaluations against those at R = 100 m: at most 3× (mode B's wide
                        // turns start from curvature mode's, which start from straight travel).
                        let budget = 3 * base.solver.evaluations.max(1);
                        let solve_counted = |steer| {
                            let s = solve(&mk(steer)).unwrap();
                            assert!(
                                s.solver.evaluations <= budget,
                                "{at} {steer:?}: {} evaluations, {} at R = 100 m",
                                s.solver.evaluations,
                                base.solver.evaluations
                            );
                            let ratio =
                                s.solver.evaluations as f64 / base.solver.evaluations.max(1) as f64;
                            worst.set(worst.get().max(ratio));
                            s
                        };
                        for r in [1_000.0, 10_000.0] {
                            let b = solve_counted(Steer::Radius(r));
                            let c = solve_counted(Steer::Curvature(1.0 / r));
                            assert_eq!(b.status, c.status, "{at} R {r}");
                            assert_eq!(converged(&b), converged(&c), "{at} R {r}");
                            if !converged(&b) {
                                continue;
                            }
                            let tol = 1e-6 * mg(&mk(Steer::Radius(r)));
                            for ((name, x, force), (_, y, _)) in
                                quantities(&b).into_iter().zip(quantities(&c))
                            {
                                let floor = if force { tol } else { 1e-9 };
                                assert!(
                                    (x - y).abs() <= 1e-7 * x.abs().max(y.abs()) + floor,
                                    "{at} R {r} {name}: mode B {x} vs κ {y}"
                                );
                            }
                            compared += 1;
                        }
                        let turns: Vec<_> = [1e-3, 1e-4, 1e-5, 1e-6, 1e-7]
                            .map(|k| solve_counted(Steer::Curvature(k)))
                            .into();
                        let straight = solve(&mk(Steer::Curvature(0.0))).unwrap();
                        let held = straight.warnings.contains(&Warning::WedgeHeld);
                        if !converged(&straight) {
                            assert!(
                                !converged(&turns[4]),
                                "{at}: κ = 1e-7 converged, κ = 0 did not"
                            );
                            continue;
                        }
                        for s in &turns[1..] {
                            assert!(converged(s), "{at}: straight converged, a turn did not");
                        }
                        // The limit: the κ = 0 answer where every unit slides; where a wedge
                        // holds a unit, the turns' own limit (κ = 1e-7 stands for it, O(κ)).
                        let q0 = if held {
                            quantities(&turns[4])
                        } else {
                            for s in &turns[1..] {
                                assert_eq!(s.status, straight.status, "{at}");
                            }
                            quantities(&straight)
                        };
                        let mgv = mg(&mk(Steer::Curvature(0.0)));
                        let (q4, q5) = (quantities(&turns[1]), quantities(&turns[2]));
                        for (((name, x0, force), (_, x4, _)), (_, x5, _)) in
                            q0.iter().zip(&q4).zip(&q5)
                        {
                            let (d4, d5) = ((x4 - x0).abs(), (x5 - x0).abs());
                            // x(κ) − x(lim) ≈ c (κ − lim): at most a fifth at 1e-5 of 1e-4's.
                            // Floors: the solver's certified balance (1e-6 m g, model §5.5(5)),
                            // which straight travel's closed-form integrals and the turns'
                            // quadrature meet each their own way, and 1e-9 rad.
                            let floor = if *force { 1e-6 * mgv } else { 1e-9 };
                            assert!(
                                d5 <= d4 / 5.0 + floor,
                                "{at} {name}: |x(1e-5) − x(lim)| {d5} vs |x(1e-4) − x(lim)| {d4}"
                            );
                            let cap = if *force {
                                1e-3 * mgv
                            } else {
                                0.01f64.to_radians()
                            };
                            assert!(d5 < cap, "{at} {name}: {x5} vs the limit {x0}");
                        }
                        held_cases += usize::from(held);
                        limits += 1;
                    }
                }
            }
        }
    }
    assert!(compared >= 80, "{compared} mode-B comparisons");
    assert!(limits >= 60, "{limits} limits checked");
    println!("most evaluations against R = 100 m: {:.1}×", worst.get());
    // Both kinds occur: units that slide, and units that their wedges hold.
    assert!(
        held_cases >= 5 && held_cases + 5 <= limits,
        "{held_cases} of {limits} held"
    );
}

/// COULOMB, every closure, both presets, soft soils with the wedge on: mode B at 1 and 10 km
/// equals curvature mode at `1/R`, every turn from 1 km to 10 000 km converges, and the turns
/// meet their limit linearly in κ (the κ = 1e-7 turn stands for it: straight travel under
/// COULOMB has no unique answer, terrain §1), each within 3× the evaluations at 100 m.
/// Before, the belts' unknowns `ν ≈ 1` kept only `2e-16/κ` m of their ICs' positions, the
/// articulation was differenced and tested on the scale 0.1 where it is of order κ L, and the
/// closed-form integrals of a track whose IC lay kilometres off (PRESCRIBED belts that slip by
/// 2 %) cancelled to no digit: the turns stalled from κ = 1e-7 (LOCK, DIFF, SLIP) and 1e-5
/// (PRESCRIBED).
#[test]
fn coulomb_turns_agree_across_modes_and_tend_to_their_limit() {
    let mut compared = 0;
    let mut limits = 0;
    let worst = std::cell::Cell::new(0.0f64);
    for soil in ["snow_sweden", "dry_sand", "sandy_loam_15"] {
        for preset in ["paper", "physical"] {
            for closure in CLOSURES {
                for (slope, heading) in [(5.0, 90.0), (12.0, 240.0)] {
                    let law = ShearLaw::Coulomb;
                    let mk = |steer| problem(soil, preset, law, closure, slope, heading, steer);
                    let at = format!("{soil} {preset} {closure:?} {slope}° {heading}°");
                    let base = solve(&mk(Steer::Curvature(1e-2))).unwrap();
                    let budget = 3 * base.solver.evaluations.max(1);
                    let solve_counted = |steer| {
                        let s = solve(&mk(steer)).unwrap();
                        assert!(
                            s.solver.evaluations <= budget,
                            "{at} {steer:?}: {} evaluations, {} at R = 100 m",
                            s.solver.evaluations,
                            base.solver.evaluations
                        );
                        let ratio =
                            s.solver.evaluations as f64 / base.solver.evaluations.max(1) as f64;
                        worst.set(worst.get().max(ratio));
                        s
                    };
                    for r in [1_000.0, 10_000.0] {
                        let b = solve_counted(Steer::Radius(r));
                        let c = solve_counted(Steer::Curvature(1.0 / r));
                        assert_eq!(b.status, c.status, "{at} R {r}");
                        assert_eq!(converged(&b), converged(&c), "{at} R {r}");
                        if !converged(&b) {
                            continue;
                        }
                        let tol = 1e-6 * mg(&mk(Steer::Radius(r)));
                        for ((name, x, force), (_, y, _)) in
                            quantities(&b).into_iter().zip(quantities(&c))
                        {
                            let floor = if force { tol } else { 1e-9 };
                            assert!(
                                (x - y).abs() <= 1e-7 * x.abs().max(y.abs()) + floor,
                                "{at} R {r} {name}: mode B {x} vs κ {y}"
                            );
                        }
                        compared += 1;
                    }
                    let turns: Vec<_> = [1e-3, 1e-4, 1e-5, 1e-6, 1e-7]
                        .map(|k| solve_counted(Steer::Curvature(k)))
                        .into();
                    if !converged(&turns[0]) {
                        continue;
                    }
                    for (s, k) in turns.iter().zip([1e-3, 1e-4, 1e-5, 1e-6, 1e-7]) {
                        assert!(converged(s), "{at}: κ = 1e-3 converged, κ = {k} did not");
                        assert_eq!(s.status, turns[0].status, "{at} κ {k}");
                    }
                    let mgv = mg(&mk(Steer::Curvature(1e-7)));
                    let (q0, q4, q5) = (
                        quantities(&turns[4]),
                        quantities(&turns[1]),
                        quantities(&turns[2]),
                    );
                    for (((name, x0, force), (_, x4, _)), (_, x5, _)) in q0.iter().zip(&q4).zip(&q5)
                    {
                        let (d4, d5) = ((x4 - x0).abs(), (x5 - x0).abs());
                        // x(κ) − x(lim) ≈ c κ: at most a fifth at 1e-5 of 1e-4's, above the
                        // solver's certified balance (1e-6 m g) and 1e-9 rad.
                        let floor = if *force { 1e-6 * mgv } else { 1e-9 };
                        assert!(
                            d5 <= d4 / 5.0 + floor,
                            "{at} {name}: |x(1e-5) − x(lim)| {d5} vs |x(1e-4) − x(lim)| {d4}"
                        );
                        let cap = if *force {
                            1e-3 * mgv
                        } else {
                            0.01f64.to_radians()
                        };
                        assert!(d5 < cap, "{at} {name}: {x5} vs the limit {x0}");
                    }
                    limits += 1;
                }
            }
        }
    }
    println!(
        "{compared} mode-B comparisons, {limits} limits; most evaluations against R = 100 m: {:.1}×",
        worst.get()
    );
    assert!(compared >= 80, "{compared} mode-B comparisons");
    assert!(limits >= 40, "{limits} limits checked");
}
