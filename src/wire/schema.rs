//! OpenAPI schemas of the wire's named values: every enumeration is listed from
//! the code that writes or parses it (`Status::ALL`, the sweep's parameter table, …), so the
//! document cannot drift from the answers. `tests/openapi.rs` validates real answers against
//! the document.

use utoipa::openapi::RefOr;
use utoipa::openapi::schema::{ArrayBuilder, ObjectBuilder, Schema, Type};

use crate::model::solver::newton::Termination;
use crate::model::{Contact, PressureStyle, Status};

/// A string schema with the given values and description.
pub fn string_enum<S: Into<String>>(
    description: &str,
    values: impl IntoIterator<Item = S>,
) -> RefOr<Schema> {
    let values: Vec<String> = values.into_iter().map(Into::into).collect();
    ObjectBuilder::new()
        .schema_type(Type::String)
        .enum_values(Some(values))
        .description(Some(description))
        .into()
}

fn infeasible_names() -> impl Iterator<Item = &'static str> {
    Status::ALL
        .into_iter()
        .filter(|s| *s != Status::Ok)
        .map(Status::name)
}

/// `status` of a solve: `ok` or the model §5.6 status that makes the turn infeasible.
pub fn status() -> RefOr<Schema> {
    string_enum(
        "Outcome: `ok` or the model §5.6 status that makes the turn infeasible (an infeasible turn \
         is an answer: HTTP 200, `feasible: false`).",
        Status::ALL.map(Status::name),
    )
}

/// `status` of a traversability cell: a solve's status, or `invalid` (with
/// `"invalid_cells": "report"`).
pub fn cell_status() -> RefOr<Schema> {
    string_enum(
        "Outcome: `ok`, the model §5.6 status that makes the turn infeasible, or `invalid` (a cell \
         refused with `\"invalid_cells\": \"report\"`, see `violations`).",
        Status::ALL.map(Status::name).into_iter().chain(["invalid"]),
    )
}

/// `limiting_factor`: `none` or an infeasible status.
pub fn limiting_factor() -> RefOr<Schema> {
    string_enum(
        "`none` when feasible, else the infeasible status.",
        std::iter::once("none").chain(infeasible_names()),
    )
}

/// `limiting_factor` of a cell (adds `invalid`).
pub fn cell_limiting_factor() -> RefOr<Schema> {
    string_enum(
        "`none` when feasible, else the infeasible status (`invalid` for a refused cell).",
        std::iter::once("none")
            .chain(infeasible_names())
            .chain(["invalid"]),
    )
}

/// `warnings`: informational flags and further failure checks that also hold.
pub fn warnings() -> RefOr<Schema> {
    ArrayBuilder::new()
        .items(string_enum(
            "A warning: `partial_contact`, `full_lateral_skid`, `centripetal_neglected`, \
             `multiple_roots` (a second equilibrium was seen; the answer is the one with the \
             smaller side slip), `wedge_held` (straight travel in which a unit's bulldozing \
             wedge holds it without sliding: one answer of a statically indeterminate set; \
             turns however wide carry the wedge's full resisting moment), or an infeasible \
             status that also holds besides `status`.",
            [
                "partial_contact",
                "full_lateral_skid",
                "centripetal_neglected",
                "multiple_roots",
                "wedge_held",
            ]
            .into_iter()
            .chain(infeasible_names()),
        ))
        .description(Some("Warnings (model §5.6 order)."))
        .into()
}

/// `tracks[i].track`.
pub fn track_name() -> RefOr<Schema> {
    string_enum("Track, in spec order 1–4.", super::names::TRACK_NAMES)
}

/// `units[i].unit`.
pub fn unit_name() -> RefOr<Schema> {
    string_enum("Unit.", ["front", "rear"])
}

/// `tracks[i].contact`.
pub fn contact() -> RefOr<Schema> {
    string_enum(
        "Pressure distribution along the track: full (trapezoid) or partial contact.",
        [
            Contact::Trapezoid,
            Contact::FrontTriangle,
            Contact::RearTriangle,
        ]
        .map(super::names::contact_name),
    )
}

/// `units[i].pressure_style`.
pub fn pressure_style() -> RefOr<Schema> {
    string_enum(
        "Pressure-distribution case of the unit (model §3.4: I both tracks trapezoid, II and III \
         partial contact).",
        [PressureStyle::I, PressureStyle::II, PressureStyle::III].map(super::names::style_name),
    )
}

/// `solver.termination`.
pub fn termination() -> RefOr<Schema> {
    string_enum(
        "How the Newton solve ended.",
        [
            Termination::Converged,
            Termination::MaxIterations,
            Termination::Stalled,
            Termination::SingularJacobian,
            Termination::InvalidStart,
        ]
        .map(super::names::termination_name),
    )
}

/// `vehicle.steering_direction`.
pub fn steering_direction() -> RefOr<Schema> {
    string_enum(
        "`turn` (the cylinders hold the fold) or `counter`.",
        ["turn", "counter"],
    )
}

/// `sweep.parameter`.
pub fn sweep_parameter() -> RefOr<Schema> {
    string_enum(
        "The swept field (docs/api.md list), in its wire units; `soil_preset` takes preset names.",
        super::names::SWEEP_PARAMETERS,
    )
}

fn input_ref(name: &str) -> RefOr<Schema> {
    utoipa::openapi::schema::Ref::from_schema_name(name).into()
}

/// What a request may send for `vehicle` (the `VehicleInput` schema that
/// `api::openapi` derives from `Vehicle`).
pub fn vehicle_input() -> RefOr<Schema> {
    input_ref("VehicleInput")
}

/// What a request may send for a soil (`SoilInput`).
pub fn soil_input() -> RefOr<Schema> {
    input_ref("SoilInput")
}

/// What a request may send for `model` (`ModelInput`).
pub fn model_input() -> RefOr<Schema> {
    input_ref("ModelInput")
}
