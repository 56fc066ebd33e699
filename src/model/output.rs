//! Results of one solve (model §6), in vehicle axes and SI units. Quantities that do not exist
//! for an answer (e.g. forces when the unit tipped before the solve) are `None`.

use super::inputs::Turn;
use super::physics::loads::{Contact, PressureStyle};
use super::solver::newton::Termination;

/// Feasibility status (model §5.6).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Status {
    /// The steady turn can be held.
    Ok,
    /// A track load would be ≤ 0: lateral roll-over.
    TipLateral,
    /// A unit's pressure centre leaves its footprint: pitch-over.
    TipPitch,
    /// The vehicle cannot hold the turn and crabs or slides downhill.
    Slide,
    /// The articulation needed exceeds `β_max`.
    SteerAngleLimit,
    /// The steering cylinders need more than `p_max`.
    SteerPressure,
    /// Numerical failure.
    NoConvergence,
}

impl Status {
    /// Every status, in the order of their codes (terrain §4 status bands).
    pub const ALL: [Status; 7] = [
        Status::Ok,
        Status::TipLateral,
        Status::TipPitch,
        Status::Slide,
        Status::SteerAngleLimit,
        Status::SteerPressure,
        Status::NoConvergence,
    ];

    /// Lower-case wire name.
    pub fn name(self) -> &'static str {
        match self {
            Status::Ok => "ok",
            Status::TipLateral => "tip_lateral",
            Status::TipPitch => "tip_pitch",
            Status::Slide => "slide",
            Status::SteerAngleLimit => "steer_angle_limit",
            Status::SteerPressure => "steer_pressure",
            Status::NoConvergence => "no_convergence",
        }
    }
}

/// Warnings: informational flags, plus later failure checks that also hold (model §5.6 order).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Warning {
    /// Some track is in partial (triangular) contact.
    PartialContact,
    /// A unit's IC lies outside its contact length (`|Y_k| > L/2`).
    FullLateralSkid,
    /// `v²/R_1 > 0.05 g` with centripetal off.
    CentripetalNeglected,
    /// The solver saw a second equilibrium at the same input; the answer is the one with the
    /// smaller `max_k |δ_k|` (model §5.6, two roots).
    MultipleRoots,
    /// Straight travel in which a unit's wedge holds it without sliding: the rigid-plastic
    /// answer is one of a set (the wedge depends on the direction of sliding only), and turns
    /// however wide carry the wedge's full resisting moment (terrain §1).
    WedgeHeld,
    /// A failure condition that holds in addition to the status.
    Also(Status),
}

impl Warning {
    /// Lower-case wire name.
    pub fn name(self) -> &'static str {
        match self {
            Warning::PartialContact => "partial_contact",
            Warning::FullLateralSkid => "full_lateral_skid",
            Warning::CentripetalNeglected => "centripetal_neglected",
            Warning::MultipleRoots => "multiple_roots",
            Warning::WedgeHeld => "wedge_held",
            Warning::Also(s) => s.name(),
        }
    }
}

/// Per-unit results (model §6.2).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct UnitResult {
    /// Normal force `N_k`, N.
    pub normal_load: f64,
    /// Pressure-centre position `(c_x, c_y)`, m.
    pub pressure_center: [f64; 2],
    /// Gravity force on the unit in its axes `m g^(k)` (in-plane x, y and normal z), N.
    pub gravity_force: [f64; 3],
    /// Pressure style, when both tracks have a distribution.
    pub style: Option<PressureStyle>,
    /// Distance `O_s → O_k` `R_k`, m.
    pub radius: Option<f64>,
    /// Turning-centre coordinates `(X_k, Y_k)` in unit axes, m.
    pub turning_centre: Option<[f64; 2]>,
    /// Side-slip angle `δ_k = atan2(Y_k, −X_k)`, rad.
    pub side_slip: Option<f64>,
    /// Inertial (d'Alembert) force `−m a_G` used in the model, unit axes, N.
    pub inertial_force: Option<[f64; 2]>,
    /// Inertial yaw moment `−I ε`, N m.
    pub inertial_moment: Option<f64>,
    /// CG velocity in world axes (X contour, Y up the fall line, Z up), m/s.
    pub cg_velocity_world: Option<[f64; 3]>,
    /// CG acceleration in world axes (kinematic, centripetal included), m/s².
    pub cg_acceleration_world: Option<[f64; 3]>,
}

/// The pressure distribution of one track (model §3.4).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TrackPressure {
    /// Load offset `e`, m.
    pub offset: f64,
    /// Pressure at the front end of the track (0 for a rear triangle), Pa.
    pub front: f64,
    /// Pressure at the rear end of the track, Pa.
    pub rear: f64,
    /// Contact length `L_c`, m.
    pub contact_length: f64,
    /// Contact type.
    pub contact: Contact,
    /// Sinkage `z0` (MEAN: mean pressure; LOCAL: deepest), m.
    pub sinkage: f64,
}

/// Forces of one track at the solved equilibrium (model §6.1).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TrackEquilibrium {
    /// IC lateral offset `A_i`, m; `None` on straight travel (the IC is at infinity).
    pub ic_lateral_offset: Option<f64>,
    /// IC longitudinal offset `D_i`, m; `None` on straight travel.
    pub ic_longitudinal_offset: Option<f64>,
    /// Belt speed `v_i = Ω λ_i`, m/s.
    pub belt_speed: f64,
    /// Slip `s_i = λ_i/(x_i − X_k) − 1`.
    pub slip: f64,
    /// Wong's slip `i = s/(1 + s)`.
    pub wong_slip: f64,
    /// Lateral shear force `F_x`, N.
    pub lateral_force: f64,
    /// Longitudinal shear force `F_y`, N.
    pub longitudinal_force: f64,
    /// Bulldozing force `F_bx`, N.
    pub bulldozing_force: f64,
    /// Bulldozing moment `M_b` about the unit centre, N m.
    pub bulldozing_moment: f64,
    /// Compaction resistance `R_c`, N.
    pub compaction_resistance: f64,
    /// Resisting moment `M_r = −M_IC ≥ 0`, N m.
    pub resisting_moment: Option<f64>,
    /// Yaw moment of the ground shear about the unit centre `M_O`, N m.
    pub yaw_moment: f64,
    /// Yaw moment about the track's own contact centre `M_c`, N m.
    pub centre_moment: f64,
    /// Tractive (+) / braking (−) force `F_T = F_y + F_R`, N.
    pub tractive_force: f64,
    /// Sprocket torque `T = r_s F_T`, N m.
    pub sprocket_torque: f64,
    /// Paper formula 41 as reconstructed, `M_c ∓ (B/2) F_T`, N m (comparison only).
    pub paper41_moment: f64,
    /// Friction utilisation `η = |(F_x, F_y)|/(μ1 F_z)`.
    pub friction_utilisation: f64,
}

/// Per-track results.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TrackResult {
    /// Vertical load `F_z` (may be ≤ 0 when the unit tipped), N.
    pub vertical_load: f64,
    /// Internal resistance `F_R = μ2 F_z`, N.
    pub internal_resistance: f64,
    /// Pressure distribution, when admissible.
    pub pressure: Option<TrackPressure>,
    /// Forces, when an equilibrium was found.
    pub forces: Option<TrackEquilibrium>,
}

/// Steering hydraulics at the solution (model §6.4).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Hydraulics {
    /// Required pressure, Pa.
    pub pressure: f64,
    /// True when the cylinders act in the turn direction (hold the fold).
    pub turn_direction: bool,
    /// Capacity in the turn direction at `p_max` (paper M1 left / M2 right), N m.
    pub capacity_turn: f64,
    /// Capacity in the counter direction at `p_max`, N m.
    pub capacity_counter: f64,
    /// Inner and outer cylinder lengths, m.
    pub cylinder_lengths: [f64; 2],
    /// Arms `h1` (inner, tension) and `h2` (outer, compression), m.
    pub arms: [f64; 2],
}

/// Whole-vehicle results (model §6.3).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct VehicleResult {
    /// Kinematic (no-skid) front radius (G2) at the solved articulation; without a solution
    /// at the input articulation (mode A) or the input radius itself (mode B). m. Negative
    /// when a mode-B answer counter-steers (`β < 0`): the no-skid turn at that articulation
    /// would go the other way.
    /// `None` on straight travel (where β is a crab angle, not a turn's articulation).
    pub kinematic_radius: Option<f64>,
    /// Path curvature of `O_1`, `κ = 1/R_1`, 1/m: the solved one, or without a solution the
    /// input (modes B and curvature; terrain §1).
    pub curvature: Option<f64>,
    /// Kinematic articulation for the radius (mode B), rad; absent where no no-skid pair exists
    /// (`l2 ≥ sqrt(R² + l1²)`).
    pub kinematic_articulation: Option<f64>,
    /// Front radius `R_1`, m.
    pub radius: Option<f64>,
    /// Rear radius `R_2`, m.
    pub rear_radius: Option<f64>,
    /// Joint radius `R_J`, m.
    pub joint_radius: Option<f64>,
    /// `R_1/R_kin` (mode A) or `β/β_kin` (mode B).
    pub understeer_ratio: Option<f64>,
    /// Articulation β (signed: + left), rad.
    pub articulation: Option<f64>,
    /// Yaw rate Ω (signed), rad/s.
    pub yaw_rate: Option<f64>,
    /// Yaw acceleration ε (signed), rad/s².
    pub yaw_acceleration: Option<f64>,
    /// Joint force on the front unit `J`, front axes, N.
    pub joint_force: Option<[f64; 2]>,
    /// Joint force on the rear unit `J^(2)`, rear axes, N.
    pub joint_force_rear: Option<[f64; 2]>,
    /// Hinge-pin load `J − F_cyl`, front axes, N.
    pub pin_force: Option<[f64; 2]>,
    /// Steering moment `M_J` on the front unit, N m.
    pub steering_moment: Option<f64>,
    /// Hydraulics.
    pub hydraulics: Option<Hydraulics>,
    /// `ΣF_T`, N.
    pub total_tractive_force: Option<f64>,
    /// `Σ F_T,i v_i`, W.
    pub drive_power: Option<f64>,
}

/// Margins to each failure (model §5.6); positive = reserve.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Margins {
    /// `min F_z,i/(N_k/2)`.
    pub min_load_ratio: f64,
    /// `L/6 − max|e_i|`, m (negative in partial contact).
    pub pitch_margin: Option<f64>,
    /// `L/2 − max|Y_k|`, m.
    pub lateral_reserve: Option<f64>,
    /// `1 − max η_i`.
    pub friction_reserve: Option<f64>,
    /// `p_max − p_req`, Pa.
    pub pressure_margin: Option<f64>,
    /// `μ1 − tan α`.
    pub slope_friction_margin: f64,
}

/// Solver diagnostics.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SolverInfo {
    /// Newton iterations, all stages.
    pub iterations: usize,
    /// Residual evaluations, all stages.
    pub evaluations: usize,
    /// `‖r_scaled‖∞` at the answer (absent when no solve ran).
    pub residual_inf: Option<f64>,
    /// Whole-vehicle balance post-check, N.
    pub balance_check: Option<f64>,
    /// Termination of the last Newton stage.
    pub termination: Option<Termination>,
    /// Continuation stages used (0 = direct solve).
    pub continuation_stages: usize,
    /// When the continuation found the equilibrium branch ending (a fold) below the requested
    /// slope: the largest slope at which it still converged, rad.
    pub continuation_slope: Option<f64>,
}

/// The answer to one question.
#[derive(Debug, Clone, PartialEq)]
pub struct Solution {
    /// Status (model §5.6).
    pub status: Status,
    /// `status == Ok`.
    pub feasible: bool,
    /// Warnings.
    pub warnings: Vec<Warning>,
    /// Turn direction of the question (signs follow the vehicle axes).
    pub turn: Turn,
    /// Vehicle-level results.
    pub vehicle: VehicleResult,
    /// Front and rear unit.
    pub units: [UnitResult; 2],
    /// Tracks 1–4: front inner, front outer, rear inner, rear outer.
    pub tracks: [TrackResult; 4],
    /// Margins.
    pub margins: Margins,
    /// Solver diagnostics.
    pub solver: SolverInfo,
}

impl Solution {
    /// Mirror a canonical left-turn answer into a right turn (model §2.6): lateral quantities and
    /// yaw moments change sign; inner/outer keep their meaning.
    pub(crate) fn mirror(&mut self) {
        fn f(x: &mut f64) {
            *x = -*x;
        }
        fn fo(x: &mut Option<f64>) {
            if let Some(v) = x {
                *v = -*v;
            }
        }
        fn fx2(x: &mut Option<[f64; 2]>) {
            if let Some(v) = x {
                v[0] = -v[0];
            }
        }
        fn fx3(x: &mut Option<[f64; 3]>) {
            if let Some(v) = x {
                v[0] = -v[0];
            }
        }
        let v = &mut self.vehicle;
        fo(&mut v.articulation);
        fo(&mut v.yaw_rate);
        fo(&mut v.yaw_acceleration);
        fo(&mut v.steering_moment);
        fx2(&mut v.joint_force);
        fx2(&mut v.joint_force_rear);
        fx2(&mut v.pin_force);
        for u in &mut self.units {
            f(&mut u.pressure_center[0]);
            f(&mut u.gravity_force[0]);
            fx2(&mut u.turning_centre);
            fo(&mut u.side_slip);
            fx2(&mut u.inertial_force);
            fo(&mut u.inertial_moment);
            fx3(&mut u.cg_velocity_world);
            fx3(&mut u.cg_acceleration_world);
        }
        for t in &mut self.tracks {
            if let Some(e) = &mut t.forces {
                fo(&mut e.ic_lateral_offset);
                f(&mut e.lateral_force);
                f(&mut e.bulldozing_force);
                f(&mut e.bulldozing_moment);
                f(&mut e.yaw_moment);
                f(&mut e.centre_moment);
                f(&mut e.paper41_moment);
            }
        }
    }
}
