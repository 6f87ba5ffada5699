//! The orchestrator: keeps the step clock, supervises the agents and records the run; and
//! reads run folders back, draws them and reports on them.
//!
//! Two module trees with one-way imports, composed only here and in [`experiments`]:
//! * [`runtime`]: running a scenario. [`runtime::config`] (options, checked before anything
//!   is written), [`runtime::world`] (the in-process reference run), [`runtime::record`]
//!   (merging step reports, writing the run folder), [`runtime::multi`] and
//!   [`runtime::supervisor`] (the multi-process run), [`runtime::run`]. It never draws and
//!   never reads a run folder back.
//! * [`analysis`]: a finished run folder in, pictures and text out. [`analysis::folder`]
//!   (reading a folder back), [`analysis::plot`] and [`analysis::run_plots`] (its pictures),
//!   [`analysis::report`] (the paper's experiments, into `REPORT.md`). It never runs a model.
//! * [`experiments`]: many runs, then their analysis: [`experiments::sweep`] and
//!   [`experiments::compare`] (`nav-compare`).
//!
//! * [`watch`]: `orchestrator watch`, the live view of a running run: the runtime's view
//!   frames (over iceoryx2) served as the analysis's page.
//!
//! * [`schema`] (the run folder's JSON files as types), [`frames`] (the page's field frames), [`stats`] (the median) and [`paper`]
//!   (the plan of the paper's experiments): used by both trees and the launch scripts.
//!
//! `tests/layout.rs` checks that `runtime` and `analysis` never import each other.

pub mod analysis;
pub mod experiments;
pub mod frames;
pub mod paper;
pub mod runtime;
pub mod schema;
pub mod stats;
pub mod watch;

pub use runtime::config::{RunOptions, UsageError};

use anyhow::{Context, Result};

/// `orchestrator run`: a run (in-process or multi-process) and then its `plots/` and
/// `view.html`, drawn from the finished folder's files; `complete.json` last.
pub fn run(o: &RunOptions) -> Result<schema::Summary> {
    let done = if o.in_process { runtime::run::run_in_process(o)? } else { runtime::multi::run_multi_process(o)? };
    let incomplete = || format!("the run folder {} is recorded, but", o.out.display());
    analysis::run_plots::write_run_plots(&o.out).with_context(|| format!("{} drawing its plots failed", incomplete()))?;
    analysis::view::write_view(&o.out, false).with_context(|| format!("{} writing its view.html failed", incomplete()))?;
    done.claim.complete().with_context(|| format!("{} marking it complete failed", incomplete()))?;
    Ok(done.summary)
}
