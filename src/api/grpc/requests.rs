//! Protobuf requests into the wire's typed requests, field by field (no JSON in between): the
//! same [`VehicleInput`], [`SolveRequestInput`], [`SweepRequest`], … that HTTP deserialises, so
//! both transports merge presets, validate and name fields through one path. A protobuf
//! `optional` field that is unset is absent (protobuf has no `null`); an enum at 0
//! (`UNSPECIFIED`) is absent too; numbers go over as they are, so NaN and ±∞ meet the same range
//! checks as any other out-of-range value.

use serde::de::{DeserializeOwned, IntoDeserializer};

use crate::pb;
use crate::wire::ServiceError;
use crate::wire::batch::{BatchHeader, CellDto};
use crate::wire::costgrid::{CostgridCostDto, CostmapRequest};
use crate::wire::envelope::{EnvelopeRequest, Quantity};
use crate::wire::input::{
    JointInput, ModelInput, Patch, SoilInput, SteeringInput, TrackInput, UnitInput, VehicleInput,
    missing,
};
use crate::wire::request::{
    OperatingPointDto, SolveRequestInput, TerrainInput, TurnDto, default_speed,
};
use crate::wire::shared::GridDto;
use crate::wire::sweep::{SweepRequest, SweepSpec};
use crate::wire::uncertainty::{DistDto, MethodDto, UncertaintyDto};

use super::convert::{WireEnum, enum_name};

/// The wire enum of proto enum value `v` of `E`, matched by its generated name (`TURN_LEFT` →
/// `left` → [`TurnDto::Left`]): `None` for UNSPECIFIED; an unknown number is an error naming
/// `field`.
fn wire_enum<E: WireEnum, T: DeserializeOwned>(
    field: &str,
    v: i32,
) -> Result<Option<T>, ServiceError> {
    enum_name::<E>(field, v)?
        .map(|name| {
            let de: serde::de::value::StringDeserializer<serde::de::value::Error> =
                name.into_deserializer();
            T::deserialize(de).map_err(|e| ServiceError::field(field, e.to_string()))
        })
        .transpose()
}

/// A nested message: absent (keep the base's) or merged.
fn nested<P, T>(x: &Option<P>, f: impl FnOnce(&P) -> T) -> Patch<T> {
    x.as_ref().map(f).into()
}

fn unit(u: &pb::Unit) -> UnitInput {
    UnitInput {
        mass_kg: u.mass_kg.into(),
        yaw_inertia_kg_m2: u.yaw_inertia_kg_m2.into(),
        cg_height_m: u.cg_height_m.into(),
        cg_lateral_offset_m: u.cg_lateral_offset_m.into(),
        cg_longitudinal_offset_m: u.cg_longitudinal_offset_m.into(),
        joint_distance_m: u.joint_distance_m.into(),
    }
}

/// `vehicle` as the request gives it.
pub fn vehicle(v: &pb::Vehicle) -> VehicleInput {
    VehicleInput {
        preset: v.preset.clone(),
        front: nested(&v.front, unit),
        rear: nested(&v.rear, unit),
        track: nested(&v.track, |t| TrackInput {
            contact_length_m: t.contact_length_m.into(),
            width_m: t.width_m.into(),
            gauge_m: t.gauge_m.into(),
            sprocket_radius_m: t.sprocket_radius_m.into(),
            internal_resistance_coefficient: t.internal_resistance_coefficient.into(),
        }),
        joint: nested(&v.joint, |j| JointInput {
            height_m: j.height_m.into(),
            max_articulation_deg: j.max_articulation_deg.into(),
        }),
        steering: nested(&v.steering, |s| SteeringInput {
            bore_m: s.bore_m.into(),
            rod_m: s.rod_m.into(),
            max_pressure_pa: s.max_pressure_pa.into(),
            anchor_lateral_m: s.anchor_lateral_m.into(),
            anchor_front_m: s.anchor_front_m.into(),
            anchor_rear_m: s.anchor_rear_m.into(),
        }),
    }
}

/// A soil as the request gives it.
pub fn soil(s: &pb::Soil) -> SoilInput {
    SoilInput {
        preset: s.preset.clone(),
        n: s.n.into(),
        kc: s.kc.into(),
        kphi: s.kphi.into(),
        cohesion_pa: s.cohesion_pa.into(),
        friction_angle_deg: s.friction_angle_deg.into(),
        shear_modulus_m: s.shear_modulus_m.into(),
        unit_weight_n_per_m3: s.unit_weight_n_per_m3.into(),
        shoe_friction_angle_deg: s.shoe_friction_angle_deg.into(),
        track_friction_coefficient: s.track_friction_coefficient.into(),
        rigid: s.rigid.into(),
    }
}

/// `model` as the request gives it.
pub fn model(m: &pb::Model) -> Result<ModelInput, ServiceError> {
    let prescribed_ratios = match m.prescribed_ratios.as_slice() {
        [] => Patch::Keep,
        [a, b, c] => Patch::Set([*a, *b, *c]),
        _ => {
            return Err(ServiceError::field(
                "model.prescribed_ratios",
                "must hold three ratios, ρ_2, ρ_3 and ρ_4",
            ));
        }
    };
    Ok(ModelInput {
        preset: m.preset.clone(),
        closure: wire_enum::<pb::Closure, _>("model.closure", m.closure)?.into(),
        shear_law: wire_enum::<pb::ShearLaw, _>("model.shear_law", m.shear_law)?.into(),
        bulldozing: m.bulldozing.into(),
        compaction: m.compaction.into(),
        centripetal: m.centripetal.into(),
        joint_load_transfer: m.joint_load_transfer.into(),
        azimuth_mode: wire_enum::<pb::AzimuthMode, _>("model.azimuth_mode", m.azimuth_mode)?.into(),
        sinkage_mode: wire_enum::<pb::SinkageMode, _>("model.sinkage_mode", m.sinkage_mode)?.into(),
        prescribed_ratios,
    })
}

fn turn(field: &str, v: i32) -> Result<Option<TurnDto>, ServiceError> {
    wire_enum::<pb::Turn, _>(field, v)
}

/// The operating point of a SolveRequest.
pub fn operating_point(o: &pb::OperatingPoint) -> Result<OperatingPointDto, ServiceError> {
    Ok(OperatingPointDto {
        heading_deg: o.heading_deg,
        articulation_deg: o.articulation_deg,
        radius_m: o.radius_m,
        curvature_per_m: o.curvature_per_m,
        speed_m_per_s: o.speed_m_per_s.unwrap_or_else(default_speed),
        acceleration_m_per_s2: o.acceleration_m_per_s2.unwrap_or(0.0),
        turn: turn("operating_point.turn", o.turn)?.unwrap_or_default(),
    })
}

/// A required top-level message (its absence named as serde names a missing field).
fn required<'a, T>(x: &'a Option<T>, field: &str) -> Result<&'a T, ServiceError> {
    x.as_ref().ok_or_else(|| missing("", field))
}

/// `terrain`: the slope where given, and the soil.
fn terrain(t: &Option<pb::Terrain>) -> Result<TerrainInput, ServiceError> {
    let t = required(t, "terrain")?;
    Ok(TerrainInput {
        slope_deg: t.slope_deg,
        soil: soil(t.soil.as_ref().ok_or_else(|| missing("terrain", "soil"))?),
    })
}

/// The three preset-able sections and the terrain every family carries.
fn sections(
    v: &Option<pb::Vehicle>,
    t: &Option<pb::Terrain>,
    m: &Option<pb::Model>,
) -> Result<(VehicleInput, TerrainInput, ModelInput), ServiceError> {
    Ok((
        vehicle(required(v, "vehicle")?),
        terrain(t)?,
        model(required(m, "model")?)?,
    ))
}

impl TryFrom<&pb::SolveRequest> for SolveRequestInput {
    type Error = ServiceError;
    fn try_from(r: &pb::SolveRequest) -> Result<Self, ServiceError> {
        let (vehicle, terrain, model) = sections(&r.vehicle, &r.terrain, &r.model)?;
        Ok(SolveRequestInput {
            vehicle,
            terrain,
            operating_point: operating_point(required(&r.operating_point, "operating_point")?)?,
            model,
        })
    }
}

impl TryFrom<&pb::SweepRequest> for SweepRequest {
    type Error = ServiceError;
    fn try_from(r: &pb::SweepRequest) -> Result<Self, ServiceError> {
        let (vehicle, terrain, model) = sections(&r.vehicle, &r.terrain, &r.model)?;
        let spec = r.sweep.clone().unwrap_or_default();
        let values = if !spec.values.is_empty() {
            Some(spec.values.iter().map(|x| serde_json::json!(x)).collect())
        } else if !spec.preset_values.is_empty() {
            Some(
                spec.preset_values
                    .iter()
                    .map(|x| serde_json::json!(x))
                    .collect(),
            )
        } else {
            None
        };
        Ok(SweepRequest {
            vehicle,
            terrain,
            operating_point: operating_point(required(&r.operating_point, "operating_point")?)?,
            model,
            sweep: SweepSpec {
                parameter: spec.parameter,
                from: spec.from,
                to: spec.to,
                step: spec.step,
                values,
            },
        })
    }
}

/// Cell `i` of a batch.
pub fn cell(c: &pb::Cell, i: usize) -> Result<CellDto, ServiceError> {
    let at = format!("cells[{i}]");
    Ok(CellDto {
        slope_deg: c.slope_deg.ok_or_else(|| missing(&at, "slope_deg"))?,
        heading_deg: c.heading_deg.ok_or_else(|| missing(&at, "heading_deg"))?,
        articulation_deg: c.articulation_deg,
        radius_m: c.radius_m,
        curvature_per_m: c.curvature_per_m,
        speed_m_per_s: c.speed_m_per_s,
        acceleration_m_per_s2: c.acceleration_m_per_s2,
        turn: turn(&format!("{at}.turn"), c.turn)?,
    })
}

/// `soil_uncertainty`.
pub fn uncertainty(u: &pb::SoilUncertainty) -> Result<UncertaintyDto, ServiceError> {
    Ok(UncertaintyDto {
        method: wire_enum::<pb::SamplingMethod, MethodDto>("soil_uncertainty.method", u.method)?
            .unwrap_or_default(),
        samples: u.samples as usize,
        seed: u.seed,
        parameters: u
            .parameters
            .iter()
            .map(|(k, d)| {
                let d = DistDto {
                    min: d.min,
                    max: d.max,
                    mean: d.mean,
                    sd: d.sd,
                };
                (k.clone(), d)
            })
            .collect(),
    })
}

impl TryFrom<&pb::TraversabilityRequest> for BatchHeader {
    type Error = ServiceError;
    fn try_from(r: &pb::TraversabilityRequest) -> Result<Self, ServiceError> {
        let (vehicle, terrain, model) = sections(&r.vehicle, &r.terrain, &r.model)?;
        Ok(BatchHeader {
            vehicle,
            terrain,
            model,
            soil_uncertainty: r.soil_uncertainty.as_ref().map(uncertainty).transpose()?,
            invalid_cells: wire_enum::<pb::InvalidCells, _>("invalid_cells", r.invalid_cells)?,
        })
    }
}

fn grid(g: &Option<pb::Grid>) -> Option<GridDto> {
    g.as_ref().map(|g| GridDto {
        from: g.from,
        to: g.to,
        step: g.step,
    })
}

impl TryFrom<&pb::EnvelopeRequest> for EnvelopeRequest {
    type Error = ServiceError;
    fn try_from(r: &pb::EnvelopeRequest) -> Result<Self, ServiceError> {
        let (vehicle, terrain, model) = sections(&r.vehicle, &r.terrain, &r.model)?;
        let radius_range_m = match r.radius_range_m.as_slice() {
            [] => None,
            [lo, hi] => Some([*lo, *hi]),
            _ => {
                return Err(ServiceError::field(
                    "radius_range_m",
                    "must be [min, max], two radii",
                ));
            }
        };
        Ok(EnvelopeRequest {
            vehicle,
            terrain,
            model,
            articulation_deg: r.articulation_deg,
            radius_m: r.radius_m,
            curvature_per_m: r.curvature_per_m,
            speed_m_per_s: r.speed_m_per_s,
            acceleration_m_per_s2: r.acceleration_m_per_s2,
            turn: turn("turn", r.turn)?,
            headings: grid(&r.headings),
            quantity: wire_enum::<pb::EnvelopeQuantity, Quantity>("quantity", r.quantity)?,
            radius_range_m,
        })
    }
}

impl TryFrom<&pb::CostLayerRequest> for CostmapRequest {
    type Error = ServiceError;
    fn try_from(r: &pb::CostLayerRequest) -> Result<Self, ServiceError> {
        let (vehicle, terrain, model) = sections(&r.vehicle, &r.terrain, &r.model)?;
        let cost = r
            .cost
            .as_ref()
            .map(|c| -> Result<CostgridCostDto, ServiceError> {
                let de: serde::de::value::StrDeserializer<serde::de::value::Error> =
                    c.as_str().into_deserializer();
                serde::Deserialize::deserialize(de)
                    .map_err(|e| ServiceError::field("cost", e.to_string()))
            })
            .transpose()?;
        Ok(CostmapRequest {
            vehicle,
            terrain,
            model,
            articulation_deg: r.articulation_deg,
            radius_m: r.radius_m,
            curvature_per_m: r.curvature_per_m,
            speed_m_per_s: r.speed_m_per_s,
            acceleration_m_per_s2: r.acceleration_m_per_s2,
            turn: turn("turn", r.turn)?,
            headings: grid(&r.headings),
            slopes: grid(&r.slopes),
            cost,
        })
    }
}
