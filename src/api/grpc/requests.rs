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
        .map(|name| from_wire_name(field, &name))
        .transpose()
}

/// The wire enum named `name` (`left`, `traction_effort`), as JSON would parse it; an unknown
/// name is an error naming `field`.
pub(crate) fn from_wire_name<T: DeserializeOwned>(
    field: &str,
    name: &str,
) -> Result<T, ServiceError> {
    let de: serde::de::value::StrDeserializer<serde::de::value::Error> = name.into_deserializer();
    T::deserialize(de).map_err(|e| ServiceError::field(field, e.to_string()))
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

pub(crate) fn turn(field: &str, v: i32) -> Result<Option<TurnDto>, ServiceError> {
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
pub(crate) fn required<'a, T>(x: &'a Option<T>, field: &str) -> Result<&'a T, ServiceError> {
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

/// A top-level-operating-point request (`$T`, see `wire::shared::top_level_request`) from its
/// protobuf message `$r`, with the family's own fields given.
macro_rules! top_level_request {
    ($r:expr, $T:ident { $($f:ident : $v:expr),* $(,)? }) => {{
        let r = $r;
        let (vehicle, terrain, model) = sections(&r.vehicle, &r.terrain, &r.model)?;
        $T {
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
            $($f: $v,)*
        }
    }};
}

impl TryFrom<&pb::EnvelopeRequest> for EnvelopeRequest {
    type Error = ServiceError;
    fn try_from(r: &pb::EnvelopeRequest) -> Result<Self, ServiceError> {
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
        Ok(top_level_request!(
            r,
            EnvelopeRequest {
                quantity: wire_enum::<pb::EnvelopeQuantity, Quantity>("quantity", r.quantity)?,
                radius_range_m: radius_range_m,
            }
        ))
    }
}

impl TryFrom<&pb::CostLayerRequest> for CostmapRequest {
    type Error = ServiceError;
    fn try_from(r: &pb::CostLayerRequest) -> Result<Self, ServiceError> {
        let cost = r
            .cost
            .as_deref()
            .map(|c| from_wire_name::<CostgridCostDto>("cost", c))
            .transpose()?;
        Ok(top_level_request!(
            r,
            CostmapRequest {
                slopes: grid(&r.slopes),
                cost: cost,
            }
        ))
    }
}

#[cfg(test)]
mod tests {
    //! Every field of every family, given over protobuf and as JSON, poses the same problem;
    //! the protobuf-only error paths name their fields.
    use super::*;
    use crate::wire::batch::{InvalidCells, parse_batch, parse_traversability_value};
    use crate::wire::costgrid::{parse_costgrid, parse_costgrid_value};
    use crate::wire::envelope::{parse_envelope, parse_envelope_value};
    use crate::wire::sweep::{parse_sweep, parse_sweep_value};
    use serde_json::{Value, json};

    /// Sections with overrides in every kind of field (number, flag, enum, nested object).
    fn sections_pb() -> (pb::Vehicle, pb::Terrain, pb::Model) {
        let vehicle = pb::Vehicle {
            preset: Some("bv206_class".into()),
            front: Some(pb::Unit {
                mass_kg: Some(3100.0),
                cg_height_m: Some(0.85),
                ..Default::default()
            }),
            joint: Some(pb::Joint {
                height_m: Some(0.55),
                ..Default::default()
            }),
            ..Default::default()
        };
        let terrain = pb::Terrain {
            slope_deg: None,
            soil: Some(pb::Soil {
                preset: Some("dry_sand".into()),
                kc: Some(1.5),
                track_friction_coefficient: Some(0.6),
                ..Default::default()
            }),
        };
        let model = pb::Model {
            preset: Some("physical".into()),
            shear_law: pb::ShearLaw::Mcjh as i32,
            closure: pb::Closure::Prescribed as i32,
            prescribed_ratios: vec![1.0, 1.02, 1.0],
            sinkage_mode: pb::SinkageMode::Local as i32,
            compaction: Some(false),
            ..Default::default()
        };
        (vehicle, terrain, model)
    }

    fn sections_json() -> Value {
        json!({
            "vehicle": { "preset": "bv206_class", "front": { "mass_kg": 3100.0, "cg_height_m": 0.85 },
                         "joint": { "height_m": 0.55 } },
            "terrain": { "soil": { "preset": "dry_sand", "kc": 1.5, "track_friction_coefficient": 0.6 } },
            "model": { "preset": "physical", "shear_law": "mcjh", "closure": "prescribed",
                       "prescribed_ratios": [1.0, 1.02, 1.0], "sinkage_mode": "local",
                       "compaction": false },
        })
    }

    fn merge(mut a: Value, b: Value) -> Value {
        for (k, v) in b.as_object().unwrap() {
            a[k] = v.clone();
        }
        a
    }

    #[test]
    fn sweeps_agree() {
        let (v, mut t, m) = sections_pb();
        t.slope_deg = Some(8.0);
        let op = pb::OperatingPoint {
            heading_deg: Some(40.0),
            articulation_deg: Some(18.0),
            speed_m_per_s: Some(1.5),
            acceleration_m_per_s2: Some(0.2),
            turn: pb::Turn::Right as i32,
            ..Default::default()
        };
        let mut j = sections_json();
        j["terrain"]["slope_deg"] = json!(8.0);
        j["operating_point"] = json!({ "heading_deg": 40.0, "articulation_deg": 18.0,
            "speed_m_per_s": 1.5, "acceleration_m_per_s2": 0.2, "turn": "right" });
        let grid = pb::SweepSpec {
            parameter: "slope_deg".into(),
            from: Some(0.0),
            to: Some(20.0),
            step: Some(5.0),
            ..Default::default()
        };
        let names = pb::SweepSpec {
            parameter: "soil_preset".into(),
            preset_values: vec!["dry_sand".into(), "snow_sweden".into()],
            ..Default::default()
        };
        let numbers = pb::SweepSpec {
            parameter: "speed_m_per_s".into(),
            values: vec![0.5, 3.0],
            ..Default::default()
        };
        let wire = [
            json!({ "parameter": "slope_deg", "from": 0.0, "to": 20.0, "step": 5.0 }),
            json!({ "parameter": "soil_preset", "values": ["dry_sand", "snow_sweden"] }),
            json!({ "parameter": "speed_m_per_s", "values": [0.5, 3.0] }),
        ];
        for (spec, w) in [grid, names, numbers].into_iter().zip(wire) {
            let r = pb::SweepRequest {
                vehicle: Some(v.clone()),
                terrain: Some(t.clone()),
                operating_point: Some(op),
                model: Some(m.clone()),
                sweep: Some(spec),
            };
            let a = SweepRequest::try_from(&r)
                .and_then(|r| parse_sweep(r, 100))
                .unwrap();
            let mut jw = j.clone();
            jw["sweep"] = w;
            let b = parse_sweep_value(jw, 100).unwrap();
            assert_eq!(a, b);
            assert!(a.points.len() >= 2);
        }
    }

    #[test]
    fn batches_agree() {
        let (v, t, m) = sections_pb();
        let cells = vec![
            pb::Cell {
                slope_deg: Some(12.0),
                heading_deg: Some(370.0),
                articulation_deg: Some(15.0),
                speed_m_per_s: Some(3.0),
                acceleration_m_per_s2: Some(-0.5),
                turn: pb::Turn::Right as i32,
                ..Default::default()
            },
            pb::Cell {
                slope_deg: Some(5.0),
                heading_deg: Some(90.0),
                radius_m: Some(25.0),
                ..Default::default()
            },
            pb::Cell {
                slope_deg: Some(5.0),
                heading_deg: Some(90.0),
                curvature_per_m: Some(0.0),
                ..Default::default()
            },
            // Invalid (two steer inputs): reported.
            pb::Cell {
                slope_deg: Some(5.0),
                heading_deg: Some(0.0),
                radius_m: Some(25.0),
                articulation_deg: Some(10.0),
                ..Default::default()
            },
        ];
        let mut params = std::collections::HashMap::new();
        params.insert(
            "kc".to_string(),
            pb::Distribution {
                min: Some(0.5),
                max: Some(2.5),
                ..Default::default()
            },
        );
        params.insert(
            "friction_angle_deg".to_string(),
            pb::Distribution {
                mean: Some(30.0),
                sd: Some(2.0),
                max: Some(34.0),
                ..Default::default()
            },
        );
        let r = pb::TraversabilityRequest {
            vehicle: Some(v),
            terrain: Some(t),
            model: Some(m),
            cells,
            soil_uncertainty: Some(pb::SoilUncertainty {
                method: pb::SamplingMethod::MonteCarlo as i32,
                samples: 6,
                seed: 42,
                parameters: params,
            }),
            invalid_cells: pb::InvalidCells::Report as i32,
        };
        let header = BatchHeader::try_from(&r).unwrap();
        assert_eq!(InvalidCells::of(header.invalid_cells), InvalidCells::Report);
        let (a, ()) = parse_batch(header, r.cells.iter().collect(), cell, 1000, |_| {
            Ok::<(), ServiceError>(())
        })
        .unwrap();
        let j = merge(
            sections_json(),
            json!({
                "cells": [
                    { "slope_deg": 12.0, "heading_deg": 370.0, "articulation_deg": 15.0,
                      "speed_m_per_s": 3.0, "acceleration_m_per_s2": -0.5, "turn": "right" },
                    { "slope_deg": 5.0, "heading_deg": 90.0, "radius_m": 25.0 },
                    { "slope_deg": 5.0, "heading_deg": 90.0, "curvature_per_m": 0.0 },
                    { "slope_deg": 5.0, "heading_deg": 0.0, "radius_m": 25.0, "articulation_deg": 10.0 },
                ],
                "soil_uncertainty": { "method": "monte_carlo", "samples": 6, "seed": 42,
                    "parameters": { "kc": { "min": 0.5, "max": 2.5 },
                                    "friction_angle_deg": { "mean": 30.0, "sd": 2.0, "max": 34.0 } } },
                "invalid_cells": "report",
            }),
        );
        let (b, ()) = parse_traversability_value(j, 1000, |_| Ok::<(), ServiceError>(())).unwrap();
        assert_eq!(a, b);
        assert!(a.cells[3].is_err() && a.cells[..3].iter().all(Result::is_ok));
        assert_eq!(a.shared.uncertainty.as_ref().map(|u| u.samples), Some(6));
    }

    #[test]
    fn envelopes_and_cost_layers_agree() {
        let (v, mut t, m) = sections_pb();
        let headings = Some(pb::Grid {
            from: 0.0,
            to: 90.0,
            step: 30.0,
        });
        let max_slope = pb::EnvelopeRequest {
            vehicle: Some(v.clone()),
            terrain: Some(t.clone()),
            model: Some(m.clone()),
            curvature_per_m: Some(0.05),
            speed_m_per_s: Some(2.5),
            acceleration_m_per_s2: Some(0.1),
            turn: pb::Turn::Right as i32,
            headings,
            ..Default::default()
        };
        let a = EnvelopeRequest::try_from(&max_slope)
            .and_then(parse_envelope)
            .unwrap();
        let top = json!({ "curvature_per_m": 0.05, "speed_m_per_s": 2.5,
            "acceleration_m_per_s2": 0.1, "turn": "right",
            "headings": { "from": 0.0, "to": 90.0, "step": 30.0 } });
        let b = parse_envelope_value(merge(sections_json(), top.clone())).unwrap();
        assert_eq!(a, b);
        t.slope_deg = Some(9.0);
        let min_radius = pb::EnvelopeRequest {
            vehicle: Some(v.clone()),
            terrain: Some(t.clone()),
            model: Some(m.clone()),
            quantity: pb::EnvelopeQuantity::MinRadius as i32,
            radius_range_m: vec![4.0, 400.0],
            ..Default::default()
        };
        let a = EnvelopeRequest::try_from(&min_radius)
            .and_then(parse_envelope)
            .unwrap();
        let mut j = merge(
            sections_json(),
            json!({ "quantity": "min_radius", "radius_range_m": [4.0, 400.0] }),
        );
        j["terrain"]["slope_deg"] = json!(9.0);
        assert_eq!(a, parse_envelope_value(j).unwrap());
        t.slope_deg = None;
        let layer = pb::CostLayerRequest {
            vehicle: Some(v),
            terrain: Some(t),
            model: Some(m),
            radius_m: Some(30.0),
            speed_m_per_s: Some(2.5),
            acceleration_m_per_s2: Some(0.1),
            turn: pb::Turn::Right as i32,
            headings,
            slopes: Some(pb::Grid {
                from: 0.0,
                to: 20.0,
                step: 10.0,
            }),
            cost: Some("steering_pressure_ratio".into()),
            ..Default::default()
        };
        let a = CostmapRequest::try_from(&layer)
            .and_then(|r| parse_costgrid(r, 1000))
            .unwrap();
        let mut top = top;
        top.as_object_mut().unwrap().remove("curvature_per_m");
        top["radius_m"] = json!(30.0);
        top["slopes"] = json!({ "from": 0.0, "to": 20.0, "step": 10.0 });
        top["cost"] = json!("steering_pressure_ratio");
        let b = parse_costgrid_value(merge(sections_json(), top), 1000).unwrap();
        assert_eq!(a, b);
        assert_eq!(a.slopes_deg, [0.0, 10.0, 20.0]);
    }

    /// The JSON form of the protobuf SolveRequests drawn below (the fields they set; NaN and
    /// ±∞, which JSON cannot carry, as their text).
    fn json_of(r: &pb::SolveRequest) -> Value {
        fn num(x: Option<f64>) -> Value {
            match x {
                Some(x) if x.is_finite() => json!(x),
                Some(x) => json!(format!("{x:?}")),
                None => Value::Null,
            }
        }
        let (v, t, o, m) = (
            r.vehicle.as_ref().unwrap(),
            r.terrain.as_ref().unwrap(),
            r.operating_point.as_ref().unwrap(),
            r.model.as_ref().unwrap(),
        );
        let s = t.soil.as_ref().unwrap();
        let mut j = json!({
            "vehicle": { "preset": v.preset },
            "terrain": { "slope_deg": num(t.slope_deg), "soil": { "preset": s.preset } },
            "operating_point": {
                "heading_deg": num(o.heading_deg), "articulation_deg": num(o.articulation_deg),
                "radius_m": num(o.radius_m), "curvature_per_m": num(o.curvature_per_m),
                "speed_m_per_s": num(o.speed_m_per_s),
                "acceleration_m_per_s2": num(o.acceleration_m_per_s2),
            },
            "model": { "preset": m.preset },
        });
        // Absent, not null, where the protobuf field is unset.
        for section in ["terrain", "operating_point"] {
            j[section]
                .as_object_mut()
                .unwrap()
                .retain(|_, x| !x.is_null());
        }
        match o.turn {
            0 => {}
            1 => j["operating_point"]["turn"] = json!("left"),
            2 => j["operating_point"]["turn"] = json!("right"),
            other => j["operating_point"]["turn"] = json!(other),
        }
        if m.shear_law != 0 {
            j["model"]["shear_law"] = json!(["", "coulomb", "fjh", "mcjh"][m.shear_law as usize]);
        }
        if let Some(kc) = s.kc {
            j["terrain"]["soil"]["kc"] = json!(kc);
        }
        if let Some(h) = v.joint.as_ref().and_then(|j| j.height_m) {
            j["vehicle"]["joint"] = json!({ "height_m": h });
        }
        j
    }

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
            let typed = SolveRequestInput::try_from(&r)
                .and_then(|i| i.resolve())
                .and_then(|d| {
                    let p = d.to_problem(None)?;
                    p.validate()?;
                    Ok(p)
                });
            let json = crate::wire::request::parse_solve_value(json_of(&r));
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

    /// What only protobuf can get wrong names its field.
    #[test]
    fn protobuf_errors_name_their_fields() {
        let field = |e: ServiceError| e.violations[0].field.clone();
        let (v, t, mut m) = sections_pb();
        let mut r =
            crate::api::grpc::preset_request("bv206_class", "dry_sand", "paper", 5.0, 0.0, 20.0);
        r.operating_point.as_mut().unwrap().turn = 9;
        assert_eq!(
            field(SolveRequestInput::try_from(&r).unwrap_err()),
            "operating_point.turn"
        );
        r.vehicle = None;
        let e = SolveRequestInput::try_from(&r).unwrap_err();
        assert_eq!(e.violations[0].reason, "missing field `vehicle`");
        m.prescribed_ratios = vec![1.0, 1.0];
        let layer = pb::CostLayerRequest {
            vehicle: Some(v.clone()),
            terrain: Some(t.clone()),
            model: Some(m),
            ..Default::default()
        };
        assert_eq!(
            field(CostmapRequest::try_from(&layer).unwrap_err()),
            "model.prescribed_ratios"
        );
        let (_, _, m) = sections_pb();
        let layer = pb::CostLayerRequest {
            vehicle: Some(v.clone()),
            terrain: Some(t.clone()),
            model: Some(m.clone()),
            cost: Some("fuel".into()),
            ..Default::default()
        };
        assert_eq!(field(CostmapRequest::try_from(&layer).unwrap_err()), "cost");
        let env = pb::EnvelopeRequest {
            vehicle: Some(v.clone()),
            terrain: Some(t.clone()),
            model: Some(m.clone()),
            radius_range_m: vec![1.0, 2.0, 3.0],
            ..Default::default()
        };
        assert_eq!(
            field(EnvelopeRequest::try_from(&env).unwrap_err()),
            "radius_range_m"
        );
        let e = cell(
            &pb::Cell {
                heading_deg: Some(0.0),
                ..Default::default()
            },
            7,
        )
        .unwrap_err();
        assert_eq!(
            (field(e.clone()), e.violations[0].reason.as_str()),
            ("cells[7]".into(), "missing field `slope_deg`")
        );
        assert_eq!(
            field(
                cell(
                    &pb::Cell {
                        slope_deg: Some(1.0),
                        heading_deg: Some(0.0),
                        turn: 5,
                        ..Default::default()
                    },
                    2
                )
                .unwrap_err()
            ),
            "cells[2].turn"
        );
        let no_soil = pb::TraversabilityRequest {
            vehicle: Some(v),
            terrain: Some(pb::Terrain::default()),
            model: Some(m),
            ..Default::default()
        };
        let e = BatchHeader::try_from(&no_soil).unwrap_err();
        assert_eq!(
            (field(e.clone()), e.violations[0].reason.as_str()),
            ("terrain".into(), "missing field `soil`")
        );
    }
}
