//! Planning queries built on single solves: warm-started sweeps, traversability verdicts and
//! batches, envelopes, heading × slope cost grids, and uncertain soil.

pub mod costgrid;
pub mod envelope;
pub mod sweep;
pub mod traverse;
pub mod uncertain;
