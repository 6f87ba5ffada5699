//! A place agent: the distributed memory of one tile of the map.
//!
//! * [`field`]: the pheromone equations (1)-(8) as plain functions.
//! * [`tile`]: a tile's state and its step, pure and unit-tested; the reference for every run.

pub mod field;
pub mod tile;

pub use tile::{StepOutcome, TileModel, TileParams};
/// The process: a thin iceoryx2 adapter around the model (feature `process`).
#[cfg(feature = "process")]
pub mod agent;

/// Counted allocations of the model (unit tests under a counting allocator).
#[cfg(test)]
mod allocations;
