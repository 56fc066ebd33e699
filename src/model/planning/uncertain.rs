//! Uncertain soil: soil parameters given as ranges or (truncated) normal
//! distributions; the probability that a cell is feasible, by Monte Carlo or Latin hypercube
//! sampling with a seeded generator, plus the verdict at the mean soil.
//!
//! Every sample is drawn by inverse-transform sampling (`x = F⁻¹(u)`), so both methods share one
//! path and differ only in how the uniforms `u` are drawn: independently (Monte Carlo) or one per
//! stratum `[(k)/n, (k+1)/n)` in a random permutation per parameter (Latin hypercube). The same
//! soil samples serve every cell (common random numbers), so neighbouring cells are compared on
//! the same soils. The generator is ChaCha8 seeded from the request: the answer is the same on
//! every machine for a given seed.

use rand::seq::SliceRandom;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use statrs::distribution::{ContinuousCDF, Normal};

use crate::model::error::{ModelError, Violation};
use crate::model::inputs::{Problem, Soil};
use crate::model::output::Status;
use crate::model::planning::traverse::{Verdict, verdicts};
use crate::model::solver::solve::SolveOptions;

/// A soil parameter that may be uncertain, with its wire name.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum SoilParameter {
    /// Bekker `n`.
    N,
    /// Bekker `k_c`, N/m^(n+1).
    Kc,
    /// Bekker `k_φ`, N/m^(n+2).
    Kphi,
    /// Cohesion `c`, Pa.
    Cohesion,
    /// Internal friction angle `φ`, rad.
    FrictionAngle,
    /// Shear deformation modulus `K`, m.
    ShearModulus,
    /// Unit weight `γ_s`, N/m³.
    UnitWeight,
    /// Shoe–soil friction angle `φ_w`, rad.
    ShoeFrictionAngle,
    /// Track–soil friction coefficient `μ1`.
    TrackFriction,
}

/// Every uncertain parameter with its docs/api.md name (under `terrain.soil`).
pub const SOIL_PARAMETERS: [(SoilParameter, &str); 9] = [
    (SoilParameter::N, "n"),
    (SoilParameter::Kc, "kc"),
    (SoilParameter::Kphi, "kphi"),
    (SoilParameter::Cohesion, "cohesion_pa"),
    (SoilParameter::FrictionAngle, "friction_angle_deg"),
    (SoilParameter::ShearModulus, "shear_modulus_m"),
    (SoilParameter::UnitWeight, "unit_weight_n_per_m3"),
    (SoilParameter::ShoeFrictionAngle, "shoe_friction_angle_deg"),
    (SoilParameter::TrackFriction, "track_friction_coefficient"),
];

impl SoilParameter {
    /// The valid range of model §1.3 (SI; the same bounds as [`Problem::validate`]).
    pub fn valid_range(self) -> (f64, f64) {
        let d = f64::to_radians;
        match self {
            SoilParameter::N => (0.1, 2.0),
            SoilParameter::Kc => (0.0, 1e9),
            SoilParameter::Kphi => (f64::MIN_POSITIVE, 1e12),
            SoilParameter::Cohesion => (0.0, 1e6),
            SoilParameter::FrictionAngle => (0.0, d(50.0)),
            SoilParameter::ShearModulus => (0.001, 0.1),
            SoilParameter::UnitWeight => (1e3, 25e3),
            // Further limited per sample by φ (see `apply`).
            SoilParameter::ShoeFrictionAngle => (0.0, d(50.0)),
            SoilParameter::TrackFriction => (0.05, 1.2),
        }
    }

    /// Sets this parameter of `soil`.
    pub fn set(self, soil: &mut Soil, x: f64) {
        match self {
            SoilParameter::N => soil.n = x,
            SoilParameter::Kc => soil.kc = x,
            SoilParameter::Kphi => soil.kphi = x,
            SoilParameter::Cohesion => soil.cohesion = x,
            SoilParameter::FrictionAngle => soil.friction_angle = x,
            SoilParameter::ShearModulus => soil.shear_modulus = x,
            SoilParameter::UnitWeight => soil.unit_weight = x,
            SoilParameter::ShoeFrictionAngle => soil.shoe_friction_angle = x,
            SoilParameter::TrackFriction => soil.track_friction = x,
        }
    }
}

/// The distribution of one parameter (SI).
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Distribution {
    /// Uniform on `[min, max]` (`min == max` is a fixed value).
    Uniform {
        /// Lower end.
        min: f64,
        /// Upper end.
        max: f64,
    },
    /// Normal `N(mean, sd²)` truncated to `[min, max]` (by default the valid range);
    /// `sd == 0` is a fixed value.
    Normal {
        /// Mean.
        mean: f64,
        /// Standard deviation (≥ 0).
        sd: f64,
        /// Truncation below.
        min: f64,
        /// Truncation above.
        max: f64,
    },
}

impl Distribution {
    /// The central value used for "the verdict at the mean": the midpoint of a range, the mean
    /// of a normal (its parameter, not the truncated mean).
    pub fn centre(&self) -> f64 {
        match *self {
            Distribution::Uniform { min, max } => 0.5 * (min + max),
            Distribution::Normal { mean, .. } => mean,
        }
    }

    /// The quantile `F⁻¹(u)`, `u ∈ [0, 1)`.
    pub fn quantile(&self, u: f64) -> f64 {
        match *self {
            Distribution::Uniform { min, max } => min + u * (max - min),
            Distribution::Normal { mean, sd, min, max } => {
                let Ok(n) = Normal::new(mean, sd) else {
                    return mean.clamp(min, max); // sd == 0: a fixed value
                };
                let (a, b) = (n.cdf(min), n.cdf(max));
                n.inverse_cdf(a + u * (b - a)).clamp(min, max)
            }
        }
    }
}

/// How the uniforms are drawn.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Sampling {
    /// Independent uniforms.
    MonteCarlo,
    /// One uniform per stratum, strata permuted independently per parameter.
    LatinHypercube,
}

/// Uncertain soil: which parameters, how they are distributed, how many samples and the seed.
#[derive(Debug, Clone, PartialEq)]
pub struct SoilUncertainty {
    /// Uncertain parameters (the others keep the base soil's values).
    pub parameters: Vec<(SoilParameter, Distribution)>,
    /// Number of samples (≥ 1).
    pub samples: usize,
    /// Seed of the generator.
    pub seed: u64,
    /// Sampling method.
    pub method: Sampling,
}

/// Solves a cell costs under `uncertainty`: one at the mean soil, and one per sample.
pub fn solves_per_cell(uncertainty: Option<&SoilUncertainty>) -> usize {
    uncertainty.map_or(1, |u| u.samples + 1)
}

/// Sets `(parameter, value)` pairs on `base`; the shoe friction angle is then limited to
/// `min(φ, 90° − φ)` (model §1.3: `φ_w ≤ φ`, `φ + φ_w < 90°`), since a sampled pair may cross.
fn apply(base: &Soil, values: impl IntoIterator<Item = (SoilParameter, f64)>) -> Soil {
    let mut s = *base;
    for (p, x) in values {
        p.set(&mut s, x);
    }
    let cap = s
        .friction_angle
        .min(0.5 * std::f64::consts::PI - s.friction_angle - 1e-9);
    s.shoe_friction_angle = s.shoe_friction_angle.min(cap).max(0.0);
    s
}

impl SoilUncertainty {
    /// Checks the distributions against the valid ranges; errors name
    /// `soil_uncertainty.parameters.<name>`.
    pub fn validate(&self) -> Result<(), ModelError> {
        let mut out = Vec::new();
        for (p, d) in &self.parameters {
            let name = SOIL_PARAMETERS
                .iter()
                .find(|(q, _)| q == p)
                .map_or("?", |(_, n)| n);
            let field = format!("soil_uncertainty.parameters.{name}");
            let (lo, hi) = p.valid_range();
            let (a, b, ok) = match *d {
                Distribution::Uniform { min, max } => (min, max, true),
                Distribution::Normal { mean, sd, min, max } => (
                    min,
                    max,
                    sd.is_finite() && sd >= 0.0 && mean.is_finite() && mean >= lo && mean <= hi,
                ),
            };
            if !(ok && a >= lo && b <= hi && a <= b) {
                out.push(Violation::new(
                    field,
                    format!(
                        "must lie within the parameter's valid range [{}, {}] with min <= max (and sd >= 0)",
                        show(*p, lo),
                        show(*p, hi)
                    ),
                ));
            }
        }
        if out.is_empty() {
            Ok(())
        } else {
            Err(ModelError::InvalidInput(out))
        }
    }

    /// The soil at the centre of every distribution.
    pub fn mean_soil(&self, base: &Soil) -> Soil {
        apply(base, self.parameters.iter().map(|(p, d)| (*p, d.centre())))
    }

    /// The sampled soils, in order; the same for a given seed on every machine.
    pub fn soils(&self, base: &Soil) -> Vec<Soil> {
        let n = self.samples.max(1);
        let mut rng = ChaCha8Rng::seed_from_u64(self.seed);
        // One column of uniforms per parameter.
        let columns: Vec<Vec<f64>> = self
            .parameters
            .iter()
            .map(|_| match self.method {
                Sampling::MonteCarlo => (0..n).map(|_| rng.random::<f64>()).collect(),
                Sampling::LatinHypercube => {
                    let mut strata: Vec<usize> = (0..n).collect();
                    strata.shuffle(&mut rng);
                    strata
                        .into_iter()
                        .map(|k| (k as f64 + rng.random::<f64>()) / n as f64)
                        .collect()
                }
            })
            .collect();
        (0..n)
            .map(|i| {
                apply(
                    base,
                    self.parameters
                        .iter()
                        .zip(&columns)
                        .map(|((p, d), col)| (*p, d.quantile(col[i]))),
                )
            })
            .collect()
    }
}

/// A degree-valued parameter's bound, shown in degrees as on the wire.
fn show(p: SoilParameter, x: f64) -> f64 {
    match p {
        SoilParameter::FrictionAngle | SoilParameter::ShoeFrictionAngle => {
            (x.to_degrees() * 1e6).round() / 1e6
        }
        _ => x,
    }
}

/// The probabilistic answer for one cell.
#[derive(Debug, Clone, PartialEq)]
pub struct CellProbability {
    /// The verdict at the mean soil.
    pub at_mean: Verdict,
    /// Fraction of the samples on which the turn is feasible.
    pub probability: f64,
    /// 95 % Wilson score interval of that fraction (sampling error only).
    pub interval: [f64; 2],
    /// Samples per status (statuses that occurred, in model §5.6 order).
    pub statuses: Vec<(Status, usize)>,
    /// Samples solved.
    pub samples: usize,
}

/// The 95 % Wilson score interval for `k` successes in `n` trials.
pub fn wilson(k: usize, n: usize) -> [f64; 2] {
    if n == 0 {
        return [0.0, 1.0];
    }
    let z = 1.959_963_984_540_054_f64;
    let (n, p) = (n as f64, k as f64 / n as f64);
    let d = 1.0 + z * z / n;
    let c = (p + z * z / (2.0 * n)) / d;
    let h = z * (p * (1.0 - p) / n + z * z / (4.0 * n * n)).sqrt() / d;
    // Exact at the ends (the formula gives 0 and 1 there up to rounding).
    let lo = if k == 0 { 0.0 } else { (c - h).max(0.0) };
    let hi = if k as f64 == n { 1.0 } else { (c + h).min(1.0) };
    [lo, hi]
}

const STATUS_ORDER: [Status; 7] = [
    Status::Ok,
    Status::TipLateral,
    Status::TipPitch,
    Status::SteerAngleLimit,
    Status::Slide,
    Status::SteerPressure,
    Status::NoConvergence,
];

/// Probability of feasibility of each cell (the cells' own soil is the base the uncertainty
/// applies to). Solves `cells × (samples + 1)` problems, in parallel when `parallel`.
pub fn probabilities(
    cells: &[Problem],
    u: &SoilUncertainty,
    opts: &SolveOptions,
    parallel: bool,
) -> Result<Vec<CellProbability>, ModelError> {
    u.validate()?;
    let n = u.samples.max(1);
    // Sample-major: the cells of one soil are neighbours (warm-start rescue needs equal soils).
    let mut problems = Vec::with_capacity(cells.len() * (n + 1));
    // The samples of each distinct base soil, drawn once (a request's cells share one soil).
    let mut sets: Vec<(Soil, Soil, Vec<Soil>)> = Vec::new();
    let mut set_of = Vec::with_capacity(cells.len());
    for c in cells {
        let base = c.terrain.soil;
        let k = match sets.iter().position(|(b, _, _)| *b == base) {
            Some(k) => k,
            None => {
                sets.push((base, u.mean_soil(&base), u.soils(&base)));
                sets.len() - 1
            }
        };
        set_of.push(k);
    }
    for (c, &k) in cells.iter().zip(&set_of) {
        let mut p = *c;
        p.terrain.soil = sets[k].1;
        problems.push(p);
    }
    for s in 0..n {
        for (c, &k) in cells.iter().zip(&set_of) {
            let mut p = *c;
            p.terrain.soil = sets[k].2[s];
            problems.push(p);
        }
    }
    let answers = verdicts(&problems, opts, parallel);
    let m = cells.len();
    let mut out = Vec::with_capacity(m);
    for i in 0..m {
        let at_mean = answers[i].clone()?;
        let mut counts = [0usize; 7];
        for s in 0..n {
            let v = answers[m * (1 + s) + i].as_ref().map_err(|e| e.clone())?;
            let k = STATUS_ORDER
                .iter()
                .position(|st| *st == v.status)
                .expect("every status is listed");
            counts[k] += 1;
        }
        out.push(CellProbability {
            at_mean,
            probability: counts[0] as f64 / n as f64,
            interval: wilson(counts[0], n),
            statuses: STATUS_ORDER
                .iter()
                .zip(counts)
                .filter(|(_, c)| *c > 0)
                .map(|(s, c)| (*s, c))
                .collect(),
            samples: n,
        });
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::presets;

    fn uncertainty(method: Sampling, samples: usize) -> SoilUncertainty {
        SoilUncertainty {
            parameters: vec![
                (
                    SoilParameter::FrictionAngle,
                    Distribution::Normal {
                        mean: 28f64.to_radians(),
                        sd: 3f64.to_radians(),
                        min: 0.0,
                        max: 50f64.to_radians(),
                    },
                ),
                (
                    SoilParameter::TrackFriction,
                    Distribution::Uniform { min: 0.4, max: 0.6 },
                ),
            ],
            samples,
            seed: 7,
            method,
        }
    }

    #[test]
    fn same_seed_same_soils_other_seed_other_soils() {
        let base = presets::soil("dry_sand").expect("preset");
        let u = uncertainty(Sampling::MonteCarlo, 16);
        assert_eq!(u.soils(&base), u.soils(&base));
        let v = SoilUncertainty {
            seed: 8,
            ..u.clone()
        };
        assert_ne!(u.soils(&base), v.soils(&base));
    }

    #[test]
    fn latin_hypercube_puts_one_sample_in_each_stratum() {
        let base = presets::soil("dry_sand").expect("preset");
        let n = 20;
        let u = uncertainty(Sampling::LatinHypercube, n);
        let mut strata: Vec<usize> = u
            .soils(&base)
            .iter()
            .map(|s| ((s.track_friction - 0.4) / 0.2 * n as f64).floor() as usize)
            .collect();
        strata.sort();
        assert_eq!(strata, (0..n).collect::<Vec<_>>());
    }

    #[test]
    fn samples_respect_the_truncation_and_the_shoe_angle_rule() {
        let base = presets::soil("dry_sand").expect("preset");
        let mut u = uncertainty(Sampling::MonteCarlo, 400);
        u.parameters[0].1 = Distribution::Normal {
            mean: 10f64.to_radians(),
            sd: 20f64.to_radians(),
            min: 0.0,
            max: 50f64.to_radians(),
        };
        for s in u.soils(&base) {
            assert!(s.friction_angle >= 0.0 && s.friction_angle <= 50f64.to_radians());
            assert!(s.shoe_friction_angle <= s.friction_angle);
        }
    }

    #[test]
    fn truncated_normal_quantiles_are_monotone_and_centred() {
        let d = Distribution::Normal {
            mean: 1.0,
            sd: 0.5,
            min: f64::NEG_INFINITY,
            max: f64::INFINITY,
        };
        assert!((d.quantile(0.5) - 1.0).abs() < 1e-9);
        assert!((d.quantile(0.841_344_746) - 1.5).abs() < 1e-6);
        let fixed = Distribution::Normal {
            mean: 1.0,
            sd: 0.0,
            min: 0.0,
            max: 2.0,
        };
        assert_eq!(fixed.quantile(0.9), 1.0);
    }

    #[test]
    fn wilson_interval_contains_the_estimate() {
        let [lo, hi] = wilson(30, 100);
        assert!(lo < 0.3 && 0.3 < hi && lo > 0.2 && hi < 0.4);
        assert_eq!(wilson(0, 50)[0], 0.0);
        assert_eq!(wilson(50, 50)[1], 1.0);
    }
}
