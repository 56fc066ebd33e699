//! Named parameter sets (model §7, docs/api.md preset names).
//!
//! The vehicle and hydraulics are the spec's *proposed* Bv206-class values (the paper's Tables
//! 1–4 are lost); the soils are Wong's Table 2.3 rows with our `K`, `γ_s`, `φ_w` (model §7.4).

use super::inputs::{
    AzimuthMode, Closure, Cylinder, JointParams, ModelOptions, OperatingPoint, Problem, ShearLaw,
    SinkageMode, Soil, Steer, SteeringParams, Terrain, TrackParams, Turn, UnitParams, Vehicle,
};

/// The model §8.2 reference question: Bv206-class vehicle, dry sand, `paper` preset (LOCK),
/// left turn at v = 2 m/s, a = 0, at the given slope, heading and articulation (degrees).
pub fn reference_problem(slope_deg: f64, heading_deg: f64, beta_deg: f64) -> Problem {
    Problem {
        vehicle: bv206_class(),
        terrain: Terrain {
            slope: slope_deg.to_radians(),
            soil: soil("dry_sand").expect("dry_sand is a preset"),
        },
        operating_point: OperatingPoint {
            heading: heading_deg.to_radians(),
            steer: Steer::Articulation(beta_deg.to_radians()),
            speed: 2.0,
            acceleration: 0.0,
            turn: Turn::Left,
        },
        model: model("paper").expect("paper is a preset"),
    }
}

/// Names of the vehicle presets.
pub const VEHICLE_PRESETS: [&str; 2] = ["bv206_class", "compact"];
/// Names of the model presets.
pub const MODEL_PRESETS: [&str; 2] = ["paper", "physical"];

/// The proposed Bv206-class vehicle (model §7.1 + §7.3).
pub fn bv206_class() -> Vehicle {
    let cyl = Cylinder {
        bore: 0.063,
        rod: 0.035,
    };
    let unit = |mass: f64| UnitParams {
        mass,
        yaw_inertia: 1.02 * mass,
        cg_height: 0.9,
        cg_lateral_offset: 0.0,
        cg_longitudinal_offset: 0.0,
        joint_distance: 1.8,
    };
    Vehicle {
        front: unit(3000.0),
        rear: unit(2500.0),
        track: TrackParams {
            contact_length: 1.9,
            width: 0.62,
            gauge: 1.25,
            sprocket_radius: 0.25,
            internal_resistance: 0.05,
        },
        joint: JointParams {
            height: 0.6,
            max_articulation: 35f64.to_radians(),
        },
        steering: SteeringParams {
            left: cyl,
            right: cyl,
            max_pressure: 14e6,
            anchor_lateral: 0.25,
            anchor_front: 0.35,
            anchor_rear: 0.35,
        },
    }
}

/// The compact alternative geometry of the model §7.1 note (`L = 1.6`, `b = 0.5`, `B = 1.2`,
/// `l1 = l2 = 1.2` m), otherwise as `bv206_class`.
pub fn compact() -> Vehicle {
    let mut v = bv206_class();
    v.track.contact_length = 1.6;
    v.track.width = 0.5;
    v.track.gauge = 1.2;
    v.front.joint_distance = 1.2;
    v.rear.joint_distance = 1.2;
    v
}

/// A vehicle preset by name.
pub fn vehicle(name: &str) -> Option<Vehicle> {
    match name {
        "bv206_class" => Some(bv206_class()),
        "compact" => Some(compact()),
        _ => None,
    }
}

/// A model preset by name (model §1.5).
pub fn model(name: &str) -> Option<ModelOptions> {
    match name {
        "paper" => Some(ModelOptions {
            closure: Closure::Lock,
            shear_law: ShearLaw::Coulomb,
            bulldozing: true,
            compaction: false,
            centripetal: false,
            joint_load_transfer: false,
            azimuth_mode: AzimuthMode::Exact,
            sinkage_mode: SinkageMode::Mean,
        }),
        "physical" => Some(ModelOptions {
            closure: Closure::Diff,
            shear_law: ShearLaw::Coulomb,
            bulldozing: true,
            compaction: true,
            centripetal: true,
            joint_load_transfer: true,
            azimuth_mode: AzimuthMode::Exact,
            sinkage_mode: SinkageMode::Mean,
        }),
        _ => None,
    }
}

/// Soil preset rows: name, n, k_c (kN/m^(n+1)), k_φ (kN/m^(n+2)), c (kPa), φ (°), K (m),
/// γ_s (kN/m³), φ_w (°). Spec §7.4.
/// One row: name, n, k_c, k_φ, c, φ, K, γ_s, φ_w (units as above).
type SoilRow = (&'static str, f64, f64, f64, f64, f64, f64, f64, f64);

const SOIL_ROWS: [SoilRow; 14] = [
    (
        "dry_sand", 1.1, 0.99, 1528.43, 1.04, 28.0, 0.025, 15.7, 15.0,
    ),
    ("snow_us", 1.6, 4.37, 196.72, 1.03, 19.7, 0.04, 3.0, 10.0),
    (
        "snow_sweden",
        1.44,
        10.55,
        66.08,
        6.0,
        20.7,
        0.04,
        3.0,
        10.0,
    ),
    (
        "sandy_loam_15",
        0.7,
        5.27,
        1515.04,
        1.72,
        29.0,
        0.025,
        16.0,
        15.0,
    ),
    (
        "sandy_loam_22",
        0.2,
        2.56,
        43.12,
        1.38,
        38.0,
        0.025,
        17.0,
        15.0,
    ),
    (
        "sandy_loam_michigan_11",
        0.9,
        52.53,
        1127.97,
        4.83,
        20.0,
        0.025,
        16.0,
        15.0,
    ),
    (
        "sandy_loam_michigan_23",
        0.4,
        11.42,
        808.96,
        9.65,
        35.0,
        0.025,
        17.0,
        15.0,
    ),
    (
        "clayey_soil_38",
        0.5,
        13.19,
        692.15,
        4.14,
        13.0,
        0.01,
        16.0,
        10.0,
    ),
    (
        "clayey_soil_55",
        0.7,
        16.03,
        1262.53,
        2.07,
        10.0,
        0.01,
        16.0,
        10.0,
    ),
    (
        "heavy_clay_25",
        0.13,
        12.70,
        1555.95,
        68.95,
        34.0,
        0.006,
        18.0,
        15.0,
    ),
    (
        "heavy_clay_40",
        0.11,
        1.84,
        103.27,
        20.69,
        6.0,
        0.03,
        17.0,
        5.0,
    ),
    (
        "lean_clay_22",
        0.2,
        16.43,
        1724.69,
        68.95,
        20.0,
        0.006,
        18.0,
        10.0,
    ),
    (
        "lean_clay_32",
        0.15,
        1.52,
        119.61,
        13.79,
        11.0,
        0.03,
        17.0,
        5.0,
    ),
    (
        "lete_sand",
        0.79,
        102.0,
        5301.0,
        1.3,
        31.1,
        0.012,
        16.0,
        15.0,
    ),
];

/// Every soil preset name, `hard_surface` first.
pub fn soil_names() -> Vec<&'static str> {
    std::iter::once("hard_surface")
        .chain(SOIL_ROWS.iter().map(|r| r.0))
        .collect()
}

/// Default track–soil friction coefficient `μ1` of every soil preset (docs/api.md).
pub const PRESET_TRACK_FRICTION: f64 = 0.5;

/// A soil preset by name. `hard_surface` is rigid: its Bekker and wedge numbers are ignored
/// (they are set to the dry-sand row so that the record stays complete), and its shear strength
/// is the tracks' friction, `c = 0` and `φ = atan μ1` (model §7.4; the MCJH law takes them from
/// `μ1` on any rigid surface, whatever the record says).
pub fn soil(name: &str) -> Option<Soil> {
    if name == "hard_surface" {
        let mut s = soil("dry_sand")?;
        s.rigid = true;
        s.shear_modulus = 0.005;
        s.cohesion = 0.0;
        s.friction_angle = PRESET_TRACK_FRICTION.atan();
        return Some(s);
    }
    let r = SOIL_ROWS.iter().find(|r| r.0 == name)?;
    Some(Soil {
        n: r.1,
        kc: r.2 * 1e3,
        kphi: r.3 * 1e3,
        cohesion: r.4 * 1e3,
        friction_angle: r.5.to_radians(),
        shear_modulus: r.6,
        unit_weight: r.7 * 1e3,
        shoe_friction_angle: r.8.to_radians(),
        track_friction: PRESET_TRACK_FRICTION,
        rigid: false,
    })
}
