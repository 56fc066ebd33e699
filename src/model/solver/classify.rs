//! What a solve's outcome is (model §5.6: the status of a converged or failed search, from the
//! loads at its equilibrium or last iterate) and the answer built from it (model §6).

use crate::model::inputs::{GRAVITY, Turn};
use crate::model::output::*;
use crate::model::physics::hydraulics;
use crate::model::physics::kinematics::{self, rot, to_world};
use crate::model::physics::loads::{self, Contact, LoadFailure, Pressure, UnitLoads};
use crate::model::physics::track;
use crate::model::solver::equilibrium::{EquilibriumSystem, Eval, EvalFailure, Mode, TurnState};
use crate::model::solver::newton::{Matrix, Report, Termination, Vector};

/// Factor on the kinematic radius beyond which a converged turn counts as sliding (model §5.6,
/// a \[D\] choice).
pub const SLIDE_RADIUS_FACTOR: f64 = 3.0;

/// Curvature mode: a failed solve whose drift angle reached this at its last iterate slides
/// (terrain §1: the drift runs away toward 90°), rad (45°, a \[D\] choice).
pub const RUNAWAY_DRIFT: f64 = std::f64::consts::FRAC_PI_4;

/// The steer-angle rule decided from the input alone (model §5.6): mode A asks for
/// `β > β_max`; mode B's no-skid articulation `β_kin(R) ≥ β_max` (which also covers radii whose
/// no-skid articulation reaches 89°, where no articulated pair exists).
pub(super) fn steer_limit_from_input(system: &EquilibriumSystem) -> bool {
    let beta_max = system.problem.vehicle.joint.max_articulation;
    let (l1, l2) = system.arms();
    match system.mode {
        Mode::Articulation(b) => b > beta_max,
        Mode::Radius(r) => {
            kinematics::kinematic_articulation(r, l1, l2).is_none_or(|b| b >= beta_max)
        }
        Mode::Curvature(k) => {
            k > 0.0
                && kinematics::kinematic_articulation(1.0 / k, l1, l2).is_none_or(|b| b >= beta_max)
        }
    }
}

/// What the Newton cascade found.
pub(super) struct Search {
    /// The converged report, or the iterate of the target problem closest to equilibrium.
    pub(super) report: Report<EvalFailure>,
    /// The continuation branch ended (a fold) at this slope, below the target, rad.
    pub(super) fold: Option<f64>,
    /// When it folded: the last converged state on the branch (same layout as the target).
    pub(super) branch_end: Option<Vector>,
    pub(super) iterations: usize,
    pub(super) evaluations: usize,
    pub(super) stages: usize,
    /// The last Newton matrix of the run that converged, if it was one of the first runs.
    pub(super) jacobian: Option<Matrix>,
}

impl Search {
    /// Keeps `r` as the answer when it converged or is closer to equilibrium than the last.
    pub(super) fn offer(&mut self, system: &EquilibriumSystem, r: Report<EvalFailure>) {
        self.iterations += r.iterations;
        self.evaluations += r.evaluations;
        self.keep_if_better(system, r);
    }

    /// Keeps `r` (already counted) when it converged or is closer to equilibrium.
    pub(super) fn keep_if_better(&mut self, system: &EquilibriumSystem, r: Report<EvalFailure>) {
        let better = r.termination == Termination::Converged
            || (self.report.termination != Termination::Converged
                && system.decode(&r.u).is_ok()
                && !(r.residual_inf >= self.report.residual_inf));
        if better {
            self.report = r;
        }
    }

    /// [`Search::offer`], keeping the run's last Newton matrix when it converged.
    pub(super) fn offer_with(
        &mut self,
        system: &EquilibriumSystem,
        r: Report<EvalFailure>,
        jac: Matrix,
    ) {
        if r.termination == Termination::Converged {
            self.jacobian = Some(jac);
        }
        self.offer(system, r);
    }

    pub(super) fn converged(&self) -> bool {
        self.report.termination == Termination::Converged
    }
}

/// Status and warnings of a converged answer (model §5.6). The loads there are positive and the
/// pressure centres inside the footprints (else it would not have evaluated); the input's
/// steer-angle rule, which the pre-check leaves to the solve when the loads move with the
/// unknowns, comes first. Mode B allows
/// counter-steer (`β < 0`); the `R_1 > 3 R_kin` slide rule is mode A's.
pub(super) fn classify_converged(
    system: &EquilibriumSystem,
    ev: &Eval,
    balance: f64,
) -> (Status, Vec<Warning>) {
    let total_mass = system.units[0].mass + system.units[1].mass;
    let mut failed = Vec::new();
    // The input's steer-angle rule (reached here only when the loads waited for the solve).
    let steer_limit = steer_limit_from_input(system);
    if steer_limit {
        failed.push(Status::SteerAngleLimit);
    }
    if balance > 1e-6 * total_mass * GRAVITY {
        failed.push(Status::NoConvergence);
    }
    let beta = ev.cfg.beta;
    let (l1, l2) = system.arms();
    match system.mode {
        Mode::Radius(_) | Mode::Curvature(_) => {
            if !steer_limit && beta.abs() > system.problem.vehicle.joint.max_articulation {
                failed.push(Status::SteerAngleLimit);
            }
        }
        Mode::Articulation(_) => {
            let r1 = ev.cfg.radius().unwrap_or(f64::INFINITY);
            if !(r1 <= SLIDE_RADIUS_FACTOR * kinematics::kinematic_radius(beta, l1, l2)) {
                failed.push(Status::Slide);
            }
        }
    }
    let st = &system.problem.vehicle.steering;
    if hydraulics::demand_signed(st, beta, ev.cfg.m_j).pressure > st.max_pressure {
        failed.push(Status::SteerPressure);
    }
    let status = failed.first().copied().unwrap_or(Status::Ok);
    let warnings = failed.iter().skip(1).map(|s| Warning::Also(*s)).collect();
    (status, warnings)
}

/// Why a failed solve failed (model §5.6), from the loads at its last iterate: the end of the
/// continuation branch when it folded below the target, else the iterate of the target problem
/// closest to equilibrium (never a rejected line-search trial). A tip there is a tip; a branch
/// that ends below the target, or an iterate whose radius (mode A) or articulation (mode B) ran
/// away past three times the kinematic range, slides; so does an iterate whose loads ask more of
/// the ground than its shear and bulldozing can give ([`EquilibriumSystem::ground_deficit`]:
/// no equilibrium exists there, the spec's "necessary condition" of `SLIDE`, e.g. a vehicle
/// sunk so deep that its compaction resistance exceeds every track's shear strength), and, in
/// curvature mode, an iterate whose drift angle ran away (`|δ_k| ≥` [`RUNAWAY_DRIFT`],
/// terrain §1); anything else is numerical.
pub(super) fn classify_failed(system: &EquilibriumSystem, search: &Search) -> (Status, PreLoads) {
    let u = search.branch_end.unwrap_or(search.report.u);
    let cfg = system
        .decode(&u)
        .unwrap_or_else(|_| system.kinematic_state());
    let pre = PreLoads::at(system, &cfg);
    if let Some(tip) = pre.tip_status() {
        return (tip, pre);
    }
    if steer_limit_from_input(system) {
        return (Status::SteerAngleLimit, pre);
    }
    if search.fold.is_some() {
        return (Status::Slide, pre);
    }
    if system.ground_deficit(&cfg).is_some_and(|d| d > 0.0) {
        // The resistances and gravity outgrow what the ground can give at these loads.
        return (Status::Slide, pre);
    }
    if system.turning_deficit(&cfg).is_some_and(|d| d > 0.0) {
        // The wedge resists the turn more than the tracks and the slope can turn it.
        return (Status::Slide, pre);
    }
    let (l1, l2) = system.arms();
    let decoded = system.decode(&u).is_ok();
    let runaway = match system.mode {
        Mode::Curvature(_) => !decoded || (0..2).any(|k| cfg.drift(k).abs() >= RUNAWAY_DRIFT),
        _ => {
            decoded
                && cfg.beta != 0.0
                && cfg.radius().unwrap_or(f64::INFINITY)
                    > SLIDE_RADIUS_FACTOR * kinematics::kinematic_radius(cfg.beta.abs(), l1, l2)
        }
    };
    let status = if runaway {
        Status::Slide
    } else {
        Status::NoConvergence
    };
    (status, pre)
}

/// Loads and pressures of both units at one configuration (always defined; pressures may fail).
pub(super) struct PreLoads {
    pub(super) loads: [UnitLoads; 2],
    pub(super) pressure: [Result<[Pressure; 2], LoadFailure>; 2],
    pub(super) psi: [f64; 2],
}

impl PreLoads {
    pub(super) fn at(system: &EquilibriumSystem, cfg: &TurnState) -> PreLoads {
        let li = system.load_inputs(cfg);
        let load = |k: usize| system.units[k].loads(system.g_normal, li.f[k], li.joint[k]);
        let loads = [load(0), load(1)];
        let pressure = [0, 1].map(|k| {
            let um = &system.units[k];
            loads::pressures(&loads[k], um.width, um.length)
        });
        PreLoads {
            loads,
            pressure,
            psi: li.psi,
        }
    }

    pub(super) fn from_eval(ev: &Eval) -> PreLoads {
        PreLoads {
            loads: [ev.states[0].loads, ev.states[1].loads],
            pressure: [Ok(ev.states[0].pressure), Ok(ev.states[1].pressure)],
            psi: ev.psi,
        }
    }

    /// TIP_LATERAL on any of the four tracks first, then TIP_PITCH on either unit (model §5.6).
    pub(super) fn tip_status(&self) -> Option<Status> {
        if self
            .loads
            .iter()
            .any(|l| l.track_loads.iter().any(|f| !(*f > 0.0)))
        {
            return Some(Status::TipLateral);
        }
        if self
            .pressure
            .iter()
            .any(|p| matches!(p, Err(LoadFailure::Pitch)))
        {
            return Some(Status::TipPitch);
        }
        None
    }
}

pub(super) fn neg(v: [f64; 2]) -> [f64; 2] {
    [-v[0], -v[1]]
}

/// Assembles the answer from what was computed.
pub(super) fn build(
    system: &EquilibriumSystem,
    status: Status,
    mut warnings: Vec<Warning>,
    ev: Option<&Eval>,
    pre: &PreLoads,
    solver: SolverInfo,
) -> Solution {
    let p = &system.problem;
    let v = &p.vehicle;
    let (l1, l2) = system.arms();
    let lines = track::track_lines(v.track.gauge);
    let half_l = v.track.contact_length / 2.0;
    let mu1 = p.terrain.soil.track_friction;
    let alpha = p.terrain.slope;

    // Units and tracks from the loads.
    let mut units = [UnitResult {
        normal_load: 0.0,
        pressure_center: [0.0; 2],
        gravity_force: [0.0; 3],
        style: None,
        radius: None,
        turning_centre: None,
        side_slip: None,
        inertial_force: None,
        inertial_moment: None,
        cg_velocity_world: None,
        cg_acceleration_world: None,
    }; 2];
    let mut tracks = [TrackResult {
        vertical_load: 0.0,
        internal_resistance: 0.0,
        pressure: None,
        forces: None,
    }; 4];
    let mut min_ratio = f64::INFINITY;
    let mut max_e = 0.0f64;
    for k in 0..2 {
        let um = &system.units[k];
        let l = &pre.loads[k];
        let g = system.gravity(pre.psi[k]);
        units[k].normal_load = l.normal;
        units[k].pressure_center = [l.cx, l.cy];
        units[k].gravity_force = [um.mass * g[0], um.mass * g[1], -um.mass * system.g_normal];
        for i in 0..2 {
            let t = &mut tracks[2 * k + i];
            t.vertical_load = l.track_loads[i];
            t.internal_resistance = um.mu2 * l.track_loads[i];
            min_ratio = min_ratio.min(l.track_loads[i] / (l.normal / 2.0));
        }
        match &pre.pressure[k] {
            Ok(pr) => {
                units[k].style = Some(loads::style(pr));
                for i in 0..2 {
                    let q = &pr[i];
                    let sinkage = match ev {
                        Some(e) => e.states[k].sinkage[i],
                        None => {
                            let soil = &p.terrain.soil;
                            let k_eq = crate::model::physics::soil::equivalent_modulus(
                                soil,
                                um.width,
                                q.contact_length(),
                            );
                            crate::model::physics::soil::sinkage(soil, k_eq, q.mean(um.width))
                        }
                    };
                    tracks[2 * k + i].pressure = Some(TrackPressure {
                        offset: q.offset,
                        front: q.at(half_l),
                        rear: q.at(-half_l),
                        contact_length: q.contact_length(),
                        contact: q.contact,
                        sinkage,
                    });
                    max_e = max_e.max(q.offset.abs());
                }
            }
            Err(_) => max_e = max_e.max(l.cy.abs()),
        }
    }
    if tracks
        .iter()
        .any(|t| t.pressure.is_some_and(|q| q.contact != Contact::Trapezoid))
    {
        warnings.push(Warning::PartialContact);
    }
    let mut margins = Margins {
        min_load_ratio: min_ratio,
        pitch_margin: Some(v.track.contact_length / 6.0 - max_e),
        lateral_reserve: None,
        friction_reserve: None,
        pressure_margin: None,
        slope_friction_margin: mu1 - alpha.tan(),
    };
    let (kin_beta, r_kin_input) = match system.mode {
        Mode::Articulation(b) => (None, Some(kinematics::kinematic_radius(b, l1, l2))),
        Mode::Radius(r) => (kinematics::kinematic_articulation(r, l1, l2), Some(r)),
        Mode::Curvature(k) if k > 0.0 => (
            kinematics::kinematic_articulation(1.0 / k, l1, l2),
            Some(1.0 / k),
        ),
        Mode::Curvature(_) => (Some(0.0), None),
    };
    let mut vehicle = VehicleResult {
        // Mode B: (G2) at β_kin(R) is R itself.
        kinematic_radius: r_kin_input,
        kinematic_articulation: kin_beta,
        curvature: match system.mode {
            Mode::Radius(r) => Some(1.0 / r),
            Mode::Curvature(k) => Some(k),
            Mode::Articulation(_) => None,
        },
        radius: None,
        rear_radius: None,
        joint_radius: None,
        understeer_ratio: None,
        articulation: match system.mode {
            Mode::Articulation(b) => Some(b),
            Mode::Radius(_) | Mode::Curvature(_) => None,
        },
        yaw_rate: None,
        yaw_acceleration: None,
        joint_force: None,
        joint_force_rear: None,
        pin_force: None,
        steering_moment: None,
        hydraulics: None,
        total_tractive_force: None,
        drive_power: None,
    };

    if let Some(ev) = ev {
        let cfg = &ev.cfg;
        let beta = cfg.beta;
        let r_kin = (beta != 0.0).then(|| kinematics::kinematic_radius(beta, l1, l2));
        let op = &p.operating_point;
        // On straight travel β is a crab angle: no turn has it as its no-skid articulation.
        vehicle.kinematic_radius = r_kin.filter(|_| cfg.kappa > 0.0);
        vehicle.curvature = Some(cfg.kappa);
        vehicle.radius = cfg.radius();
        vehicle.rear_radius = cfg.centre(1).map(|c| c[0].hypot(c[1]));
        vehicle.joint_radius = cfg.centre(0).map(|c| c[0].hypot(c[1] + l1));
        vehicle.understeer_ratio = match system.mode {
            Mode::Articulation(_) => cfg.radius().zip(r_kin).map(|(r, k)| r / k),
            Mode::Radius(_) | Mode::Curvature(_) => {
                kin_beta.filter(|k| *k != 0.0).map(|k| beta / k)
            }
        };
        vehicle.articulation = Some(beta);
        vehicle.yaw_rate = Some(ev.omega);
        vehicle.yaw_acceleration = Some(ev.eps);
        vehicle.joint_force = Some(cfg.joint);
        vehicle.joint_force_rear = Some(neg(rot(beta, cfg.joint)));
        vehicle.steering_moment = Some(cfg.m_j);
        let st = &v.steering;
        let d = hydraulics::demand_signed(st, beta, cfg.m_j);
        vehicle.pin_force = Some([
            cfg.joint[0] - d.cylinder_force[0],
            cfg.joint[1] - d.cylinder_force[1],
        ]);
        vehicle.hydraulics = Some(Hydraulics {
            pressure: d.pressure,
            turn_direction: d.turn_direction,
            capacity_turn: d.capacity_turn,
            capacity_counter: d.capacity_counter,
            cylinder_lengths: d.geometry.lengths,
            arms: [d.geometry.h1, d.geometry.h2],
        });
        margins.pressure_margin = Some(st.max_pressure - d.pressure);
        let true_psi = [system.theta, system.theta - beta];
        let mut sum_ft = 0.0;
        let mut power = 0.0;
        let mut max_eta = 0.0f64;
        let mut skid = false;
        let mut max_y = 0.0f64;
        for k in 0..2 {
            let um = &system.units[k];
            let centre = cfg.centre(k);
            let vel = cfg.velocity[k];
            let u = &mut units[k];
            u.radius = centre.map(|c| c[0].hypot(c[1]));
            u.turning_centre = centre;
            u.side_slip = Some(cfg.drift(k));
            u.inertial_force = Some([-um.mass * ev.a_g[k][0], -um.mass * ev.a_g[k][1]]);
            u.inertial_moment = Some(-um.yaw_inertia * ev.eps);
            let c0 = um.cg_offset;
            let v_g = kinematics::point_velocity_of(c0, vel, cfg.kappa, op.speed);
            u.cg_velocity_world = Some(to_world(v_g, true_psi[k], alpha));
            let a_true =
                kinematics::cg_acceleration_of(c0, vel, cfg.kappa, op.speed, op.acceleration, true);
            u.cg_acceleration_world = Some(to_world(a_true, true_psi[k], alpha));
            // The IC lies off the contact (|Y_k| > L/2): |û_k| > κ L/2, which on straight
            // travel is any drift at all (terrain §1: expected on a side slope).
            skid |= vel[0].abs() > cfg.kappa * half_l + 1e-12;
            if let Some(c) = centre {
                max_y = max_y.max(c[1].abs());
            }
            for i in 0..2 {
                let idx = 2 * k + i;
                let tf = &ev.tracks[idx];
                let nu = cfg.belt[idx];
                let x_i = lines[i];
                let fz = ev.states[k].loads.track_loads[i];
                let f_r = ev.states[k].internal[i];
                let ft = tf.friction.fy + f_r;
                // s = v_i / (Ω (x_i − X_k)) − 1: belt speed over the no-skid speed.
                let s = nu / (cfg.kappa * x_i + vel[1]) - 1.0;
                let m_c = tf.friction.m_o - x_i * tf.friction.fy;
                let eta = tf.friction.fx.hypot(tf.friction.fy) / (mu1 * fz);
                max_eta = max_eta.max(eta);
                sum_ft += ft;
                power += ft * op.speed * nu;
                let ic = cfg.slip(idx).centre();
                tracks[idx].forces = Some(TrackEquilibrium {
                    ic_lateral_offset: ic.map(|(xi, _)| xi - x_i),
                    ic_longitudinal_offset: ic.map(|(_, d)| d),
                    belt_speed: op.speed * nu,
                    slip: s,
                    wong_slip: s / (1.0 + s),
                    lateral_force: tf.friction.fx,
                    longitudinal_force: tf.friction.fy,
                    bulldozing_force: tf.fbx,
                    bulldozing_moment: tf.mb,
                    compaction_resistance: tf.rc,
                    resisting_moment: ic.map(|_| -tf.friction.m_ic),
                    yaw_moment: tf.friction.m_o,
                    centre_moment: m_c,
                    tractive_force: ft,
                    sprocket_torque: v.track.sprocket_radius * ft,
                    paper41_moment: m_c + x_i * ft,
                    friction_utilisation: eta,
                });
            }
        }
        vehicle.total_tractive_force = Some(sum_ft);
        vehicle.drive_power = Some(power);
        margins.lateral_reserve = (cfg.kappa > 0.0).then_some(half_l - max_y);
        margins.friction_reserve = Some(1.0 - max_eta);
        if skid {
            warnings.push(Warning::FullLateralSkid);
        }
        if !p.model.centripetal && op.speed * op.speed * cfg.kappa > 0.05 * GRAVITY {
            warnings.push(Warning::CentripetalNeglected);
        }
    }
    let mut sol = Solution {
        status,
        feasible: status == Status::Ok,
        warnings,
        turn: p.operating_point.turn,
        vehicle,
        units,
        tracks,
        margins,
        solver,
    };
    if p.operating_point.turn == Turn::Right {
        sol.mirror();
    }
    sol
}
