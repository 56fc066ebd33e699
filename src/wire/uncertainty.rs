//! `soil_uncertainty`: distributions of soil parameters for probability answers (docs/api.md
//! "Sweeps, traversability, envelope").

use std::collections::BTreeMap;

use super::error::ServiceError;
use crate::model::planning::uncertain::{Distribution, SOIL_PARAMETERS, Sampling, SoilUncertainty};
use serde::{Deserialize, Serialize};

/// Most soil samples per cell.
pub const MAX_SAMPLES: usize = 1000;

#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default, utoipa::ToSchema)]
#[serde(rename_all = "snake_case")]
#[schema(as = SamplingMethod)]
/// How the soil samples are drawn: `latin_hypercube` (default) or `monte_carlo`.
pub enum MethodDto {
    /// Latin hypercube (default).
    #[default]
    LatinHypercube,
    /// Independent draws.
    MonteCarlo,
}

#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, utoipa::ToSchema)]
#[serde(deny_unknown_fields)]
#[schema(as = SoilParameterDistribution)]
/// One soil parameter's distribution, in the parameter's wire units: uniform on [`min`, `max`],
/// or normal (`mean`, `sd`) truncated to the parameter's valid range and to `min`/`max` when
/// given.
pub struct DistDto {
    /// Lower bound.
    #[serde(default)]
    pub min: Option<f64>,
    /// Upper bound.
    #[serde(default)]
    pub max: Option<f64>,
    /// Mean of a normal distribution.
    #[serde(default)]
    pub mean: Option<f64>,
    /// Standard deviation of a normal distribution.
    #[serde(default)]
    pub sd: Option<f64>,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, utoipa::ToSchema)]
#[serde(deny_unknown_fields)]
#[schema(as = SoilUncertainty)]
/// Uncertain soil: each cell is solved at the mean soil and at `samples` draws; the answer adds
/// `probability_feasible`, its interval and the status counts.
pub struct UncertaintyDto {
    /// Sampling method.
    #[serde(default)]
    pub method: MethodDto,
    /// Samples per cell, 1 to 1000.
    #[schema(minimum = 1, maximum = 1000)]
    #[serde(deserialize_with = "crate::wire::terrain::integral")]
    pub samples: usize,
    /// Seed of the pseudo-random draws (the same seed gives the same answer).
    #[serde(default)]
    pub seed: u64,
    /// Distributions by soil field name (`n`, `kc`, `kphi`, `cohesion_pa`,
    /// `friction_angle_deg`, `shear_modulus_m`, `unit_weight_n_per_m3`,
    /// `shoe_friction_angle_deg`, `track_friction_coefficient`).
    pub parameters: BTreeMap<String, DistDto>,
}

/// Parses `soil_uncertainty` (degrees for `*_deg` parameters). Normal distributions are
/// truncated to the parameter's valid range unless `min`/`max` narrow it.
pub fn parse_uncertainty(
    dto: UncertaintyDto,
    cells: usize,
    max_cells: usize,
) -> Result<SoilUncertainty, ServiceError> {
    if !(1..=MAX_SAMPLES).contains(&dto.samples) {
        return Err(ServiceError::field(
            "soil_uncertainty.samples",
            format!("must be in [1, {MAX_SAMPLES}]"),
        ));
    }
    if cells.saturating_mul(dto.samples + 1) > max_cells {
        return Err(ServiceError::field(
            "soil_uncertainty.samples",
            format!("cells × (samples + 1) must not exceed {max_cells} (here {cells} cells)"),
        ));
    }
    if dto.parameters.is_empty() {
        return Err(ServiceError::field(
            "soil_uncertainty.parameters",
            "must name at least one soil parameter",
        ));
    }
    let names: Vec<&str> = SOIL_PARAMETERS.iter().map(|(_, n)| *n).collect();
    let mut parameters = Vec::new();
    for (name, d) in &dto.parameters {
        let field = format!("soil_uncertainty.parameters.{name}");
        let Some((p, _)) = SOIL_PARAMETERS.iter().find(|(_, n)| n == name) else {
            return Err(ServiceError::field(
                field,
                format!("unknown soil parameter; known: {}", names.join(", ")),
            ));
        };
        let conv = |x: f64| {
            if name.ends_with("_deg") {
                x.to_radians()
            } else {
                x
            }
        };
        let (lo, hi) = p.valid_range();
        let dist = match (d.mean, d.sd, d.min, d.max) {
            (None, None, Some(a), Some(b)) => Distribution::Uniform {
                min: conv(a),
                max: conv(b),
            },
            (Some(m), Some(s), a, b) => Distribution::Normal {
                mean: conv(m),
                sd: conv(s),
                min: a.map_or(lo, conv),
                max: b.map_or(hi, conv),
            },
            _ => {
                return Err(ServiceError::field(
                    field,
                    "give either min and max (uniform), or mean and sd (normal, optionally truncated by min and max)",
                ));
            }
        };
        parameters.push((*p, dist));
    }
    let u = SoilUncertainty {
        parameters,
        samples: dto.samples,
        seed: dto.seed,
        method: match dto.method {
            MethodDto::LatinHypercube => Sampling::LatinHypercube,
            MethodDto::MonteCarlo => Sampling::MonteCarlo,
        },
    };
    u.validate()?;
    Ok(u)
}

#[cfg(test)]
mod tests {
    use super::*;
    use serde_json::{Value, json};

    fn parse(v: Value, cells: usize, max: usize) -> Result<SoilUncertainty, ServiceError> {
        parse_uncertainty(crate::wire::request::typed(v)?, cells, max)
    }

    #[test]
    fn uncertainty_is_validated_with_field_paths() {
        let u = |p: Value| json!({ "samples": 10, "seed": 1, "parameters": p });
        let bad = [
            (
                json!({ "friction": { "min": 1, "max": 2 } }),
                "soil_uncertainty.parameters.friction",
            ),
            (
                json!({ "friction_angle_deg": { "min": 20, "max": 70 } }),
                "soil_uncertainty.parameters.friction_angle_deg",
            ),
            (
                json!({ "friction_angle_deg": { "min": 20 } }),
                "soil_uncertainty.parameters.friction_angle_deg",
            ),
            (
                json!({ "track_friction_coefficient": { "mean": 0.5, "sd": -1 } }),
                "soil_uncertainty.parameters.track_friction_coefficient",
            ),
        ];
        for (p, field) in bad {
            let e = parse(u(p), 1, 1000).expect_err("invalid");
            assert_eq!(e.violations[0].field, field);
        }
        let e = parse(json!({ "samples": 0, "parameters": {} }), 1, 1000).expect_err("0");
        assert_eq!(e.violations[0].field, "soil_uncertainty.samples");
        let e = parse(
            json!({ "samples": 100, "parameters": { "n": { "min": 1, "max": 1.2 } } }),
            20,
            1000,
        )
        .expect_err("too many solves");
        assert_eq!(e.violations[0].field, "soil_uncertainty.samples");
        let ok = parse(
            json!({ "samples": 8, "method": "monte_carlo", "parameters": { "friction_angle_deg": { "mean": 28, "sd": 2 } } }),
            1,
            1000,
        )
        .expect("valid");
        assert_eq!(ok.method, Sampling::MonteCarlo);
        let Distribution::Normal { mean, max, .. } = ok.parameters[0].1 else {
            panic!("normal")
        };
        assert!((mean - 28f64.to_radians()).abs() < 1e-15);
        assert!((max - 50f64.to_radians()).abs() < 1e-15);
    }
}
