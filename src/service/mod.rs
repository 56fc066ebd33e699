//! The use cases behind every face (HTTP, gRPC, the CLI): one shared state (solution cache,
//! solver pool, work budget, RSS target) and one operation per request family, taking typed,
//! validated requests (`crate::wire` parses them) and returning typed answers. The transports
//! in `crate::api` decode, call these, and encode.

pub mod answers;
pub mod budget;
pub mod deadline;
pub mod key;
pub mod memory;
pub mod terrain;

pub use budget::WorkPermit;
pub use deadline::{until, with_deadline};

use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Duration;

use moka::future::Cache;
use tokio::sync::Semaphore;

use futures::{Stream, StreamExt};

use crate::config::ServeConfig;
use crate::model::planning::costgrid::{CostGrid, CostKind};
use crate::model::planning::envelope::{Boundary, EnvelopeOptions};
use crate::model::planning::traverse::{CELL_CHUNK, ColdSolve, Verdict, cold_solves, rescue};
use crate::model::planning::uncertain::{CellProbability, SoilUncertainty};
use crate::model::solver::cancel::Cancel;
use crate::model::{self, Problem, Solution, SolveOptions};
use crate::wire::batch::{CellInput, CellOut};
use crate::wire::envelope::Quantity;
use crate::wire::sweep::SweepPoint;
use crate::wire::{ErrorKind, ServiceError};

/// When a request arrived (set by the observing middleware): deadlines run from here.
#[derive(Debug, Clone, Copy)]
pub struct Arrival(pub std::time::Instant);

/// Whether an answer came from the cache (a metrics label, defined beside the metrics).
pub use crate::metrics::CacheStatus;

/// Cache key: the canonical validated problem (after preset merge and unit conversion), so two
/// requests that mean the same thing share it ([`key::ProblemKey`]).
pub fn cache_key(p: &Problem) -> key::ProblemKey {
    key::ProblemKey::of(p)
}

/// A solve that runs on the request's own thread ([`Service::run_inline`]): the case of the
/// closed-form Jacobian (model §4.4, §5.5): mode A (articulation given), COULOMB with MEAN
/// sinkage, loads fixed (no acceleration, no centripetal term, no joint load transfer). Over the
/// census generator's whole validated domain these take a median of 5 µs and at most 0.8 ms
/// (`cargo run --release --example inline_solves`, 20 000 requests, seed 5); the other COULOMB
/// cases, also closed form but without that Jacobian, reach 5 ms at p99 and 16 ms at worst
/// (continuation), too long to hold a runtime thread, so they go to the solver pool with every
/// other model (quadrature per evaluation, loads solved with the equilibrium).
pub fn is_short(p: &Problem) -> bool {
    let m = &p.model;
    let op = &p.operating_point;
    matches!(op.steer, model::Steer::Articulation(_))
        && op.acceleration == 0.0
        && !m.centripetal
        && m.shear_law == model::ShearLaw::Coulomb
        && m.sinkage_mode == model::SinkageMode::Mean
        && !m.joint_load_transfer
}

/// Shared state of one running service.
#[derive(Debug)]
pub struct Service {
    /// The settings the service was started with.
    pub config: ServeConfig,
    /// Cold solves (what `/v1/solve` answers) by [`cache_key`]; nothing warm-started is kept
    /// here, so an answer never depends on what was asked before.
    cache: Cache<key::ProblemKey, Arc<ColdSolve>, key::FastHash>,
    /// The verdict of each cold solve that a map or a route asked (status, margins, cost
    /// inputs), by a 128-bit digest of its [`cache_key`]: a million-cell map asks up to some
    /// 10⁵ lattice points, whose full answers and keys (kilobytes each) the equilibrium cache
    /// cannot keep for the next map; a verdict takes a few hundred bytes (terrain §4: a
    /// second map of the same ground solves nothing).
    verdicts: Cache<u128, Arc<crate::model::planning::traverse::Verdict>, key::FastHash>,
    /// Admission: solves running or waiting. Full = shed.
    admission: Arc<Semaphore>,
    /// Solver threads.
    workers: Arc<Semaphore>,
    ready: AtomicBool,
    /// Parent of every job's cancellation flag: set when the drain deadline passes.
    shutdown: Cancel,
    /// Work budget: batch cells (× (samples + 1)) admitted at once, across requests
    /// and streams. What does not fit is shed before any work starts.
    work: Arc<Semaphore>,
    /// Bidirectional traversability streams open at once.
    streams: Arc<Semaphore>,
    /// Batch request bodies being read and parsed at once.
    batch_bodies: Arc<Semaphore>,
    /// Terrain requests (maps, routes) being read and answered at once.
    terrain_requests: Arc<Semaphore>,
    /// The terrain share of the memory target, MiB: what decoded DEMs and their layers may
    /// take at once (half the target; without a target, no share is kept).
    terrain_memory: Option<(Arc<Semaphore>, u32)>,
    /// The RSS against its target.
    pub memory: memory::MemoryGuard,
}

/// Cancels a job's flag when the request's future is dropped: by its deadline, by a client that
/// went away, or after it finished (harmless then).
struct CancelOnDrop(Cancel);

impl Drop for CancelOnDrop {
    fn drop(&mut self) {
        self.0.cancel();
    }
}

/// Chunks of a streamed sweep solved ahead of its reader.
pub const SWEEP_AHEAD: usize = 4;

/// How long past its deadline a streamed sweep waits for a reader that does not read before
/// it drops the rest (and frees its share of the work budget).
pub const SLOW_READER_GRACE: Duration = Duration::from_secs(5);

/// Approximate in-memory size of one cached answer, bytes.
const SOLUTION_WEIGHT: u32 = std::mem::size_of::<ColdSolve>() as u32 + 64;

/// The answer of a request shed because the solver queue is full (counted in the metrics).
fn shed() -> ServiceError {
    crate::metrics::shed();
    ServiceError::new(
        ErrorKind::Overloaded,
        "the solver queue is full; retry later",
    )
}

/// The answer of a solve that panicked (its text is for the log, not for the client).
fn solver_failed() -> ServiceError {
    ServiceError::new(ErrorKind::Internal, "internal error in the solver")
}

impl Service {
    /// Builds the state from the configuration.
    pub fn new(config: ServeConfig) -> Arc<Self> {
        let threads = config.solver_threads();
        let cache = Cache::builder()
            .max_capacity(config.cache_mib * 1024 * 1024)
            .weigher(|_k: &key::ProblemKey, _v: &Arc<ColdSolve>| {
                key::ProblemKey::SIZE + SOLUTION_WEIGHT
            })
            .build_with_hasher(key::FastHash::default());
        // Half the cache budget again: 32 MiB hold about 130 000 verdicts.
        let verdicts = Cache::builder()
            .max_capacity(config.cache_mib * 1024 * 1024 / 2)
            .weigher(|_k: &u128, _v: &Arc<Verdict>| terrain::VERDICT_WEIGHT)
            .build_with_hasher(key::FastHash::default());
        let work = Arc::new(Semaphore::new(config.max_inflight_cells.max(1)));
        let streams = Arc::new(Semaphore::new(config.max_streams.max(1)));
        let batch_bodies = Arc::new(Semaphore::new(config.max_concurrent_batches.max(1)));
        let memory = memory::MemoryGuard::new(memory::resolve_target(
            config.memory_target_mib,
            memory::cgroup_limit_bytes(),
        ));
        let terrain_memory = memory.target().map(|t| {
            let mib = u32::try_from((t >> 20) / 2).unwrap_or(u32::MAX).max(1);
            (Arc::new(Semaphore::new(mib as usize)), mib)
        });
        let terrain_requests = Arc::new(Semaphore::new(config.max_concurrent_batches.max(1)));
        Arc::new(Service {
            memory,
            terrain_requests,
            terrain_memory,
            work,
            streams,
            batch_bodies,
            admission: Arc::new(Semaphore::new(threads + config.queue_depth)),
            workers: Arc::new(Semaphore::new(threads)),
            cache,
            verdicts,
            config,
            ready: AtomicBool::new(true),
            shutdown: Cancel::new(),
        })
    }

    /// What is left of the request deadline for a request that arrived at `arrival` (the whole
    /// deadline when unknown).
    pub fn deadline_from(&self, arrival: Option<Arrival>) -> Duration {
        self.deadline_for(arrival, None)
    }

    /// What is left of a request's deadline: the one it asked for (already checked against
    /// `--max-request-timeout-ms`), else the server's default, counted from its arrival.
    pub fn deadline_for(&self, arrival: Option<Arrival>, asked: Option<Duration>) -> Duration {
        let full = asked.unwrap_or_else(|| self.config.request_timeout());
        arrival.map_or(full, |a| full.saturating_sub(a.0.elapsed()))
    }

    /// Readiness (false while draining).
    pub fn is_ready(&self) -> bool {
        self.ready.load(Ordering::SeqCst)
    }

    /// Solves admitted and not yet finished (running or waiting for a solver thread).
    pub fn admitted(&self) -> usize {
        self.config.solver_threads() + self.config.queue_depth - self.admission.available_permits()
    }

    /// Marks the service as draining.
    pub fn set_draining(&self) {
        self.ready.store(false, Ordering::SeqCst);
    }

    /// Cancels every running and queued computation (the drain deadline has passed): each stops
    /// within one solve and frees its solver thread.
    pub fn cancel_all(&self) {
        self.shutdown.cancel();
    }

    /// Cache entries and weighted size in bytes.
    pub async fn cache_stats(&self) -> (u64, u64) {
        self.cache.run_pending_tasks().await;
        (self.cache.entry_count(), self.cache.weighted_size())
    }

    /// Sheds before any parsing when the solver queue is already full: under overload a request
    /// that would be shed anyway should cost as little as possible (answers of repeated requests
    /// are looked up before this, and still served).
    pub fn shed_early(&self) -> Result<(), ServiceError> {
        if self.admission.available_permits() == 0 {
            return Err(shed());
        }
        Ok(())
    }

    /// Runs CPU work on a solver thread, bounded: sheds at once when the queue is full. `f` gets
    /// the solver options to use, whose cancellation flag is set when this future is dropped
    /// (deadline, client gone) or the server's drain deadline passes: the work then
    /// stops within one solve.
    pub async fn run_blocking<T: Send + 'static>(
        &self,
        f: impl FnOnce(&SolveOptions) -> T + Send + 'static,
    ) -> Result<T, ServiceError> {
        let Ok(admit) = self.admission.clone().try_acquire_owned() else {
            return Err(shed());
        };
        let worker = self
            .workers
            .clone()
            .acquire_owned()
            .await
            .map_err(|_| ServiceError::new(ErrorKind::Internal, "solver pool closed"))?;
        let cancel = Cancel::child_of(&self.shutdown);
        let _guard = CancelOnDrop(cancel.clone());
        let opts = SolveOptions {
            cancel: Some(cancel),
            ..SolveOptions::default()
        };
        crate::metrics::in_flight(1.0);
        let task = tokio::task::spawn_blocking(move || {
            // The permits live as long as the CPU work, even if the caller gave up; a cancelled
            // job ends within one solve, so they are not held for long.
            let _permits = (admit, worker);
            let out = f(&opts);
            crate::metrics::in_flight(-1.0);
            out
        });
        let out = task.await.map_err(|e| {
            // The panic's text and the task id are for the log, not for the client.
            tracing::error!(error = %e, "solver task failed");
            solver_failed()
        })?;
        self.unless_stopping(out)
    }

    /// `out`, or `shutting_down` once the drain deadline has cancelled the work (whose answer
    /// may then be cut short).
    fn unless_stopping<T>(&self, out: T) -> Result<T, ServiceError> {
        if self.shutdown.is_cancelled() {
            return Err(ServiceError::new(
                ErrorKind::ShuttingDown,
                "the server is shutting down (its drain deadline passed); retry on another \
                 replica",
            ));
        }
        Ok(out)
    }

    /// Runs a short piece of CPU work (a closed-form solve, tens of µs) on the calling runtime
    /// thread: admitted and shed as [`Service::run_blocking`], but without the hand-off to a
    /// solver thread and back, which cost more than such a solve (profile: futex
    /// wake-ups and context switches). Once admitted, the task yields once: it then waits for
    /// the CPU behind the requests that are already ready, holding its admission, so that
    /// requests queued for a saturated runtime count against the same bound as queued solver
    /// jobs and overload is shed here too. A panic is caught and answered as an internal
    /// error, as the solver pool does.
    pub async fn run_inline<T>(
        &self,
        f: impl FnOnce(&SolveOptions) -> T,
    ) -> Result<T, ServiceError> {
        let Ok(_admit) = self.admission.try_acquire() else {
            return Err(shed());
        };
        tokio::task::yield_now().await;
        let opts = SolveOptions {
            cancel: Some(self.shutdown.clone()),
            ..SolveOptions::default()
        };
        crate::metrics::in_flight(1.0);
        let out = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| f(&opts)));
        crate::metrics::in_flight(-1.0);
        let out = out.map_err(|_| {
            tracing::error!("solver panicked");
            solver_failed()
        })?;
        self.unless_stopping(out)
    }

    /// One solve through the cache; concurrent identical requests are solved once (a short
    /// solve runs on its request's thread without the cache's wait list: two identical ones
    /// at the same moment cost one more solve of tens of µs, less than the list's bookkeeping
    /// on every request).
    ///
    /// The future is boxed: it is over 5 kB (the cache's futures around a pool job), and
    /// inside a handler's future it was copied with it on every request (axum and tonic box a
    /// handler's whole future; callgrind of an uncached `/v1/solve`: 22 000 of 315 000
    /// instructions per request, gone with this box).
    pub fn solve(
        &self,
        p: Problem,
    ) -> futures::future::BoxFuture<'_, Result<(Arc<ColdSolve>, CacheStatus), ServiceError>> {
        Box::pin(self.solve_unboxed(p))
    }

    /// The body of [`Service::solve`].
    async fn solve_unboxed(
        &self,
        p: Problem,
    ) -> Result<(Arc<ColdSolve>, CacheStatus), ServiceError> {
        let key = cache_key(&p);
        if is_short(&p) {
            if let Some(hit) = self.cache.get(&key).await {
                crate::metrics::cache(CacheStatus::Hit);
                return Ok((hit, CacheStatus::Hit));
            }
            let solved = self
                .run_inline(|opts| model::solve_with(&p, opts, None))
                .await?
                .map_err(ServiceError::from)?;
            crate::metrics::solved(&solved.solution);
            let solved = Arc::new(solved);
            self.cache.insert(key, solved.clone()).await;
            crate::metrics::cache(CacheStatus::Miss);
            return Ok((solved, CacheStatus::Miss));
        }
        let entry = self
            .cache
            .entry(key)
            .or_try_insert_with(async {
                let solved = self
                    .run_blocking(move |opts| model::solve_with(&p, opts, None))
                    .await?
                    .map_err(ServiceError::from)?;
                let sol = &solved.solution;
                crate::metrics::solved(sol);
                tracing::debug!(
                    status = sol.status.name(),
                    iterations = sol.solver.iterations,
                    evaluations = sol.solver.evaluations,
                    "solved"
                );
                Ok::<_, ServiceError>(Arc::new(solved))
            })
            .await
            .map_err(|e: Arc<ServiceError>| (*e).clone())?;
        let status = if entry.is_fresh() {
            CacheStatus::Miss
        } else {
            CacheStatus::Hit
        };
        crate::metrics::cache(status);
        Ok((entry.into_value(), status))
    }

    /// A run of sweep points, solved together on one solver thread in the fixed chunks of
    /// [`model::planning::sweep::CHUNK`], each warm-started from its predecessor (model §5.5(4)). Sweeps
    /// neither read nor fill the solve cache: a warm-started point can differ from the cold
    /// solve in the last bits, and the same sweep must give the same bytes whatever came
    /// before.
    pub async fn solve_points(
        &self,
        problems: Vec<Problem>,
    ) -> Result<Vec<Solution>, ServiceError> {
        let solved = self
            .run_blocking(move |opts| model::planning::sweep::solve_all(&problems, opts, false))
            .await?;
        solved
            .into_iter()
            .map(|r| {
                let sol = r.map_err(ServiceError::from)?;
                crate::metrics::solved(&sol);
                Ok(sol)
            })
            .collect()
    }
}

impl Service {
    /// A sweep answered chunk by chunk, in order: each chunk of
    /// [`model::planning::sweep::CHUNK`] points is one job on a solver thread, warm-started
    /// point to point exactly as [`Service::solve_points`] does for the whole sweep, so the
    /// streamed and the whole answer are the same. The stream ends with `deadline_exceeded`
    /// once `deadline` has passed; dropping it cancels the chunk in flight.
    ///
    /// The chunks are solved by a task of their own at most [`SWEEP_AHEAD`] chunks ahead of the
    /// reader; `permit` (the sweep's share of the work budget) and the points are held by that
    /// task, which ends [`SLOW_READER_GRACE`] after the deadline at the latest, also when the
    /// client stops reading: then the stream's last item is a `deadline_exceeded` kept for it.
    pub fn sweep_stream(
        self: &Arc<Self>,
        points: Vec<SweepPoint>,
        deadline: Duration,
        permit: budget::WorkPermit,
    ) -> impl Stream<Item = Result<Vec<(SweepPoint, Solution)>, ServiceError>> + Send + 'static
    {
        let svc = self.clone();
        let (tx, rx) = tokio::sync::mpsc::channel(SWEEP_AHEAD + 1);
        tokio::spawn(async move {
            let _permit = permit;
            // One place kept for the last item, whatever the reader does.
            let Ok(last) = tx.clone().reserve_owned().await else {
                return;
            };
            let mut points = points.into_iter();
            let chunks = std::iter::from_fn(move || {
                let c: Vec<SweepPoint> = points
                    .by_ref()
                    .take(model::planning::sweep::CHUNK)
                    .collect();
                (!c.is_empty()).then_some(c)
            });
            let answered = futures::stream::iter(chunks).then(move |chunk| {
                let svc = svc.clone();
                async move {
                    let problems = chunk.iter().map(|p| p.problem).collect();
                    let solved = svc.solve_points(problems).await?;
                    Ok(chunk.into_iter().zip(solved).collect())
                }
            });
            let answers = until(answered, deadline);
            let run = async {
                futures::pin_mut!(answers);
                loop {
                    // A reader that goes away cancels the chunk in flight.
                    let next = tokio::select! {
                        r = answers.next() => r,
                        _ = tx.closed() => return None,
                    };
                    match next {
                        None => return None,
                        Some(Err(e)) => return Some(e),
                        Some(Ok(c)) => {
                            if tx.send(Ok(c)).await.is_err() {
                                return None;
                            }
                        }
                    }
                }
            };
            let end = match tokio::time::timeout(deadline + SLOW_READER_GRACE, run).await {
                Ok(end) => end,
                Err(_) => Some(ServiceError::new(
                    ErrorKind::DeadlineExceeded,
                    format!(
                        "the answers were not read within {} ms of the deadline; the rest of \
                         the sweep was dropped",
                        SLOW_READER_GRACE.as_millis()
                    ),
                )),
            };
            if let Some(e) = end {
                last.send(Err(e));
            }
        });
        tokio_stream::wrappers::ReceiverStream::new(rx)
    }

    /// A whole sweep within `deadline`, split over the solver threads at chunk boundaries
    /// (each chunk starts cold, so the answer is the same as one thread's, bit for bit).
    pub async fn sweep_all(
        &self,
        points: Vec<SweepPoint>,
        deadline: Duration,
    ) -> Result<Vec<(SweepPoint, Solution)>, ServiceError> {
        let chunk = model::planning::sweep::CHUNK;
        let threads = self.config.solver_threads().max(1);
        let group = points.len().div_ceil(threads).div_ceil(chunk).max(1) * chunk;
        let jobs = points.chunks(group).map(|g| {
            let problems = g.iter().map(|p| p.problem).collect();
            self.solve_points(problems)
        });
        let solved = with_deadline(deadline, futures::future::try_join_all(jobs)).await?;
        Ok(points
            .into_iter()
            .zip(solved.into_iter().flatten())
            .collect())
    }

    /// A whole batch within `deadline`, its cells in request order (the unary answer of both
    /// transports; [`Service::batch_stream`] is the streamed one).
    pub async fn batch_all(
        self: &Arc<Self>,
        cells: Vec<CellInput>,
        uncertainty: Option<SoilUncertainty>,
        permit: WorkPermit,
        deadline: Duration,
    ) -> Result<Vec<CellOut>, ServiceError> {
        let stream = self.batch_cells(cells, uncertainty, 0, permit);
        with_deadline(deadline, async {
            let mut out = Vec::new();
            futures::pin_mut!(stream);
            while let Some(r) = stream.next().await {
                out.extend(r?);
            }
            Ok(out)
        })
        .await
    }

    /// The answers of a batch's cells, numbered from `first_index`, as an ordered stream of
    /// answered groups: the valid cells solved by [`Service::batch_stream`], each invalid one
    /// (reported) answered `invalid` with its violations in its place.
    pub fn batch_cells(
        self: &Arc<Self>,
        cells: Vec<CellInput>,
        uncertainty: Option<SoilUncertainty>,
        first_index: usize,
        permit: WorkPermit,
    ) -> impl Stream<Item = Result<Vec<CellOut>, ServiceError>> + Send + 'static {
        let mut positions = Vec::with_capacity(cells.len());
        let mut valid = Vec::with_capacity(cells.len());
        let mut invalid = std::collections::VecDeque::new();
        for (k, c) in cells.into_iter().enumerate() {
            match c {
                Ok(p) => {
                    positions.push(first_index + k);
                    valid.push(p);
                }
                Err(v) => invalid.push_back((first_index + k, v)),
            }
        }
        let solved = self.batch_stream(valid, uncertainty, 0, permit);
        futures::stream::unfold(
            (Box::pin(solved), positions, invalid, false),
            |(mut solved, positions, mut invalid, done)| async move {
                if done {
                    return None;
                }
                let mut out = Vec::new();
                let finished = match solved.next().await {
                    Some(Err(e)) => return Some((Err(e), (solved, positions, invalid, true))),
                    Some(Ok((first, chunk))) => {
                        for mut c in chunk_cells(first, &chunk) {
                            let at = positions[c.index];
                            while invalid.front().is_some_and(|(i, _)| *i < at) {
                                let (i, v) = invalid.pop_front().expect("checked");
                                out.push(CellOut::invalid(i, v));
                            }
                            c.index = at;
                            c.warm_start_cell = c.warm_start_cell.map(|j| positions[j]);
                            out.push(c);
                        }
                        false
                    }
                    None => {
                        out.extend(invalid.drain(..).map(|(i, v)| CellOut::invalid(i, v)));
                        true
                    }
                };
                if finished && out.is_empty() {
                    return None;
                }
                Some((Ok(out), (solved, positions, invalid, finished)))
            },
        )
    }
}

impl Service {
    /// Verdicts of one chunk of cells (at most [`CELL_CHUNK`] for good parallelism), on one
    /// solver thread: each cell's cold solve from the cache or solved (exactly a single solve,
    /// so the cache is shared with `/v1/solve`); a cell whose cold solve ends `no_convergence`
    /// is retried from its nearest converged neighbours among all the chunk's cells
    /// (`warm_start_cell`). Only cold solves are cached, so the verdicts depend on the request
    /// alone, never on what was cached before.
    pub async fn traverse_chunk(
        &self,
        cells: Vec<Problem>,
        first_index: usize,
    ) -> Result<Vec<Verdict>, ServiceError> {
        let keys: Vec<key::ProblemKey> = cells.iter().map(cache_key).collect();
        let mut known = Vec::with_capacity(cells.len());
        for k in &keys {
            let c = self.cache.get(k).await;
            crate::metrics::cache(if c.is_some() {
                CacheStatus::Hit
            } else {
                CacheStatus::Miss
            });
            known.push(c);
        }
        let fresh: Vec<bool> = known.iter().map(Option::is_none).collect();
        let (cold, answers, cells) = self
            .run_blocking(move |opts| {
                let cold = cold_solves(&cells, known, opts);
                let answers = rescue(&cells, &cold, opts);
                (cold, answers, cells)
            })
            .await?;
        let mut out = Vec::with_capacity(cells.len());
        for (i, (c, a)) in cold.into_iter().zip(answers).enumerate() {
            let c = c.map_err(ServiceError::from)?;
            let (sol, neighbour) = a.map_err(ServiceError::from)?;
            if fresh[i] {
                crate::metrics::solved(&c.solution);
                self.cache.insert(keys[i], c).await;
            }
            let mut v = Verdict::of(&cells[i], &sol);
            v.warm_start_cell = neighbour.map(|j| first_index + j);
            out.push(v);
        }
        Ok(out)
    }

    /// Probabilistic verdicts of one group of cells under uncertain soil (not cached: the
    /// samples are particular to the request).
    pub async fn probability_chunk(
        &self,
        cells: Vec<Problem>,
        uncertainty: Arc<SoilUncertainty>,
    ) -> Result<Vec<CellProbability>, ServiceError> {
        self.run_blocking(move |opts| {
            model::planning::uncertain::probabilities(&cells, &uncertainty, opts, false)
        })
        .await?
        .map_err(ServiceError::from)
    }

    /// Cells per group of an uncertain-soil batch: about one [`CELL_CHUNK`] of solves.
    pub fn probability_group(samples: usize) -> usize {
        (CELL_CHUNK / (samples + 1)).max(1)
    }

    /// The answers of a batch as an ordered stream of chunks, computed up to `solver_threads`
    /// chunks at a time, each with the index of its first cell (`first_index` for the first).
    pub fn batch_stream(
        self: &Arc<Self>,
        cells: Vec<Problem>,
        uncertainty: Option<SoilUncertainty>,
        first_index: usize,
        permit: WorkPermit,
    ) -> impl Stream<Item = Result<(usize, BatchChunk), ServiceError>> + Send + 'static {
        let size = match &uncertainty {
            None => CELL_CHUNK,
            Some(u) => Self::probability_group(u.samples),
        };
        // Chunks are cut as the stream reaches them, so the cells are not held twice.
        let mut cells = cells.into_iter();
        let mut first = first_index;
        let chunks = std::iter::from_fn(move || {
            let c: Vec<Problem> = cells.by_ref().take(size).collect();
            (!c.is_empty()).then(|| {
                first += c.len();
                (first - c.len(), c)
            })
        });
        let uncertainty = uncertainty.map(Arc::new);
        let svc = self.clone();
        let threads = self.config.solver_threads();
        let permit = Arc::new(permit);
        futures::stream::iter(chunks)
            .map(move |(first, c)| {
                // The budget share lives as long as the stream (dropped with it).
                let _held = permit.clone();
                let svc = svc.clone();
                let u = uncertainty.clone();
                async move {
                    let chunk = match u {
                        None => BatchChunk::Verdicts(svc.traverse_chunk(c, first).await?),
                        Some(u) => BatchChunk::Probabilities(svc.probability_chunk(c, u).await?),
                    };
                    Ok((first, chunk))
                }
            })
            .buffered(threads)
    }
}

impl Service {
    /// Runs `f` over groups of `items` (one group per solver thread), in order.
    async fn per_thread<I, T>(
        &self,
        items: &[I],
        f: impl Fn(Vec<I>, &SolveOptions) -> T + Send + Sync + 'static,
    ) -> Result<Vec<T>, ServiceError>
    where
        I: Clone + Send + 'static,
        T: Send + 'static,
    {
        let threads = self.config.solver_threads().max(1);
        let size = items.len().div_ceil(threads).max(1);
        let f = Arc::new(f);
        let jobs = items.chunks(size).map(|c| {
            let c = c.to_vec();
            let f = f.clone();
            self.run_blocking(move |opts| f(c, opts))
        });
        futures::future::try_join_all(jobs).await
    }

    /// Envelope over `headings` (rad): headings split over the solver threads.
    pub async fn envelope(
        &self,
        base: Problem,
        headings: &[f64],
        quantity: Quantity,
        opts: EnvelopeOptions,
    ) -> Result<Vec<Boundary>, ServiceError> {
        let parts = self
            .per_thread(headings, move |h, solve| {
                let opts = EnvelopeOptions {
                    solve: solve.clone(),
                    ..opts.clone()
                };
                match quantity {
                    Quantity::MaxSlope => {
                        model::planning::envelope::slope_envelope(&base, &h, &opts, false)
                    }
                    Quantity::MinRadius => {
                        model::planning::envelope::radius_envelope(&base, &h, &opts, false)
                    }
                }
            })
            .await?;
        let mut out = Vec::with_capacity(headings.len());
        for p in parts {
            out.extend(p.map_err(ServiceError::from)?);
        }
        Ok(out)
    }

    /// Cost layer: heading rows split over the solver threads.
    pub async fn cost_grid(
        &self,
        base: Problem,
        headings: &[f64],
        slopes: Vec<f64>,
        kind: CostKind,
    ) -> Result<CostGrid, ServiceError> {
        let parts = self
            .per_thread(headings, move |h, opts| {
                model::planning::costgrid::cost_grid(&base, &h, &slopes, kind, opts, false)
            })
            .await?;
        let mut grid: Option<CostGrid> = None;
        for p in parts {
            let p = p.map_err(ServiceError::from)?;
            match &mut grid {
                None => grid = Some(p),
                Some(g) => {
                    g.headings.extend(p.headings);
                    g.cells.extend(p.cells);
                    g.costs.extend(p.costs);
                }
            }
        }
        grid.ok_or_else(|| ServiceError::new(ErrorKind::InvalidArgument, "no headings"))
    }
}

/// The answers of one chunk of a batch.
#[derive(Debug, Clone)]
pub enum BatchChunk {
    /// Deterministic soil.
    Verdicts(Vec<Verdict>),
    /// Uncertain soil.
    Probabilities(Vec<CellProbability>),
}

/// The wire cells of one answered chunk.
pub fn chunk_cells(first: usize, chunk: &BatchChunk) -> Vec<crate::wire::batch::CellOut> {
    match chunk {
        BatchChunk::Verdicts(v) => v
            .iter()
            .enumerate()
            .map(|(k, v)| crate::wire::batch::CellOut::of(first + k, v))
            .collect(),
        BatchChunk::Probabilities(p) => p
            .iter()
            .enumerate()
            .map(|(k, p)| crate::wire::batch::CellOut::of_probability(first + k, p))
            .collect(),
    }
}
