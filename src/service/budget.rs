//! The work budget: batch cells in flight, batch bodies being read, open streams, and
//! the RSS target. Everything here sheds at once (503 / RESOURCE_EXHAUSTED) rather than queue.

use std::sync::Arc;

use tokio::sync::Semaphore;

use super::Service;
use crate::metrics;
use crate::wire::{ErrorKind, ServiceError};

/// One permit of `sem`, or `overloaded` (counted as shed) with `why` at once.
fn admit(sem: &Arc<Semaphore>, why: impl FnOnce() -> String) -> Result<WorkPermit, ServiceError> {
    sem.clone()
        .try_acquire_owned()
        .map(WorkPermit)
        .map_err(|_| {
            metrics::shed();
            ServiceError::new(ErrorKind::Overloaded, why())
        })
}

/// A share of the work budget, held while a batch's cells are computed and answered.
#[derive(Debug)]
pub struct WorkPermit(pub(super) tokio::sync::OwnedSemaphorePermit);

impl Service {
    /// Reserves `cells × per_cell` units of the work budget (a request larger than the whole
    /// budget takes all of it), or sheds with 503 / RESOURCE_EXHAUSTED at once.
    pub fn reserve_cells(&self, cells: usize, per_cell: usize) -> Result<WorkPermit, ServiceError> {
        self.memory_ok()?;
        let want = self.budget_units(cells, per_cell);
        match self.work.clone().try_acquire_many_owned(want) {
            Ok(p) => Ok(WorkPermit(p)),
            Err(_) => Err(self.budget_taken()),
        }
    }

    /// Grows `permit` to `cells × per_cell` units (after parsing showed the samples per cell),
    /// or sheds. Lets a caller reserve `cells × 1` before it parses anything.
    pub fn grow_cells(
        &self,
        permit: &mut WorkPermit,
        cells: usize,
        per_cell: usize,
    ) -> Result<(), ServiceError> {
        let want = self.budget_units(cells, per_cell) as usize;
        let extra = want.saturating_sub(permit.0.num_permits());
        if extra == 0 {
            return Ok(());
        }
        let more = self
            .work
            .clone()
            .try_acquire_many_owned(u32::try_from(extra).unwrap_or(u32::MAX))
            .map_err(|_| self.budget_taken())?;
        permit.0.merge(more);
        Ok(())
    }

    fn budget_units(&self, cells: usize, per_cell: usize) -> u32 {
        let want = cells
            .saturating_mul(per_cell.max(1))
            .clamp(1, self.config.max_inflight_cells.max(1));
        u32::try_from(want).unwrap_or(u32::MAX)
    }

    fn budget_taken(&self) -> ServiceError {
        metrics::shed();
        ServiceError::new(
            ErrorKind::Overloaded,
            format!(
                "the work budget ({} cells in flight) is taken; retry later",
                self.config.max_inflight_cells
            ),
        )
    }

    /// Admits one more batch body to be read and parsed, or sheds at once past
    /// `--max-concurrent-batches` (before the body is read: up to 32 MiB each).
    pub fn admit_batch_body(&self) -> Result<WorkPermit, ServiceError> {
        self.memory_ok()?;
        admit(&self.batch_bodies, || {
            format!(
                "{} batch requests are being read; retry later",
                self.config.max_concurrent_batches
            )
        })
    }

    /// Admits one more terrain request (map or route) to be read and answered, before its body
    /// (up to `--max-map-body-bytes`) is read: at most `--max-concurrent-batches` at once, and
    /// none while the resident set is above its target; else sheds at once.
    pub fn admit_terrain_request(&self) -> Result<WorkPermit, ServiceError> {
        self.memory_ok()?;
        admit(&self.terrain_requests, || {
            format!(
                "{} terrain requests are being answered; retry later",
                self.config.max_concurrent_batches
            )
        })
    }

    /// Admits a gRPC terrain request (already received whole by tonic, within its message
    /// limit) before anything is decoded: a terrain permit as HTTP takes before the body, and
    /// the memory share of [`terrain_bytes`] for its cells (`dem`, `soil_map` and whether the
    /// DEM came inline) and `directions`.
    pub fn admit_grpc_terrain(
        &self,
        cells: TerrainCells,
        directions: u64,
    ) -> Result<(WorkPermit, Option<WorkPermit>), ServiceError> {
        let permit = self.admit_terrain_request()?;
        let held = self.reserve_terrain_memory(terrain_bytes(cells, directions), "dem")?;
        Ok((permit, held))
    }

    /// Reserves `bytes` of the terrain share of the memory target (half of it) for what a
    /// terrain request decodes and builds, named `field` in errors: 413 when it can never fit,
    /// 503 while other terrain requests hold the share. `None` without a memory target.
    pub fn reserve_terrain_memory(
        &self,
        bytes: u64,
        field: &str,
    ) -> Result<Option<WorkPermit>, ServiceError> {
        let Some((sem, share)) = &self.terrain_memory else {
            return Ok(None);
        };
        let want = u32::try_from(bytes.div_ceil(1 << 20))
            .unwrap_or(u32::MAX)
            .max(1);
        if want > *share {
            let mut e = ServiceError::field(
                field,
                format!("needs about {want} MiB decoded, at most {share} MiB"),
            );
            e.kind = ErrorKind::PayloadTooLarge;
            e.message = format!(
                "decoded, this terrain and its layers need about {want} MiB; at most {share} MiB \
                 (half of the memory target) go to terrain requests: send a smaller DEM or fewer \
                 directions"
            );
            return Err(e);
        }
        match sem.clone().try_acquire_many_owned(want) {
            Ok(p) => Ok(Some(WorkPermit(p))),
            Err(_) => {
                metrics::shed();
                Err(ServiceError::new(
                    ErrorKind::Overloaded,
                    format!(
                        "the terrain share of memory ({share} MiB) is taken by other requests; \
                         retry later"
                    ),
                ))
            }
        }
    }

    /// Admits one more bidirectional stream, or sheds at once past `--max-streams`.
    pub fn admit_stream(&self) -> Result<WorkPermit, ServiceError> {
        self.memory_ok()?;
        admit(&self.streams, || {
            format!("{} streams are open; retry later", self.config.max_streams)
        })
    }

    /// Sheds (503 / RESOURCE_EXHAUSTED) while the resident set is above its target.
    pub fn memory_ok(&self) -> Result<(), ServiceError> {
        if !self.memory.over() {
            return Ok(());
        }
        metrics::shed();
        Err(ServiceError::new(
            ErrorKind::Overloaded,
            format!(
                "memory is above its target ({} MiB resident, target {} MiB); retry later",
                self.memory.rss() >> 20,
                self.memory.target().unwrap_or(0) >> 20
            ),
        ))
    }
}

/// The cells of a terrain request's rasters, known before they are decoded (a GeoTIFF's header,
/// an inline grid's length).
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct TerrainCells {
    /// DEM cells.
    pub dem: u64,
    /// Soil-map cells (0 without one).
    pub soil_map: u64,
    /// Cells that arrive as an inline JSON grid (their tree is built before the grid).
    pub inline: u64,
}

/// Bytes a cell of a raster takes from its upload to the answer: the body, the raw samples,
/// their f64 copy, the grid's elevations, slope and aspect and the lattice index per cell.
/// Measured peak (VmHWM less the idle server, debug build) of one float32 3 000 × 3 000 map:
/// 72 B a cell plus 13 B a cell and direction; rounded up.
const GRID_BYTES_PER_CELL: u64 = 80;

/// Bytes a cell and direction of a map take: its layers' lattice indices, the answer's table
/// and the encoded output (measured 13, see above).
const LAYER_BYTES_PER_CELL_DIRECTION: u64 = 16;

/// Bytes an inline cell's JSON value takes while the grid is built from it.
const INLINE_BYTES_PER_CELL: u64 = 32;

/// Bytes a JSON body takes as a parsed tree and its grid, per body byte (a number is a few bytes
/// of text and a 32-byte `Value` in a growing array, then a 16-byte elevation). Measured: a
/// 15.5 MB inline DEM of 1 500 × 1 500 cells (one direction) peaked at 16.5 B a body byte.
pub const JSON_TREE_BYTES: u64 = 24;

/// The memory a terrain request decodes and builds, bytes: its grids and, for a map
/// (`directions` ≥ 1; a route is 1), its layers and encoded answer per direction.
pub fn terrain_bytes(cells: TerrainCells, directions: u64) -> u64 {
    (cells.dem + cells.soil_map)
        .saturating_mul(GRID_BYTES_PER_CELL)
        .saturating_add(cells.inline.saturating_mul(INLINE_BYTES_PER_CELL))
        .saturating_add(
            cells
                .dem
                .saturating_mul(directions.saturating_mul(LAYER_BYTES_PER_CELL_DIRECTION)),
        )
}
