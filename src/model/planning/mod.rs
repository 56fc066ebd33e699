//! Planning queries built on single solves: warm-started sweeps and chains (route samples), traversability verdicts and
//! batches, envelopes, heading × slope cost grids, and uncertain soil.

pub mod chain;
pub mod costgrid;
pub mod envelope;
pub mod sweep;
pub mod traverse;
pub mod uncertain;
