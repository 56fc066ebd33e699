//! Hard invariants and limiting cases H1–H13 of model §8.1.

mod common;
use common::*;
use slopesteer::model::physics::friction::quadrature::Resolution;
use slopesteer::model::solver::single_unit::solve_single_unit;
use slopesteer::model::*;

fn cases() -> Vec<Problem> {
    let mut v = Vec::new();
    for (alpha, theta, beta) in [
        (0.0, 0.0, 20.0),
        (10.0, 60.0, 20.0),
        (15.0, 200.0, 30.0),
        (20.0, 300.0, 12.0),
    ] {
        for closure in [
            Closure::Lock,
            Closure::Diff,
            Closure::Slip,
            Closure::Prescribed([1.1, 0.95, 1.05]),
        ] {
            let mut p = reference(alpha, theta, beta);
            p.model.closure = closure;
            v.push(p);
        }
    }
    let mut phys = reference(10.0, 45.0, 20.0);
    phys.model = presets::model("physical").unwrap();
    v.push(phys);
    let mut b = reference(8.0, 120.0, 20.0);
    b.operating_point.steer = Steer::Radius(12.0);
    v.push(b);
    let mut acc = reference(10.0, 250.0, 20.0);
    acc.operating_point.acceleration = 0.8;
    v.push(acc);
    let mut fjh = reference(10.0, 60.0, 20.0);
    fjh.model.shear_law = ShearLaw::Fjh;
    v.push(fjh);
    v
}

/// H1: scaled residual ≤ 1e-9 and the independent whole-vehicle balance ≤ 1e-6 m g.
#[test]
fn h1_residuals_and_balance_check() {
    for p in cases() {
        let s = solved(&p);
        assert_eq!(s.status, Status::Ok, "{p:?}");
        let mg = (p.vehicle.front.mass + p.vehicle.rear.mass) * 9.8;
        assert!(s.solver.residual_inf.unwrap() <= 1e-9, "{:?}", s.solver);
        assert!(
            s.solver.balance_check.unwrap() <= 1e-6 * mg,
            "{:?}",
            s.solver
        );
    }
}

/// H2: the joint force on the rear unit is −J seen from the front, and the cylinders' moments
/// are ±M_J: both units' yaw balances close with the reported outputs.
#[test]
fn h2_joint_action_reaction() {
    for p in cases()
        .into_iter()
        .filter(|p| p.operating_point.acceleration == 0.0)
    {
        let s = solved(&p);
        let v = &s.vehicle;
        let (j, j2) = (v.joint_force.unwrap(), v.joint_force_rear.unwrap());
        // Each unit's own in-plane force balance from the outputs (model §5.2 E_kx, E_ky): ground
        // forces, gravity, d'Alembert force and the joint force that unit receives (J on the
        // front, the reported rear-unit force on the rear), so the rear force is −J seen from
        // the front only if the rear unit balances with it.
        for (k, joint) in [(0, j), (1, j2)] {
            let u = &s.units[k];
            let (g, inertia) = (u.gravity_force, u.inertial_force.unwrap());
            let mut fx = g[0] + inertia[0] + joint[0];
            let mut fy = g[1] + inertia[1] + joint[1];
            for i in 0..2 {
                let f = s.tracks[2 * k + i].forces.unwrap();
                fx += f.lateral_force + f.bulldozing_force;
                fy += f.longitudinal_force - f.compaction_resistance;
            }
            let scale = p.vehicle.front.mass * 9.8;
            assert!(
                fx.abs() < 1e-8 * scale && fy.abs() < 1e-8 * scale,
                "unit {k}: {fx}, {fy}"
            );
        }
        // Yaw balance of each unit from the outputs (c_x0 = c_y0 = 0, a = 0 here).
        let lines = [-p.vehicle.track.gauge / 2.0, p.vehicle.track.gauge / 2.0];
        let m_j = v.steering_moment.unwrap();
        let (l1, l2) = (
            p.vehicle.front.joint_distance,
            p.vehicle.rear.joint_distance,
        );
        for k in 0..2 {
            let mut m = 0.0;
            for i in 0..2 {
                let f = s.tracks[2 * k + i].forces.unwrap();
                m += f.yaw_moment + f.bulldozing_moment - lines[i] * f.compaction_resistance;
            }
            let joint = if k == 0 {
                l1 * j[0] + m_j
            } else {
                -l2 * j2[0] - m_j
            };
            let scale = p.vehicle.front.mass * 9.8 * p.vehicle.track.contact_length;
            assert!((m + joint).abs() < 1e-8 * scale, "unit {k}: {}", m + joint);
        }
    }
}

/// H3: on level ground nothing depends on θ; paper preset: equal loads, e = 0.
#[test]
fn h3_level_ground_is_heading_independent() {
    for closure in [Closure::Lock, Closure::Diff] {
        let mut a = reference(0.0, 0.0, 20.0);
        a.model.closure = closure;
        let mut b = a;
        b.operating_point.heading = 137f64.to_radians();
        let (sa, sb) = (solved(&a), solved(&b));
        for (x, y) in sa.tracks.iter().zip(&sb.tracks) {
            let (fx, fy) = (x.forces.unwrap(), y.forces.unwrap());
            assert!(
                (fx.tractive_force - fy.tractive_force).abs()
                    <= 1e-9 * fx.tractive_force.abs().max(1.0)
            );
            assert!(
                (fx.lateral_force - fy.lateral_force).abs()
                    <= 1e-9 * fx.lateral_force.abs().max(1.0)
            );
            assert_eq!(x.vertical_load, y.vertical_load);
            assert_eq!(x.pressure.unwrap().offset, 0.0);
        }
        for k in 0..2 {
            let n = sa.units[k].normal_load;
            assert!((sa.tracks[2 * k].vertical_load - n / 2.0).abs() < 1e-9 * n);
            assert!((sa.tracks[2 * k + 1].vertical_load - n / 2.0).abs() < 1e-9 * n);
        }
        assert!((sa.vehicle.radius.unwrap() - sb.vehicle.radius.unwrap()).abs() < 1e-12);
    }
}

/// H4: a right turn is the mirror image of the left turn at the same θ (model §2.6): lateral
/// quantities and yaw moments flip, inner/outer and tractive forces are kept. A lateral CG
/// offset is mirrored too.
#[test]
fn h4_mirror_symmetry() {
    for (alpha, theta) in [(10.0, 60.0), (15.0, 230.0), (0.0, 0.0)] {
        let mut left = reference(alpha, theta, 20.0);
        left.vehicle.front.cg_lateral_offset = 0.05;
        left.model.closure = Closure::Diff;
        let mut right = left;
        right.operating_point.turn = Turn::Right;
        right.vehicle.front.cg_lateral_offset = -0.05;
        let (l, r) = (solved(&left), solved(&right));
        assert_eq!(l.status, r.status);
        let eq = |a: f64, b: f64| (a - b).abs() <= 1e-9 * (1.0 + a.abs());
        assert!(eq(
            l.vehicle.articulation.unwrap(),
            -r.vehicle.articulation.unwrap()
        ));
        assert!(eq(
            l.vehicle.yaw_rate.unwrap(),
            -r.vehicle.yaw_rate.unwrap()
        ));
        assert!(eq(
            l.vehicle.steering_moment.unwrap(),
            -r.vehicle.steering_moment.unwrap()
        ));
        assert!(eq(
            l.vehicle.joint_force.unwrap()[0],
            -r.vehicle.joint_force.unwrap()[0]
        ));
        assert!(eq(
            l.vehicle.joint_force.unwrap()[1],
            r.vehicle.joint_force.unwrap()[1]
        ));
        assert!(eq(l.vehicle.radius.unwrap(), r.vehicle.radius.unwrap()));
        for (a, b) in l.tracks.iter().zip(&r.tracks) {
            let (fa, fb) = (a.forces.unwrap(), b.forces.unwrap());
            assert!(eq(a.vertical_load, b.vertical_load));
            assert!(eq(fa.tractive_force, fb.tractive_force));
            assert!(eq(fa.lateral_force, -fb.lateral_force));
            assert!(eq(fa.yaw_moment, -fb.yaw_moment));
            assert!(eq(
                fa.ic_lateral_offset.unwrap(),
                -fb.ic_lateral_offset.unwrap()
            ));
            assert!(eq(
                fa.resisting_moment.unwrap(),
                fb.resisting_moment.unwrap()
            ));
        }
        for (a, b) in l.units.iter().zip(&r.units) {
            assert!(eq(a.pressure_center[0], -b.pressure_center[0]));
            assert!(eq(a.side_slip.unwrap(), -b.side_slip.unwrap()));
        }
    }
}

/// H5: paper preset, a = 0: F_in − F_out = 2 N h tan α sin ψ / B and N c_y = −N h tan α cos ψ,
/// exact to 1e-9 relative, both units (ψ_2 = θ − β).
#[test]
fn h5_load_closed_form() {
    for alpha in [5.0, 15.0, 22.0f64] {
        for theta in [0.0, 40.0, 90.0, 150.0, 270.0, 333.0f64] {
            let p = reference(alpha, theta, 20.0);
            let s = solve(&p).unwrap();
            let ta = alpha.to_radians().tan();
            for k in 0..2 {
                let psi = (theta - if k == 1 { 20.0 } else { 0.0 }).to_radians();
                let n = s.units[k].normal_load;
                let h = 0.9;
                let d = s.tracks[2 * k].vertical_load - s.tracks[2 * k + 1].vertical_load;
                let want = 2.0 * n * h * ta * psi.sin() / 1.25;
                assert!(
                    (d - want).abs() <= 1e-9 * n,
                    "{alpha} {theta} unit {k}: {d} vs {want}"
                );
                let cy = s.units[k].pressure_center[1];
                assert!((n * cy + n * h * ta * psi.cos()).abs() <= 1e-9 * n);
            }
        }
    }
    // The paper's three stages: inner heavier exactly when sin ψ > 0.
    let s = solve(&reference(10.0, 90.0, 20.0)).unwrap();
    assert!(s.tracks[0].vertical_load > s.tracks[1].vertical_load);
    let s = solve(&reference(10.0, 270.0, 20.0)).unwrap();
    assert!(s.tracks[0].vertical_load < s.tracks[1].vertical_load);
}

/// H6: pressure styles at α = 20°, θ = 0 (model §8.1, corrected rear-unit values).
#[test]
fn h6_pressure_styles() {
    let s = solve(&reference(20.0, 0.0, 20.0)).unwrap();
    for t in &s.tracks[0..2] {
        let p = t.pressure.unwrap();
        assert_eq!(p.contact, Contact::RearTriangle);
        assert!((p.contact_length - 1.8673).abs() < 1e-4);
        assert!((p.rear - 23_863.4).abs() < 0.5, "{}", p.rear);
    }
    assert_eq!(s.units[0].style, Some(PressureStyle::III));
    let inner = s.tracks[2].pressure.unwrap();
    assert_eq!(inner.contact, Contact::RearTriangle);
    assert!((inner.offset + 0.3711).abs() < 1e-4);
    assert!((inner.contact_length - 1.7367).abs() < 1e-4);
    assert!((inner.rear - 17_548.3).abs() < 0.5, "{}", inner.rear);
    let outer = s.tracks[3].pressure.unwrap();
    assert_eq!(outer.contact, Contact::Trapezoid);
    assert!((outer.offset + 0.2638).abs() < 1e-4);
    assert!(
        (outer.front - 1924.5).abs() < 0.5 && (outer.rear - 21_122.6).abs() < 0.5,
        "{outer:?}"
    );
    assert_eq!(s.units[1].style, Some(PressureStyle::II));
    assert!(s.warnings.contains(&Warning::PartialContact));
}

/// The Steeds equilibrium of a narrow single unit, by bisection on the IC offset `a`:
/// `B F_y(a) = 2 |M_c(a)|`. Returns `F_o`.
fn steeds_equilibrium(mu: f64, w: f64, l: f64, b: f64) -> f64 {
    let f = w / 2.0;
    let fy = |a: f64| mu * f * (2.0 * a / l) * (l / (2.0 * a)).asinh();
    let mc = |a: f64| {
        (mu * f / l) * ((l / 2.0) * (a * a + l * l / 4.0).sqrt() - a * a * (l / (2.0 * a)).asinh())
    };
    let g = |a: f64| b * fy(a) - 2.0 * mc(a);
    let (mut lo, mut hi) = (1e-9, 10.0 * l);
    for _ in 0..200 {
        let mid = 0.5 * (lo + hi);
        if g(mid) > 0.0 { hi = mid } else { lo = mid }
    }
    fy(0.5 * (lo + hi))
}

/// H7: the single-unit solver equals Steeds' closed-form equilibrium (5e-3 relative) and tends
/// to Wong's simplified μ1 W L/(4B): within 0.3 % at B/L = 5, 1.6 % at 2, 17 % below at 0.65.
#[test]
fn h7_single_unit_wong_limit() {
    for (ratio, cf, wong_tol) in [
        (0.65, 3190.49, 0.17),
        (2.0, 1230.46, 0.016),
        (5.0, 499.02, 0.003),
    ] {
        let b = ratio * 1.9;
        let s = solve_single_unit(&common::single_unit(b, 0.01, 10.0, ShearLaw::Coulomb)).unwrap();
        let fo = s.tracks[1].friction.fy;
        let eq = steeds_equilibrium(0.5, 20_000.0, 1.9, b);
        assert!(
            (eq - cf).abs() < 0.05,
            "closed-form equilibrium {eq} vs {cf}"
        );
        assert!((fo - eq).abs() <= 5e-3 * eq, "solver {fo} vs Steeds {eq}");
        let wong = 0.5 * 20_000.0 * 1.9 / (4.0 * b);
        assert!(
            fo < wong && (wong - fo) / wong <= wong_tol + 1e-3,
            "B/L {ratio}: {fo} vs {wong}"
        );
    }
    // With internal resistance: F_T,o/i = μ2 W/2 ± μ1 W L/(4B) as B/L → ∞.
    let mut u = common::single_unit(5.0 * 1.9, 0.01, 10.0, ShearLaw::Coulomb);
    u.mu2 = 0.05;
    let s = solve_single_unit(&u).unwrap();
    let w = 20_000.0;
    let wong = 0.5 * w * 1.9 / (4.0 * 9.5);
    assert!(
        (s.tractive_force[1] - (0.05 * w / 2.0 + wong)).abs() < 0.005 * (0.05 * w / 2.0 + wong)
    );
    assert!((s.tractive_force[0] - (0.05 * w / 2.0 - wong)).abs() < 0.005 * wong);
}

/// H8: Coulomb, centripetal off: single-unit forces do not depend on R or v.
#[test]
fn h8_steeds_radius_independence() {
    let base =
        solve_single_unit(&common::single_unit(1.25, 0.62, 10.0, ShearLaw::Coulomb)).unwrap();
    for r in [3.0, 5.0, 20.0, 50.0] {
        for v in [0.5, 2.0, 8.0] {
            let mut u = common::single_unit(1.25, 0.62, r, ShearLaw::Coulomb);
            u.speed = v;
            let s = solve_single_unit(&u).unwrap();
            for i in 0..2 {
                let (a, b) = (s.tracks[i].friction, base.tracks[i].friction);
                for (x, y) in [(a.fx, b.fx), (a.fy, b.fy), (a.m_ic, b.m_ic)] {
                    assert!(
                        (x - y).abs() <= 1e-9 * y.abs().max(1.0),
                        "R {r} v {v}: {x} vs {y}"
                    );
                }
            }
        }
    }
}

/// H9: with FJH shear the turning resistance moment falls monotonically with R, with the
/// prototype's values (model §8.1: 6102, 5736, 4885, 3647, 2004 N m, printed to 1 N m). The
/// spec names W and B only; the values are those of the vehicle's own track width b = 0.62 m
/// (the narrow b = 0.01 of H7 gives 5578 … 1592 N m).
#[test]
fn h9_wong_chiang_trend() {
    let mut last = f64::INFINITY;
    for (r, want) in [
        (3.0, 6102.0),
        (5.0, 5736.0),
        (10.0, 4885.0),
        (20.0, 3647.0),
        (50.0, 2004.0),
    ] {
        let s = solve_single_unit(&common::single_unit(1.25, 0.62, r, ShearLaw::Fjh)).unwrap();
        assert_eq!(
            s.termination,
            slopesteer::model::solver::newton::Termination::Converged
        );
        let m: f64 = s.tracks.iter().map(|t| -t.friction.m_ic).sum();
        assert!(m < last, "R {r}: {m} !< {last}");
        assert!((m - want).abs() <= 0.5, "R {r}: {m} vs {want}");
        last = m;
    }
}

/// H10: monotonic effects (paper preset, LOCK, β = 20°).
#[test]
fn h10_monotonic_effects() {
    let theta = headings(30.0);
    // (a) amplitude of every F_T,i grows strictly with α.
    let mut last = [-1.0; 4];
    for alpha in [0.0, 5.0, 10.0, 15.0, 20.0] {
        let ft: Vec<[f64; 4]> = theta
            .iter()
            .map(|t| tractive(&solved(&reference(alpha, *t, 20.0))))
            .collect();
        for i in 0..4 {
            let amp = amplitude(&ft.iter().map(|f| f[i]).collect::<Vec<_>>());
            assert!(amp > last[i], "α {alpha}, track {i}: {amp} !> {}", last[i]);
            last[i] = amp;
        }
    }
    // (b) ΣF_T grows strictly with a at each θ.
    for t in [0.0, 90.0, 180.0, 270.0] {
        let mut prev = f64::NEG_INFINITY;
        for a in [0.0, 0.5, 1.0] {
            let mut p = reference(10.0, t, 20.0);
            p.operating_point.acceleration = a;
            let s = solved(&p).vehicle.total_tractive_force.unwrap();
            assert!(s > prev);
            prev = s;
        }
    }
    // (c) snow > sand > hard; wetter needs more, with compaction on.
    let mean = |soil: &str| {
        theta
            .iter()
            .map(|t| {
                let mut p = reference(10.0, *t, 20.0);
                p.terrain.soil = presets::soil(soil).unwrap();
                p.model.compaction = true;
                solved(&p).vehicle.total_tractive_force.unwrap()
            })
            .sum::<f64>()
    };
    assert!(mean("snow_us") > mean("dry_sand") && mean("dry_sand") > mean("hard_surface"));
    assert!(mean("sandy_loam_22") > mean("sandy_loam_15"));
    assert!(mean("clayey_soil_55") > mean("clayey_soil_38"));
}

/// H11: understeer on the reference cases and on level ground with c_y0 = 0.
#[test]
fn h11_understeer_reference_cases() {
    for closure in [Closure::Lock, Closure::Diff, Closure::Slip] {
        for beta in [5.0, 20.0, 35.0] {
            let mut p = reference(0.0, 0.0, beta);
            p.model.closure = closure;
            let s = solved(&p);
            assert!(s.vehicle.radius.unwrap() > s.vehicle.kinematic_radius.unwrap());
        }
        for r in [8.0, 10.0, 15.0] {
            let mut p = reference(0.0, 0.0, 20.0);
            p.model.closure = closure;
            p.operating_point.steer = Steer::Radius(r);
            let s = solved(&p);
            assert!(s.vehicle.articulation.unwrap() > s.vehicle.kinematic_articulation.unwrap());
        }
    }
    for theta in headings(30.0) {
        let s = solved(&reference(10.0, theta, 20.0));
        assert!(s.vehicle.understeer_ratio.unwrap() > 1.0);
    }
    // The spec's counter-example is reproduced, not hidden: DIFF, α = 20°, θ = 0°, β = 30°.
    let mut p = reference(20.0, 0.0, 30.0);
    p.model.closure = Closure::Diff;
    let ratio = solved(&p).vehicle.understeer_ratio.unwrap();
    assert!((ratio - 0.9986).abs() < 0.005, "{ratio}");
    // And the second: SLIP, α = 20°, θ = 330°, β = 30° gives 0.952.
    let mut p = reference(20.0, 330.0, 30.0);
    p.model.closure = Closure::Slip;
    let ratio = solved(&p).vehicle.understeer_ratio.unwrap();
    assert!((ratio - 0.952).abs() < 0.005, "{ratio}");
}

/// H12 at the solution, independently of the arm formulas: at `p_req` the cylinder forces,
/// applied at the front anchors along the lines to the rear anchors (model §6.4 geometry, built
/// here from the anchor coordinates), have the moment `M_J` about the joint; and their sum is
/// the reported net cylinder force `J − pin`.
#[test]
fn h12_required_pressure_reproduces_moment() {
    use std::f64::consts::PI;
    let mut checked = 0;
    for (theta, beta) in [(0.0, 20.0), (60.0, 20.0), (270.0, 30.0), (120.0, 10.0)] {
        let p = reference(10.0, theta, beta);
        let s = solved(&p);
        let st = &p.vehicle.steering;
        let h = s.vehicle.hydraulics.unwrap();
        let b = s.vehicle.articulation.unwrap();
        let m_j = s.vehicle.steering_moment.unwrap();
        let (sb, cb) = b.sin_cos();
        let mut moment = 0.0;
        let mut net = [0.0; 2];
        for (i, side) in [-1.0, 1.0].into_iter().enumerate() {
            let pf = [side * st.anchor_lateral, st.anchor_front];
            let q = [side * st.anchor_lateral, -st.anchor_rear];
            let pr = [cb * q[0] + sb * q[1], -sb * q[0] + cb * q[1]];
            let d = [pr[0] - pf[0], pr[1] - pf[1]];
            let len = d[0].hypot(d[1]);
            let u = [d[0] / len, d[1] / len];
            assert!((len - h.cylinder_lengths[i]).abs() < 1e-12);
            let cyl = if i == 0 { &st.left } else { &st.right };
            let piston = PI / 4.0 * cyl.bore * cyl.bore;
            let annulus = PI / 4.0 * (cyl.bore * cyl.bore - cyl.rod * cyl.rod);
            // Turn direction: inner (left) pulled on its rod side, outer pushed on its piston
            // side; the counter direction the other chambers.
            let f = match (h.turn_direction, i) {
                (true, 0) => h.pressure * annulus,
                (true, _) => -h.pressure * piston,
                (false, 0) => -h.pressure * piston,
                (false, _) => h.pressure * annulus,
            };
            let force = [f * u[0], f * u[1]];
            moment += pf[0] * force[1] - pf[1] * force[0];
            net = [net[0] + force[0], net[1] + force[1]];
        }
        assert!(
            (moment - m_j).abs() < 1e-9 * m_j.abs().max(1.0),
            "θ {theta}: {moment} vs {m_j}"
        );
        let j = s.vehicle.joint_force.unwrap();
        let pin = s.vehicle.pin_force.unwrap();
        for c in 0..2 {
            assert!((j[c] - pin[c] - net[c]).abs() < 1e-9 * j[c].abs().max(1.0));
        }
        checked += 1;
    }
    assert_eq!(checked, 4);
}

/// H13: doubling the quadrature points changes the forces by < 0.1 % (Coulomb and FJH).
#[test]
fn h13_quadrature_robustness() {
    for law in [ShearLaw::Coulomb, ShearLaw::Fjh] {
        let mut p = reference(10.0, 60.0, 20.0);
        p.model.shear_law = law;
        let run = |res: Resolution| {
            let o = SolveOptions {
                quadrature: Some(res),
                ..SolveOptions::default()
            };
            solve_with(&p, &o, None).unwrap().solution
        };
        let a = run(Resolution::REFERENCE);
        let b = run(Resolution {
            y_points: 128,
            x_points: 12,
        });
        for (x, y) in a.tracks.iter().zip(&b.tracks) {
            let (fx, fy) = (x.forces.unwrap(), y.forces.unwrap());
            for (u, v) in [
                (fx.lateral_force, fy.lateral_force),
                (fx.longitudinal_force, fy.longitudinal_force),
            ] {
                assert!(
                    (u - v).abs() <= 1e-3 * u.abs().max(v.abs()).max(100.0),
                    "{law:?}: {u} vs {v}"
                );
            }
        }
    }
}
