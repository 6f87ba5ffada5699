//! A UAV: sensing within SD, target seeking and the five-orientation decision of Eqs. (9)-(11).
//!
//! * [`decide`]: the decision as a pure function of the served window, the UAV's state, the
//!   step and the per-`(seed, uav, step)` random generator.
//! * [`route`]: the exhaustive-search baseline's fixed boustrophedon route.

pub mod decide;
pub mod route;

pub use decide::{decide, step_rng, UavParams, WindowError};
pub use route::Route;
pub mod agent;
