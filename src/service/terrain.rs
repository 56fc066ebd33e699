//! The terrain use cases (terrain.md §4): a DEM map solved lattice point by lattice point
//! through the equilibrium cache that `/v1/solve` fills, so a cell's answer is the single
//! solve's, bit for bit, and a second map of the same region solves nothing.

use std::sync::Arc;
use std::time::{Duration, Instant};

use futures::StreamExt;

use super::{CacheStatus, Service, cache_key, with_deadline};
use crate::model::planning::traverse::ColdSolve;
use crate::model::{self, MAX_SLOPE};
use crate::terrain::map::{self, PointAnswer};
use crate::wire::WireError;
use crate::wire::terrain_map::{MapAnswer, MapRequest, MapStats};
use crate::wire::terrain_route::{AnsweredSample, RouteRequest};

/// Lattice points solved per job on the pool (a job checks its cancellation between solves).
const MAP_CHUNK: usize = 64;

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
    /// where it is there, else solved in chunks of [`MAP_CHUNK`] on as many solver threads as
    /// there are (each job checks its cancellation between solves) and cached. Duplicates are
    /// solved once.
    pub async fn cold_solves_cached(
        &self,
        problems: &[model::Problem],
    ) -> Result<CachedSolves, WireError> {
        let keys: Vec<String> = problems.iter().map(cache_key).collect();
        let mut answers: Vec<Option<Arc<ColdSolve>>> = vec![None; problems.len()];
        let mut first_of: std::collections::HashMap<&str, usize> = Default::default();
        let mut missing = Vec::new();
        let mut duplicates = Vec::new();
        let mut hits = 0;
        for (i, k) in keys.iter().enumerate() {
            if let Some(&j) = first_of.get(k.as_str()) {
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
                    Ok::<_, WireError>((idx, out))
                }
            });
            let results =
                futures::stream::iter(jobs).buffer_unordered(self.config.solver_threads().max(1));
            futures::pin_mut!(results);
            while let Some(r) = results.next().await {
                let (idx, out) = r?;
                for (&i, c) in idx.iter().zip(out) {
                    let c = c.map_err(WireError::from)?;
                    crate::metrics::cache(CacheStatus::Miss);
                    crate::metrics::solved(&c.0);
                    self.cache.insert(keys[i].clone(), c.clone()).await;
                    answers[i] = Some(c);
                }
            }
        }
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

    /// A whole map within `deadline` (terrain.md §4).
    pub async fn terrain_map(
        &self,
        req: MapRequest,
        deadline: Duration,
    ) -> Result<MapAnswer, WireError> {
        with_deadline(deadline, self.terrain_map_unbounded(req)).await
    }

    async fn terrain_map_unbounded(&self, req: MapRequest) -> Result<MapAnswer, WireError> {
        let t0 = Instant::now();
        let (plan, req) = self
            .run_blocking(move |_| {
                let plan = map::plan(&req.grid, &req.base, &req.azimuths(), req.lattice);
                (plan, req)
            })
            .await?;
        let n = plan.problems.len();
        let in_range: Vec<usize> = (0..n)
            .filter(|&i| plan.problems[i].terrain.slope < MAX_SLOPE)
            .collect();
        let asked: Vec<model::Problem> = in_range.iter().map(|&i| plan.problems[i]).collect();
        let solved = self.cold_solves_cached(&asked).await?;
        let mut answers = vec![Some(PointAnswer::BEYOND_SLOPE_RANGE); n];
        for (&i, c) in in_range.iter().zip(&solved.answers) {
            answers[i] = Some(PointAnswer::of(&plan.problems[i], &c.0, req.cost));
        }
        let beyond = n - in_range.len();
        let (hits, solved) = (solved.hits, solved.solved);
        let answers: Vec<PointAnswer> = answers.into_iter().flatten().collect();
        let layers = map::layers(&plan, &answers);
        let summary = map::summary(&plan, &layers);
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
            layers,
            summary,
            stats,
        })
    }
}

impl Service {
    /// A route check within `deadline` (terrain.md §5): one curvature-mode solve per sample,
    /// through the equilibrium cache (so repeated samples, and routes over ground already
    /// mapped or checked, solve nothing new).
    pub async fn route_check(
        &self,
        req: RouteRequest,
        deadline: Duration,
    ) -> Result<(RouteRequest, Vec<AnsweredSample>), WireError> {
        with_deadline(deadline, async move {
            let (samples, req) = self
                .run_blocking(move |_| {
                    let s = crate::terrain::route::samples(
                        &req.grid,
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
            let solved = self.cold_solves_cached(&problems).await?;
            let mut out: Vec<AnsweredSample> = samples
                .into_iter()
                .map(|sample| AnsweredSample {
                    sample,
                    solution: None,
                })
                .collect();
            for ((i, _), c) in asked.iter().zip(solved.answers) {
                out[*i].solution = Some(c);
            }
            Ok((req, out))
        })
        .await
    }
}
