//! Reference tables RV-1 … RV-11 of model §8.2 (our prototype's numbers, not the paper's), to the
//! tolerance stated there: 0.5 % relative or 5 N / 5 N m / 0.005 m, whichever is larger.

mod common;
use common::*;
use slopesteer::model::solver::single_unit::solve_single_unit;
use slopesteer::model::*;

/// RV-1: loads of the front unit at α = 15° (exact).
#[test]
fn rv1_front_unit_loads() {
    let rows = [
        (
            0.0,
            14_199.1,
            14_199.1,
            -0.2412,
            (2874.0, 21_233.0),
            (2874.0, 21_233.0),
        ),
        (
            90.0,
            19_677.8,
            8_720.4,
            0.0,
            (16_704.0, 16_704.0),
            (7_403.0, 7_403.0),
        ),
        (
            180.0,
            14_199.1,
            14_199.1,
            0.2412,
            (21_233.0, 2874.0),
            (21_233.0, 2874.0),
        ),
        (
            270.0,
            8_720.4,
            19_677.8,
            0.0,
            (7_403.0, 7_403.0),
            (16_704.0, 16_704.0),
        ),
    ];
    for (theta, f_in, f_out, e, qi, qo) in rows {
        let s = solved(&reference(15.0, theta, 20.0));
        let u = &s.units[0];
        assert!((u.normal_load - 28_398.2).abs() < 0.05, "N");
        assert!((u.pressure_center[0].hypot(u.pressure_center[1]) - 0.241154).abs() < 1e-6);
        let [ti, to] = [&s.tracks[0], &s.tracks[1]];
        assert!(
            (ti.vertical_load - f_in).abs() < 0.05,
            "{theta}: F_in {}",
            ti.vertical_load
        );
        assert!(
            (to.vertical_load - f_out).abs() < 0.05,
            "{theta}: F_out {}",
            to.vertical_load
        );
        for (t, q) in [(ti, qi), (to, qo)] {
            let p = t.pressure.unwrap();
            assert!((p.offset - e).abs() < 5e-5, "{theta}: e {}", p.offset);
            assert!(
                (p.front - q.0).abs() < 0.5 && (p.rear - q.1).abs() < 0.5,
                "{theta}: {p:?}"
            );
        }
    }
}

/// RV-2: sinkage, wedge resistance and compaction at p̄ = 12 053.6 Pa, b = 0.62.
#[test]
fn rv2_sinkage_wedge_compaction() {
    use slopesteer::model::physics::soil::*;
    let rows = [
        ("dry_sand", 0.01224, 73.38, 45.61, 43.55),
        ("snow_us", 0.17080, 759.4, 587.96, 490.9),
        ("sandy_loam_15", 0.00099, 9.50, 5.83, 4.37),
        ("sandy_loam_22", 0.00108, 11.35, 6.16, 6.73),
        ("clayey_soil_38", 0.00029, 3.72, 2.97, 1.42),
        ("clayey_soil_55", 0.00126, 7.73, 6.25, 5.55),
    ];
    for (name, z, rb, rankine, rc) in rows {
        let s = presets::soil(name).unwrap();
        let k_eq = equivalent_modulus(&s, 0.62, 1.9);
        let z0 = sinkage(&s, k_eq, 12_053.6);
        assert!((z0 - z).abs() <= 0.005 * z + 5e-6, "{name}: z0 {z0}");
        let got = bulldozing_per_length(&s, z0);
        assert!((got - rb).abs() <= 0.005 * rb, "{name}: R'_b {got}");
        let mut s0 = s;
        s0.shoe_friction_angle = 0.0;
        let got = bulldozing_per_length(&s0, z0);
        assert!(
            (got - rankine).abs() <= 0.005 * rankine,
            "{name}: Rankine {got}"
        );
        let got = compaction_resistance(&s, 0.62, k_eq, z0);
        assert!((got - rc).abs() <= 0.005 * rc, "{name}: R_c {got}");
    }
}

/// RV-3: articulated vehicle on level ground, β = 20°, LOCK and DIFF.
#[test]
fn rv3_level_ground_lock_and_diff() {
    struct Row {
        closure: Closure,
        r: [f64; 2],
        y: [f64; 2],
        lambda: [f64; 4],
        j: [f64; 2],
        m_j: f64,
        ft: [f64; 4],
        fx: [f64; 4],
        m_ic: [f64; 4],
    }
    let rows = [
        Row {
            closure: Closure::Lock,
            r: [12.881, 12.869],
            y: [0.423, -0.514],
            lambda: [13.027; 4],
            j: [5476.0, -1005.0],
            m_j: 1153.0,
            ft: [6585.0, -4110.0, 5411.0, -3257.0],
            fx: [-2480.0, -2868.0, 2460.0, 2899.0],
            m_ic: [-7483.0, -5835.0, -6519.0, -5039.0],
        },
        Row {
            closure: Closure::Diff,
            r: [11.700, 11.693],
            y: [0.239, -0.285],
            lambda: [11.094, 12.344, 11.094, 12.344],
            j: [3696.0, -607.0],
            m_j: 678.0,
            ft: [1039.0, 1039.0, 959.0, 959.0],
            fx: [-1812.0, -1812.0, 1804.0, 1804.0],
            m_ic: [-4040.0, -4040.0, -3446.0, -3446.0],
        },
    ];
    for row in rows {
        let mut p = reference(0.0, 0.0, 20.0);
        p.model.closure = row.closure;
        let s = solved(&p);
        assert_eq!(s.status, Status::Ok);
        assert_close(s.vehicle.kinematic_radius.unwrap(), 10.208, 0.0005, "R_kin");
        assert_close(s.vehicle.radius.unwrap(), row.r[0], 0.005, "R_1");
        assert_close(s.vehicle.rear_radius.unwrap(), row.r[1], 0.005, "R_2");
        for k in 0..2 {
            let y = s.units[k].turning_centre.unwrap()[1];
            assert_close(y, row.y[k], 0.005, "Y_k");
        }
        let omega = s.vehicle.yaw_rate.unwrap();
        for i in 0..4 {
            let f = s.tracks[i].forces.unwrap();
            assert_close(f.belt_speed / omega, row.lambda[i], 0.005, "lambda");
            assert_close(f.tractive_force, row.ft[i], 5.0, "F_T");
            assert_close(f.lateral_force, row.fx[i], 5.0, "F_x");
            assert_close(-f.resisting_moment.unwrap(), row.m_ic[i], 5.0, "M_IC");
        }
        let j = s.vehicle.joint_force.unwrap();
        assert_close(j[0], row.j[0], 5.0, "J_x");
        assert_close(j[1], row.j[1], 5.0, "J_y");
        assert_close(s.vehicle.steering_moment.unwrap(), row.m_j, 5.0, "M_J");
    }
}

/// The Steeds closed form for one narrow track (model §4.4): |F_y| and |M_c| at IC offset `a`.
fn steeds(mu: f64, f: f64, l: f64, a: f64) -> (f64, f64) {
    let fy = mu * f * (2.0 * a / l) * (l / (2.0 * a)).asinh();
    let mc =
        (mu * f / l) * ((l / 2.0) * (a * a + l * l / 4.0).sqrt() - a * a * (l / (2.0 * a)).asinh());
    (fy, mc)
}

/// RV-4 (and H7): single unit, W = 20 kN, μ1 = 0.5, L = 1.9, narrow track (b = 0.01).
#[test]
fn rv4_single_unit_matches_table_and_steeds() {
    let rows = [
        (0.65, 3190.5, 3846.2, 0.3536, 3098.3),
        (2.0, 1230.5, 1250.0, 0.0712, 2425.5),
        (5.0, 499.0, 500.0, 0.0211, 2380.9),
    ];
    for (ratio, f_o, wong, a, m_r) in rows {
        let s = solve_single_unit(&common::single_unit(
            ratio * 1.9,
            0.01,
            10.0,
            ShearLaw::Coulomb,
        ))
        .unwrap();
        assert_eq!(
            s.termination,
            slopesteer::model::solver::newton::Termination::Converged
        );
        let fo = s.tracks[1].friction.fy;
        let fi = s.tracks[0].friction.fy;
        assert_close(fo, f_o, 0.5, "F_o");
        assert!((fo + fi).abs() < 1e-6, "F_o = −F_i");
        // Wong's simplified result μ1 W L/(4B) is the limit B/L → ∞: the solver's F_o is
        // below it by 17 % at B/L = 0.65, 1.6 % at 2 and 0.2 % at 5 (spec H7).
        let wong_formula = 0.5 * 20_000.0 * 1.9 / (4.0 * ratio * 1.9);
        assert!((wong_formula - wong).abs() < 0.1, "table column");
        let below = (wong_formula - fo) / wong_formula;
        let want_below = (wong - f_o) / wong;
        assert!(fo < wong_formula, "B/L {ratio}: {fo}");
        assert!(
            (below - want_below).abs() < 2e-4,
            "B/L {ratio}: {below} vs {want_below}"
        );
        assert_close(s.ic_lateral_offset[1], a, 5e-5, "IC offset a");
        assert_close(-s.tracks[1].friction.m_ic, m_r, 0.5, "M_r");
        // H7: the Steeds closed form with the solver's own IC offset, to 5e-3 relative.
        let (fy, _) = steeds(0.5, 10_000.0, 1.9, s.ic_lateral_offset[1].abs());
        assert!((fo - fy).abs() <= 5e-3 * fy, "Steeds: {fo} vs {fy}");
    }
}

/// RV-5: the single reference point.
#[test]
fn rv5_reference_point() {
    let s = solved(&reference(10.0, 60.0, 20.0));
    assert_eq!(s.status, Status::Ok);
    assert_close(s.vehicle.radius.unwrap(), 12.5422, 0.005, "R_1");
    assert_close(s.units[0].turning_centre.unwrap()[1], -0.0699, 0.005, "Y_1");
    let omega = s.vehicle.yaw_rate.unwrap();
    assert_close(
        s.tracks[0].forces.unwrap().belt_speed / omega,
        12.7647,
        0.005,
        "lambda",
    );
    let j = s.vehicle.joint_force.unwrap();
    assert_close(j[0], 4782.4, 5.0, "J_x");
    assert_close(j[1], -1345.7, 5.0, "J_y");
    assert_close(s.vehicle.steering_moment.unwrap(), 3249.4, 5.0, "M_J");
    for (got, want) in tractive(&s).iter().zip([8421.4, -3075.4, 6242.6, -1406.0]) {
        assert_close(*got, want, 5.0, "F_T");
    }
    // Spec §8.2 additions: cylinder force and pin load at p_req, side slips.
    let pin = s.vehicle.pin_force.unwrap();
    assert_close(pin[0], 4344.5, 5.0, "pin x");
    assert_close(pin[1], -3829.4, 5.0, "pin y");
    assert_close(
        s.units[0].side_slip.unwrap().to_degrees(),
        -0.32,
        0.01,
        "δ_1",
    );
    assert_close(
        s.units[1].side_slip.unwrap().to_degrees(),
        -3.99,
        0.01,
        "δ_2",
    );
}

/// RV-5 with the 256 × 16 quadrature: the same values within 0.3 N (plus the table's rounding).
#[test]
fn rv5_fine_quadrature_agrees() {
    use slopesteer::model::physics::friction::quadrature::Resolution;
    let p = reference(10.0, 60.0, 20.0);
    let fine = SolveOptions {
        quadrature: Some(Resolution {
            y_points: 256,
            x_points: 16,
        }),
        ..SolveOptions::default()
    };
    let q = solve_with(&p, &fine, None).unwrap().solution;
    let c = solved(&p);
    for (a, b) in tractive(&q).iter().zip(tractive(&c)) {
        assert!((a - b).abs() < 0.3, "{a} vs {b}");
    }
}

fn sweep_theta(p: Problem, step: f64) -> Vec<Solution> {
    headings(step)
        .into_iter()
        .map(|t| {
            let mut q = p;
            q.operating_point.heading = t.to_radians();
            solved(&q)
        })
        .collect()
}

/// RV-6: θ-sweeps at β = 20°, LOCK, 30° steps.
#[test]
fn rv6_heading_sweeps() {
    let rows = [
        (0.0, 0.0, 0.0, 4629.0, (14_700.0, 14_700.0)),
        (5.0, 2378.0, 3486.0, 4550.0, (12_799.0, 16_489.0)),
        (10.0, 5578.0, 6355.0, 4331.0, (10_801.0, 18_152.0)),
        (15.0, 9151.0, 9046.0, 3985.0, (8_720.0, 19_678.0)),
        (20.0, 12_554.0, 11_632.0, 3506.0, (6_574.0, 21_053.0)),
    ];
    for (alpha, amp1, amp2, mean, fz) in rows {
        let sols = sweep_theta(reference(alpha, 0.0, 20.0), 30.0);
        let ft: Vec<[f64; 4]> = sols.iter().map(tractive).collect();
        let f1: Vec<f64> = ft.iter().map(|f| f[0]).collect();
        let f2: Vec<f64> = ft.iter().map(|f| f[1]).collect();
        let sum: f64 = ft.iter().map(|f| f.iter().sum::<f64>()).sum::<f64>() / ft.len() as f64;
        assert_close(amplitude(&f1), amp1, 5.0, "amp F_T,1");
        assert_close(amplitude(&f2), amp2, 5.0, "amp F_T,2");
        assert_close(sum, mean, 5.0, "mean ΣF_T");
        let fz1: Vec<f64> = sols.iter().map(|s| s.tracks[0].vertical_load).collect();
        let lo = fz1.iter().cloned().fold(f64::MAX, f64::min);
        let hi = fz1.iter().cloned().fold(f64::MIN, f64::max);
        assert_close(lo, fz.0, 5.0, "F_z,1 min");
        assert_close(hi, fz.1, 5.0, "F_z,1 max");
    }
}

/// RV-6 at α = 10°, 15° steps: extremes, and the single-point table.
#[test]
fn rv6_alpha10_extremes_and_points() {
    let sols = sweep_theta(reference(10.0, 0.0, 20.0), 15.0);
    let th = headings(15.0);
    let argmax = |v: &[f64]| {
        let i = (0..v.len()).max_by(|a, b| v[*a].total_cmp(&v[*b])).unwrap();
        (v[i], th[i])
    };
    let argmin = |v: &[f64]| {
        let i = (0..v.len()).min_by(|a, b| v[*a].total_cmp(&v[*b])).unwrap();
        (v[i], th[i])
    };
    let col = |k: usize| sols.iter().map(|s| tractive(s)[k]).collect::<Vec<_>>();
    let (f1, f2) = (col(0), col(1));
    let (mx, at) = argmax(&f1);
    assert_close(mx, 8421.0, 5.0, "F_T,1 max");
    assert_eq!(at, 60.0);
    let (mn, at) = argmin(&f1);
    assert_close(mn, 2702.0, 5.0, "F_T,1 min");
    assert_eq!(at, 165.0);
    let (mx, at) = argmax(&f2);
    assert_close(mx, 488.0, 5.0, "F_T,2 max");
    assert_eq!(at, 330.0);
    let (mn, at) = argmin(&f2);
    assert_close(mn, -5868.0, 5.0, "F_T,2 min");
    assert_eq!(at, 195.0);
    let mj: Vec<f64> = sols
        .iter()
        .map(|s| s.vehicle.steering_moment.unwrap())
        .collect();
    assert_close(argmin(&mj).0, -1271.0, 5.0, "M_J min");
    assert_close(argmax(&mj).0, 3425.0, 5.0, "M_J max");
    let r: Vec<f64> = sols.iter().map(|s| s.vehicle.radius.unwrap()).collect();
    assert_close(argmin(&r).0, 12.02, 0.005, "R_1 min");
    assert_close(argmax(&r).0, 13.05, 0.005, "R_1 max");

    let mut diff = reference(10.0, 0.0, 20.0);
    diff.model.closure = Closure::Diff;
    let d = sweep_theta(diff, 15.0);
    let d1: Vec<f64> = d.iter().map(|s| tractive(s)[0]).collect();
    let (mx, at) = argmax(&d1);
    assert_close(mx, 3187.0, 5.0, "DIFF front max");
    assert_eq!(at, 345.0);
    let (mn, at) = argmin(&d1);
    assert_close(mn, -1358.0, 5.0, "DIFF front min");
    assert_eq!(at, 165.0);

    let points = [
        (0.0, [7206.0, 6.0, 5592.0, 588.0], 1556.0),
        (90.0, [6991.0, -4003.0, 5167.0, -2330.0], 3373.0),
        (180.0, [2891.0, -5703.0, 2106.0, -4078.0], 451.0),
        (270.0, [4740.0, -2371.0, 4395.0, -3873.0], -1177.0),
    ];
    for (theta, ft, m_j) in points {
        let s = solved(&reference(10.0, theta, 20.0));
        for (g, w) in tractive(&s).iter().zip(ft) {
            assert_close(*g, w, 5.0, "F_T point");
        }
        assert_close(s.vehicle.steering_moment.unwrap(), m_j, 5.0, "M_J point");
    }
}

/// RV-7: ΣF_T with acceleration (α = 10°, LOCK).
#[test]
fn rv7_acceleration() {
    let rows = [
        (0.0, [13_392.0, 5_826.0, -4_784.0, 2_891.0]),
        (0.5, [16_002.0, 8_543.0, -1_916.0, 5_626.0]),
        (1.0, [18_584.0, 11_210.0, 915.0, 8_332.0]),
    ];
    for (a, sums) in rows {
        for (theta, want) in [0.0, 90.0, 180.0, 270.0].into_iter().zip(sums) {
            let mut p = reference(10.0, theta, 20.0);
            p.operating_point.acceleration = a;
            let s = solved(&p);
            assert_eq!(s.status, Status::Ok);
            assert_close(s.vehicle.total_tractive_force.unwrap(), want, 5.0, "ΣF_T");
        }
    }
}

/// RV-8: θ-mean of ΣF_T by soil, compaction off and on (α = 10°, β = 20°, 30° steps).
#[test]
fn rv8_soils() {
    let soils = [
        ("hard_surface", 4305.5, 4305.5),
        ("dry_sand", 4331.2, 4488.6),
        ("snow_us", 4569.0, 6345.8),
        ("sandy_loam_15", 4308.7, 4324.5),
        ("sandy_loam_22", 4309.9, 4340.1),
        ("clayey_soil_38", 4306.7, 4311.9),
        ("clayey_soil_55", 4308.1, 4328.2),
    ];
    for (name, off, on) in soils {
        for (compaction, want) in [(false, off), (true, on)] {
            let mut p = reference(10.0, 0.0, 20.0);
            p.terrain.soil = presets::soil(name).unwrap();
            p.model.compaction = compaction;
            let sols = sweep_theta(p, 30.0);
            let mean = sols
                .iter()
                .map(|s| s.vehicle.total_tractive_force.unwrap())
                .sum::<f64>()
                / sols.len() as f64;
            // To the table's printed precision (0.1 N): the compaction-off soils differ by a
            // few N, which a 0.5 % tolerance (±21 N) could not tell apart.
            assert!(
                (mean - want).abs() <= 0.05 + 1e-9,
                "{name} (compaction {compaction}): {mean} vs {want}"
            );
        }
    }
}

/// RV-9: mode B on level ground, and mode A at the articulation limit.
#[test]
fn rv9_mode_b_and_limit() {
    for (r, lock, diff, kin, mj) in [
        (10.0, 25.593, 23.317, 20.408, Some((1162.0, 673.0))),
        (15.0, 17.221, 15.659, 13.686, None),
    ] {
        for (closure, want) in [(Closure::Lock, lock), (Closure::Diff, diff)] {
            let mut p = reference(0.0, 0.0, 20.0);
            p.operating_point.steer = Steer::Radius(r);
            p.model.closure = closure;
            let s = solved(&p);
            assert_eq!(s.status, Status::Ok, "R = {r}");
            assert_close(
                s.vehicle.articulation.unwrap().to_degrees(),
                want,
                0.005,
                "β",
            );
            assert_close(
                s.vehicle.kinematic_articulation.unwrap().to_degrees(),
                kin,
                0.0005,
                "β_kin",
            );
            assert!((s.vehicle.radius.unwrap() - r).abs() < 1e-9);
            if let Some((l, d)) = mj {
                let want = if closure == Closure::Lock { l } else { d };
                assert_close(s.vehicle.steering_moment.unwrap(), want, 5.0, "M_J");
            }
        }
    }
    for (closure, r1) in [(Closure::Lock, 7.204), (Closure::Diff, 6.549)] {
        let mut p = reference(0.0, 0.0, 35.0);
        p.model.closure = closure;
        let s = solved(&p);
        assert_eq!(s.status, Status::Ok);
        assert_close(s.vehicle.radius.unwrap(), r1, 0.005, "R_1 at 35°");
        assert_close(
            s.vehicle.kinematic_radius.unwrap(),
            5.709,
            0.0005,
            "R_kin at 35°",
        );
    }
}

/// RV-10: sensitivity of the θ-amplitude of F_T,1 to h, L and b (LOCK, α = 10°, 30° steps),
/// and the paper's ranking h > L > b (P8).
#[test]
fn rv10_sensitivity_ranking() {
    let amp = |f: &dyn Fn(&mut Problem)| {
        let mut p = reference(10.0, 0.0, 20.0);
        f(&mut p);
        let v: Vec<f64> = sweep_theta(p, 30.0)
            .iter()
            .map(|s| tractive(s)[0])
            .collect();
        amplitude(&v)
    };
    let mut elasticity = Vec::new();
    for (values, want, set) in [
        ([0.7, 0.9, 1.1], [5332.0, 5578.0, 5929.0], 0usize),
        ([1.7, 1.9, 2.1], [5624.0, 5578.0, 5533.0], 1),
        ([0.50, 0.62, 0.75], [5625.0, 5578.0, 5523.0], 2),
    ] {
        let mut got = [0.0; 3];
        for k in 0..3 {
            let x = values[k];
            got[k] = amp(&|p: &mut Problem| match set {
                0 => {
                    p.vehicle.front.cg_height = x;
                    p.vehicle.rear.cg_height = x;
                }
                1 => p.vehicle.track.contact_length = x,
                _ => p.vehicle.track.width = x,
            });
            assert_close(got[k], want[k], 5.0, "amplitude");
        }
        let e = ((got[2] - got[0]) / got[1]) / ((values[2] - values[0]) / values[1]);
        elasticity.push(e.abs());
    }
    assert!(
        elasticity[0] > elasticity[1] && elasticity[1] > elasticity[2],
        "{elasticity:?}"
    );
}

/// RV-11: approach to sliding at θ = 90°, β = 2·atan(1.8/10).
#[test]
fn rv11_approach_to_sliding() {
    let beta = (2.0 * (1.8f64 / 10.0).atan()).to_degrees();
    let rows = [
        (15.0, 12.98, -0.28, -1.31, -5.9),
        (18.0, 13.45, -0.45, -1.62, -7.1),
        (20.0, 14.14, -0.57, -1.98, -8.2),
        (22.0, 15.75, -0.71, -2.66, -10.0),
        (24.0, 21.53, -0.87, -4.83, -13.3),
        (25.0, 36.47, -1.00, -10.2, -16.4),
        (26.0, 142.8, -1.51, -47.7, -19.6),
    ];
    for (alpha, r1, y1, y2, d2) in rows {
        let s = solved(&reference(alpha, 90.0, beta));
        assert_close(s.vehicle.radius.unwrap(), r1, 0.005, "R_1");
        assert_close(s.units[0].turning_centre.unwrap()[1], y1, 0.005, "Y_1");
        assert_close(s.units[1].turning_centre.unwrap()[1], y2, 0.005, "Y_2");
        assert_close(s.units[1].side_slip.unwrap().to_degrees(), d2, 0.05, "δ_2");
        assert!(
            s.warnings.contains(&Warning::FullLateralSkid),
            "{alpha}: {:?}",
            s.warnings
        );
        let want = if alpha >= 25.0 {
            Status::Slide
        } else {
            Status::Ok
        };
        assert_eq!(s.status, want, "α = {alpha}");
    }
}
