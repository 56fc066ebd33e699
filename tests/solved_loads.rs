//! Statuses from solved loads, missed roots and the two-roots rule (model §5.6), and the rigid
//! surface's shear strength (model §7.4): regression cases from a census of random valid
//! requests (`cargo run --release --example census_dump`), pinned by their inputs.

use slopesteer::model::solver::equilibrium::EquilibriumSystem;
mod common;

use slopesteer::model::solver::newton::{self, Termination};
use slopesteer::model::*;
use slopesteer::wire::solve::parse_solve_request;

fn problem(json: &str) -> Problem {
    parse_solve_request(json.as_bytes()).expect("valid request")
}

fn converged(s: &Solution) -> bool {
    s.solver.termination == Some(Termination::Converged)
}

/// Whether the loads at the solver's kinematic start tip a track (a load ≤ 0).
fn start_tips(p: &Problem) -> bool {
    let s = EquilibriumSystem::new(p);
    let li = s.load_inputs(&s.kinematic_state());
    (0..2).any(|k| {
        s.units[k]
            .loads(s.g_normal, li.f[k], li.joint[k])
            .track_loads
            .iter()
            .any(|f| !(*f > 0.0))
    })
}

/// High CGs on slopes, with a speed (centripetal loads), an acceleration or joint load transfer:
/// the loads at the kinematic start tip a track, but they move with the unknowns, and the turn
/// holds with every load positive at its solution. (These answered `tip_lateral` and
/// `tip_pitch` from the start's loads before any solve.)
#[test]
fn tips_are_judged_at_the_solution_where_loads_move() {
    for (what, json) in [
        (
            "high speed, 26° slope, heavy front",
            r#"{"model": {"azimuth_mode": "exact", "bulldozing": true, "closure": "diff", "compaction": false, "preset": "physical", "shear_law": "fjh"}, "operating_point": {"acceleration_m_per_s2": 0.0, "articulation_deg": 24.76961448407172, "heading_deg": -228.6314995348281, "speed_m_per_s": 9.977052900216378, "turn": "left"}, "terrain": {"slope_deg": 26.27208908629121, "soil": {"preset": "heavy_clay_25"}}, "vehicle": {"front": {"cg_height_m": 1.2979571513661552, "joint_distance_m": 1.2359056642666644, "mass_kg": 12261.047468422745}, "preset": "compact", "rear": {"cg_lateral_offset_m": -0.3837819712288714, "cg_longitudinal_offset_m": 0.20185402259808516, "joint_distance_m": 2.1190649456637543}, "track": {"contact_length_m": 1.6, "gauge_m": 2.1429980480707713, "width_m": 0.6272009745623383}}}"#,
        ),
        (
            "CGs near 3 m, accelerating",
            r#"{"model": {"closure": "lock", "preset": "physical", "shear_law": "coulomb"}, "operating_point": {"acceleration_m_per_s2": 2.222268203134931, "articulation_deg": 22.760335096125182, "heading_deg": 516.4245614127083, "speed_m_per_s": 5.600036333382321, "turn": "left"}, "terrain": {"slope_deg": 9.222318366130189, "soil": {"preset": "sandy_loam_michigan_23"}}, "vehicle": {"front": {"cg_height_m": 2.903914565016837, "cg_lateral_offset_m": 0.0513339832773058, "joint_distance_m": 1.0418039693908896}, "joint": {"height_m": 0.4131925383206365, "max_articulation_deg": 88.03833638830251}, "preset": "compact", "rear": {"cg_height_m": 2.5446423331865526, "joint_distance_m": 1.9133857372840644, "mass_kg": 10925.981884256917}, "track": {"contact_length_m": 1.6, "gauge_m": 1.2, "width_m": 0.9513351833300994}}}"#,
        ),
        (
            "joint load transfer, accelerating",
            r#"{"model": {"bulldozing": false, "closure": "lock", "compaction": false, "joint_load_transfer": true, "preset": "paper", "shear_law": "fjh"}, "operating_point": {"acceleration_m_per_s2": 1.5030305524614533, "heading_deg": 674.9393820664991, "radius_m": 4037.566066703926, "speed_m_per_s": 4.929351408483555, "turn": "left"}, "terrain": {"slope_deg": 17.935992410993975, "soil": {"preset": "dry_sand", "track_friction_coefficient": 0.5418333331697501}}, "vehicle": {"front": {"cg_longitudinal_offset_m": -0.6259158231999543, "joint_distance_m": 3.0715805134176533, "mass_kg": 2295.650750142379}, "joint": {"height_m": 1.5382647361887551, "max_articulation_deg": 19.99728840642301}, "preset": "bv206_class", "rear": {"cg_lateral_offset_m": -0.14212438984121634, "cg_longitudinal_offset_m": 0.4525922866384004, "joint_distance_m": 1.196811511231872}, "track": {"contact_length_m": 1.9, "gauge_m": 1.25, "width_m": 0.23892501790311527}}}"#,
        ),
    ] {
        let p = problem(json);
        let fixed = EquilibriumSystem::new(&p).fixed;
        assert!(fixed.iter().any(Option::is_none), "{what}: the loads move");
        let s = solve(&p).unwrap();
        assert!(converged(&s), "{what}: {:?}", s.solver);
        assert_eq!(s.status, Status::Ok, "{what}");
        assert!(s.solver.residual_inf.unwrap() <= 1e-9, "{what}");
        for t in &s.tracks {
            assert!(t.vertical_load > 0.0, "{what}: {}", t.vertical_load);
        }
        // The case the rule is about: the start's loads alone would have said it tips.
        let tips = start_tips(&p);
        let pitch = {
            let sys = EquilibriumSystem::new(&p);
            let li = sys.load_inputs(&sys.kinematic_state());
            (0..2).any(|k| {
                sys.units[k]
                    .state(sys.g_normal, li.f[k], li.joint[k])
                    .is_err()
            })
        };
        assert!(tips || pitch, "{what}: the start does not tip");
    }
}

/// Where the loads do not move (paper preset, no acceleration), a tip is still decided before
/// any solve from the loads, which are the answer's: a high CG across a steep slope.
#[test]
fn fixed_loads_still_tip_before_the_solve() {
    let mut p = presets::reference_problem(35.0, 90.0, 20.0);
    p.vehicle.front.cg_height = 2.5;
    p.vehicle.rear.cg_height = 2.5;
    p.terrain.soil.track_friction = 1.0;
    assert!(EquilibriumSystem::new(&p).fixed.iter().all(Option::is_some));
    let s = solve(&p).unwrap();
    assert_eq!(s.status, Status::TipLateral);
    assert_eq!(s.solver.evaluations, 0);
    assert!(s.tracks.iter().any(|t| t.vertical_load <= 0.0));
}

/// Two equilibria at one input (model §5.6): the direct solve converged at side slips of
/// 54° and 43°; the branch followed from level ground holds the turn at 10° and 0.4°. The
/// answer is the one with the smaller `max_k |δ_k|`, with the warning `multiple_roots`.
#[test]
fn of_two_roots_the_smaller_side_slip_is_the_answer() {
    let p = problem(
        r#"{"model": {"bulldozing": false, "closure": "prescribed", "joint_load_transfer": false, "prescribed_ratios": [0.8448125928969739, 0.9701784141631308, 1.1401659035366865], "preset": "physical", "shear_law": "mcjh"}, "operating_point": {"acceleration_m_per_s2": -0.2614456165667032, "articulation_deg": 19.271330128292405, "heading_deg": -287.6827915996373, "speed_m_per_s": 7.311620902847641, "turn": "right"}, "terrain": {"slope_deg": 2.7116853603823454, "soil": {"preset": "clayey_soil_38", "track_friction_coefficient": 0.2420553835987302}}, "vehicle": {"front": {"cg_longitudinal_offset_m": -0.2138944638694808, "joint_distance_m": 2.1475103071496617, "mass_kg": 3351.1430144267815}, "joint": {"height_m": 0.4490162981324346, "max_articulation_deg": 42.53933751601496}, "preset": "bv206_class", "rear": {"cg_height_m": 1.6544041355222157, "cg_lateral_offset_m": 0.2455640451518695, "cg_longitudinal_offset_m": 0.17149142787042343, "joint_distance_m": 1.0867685676414092, "mass_kg": 1873.838807852611}, "track": {"contact_length_m": 1.9, "gauge_m": 2.68804642427558, "width_m": 0.5633571165382686}}}"#,
    );
    let s = solve(&p).unwrap();
    assert!(converged(&s), "{:?}", s.solver);
    assert!(
        s.warnings.contains(&Warning::MultipleRoots),
        "{:?}",
        s.warnings
    );
    let max_drift = s
        .units
        .iter()
        .map(|u| u.side_slip.unwrap().abs())
        .fold(0.0, f64::max);
    assert!(max_drift < 0.3, "{max_drift}");
    assert!(s.solver.residual_inf.unwrap() <= 1e-9);
    let mg = (p.vehicle.front.mass + p.vehicle.rear.mass) * GRAVITY;
    assert!(s.solver.balance_check.unwrap() <= 1e-6 * mg);
}

/// A missed root: straight travel across a 21.6° slope (MCJH, prescribed belt ratios, joint
/// load transfer, the wedge on) that answered `slide`; the solve on wider wedge blends narrowed
/// back to the model's (the solver's blend homotopy) reaches the equilibrium. (Census seed 38,
/// request 1175: `slide` without the homotopy, `ok` with it.)
#[test]
fn a_wider_wedge_blend_leads_to_a_missed_root() {
    let p = problem(
        r#"{"model": {"closure": "prescribed", "prescribed_ratios": [1.1711356214188045, 7.443008539772105, 1.125543325838925], "preset": "physical", "shear_law": "mcjh"}, "operating_point": {"acceleration_m_per_s2": 0.0, "curvature_per_m": 0.0, "heading_deg": 566.5276990057278, "speed_m_per_s": 1.8817762455918758, "turn": "left"}, "terrain": {"slope_deg": 21.575041020044637, "soil": {"preset": "clayey_soil_38", "track_friction_coefficient": 0.7043803424012794}}, "vehicle": {"front": {"joint_distance_m": 2.0980047138125517, "mass_kg": 2796.8436426843173}, "joint": {"height_m": 0.3709783251661394, "max_articulation_deg": 65.1184610622885}, "preset": "bv206_class", "rear": {"cg_lateral_offset_m": 0.06393258892266648, "joint_distance_m": 2.7604678375850735, "mass_kg": 10064.271271310527}, "track": {"contact_length_m": 3.1545227585578934, "gauge_m": 1.25, "width_m": 0.6591537159192127}}}"#,
    );
    let s = solve(&p).unwrap();
    assert!(converged(&s), "{:?}", s.solver);
    assert!(s.solver.continuation_stages > 0, "{:?}", s.solver);
    assert!(s.solver.residual_inf.unwrap() <= 1e-9);
    for t in &s.tracks {
        assert!(t.vertical_load > 0.0);
    }
}

/// A rigid surface shears as the tracks' friction (model §7.4: `c = 0`, `φ = atan μ1`): its
/// MCJH law is FJH's, `τ = μ1 σ (1 − e^(−j/K))`, so the two laws answer alike, whatever the
/// soil record's cohesion and friction angle, and `μ1` moves both.
#[test]
fn hard_surface_shears_by_the_track_friction() {
    for (mu, slope, heading) in [(0.5, 12.0, 90.0), (0.8, 20.0, 200.0)] {
        let mut p = presets::reference_problem(slope, heading, 20.0);
        p.terrain.soil = presets::soil("hard_surface").unwrap();
        p.terrain.soil.track_friction = mu;
        // A record's cohesion and friction angle are ignored on a rigid surface.
        p.terrain.soil.cohesion = 5_000.0;
        p.terrain.soil.friction_angle = 40f64.to_radians();
        p.model.shear_law = ShearLaw::Mcjh;
        let mcjh = solve(&p).unwrap();
        p.model.shear_law = ShearLaw::Fjh;
        let fjh = solve(&p).unwrap();
        assert!(converged(&mcjh) && converged(&fjh), "μ1 {mu}");
        assert_eq!(mcjh.status, fjh.status);
        let (a, b) = (&mcjh.vehicle, &fjh.vehicle);
        let m = a.steering_moment.unwrap();
        assert!(
            (m - b.steering_moment.unwrap()).abs() <= 1e-6 * m.abs().max(1.0),
            "μ1 {mu}: {m} vs {:?}",
            b.steering_moment
        );
        for (x, y) in mcjh.tracks.iter().zip(&fjh.tracks) {
            let (fx, fy) = (x.forces.unwrap(), y.forces.unwrap());
            assert!((fx.lateral_force - fy.lateral_force).abs() <= 1e-6 * x.vertical_load);
        }
    }
    let s = presets::soil("hard_surface").unwrap();
    assert_eq!(s.cohesion, 0.0);
    assert!((s.friction_angle.tan() - s.track_friction).abs() < 1e-15);
}

/// A wedge that resists the turn more than the tracks can turn the vehicle (model §4.5, §5.6):
/// LOCAL sinkage in soils whose sinkage grows as `p^(1/n)` with `n` = 0.11–0.2 puts ruts of
/// metres under a pressure peak, and wedge forces of 10³–10⁷ times the weight. The wedge can
/// only cancel its own lateral force with its line in the middle of the rut, where it resists
/// the rotation with the rut's whole moment: no slip state holds these turns, and the answer
/// is `slide` (they answered `no_convergence`). The same turns without the wedge are solved.
#[test]
fn a_wedge_that_outweighs_the_tracks_slides() {
    let cases = [
        // Coulomb, equal slip, a near-level slope, a 5.6e6 m radius.
        r#"{"model": {"bulldozing": true, "closure": "slip", "preset": "paper", "shear_law": "coulomb", "sinkage_mode": "local"}, "operating_point": {"acceleration_m_per_s2": 0.0, "curvature_per_m": 1.7881375783585838e-07, "heading_deg": -223.82790733438947, "speed_m_per_s": 2.7106834811936062, "turn": "right"}, "terrain": {"slope_deg": 0.46948924118463964, "soil": {"preset": "sandy_loam_22", "track_friction_coefficient": 0.9439237288421594}}, "vehicle": {"front": {"cg_height_m": 1.0016507375917907, "joint_distance_m": 2.0677387822434694}, "preset": "compact", "rear": {"cg_height_m": 2.758025225654395, "cg_lateral_offset_m": 0.2617626681907797, "joint_distance_m": 2.4002763650461807, "mass_kg": 7611.238796434322}, "track": {"contact_length_m": 1.0332650624872204, "gauge_m": 1.2, "width_m": 0.474868968649295}}}"#,
        // Coulomb, differentials, joint load transfer (physical preset), heavy clay at 21°.
        r#"{"model": {"bulldozing": true, "closure": "diff", "compaction": false, "preset": "physical", "shear_law": "coulomb"}, "operating_point": {"acceleration_m_per_s2": 0.0, "curvature_per_m": 1.1021018843965506e-06, "heading_deg": 587.1694580571075, "speed_m_per_s": 4.183698439865388, "turn": "right"}, "terrain": {"slope_deg": 21.13997327044487, "soil": {"preset": "heavy_clay_40"}}, "vehicle": {"front": {"cg_lateral_offset_m": 0.49465158440774304, "joint_distance_m": 2.3278852244086212}, "preset": "bv206_class", "rear": {"joint_distance_m": 1.7070855620674417, "mass_kg": 14890.076359081177}, "track": {"contact_length_m": 1.9, "gauge_m": 1.25, "width_m": 0.33095221378669193}}}"#,
        // FJH, mode A at 42.9°, prescribed ratios, braking.
        r#"{"model": {"centripetal": false, "closure": "prescribed", "prescribed_ratios": [1.247265783294454, 1.1629107602687803, 1.1488732772738413], "preset": "paper", "shear_law": "fjh"}, "operating_point": {"acceleration_m_per_s2": -2.0880268151565917, "articulation_deg": 42.85905615949179, "heading_deg": 425.46263330503416, "speed_m_per_s": 2.7618425115641916, "turn": "right"}, "terrain": {"slope_deg": 13.831321930344718, "soil": {"preset": "heavy_clay_40"}}, "vehicle": {"front": {"cg_height_m": 1.9768417963591391, "joint_distance_m": 2.8535689497124483, "mass_kg": 393.6596852292374}, "joint": {"height_m": 0.22008141325492314, "max_articulation_deg": 64.28437308535865}, "preset": "bv206_class", "rear": {"joint_distance_m": 1.7569915301697674, "mass_kg": 8199.804158086794}, "track": {"contact_length_m": 1.9, "gauge_m": 1.25, "width_m": 0.07268331269574647}}}"#,
    ];
    for json in cases {
        let p = problem(json);
        let s = solve(&p).unwrap();
        assert_eq!(s.status, Status::Slide, "{json}: {:?}", s.solver);
        assert!(!converged(&s));
        let sys = EquilibriumSystem::new(&p);
        let deficit = sys.turning_deficit(&sys.kinematic_state()).unwrap();
        assert!(deficit > 0.0, "{json}: {deficit}");
        // Without the wedge the bound has nothing to say and the turn is held.
        let mut q = p;
        q.model.bulldozing = false;
        let bare = EquilibriumSystem::new(&q);
        assert_eq!(bare.turning_deficit(&bare.kinematic_state()), None);
        let t = solve(&q).unwrap();
        assert!(converged(&t), "{json} without the wedge: {:?}", t.solver);
    }
}

/// The turning bound is a necessary condition of an equilibrium: it never fires at one.
/// Every converged turn with the wedge among random valid requests over the whole domain
/// (`common::domain`), Newton from the kinematic start.
#[test]
fn the_turning_bound_holds_at_every_equilibrium() {
    use rand::SeedableRng;
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(4242);
    let mut checked = 0;
    for _ in 0..2000 {
        let req = common::domain::random_request(&mut rng);
        let Ok(p) = parse_solve_request(req.to_string().as_bytes()) else {
            panic!("the generator makes valid requests: {req}");
        };
        let s = EquilibriumSystem::new(&p);
        let r = newton::solve(&s, &s.initial_guess(), &newton::NewtonConfig::default());
        if r.termination != Termination::Converged {
            continue;
        }
        let Ok(ev) = s.evaluate(&r.u) else { continue };
        if let Some(d) = s.turning_deficit(&ev.cfg) {
            assert!(d <= 0.0, "{req}: the bound fires at a root ({d} N m)");
            checked += 1;
        }
    }
    assert!(
        checked >= 300,
        "only {checked} turns with the wedge converged"
    );
}

/// Two roots of a wide mode-B turn (R = 496 m, MCJH, prescribed ratios, dry sand at 23°): the
/// start from the Coulomb answer led to a root with side slips of 3.6° and 0.3°; the start from
/// the same turn in curvature mode (which starts from straight travel) finds the one of 0.51°
/// and 0.10°, the smaller `max_k |δ_k|` of model §5.6, and the turn that curvature mode answers
/// at `κ = 1/R` (terrain §1).
#[test]
fn a_wide_radius_turn_takes_the_curvature_modes_root() {
    let json = r#"{"model": {"closure": "prescribed", "compaction": true, "prescribed_ratios": [1.0922360320354245, 1.1002502607958777, 0.9970640167668517], "preset": "physical", "shear_law": "mcjh"}, "operating_point": {"acceleration_m_per_s2": 1.5953818616677022, "heading_deg": 181.07889932172986, "radius_m": 496.28173233321456, "speed_m_per_s": 2.861220467719685, "turn": "right"}, "terrain": {"slope_deg": 23.00668230131567, "soil": {"preset": "dry_sand"}}, "vehicle": {"front": {"cg_height_m": 2.539397447610258, "cg_lateral_offset_m": -0.06843695304158917, "joint_distance_m": 3.130953661897083, "mass_kg": 3757.7742443682796}, "preset": "bv206_class", "rear": {"cg_height_m": 0.13134048460606343, "cg_longitudinal_offset_m": -0.689141684736455, "joint_distance_m": 1.1789695677676089, "mass_kg": 9263.04968040803}, "track": {"contact_length_m": 1.9, "gauge_m": 1.25, "width_m": 0.3873401105967528}}}"#;
    let p = problem(json);
    let s = solve(&p).unwrap();
    assert!(converged(&s), "{:?}", s.solver);
    let max_drift = |s: &Solution| {
        s.units
            .iter()
            .map(|u| u.side_slip.unwrap().abs())
            .fold(0.0, f64::max)
    };
    assert!(max_drift(&s) < 0.02, "{}", max_drift(&s));
    let mut q = p;
    q.operating_point.steer = Steer::Curvature(1.0 / 496.28173233321456);
    let c = solve(&q).unwrap();
    assert!(converged(&c), "{:?}", c.solver);
    let (a, b) = (
        s.vehicle.steering_moment.unwrap(),
        c.vehicle.steering_moment.unwrap(),
    );
    assert!((a - b).abs() <= 1e-6 * a.abs().max(b.abs()), "{a} vs {b}");
    assert!((max_drift(&s) - max_drift(&c)).abs() < 1e-8);
}
