//! The orchestrator: keeps the step clock, supervises the agents and records the run.
//!
//! * [`world`]: the in-process reference run (every tile and UAV in one process).
//! * [`record`]: merging step reports and writing the run folder.
//! * [`run`]: the `run` command, in-process or multi-process.
//! * [`compare`]: the `nav-compare` command (vector against scalar leader, Fig. 10).
//! * [`folder`]: reading a run folder back; [`plot`] and [`run_plots`]: its pictures.
//! * [`sweep`]: grids of runs over parameters and seeds.
//! * [`report`]: the paper's experiments from their run folders, into `REPORT.md`.

pub mod compare;
pub mod config;
pub mod folder;
pub mod multi;
pub mod plot;
pub mod record;
pub mod report;
pub mod run;
pub mod run_plots;
pub mod sweep;
pub mod world;

pub use config::{RunOptions, UsageError};
