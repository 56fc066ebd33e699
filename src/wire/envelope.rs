//! Envelopes: the largest feasible slope or smallest feasible radius per heading (docs/api.md
//! "Sweeps, traversability, envelope").

use super::error::ServiceError;
use serde::{Deserialize, Serialize};
use serde_json::Value;

use super::request::{TerrainInput, parse_json, typed};
use super::response::finite_or_none;
use crate::model::Problem;
use crate::model::planning::envelope::{Boundary, EnvelopeOptions};

use super::shared::*;

/// What an envelope bounds.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default, utoipa::ToSchema)]
#[serde(rename_all = "snake_case")]
pub enum Quantity {
    /// Largest feasible slope per heading (for a steer input).
    #[default]
    MaxSlope,
    /// Smallest feasible radius per heading (on a slope).
    MinRadius,
}

/// A parsed envelope request.
#[derive(Debug, Clone, PartialEq)]
pub struct ParsedEnvelope {
    /// Vehicle, soil, model, steer input (max slope) or slope (min radius), speed, turn.
    pub base: Problem,
    /// Headings, degrees as given (after modulo 360 for the solve).
    pub headings_deg: Vec<f64>,
    /// The bounded quantity.
    pub quantity: Quantity,
    /// Search settings.
    pub options: EnvelopeOptions,
}

top_level_request! {
    /// Envelope (docs/api.md): per heading, the largest feasible slope (`max_slope`, default)
    /// or the smallest feasible radius on the given slope (`min_radius`). The operating point
    /// is given at the top level: exactly one of the three steer inputs (none with
    /// `quantity: min_radius`).
    #[schema(as = EnvelopeRequest)]
    EnvelopeRequest {
        /// The soil; the slope only with `quantity: min_radius` (where it is required).
        terrain: TerrainInput,
        /// Headings, degrees; default 0 to 355 in steps of 5 (at most 3600).
        #[serde(default)]
        headings: Option<GridDto>,
        /// What to bound; default `max_slope`.
        #[serde(default)]
        quantity: Option<Quantity>,
        /// `[min, max]` radius scanned with `min_radius`, m, 0 < min < max ≤ 10000.
        #[serde(default)]
        #[schema(min_items = 2, max_items = 2)]
        radius_range_m: Option<[f64; 2]>,
    }
}

/// Parses an envelope request (JSON text).
pub fn parse_envelope_request(text: &[u8]) -> Result<ParsedEnvelope, ServiceError> {
    parse_envelope_value(parse_json(text)?)
}

/// [`parse_envelope_request`] of an already parsed JSON value.
pub fn parse_envelope_value(v: Value) -> Result<ParsedEnvelope, ServiceError> {
    parse_envelope(typed(Value::Object(object(v)?))?)
}

/// The validated envelope of a typed request (both transports).
pub fn parse_envelope(r: EnvelopeRequest) -> Result<ParsedEnvelope, ServiceError> {
    let quantity = r.quantity.unwrap_or_default();
    let headings_deg = headings(r.headings, MAX_HEADINGS)?;
    let mut options = EnvelopeOptions::default();
    if let Some([lo, hi]) = r.radius_range_m {
        if quantity != Quantity::MinRadius {
            return Err(ServiceError::field(
                "radius_range_m",
                "only with quantity min_radius",
            ));
        }
        if !(lo > 0.0 && lo < hi && hi <= crate::model::MAX_RADIUS) {
            return Err(ServiceError::field(
                "radius_range_m",
                format!(
                    "must be [min, max] with 0 < min < max <= {}",
                    crate::model::MAX_RADIUS
                ),
            ));
        }
        options.radius_min = Some(lo);
        options.radius_max = hi;
    }
    let mut op = r.operating_point();
    let slope = match quantity {
        Quantity::MaxSlope => {
            no_terrain_slope(
                &r.terrain,
                "the envelope scans the slope; give it for quantity min_radius",
            )?;
            0.0
        }
        Quantity::MinRadius => {
            let given = [
                ("articulation_deg", op.articulation_deg),
                ("radius_m", op.radius_m),
                ("curvature_per_m", op.curvature_per_m),
            ];
            if let Some((k, _)) = given.into_iter().find(|(_, x)| x.is_some()) {
                return Err(ServiceError::field(
                    k,
                    "quantity min_radius scans the radius; give none of articulation_deg, radius_m and curvature_per_m",
                ));
            }
            op.radius_m = Some(options.radius_max);
            r.terrain.slope_deg.ok_or_else(|| {
                ServiceError::field("terrain.slope_deg", "required with quantity min_radius")
            })?
        }
    };
    let base = Sections::resolve(r.vehicle, r.terrain.soil, "terrain.soil", r.model)?
        .problem(slope, op)
        .map_err(|e| rename(e, "terrain.slope_deg", ""))?;
    Ok(ParsedEnvelope {
        base,
        headings_deg,
        quantity,
        options,
    })
}

impl ParsedEnvelope {
    /// Headings in radians (modulo 360°).
    pub fn headings_rad(&self) -> Vec<f64> {
        self.headings_deg
            .iter()
            .map(|h| h.rem_euclid(360.0).to_radians())
            .collect()
    }
}

/// One envelope point.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, utoipa::ToSchema)]
pub struct EnvelopePointOut {
    /// Heading, degrees (as requested).
    pub heading_deg: f64,
    /// Largest slope such that every slope from level up to it is feasible, degrees (the true
    /// boundary lies within 0.1° above); absent when level ground is infeasible.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub max_slope_deg: Option<f64>,
    /// Smallest radius such that every radius from the largest scanned down to it is feasible,
    /// m (the true boundary lies within 1 % below); absent when none is.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub min_radius_m: Option<f64>,
    /// Articulation at the limit, degrees, signed.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub articulation_deg: Option<f64>,
    /// Status just beyond the limit (`none` when the whole scanned range is feasible).
    #[schema(schema_with = super::schema::limiting_factor)]
    pub limiting_factor: String,
    /// Feasible again beyond an infeasible point of the scan.
    pub non_monotonic: bool,
    /// Every feasible slope band found, `[from, to]` degrees (max slope envelopes).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub feasible_slope_bands_deg: Option<Vec<[f64; 2]>>,
    /// Every feasible radius band found, `[min, max]` m (min radius envelopes).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub feasible_radius_bands_m: Option<Vec<[f64; 2]>>,
    /// Solves spent on this heading.
    pub solves: usize,
}

/// The envelope answer.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, utoipa::ToSchema)]
pub struct EnvelopeResponse {
    /// `max_slope` or `min_radius`.
    pub quantity: Quantity,
    /// One point per heading, in order.
    pub points: Vec<EnvelopePointOut>,
}

/// Wire form of the core boundaries.
pub fn envelope_response(q: Quantity, headings_deg: &[f64], b: &[Boundary]) -> EnvelopeResponse {
    let points = headings_deg
        .iter()
        .zip(b)
        .map(|(&h, e)| {
            let bands = |f: &dyn Fn(f64) -> f64| -> Vec<[f64; 2]> {
                e.bands
                    .iter()
                    .map(|[a, b]| {
                        let (a, b) = (f(*a), f(*b));
                        [a.min(b), a.max(b)]
                    })
                    .collect()
            };
            let (slope, radius, sb, rb) = match q {
                Quantity::MaxSlope => (
                    e.limit.map(f64::to_degrees),
                    None,
                    Some(bands(&f64::to_degrees)),
                    None,
                ),
                Quantity::MinRadius => (None, e.limit, None, Some(bands(&|x| x))),
            };
            EnvelopePointOut {
                heading_deg: h,
                max_slope_deg: finite_or_none(slope),
                min_radius_m: finite_or_none(radius),
                articulation_deg: finite_or_none(e.articulation_at_limit.map(f64::to_degrees)),
                limiting_factor: limiting_name(e.limiting_factor).into(),
                non_monotonic: e.non_monotonic,
                feasible_slope_bands_deg: sb,
                feasible_radius_bands_m: rb,
                solves: e.solves,
            }
        })
        .collect();
    EnvelopeResponse {
        quantity: q,
        points,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::Steer;
    use serde_json::json;

    #[test]
    fn envelope_requests_name_their_fields() {
        let base = json!({
            "vehicle": { "preset": "bv206_class" },
            "terrain": { "soil": { "preset": "dry_sand" } },
            "model": { "preset": "paper" },
        });
        let with = |extra: Value| {
            let mut v = base.clone();
            for (k, x) in extra.as_object().expect("object") {
                v[k] = x.clone();
            }
            v.to_string().into_bytes()
        };
        let ok = parse_envelope_request(&with(json!({ "articulation_deg": 20 }))).expect("valid");
        assert_eq!(ok.headings_deg.len(), 72);
        assert_eq!(ok.quantity, Quantity::MaxSlope);
        let e = parse_envelope_request(&with(json!({}))).expect_err("no steer");
        assert_eq!(e.violations[0].field, "operating_point");
        let e = parse_envelope_request(&with(json!({ "articulation_deg": 95 }))).expect_err("95");
        assert_eq!(e.violations[0].field, "articulation_deg");
        let e = parse_envelope_request(&with(
            json!({ "articulation_deg": 20, "headings": { "from": 0, "to": 10, "step": -1 } }),
        ))
        .expect_err("step");
        assert_eq!(e.violations[0].field, "headings.step");
        let e =
            parse_envelope_request(&with(json!({ "quantity": "min_radius" }))).expect_err("slope");
        assert_eq!(e.violations[0].field, "terrain.slope_deg");
        let mut v = base.clone();
        v["terrain"]["slope_deg"] = json!(10);
        v["quantity"] = json!("min_radius");
        let ok = parse_envelope_request(v.to_string().as_bytes()).expect("valid");
        assert_eq!(ok.base.terrain.slope, 10f64.to_radians());
        assert!(matches!(ok.base.operating_point.steer, Steer::Radius(_)));
        let e = parse_envelope_request(&with(json!({ "articulation_deg": 20, "bogus": 1 })))
            .expect_err("unknown");
        assert_eq!(e.violations[0].field, "bogus");
    }
}
