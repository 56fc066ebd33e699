//! SolveResponse of docs/api.md from a core [`Solution`]. Degrees at the edge; every number finite
//! (a non-finite or non-existent quantity is omitted, never `null`).

use serde::{Deserialize, Serialize};

use crate::model::{self, MODEL_VERSION, Solution};

/// `Some(x)` when `x` is finite.
pub(crate) fn finite(x: f64) -> Option<f64> {
    // `+ 0.0` turns −0 into 0 so that JSON shows no "-0.0".
    x.is_finite().then_some(x + 0.0)
}
/// [`finite`] of an optional value: `None` when absent or not finite.
pub(crate) fn finite_or_none(x: Option<f64>) -> Option<f64> {
    x.and_then(finite)
}

macro_rules! wire_struct {
    ($(#[$m:meta])* $name:ident { $($(#[$fm:meta])* $f:ident : $t:ty),* $(,)? }) => {
        $(#[$m])*
        #[derive(Debug, Clone, PartialEq, Serialize, Deserialize, Default, utoipa::ToSchema)]
        pub struct $name {
            $($(#[$fm])* #[serde(default, skip_serializing_if = "Option::is_none")] pub $f: Option<$t>,)*
        }
    };
}

wire_struct!(
    /// Vehicle-level results (model §6.3, §6.4).
    VehicleOut {
        /// `R_1`, m (absent on straight travel).
        radius_m: f64,
        /// `κ = 1/R_1`, 1/m (0 on straight travel; terrain §1).
        curvature_per_m: f64,
        /// `R_2`, m.
        rear_radius_m: f64,
        /// `R_J`, m.
        joint_radius_m: f64,
        /// `R_kin` at the solved articulation, m.
        kinematic_radius_m: f64,
        /// `β_kin(R)` (mode B), degrees.
        kinematic_articulation_deg: f64,
        /// `R_1/R_kin` (mode A) or `β/β_kin` (mode B).
        understeer_ratio: f64,
        /// β, degrees, signed (+ left).
        articulation_deg: f64,
        /// Ω, rad/s, signed.
        yaw_rate_rad_per_s: f64,
        /// ε, rad/s², signed.
        yaw_acceleration_rad_per_s2: f64,
        /// `J_x` on the front unit, N.
        joint_force_lateral_n: f64,
        /// `J_y` on the front unit, N.
        joint_force_longitudinal_n: f64,
        /// Joint force on the rear unit, rear axes, lateral, N.
        joint_force_rear_lateral_n: f64,
        /// Joint force on the rear unit, rear axes, longitudinal, N.
        joint_force_rear_longitudinal_n: f64,
        /// Hinge-pin load, lateral, N.
        pin_force_lateral_n: f64,
        /// Hinge-pin load, longitudinal, N.
        pin_force_longitudinal_n: f64,
        /// `M_J` on the front unit, N m.
        steering_moment_n_m: f64,
        /// `p_req`, Pa.
        steering_pressure_pa: f64,
        /// `turn` (cylinders hold the fold) or `counter`.
        #[schema(schema_with = super::schema::steering_direction)]
        steering_direction: String,
        /// Cylinder moment capacity at `p_max` in the turn direction (paper M1/M2), N m.
        steering_capacity_turn_n_m: f64,
        /// Capacity in the counter direction, N m.
        steering_capacity_counter_n_m: f64,
        /// Inner cylinder length, m.
        inner_cylinder_length_m: f64,
        /// Outer cylinder length, m.
        outer_cylinder_length_m: f64,
        /// `h1`, m.
        inner_cylinder_arm_m: f64,
        /// `h2`, m.
        outer_cylinder_arm_m: f64,
        /// `ΣF_T`, N.
        total_tractive_force_n: f64,
        /// `Σ F_T v`, W.
        drive_power_w: f64,
    }
);

wire_struct!(
    /// Per-unit results (model §6.2).
    UnitOut {
        /// `front` or `rear`.
        #[schema(schema_with = super::schema::unit_name)]
        unit: String,
        /// `N_k`, N.
        normal_load_n: f64,
        /// `c_x`, m.
        pressure_center_lateral_m: f64,
        /// `c_y`, m.
        pressure_center_longitudinal_m: f64,
        /// `R_k`, m.
        radius_m: f64,
        /// `Y_k`, m.
        ic_longitudinal_offset_m: f64,
        /// `X_k`, m (turning centre, unit axes).
        turning_centre_lateral_m: f64,
        /// δ_k, degrees.
        side_slip_deg: f64,
        /// `I`, `II` or `III`.
        #[schema(schema_with = super::schema::pressure_style)]
        pressure_style: String,
        /// `m g_x`, N.
        gravity_force_lateral_n: f64,
        /// `m g_y`, N.
        gravity_force_longitudinal_n: f64,
        /// `−m g cos α`, N.
        gravity_force_normal_n: f64,
        /// `−m a_Gx`, N.
        inertial_force_lateral_n: f64,
        /// `−m a_Gy`, N.
        inertial_force_longitudinal_n: f64,
        /// `−I ε`, N m.
        inertial_moment_n_m: f64,
        /// CG velocity, world axes (X contour, Y up the fall line, Z up), m/s.
        cg_velocity_world_m_per_s: [f64; 3],
        /// CG acceleration, world axes, m/s².
        cg_acceleration_world_m_per_s2: [f64; 3],
    }
);

wire_struct!(
    /// Per-track results (model §6.1).
    TrackOut {
        /// `front_inner`, `front_outer`, `rear_inner`, `rear_outer`.
        #[schema(schema_with = super::schema::track_name)]
        track: String,
        /// `F_z`, N.
        vertical_load_n: f64,
        /// `e`, m.
        load_offset_m: f64,
        /// Pressure at the front end, Pa.
        front_pressure_pa: f64,
        /// Pressure at the rear end, Pa.
        rear_pressure_pa: f64,
        /// `L_c`, m.
        contact_length_m: f64,
        /// `trapezoid`, `front_triangle`, `rear_triangle`.
        #[schema(schema_with = super::schema::contact)]
        contact: String,
        /// `A_i`, m.
        ic_lateral_offset_m: f64,
        /// `D_i`, m.
        ic_longitudinal_offset_m: f64,
        /// `v_i`, m/s.
        belt_speed_m_per_s: f64,
        /// `s_i`.
        slip: f64,
        /// Wong's `i`.
        wong_slip: f64,
        /// `z0`, m.
        sinkage_m: f64,
        /// `F_x`, N.
        lateral_force_n: f64,
        /// `F_y`, N.
        longitudinal_force_n: f64,
        /// `F_bx`, N.
        bulldozing_force_n: f64,
        /// `M_b`, N m.
        bulldozing_moment_n_m: f64,
        /// `R_c`, N.
        compaction_resistance_n: f64,
        /// `M_r`, N m.
        resisting_moment_n_m: f64,
        /// `F_R`, N.
        internal_resistance_n: f64,
        /// `F_T`, N.
        tractive_force_n: f64,
        /// `T = r_s F_T`, N m.
        driving_moment_n_m: f64,
        /// Same as `driving_moment_n_m`.
        sprocket_torque_n_m: f64,
        /// `M_O`, N m.
        yaw_moment_n_m: f64,
        /// `M_c`, N m.
        centre_moment_n_m: f64,
        /// Paper formula 41 (reconstructed), N m.
        paper41_moment_n_m: f64,
        /// η.
        friction_utilisation: f64,
    }
);

wire_struct!(
    /// Margins (model §5.6).
    MarginsOut {
        /// `min F_z/(N/2)`.
        min_load_ratio: f64,
        /// `L/6 − max|e|`, m.
        pitch_margin_m: f64,
        /// `L/2 − max|Y_k|`, m.
        lateral_reserve_m: f64,
        /// `1 − max η`.
        friction_reserve: f64,
        /// `p_max − p_req`, Pa.
        pressure_margin_pa: f64,
        /// `μ1 − tan α`.
        slope_friction_margin: f64,
    }
);

wire_struct!(
    /// Solver diagnostics.
    SolverOut {
        /// Newton iterations.
        iterations: u64,
        /// Residual evaluations.
        evaluations: u64,
        /// `‖r‖∞`.
        residual_inf: f64,
        /// Whole-vehicle balance, N.
        balance_check_n: f64,
        /// `converged`, `max_iterations`, `stalled`, `singular_jacobian`, `invalid_start`.
        #[schema(schema_with = super::schema::termination)]
        termination: String,
        /// Continuation stages.
        continuation_stages: u64,
        /// Largest slope reached by continuation when the branch ended below the request, deg.
        continuation_slope_deg: f64,
    }
);

impl From<&model::Margins> for MarginsOut {
    fn from(m: &model::Margins) -> Self {
        MarginsOut {
            min_load_ratio: finite(m.min_load_ratio),
            pitch_margin_m: finite_or_none(m.pitch_margin),
            lateral_reserve_m: finite_or_none(m.lateral_reserve),
            friction_reserve: finite_or_none(m.friction_reserve),
            pressure_margin_pa: finite_or_none(m.pressure_margin),
            slope_friction_margin: finite(m.slope_friction_margin),
        }
    }
}

/// SolveResponse (docs/api.md).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, utoipa::ToSchema)]
pub struct SolveResponse {
    /// Outcome: `ok` or the model §5.6 status that makes the turn infeasible (docs/api.md names).
    #[schema(schema_with = super::schema::status)]
    pub status: String,
    /// Feasible.
    pub feasible: bool,
    /// Warnings.
    #[schema(schema_with = super::schema::warnings)]
    pub warnings: Vec<String>,
    /// Model version.
    pub model_version: String,
    /// Vehicle.
    pub vehicle: VehicleOut,
    /// Units.
    pub units: Vec<UnitOut>,
    /// Tracks.
    pub tracks: Vec<TrackOut>,
    /// Margins.
    pub margins: MarginsOut,
    /// Solver.
    pub solver: SolverOut,
}

fn fin3(v: Option<[f64; 3]>) -> Option<[f64; 3]> {
    v.filter(|a| a.iter().all(|x| x.is_finite()))
}

impl From<&Solution> for SolveResponse {
    fn from(s: &Solution) -> Self {
        let v = &s.vehicle;
        let h = v.hydraulics;
        let vehicle = VehicleOut {
            radius_m: finite_or_none(v.radius),
            curvature_per_m: finite_or_none(v.curvature),
            rear_radius_m: finite_or_none(v.rear_radius),
            joint_radius_m: finite_or_none(v.joint_radius),
            kinematic_radius_m: finite_or_none(v.kinematic_radius),
            kinematic_articulation_deg: finite_or_none(
                v.kinematic_articulation.map(f64::to_degrees),
            ),
            understeer_ratio: finite_or_none(v.understeer_ratio),
            articulation_deg: finite_or_none(v.articulation.map(f64::to_degrees)),
            yaw_rate_rad_per_s: finite_or_none(v.yaw_rate),
            yaw_acceleration_rad_per_s2: finite_or_none(v.yaw_acceleration),
            joint_force_lateral_n: finite_or_none(v.joint_force.map(|j| j[0])),
            joint_force_longitudinal_n: finite_or_none(v.joint_force.map(|j| j[1])),
            joint_force_rear_lateral_n: finite_or_none(v.joint_force_rear.map(|j| j[0])),
            joint_force_rear_longitudinal_n: finite_or_none(v.joint_force_rear.map(|j| j[1])),
            pin_force_lateral_n: finite_or_none(v.pin_force.map(|j| j[0])),
            pin_force_longitudinal_n: finite_or_none(v.pin_force.map(|j| j[1])),
            steering_moment_n_m: finite_or_none(v.steering_moment),
            steering_pressure_pa: finite_or_none(h.map(|h| h.pressure)),
            steering_direction: h.map(|h| if h.turn_direction { "turn" } else { "counter" }.into()),
            steering_capacity_turn_n_m: finite_or_none(h.map(|h| h.capacity_turn)),
            steering_capacity_counter_n_m: finite_or_none(h.map(|h| h.capacity_counter)),
            inner_cylinder_length_m: finite_or_none(h.map(|h| h.cylinder_lengths[0])),
            outer_cylinder_length_m: finite_or_none(h.map(|h| h.cylinder_lengths[1])),
            inner_cylinder_arm_m: finite_or_none(h.map(|h| h.arms[0])),
            outer_cylinder_arm_m: finite_or_none(h.map(|h| h.arms[1])),
            total_tractive_force_n: finite_or_none(v.total_tractive_force),
            drive_power_w: finite_or_none(v.drive_power),
        };
        let units = s
            .units
            .iter()
            .zip(["front", "rear"])
            .map(|(u, name)| UnitOut {
                unit: Some(name.into()),
                normal_load_n: finite(u.normal_load),
                pressure_center_lateral_m: finite(u.pressure_center[0]),
                pressure_center_longitudinal_m: finite(u.pressure_center[1]),
                radius_m: finite_or_none(u.radius),
                ic_longitudinal_offset_m: finite_or_none(u.turning_centre.map(|c| c[1])),
                turning_centre_lateral_m: finite_or_none(u.turning_centre.map(|c| c[0])),
                side_slip_deg: finite_or_none(u.side_slip.map(f64::to_degrees)),
                pressure_style: u.style.map(|s| super::names::style_name(s).into()),
                gravity_force_lateral_n: finite(u.gravity_force[0]),
                gravity_force_longitudinal_n: finite(u.gravity_force[1]),
                gravity_force_normal_n: finite(u.gravity_force[2]),
                inertial_force_lateral_n: finite_or_none(u.inertial_force.map(|f| f[0])),
                inertial_force_longitudinal_n: finite_or_none(u.inertial_force.map(|f| f[1])),
                inertial_moment_n_m: finite_or_none(u.inertial_moment),
                cg_velocity_world_m_per_s: fin3(u.cg_velocity_world),
                cg_acceleration_world_m_per_s2: fin3(u.cg_acceleration_world),
            })
            .collect();
        let tracks = s
            .tracks
            .iter()
            .zip(super::names::TRACK_NAMES)
            .map(|(t, name)| {
                let p = t.pressure;
                let f = t.forces;
                TrackOut {
                    track: Some(name.into()),
                    vertical_load_n: finite(t.vertical_load),
                    load_offset_m: finite_or_none(p.map(|p| p.offset)),
                    front_pressure_pa: finite_or_none(p.map(|p| p.front)),
                    rear_pressure_pa: finite_or_none(p.map(|p| p.rear)),
                    contact_length_m: finite_or_none(p.map(|p| p.contact_length)),
                    contact: p.map(|p| super::names::contact_name(p.contact).into()),
                    ic_lateral_offset_m: finite_or_none(f.and_then(|f| f.ic_lateral_offset)),
                    ic_longitudinal_offset_m: finite_or_none(
                        f.and_then(|f| f.ic_longitudinal_offset),
                    ),
                    belt_speed_m_per_s: finite_or_none(f.map(|f| f.belt_speed)),
                    slip: finite_or_none(f.map(|f| f.slip)),
                    wong_slip: finite_or_none(f.map(|f| f.wong_slip)),
                    sinkage_m: finite_or_none(p.map(|p| p.sinkage)),
                    lateral_force_n: finite_or_none(f.map(|f| f.lateral_force)),
                    longitudinal_force_n: finite_or_none(f.map(|f| f.longitudinal_force)),
                    bulldozing_force_n: finite_or_none(f.map(|f| f.bulldozing_force)),
                    bulldozing_moment_n_m: finite_or_none(f.map(|f| f.bulldozing_moment)),
                    compaction_resistance_n: finite_or_none(f.map(|f| f.compaction_resistance)),
                    resisting_moment_n_m: finite_or_none(f.and_then(|f| f.resisting_moment)),
                    internal_resistance_n: finite(t.internal_resistance),
                    tractive_force_n: finite_or_none(f.map(|f| f.tractive_force)),
                    driving_moment_n_m: finite_or_none(f.map(|f| f.sprocket_torque)),
                    sprocket_torque_n_m: finite_or_none(f.map(|f| f.sprocket_torque)),
                    yaw_moment_n_m: finite_or_none(f.map(|f| f.yaw_moment)),
                    centre_moment_n_m: finite_or_none(f.map(|f| f.centre_moment)),
                    paper41_moment_n_m: finite_or_none(f.map(|f| f.paper41_moment)),
                    friction_utilisation: finite_or_none(f.map(|f| f.friction_utilisation)),
                }
            })
            .collect();
        let m = &s.margins;
        SolveResponse {
            status: s.status.name().into(),
            feasible: s.feasible,
            warnings: s.warnings.iter().map(|w| w.name().to_string()).collect(),
            model_version: MODEL_VERSION.into(),
            vehicle,
            units,
            tracks,
            margins: MarginsOut::from(m),
            solver: SolverOut {
                iterations: Some(s.solver.iterations as u64),
                evaluations: Some(s.solver.evaluations as u64),
                residual_inf: finite_or_none(s.solver.residual_inf),
                balance_check_n: finite_or_none(s.solver.balance_check),
                termination: s
                    .solver
                    .termination
                    .map(|t| super::names::termination_name(t).into()),
                continuation_stages: Some(s.solver.continuation_stages as u64),
                continuation_slope_deg: finite_or_none(
                    s.solver.continuation_slope.map(f64::to_degrees),
                ),
            },
        }
    }
}
