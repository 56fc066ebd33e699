//! Single-unit (classical skid-steer) mode for validation against Wong/Steeds (model §5.4).
//!
//! One rigid unit on two tracks, no joint, turning radius `R` given (`X_1 = −sqrt(R² − Y_1²)`).
//! Unknowns `(Y_1, λ_1, λ_2)`, residuals `(E_1x, E_1y, E_1z)`; the belt speeds are outputs.

use crate::model::error::{ModelError, Violation};
use crate::model::inputs::{GRAVITY, ShearLaw, SinkageMode, Soil};
use crate::model::physics::friction::Slip;
use crate::model::physics::friction::quadrature::Resolution;
use crate::model::physics::kinematics::cg_acceleration;
use crate::model::physics::loads::LoadFailure;
use crate::model::physics::track::{self, TrackForces, UnitModel};
use crate::model::solver::newton::{self, MAX_DIM, NewtonConfig, System, Termination, Vector};

/// A single tracked unit turning on a slope.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SingleUnit {
    /// Mass, kg (> 0).
    pub mass: f64,
    /// Yaw inertia, kg m² (> 0).
    pub yaw_inertia: f64,
    /// CG height, m (≥ 0).
    pub cg_height: f64,
    /// Contact length `L`, m (> 0).
    pub length: f64,
    /// Shoe width `b`, m (0 < b < B). Narrow tracks (`b → 0`) reproduce Steeds' closed form.
    pub width: f64,
    /// Gauge `B`, m (> 0). Not limited to the articulated vehicle's 4 m: Wong's `B/L → ∞`.
    pub gauge: f64,
    /// Internal resistance `μ2`.
    pub mu2: f64,
    /// Soil and `μ1`.
    pub soil: Soil,
    /// Slope angle, rad.
    pub slope: f64,
    /// Heading from up-slope, rad.
    pub heading: f64,
    /// Radius of the unit centre, m (> 0).
    pub radius: f64,
    /// Speed, m/s (≥ 0).
    pub speed: f64,
    /// Shear law.
    pub shear_law: ShearLaw,
    /// Lateral bulldozing on.
    pub bulldozing: bool,
    /// Compaction resistance on.
    pub compaction: bool,
    /// Centripetal acceleration in the loads.
    pub centripetal: bool,
    /// Force the quadrature path for Coulomb too.
    pub quadrature: Option<Resolution>,
}

/// Single-unit answer.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SingleUnitSolution {
    /// Newton termination.
    pub termination: Termination,
    /// Iterations.
    pub iterations: usize,
    /// Scaled residual `‖r‖∞`.
    pub residual_inf: f64,
    /// IC longitudinal offset `Y_1`, m.
    pub y1: f64,
    /// `λ` of the inner and outer track, m.
    pub lambda: [f64; 2],
    /// Lateral IC offsets `A_i` (inner, outer), m.
    pub ic_lateral_offset: [f64; 2],
    /// Track loads, N.
    pub loads: [f64; 2],
    /// Ground forces on the inner and outer track.
    pub tracks: [TrackForces; 2],
    /// Sprocket forces `F_T = F_y + μ2 F_z` (inner, outer), N.
    pub tractive_force: [f64; 2],
}

struct Sys {
    model: UnitModel,
    state: Result<crate::model::physics::track::UnitState, LoadFailure>,
    radius: f64,
    speed: f64,
    centripetal: bool,
    g: [f64; 2],
    g_normal: f64,
}

impl Sys {
    fn eval(
        &self,
        u: &Vector,
    ) -> Result<
        (
            crate::model::physics::track::UnitState,
            [TrackForces; 2],
            Vector,
        ),
        LoadFailure,
    > {
        let y1 = u[0];
        if !(y1.abs() < self.radius) {
            return Err(LoadFailure::Pitch);
        }
        let x1 = -(self.radius * self.radius - y1 * y1).sqrt();
        let m = &self.model;
        let st = if self.centripetal {
            let omega = self.speed / self.radius;
            let r_g = [m.cg_offset[0] - x1, m.cg_offset[1] - y1];
            let a = cg_acceleration(r_g, omega, 0.0, true);
            m.state(
                self.g_normal,
                [self.g[0] - a[0], self.g[1] - a[1]],
                [0.0; 2],
            )?
        } else {
            self.state?
        };
        let tf = m.forces(
            &st,
            [
                Slip::from_centre(x1, y1, u[1]),
                Slip::from_centre(x1, y1, u[2]),
            ],
        );
        let e = m.external(&st, &tf, 0.0);
        let w = m.mass * GRAVITY;
        let mut r = [0.0; MAX_DIM];
        r[0] = e[0] / w;
        r[1] = e[1] / w;
        r[2] = e[2] / (w * m.length);
        Ok((st, tf, r))
    }
}

impl System for Sys {
    type Failure = LoadFailure;
    fn dim(&self) -> usize {
        3
    }
    fn scale(&self, j: usize) -> f64 {
        if j == 0 {
            self.model.length
        } else {
            self.radius.max(self.model.length)
        }
    }
    fn residual(&self, u: &Vector, r: &mut Vector) -> Result<(), LoadFailure> {
        *r = self.eval(u)?.2;
        Ok(())
    }
}

/// Solves the single-unit skid-steer equilibrium (model §5.4).
pub fn solve_single_unit(p: &SingleUnit) -> Result<SingleUnitSolution, ModelError> {
    let mut bad = Vec::new();
    for (f, v) in [
        ("mass", p.mass),
        ("yaw_inertia", p.yaw_inertia),
        ("length", p.length),
        ("width", p.width),
        ("gauge", p.gauge),
        ("radius", p.radius),
    ] {
        if !(v > 0.0 && v.is_finite()) {
            bad.push(Violation::new(f, "must be a positive finite number"));
        }
    }
    if !(p.width < p.gauge) {
        bad.push(Violation::new("width", "must be smaller than gauge"));
    }
    if !(p.cg_height >= 0.0
        && p.speed >= 0.0
        && p.slope >= 0.0
        && p.slope < 1.2
        && p.heading.is_finite())
    {
        bad.push(Violation::new(
            "operating point",
            "cg_height, speed ≥ 0, slope in [0, 1.2) rad",
        ));
    }
    if !bad.is_empty() {
        return Err(ModelError::InvalidInput(bad));
    }
    let model = UnitModel {
        mass: p.mass,
        yaw_inertia: p.yaw_inertia,
        cg_height: p.cg_height,
        cg_offset: [0.0; 2],
        length: p.length,
        width: p.width,
        gauge: p.gauge,
        mu2: p.mu2,
        joint_height: 0.0,
        soil: p.soil,
        law: track::law(p.shear_law, &p.soil),
        bulldozing: p.bulldozing && !p.soil.rigid,
        compaction: p.compaction && !p.soil.rigid,
        sinkage_mode: SinkageMode::Mean,
        wedge_blend: crate::model::physics::track::WEDGE_DRIFT_BLEND,
        quadrature: p.quadrature,
    };
    let (s, c) = p.heading.sin_cos();
    let g = [-GRAVITY * p.slope.sin() * s, -GRAVITY * p.slope.sin() * c];
    let g_normal = GRAVITY * p.slope.cos();
    let sys = Sys {
        model,
        state: model.state(g_normal, g, [0.0; 2]),
        radius: p.radius,
        speed: p.speed,
        centripetal: p.centripetal,
        g,
        g_normal,
    };
    let lines = track::track_lines(p.gauge);
    let mut u0 = [0.0; MAX_DIM];
    u0[1] = lines[0] + p.radius;
    u0[2] = lines[1] + p.radius;
    let rep = newton::solve(&sys, &u0, &NewtonConfig::default());
    let (st, tf, _) = sys.eval(&rep.u).map_err(|_| {
        ModelError::InvalidInput(vec![Violation::new("slope", "the unit tips over")])
    })?;
    let x1 = -(p.radius * p.radius - rep.u[0] * rep.u[0]).sqrt();
    Ok(SingleUnitSolution {
        termination: rep.termination,
        iterations: rep.iterations,
        residual_inf: rep.residual_inf,
        y1: rep.u[0],
        lambda: [rep.u[1], rep.u[2]],
        ic_lateral_offset: [x1 + rep.u[1] - lines[0], x1 + rep.u[2] - lines[1]],
        loads: st.loads.track_loads,
        tracks: tf,
        tractive_force: [
            tf[0].friction.fy + st.internal[0],
            tf[1].friction.fy + st.internal[1],
        ],
    })
}
