//! The one entry of a solve request's JSON text.

use super::ServiceError;
use super::fast_request::solve_request_dto;
use super::request::{parse_json, parse_solve_value};
use crate::model;

/// Parses a SolveRequest (JSON text) into a validated core problem: by the typed fast path
/// when the body has its shape ([`super::fast_request`]), else through the JSON tree and the
/// preset merge ([`parse_solve_value`]); both give the same problem.
pub fn parse_solve_request(text: &[u8]) -> Result<model::Problem, ServiceError> {
    if let Some(dto) = solve_request_dto(text) {
        let p = dto.to_problem(None)?;
        p.validate()?;
        return Ok(p);
    }
    parse_solve_value(parse_json(text)?)
}
