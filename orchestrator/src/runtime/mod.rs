//! Running a scenario: options, the in-process reference, the multi-process supervisor and
//! the recorder. Nothing here draws or reads a run folder back (see [`crate::analysis`]).

pub mod budget;
pub mod children;
pub mod cleanup;
pub mod config;
pub mod multi;
pub mod progress;
pub mod record;
pub mod run;
pub mod status;
pub mod supervisor;
pub mod view;
pub mod world;

pub use config::RunOptions;
