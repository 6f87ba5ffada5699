//! A UAV: sensing within SD, target seeking and the five-orientation decision of Eqs. (9)-(11).
//!
//! * [`decide`]: the decision as a pure function of the served window, the UAV's state, the
//!   step and the per-`(seed, uav, step)` random generator.
//! * [`route`]: the exhaustive-search baseline's fixed boustrophedon route.
//! * [`nav`]: navigation (Section 5): the leader's vector and scalar pheromones, the
//!   followers' flocking law, moving without passing through obstacles.
//! * [`mission`]: one step of the whole mission, detection or navigation, and the switch.

pub mod decide;
pub mod mission;
pub mod nav;
pub mod route;

pub use decide::{decide, step_rng, UavParams, WindowError};
pub use mission::{act, Brain};
pub use route::Route;
/// The process: a thin iceoryx2 adapter around the model (feature `process`).
#[cfg(feature = "process")]
pub mod agent;

/// Counted allocations of the model (unit tests under a counting allocator).
#[cfg(test)]
mod allocations;
