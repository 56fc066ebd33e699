//! Protobuf answers from the wire DTOs, copied field by field (the same names), and the proto
//! enums' wire names, matched through their own generated names (`TURN_LEFT` → `left`), never by
//! position. Requests are converted in [`super::requests`].

use serde_json::{Map, Value};

use crate::pb;
use crate::wire::batch::CellOut;
use crate::wire::costgrid::costgrid_header;
use crate::wire::envelope::EnvelopeResponse;
use crate::wire::response::{MarginsOut, SolveResponse, TrackOut, UnitOut};
use crate::wire::shared::limiting_name;
use crate::wire::{ErrorKind, ServiceError};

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

/// Margins as protobuf.
fn margins_pb(m: &MarginsOut) -> pb::Margins {
    copy!(
        m,
        pb::Margins {
            min_load_ratio,
            pitch_margin_m,
            lateral_reserve_m,
            friction_reserve,
            pressure_margin_pa,
            slope_friction_margin,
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
        margins: Some(margins_pb(&r.margins)),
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
        margins: Some(margins_pb(m)),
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
    use serde_json::json;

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
