//! A place agent: the distributed memory of one tile of the map.
//!
//! * [`field`]: the pheromone equations (1)-(8) as plain functions.
//! * [`tile`]: a tile's state and its step, pure and unit-tested; the reference for every run.

pub mod field;
pub mod tile;

pub use tile::{StepOutcome, TileModel, TileParams};
pub mod agent;
