//! The terrain use cases: a DEM map (terrain §4) solved lattice point by lattice point
//! through the equilibrium cache that `/v1/solve` fills, so a cell's answer is the single
//! solve's, bit for bit, and a second map of the same region solves nothing; and route checks
//! (§5), whose samples are solved as chains along the route.

use std::sync::Arc;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::time::{Duration, Instant};

use futures::StreamExt;

use super::{CacheStatus, Service, cache_key, with_deadline};
use crate::model::planning::chain;
use crate::model::planning::traverse::{ColdSolve, Verdict};
use crate::model::{self, MAX_SLOPE};
use crate::terrain::map::{self, PointAnswer};
use crate::wire::ServiceError;
use crate::wire::terrain_map::{MapAnswer, MapFormat, MapRequest, MapStats};
use crate::wire::terrain_route::{AnsweredSample, RouteRequest};

/// Lattice points solved per job on the pool (a job checks its cancellation between solves).
const MAP_CHUNK: usize = 64;

/// How far a map got (terrain §8): its lattice points answered (from the caches, or solved
/// and cached) of all of them, counted as the answers arrive.
#[derive(Debug, Default)]
pub struct MapProgress {
    done: AtomicUsize,
    total: AtomicUsize,
}

impl MapProgress {
    /// `n` more lattice points answered.
    fn add(&self, n: usize) {
        self.done.fetch_add(n, Ordering::Relaxed);
    }

    /// Answered and all lattice points so far.
    pub fn get(&self) -> (usize, usize) {
        (
            self.done.load(Ordering::Relaxed),
            self.total.load(Ordering::Relaxed),
        )
    }

    /// A deadline's error with how far the map got: the answered points stay cached, so the
    /// same request again resumes from them. Other errors pass unchanged.
    fn on_deadline(&self, mut e: ServiceError) -> ServiceError {
        let (done, total) = self.get();
        if e.kind != crate::wire::ErrorKind::DeadlineExceeded || total == 0 {
            return e;
        }
        e.message = format!(
            "{}: {done} of {total} lattice points answered; they stay cached, so the same \
             request again resumes from there",
            e.message
        );
        e.progress = Some(crate::wire::ProgressDto {
            done: done as u64,
            total: total as u64,
        });
        e
    }
}

/// Weight of one entry of the verdict cache: digest, verdict and moka's overhead, bytes.
pub const VERDICT_WEIGHT: u32 = std::mem::size_of::<Verdict>() as u32 + 64;

/// The verdict cache's key of a problem: a 128-bit digest of its [`cache_key`], computed
/// without formatting every problem. The problems of one map or route differ only in slope,
/// heading, steer and turn, so the rest (vehicle, soil, model, speed, acceleration) is
/// formatted once per run of equal "templates" and the four are added as their bits: a
/// function of the canonical problem either way.
struct VerdictKeys {
    template: Option<(model::Problem, [u8; 16])>,
}

impl VerdictKeys {
    fn new() -> VerdictKeys {
        VerdictKeys { template: None }
    }

    fn of(&mut self, p: &model::Problem) -> u128 {
        let mut t = *p;
        t.terrain.slope = 0.0;
        t.operating_point.heading = 0.0;
        t.operating_point.steer = model::Steer::Curvature(0.0);
        t.operating_point.turn = model::Turn::Left;
        let base = match &self.template {
            Some((q, d)) if *q == t => *d,
            _ => {
                let d = xxhash_rust::xxh3::xxh3_128(&cache_key(&t).bytes()).to_le_bytes();
                self.template = Some((t, d));
                d
            }
        };
        let op = &p.operating_point;
        let (tag, value) = match op.steer {
            model::Steer::Articulation(b) => (0u8, b),
            model::Steer::Radius(r) => (1, r),
            model::Steer::Curvature(k) => (2, k),
        };
        let mut bytes = [0u8; 16 + 8 + 8 + 1 + 8 + 1];
        bytes[..16].copy_from_slice(&base);
        bytes[16..24].copy_from_slice(&p.terrain.slope.to_bits().to_le_bytes());
        // −0 and +0 are one heading (as in `cache_key`).
        bytes[24..32].copy_from_slice(&(op.heading + 0.0).to_bits().to_le_bytes());
        bytes[32] = tag;
        bytes[33..41].copy_from_slice(&value.to_bits().to_le_bytes());
        bytes[41] = u8::from(op.turn == model::Turn::Right);
        xxhash_rust::xxh3::xxh3_128(&bytes)
    }
}

/// A map's status and cost of one point from its verdict, as [`PointAnswer::of`] gives them
/// from the solve.
fn point_answer(
    p: &model::Problem,
    v: &Verdict,
    kind: crate::terrain::map::CostKind,
) -> PointAnswer {
    PointAnswer {
        status: v.status,
        cost: map::cost_from(
            p,
            v.feasible,
            v.total_tractive_force,
            v.steering_pressure,
            v.drive_power,
            kind,
        ),
    }
}

/// Verdicts of many problems through the caches (see [`Service::verdicts_cached`]).
pub struct CachedVerdicts {
    /// One per problem, in order.
    pub verdicts: Vec<Arc<Verdict>>,
    /// Answered from a cache.
    pub hits: usize,
    /// Solved now.
    pub solved: usize,
}

impl Service {
    /// The verdict of every problem's cold solve (exactly `/v1/solve`'s answer): from the
    /// verdict cache, else from the equilibrium cache, else solved by
    /// [`Service::cold_solves_cached`]; kept in the verdict cache for the next map or route.
    pub async fn verdicts_cached(
        &self,
        problems: &[model::Problem],
        progress: &MapProgress,
    ) -> Result<CachedVerdicts, ServiceError> {
        let mut out: Vec<Option<Arc<Verdict>>> = vec![None; problems.len()];
        let mut rest = Vec::new();
        let mut hits = 0;
        let mut keys = VerdictKeys::new();
        for (i, p) in problems.iter().enumerate() {
            let key = keys.of(p);
            match self.verdicts.get(&key).await {
                Some(v) => {
                    out[i] = Some(v);
                    hits += 1;
                    crate::metrics::cache(CacheStatus::Hit);
                }
                None => rest.push((i, key)),
            }
        }
        progress.add(hits);
        let asked: Vec<model::Problem> = rest.iter().map(|(i, _)| problems[*i]).collect();
        let solved = self.cold_solves_cached(&asked, progress).await?;
        for ((i, key), c) in rest.iter().zip(&solved.answers) {
            let v = Arc::new(Verdict::of(&problems[*i], &c.solution));
            self.verdicts.insert(*key, v.clone()).await;
            out[*i] = Some(v);
        }
        Ok(CachedVerdicts {
            verdicts: out.into_iter().flatten().collect(),
            hits: hits + solved.hits,
            solved: solved.solved,
        })
    }
}

impl Service {
    /// The verdicts of a route's samples (terrain §5), solved as chains of
    /// [`chain::CHAIN`] samples ([`chain::solve_chunk`]: each chunk's first sample cold, each
    /// next one from its predecessor's state). Chained answers are not cold solves, so they stay
    /// out of the equilibrium cache and under keys of their own in the verdict cache: the
    /// digest of the whole route (every sample's problem, in order), the chunk and the sample.
    /// So a route's answer depends on the route alone, never on what was asked before, and the
    /// same route asked again solves nothing. A chunk with an evicted sample is solved again
    /// whole (its answers are the same ones).
    pub async fn route_verdicts(
        &self,
        problems: &[model::Problem],
    ) -> Result<CachedVerdicts, ServiceError> {
        let mut keys = VerdictKeys::new();
        let mut route = Vec::with_capacity(16 * problems.len() + 16);
        route.extend_from_slice(b"chain/v1");
        route.extend_from_slice(&(chain::CHAIN as u64).to_le_bytes());
        for p in problems {
            route.extend_from_slice(&keys.of(p).to_le_bytes());
        }
        let route = xxhash_rust::xxh3::xxh3_128(&route).to_le_bytes();
        let key_of = |i: usize| {
            let mut b = [0u8; 24];
            b[..16].copy_from_slice(&route);
            b[16..].copy_from_slice(&(i as u64).to_le_bytes());
            xxhash_rust::xxh3::xxh3_128(&b)
        };
        let mut out: Vec<Option<Arc<Verdict>>> = vec![None; problems.len()];
        let mut hits = 0;
        let mut missing = Vec::new();
        for start in (0..problems.len()).step_by(chain::CHAIN) {
            let end = (start + chain::CHAIN).min(problems.len());
            let mut found = Vec::with_capacity(end - start);
            for i in start..end {
                match self.verdicts.get(&key_of(i)).await {
                    Some(v) => found.push(v),
                    None => break,
                }
            }
            if found.len() == end - start {
                hits += found.len();
                for (i, v) in (start..end).zip(found) {
                    out[i] = Some(v);
                    crate::metrics::cache(CacheStatus::Hit);
                }
            } else {
                missing.push(start..end);
            }
        }
        let mut solved = 0;
        let jobs = missing.into_iter().map(|range| {
            let chunk: Vec<model::Problem> = problems[range.clone()].to_vec();
            async move {
                let sols = self
                    .run_blocking(move |opts| chain::solve_chunk(&chunk, opts))
                    .await?;
                Ok::<_, ServiceError>((range, sols))
            }
        });
        let results =
            futures::stream::iter(jobs).buffer_unordered(self.config.solver_threads().max(1));
        futures::pin_mut!(results);
        while let Some(r) = results.next().await {
            let (range, sols) = r?;
            if sols.len() != range.len() {
                // A chain stops early only when it was cancelled.
                return Err(ServiceError::from(model::ModelError::Cancelled));
            }
            for (i, sol) in range.zip(sols) {
                let sol = sol.map_err(ServiceError::from)?;
                crate::metrics::cache(CacheStatus::Miss);
                crate::metrics::solved(&sol);
                let v = Arc::new(Verdict::of(&problems[i], &sol));
                self.verdicts.insert(key_of(i), v.clone()).await;
                out[i] = Some(v);
                solved += 1;
            }
        }
        Ok(CachedVerdicts {
            verdicts: out
                .into_iter()
                .map(|v| v.expect("every sample answered"))
                .collect(),
            hits,
            solved,
        })
    }
}

/// Cold solves of many problems through the cache (see [`Service::cold_solves_cached`]).
pub struct CachedSolves {
    /// One per problem, in order.
    pub answers: Vec<Arc<ColdSolve>>,
    /// Answered from the cache.
    pub hits: usize,
    /// Solved now (and cached).
    pub solved: usize,
}

impl Service {
    /// The cold solve of every problem, each exactly `/v1/solve`'s: from the equilibrium cache
    /// where it is there, else solved in chunks of `MAP_CHUNK` on as many solver threads as
    /// there are (each job checks its cancellation between solves) and cached. Duplicates are
    /// solved once.
    pub async fn cold_solves_cached(
        &self,
        problems: &[model::Problem],
        progress: &MapProgress,
    ) -> Result<CachedSolves, ServiceError> {
        let keys: Vec<super::key::ProblemKey> = problems.iter().map(cache_key).collect();
        let mut answers: Vec<Option<Arc<ColdSolve>>> = vec![None; problems.len()];
        let mut first_of: std::collections::HashMap<
            &super::key::ProblemKey,
            usize,
            super::key::FastHash,
        > = Default::default();
        let mut missing = Vec::new();
        let mut duplicates = Vec::new();
        let mut hits = 0;
        for (i, k) in keys.iter().enumerate() {
            if let Some(&j) = first_of.get(k) {
                duplicates.push((i, j));
                continue;
            }
            first_of.insert(k, i);
            match self.cache.get(k).await {
                Some(c) => {
                    answers[i] = Some(c);
                    hits += 1;
                    crate::metrics::cache(CacheStatus::Hit);
                }
                None => missing.push(i),
            }
        }
        let solved = missing.len();
        progress.add(hits);
        {
            let groups: Vec<Vec<usize>> =
                missing.chunks(MAP_CHUNK).map(<[usize]>::to_vec).collect();
            let jobs = groups.into_iter().map(|idx: Vec<usize>| {
                let chunk: Vec<model::Problem> = idx.iter().map(|&i| problems[i]).collect();
                async move {
                    let out = self
                        .run_blocking(move |opts| {
                            chunk
                                .iter()
                                .map(|p| model::solve_with(p, opts, None).map(Arc::new))
                                .collect::<Vec<Result<Arc<ColdSolve>, _>>>()
                        })
                        .await?;
                    Ok::<_, ServiceError>((idx, out))
                }
            });
            let results =
                futures::stream::iter(jobs).buffer_unordered(self.config.solver_threads().max(1));
            futures::pin_mut!(results);
            while let Some(r) = results.next().await {
                let (idx, out) = r?;
                let n = idx.len();
                for (&i, c) in idx.iter().zip(out) {
                    let c = c.map_err(ServiceError::from)?;
                    crate::metrics::cache(CacheStatus::Miss);
                    crate::metrics::solved(&c.solution);
                    self.cache.insert(keys[i], c.clone()).await;
                    answers[i] = Some(c);
                }
                // Counted once cached: what a retry will find.
                progress.add(n);
            }
        }
        progress.add(duplicates.len());
        for (i, j) in duplicates {
            answers[i] = answers[j].clone();
        }
        Ok(CachedSolves {
            answers: answers
                .into_iter()
                .map(|a| a.expect("every problem answered"))
                .collect(),
            hits,
            solved,
        })
    }

    /// A whole map within `deadline` (terrain §4).
    pub async fn terrain_map(
        &self,
        req: MapRequest,
        deadline: Duration,
    ) -> Result<MapAnswer, ServiceError> {
        let progress = MapProgress::default();
        with_deadline(deadline, self.terrain_map_unbounded(req, &progress))
            .await
            .map_err(|e| progress.on_deadline(e))
    }

    /// [`Service::terrain_map`] and its answer encoded as `format`, the encoding on the solver
    /// pool: a large map's encoding is CPU work in proportion to its
    /// cells, like the map itself. A JSON answer is checked to fit before anything is solved.
    pub async fn terrain_map_encoded(
        &self,
        req: MapRequest,
        format: MapFormat,
        deadline: Duration,
    ) -> Result<(MapAnswer, Vec<u8>), ServiceError> {
        if format == MapFormat::Json {
            crate::wire::terrain_map::json_answer_fits(&req)?;
        }
        let answer = self.terrain_map(req, deadline).await?;
        self.run_blocking(move |_| format.encode(&answer).map(|b| (answer, b)))
            .await?
    }

    async fn terrain_map_unbounded(
        &self,
        req: MapRequest,
        progress: &MapProgress,
    ) -> Result<MapAnswer, ServiceError> {
        let t0 = Instant::now();
        let (plan, req) = self
            .run_blocking(move |_| {
                let plan = map::plan(
                    &req.grid,
                    req.soils.as_ref(),
                    &req.base,
                    &req.azimuths(),
                    req.lattice,
                );
                (plan, req)
            })
            .await?;
        let n = plan.problems.len();
        let in_range: Vec<usize> = (0..n)
            .filter(|&i| plan.problems[i].terrain.slope < MAX_SLOPE)
            .collect();
        let asked: Vec<model::Problem> = in_range.iter().map(|&i| plan.problems[i]).collect();
        progress.total.store(n, Ordering::Relaxed);
        progress.add(n - in_range.len());
        let got = self.verdicts_cached(&asked, progress).await?;
        let mut answers = vec![Some(PointAnswer::BEYOND_SLOPE_RANGE); n];
        for (&i, v) in in_range.iter().zip(&got.verdicts) {
            answers[i] = Some(point_answer(&plan.problems[i], v, req.cost));
        }
        let beyond = n - in_range.len();
        let (hits, solved) = (got.hits, got.solved);
        let answers: Vec<PointAnswer> = answers.into_iter().flatten().collect();
        // 16 M (cell, direction) pairs for a million-cell map: off the runtime's threads.
        let (summary, plan, answers) = self
            .run_blocking(move |_| {
                let summary = map::summary(&plan, &map::layers(&plan, &answers));
                (summary, plan, answers)
            })
            .await?;
        let stats = MapStats {
            cells: req.grid.rows * req.grid.cols,
            lattice_points: n,
            solved,
            cache_hits: hits,
            beyond_slope_range: beyond,
            ms: t0.elapsed().as_secs_f64() * 1e3,
        };
        Ok(MapAnswer {
            request: req,
            plan,
            answers,
            summary,
            stats,
        })
    }
}

impl Service {
    /// A route check within `deadline` (terrain §5): one curvature-mode solve per sample,
    /// chained along the route ([`Service::route_verdicts`]; the same route asked again solves
    /// nothing).
    /// A route check that `parse` builds (given this server's most samples), answered as
    /// `encode` makes of its GeoJSON: parsing, planning and encoding all on the solver pool
    /// and within `deadline` (a route of a million vertices is CPU work too).
    pub async fn route_answer<T: Send + 'static>(
        &self,
        parse: impl FnOnce(usize) -> Result<RouteRequest, ServiceError> + Send + 'static,
        deadline: Duration,
        encode: impl FnOnce(&serde_json::Value) -> Result<T, ServiceError> + Send + 'static,
    ) -> Result<T, ServiceError> {
        let max = self.config.max_batch_cells;
        with_deadline(deadline, async {
            let req = self.run_blocking(move |_| parse(max)).await??;
            let (req, samples) = self.route_check(req, deadline).await?;
            self.run_blocking(move |_| {
                encode(&crate::wire::terrain_route::route_geojson(&req, &samples))
            })
            .await?
        })
        .await
    }

    /// The samples of a parsed route check with their verdicts, within `deadline`.
    pub async fn route_check(
        &self,
        req: RouteRequest,
        deadline: Duration,
    ) -> Result<(RouteRequest, Vec<AnsweredSample>), ServiceError> {
        with_deadline(deadline, async move {
            let (samples, req) = self
                .run_blocking(move |_| {
                    let s = crate::terrain::route::samples(
                        &req.grid,
                        req.soils.as_ref(),
                        &req.coordinates,
                        req.spacing,
                        req.window,
                        &req.base,
                    );
                    (s, req)
                })
                .await?;
            let samples = samples.map_err(crate::wire::terrain_route::path_error)?;
            let asked: Vec<(usize, model::Problem)> = samples
                .iter()
                .enumerate()
                .filter_map(|(i, s)| s.problem.map(|p| (i, p)))
                .filter(|(_, p)| p.terrain.slope < MAX_SLOPE)
                .collect();
            let problems: Vec<model::Problem> = asked.iter().map(|(_, p)| *p).collect();
            let got = self.route_verdicts(&problems).await?;
            let mut out: Vec<AnsweredSample> = samples
                .into_iter()
                .map(|sample| AnsweredSample {
                    sample,
                    verdict: None,
                })
                .collect();
            for ((i, _), v) in asked.iter().zip(got.verdicts) {
                out[*i].verdict = Some(v);
            }
            Ok((req, out))
        })
        .await
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Samples of a wide bend, FJH (a route's problems).
    fn bend(n: usize) -> Vec<model::Problem> {
        (0..n)
            .map(|k| {
                let t = k as f64 / n as f64;
                let mut p = model::presets::reference_problem(9.0 + 3.0 * t, 30.0 + 40.0 * t, 0.0);
                p.model.shear_law = model::ShearLaw::Fjh;
                p.operating_point.steer = model::Steer::Curvature(0.002 + 0.004 * t);
                p
            })
            .collect()
    }

    /// A route asked again solves nothing and gets the same verdicts; its answer does not
    /// depend on what the caches held before (cold solves of its samples), and its chained
    /// answers never stand in for the cold ones that maps and `/v1/solve` get.
    #[tokio::test]
    async fn route_verdicts_depend_on_the_route_alone() {
        let problems = bend(chain::CHAIN + 20);
        let fresh = Service::new(crate::config::ServeConfig::default_for_tests());
        let first = fresh.route_verdicts(&problems).await.unwrap();
        assert_eq!((first.solved, first.hits), (problems.len(), 0));
        let again = fresh.route_verdicts(&problems).await.unwrap();
        assert_eq!((again.solved, again.hits), (0, problems.len()));
        for (a, b) in first.verdicts.iter().zip(&again.verdicts) {
            assert_eq!(**a, **b);
        }
        // Cold verdicts of the samples are not the route's entries: solved afresh, and a
        // service that had them first gives the route the same answer as a fresh one.
        let cold = fresh
            .verdicts_cached(&problems, &MapProgress::default())
            .await
            .unwrap();
        assert_eq!(cold.solved, problems.len());
        let other = Service::new(crate::config::ServeConfig::default_for_tests());
        other
            .verdicts_cached(&problems, &MapProgress::default())
            .await
            .unwrap();
        let after = other.route_verdicts(&problems).await.unwrap();
        assert_eq!(after.solved, problems.len());
        for (a, b) in first.verdicts.iter().zip(&after.verdicts) {
            assert_eq!(**a, **b);
        }
        // Each chunk's first sample is the cold solve itself.
        for start in (0..problems.len()).step_by(chain::CHAIN) {
            assert_eq!(*first.verdicts[start], *cold.verdicts[start]);
        }
        // A shorter route is another route: its own entries.
        let shorter = fresh.route_verdicts(&problems[1..]).await.unwrap();
        assert_eq!(shorter.solved, problems.len() - 1);
    }

    /// Equal problems get equal keys; any change of a problem's input changes it, also one
    /// that the template holds (so keys of different requests never meet by accident).
    #[test]
    fn verdict_keys_follow_the_problem() {
        let p = model::presets::reference_problem(10.0, 30.0, 20.0);
        let mut keys = VerdictKeys::new();
        let k = keys.of(&p);
        assert_eq!(VerdictKeys::new().of(&p), k);
        let mut q = p;
        q.operating_point.heading = -0.0 + p.operating_point.heading;
        assert_eq!(keys.of(&q), k);
        for change in [
            |q: &mut model::Problem| q.terrain.slope += 1e-12,
            |q: &mut model::Problem| q.operating_point.heading += 1e-12,
            |q: &mut model::Problem| q.operating_point.steer = model::Steer::Radius(20.0),
            |q: &mut model::Problem| q.operating_point.turn = model::Turn::Right,
            |q: &mut model::Problem| q.operating_point.speed += 0.1,
            |q: &mut model::Problem| q.vehicle.front.mass += 1.0,
            |q: &mut model::Problem| q.model.shear_law = model::ShearLaw::Fjh,
        ] {
            let mut q = p;
            change(&mut q);
            assert_ne!(keys.of(&q), k);
            assert_ne!(VerdictKeys::new().of(&q), k);
        }
        // Articulation 20° and radius 20 m are different questions.
        let mut a = p;
        a.operating_point.steer = model::Steer::Articulation(20.0);
        let mut b = p;
        b.operating_point.steer = model::Steer::Radius(20.0);
        assert_ne!(keys.of(&a), keys.of(&b));
    }
}
