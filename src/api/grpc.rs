//! gRPC transport (tonic): the generated `Slopesteer` service over the same [`Service`].
//!
//! Requests are converted to the api.md JSON shape (only the fields that were set) and go
//! through the very same preset merge and validation as HTTP, so both transports accept and
//! reject the same inputs with the same field paths. Responses are copied field by field from the
//! wire DTOs, which carry the same names.

use std::sync::Arc;
use std::time::Duration;

use futures::StreamExt;
use serde_json::{Map, Value, json};
use tokio_stream::wrappers::ReceiverStream;
use tonic::{Request, Response, Status};

use super::error::ApiError;
use super::{Service, with_deadline};
use crate::pb;
use crate::wire::request::{preset_json, preset_names};
use crate::wire::response::{SolveResponse, TrackOut, UnitOut};
use crate::wire::sweep::parse_sweep_request;
use crate::wire::traverse::{
    CellOut, EnvelopeResponse, costgrid_header, envelope_response, limiting_name, parse_cells,
    parse_costgrid_request, parse_envelope_request, parse_traversability_request,
    parse_traversability_setup,
};
use crate::wire::{ErrorKind, WireError};

macro_rules! put {
    ($map:expr, $src:expr, [$($f:ident),* $(,)?]) => {
        $( if let Some(x) = $src.$f { $map.insert(stringify!($f).into(), wire_value(x)); } )*
    };
}

/// A protobuf value as JSON for the wire parser. JSON has no NaN or infinity (`json!` would make
/// them `null`, which the parser then reports as a missing field): they go over as their text,
/// so the parser names the field and says it wants a number (issue 10).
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

/// Name of a proto enum value (1-based in `names`; 0 = unspecified = take the preset's).
fn enum_name(field: &str, v: i32, names: &[&str]) -> Result<Option<String>, WireError> {
    match usize::try_from(v) {
        Ok(0) => Ok(None),
        Ok(k) if k <= names.len() => Ok(Some(names[k - 1].to_string())),
        _ => Err(WireError::field(
            field,
            format!("unknown enumeration value {v}"),
        )),
    }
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

/// A protobuf SolveRequest as api.md JSON (only the fields that were given).
pub fn request_json(r: &pb::SolveRequest) -> Result<Value, WireError> {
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
                speed_m_per_s,
                acceleration_m_per_s2
            ]
        );
        if let Some(t) = enum_name("operating_point.turn", o.turn, &["left", "right"])? {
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
                md.closure,
                &["lock", "diff", "slip", "prescribed"][..],
            ),
            ("shear_law", md.shear_law, &["coulomb", "fjh", "mcjh"][..]),
            ("azimuth_mode", md.azimuth_mode, &["exact", "paper"][..]),
            ("sinkage_mode", md.sinkage_mode, &["mean", "local"][..]),
        ];
        for (name, v, names) in enums {
            if let Some(x) = enum_name(&format!("model.{name}"), v, names)? {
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

/// The shared `vehicle`, `terrain` and `model` of a request as api.md JSON.
fn setup_json(
    vehicle: &Option<pb::Vehicle>,
    terrain: &Option<pb::Terrain>,
    model: &Option<pb::Model>,
) -> Result<Map<String, Value>, WireError> {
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

fn turn_json(m: &mut Map<String, Value>, field: &str, turn: i32) -> Result<(), WireError> {
    if let Some(t) = enum_name(field, turn, &["left", "right"])? {
        m.insert("turn".into(), json!(t));
    }
    Ok(())
}

fn cells_json(cells: &[pb::Cell], first: usize) -> Result<Value, WireError> {
    let mut out = Vec::with_capacity(cells.len());
    for (k, c) in cells.iter().enumerate() {
        let mut m = Map::new();
        put!(
            m,
            c,
            [
                slope_deg,
                heading_deg,
                articulation_deg,
                radius_m,
                speed_m_per_s,
                acceleration_m_per_s2
            ]
        );
        turn_json(&mut m, &format!("cells[{}].turn", first + k), c.turn)?;
        out.push(obj(m));
    }
    Ok(Value::Array(out))
}

fn uncertainty_json(u: &pb::SoilUncertainty) -> Result<Value, WireError> {
    let mut params = Map::new();
    for (name, d) in &u.parameters {
        let mut m = Map::new();
        put!(m, d, [min, max, mean, sd]);
        params.insert(name.clone(), obj(m));
    }
    let mut m = Map::new();
    if let Some(x) = enum_name(
        "soil_uncertainty.method",
        u.method,
        &["latin_hypercube", "monte_carlo"],
    )? {
        m.insert("method".into(), json!(x));
    }
    m.insert("samples".into(), json!(u.samples));
    m.insert("seed".into(), json!(u.seed));
    m.insert("parameters".into(), obj(params));
    Ok(obj(m))
}

/// A protobuf TraversabilityRequest as api.md JSON.
pub fn traversability_json(r: &pb::TraversabilityRequest) -> Result<Value, WireError> {
    let mut m = setup_json(&r.vehicle, &r.terrain, &r.model)?;
    m.insert("cells".into(), cells_json(&r.cells, 0)?);
    if let Some(u) = &r.soil_uncertainty {
        m.insert("soil_uncertainty".into(), uncertainty_json(u)?);
    }
    Ok(obj(m))
}

fn grid_json(g: &pb::Grid) -> Value {
    json!({ "from": g.from, "to": g.to, "step": g.step })
}

/// The steer input, speed, acceleration, turn and heading grid shared by the envelope and
/// cost-layer requests, as top-level api.md JSON keys.
#[allow(clippy::too_many_arguments)]
fn steer_json(
    m: &mut Map<String, Value>,
    articulation_deg: Option<f64>,
    radius_m: Option<f64>,
    speed_m_per_s: Option<f64>,
    acceleration_m_per_s2: Option<f64>,
    turn: i32,
    headings: &Option<pb::Grid>,
) -> Result<(), WireError> {
    for (k, v) in [
        ("articulation_deg", articulation_deg),
        ("radius_m", radius_m),
        ("speed_m_per_s", speed_m_per_s),
        ("acceleration_m_per_s2", acceleration_m_per_s2),
    ] {
        if let Some(x) = v {
            m.insert(k.into(), json!(x));
        }
    }
    turn_json(m, "turn", turn)?;
    if let Some(g) = headings {
        m.insert("headings".into(), grid_json(g));
    }
    Ok(())
}

/// A protobuf EnvelopeRequest as api.md JSON.
pub fn envelope_json(r: &pb::EnvelopeRequest) -> Result<Value, WireError> {
    let mut m = setup_json(&r.vehicle, &r.terrain, &r.model)?;
    steer_json(
        &mut m,
        r.articulation_deg,
        r.radius_m,
        r.speed_m_per_s,
        r.acceleration_m_per_s2,
        r.turn,
        &r.headings,
    )?;
    if let Some(q) = enum_name("quantity", r.quantity, &["max_slope", "min_radius"])? {
        m.insert("quantity".into(), json!(q));
    }
    if !r.radius_range_m.is_empty() {
        m.insert("radius_range_m".into(), wire_values(&r.radius_range_m));
    }
    Ok(obj(m))
}

/// A protobuf CostLayerRequest as api.md JSON.
pub fn cost_layer_json(r: &pb::CostLayerRequest) -> Result<Value, WireError> {
    let mut m = setup_json(&r.vehicle, &r.terrain, &r.model)?;
    steer_json(
        &mut m,
        r.articulation_deg,
        r.radius_m,
        r.speed_m_per_s,
        r.acceleration_m_per_s2,
        r.turn,
        &r.headings,
    )?;
    if let Some(g) = &r.slopes {
        m.insert("slopes".into(), grid_json(g));
    }
    if let Some(c) = &r.cost {
        m.insert("cost".into(), json!(c));
    }
    Ok(obj(m))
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
            crate::wire::traverse::Quantity::MaxSlope => "max_slope".into(),
            crate::wire::traverse::Quantity::MinRadius => "min_radius".into(),
        },
        points: r
            .points
            .iter()
            .map(|p| pb::EnvelopePoint {
                heading_deg: p.heading_deg,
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

fn internal(e: impl std::fmt::Display) -> Status {
    status(WireError::new(ErrorKind::Internal, e.to_string()))
}

/// Parses the `grpc-timeout` header (`<digits><H|M|S|m|u|n>`, gRPC over HTTP/2 spec). Written by
/// hand: tonic parses it only inside its own transport, which the one-port router bypasses.
pub fn grpc_timeout(md: &tonic::metadata::MetadataMap) -> Option<Duration> {
    let v = md.get("grpc-timeout")?.to_str().ok()?;
    let (digits, unit) = v.split_at(v.len().checked_sub(1)?);
    let n: u64 = digits.parse().ok()?;
    Some(match unit {
        "H" => Duration::from_secs(n.saturating_mul(3600)),
        "M" => Duration::from_secs(n.saturating_mul(60)),
        "S" => Duration::from_secs(n),
        "m" => Duration::from_millis(n),
        "u" => Duration::from_micros(n),
        "n" => Duration::from_nanos(n),
        _ => return None,
    })
}

/// The gRPC service.
#[derive(Debug, Clone)]
pub struct Grpc {
    svc: Arc<Service>,
}

impl Grpc {
    /// Wraps the shared service.
    pub fn new(svc: Arc<Service>) -> Self {
        Grpc { svc }
    }

    /// The request's deadline, from its arrival: `grpc-timeout` when set, else the service's.
    fn deadline<T>(&self, r: &Request<T>) -> Duration {
        let arrival = r.extensions().get::<super::Arrival>().copied();
        match grpc_timeout(r.metadata()) {
            Some(t) => arrival.map_or(t, |a| t.saturating_sub(a.0.elapsed())),
            None => self.svc.deadline_from(arrival),
        }
    }
}

fn status(e: impl Into<ApiError>) -> Status {
    e.into().to_status()
}

#[tonic::async_trait]
impl pb::slopesteer_server::Slopesteer for Grpc {
    async fn solve(
        &self,
        req: Request<pb::SolveRequest>,
    ) -> Result<Response<pb::SolveResponse>, Status> {
        let deadline = self.deadline(&req);
        let raw = prost::Message::encode_to_vec(req.get_ref());
        // The same limit as the HTTP body of /v1/solve (the server's message limit is the
        // batch routes' larger one).
        let max = self.svc.config.max_body_bytes;
        if raw.len() > max {
            return Err(status(WireError::new(
                ErrorKind::InvalidArgument,
                format!("SolveRequest too large: {} bytes, at most {max}", raw.len()),
            )));
        }
        let (answer, cache) = match self.svc.grpc_answer(&raw).await {
            Some(a) => (a, super::CacheStatus::Hit),
            None => {
                self.svc.shed_early().map_err(status)?;
                let v = request_json(req.get_ref()).map_err(status)?;
                let bytes = serde_json::to_vec(&v)
                    .map_err(|e| status(WireError::new(ErrorKind::Internal, e.to_string())))?;
                let problem = crate::wire::request::parse_solve_request(&bytes).map_err(status)?;
                let (sol, cache) = with_deadline(deadline, self.svc.solve(problem))
                    .await
                    .map_err(status)?;
                let a = Arc::new(response_pb(&SolveResponse::from(&sol.0)));
                self.svc.remember_grpc_answer(raw, a.clone()).await;
                (a, cache)
            }
        };
        let mut resp = Response::new((*answer).clone());
        resp.metadata_mut()
            .insert("x-cache", cache.as_str().parse().expect("ascii"));
        Ok(resp)
    }

    type SweepStream = ReceiverStream<Result<pb::SweepPoint, Status>>;

    async fn sweep(
        &self,
        req: Request<pb::SweepRequest>,
    ) -> Result<Response<Self::SweepStream>, Status> {
        let deadline = self.deadline(&req);
        let r = req.into_inner();
        let mut v = request_json(&r.base.unwrap_or_default()).map_err(status)?;
        let spec = r.sweep.unwrap_or_default();
        let mut s = Map::new();
        s.insert("parameter".into(), json!(spec.parameter));
        put!(s, spec, [from, to, step]);
        if !spec.values.is_empty() {
            s.insert("values".into(), json!(spec.values));
        } else if !spec.preset_values.is_empty() {
            s.insert("values".into(), json!(spec.preset_values));
        }
        v.as_object_mut()
            .expect("object")
            .insert("sweep".into(), obj(s));
        let bytes = serde_json::to_vec(&v)
            .map_err(|e| status(WireError::new(ErrorKind::Internal, e.to_string())))?;
        let parsed =
            parse_sweep_request(&bytes, self.svc.config.max_sweep_points).map_err(status)?;
        let (tx, rx) = tokio::sync::mpsc::channel(64);
        let svc = self.svc.clone();
        tokio::spawn(async move {
            let started = std::time::Instant::now();
            let mut index = 0u32;
            for chunk in parsed.points.chunks(crate::model::sweep::CHUNK) {
                let left = deadline.saturating_sub(started.elapsed());
                let problems = chunk.iter().map(|p| p.problem).collect();
                // A client that goes away cancels the chunk in flight (issue 10).
                let solved = tokio::select! {
                    r = with_deadline(left, svc.solve_points(problems)) => r,
                    _ = tx.closed() => return,
                };
                match solved {
                    Ok(solved) => {
                        for (p, sol) in chunk.iter().zip(solved) {
                            let value = match &p.value {
                                Value::String(s) => pb::sweep_point::Value::Preset(s.clone()),
                                other => match other.as_f64() {
                                    Some(x) => pb::sweep_point::Value::Number(x),
                                    None => {
                                        let e = ApiError::new(
                                            ErrorKind::Internal,
                                            format!(
                                                "sweep value {other} is neither a number nor a preset"
                                            ),
                                        );
                                        let _ = tx.send(Err(e.to_status())).await;
                                        return;
                                    }
                                },
                            };
                            let msg = pb::SweepPoint {
                                index,
                                value: Some(value),
                                result: Some(response_pb(&SolveResponse::from(&sol))),
                            };
                            index += 1;
                            if tx.send(Ok(msg)).await.is_err() {
                                return; // client went away
                            }
                        }
                    }
                    Err(e) => {
                        let _ = tx.send(Err(e.to_status())).await;
                        return;
                    }
                }
            }
        });
        Ok(Response::new(ReceiverStream::new(rx)))
    }

    async fn traversability(
        &self,
        req: Request<pb::TraversabilityRequest>,
    ) -> Result<Response<pb::TraversabilityResponse>, Status> {
        let deadline = self.deadline(&req);
        // The cell count is known before any parsing: a batch that would be shed costs nothing.
        let mut permit = self
            .svc
            .reserve_cells(req.get_ref().cells.len(), 1)
            .map_err(status)?;
        let v = traversability_json(req.get_ref()).map_err(status)?;
        let bytes = serde_json::to_vec(&v).map_err(internal)?;
        let parsed = parse_traversability_request(&bytes, self.svc.config.max_batch_cells)
            .map_err(status)?;
        let per_cell = parsed
            .setup
            .uncertainty
            .as_ref()
            .map_or(1, |u| u.samples + 1);
        self.svc
            .grow_cells(&mut permit, parsed.cells.len(), per_cell)
            .map_err(status)?;
        let stream = self
            .svc
            .batch_stream(parsed.cells, parsed.setup.uncertainty, 0, permit);
        let collect = async {
            let mut cells = Vec::new();
            futures::pin_mut!(stream);
            while let Some(r) = stream.next().await {
                let (first, chunk) = r?;
                cells.extend(super::chunk_cells(first, &chunk).iter().map(cell_pb));
            }
            Ok::<_, ApiError>(cells)
        };
        let cells = with_deadline(deadline, collect).await.map_err(status)?;
        Ok(Response::new(pb::TraversabilityResponse { cells }))
    }

    type TraversabilityStreamStream = ReceiverStream<Result<pb::CellVerdict, Status>>;

    async fn traversability_stream(
        &self,
        req: Request<tonic::Streaming<pb::TraversabilityRequest>>,
    ) -> Result<Response<Self::TraversabilityStreamStream>, Status> {
        // The whole stream honours grpc-timeout when the client sets one; without it a planner
        // may keep the stream open, bounded by the cell limit.
        let deadline = grpc_timeout(req.metadata());
        let mut inbound = req.into_inner();
        let svc = self.svc.clone();
        let stream_permit = svc.admit_stream().map_err(status)?;
        let (tx, rx) = tokio::sync::mpsc::channel(256);
        tokio::spawn(async move {
            let _stream_permit = stream_permit;
            let started = std::time::Instant::now();
            let max = svc.config.max_batch_cells;
            let mut setup = None;
            let mut next = 0usize;
            loop {
                let msg = match deadline {
                    Some(d) => {
                        match tokio::time::timeout(
                            d.saturating_sub(started.elapsed()),
                            inbound.message(),
                        )
                        .await
                        {
                            Ok(m) => m,
                            Err(_) => {
                                super::metrics::deadline();
                                let _ = tx
                                    .send(Err(status(ApiError::new(
                                        ErrorKind::DeadlineExceeded,
                                        format!("stream not finished within {} ms", d.as_millis()),
                                    ))))
                                    .await;
                                return;
                            }
                        }
                    }
                    None => inbound.message().await,
                };
                let msg = match msg {
                    Ok(Some(m)) => m,
                    Ok(None) => return,
                    Err(e) => {
                        let _ = tx.send(Err(e)).await;
                        return;
                    }
                };
                let fail = |e: WireError| status(e);
                // Reserve the message's cells before parsing them (a shed message costs nothing).
                let mut permit = match svc.reserve_cells(msg.cells.len(), 1) {
                    Ok(p) => p,
                    Err(e) => {
                        let _ = tx.send(Err(e.to_status())).await;
                        return;
                    }
                };
                let step = (|| {
                    if setup.is_none() {
                        let mut m = setup_json(&msg.vehicle, &msg.terrain, &msg.model)?;
                        if let Some(u) = &msg.soil_uncertainty {
                            m.insert("soil_uncertainty".into(), uncertainty_json(u)?);
                        }
                        setup = Some(parse_traversability_setup(m, 1, max)?);
                    } else if msg.vehicle.is_some()
                        || msg.terrain.is_some()
                        || msg.model.is_some()
                        || msg.soil_uncertainty.is_some()
                    {
                        return Err(WireError::field(
                            "vehicle",
                            "only the first message of a stream carries vehicle, terrain, model and soil_uncertainty",
                        ));
                    }
                    let s = setup.as_ref().expect("set above");
                    let per_cell = s.uncertainty.as_ref().map_or(1, |u| u.samples + 1);
                    if (next + msg.cells.len()).saturating_mul(per_cell) > max {
                        return Err(WireError::field(
                            "cells",
                            format!(
                                "at most {max} cells (× (samples + 1) under uncertain soil) per stream"
                            ),
                        ));
                    }
                    let cells = parse_cells(&s.base, cells_json(&msg.cells, next)?, next)?;
                    Ok((cells, s.uncertainty.clone()))
                })();
                drop(msg);
                let (cells, uncertainty) = match step {
                    Ok(x) => x,
                    Err(e) => {
                        let _ = tx.send(Err(fail(e))).await;
                        return;
                    }
                };
                let n = cells.len();
                let per_cell = uncertainty.as_ref().map_or(1, |u| u.samples + 1);
                if let Err(e) = svc.grow_cells(&mut permit, n, per_cell) {
                    let _ = tx.send(Err(e.to_status())).await;
                    return;
                }
                let chunks = svc.batch_stream(cells, uncertainty, next, permit);
                futures::pin_mut!(chunks);
                loop {
                    // A client that goes away cancels the chunks in flight (issue 10).
                    let r = tokio::select! {
                        r = chunks.next() => r,
                        _ = tx.closed() => return,
                    };
                    let Some(r) = r else { break };
                    match r {
                        Ok((first, chunk)) => {
                            for c in super::chunk_cells(first, &chunk) {
                                if tx.send(Ok(cell_pb(&c))).await.is_err() {
                                    return; // client went away
                                }
                            }
                        }
                        Err(e) => {
                            let _ = tx.send(Err(e.to_status())).await;
                            return;
                        }
                    }
                }
                next += n;
            }
        });
        Ok(Response::new(ReceiverStream::new(rx)))
    }

    async fn envelope(
        &self,
        req: Request<pb::EnvelopeRequest>,
    ) -> Result<Response<pb::EnvelopeResponse>, Status> {
        let deadline = self.deadline(&req);
        let v = envelope_json(req.get_ref()).map_err(status)?;
        let bytes = serde_json::to_vec(&v).map_err(internal)?;
        let parsed = parse_envelope_request(&bytes).map_err(status)?;
        let headings = parsed.headings_rad();
        let b = with_deadline(
            deadline,
            self.svc
                .envelope(parsed.base, &headings, parsed.quantity, parsed.options),
        )
        .await
        .map_err(status)?;
        let r = envelope_response(parsed.quantity, &parsed.headings_deg, &b);
        Ok(Response::new(envelope_pb(&r)))
    }

    async fn cost_layer(
        &self,
        req: Request<pb::CostLayerRequest>,
    ) -> Result<Response<pb::CostLayerResponse>, Status> {
        let deadline = self.deadline(&req);
        let v = cost_layer_json(req.get_ref()).map_err(status)?;
        let bytes = serde_json::to_vec(&v).map_err(internal)?;
        let parsed =
            parse_costgrid_request(&bytes, self.svc.config.max_batch_cells).map_err(status)?;
        let g = with_deadline(
            deadline,
            self.svc.cost_grid(
                parsed.base,
                &parsed.headings_rad(),
                parsed.slopes_rad(),
                parsed.kind,
            ),
        )
        .await
        .map_err(status)?;
        Ok(Response::new(pb::CostLayerResponse {
            header_json: costgrid_header(&parsed, &g).to_string(),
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
        }))
    }

    async fn list_presets(
        &self,
        req: Request<pb::ListPresetsRequest>,
    ) -> Result<Response<pb::ListPresetsResponse>, Status> {
        let kind = req.into_inner().kind;
        let kinds: Vec<&str> = match kind.as_str() {
            "" => vec!["vehicle", "soil", "model"],
            "vehicle" | "soil" | "model" => vec![kind.as_str()],
            _ => {
                return Err(status(WireError::field(
                    "kind",
                    "must be vehicle, soil, model or empty",
                )));
            }
        };
        let mut presets = Vec::new();
        for k in kinds {
            for name in preset_names(k) {
                let json = preset_json(k, name)
                    .map(|v| v.to_string())
                    .unwrap_or_default();
                presets.push(pb::Preset {
                    kind: k.into(),
                    name: name.into(),
                    json,
                });
            }
        }
        Ok(Response::new(pb::ListPresetsResponse { presets }))
    }
}

/// tonic answers a message it cannot decode with INTERNAL and one over the size limit with
/// OUT_OF_RANGE; both are the client's input, so they become INVALID_ARGUMENT, as the README's
/// code table says (INTERNAL is for our bugs). Applied to every response by the observing
/// middleware; touches only trailers-only responses (status in the headers), which is how tonic
/// answers a request it could not decode.
pub fn remap_decode_status(headers: &mut axum::http::HeaderMap) {
    let code = headers.get("grpc-status").and_then(|v| v.to_str().ok());
    let message = headers
        .get("grpc-message")
        .and_then(|v| v.to_str().ok())
        .unwrap_or("");
    let decode = code == Some("13") && message.starts_with("failed%20to%20decode");
    let size = code == Some("11") && message.contains("message%20length%20too%20large");
    if decode || size {
        headers.insert("grpc-status", axum::http::HeaderValue::from_static("3"));
    }
}
