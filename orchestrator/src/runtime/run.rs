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
    rec.plan_fields(&o.dump_steps, &o.frame_steps)?;
    let pb = progress_bar(o.progress, o.steps);
    let started = Instant::now();
    let field_steps = o.field_steps();
    let mut dumps = field_steps.iter().peekable();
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
    // words where summary.json has null
    let nav = match &s.leader {
        Some(l) => match s.leader_arrival() {
            Some(t) => format!("; {l} leader arrived at step {t}"),
            None => format!("; {l} leader did not arrive"),
        },
        None => String::new(),
    };
    let all = s.first_all_found_step.map_or("not all found".to_string(), |t| format!("all by step {t}"));
    let revisits = match s.revisit_response.median {
        Some(m) => format!("{} revisits (median response {})", s.revisits, serde_json::Value::from(m)),
        None => "no revisits".to_string(),
    };
    format!(
        "{} seed {}: {} steps{nav}, targets found {}/{} ({all}), coverage {:.3}, {revisits}; {} at {:.0} steps/s -> {}",
        s.scenario,
        s.seed,
        s.steps,
        s.targets_found,
        s.targets,
        s.coverage,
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::schema::{InProcessRuntime, Responses, Runtime, Summary};

    fn summary(all: Option<u32>, median: Option<f64>, arrival: Option<Option<u32>>) -> Summary {
        Summary {
            coverage: 0.5,
            first_all_found_step: all,
            first_found_step: vec![Some(3), None],
            free_cells: 10,
            leader: arrival.map(|_| "vector".into()),
            leader_arrival_step: arrival,
            lost: None,
            mission: None,
            obstacles_marked: 0,
            revisit_response: Responses { all: median.map_or(vec![], |_| vec![4]), max: None, mean: median, median, min: None },
            revisit_signals: 0,
            revisits: u32::from(median.is_some()),
            runtime: Some(Runtime::InProcess(InProcessRuntime {
                dropped_messages: 0,
                mode: "in-process".into(),
                steps_per_s: 10.0,
                tiles: "1x1".into(),
                wall_clock_s: 1.0,
            })),
            scenario: "paper-50".into(),
            seed: 1,
            steps: 10,
            strategy: "pheromone".into(),
            targets: 5,
            targets_found: 1,
            uavs: 8,
        }
    }

    /// The line a person reads says what a `null` of summary.json means, never "null".
    #[test]
    fn the_short_summary_has_words_not_nulls() {
        let out = std::path::Path::new("runs/x");
        let none = short_summary(&summary(None, None, Some(None)), out);
        assert!(!none.contains("null") && !none.contains("never"), "{none}");
        assert!(
            none.contains("(not all found)") && none.contains("no revisits") && none.contains("vector leader did not arrive"),
            "{none}"
        );
        let some = short_summary(&summary(Some(105), Some(13.0), Some(Some(42))), out);
        assert!(some.contains("(all by step 105)") && some.contains("1 revisits (median response 13.0)"), "{some}");
        assert!(some.contains("vector leader arrived at step 42"), "{some}");
        assert!(!short_summary(&summary(None, None, None), out).contains("leader"));
    }
}
