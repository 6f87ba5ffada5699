//! A finished run folder in, pictures and text out: nothing here runs a model (see
//! [`crate::runtime`]).

pub mod agents;
pub mod equal;
pub mod folder;
pub mod nav_study;
pub mod plot;
pub mod report;
pub mod run_plots;
pub mod view;
