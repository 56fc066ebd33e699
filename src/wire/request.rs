//! Request DTOs of docs/api.md, preset merging (RFC 7396 merge patch over the named preset) and the
//! conversion to the core's typed [`Problem`](crate::model::Problem) (degrees → radians here, nowhere else).

use serde::de::DeserializeOwned;
use serde::{Deserialize, Serialize};
use serde_json::Value;

use super::error::{ErrorKind, ServiceError};
use super::input::SoilInput;
use crate::model::{self, presets};

/// One unit of the vehicle (docs/api.md `vehicle.front` / `vehicle.rear`; model §1.1).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, utoipa::ToSchema)]
#[serde(deny_unknown_fields)]
#[schema(as = Unit)]
pub struct UnitDto {
    /// Mass of the unit, kg, in [100, 50000].
    #[schema(minimum = 100.0, maximum = 50000.0)]
    pub mass_kg: f64,
    /// Yaw moment of inertia about the unit's centre of gravity, kg m², in (0, 1e7].
    #[schema(exclusive_minimum = 0.0, maximum = 1e7)]
    pub yaw_inertia_kg_m2: f64,
    /// Height of the centre of gravity above the ground, m, in [0.1, 3].
    #[schema(minimum = 0.1, maximum = 3.0)]
    pub cg_height_m: f64,
    /// Lateral offset of the centre of gravity, m, + right; |offset| below half `track.gauge_m`.
    pub cg_lateral_offset_m: f64,
    /// Longitudinal offset of the centre of gravity, m, + forward; |offset| below half
    /// `track.contact_length_m`.
    pub cg_longitudinal_offset_m: f64,
    /// Distance from the unit's centre to the articulation joint, m, in (contact_length_m / 2, 20].
    #[schema(maximum = 20.0)]
    pub joint_distance_m: f64,
}

/// Track geometry, the same on all four tracks (docs/api.md `vehicle.track`; model §1.1).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, utoipa::ToSchema)]
#[serde(deny_unknown_fields)]
#[schema(as = Track)]
pub struct TrackDto {
    /// Ground contact length of one track, m, in [0.3, 6].
    #[schema(minimum = 0.3, maximum = 6.0)]
    pub contact_length_m: f64,
    /// Track width, m, in [0.05, 1.2] and below `gauge_m`.
    #[schema(minimum = 0.05, maximum = 1.2)]
    pub width_m: f64,
    /// Track gauge (centre to centre), m, in [0.3, 4].
    #[schema(minimum = 0.3, maximum = 4.0)]
    pub gauge_m: f64,
    /// Sprocket radius, m, in [0.1, 0.6].
    #[schema(minimum = 0.1, maximum = 0.6)]
    pub sprocket_radius_m: f64,
    /// Internal running resistance coefficient μ2 (dimensionless), in [0, 0.2].
    #[schema(minimum = 0.0, maximum = 0.2)]
    pub internal_resistance_coefficient: f64,
}

/// Articulation joint (docs/api.md `vehicle.joint`).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, utoipa::ToSchema)]
#[serde(deny_unknown_fields)]
#[schema(as = Joint)]
pub struct JointDto {
    /// Height of the joint above the ground, m, in [0, 2].
    #[schema(minimum = 0.0, maximum = 2.0)]
    pub height_m: f64,
    /// Largest articulation angle the joint allows, degrees, in (0, 89].
    #[schema(exclusive_minimum = 0.0, maximum = 89.0)]
    pub max_articulation_deg: f64,
}

/// Steering hydraulics (docs/api.md `vehicle.steering`); both cylinders alike.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, utoipa::ToSchema)]
#[serde(deny_unknown_fields)]
#[schema(as = Steering)]
pub struct SteeringDto {
    /// Cylinder bore, m, in [0.02, 0.2].
    #[schema(minimum = 0.02, maximum = 0.2)]
    pub bore_m: f64,
    /// Piston rod diameter, m, in (0, bore_m).
    #[schema(exclusive_minimum = 0.0)]
    pub rod_m: f64,
    /// Relief pressure of the steering circuit, Pa, in [1e6, 35e6].
    #[schema(minimum = 1e6, maximum = 35e6)]
    pub max_pressure_pa: f64,
    /// Lateral distance of the cylinder anchors from the centre line, m, in (0, 2].
    #[schema(exclusive_minimum = 0.0, maximum = 2.0)]
    pub anchor_lateral_m: f64,
    /// Distance of the front anchors ahead of the joint, m, in (0, 2].
    #[schema(exclusive_minimum = 0.0, maximum = 2.0)]
    pub anchor_front_m: f64,
    /// Distance of the rear anchors behind the joint, m, in (0, 2].
    #[schema(exclusive_minimum = 0.0, maximum = 2.0)]
    pub anchor_rear_m: f64,
}

/// Vehicle, every field given (a request's `vehicle` after its preset is merged; see
/// `VehicleInput` for what a request may send).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, utoipa::ToSchema)]
#[serde(deny_unknown_fields)]
#[schema(as = Vehicle)]
pub struct VehicleDto {
    /// Front unit.
    pub front: UnitDto,
    /// Rear unit.
    pub rear: UnitDto,
    /// Tracks.
    pub track: TrackDto,
    /// Joint.
    pub joint: JointDto,
    /// Steering.
    pub steering: SteeringDto,
}

/// Soil, every field given (after the preset merge; model §1.3, §7.4). The ranges of model §1.3
/// hold for a rigid soil's record too (a hard surface ignores its Bekker and wedge numbers).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, utoipa::ToSchema)]
#[serde(deny_unknown_fields)]
#[schema(as = Soil)]
pub struct SoilDto {
    /// Bekker sinkage exponent n (dimensionless), in [0.1, 2].
    pub n: f64,
    /// Bekker cohesive modulus k_c, N/m^(n+1), in [0, 1e9].
    pub kc: f64,
    /// Bekker frictional modulus k_φ, N/m^(n+2), in (0, 1e12].
    pub kphi: f64,
    /// Soil cohesion c, Pa, in [0, 1e6].
    pub cohesion_pa: f64,
    /// Internal friction angle φ, degrees, in [0, 50].
    pub friction_angle_deg: f64,
    /// Shear deformation modulus K, m, in [0.001, 0.1].
    #[schema(minimum = 0.001, maximum = 0.1)]
    pub shear_modulus_m: f64,
    /// Unit weight γ of the soil, N/m³, in [1000, 25000].
    pub unit_weight_n_per_m3: f64,
    /// Track shoe–soil friction angle, degrees, in [0, friction_angle_deg] and below
    /// 90 − friction_angle_deg.
    pub shoe_friction_angle_deg: f64,
    /// Track–ground friction coefficient μ1 (dimensionless), in [0.05, 1.2].
    #[schema(minimum = 0.05, maximum = 1.2)]
    pub track_friction_coefficient: f64,
    /// Hard surface: no sinkage, no bulldozing, Coulomb friction μ1 only.
    pub rigid: bool,
}

/// Terrain: a plane slope of one soil.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, utoipa::ToSchema)]
#[serde(deny_unknown_fields)]
#[schema(as = Terrain)]
pub struct TerrainDto {
    /// Slope angle, degrees, in [0, 60); may be omitted when swept.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    #[schema(minimum = 0.0, exclusive_maximum = 60.0)]
    pub slope_deg: Option<f64>,
    /// Soil.
    pub soil: SoilDto,
}

/// Turn direction on the wire.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default, utoipa::ToSchema)]
#[serde(rename_all = "lowercase")]
#[schema(as = Turn)]
pub enum TurnDto {
    /// Left (default).
    #[default]
    Left,
    /// Right.
    Right,
}

/// The default speed of the front unit's centre, m/s (docs/api.md).
pub(crate) fn default_speed() -> f64 {
    2.0
}

/// Operating point: exactly one of `articulation_deg` (mode A), `radius_m` (mode B) and
/// `curvature_per_m` (mode B by curvature; 0 is straight travel, terrain §1), unless the
/// sweep supplies it.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, utoipa::ToSchema)]
#[serde(deny_unknown_fields)]
#[schema(as = OperatingPoint)]
pub struct OperatingPointDto {
    /// Heading on the slope, degrees from straight up-slope, positive in the direction of
    /// turning; any finite value, taken modulo 360; may be omitted when swept.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub heading_deg: Option<f64>,
    /// Articulation angle (mode A), degrees, a magnitude in (0, 89).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    #[schema(exclusive_minimum = 0.0, exclusive_maximum = 89.0)]
    pub articulation_deg: Option<f64>,
    /// Turning radius of the front unit's centre (mode B), m, in (0, 10000].
    #[serde(default, skip_serializing_if = "Option::is_none")]
    #[schema(exclusive_minimum = 0.0, maximum = 10000.0)]
    pub radius_m: Option<f64>,
    /// Path curvature κ = 1/R of the front unit's centre (mode B by curvature), 1/m, in
    /// [0, 10]; 0 is straight travel and needs shear law fjh or mcjh (terrain §1).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    #[schema(minimum = 0.0, maximum = 10.0)]
    pub curvature_per_m: Option<f64>,
    /// Speed of the front unit's centre, m/s, in [0, 10.3]; default 2.
    #[serde(default = "default_speed")]
    #[schema(minimum = 0.0, maximum = 10.3, default = 2.0)]
    pub speed_m_per_s: f64,
    /// Tangential acceleration, m/s², in [−3, 3]; default 0.
    #[serde(default)]
    #[schema(minimum = -3.0, maximum = 3.0, default = 0.0)]
    pub acceleration_m_per_s2: f64,
    /// Turn direction; default left.
    #[serde(default)]
    pub turn: TurnDto,
}

/// Drive closure: how the four belt speeds are tied together (model §5.4).
/// `lock`: all four belt speeds equal; `diff`: an open differential in each unit, the units
/// rigidly coupled; `slip`: equal slip ratio; `prescribed`: belt speed ratios to track 1 given in
/// `model.prescribed_ratios`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, utoipa::ToSchema)]
#[serde(rename_all = "lowercase")]
#[schema(as = Closure)]
pub enum ClosureDto {
    /// LOCK.
    Lock,
    /// DIFF.
    Diff,
    /// SLIP.
    Slip,
    /// PRESCRIBED (needs `prescribed_ratios`).
    Prescribed,
}

/// Shear stress law of the track–soil contact (model §3): `coulomb` (full shear strength at any
/// slip), `fjh` (Janosi–Hanamoto), `mcjh` (modified Janosi–Hanamoto). Straight travel needs
/// `fjh` or `mcjh`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, utoipa::ToSchema)]
#[serde(rename_all = "lowercase")]
#[schema(as = ShearLaw)]
pub enum ShearLawDto {
    /// Coulomb.
    Coulomb,
    /// FJH.
    Fjh,
    /// MCJH.
    Mcjh,
}

/// Rear-unit azimuth: `exact` (ψ2 = ψ1 − β) or `paper` (ψ1 = ψ2 = θ, the paper's statement).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, utoipa::ToSchema)]
#[serde(rename_all = "lowercase")]
#[schema(as = AzimuthMode)]
pub enum AzimuthDto {
    /// Exact.
    Exact,
    /// Paper.
    Paper,
}

/// Sinkage: `mean` (one sinkage per track from its mean pressure, default) or `local`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default, utoipa::ToSchema)]
#[serde(rename_all = "lowercase")]
#[schema(as = SinkageMode)]
pub enum SinkageDto {
    /// Mean (default).
    #[default]
    Mean,
    /// Local.
    Local,
}

/// Model switches, every field given (after the preset merge; model §1.5). Presets: `paper`
/// (the paper's assumptions) and `physical`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, utoipa::ToSchema)]
#[serde(deny_unknown_fields)]
#[schema(as = Model)]
pub struct ModelDto {
    /// Drive closure.
    pub closure: ClosureDto,
    /// Shear law.
    pub shear_law: ShearLawDto,
    /// Bulldozing resistance of the track sides (model §4.3).
    pub bulldozing: bool,
    /// Compaction (Bekker motion) resistance.
    pub compaction: bool,
    /// Centripetal acceleration of the units in the equilibrium.
    pub centripetal: bool,
    /// Joint force at the joint height enters the roll and pitch balance.
    pub joint_load_transfer: bool,
    /// Rear-unit azimuth.
    pub azimuth_mode: AzimuthDto,
    /// Sinkage mode (our addition; default mean; `null` in an override of a preset restores
    /// the default, RFC 7396).
    #[serde(default)]
    #[schema(nullable)]
    pub sinkage_mode: SinkageDto,
    /// `ρ_2, ρ_3, ρ_4`: belt speeds of tracks 2–4 over track 1's, each in (0, 10]; required with
    /// closure `prescribed`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    #[schema(min_items = 3, max_items = 3)]
    pub prescribed_ratios: Option<[f64; 3]>,
}

/// A SolveRequest after preset resolution.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, utoipa::ToSchema)]
#[serde(deny_unknown_fields)]
pub struct SolveRequestDto {
    /// Vehicle.
    pub vehicle: VehicleDto,
    /// Terrain.
    pub terrain: TerrainDto,
    /// Operating point.
    pub operating_point: OperatingPointDto,
    /// Model.
    pub model: ModelDto,
}

/// What a request's `terrain` holds: the soil, and the slope where the request takes one
/// (`/v1/solve`, `/v1/sweep`, an envelope with `quantity: min_radius`).
#[derive(Debug, Clone, PartialEq, Deserialize, utoipa::ToSchema)]
#[serde(deny_unknown_fields)]
pub struct TerrainInput {
    /// Slope angle, degrees, in [0, 60); may be omitted when swept, and only given where the
    /// request takes one.
    #[serde(default, deserialize_with = "crate::wire::input::present")]
    #[schema(minimum = 0.0, exclusive_maximum = 60.0)]
    pub slope_deg: Option<f64>,
    /// Soil: a preset and overrides, or every field.
    #[schema(schema_with = crate::wire::schema::soil_input)]
    pub soil: SoilInput,
}

/// A request struct with the preset-able `vehicle` and `model` (typed inputs, their schemas the
/// `*Input` ones), plus the fields listed.
macro_rules! sectioned_request {
    (
        $(#[$meta:meta])*
        $name:ident { $($(#[$fm:meta])* $f:ident : $t:ty,)* }
    ) => {
        #[derive(Debug, Clone, PartialEq, serde::Deserialize, utoipa::ToSchema)]
        #[serde(deny_unknown_fields)]
        $(#[$meta])*
        pub struct $name {
            /// Vehicle: a preset and overrides, or every field.
            #[schema(schema_with = crate::wire::schema::vehicle_input)]
            pub vehicle: crate::wire::input::VehicleInput,
            /// Model switches: a preset and overrides, or every field.
            #[schema(schema_with = crate::wire::schema::model_input)]
            pub model: crate::wire::input::ModelInput,
            $($(#[$fm])* pub $f: $t,)*
        }
    };
}
pub(crate) use sectioned_request;

sectioned_request! {
    /// SolveRequest (docs/api.md): one steady turn on a plane slope, as a request gives it.
    #[schema(as = SolveRequest)]
    SolveRequestInput {
        /// Slope and soil.
        terrain: TerrainInput,
        /// Heading, steer input, speed, acceleration, turn side.
        operating_point: OperatingPointDto,
    }
}

impl SolveRequestInput {
    /// The request with its presets merged.
    pub fn resolve(self) -> Result<SolveRequestDto, ServiceError> {
        Ok(SolveRequestDto {
            vehicle: self.vehicle.resolve("vehicle")?,
            terrain: TerrainDto {
                slope_deg: self.terrain.slope_deg,
                soil: self.terrain.soil.resolve("terrain.soil")?,
            },
            operating_point: self.operating_point,
            model: self.model.resolve("model")?,
        })
    }
}

impl From<&model::UnitParams> for UnitDto {
    fn from(u: &model::UnitParams) -> Self {
        UnitDto {
            mass_kg: u.mass,
            yaw_inertia_kg_m2: u.yaw_inertia,
            cg_height_m: u.cg_height,
            cg_lateral_offset_m: u.cg_lateral_offset,
            cg_longitudinal_offset_m: u.cg_longitudinal_offset,
            joint_distance_m: u.joint_distance,
        }
    }
}

impl From<&model::Vehicle> for VehicleDto {
    fn from(v: &model::Vehicle) -> Self {
        VehicleDto {
            front: (&v.front).into(),
            rear: (&v.rear).into(),
            track: TrackDto {
                contact_length_m: v.track.contact_length,
                width_m: v.track.width,
                gauge_m: v.track.gauge,
                sprocket_radius_m: v.track.sprocket_radius,
                internal_resistance_coefficient: v.track.internal_resistance,
            },
            joint: JointDto {
                height_m: v.joint.height,
                max_articulation_deg: v.joint.max_articulation.to_degrees(),
            },
            steering: SteeringDto {
                bore_m: v.steering.left.bore,
                rod_m: v.steering.left.rod,
                max_pressure_pa: v.steering.max_pressure,
                anchor_lateral_m: v.steering.anchor_lateral,
                anchor_front_m: v.steering.anchor_front,
                anchor_rear_m: v.steering.anchor_rear,
            },
        }
    }
}

impl From<&model::Soil> for SoilDto {
    fn from(s: &model::Soil) -> Self {
        SoilDto {
            n: s.n,
            kc: s.kc,
            kphi: s.kphi,
            cohesion_pa: s.cohesion,
            friction_angle_deg: s.friction_angle.to_degrees(),
            shear_modulus_m: s.shear_modulus,
            unit_weight_n_per_m3: s.unit_weight,
            shoe_friction_angle_deg: s.shoe_friction_angle.to_degrees(),
            track_friction_coefficient: s.track_friction,
            rigid: s.rigid,
        }
    }
}

impl From<&model::ModelOptions> for ModelDto {
    fn from(m: &model::ModelOptions) -> Self {
        let (closure, prescribed_ratios) = match m.closure {
            model::Closure::Lock => (ClosureDto::Lock, None),
            model::Closure::Diff => (ClosureDto::Diff, None),
            model::Closure::Slip => (ClosureDto::Slip, None),
            model::Closure::Prescribed(r) => (ClosureDto::Prescribed, Some(r)),
        };
        ModelDto {
            closure,
            shear_law: match m.shear_law {
                model::ShearLaw::Coulomb => ShearLawDto::Coulomb,
                model::ShearLaw::Fjh => ShearLawDto::Fjh,
                model::ShearLaw::Mcjh => ShearLawDto::Mcjh,
            },
            bulldozing: m.bulldozing,
            compaction: m.compaction,
            centripetal: m.centripetal,
            joint_load_transfer: m.joint_load_transfer,
            azimuth_mode: match m.azimuth_mode {
                model::AzimuthMode::Exact => AzimuthDto::Exact,
                model::AzimuthMode::Paper => AzimuthDto::Paper,
            },
            sinkage_mode: match m.sinkage_mode {
                model::SinkageMode::Mean => SinkageDto::Mean,
                model::SinkageMode::Local => SinkageDto::Local,
            },
            prescribed_ratios,
        }
    }
}

fn build_preset_json(kind: &str, name: &str) -> Option<Value> {
    let v = match kind {
        "vehicle" => serde_json::to_value(VehicleDto::from(&presets::vehicle(name)?)),
        "soil" => serde_json::to_value(SoilDto::from(&presets::soil(name)?)),
        "model" => serde_json::to_value(ModelDto::from(&presets::model(name)?)),
        _ => return None,
    };
    v.ok()
}

/// The preset as JSON, for kind `vehicle`, `soil` or `model`. Built once per process: every
/// request that names a preset merges into a copy of it.
pub fn preset_json(kind: &str, name: &str) -> Option<Value> {
    static ALL: std::sync::OnceLock<
        std::collections::HashMap<(&'static str, &'static str), Value>,
    > = std::sync::OnceLock::new();
    let all = ALL.get_or_init(|| {
        let mut m = std::collections::HashMap::new();
        for k in ["vehicle", "soil", "model"] {
            for n in preset_names(k) {
                if let Some(v) = build_preset_json(k, n) {
                    m.insert((k, n), v);
                }
            }
        }
        m
    });
    all.get(&(kind, name)).cloned()
}

/// Names of the presets of each kind.
pub fn preset_names(kind: &str) -> Vec<&'static str> {
    match kind {
        "vehicle" => presets::VEHICLE_PRESETS.to_vec(),
        "soil" => presets::soil_names(),
        "model" => presets::MODEL_PRESETS.to_vec(),
        _ => Vec::new(),
    }
}

/// Parses JSON text; a syntax error names its line and column (docs/api.md: no violations), and so
/// does a duplicate key (refused, see [`super::strict_json`]).
pub fn parse_json(text: &[u8]) -> Result<Value, ServiceError> {
    super::strict_json::from_slice(text).map_err(|e| {
        ServiceError::new(
            ErrorKind::InvalidArgument,
            format!(
                "malformed JSON at line {} column {}: {e}",
                e.line(),
                e.column()
            ),
        )
    })
}

/// Deserialises a typed DTO, naming the dotted path of the offending field.
pub fn typed<T: DeserializeOwned>(v: Value) -> Result<T, ServiceError> {
    serde_path_to_error::deserialize::<_, T>(v).map_err(|e| {
        let path = e.path().to_string();
        let inner = e.into_inner().to_string();
        // serde names an unknown field inside its message; make it the field's own path.
        let field = match inner
            .strip_prefix("unknown field `")
            .and_then(|r| r.split('`').next())
        {
            Some(name) if path.ends_with(name) => path,
            Some(name) if path == "." => name.to_string(),
            Some(name) => format!("{path}.{name}"),
            None if path == "." => String::new(),
            None => path,
        };
        let field = field.trim_start_matches('.').to_string();
        let reason = inner.split(" at line ").next().unwrap_or(&inner);
        ServiceError::field(field, plain_expectation(reason))
    })
}

/// serde's words for what it expected, in the wire's: `struct GridDto` (a Rust name) is an
/// object, and a unit enum's `string or map` (its externally tagged form) is a string.
fn plain_expectation(reason: &str) -> String {
    match reason.split_once(", expected ") {
        Some((head, tail)) if tail.starts_with("struct ") => format!("{head}, expected an object"),
        Some((head, "string or map")) => format!("{head}, expected a string"),
        _ => reason.to_string(),
    }
}

impl SolveRequestDto {
    /// Parses and resolves a SolveRequest from a JSON value.
    pub fn from_value(v: Value) -> Result<Self, ServiceError> {
        typed::<SolveRequestInput>(v)?.resolve()
    }

    /// The core problem. `heading`/`slope`/steer may be missing only when `swept` supplies them.
    pub fn to_problem(&self, swept: Option<&str>) -> Result<model::Problem, ServiceError> {
        let v = &self.vehicle;
        let unit = |u: &UnitDto| model::UnitParams {
            mass: u.mass_kg,
            yaw_inertia: u.yaw_inertia_kg_m2,
            cg_height: u.cg_height_m,
            cg_lateral_offset: u.cg_lateral_offset_m,
            cg_longitudinal_offset: u.cg_longitudinal_offset_m,
            joint_distance: u.joint_distance_m,
        };
        let cyl = model::Cylinder {
            bore: v.steering.bore_m,
            rod: v.steering.rod_m,
        };
        let vehicle = model::Vehicle {
            front: unit(&v.front),
            rear: unit(&v.rear),
            track: model::TrackParams {
                contact_length: v.track.contact_length_m,
                width: v.track.width_m,
                gauge: v.track.gauge_m,
                sprocket_radius: v.track.sprocket_radius_m,
                internal_resistance: v.track.internal_resistance_coefficient,
            },
            joint: model::JointParams {
                height: v.joint.height_m,
                max_articulation: positive_radians(v.joint.max_articulation_deg),
            },
            steering: model::SteeringParams {
                left: cyl,
                right: cyl,
                max_pressure: v.steering.max_pressure_pa,
                anchor_lateral: v.steering.anchor_lateral_m,
                anchor_front: v.steering.anchor_front_m,
                anchor_rear: v.steering.anchor_rear_m,
            },
        };
        let s = &self.terrain.soil;
        let soil = model::Soil {
            n: s.n,
            kc: s.kc,
            kphi: s.kphi,
            cohesion: s.cohesion_pa,
            friction_angle: s.friction_angle_deg.to_radians(),
            shear_modulus: s.shear_modulus_m,
            unit_weight: s.unit_weight_n_per_m3,
            shoe_friction_angle: s.shoe_friction_angle_deg.to_radians(),
            track_friction: s.track_friction_coefficient,
            rigid: s.rigid,
        };
        let is = |name: &str| swept == Some(name);
        let slope = match self.terrain.slope_deg {
            Some(x) => slope_radians(x),
            None if is("slope_deg") => 0.0,
            None => return Err(ServiceError::field("terrain.slope_deg", "missing field")),
        };
        let op = &self.operating_point;
        let heading = match op.heading_deg {
            // Taken modulo 360 in degrees, so that 360 is exactly 0 (docs/api.md).
            Some(x) => x.rem_euclid(360.0).to_radians(),
            None if is("heading_deg") => 0.0,
            None => {
                return Err(ServiceError::field(
                    "operating_point.heading_deg",
                    "missing field",
                ));
            }
        };
        let steer = steer_of(
            op.articulation_deg,
            op.radius_m,
            op.curvature_per_m,
            swept,
            "operating_point",
        )?;
        let m = &self.model;
        let closure = match m.closure {
            ClosureDto::Lock => model::Closure::Lock,
            ClosureDto::Diff => model::Closure::Diff,
            ClosureDto::Slip => model::Closure::Slip,
            ClosureDto::Prescribed => {
                model::Closure::Prescribed(m.prescribed_ratios.ok_or_else(|| {
                    ServiceError::field(
                        "model.prescribed_ratios",
                        "required with closure prescribed",
                    )
                })?)
            }
        };
        let model = model::ModelOptions {
            closure,
            shear_law: match m.shear_law {
                ShearLawDto::Coulomb => model::ShearLaw::Coulomb,
                ShearLawDto::Fjh => model::ShearLaw::Fjh,
                ShearLawDto::Mcjh => model::ShearLaw::Mcjh,
            },
            bulldozing: m.bulldozing,
            compaction: m.compaction,
            centripetal: m.centripetal,
            joint_load_transfer: m.joint_load_transfer,
            azimuth_mode: match m.azimuth_mode {
                AzimuthDto::Exact => model::AzimuthMode::Exact,
                AzimuthDto::Paper => model::AzimuthMode::Paper,
            },
            sinkage_mode: match m.sinkage_mode {
                SinkageDto::Mean => model::SinkageMode::Mean,
                SinkageDto::Local => model::SinkageMode::Local,
            },
        };
        Ok(model::Problem {
            vehicle,
            terrain: model::Terrain { slope, soil },
            operating_point: model::OperatingPoint {
                heading,
                steer,
                speed: op.speed_m_per_s,
                acceleration: op.acceleration_m_per_s2,
                turn: match op.turn {
                    TurnDto::Left => model::Turn::Left,
                    TurnDto::Right => model::Turn::Right,
                },
            },
            model,
        })
    }
}

/// A SolveRequest's JSON tree into a validated core problem (the general path of
/// [`super::solve::parse_solve_request`], and the gRPC conversion's).
pub fn parse_solve_value(v: Value) -> Result<model::Problem, ServiceError> {
    let dto = SolveRequestDto::from_value(v)?;
    let p = dto.to_problem(None)?;
    p.validate()?;
    Ok(p)
}

/// The steer input from the wire's three spellings (docs/api.md, terrain §1): exactly one of
/// `articulation_deg`, `radius_m` and `curvature_per_m`, unless the one missing is `swept`
/// (then a placeholder that the sweep replaces). Errors name `at`.
pub(crate) fn steer_of(
    articulation_deg: Option<f64>,
    radius_m: Option<f64>,
    curvature_per_m: Option<f64>,
    swept: Option<&str>,
    at: &str,
) -> Result<model::Steer, ServiceError> {
    Ok(match (articulation_deg, radius_m, curvature_per_m) {
        (Some(b), None, None) => model::Steer::Articulation(positive_radians(b)),
        (None, Some(r), None) => model::Steer::Radius(r),
        (None, None, Some(k)) => model::Steer::Curvature(k),
        (None, None, None) if swept == Some("articulation_deg") => model::Steer::Articulation(0.1),
        (None, None, None) if swept == Some("radius_m") => model::Steer::Radius(10.0),
        (None, None, None) if swept == Some("curvature_per_m") => model::Steer::Curvature(0.1),
        _ => {
            return Err(ServiceError::field(
                at,
                "exactly one of articulation_deg, radius_m and curvature_per_m is required",
            ));
        }
    })
}

/// A slope in degrees to radians, keeping a slope below 60° below it: the degrees just under
/// 60 (59.99999999999999) round to 60° in radians, which model §1.3's `[0, 60°)` would then
/// refuse although the input was in range.
pub(crate) fn slope_radians(deg: f64) -> f64 {
    let r = deg.to_radians();
    let max = 60f64.to_radians();
    if deg < 60.0 && r >= max {
        max.next_down()
    } else {
        r
    }
}

/// Degrees to radians, keeping a positive angle positive: the smallest degrees a JSON number
/// can hold underflow to 0 rad, which the `> 0` ranges of model §1 would then refuse although
/// the input was in range.
fn positive_radians(deg: f64) -> f64 {
    let r = deg.to_radians();
    if deg > 0.0 && r == 0.0 {
        f64::MIN_POSITIVE
    } else {
        r
    }
}
