//! The in-process reference run, what a finished run hands back ([`Finished`], the
//! multi-process run's too: [`crate::runtime::multi`]), and what is printed about a run. Both
//! runs record through [`crate::runtime::record`]; neither draws anything: pictures are
//! [`crate::analysis`]'s, and [`crate::run`] composes the two.

use crate::runtime::config::RunOptions;
use crate::runtime::progress::progress_bar;
use crate::runtime::record::{claim_dir, merge, Claim, Recorder};
use crate::runtime::world::{start_states, World};
use crate::schema;
use anyhow::{Context, Result};
use std::time::Instant;

/// A recorded run: its summary, and its hold on the run folder, to be completed
/// ([`Claim::complete`]) once the last file (plots, `view.html`) is written.
#[derive(Debug)]
pub struct Finished {
    pub summary: schema::Summary,
    pub claim: Claim,
}

/// Run every step in this process and write the run folder.
pub fn run_in_process(o: &RunOptions) -> Result<Finished> {
    let claim = claim_dir(&o.out, o.force)?;
    let mut world = World::new(&o.scenario, &o.tiling);
    let mut rec = Recorder::create(&o.out, &o.scenario, &start_states(&o.scenario))?;
    rec.plan_loss(o.lose_at, &o.lose_uavs);
    let pb = progress_bar(o.progress, o.steps);
    let started = Instant::now();
    let mut dumps = o.dump_steps.iter().peekable();
    // SIGINT, SIGTERM, SIGHUP and the timer signals stop it between two steps, as they stop
    // the multi-process run: whole lines, an error naming the last recorded step
    msgs::ipc::termination_pipe().context("installing the termination handlers")?;
    for t in 1..=o.steps {
        if msgs::ipc::termination_requested() {
            pb.finish_and_clear();
            anyhow::bail!("interrupted at step {t}; the run folder holds steps 1..{}", t - 1);
        }
        let dump = dumps.next_if(|&&d| d == t).is_some();
        let reports = world.step(t, dump);
        rec.step(&merge(t, reports, world.tiling(), &o.scenario))?;
        if t == o.lose_at {
            for &k in &o.lose_uavs {
                world.lose(k);
            }
        }
        if t.is_multiple_of(64) {
            pb.set_position(t as u64);
        }
    }
    pb.finish_and_clear();
    let secs = started.elapsed().as_secs_f64();
    let summary = rec.finish(schema::Runtime::InProcess(schema::InProcessRuntime {
        dropped_messages: 0,
        mode: "in-process".into(),
        steps_per_s: o.steps as f64 / secs.max(1e-9),
        tiles: format!("{}x{}", o.tiles_spec.0, o.tiles_spec.1),
        wall_clock_s: secs,
    }))?;
    Ok(Finished { summary, claim })
}

/// A few lines for the terminal after a run.
pub fn short_summary(s: &schema::Summary, out: &std::path::Path) -> String {
    let nav = match &s.leader {
        Some(l) => format!("; {l} leader arrived at step {}", s.leader_arrival().map_or("never".to_string(), |t| t.to_string())),
        None => String::new(),
    };
    let opt = |v: Option<u32>| v.map_or("null".to_string(), |v| v.to_string());
    let median = s.revisit_response.median.map_or("null".to_string(), |m| serde_json::Value::from(m).to_string());
    format!(
        "{} seed {}: {} steps{nav}, targets found {}/{} (all by step {}), coverage {:.3}, {} revisits (median response {median}); {} at {:.0} steps/s -> {}",
        s.scenario,
        s.seed,
        s.steps,
        s.targets_found,
        s.targets,
        opt(s.first_all_found_step),
        s.coverage,
        s.revisits,
        s.runtime.as_ref().map_or("?", |r| r.mode()),
        s.runtime.as_ref().map_or(0.0, |r| r.steps_per_s()),
        out.display()
    )
}

/// What `orchestrator plan-agents` prints for a launch script: `run_name NAME`, `out DIR`
/// (absolute), then `place TX,TY` for every tile and `uav K` for every UAV, one a line.
pub fn agent_plan(o: &RunOptions) -> String {
    use std::fmt::Write;
    let out = std::path::absolute(&o.out).unwrap_or_else(|_| o.out.clone());
    let mut s = format!("run_name {}\nout {}\n", o.namespace.name(), out.display());
    for t in o.tiling.tiles() {
        let _ = writeln!(s, "place {},{}", t.tx, t.ty);
    }
    for k in 0..o.scenario.n_uavs() {
        let _ = writeln!(s, "uav {k}");
    }
    s
}
