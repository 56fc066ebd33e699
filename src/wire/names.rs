//! The wire's names of the core's enumerations and lists, in one place for the answers that
//! write them and the OpenAPI schemas that list them.

use crate::model::{self, Contact, PressureStyle};

/// Track names in spec order.
pub const TRACK_NAMES: [&str; 4] = ["front_inner", "front_outer", "rear_inner", "rear_outer"];

/// Every sweepable parameter name.
pub const SWEEP_PARAMETERS: [&str; 12] = [
    "heading_deg",
    "slope_deg",
    "articulation_deg",
    "radius_m",
    "curvature_per_m",
    "cg_height_m",
    "contact_length_m",
    "width_m",
    "gauge_m",
    "acceleration_m_per_s2",
    "speed_m_per_s",
    "soil_preset",
];

/// The wire name of a track's contact shape.
pub(crate) fn contact_name(c: Contact) -> &'static str {
    match c {
        Contact::Trapezoid => "trapezoid",
        Contact::FrontTriangle => "front_triangle",
        Contact::RearTriangle => "rear_triangle",
    }
}

/// The wire name of a unit's pressure style.
pub(crate) fn style_name(s: PressureStyle) -> &'static str {
    match s {
        PressureStyle::I => "I",
        PressureStyle::II => "II",
        PressureStyle::III => "III",
    }
}

/// The wire name of how the solver ended.
pub(crate) fn termination_name(t: model::solver::newton::Termination) -> &'static str {
    use model::solver::newton::Termination::*;
    match t {
        Converged => "converged",
        MaxIterations => "max_iterations",
        Stalled => "stalled",
        SingularJacobian => "singular_jacobian",
        InvalidStart => "invalid_start",
    }
}
