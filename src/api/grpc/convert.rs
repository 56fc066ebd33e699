//! Protobuf ↔ docs/api.md conversions, in one place. Requests become the docs/api.md JSON shape (only
//! the fields that were set) and go through the very same preset merge and validation as HTTP,
//! so both transports accept and reject the same inputs with the same field paths. Responses
//! are copied field by field from the wire DTOs, which carry the same names. Proto enums map to
//! wire names through their own generated names (`TURN_LEFT` → `left`), never by position.

use serde_json::{Map, Value, json};

use crate::pb;
use crate::wire::batch::CellOut;
use crate::wire::costgrid::costgrid_header;
use crate::wire::envelope::EnvelopeResponse;
use crate::wire::response::{SolveResponse, TrackOut, UnitOut};
use crate::wire::shared::limiting_name;
use crate::wire::{ErrorKind, ServiceError};

macro_rules! put {
    ($map:expr, $src:expr, [$($f:ident),* $(,)?]) => {
        $( if let Some(x) = $src.$f { $map.insert(stringify!($f).into(), wire_value(x)); } )*
    };
}

/// A protobuf value as JSON for the wire parser. JSON has no NaN or infinity (`json!` would make
/// them `null`, which the parser then reports as a missing field): they go over as their text,
/// so the parser names the field and says it wants a number.
fn wire_value<T: serde::Serialize + std::fmt::Debug>(x: T) -> Value {
    match serde_json::to_value(&x) {
        Ok(Value::Null) | Err(_) => Value::String(format!("{x:?}")),
        Ok(v) => v,
    }
}

/// [`wire_value`] of each element.
fn wire_values<T: serde::Serialize + std::fmt::Debug + Copy>(xs: &[T]) -> Value {
    Value::Array(xs.iter().map(|x| wire_value(*x)).collect())
}

fn obj(m: Map<String, Value>) -> Value {
    Value::Object(m)
}

fn unit(u: &pb::Unit) -> Value {
    let mut m = Map::new();
    put!(
        m,
        u,
        [
            mass_kg,
            yaw_inertia_kg_m2,
            cg_height_m,
            cg_lateral_offset_m,
            cg_longitudinal_offset_m,
            joint_distance_m
        ]
    );
    obj(m)
}

/// A generated proto enum whose value names are `PREFIX` + the wire name in upper case
/// (`TURN_LEFT` for `left`), with `PREFIX` + `UNSPECIFIED` at 0.
pub(super) trait WireEnum: TryFrom<i32> {
    const PREFIX: &'static str;
    fn proto_name(&self) -> &'static str;
}

macro_rules! wire_enums {
    ($($t:ty => $prefix:literal),* $(,)?) => {
        $(impl WireEnum for $t {
            const PREFIX: &'static str = $prefix;
            fn proto_name(&self) -> &'static str {
                self.as_str_name()
            }
        })*
    };
}

wire_enums!(
    pb::Turn => "TURN_",
    pb::Closure => "CLOSURE_",
    pb::ShearLaw => "SHEAR_LAW_",
    pb::AzimuthMode => "AZIMUTH_MODE_",
    pb::SinkageMode => "SINKAGE_MODE_",
    pb::SamplingMethod => "SAMPLING_METHOD_",
    pb::EnvelopeQuantity => "ENVELOPE_QUANTITY_",
    pb::InvalidCells => "INVALID_CELLS_",
);

/// The wire name of proto enum value `v` of `E` (`None` for UNSPECIFIED: take the preset's or
/// the default); an unknown number is an error naming `field`.
pub(super) fn enum_name<E: WireEnum>(field: &str, v: i32) -> Result<Option<String>, ServiceError> {
    let unknown = || ServiceError::field(field, format!("unknown enumeration value {v}"));
    let e = E::try_from(v).map_err(|_| unknown())?;
    let name = e.proto_name().strip_prefix(E::PREFIX).ok_or_else(unknown)?;
    Ok((name != "UNSPECIFIED").then(|| name.to_ascii_lowercase()))
}

/// A protobuf SolveRequest built from preset names and a mode-A operating point (for clients:
/// the load generator, examples, tests).
pub fn preset_request(
    vehicle: &str,
    soil: &str,
    model: &str,
    slope_deg: f64,
    heading_deg: f64,
    articulation_deg: f64,
) -> pb::SolveRequest {
    pb::SolveRequest {
        vehicle: Some(pb::Vehicle {
            preset: Some(vehicle.into()),
            ..Default::default()
        }),
        terrain: Some(pb::Terrain {
            slope_deg: Some(slope_deg),
            soil: Some(pb::Soil {
                preset: Some(soil.into()),
                ..Default::default()
            }),
        }),
        operating_point: Some(pb::OperatingPoint {
            heading_deg: Some(heading_deg),
            articulation_deg: Some(articulation_deg),
            ..Default::default()
        }),
        model: Some(pb::Model {
            preset: Some(model.into()),
            ..Default::default()
        }),
    }
}

/// A protobuf SolveRequest as docs/api.md JSON (only the fields that were given).
pub fn request_json(r: &pb::SolveRequest) -> Result<Value, ServiceError> {
    let mut root = Map::new();
    if let Some(v) = &r.vehicle {
        let mut m = Map::new();
        if let Some(p) = &v.preset {
            m.insert("preset".into(), json!(p));
        }
        if let Some(u) = &v.front {
            m.insert("front".into(), unit(u));
        }
        if let Some(u) = &v.rear {
            m.insert("rear".into(), unit(u));
        }
        if let Some(t) = &v.track {
            let mut x = Map::new();
            put!(
                x,
                t,
                [
                    contact_length_m,
                    width_m,
                    gauge_m,
                    sprocket_radius_m,
                    internal_resistance_coefficient
                ]
            );
            m.insert("track".into(), obj(x));
        }
        if let Some(j) = &v.joint {
            let mut x = Map::new();
            put!(x, j, [height_m, max_articulation_deg]);
            m.insert("joint".into(), obj(x));
        }
        if let Some(s) = &v.steering {
            let mut x = Map::new();
            put!(
                x,
                s,
                [
                    bore_m,
                    rod_m,
                    max_pressure_pa,
                    anchor_lateral_m,
                    anchor_front_m,
                    anchor_rear_m
                ]
            );
            m.insert("steering".into(), obj(x));
        }
        root.insert("vehicle".into(), obj(m));
    }
    if let Some(t) = &r.terrain {
        let mut m = Map::new();
        put!(m, t, [slope_deg]);
        if let Some(s) = &t.soil {
            let mut x = Map::new();
            if let Some(p) = &s.preset {
                x.insert("preset".into(), json!(p));
            }
            put!(
                x,
                s,
                [
                    n,
                    kc,
                    kphi,
                    cohesion_pa,
                    friction_angle_deg,
                    shear_modulus_m,
                    unit_weight_n_per_m3,
                    shoe_friction_angle_deg,
                    track_friction_coefficient,
                    rigid
                ]
            );
            m.insert("soil".into(), obj(x));
        }
        root.insert("terrain".into(), obj(m));
    }
    if let Some(o) = &r.operating_point {
        let mut m = Map::new();
        put!(
            m,
            o,
            [
                heading_deg,
                articulation_deg,
                radius_m,
                curvature_per_m,
                speed_m_per_s,
                acceleration_m_per_s2
            ]
        );
        if let Some(t) = enum_name::<pb::Turn>("operating_point.turn", o.turn)? {
            m.insert("turn".into(), json!(t));
        }
        root.insert("operating_point".into(), obj(m));
    }
    if let Some(md) = &r.model {
        let mut m = Map::new();
        if let Some(p) = &md.preset {
            m.insert("preset".into(), json!(p));
        }
        let enums = [
            (
                "closure",
                enum_name::<pb::Closure>("model.closure", md.closure)?,
            ),
            (
                "shear_law",
                enum_name::<pb::ShearLaw>("model.shear_law", md.shear_law)?,
            ),
            (
                "azimuth_mode",
                enum_name::<pb::AzimuthMode>("model.azimuth_mode", md.azimuth_mode)?,
            ),
            (
                "sinkage_mode",
                enum_name::<pb::SinkageMode>("model.sinkage_mode", md.sinkage_mode)?,
            ),
        ];
        for (name, x) in enums {
            if let Some(x) = x {
                m.insert(name.into(), json!(x));
            }
        }
        put!(
            m,
            md,
            [bulldozing, compaction, centripetal, joint_load_transfer]
        );
        if !md.prescribed_ratios.is_empty() {
            m.insert(
                "prescribed_ratios".into(),
                wire_values(&md.prescribed_ratios),
            );
        }
        root.insert("model".into(), obj(m));
    }
    Ok(obj(root))
}

macro_rules! copy {
    ($src:expr, $($ty:ident)::+ { $($f:ident),* $(,)? } $(, $extra:ident : $val:expr)*) => {
        $($ty)::+ { $($f: $src.$f.clone(),)* $($extra: $val,)* }
    };
}

fn unit_out(u: &UnitOut) -> pb::UnitResult {
    copy!(u, pb::UnitResult {
        unit, normal_load_n, pressure_center_lateral_m, pressure_center_longitudinal_m, radius_m,
        ic_longitudinal_offset_m, turning_centre_lateral_m, side_slip_deg, pressure_style,
        gravity_force_lateral_n, gravity_force_longitudinal_n, gravity_force_normal_n,
        inertial_force_lateral_n, inertial_force_longitudinal_n, inertial_moment_n_m,
    }, cg_velocity_world_m_per_s: u.cg_velocity_world_m_per_s.map(|a| a.to_vec()).unwrap_or_default(),
       cg_acceleration_world_m_per_s2: u.cg_acceleration_world_m_per_s2.map(|a| a.to_vec()).unwrap_or_default())
}

fn track_out(t: &TrackOut) -> pb::TrackResult {
    copy!(
        t,
        pb::TrackResult {
            track,
            vertical_load_n,
            load_offset_m,
            front_pressure_pa,
            rear_pressure_pa,
            contact_length_m,
            contact,
            ic_lateral_offset_m,
            ic_longitudinal_offset_m,
            belt_speed_m_per_s,
            slip,
            wong_slip,
            sinkage_m,
            lateral_force_n,
            longitudinal_force_n,
            bulldozing_force_n,
            bulldozing_moment_n_m,
            compaction_resistance_n,
            resisting_moment_n_m,
            internal_resistance_n,
            tractive_force_n,
            driving_moment_n_m,
            sprocket_torque_n_m,
            yaw_moment_n_m,
            centre_moment_n_m,
            paper41_moment_n_m,
            friction_utilisation,
        }
    )
}

/// The protobuf SolveResponse of a wire SolveResponse (same names, same numbers).
pub fn response_pb(r: &SolveResponse) -> pb::SolveResponse {
    let v = &r.vehicle;
    pb::SolveResponse {
        status: r.status.clone(),
        feasible: r.feasible,
        warnings: r.warnings.clone(),
        model_version: r.model_version.clone(),
        vehicle: Some(copy!(
            v,
            pb::VehicleResult {
                radius_m,
                rear_radius_m,
                joint_radius_m,
                kinematic_radius_m,
                kinematic_articulation_deg,
                understeer_ratio,
                articulation_deg,
                yaw_rate_rad_per_s,
                yaw_acceleration_rad_per_s2,
                joint_force_lateral_n,
                joint_force_longitudinal_n,
                joint_force_rear_lateral_n,
                joint_force_rear_longitudinal_n,
                pin_force_lateral_n,
                pin_force_longitudinal_n,
                steering_moment_n_m,
                steering_pressure_pa,
                steering_direction,
                steering_capacity_turn_n_m,
                steering_capacity_counter_n_m,
                inner_cylinder_length_m,
                outer_cylinder_length_m,
                inner_cylinder_arm_m,
                outer_cylinder_arm_m,
                total_tractive_force_n,
                drive_power_w,
                curvature_per_m,
            }
        )),
        units: r.units.iter().map(unit_out).collect(),
        tracks: r.tracks.iter().map(track_out).collect(),
        margins: Some(copy!(
            r.margins,
            pb::Margins {
                min_load_ratio,
                pitch_margin_m,
                lateral_reserve_m,
                friction_reserve,
                pressure_margin_pa,
                slope_friction_margin,
            }
        )),
        solver: Some(copy!(
            r.solver,
            pb::SolverInfo {
                iterations,
                evaluations,
                residual_inf,
                balance_check_n,
                termination,
                continuation_stages,
                continuation_slope_deg,
            }
        )),
    }
}

/// The shared `vehicle`, `terrain` and `model` of a request as docs/api.md JSON.
pub(super) fn shared_json(
    vehicle: &Option<pb::Vehicle>,
    terrain: &Option<pb::Terrain>,
    model: &Option<pb::Model>,
) -> Result<Map<String, Value>, ServiceError> {
    let v = request_json(&pb::SolveRequest {
        vehicle: vehicle.clone(),
        terrain: terrain.clone(),
        operating_point: None,
        model: model.clone(),
    })?;
    match v {
        Value::Object(m) => Ok(m),
        _ => Ok(Map::new()),
    }
}

/// A JSON value as a protobuf `google.protobuf.Value`.
pub fn value_pb(v: &Value) -> prost_types::Value {
    use prost_types::value::Kind;
    let kind = match v {
        Value::Null => Kind::NullValue(0),
        Value::Bool(b) => Kind::BoolValue(*b),
        Value::Number(n) => Kind::NumberValue(n.as_f64().unwrap_or(0.0)),
        Value::String(s) => Kind::StringValue(s.clone()),
        Value::Array(a) => Kind::ListValue(prost_types::ListValue {
            values: a.iter().map(value_pb).collect(),
        }),
        Value::Object(o) => Kind::StructValue(struct_pb(o)),
    };
    prost_types::Value { kind: Some(kind) }
}

/// A JSON object as a protobuf `google.protobuf.Struct`.
pub fn struct_pb(o: &Map<String, Value>) -> prost_types::Struct {
    prost_types::Struct {
        fields: o.iter().map(|(k, v)| (k.clone(), value_pb(v))).collect(),
    }
}

fn u32_of(x: usize) -> u32 {
    u32::try_from(x).unwrap_or(u32::MAX)
}

/// The protobuf CellVerdict of a wire cell.
pub fn cell_pb(c: &CellOut) -> pb::CellVerdict {
    let m = &c.margins;
    pb::CellVerdict {
        index: u32_of(c.index),
        feasible: c.feasible,
        status: c.status.clone(),
        limiting_factor: c.limiting_factor.clone(),
        warnings: c.warnings.clone(),
        margins: Some(copy!(
            m,
            pb::Margins {
                min_load_ratio,
                pitch_margin_m,
                lateral_reserve_m,
                friction_reserve,
                pressure_margin_pa,
                slope_friction_margin,
            }
        )),
        steering_pressure_pa: c.steering_pressure_pa,
        total_tractive_force_n: c.total_tractive_force_n,
        drive_power_w: c.drive_power_w,
        traction_effort: c.traction_effort,
        warm_start_cell: c.warm_start_cell.map(u32_of),
        probability_feasible: c.probability_feasible,
        probability_interval: c
            .probability_interval
            .map(|i| i.to_vec())
            .unwrap_or_default(),
        samples: c.samples.map(u32_of),
        sample_statuses: c
            .sample_statuses
            .iter()
            .flatten()
            .map(|(k, v)| (k.clone(), u32_of(*v)))
            .collect(),
        violations: c
            .violations
            .iter()
            .flatten()
            .map(|v| pb::FieldViolation {
                field: v.field.clone(),
                reason: v.reason.clone(),
            })
            .collect(),
    }
}

/// The protobuf EnvelopeResponse of a wire one.
pub fn envelope_pb(r: &EnvelopeResponse) -> pb::EnvelopeResponse {
    let bands = |b: &Option<Vec<[f64; 2]>>| {
        b.iter()
            .flatten()
            .map(|[a, b]| pb::Band { from: *a, to: *b })
            .collect()
    };
    pb::EnvelopeResponse {
        quantity: match r.quantity {
            crate::wire::envelope::Quantity::MaxSlope => "max_slope".into(),
            crate::wire::envelope::Quantity::MinRadius => "min_radius".into(),
        },
        points: r
            .points
            .iter()
            .map(|p| pb::EnvelopePoint {
                heading_deg: Some(p.heading_deg),
                max_slope_deg: p.max_slope_deg,
                min_radius_m: p.min_radius_m,
                articulation_deg: p.articulation_deg,
                limiting_factor: p.limiting_factor.clone(),
                non_monotonic: p.non_monotonic,
                feasible_slope_bands_deg: bands(&p.feasible_slope_bands_deg),
                feasible_radius_bands_m: bands(&p.feasible_radius_bands_m),
                solves: u32_of(p.solves),
            })
            .collect(),
    }
}

/// The answer to a solve as protobuf.
pub fn solution_pb(sol: &crate::model::Solution) -> pb::SolveResponse {
    response_pb(&SolveResponse::from(sol))
}

/// One sweep point as protobuf: its index, its value (a number or a preset name) and answer.
pub fn sweep_point_pb(
    index: u32,
    value: &Value,
    sol: &crate::model::Solution,
) -> Result<pb::SweepPoint, ServiceError> {
    if !(value.is_string() || value.is_number()) {
        return Err(ServiceError::new(
            ErrorKind::Internal,
            format!("sweep value {value} is neither a number nor a preset"),
        ));
    }
    Ok(pb::SweepPoint {
        index,
        value: Some(value_pb(value)),
        result: Some(solution_pb(sol)),
    })
}

impl pb::SweepRequest {
    /// The sweep of `spec` over the request `base`.
    pub fn of(base: pb::SolveRequest, spec: pb::SweepSpec) -> pb::SweepRequest {
        pb::SweepRequest {
            sweep: Some(spec),
            vehicle: base.vehicle,
            terrain: base.terrain,
            operating_point: base.operating_point,
            model: base.model,
        }
    }
}

/// A cost layer as protobuf: the JSON header, float32 costs (NaN = lethal) and limiting factors.
pub fn cost_layer_pb(
    req: &crate::wire::costgrid::ParsedCostGrid,
    g: &crate::model::planning::costgrid::CostGrid,
) -> pb::CostLayerResponse {
    pb::CostLayerResponse {
        header_json: costgrid_header(req, g).to_string(),
        costs: g
            .costs
            .iter()
            .map(|c| c.map_or(f32::NAN, |x| x as f32))
            .collect(),
        limiting_factors: g
            .cells
            .iter()
            .map(|v| limiting_name(v.limiting_factor).to_string())
            .collect(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The typed protobuf conversion ([`super::super::requests`]) poses the problem that the
    /// request's JSON form poses through the HTTP parser, and refuses what it refuses, naming
    /// the same field: 3 000 requests with drawn operating points (absent, NaN and infinite
    /// numbers, every turn value and an unknown one), presets (known and not) and, one time in
    /// four, an override.
    #[test]
    fn the_typed_protobuf_conversion_agrees_with_the_json_parser() {
        use rand::{Rng, SeedableRng};
        let mut rng = rand::rngs::StdRng::seed_from_u64(7);
        // Mostly in range (so that most requests are valid), sometimes absent, NaN, infinite
        // or out of range.
        let num_in = |rng: &mut rand::rngs::StdRng, lo: f64, hi: f64| -> Option<f64> {
            match rng.random_range(0..40) {
                0 => None,
                1 => Some(f64::NAN),
                2 => Some(f64::INFINITY),
                3 => Some(rng.random_range(-10.0..100.0)),
                _ => Some(rng.random_range(lo..hi)),
            }
        };
        let rare = |rng: &mut rand::rngs::StdRng| -> Option<f64> {
            rng.random_bool(0.05).then(|| rng.random_range(0.0..50.0))
        };
        let (mut taken, mut n) = (0, 0);
        for _ in 0..3000 {
            let pick = |rng: &mut rand::rngs::StdRng, names: &[&str]| -> String {
                if rng.random_bool(0.05) {
                    "nope".into()
                } else {
                    names[rng.random_range(0..names.len())].into()
                }
            };
            let soils = crate::model::presets::soil_names();
            let mut r = pb::SolveRequest {
                vehicle: Some(pb::Vehicle {
                    preset: Some(pick(&mut rng, &crate::model::presets::VEHICLE_PRESETS)),
                    ..Default::default()
                }),
                terrain: Some(pb::Terrain {
                    slope_deg: num_in(&mut rng, 0.0, 30.0),
                    soil: Some(pb::Soil {
                        preset: Some(pick(&mut rng, &soils)),
                        ..Default::default()
                    }),
                }),
                operating_point: Some(pb::OperatingPoint {
                    heading_deg: num_in(&mut rng, -400.0, 400.0),
                    articulation_deg: num_in(&mut rng, 1.0, 40.0),
                    radius_m: rare(&mut rng),
                    curvature_per_m: rare(&mut rng),
                    speed_m_per_s: num_in(&mut rng, 0.0, 10.0),
                    acceleration_m_per_s2: num_in(&mut rng, -2.0, 2.0),
                    turn: rng.random_range(0..4),
                }),
                model: Some(pb::Model {
                    preset: Some(pick(&mut rng, &crate::model::presets::MODEL_PRESETS)),
                    ..Default::default()
                }),
            };
            match rng.random_range(0..12) {
                0 => r.model.as_mut().unwrap().shear_law = 2,
                1 => r.terrain.as_mut().unwrap().soil.as_mut().unwrap().kc = Some(5.0),
                2 => {
                    r.vehicle.as_mut().unwrap().joint = Some(pb::Joint {
                        height_m: Some(0.5),
                        ..Default::default()
                    })
                }
                _ => {}
            }
            let typed = crate::wire::request::SolveRequestInput::try_from(&r)
                .and_then(|i| i.resolve())
                .and_then(|d| {
                    let p = d.to_problem(None)?;
                    p.validate()?;
                    Ok(p)
                });
            let json = request_json(&r).and_then(crate::wire::request::parse_solve_value);
            n += 1;
            match (typed, json) {
                (Ok(a), Ok(b)) => {
                    assert_eq!(a, b, "{r:?}");
                    taken += 1;
                }
                (Err(a), Err(b)) => {
                    // JSON cannot carry NaN or ±∞: that form names the field as not a number,
                    // the typed one as out of its range; otherwise the same first field.
                    if !b.violations[0].reason.contains("invalid type") {
                        assert_eq!(a.violations[0].field, b.violations[0].field, "{r:?}");
                    }
                }
                (a, b) => panic!("typed {a:?} but JSON {b:?} for {r:?}"),
            }
        }
        assert_eq!(n, 3000);
        assert!(taken > 300, "{taken} requests were valid");
    }

    /// The descriptor set that reflection serves holds the imported well-known types, so a
    /// reflection client can resolve `google.protobuf.Struct`.
    #[test]
    fn the_descriptor_set_holds_its_imports() {
        use prost::Message;
        let fds = prost_types::FileDescriptorSet::decode(pb::FILE_DESCRIPTOR_SET).unwrap();
        let names: Vec<&str> = fds.file.iter().map(|f| f.name()).collect();
        assert!(names.contains(&"google/protobuf/struct.proto"), "{names:?}");
        assert!(
            names.contains(&"slopesteer/v1/slopesteer.proto"),
            "{names:?}"
        );
    }

    /// Every value of every proto enum maps to its wire name by its own generated name, so a
    /// reordered or extended enum cannot silently mean something else.
    #[test]
    fn proto_enums_map_by_name() {
        fn all<E: WireEnum>(field: &str) -> Vec<String> {
            (1..)
                .map_while(|v| E::try_from(v).ok().map(|_| v))
                .map(|v| enum_name::<E>(field, v).unwrap().expect("specified"))
                .collect()
        }
        assert_eq!(all::<pb::Turn>("t"), ["left", "right"]);
        assert_eq!(
            all::<pb::Closure>("c"),
            ["lock", "diff", "slip", "prescribed"]
        );
        assert_eq!(all::<pb::ShearLaw>("s"), ["coulomb", "fjh", "mcjh"]);
        assert_eq!(all::<pb::AzimuthMode>("a"), ["exact", "paper"]);
        assert_eq!(all::<pb::SinkageMode>("k"), ["mean", "local"]);
        assert_eq!(
            all::<pb::SamplingMethod>("m"),
            ["latin_hypercube", "monte_carlo"]
        );
        assert_eq!(
            all::<pb::EnvelopeQuantity>("q"),
            ["max_slope", "min_radius"]
        );
        assert_eq!(enum_name::<pb::Turn>("t", 0).unwrap(), None);
        let e = enum_name::<pb::Closure>("model.closure", 99).unwrap_err();
        assert!(format!("{e:?}").contains("model.closure"), "{e:?}");
        // The wire names are the ones the JSON parser takes.
        for c in all::<pb::Closure>("c") {
            let mut r = json!({
                "vehicle": { "preset": "bv206_class" },
                "terrain": { "slope_deg": 5, "soil": { "preset": "dry_sand" } },
                "operating_point": { "heading_deg": 0, "articulation_deg": 20 },
                "model": { "preset": "paper", "closure": c },
            });
            if c == "prescribed" {
                r["model"]["prescribed_ratios"] = json!([1.0, 1.0, 1.0]);
            }
            crate::wire::solve::parse_solve_request(r.to_string().as_bytes())
                .unwrap_or_else(|e| panic!("{c}: {e:?}"));
        }
    }
}
