//! Typed inputs of the model (model §1) and their validation.
//!
//! Everything is SI (kg, m, s, N, Pa, rad). Validation names each field by its dotted wire path
//! (docs/api.md), with the range in the wire's units (degrees for angles), so a transport can pass the
//! violations through unchanged.

use super::error::{ModelError, Violation};

/// Standard gravity used by the paper, m/s² (spec header: `g = 9.8`).
pub const GRAVITY: f64 = 9.8;

/// One unit (front or rear) of the articulated vehicle (model §1.1, §1.2).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct UnitParams {
    /// Mass `m_k`, kg (100 … 50 000).
    pub mass: f64,
    /// Yaw inertia about the CG `I_zk`, kg m² (> 0; used only when `a ≠ 0`).
    pub yaw_inertia: f64,
    /// CG height above ground `h_k`, m (0.1 … 3).
    pub cg_height: f64,
    /// Static lateral CG offset `c_x0,k` from the unit centre, + = right, m (|·| < B/2).
    pub cg_lateral_offset: f64,
    /// Static longitudinal CG offset `c_y0,k`, + = forward, m (|·| < L/2; < L/6 recommended).
    pub cg_longitudinal_offset: f64,
    /// Distance from the unit centre to the articulation joint (`l1` or `l2`), m (> L/2).
    pub joint_distance: f64,
}

/// Track geometry and drive, identical on all four tracks (model §1.1).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TrackParams {
    /// Ground-contact length `L`, m (0.3 … 6).
    pub contact_length: f64,
    /// Shoe width `b`, m (0.05 … 1.2, `b < B`).
    pub width: f64,
    /// Tread (gauge) `B`: lateral distance between track centre-lines, m (0.3 … 4).
    pub gauge: f64,
    /// Sprocket pitch radius `r_s`, m (0.1 … 0.6).
    pub sprocket_radius: f64,
    /// Internal resistance coefficient `μ2` (0 … 0.2).
    pub internal_resistance: f64,
}

/// Articulation joint (model §1.2).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct JointParams {
    /// Hitch height `h_J`, m (0 … 2); used only with `joint_load_transfer`.
    pub height: f64,
    /// Articulation limit `β_max`, rad (0 … 89°).
    pub max_articulation: f64,
}

/// One steering cylinder (model §1.2: `D5/d5` left, `D6/d6` right).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Cylinder {
    /// Bore `D`, m (0.02 … 0.2).
    pub bore: f64,
    /// Rod diameter `d`, m (0 < d < D).
    pub rod: f64,
}

/// Steering hydraulics and cylinder anchor geometry (model §1.2, §6.4).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SteeringParams {
    /// Left cylinder (paper D5, d5).
    pub left: Cylinder,
    /// Right cylinder (paper D6, d6).
    pub right: Cylinder,
    /// Maximum circuit pressure `p_max`, Pa (1e6 … 35e6).
    pub max_pressure: f64,
    /// Lateral anchor offset `c_w`, m (> 0).
    pub anchor_lateral: f64,
    /// Joint → front-unit anchor distance `c_f`, m (> 0).
    pub anchor_front: f64,
    /// Joint → rear-unit anchor distance `c_r`, m (> 0).
    pub anchor_rear: f64,
}

/// The whole vehicle.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Vehicle {
    /// Front unit (k = 1).
    pub front: UnitParams,
    /// Rear unit (k = 2).
    pub rear: UnitParams,
    /// Track geometry shared by the four tracks.
    pub track: TrackParams,
    /// Articulation joint.
    pub joint: JointParams,
    /// Steering hydraulics.
    pub steering: SteeringParams,
}

impl Vehicle {
    /// The vehicle's mirror image in its longitudinal plane (model §2.6): lateral CG offsets
    /// negated, the left and right steering cylinders swapped. Right turns are solved as the
    /// mirrored vehicle's left turn; straight travel's mirror image uses it too.
    pub fn mirrored(&self) -> Vehicle {
        let mut v = *self;
        v.front.cg_lateral_offset = -self.front.cg_lateral_offset;
        v.rear.cg_lateral_offset = -self.rear.cg_lateral_offset;
        std::mem::swap(&mut v.steering.left, &mut v.steering.right);
        v
    }
}

/// Soil (model §1.3) plus the track–soil friction coefficient `μ1`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Soil {
    /// Bekker sinkage exponent `n` (0.1 … 2).
    pub n: f64,
    /// Bekker cohesive modulus `k_c`, N/m^(n+1) (≥ 0).
    pub kc: f64,
    /// Bekker frictional modulus `k_φ`, N/m^(n+2) (> 0).
    pub kphi: f64,
    /// Cohesion `c`, Pa (≥ 0).
    pub cohesion: f64,
    /// Angle of internal friction `φ`, rad (0 … 50°).
    pub friction_angle: f64,
    /// Janosi–Hanamoto shear deformation modulus `K`, m (0.001 … 0.1).
    pub shear_modulus: f64,
    /// Bulk unit weight `γ_s`, N/m³ (1e3 … 25e3).
    pub unit_weight: f64,
    /// Shoe–soil wall friction angle `φ_w`, rad (0 … φ, and φ + φ_w < 90°).
    pub shoe_friction_angle: f64,
    /// Track–soil friction coefficient `μ1` of the shear law (0.05 … 1.2).
    pub track_friction: f64,
    /// Hard surface: no sinkage, no bulldozing, no compaction.
    pub rigid: bool,
}

/// Terrain: a plane slope of one soil (model §1.3).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Terrain {
    /// Slope angle `α`, rad (0 ≤ α < 60°).
    pub slope: f64,
    /// Soil of the slope.
    pub soil: Soil,
}

/// How the turn is specified (model §1.4): input mode A or B. Magnitudes, > 0.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Steer {
    /// Mode A: articulation angle `|β|`, rad (0 < |β| < 89°).
    Articulation(f64),
    /// Mode B: front-unit centre radius `R_1`, m (> 0).
    Radius(f64),
    /// Mode B by curvature `κ = 1/R_1` of the front-unit centre's path, 1/m (≥ 0; 0 is
    /// straight travel, terrain §1).
    Curvature(f64),
}

/// Direction of the turn (model §2.6).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default)]
pub enum Turn {
    /// Counter-clockwise seen from above the slope: the canonical case.
    #[default]
    Left,
    /// Clockwise: computed as the mirror image of the left turn.
    Right,
}

/// Operating point (model §1.4).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct OperatingPoint {
    /// Heading `θ` of the front unit from straight up-slope, positive in the direction of
    /// turning, rad (any finite value; taken modulo 2π).
    pub heading: f64,
    /// Articulation angle or radius.
    pub steer: Steer,
    /// Speed of `O_1`, m/s (0 … 10.3).
    pub speed: f64,
    /// Tangential acceleration of `O_1`, m/s² (−3 … 3).
    pub acceleration: f64,
    /// Left or right.
    pub turn: Turn,
}

/// Drivetrain closure: the "three other equations" (model §5.3).
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Closure {
    /// All four belt speeds equal (rigid drive; the paper's eq. 37 as we read it).
    Lock,
    /// Open differential in each unit, units rigidly coupled.
    Diff,
    /// Equal slip of all four tracks.
    Slip,
    /// Belt speeds in fixed ratios `λ_i = ρ_i λ_1`, `ρ = (ρ_2, ρ_3, ρ_4)`.
    Prescribed([f64; 3]),
}

/// Shear-stress law (model §4.3).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum ShearLaw {
    /// `τ = μ1 p` (the paper).
    Coulomb,
    /// `τ = μ1 p (1 − e^(−j/K))`.
    Fjh,
    /// `τ = (c + p tan φ)(1 − e^(−j/K))`.
    Mcjh,
}

/// Unit headings used for gravity (model §1.5).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum AzimuthMode {
    /// `ψ_2 = θ − β`.
    Exact,
    /// `ψ_1 = ψ_2 = θ` (the paper's statement).
    Paper,
}

/// Sinkage model (model §4.1).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum SinkageMode {
    /// One sinkage per track from its mean pressure.
    Mean,
    /// Sinkage follows the local pressure along the track.
    Local,
}

/// Model switches (model §1.5).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ModelOptions {
    /// Drivetrain closure.
    pub closure: Closure,
    /// Shear-stress law.
    pub shear_law: ShearLaw,
    /// Lateral bulldozing by the soil wedge (§4.5).
    pub bulldozing: bool,
    /// Bekker compaction resistance (§4.6).
    pub compaction: bool,
    /// Centripetal acceleration in the inertial loads.
    pub centripetal: bool,
    /// The joint force at height `h_J` enters the roll/pitch balance.
    pub joint_load_transfer: bool,
    /// Headings used for gravity.
    pub azimuth_mode: AzimuthMode,
    /// Sinkage model.
    pub sinkage_mode: SinkageMode,
}

/// One complete question: vehicle, terrain, operating point and model.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Problem {
    /// The vehicle.
    pub vehicle: Vehicle,
    /// The slope and its soil.
    pub terrain: Terrain,
    /// Heading, steer input, speed and acceleration.
    pub operating_point: OperatingPoint,
    /// Model switches.
    pub model: ModelOptions,
}

/// Largest valid articulation input, rad (89°, model §1.2). Computed as the wire converts
/// degrees (`to_radians`), so that 89 on the wire is exactly the bound: `89.0 * PI / 180.0` is
/// one ulp larger, which let the exclusive bound of `articulation_deg` accept 89 (found by
/// `tests/openapi.rs`, which holds the documented ranges to the validator's).
pub const MAX_ARTICULATION_INPUT: f64 = 89.0_f64.to_radians();
/// Largest valid slope, rad (60°, exclusive).
pub const MAX_SLOPE: f64 = 60.0 * std::f64::consts::PI / 180.0;
/// Largest valid radius in mode B, m (our bound: beyond it the turn is straight driving).
pub const MAX_RADIUS: f64 = 10_000.0;
/// Largest valid curvature, 1/m (a radius of 0.1 m: far inside any vehicle's reach, so
/// tighter inputs are answered `steer_angle_limit` rather than refused).
pub const MAX_CURVATURE: f64 = 10.0;

/// The wire paths of the units' fields, so that validating a request writes no text.
const UNIT_FIELDS: [[&str; 6]; 2] = [
    [
        "vehicle.front.mass_kg",
        "vehicle.front.yaw_inertia_kg_m2",
        "vehicle.front.cg_height_m",
        "vehicle.front.cg_lateral_offset_m",
        "vehicle.front.cg_longitudinal_offset_m",
        "vehicle.front.joint_distance_m",
    ],
    [
        "vehicle.rear.mass_kg",
        "vehicle.rear.yaw_inertia_kg_m2",
        "vehicle.rear.cg_height_m",
        "vehicle.rear.cg_lateral_offset_m",
        "vehicle.rear.cg_longitudinal_offset_m",
        "vehicle.rear.joint_distance_m",
    ],
];

/// Collects violations; a range check fails on NaN too (comparisons with NaN are false).
struct Checker {
    out: Vec<Violation>,
}

impl Checker {
    fn closed(&mut self, field: &str, v: f64, lo: f64, hi: f64) {
        if !(v >= lo && v <= hi) {
            self.out
                .push(Violation::new(field, format!("must be in [{lo}, {hi}]")));
        }
    }
    /// `[lo, hi)` for an angle `v` in radians against bounds in degrees.
    fn half_open_deg(&mut self, field: &str, v: f64, lo: f64, hi: f64) {
        if !(v >= lo.to_radians() && v < hi.to_radians()) {
            self.out
                .push(Violation::new(field, format!("must be in [{lo}, {hi})")));
        }
    }
    fn positive(&mut self, field: &str, v: f64, hi: f64) {
        if !(v > 0.0 && v <= hi) {
            self.out
                .push(Violation::new(field, format!("must be in (0, {hi}]")));
        }
    }
    /// `reason` is only written for a violation (validation runs on every request).
    fn rule(&mut self, ok: bool, field: &str, reason: impl FnOnce() -> String) {
        if !ok {
            self.out.push(Violation::new(field, reason()));
        }
    }
    fn finite(&mut self, field: &str, v: f64) {
        self.rule(v.is_finite(), field, || "must be a finite number".into());
    }
}

fn deg(x: f64) -> f64 {
    x.to_degrees()
}

/// Rounds a derived bound for a message (so `0.95` does not print as `0.9500000000000001`).
fn show(x: f64) -> f64 {
    (x * 1e6).round() / 1e6
}

impl Problem {
    /// Checks every range of model §1; returns all violations at once.
    pub fn validate(&self) -> Result<(), ModelError> {
        let mut c = Checker { out: Vec::new() };
        let t = &self.vehicle.track;
        c.closed("vehicle.track.contact_length_m", t.contact_length, 0.3, 6.0);
        c.closed("vehicle.track.gauge_m", t.gauge, 0.3, 4.0);
        c.closed("vehicle.track.width_m", t.width, 0.05, 1.2);
        if t.width.is_finite() && t.gauge.is_finite() {
            c.rule(t.width < t.gauge, "vehicle.track.width_m", || {
                format!("must be smaller than gauge_m ({})", t.gauge)
            });
        }
        c.closed(
            "vehicle.track.sprocket_radius_m",
            t.sprocket_radius,
            0.1,
            0.6,
        );
        c.closed(
            "vehicle.track.internal_resistance_coefficient",
            t.internal_resistance,
            0.0,
            0.2,
        );
        for (fields, u) in [
            (UNIT_FIELDS[0], &self.vehicle.front),
            (UNIT_FIELDS[1], &self.vehicle.rear),
        ] {
            let [
                mass_kg,
                yaw_inertia_kg_m2,
                cg_height_m,
                cg_lateral_offset_m,
                cg_longitudinal_offset_m,
                joint_distance_m,
            ] = fields;
            c.closed(mass_kg, u.mass, 100.0, 50_000.0);
            c.positive(yaw_inertia_kg_m2, u.yaw_inertia, 1e7);
            c.closed(cg_height_m, u.cg_height, 0.1, 3.0);
            let half_b = show(t.gauge / 2.0);
            c.rule(
                u.cg_lateral_offset.abs() < t.gauge / 2.0,
                cg_lateral_offset_m,
                || format!("must be in (-{half_b}, {half_b}) (half the gauge)"),
            );
            let half_l = show(t.contact_length / 2.0);
            c.rule(
                u.cg_longitudinal_offset.abs() < t.contact_length / 2.0,
                cg_longitudinal_offset_m,
                || format!("must be in (-{half_l}, {half_l}) (half the contact length)"),
            );
            c.rule(
                u.joint_distance > t.contact_length / 2.0 && u.joint_distance <= 20.0,
                joint_distance_m,
                || {
                    format!(
                        "must be in ({}, 20] (more than half the contact length)",
                        show(t.contact_length / 2.0)
                    )
                },
            );
        }
        let j = &self.vehicle.joint;
        c.closed("vehicle.joint.height_m", j.height, 0.0, 2.0);
        c.rule(
            j.max_articulation > 0.0 && j.max_articulation <= MAX_ARTICULATION_INPUT,
            "vehicle.joint.max_articulation_deg",
            || "must be in (0, 89]".into(),
        );
        let s = &self.vehicle.steering;
        for cyl in [&s.left, &s.right] {
            c.closed("vehicle.steering.bore_m", cyl.bore, 0.02, 0.2);
            c.rule(
                cyl.rod > 0.0 && cyl.rod < cyl.bore,
                "vehicle.steering.rod_m",
                || format!("must be in (0, bore_m = {})", show(cyl.bore)),
            );
        }
        c.out.dedup();
        c.closed(
            "vehicle.steering.max_pressure_pa",
            s.max_pressure,
            1e6,
            35e6,
        );
        c.positive("vehicle.steering.anchor_lateral_m", s.anchor_lateral, 2.0);
        c.positive("vehicle.steering.anchor_front_m", s.anchor_front, 2.0);
        c.positive("vehicle.steering.anchor_rear_m", s.anchor_rear, 2.0);

        let tr = &self.terrain;
        // Compared in radians: the wire converts degrees with `to_radians`, and back-converting
        // 60° gives 59.999…, which a comparison in degrees would accept.
        c.half_open_deg("terrain.slope_deg", tr.slope, 0.0, 60.0);
        let so = &tr.soil;
        c.closed(
            "terrain.soil.track_friction_coefficient",
            so.track_friction,
            0.05,
            1.2,
        );
        c.closed("terrain.soil.shear_modulus_m", so.shear_modulus, 0.001, 0.1);
        // The ranges of model §1.3 hold for every soil record, a rigid one's too (it ignores
        // them, and the hard-surface preset keeps the dry-sand numbers).
        c.closed("terrain.soil.n", so.n, 0.1, 2.0);
        c.closed("terrain.soil.kc", so.kc, 0.0, 1e9);
        c.positive("terrain.soil.kphi", so.kphi, 1e12);
        c.closed("terrain.soil.cohesion_pa", so.cohesion, 0.0, 1e6);
        c.closed(
            "terrain.soil.friction_angle_deg",
            deg(so.friction_angle),
            0.0,
            50.0,
        );
        c.closed(
            "terrain.soil.unit_weight_n_per_m3",
            so.unit_weight,
            1e3,
            25e3,
        );
        let phi = deg(so.friction_angle);
        let phiw = deg(so.shoe_friction_angle);
        c.rule(
            phiw >= 0.0 && phiw <= phi.max(0.0) && phi + phiw < 90.0,
            "terrain.soil.shoe_friction_angle_deg",
            || {
                format!(
                    "must be in [0, friction_angle_deg = {}] and below 90 - friction_angle_deg",
                    show(phi)
                )
            },
        );

        let op = &self.operating_point;
        c.finite("operating_point.heading_deg", op.heading);
        c.closed("operating_point.speed_m_per_s", op.speed, 0.0, 10.3);
        c.closed(
            "operating_point.acceleration_m_per_s2",
            op.acceleration,
            -3.0,
            3.0,
        );
        match op.steer {
            Steer::Articulation(b) => c.rule(
                b > 0.0 && b < MAX_ARTICULATION_INPUT,
                "operating_point.articulation_deg",
                || "must be in (0, 89)".into(),
            ),
            Steer::Radius(r) => c.positive("operating_point.radius_m", r, MAX_RADIUS),
            Steer::Curvature(k) => {
                c.closed("operating_point.curvature_per_m", k, 0.0, MAX_CURVATURE);
                c.rule(
                    !(k == 0.0 && self.model.shear_law == ShearLaw::Coulomb),
                    "model.shear_law",
                    || {
                        "straight travel (curvature_per_m = 0) needs a slip-dependent shear law, \
                     fjh or mcjh: with coulomb the tracks stick and the force split between \
                     them is statically indeterminate"
                            .into()
                    },
                );
            }
        }
        if let Closure::Prescribed(rho) = self.model.closure {
            for (i, r) in rho.iter().enumerate() {
                c.rule(
                    *r > 0.0 && *r <= 10.0,
                    &format!("model.prescribed_ratios[{i}]"),
                    || "must be in (0, 10]".into(),
                );
            }
        }
        if c.out.is_empty() {
            Ok(())
        } else {
            Err(ModelError::InvalidInput(c.out))
        }
    }
}
