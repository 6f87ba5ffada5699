//! `orchestrator`: parse the command line, set up tracing, call the library.

use clap::{Parser, Subcommand};
use msgs::exit::BadInput;
use orchestrator::runtime::config::RawRunOptions;
use std::path::PathBuf;
use std::process::ExitCode;

#[derive(Parser)]
#[command(name = "orchestrator", version, about = "Step clock, supervisor and recorder of a pheromone swarm run")]
struct Cli {
    #[command(subcommand)]
    cmd: Cmd,
}

#[derive(Subcommand)]
enum Cmd {
    /// Run a scenario and write its run folder.
    Run(Box<RawRunOptions>),
    /// The runs of launch-scripts/reproduce-paper.sh, one a line: LABEL<TAB>FOLDER<TAB>ARGS
    /// (orchestrator/src/paper.rs; `orchestrator report` reads the folders it names).
    PaperPlan {
        /// Seeds 1..=N of every experiment.
        #[arg(long, default_value_t = 10)]
        seeds: u32,
        /// Steps of the paper-100 runs.
        #[arg(long, default_value_t = 10000)]
        steps_100: u32,
        /// Robustness: the step after which UAVs are lost.
        #[arg(long, default_value_t = 50)]
        lose_at: u32,
    },
    /// What a launch script needs to start a run's agents itself (launch-scripts/run.sh): the
    /// options are checked as `run` checks them (exit 2 for bad input); prints one a line
    /// `run_name NAME`, `out DIR`, `place TX,TY` for every tile and `uav K` for every UAV.
    PlanAgents(Box<RawRunOptions>),
    /// A line on a run folder: steps/s, targets found, coverage; with --pids, a warning if its
    /// agents.json names other agents than those.
    Summary {
        /// The run folder.
        run_dir: PathBuf,
        /// The pids of the agents a launch script started, comma-separated.
        #[arg(long, value_delimiter = ',')]
        pids: Vec<u32>,
    },
    /// What a run with agents killed did (kills, detection and recovery times, steps/s) and
    /// whether its folder is the reference's by the equivalence rule (launch-scripts/chaos.sh);
    /// exit 1 if not.
    ChaosReport {
        /// The folder of the run with kills.
        chaos: PathBuf,
        /// The folder of the same scenario without kills (in-process).
        reference: PathBuf,
    },
    /// The leader's arrival step with vector and with scalar pheromones over many seeds
    /// (obstacle layouts drawn from each seed), beside the paper's 67 and 102 (Fig. 10).
    NavCompare {
        /// A navigation scenario: preset or TOML file.
        #[arg(long, default_value = "nav-100")]
        scenario: String,
        /// How many seeds, from --first-seed on.
        #[arg(long, default_value_t = 10)]
        seeds: u64,
        #[arg(long, default_value_t = 1)]
        first_seed: u64,
        /// Override any scalar scenario key (repeatable).
        #[arg(long = "param")]
        params: Vec<String>,
        /// Threads (default: the cores).
        #[arg(long)]
        jobs: Option<usize>,
    },
    /// The leader's arrival with vector and with scalar pheromones over a family of
    /// navigation maps drawn from each seed (obstacle density, U-shapes, corners, corridors,
    /// the angle to the region); writes OUT/study.csv and OUT/nav-study.{png,svg}, which
    /// `orchestrator report` puts into REPORT.md when OUT is DIR/nav-study.
    NavStudy {
        /// Comma-separated map kinds (default: all: open-0, open-22, open-45, sparse, dense,
        /// u-shape, pocket, corridor).
        #[arg(long)]
        kinds: Option<String>,
        /// Comma-separated readings of Section 5 (default: all: printed, field, sight,
        /// follow, grounded; docs/MODEL.md, "Grounded navigation").
        #[arg(long)]
        models: Option<String>,
        /// Seeds 1..=N per map kind.
        #[arg(long, default_value_t = 10)]
        seeds: u64,
        /// The step limit: a leader not arrived by then is trapped.
        #[arg(long, default_value_t = 500)]
        steps: u32,
        /// The output folder.
        #[arg(long, default_value = "runs/nav-study")]
        out: PathBuf,
        /// Threads (default: the cores).
        #[arg(long)]
        jobs: Option<usize>,
    },
    /// Print a preset (or check a scenario file) as TOML.
    Scenario {
        /// A preset name (paper-50, paper-100, nav-100) or a TOML file.
        name: String,
    },
    /// Run a grid of in-process runs over parameters and seeds; write sweep.csv and sweep.png.
    Sweep(SweepArgs),
    /// Write DIR/REPORT.md and DIR/figures/ from the experiment folders reproduce-paper.sh
    /// writes under DIR: paper-50/{pheromone,exhaustive}/seed-N, paper-100/..., fig7/,
    /// robustness/<strategy>-lose-<K>/seed-N, nav-100/{vector,scalar}/seed-N. Absent
    /// experiments are reported as not run.
    Report {
        /// The folder holding the experiment folders.
        dir: PathBuf,
    },
    /// Print the --dump-fields steps of Fig. 7 for a paper-50 run: the step all targets are
    /// first found and a step with the most revisit signals on ("A,B").
    Fig7Steps {
        /// A finished run folder.
        run_dir: PathBuf,
    },
    /// Redraw the plots/ and view.html of a run folder from its files.
    Plot {
        /// The run folder.
        run_dir: PathBuf,
    },
    /// Multi-process against in-process: steps/s (median of --runs), wake-ups, messages,
    /// memory, healed wake-ups, and whether the folders are identical (exit 1 if not).
    Bench(BenchArgs),
    /// Serve the live view of a running multi-process run on 127.0.0.1 (the replay page,
    /// streamed step by step); exits when the run ends.
    Watch {
        /// The run's name (`--run-name` of `orchestrator run`, its iceoryx2 namespace).
        run_name: String,
        /// The port on 127.0.0.1 (0: any free one; the address is printed).
        #[arg(long, default_value_t = 8080)]
        port: u16,
        /// Seconds to wait for the run's first step.
        #[arg(long, default_value_t = 60)]
        wait_s: u64,
    },
    /// Print the pid of one process of a running multi-process run (from RUN_DIR/agents.json),
    /// if it still runs that role's binary: ROLE is place TX,TY, uav K, gateway H or
    /// orchestrator (launch-scripts/kill-agent.sh uses it).
    Pid {
        /// The run folder.
        run_dir: PathBuf,
        /// place, uav, gateway or orchestrator.
        role: String,
        /// TX,TY for a place agent, the id of a UAV, the host of a gateway.
        which: Option<String>,
    },
    /// Write the replay page RUN_DIR/view.html (one self-contained file) from the folder's
    /// files; also of an interrupted run's folder, and then the page says it is incomplete.
    View {
        /// The run folder.
        run_dir: PathBuf,
    },
    /// List this user's live multi-process runs: name, orchestrator pid, scenario, step,
    /// steps/s, tiles and run folder.
    Ps,
    /// Stop the live run NAME cleanly, as Ctrl-C would (its folder keeps every recorded step).
    Stop {
        /// The run's name (as `orchestrator ps` lists it).
        name: String,
        /// Seconds to wait for the run to end.
        #[arg(long, default_value_t = 30)]
        wait_s: u64,
    },
    /// Print the iceoryx2 configuration of run RUN_NAME (its prefix and root path), so that
    /// iceoryx2's own tools see it: `iox2 service list` reads `config/iceoryx2.toml` of the
    /// folder it runs in.
    Iox2Config {
        /// The run's name (`--run-name`, `orchestrator ps`).
        run_name: String,
        /// Which host of a run over several (0: the orchestrator's).
        #[arg(long, default_value_t = 0)]
        host: u16,
        /// Write DIR/config/iceoryx2.toml instead of printing it.
        #[arg(long)]
        write: Option<PathBuf>,
    },
}

#[derive(clap::Args)]
struct BenchArgs {
    /// Preset or TOML file (ignored with --suite).
    #[arg(long, default_value = "paper-100")]
    scenario: String,
    #[arg(long, default_value = "4x4")]
    tiles: String,
    #[arg(long, default_value_t = 2000)]
    steps: u32,
    #[arg(long)]
    seed: Option<u64>,
    /// Multi-process runs per case.
    #[arg(long, default_value_t = 3)]
    runs: usize,
    /// The three cases with targets: paper-100 4x4, paper-50 2x2, nav-100 4x4.
    #[arg(long)]
    suite: bool,
    /// The scale case, swarm-200 over 1000 steps on 2x2, 4x4 and 8x8 tiles (target: 200
    /// steps/s on 8x8), with a table of how the run grows.
    #[arg(long, conflicts_with = "suite")]
    scale: bool,
    /// The case on one host and on N hosts (a gateway each, Zenoh over loopback), side by
    /// side: steps/s, what crosses hosts per step, the latency of a hop.
    #[arg(long, default_value_t = 1, conflicts_with_all = ["suite", "scale"])]
    hosts: u16,
    /// Keep the run folders here (otherwise a temporary folder, removed).
    #[arg(long)]
    keep: Option<PathBuf>,
    /// The scheduling policy of the multi-process runs (see `run --help`).
    #[arg(long, value_enum, default_value_t = orchestrator::runtime::config::SchedArg::Batch)]
    sched: orchestrator::runtime::config::SchedArg,
    /// The case under every scheduling policy, side by side (other, batch, and fifo where
    /// this process may use it): --runs rounds, the policies alternating in each.
    #[arg(long, conflicts_with_all = ["suite", "scale", "hosts", "sched"])]
    compare_sched: bool,
    /// The built wake-up ceiling (`msgs/examples/wake_ceiling.rs`): run with ports after every
    /// multi-process run, with the case's tiles and UAVs (its payloads have swarm-200's
    /// sizes, whatever the scenario), to print `run / ceiling` pair by pair (`bench.sh
    /// --scale` passes it).
    #[arg(long, conflicts_with = "compare_sched")]
    ceiling: Option<PathBuf>,
    /// Steps of each ceiling measurement.
    #[arg(long, default_value_t = 2000, requires = "ceiling")]
    ceiling_steps: u32,
}

#[derive(clap::Args)]
struct SweepArgs {
    /// Preset name (paper-50, paper-100) or a TOML scenario file.
    #[arg(long, default_value = "paper-50")]
    scenario: String,
    /// A parameter and its values, e.g. p_random=0,0.1,0.2,0.4 (repeatable; at most two
    /// with more than one value; one value = a fixed setting).
    #[arg(long = "param", required = true)]
    params: Vec<String>,
    /// Seeds 1..=N for every combination.
    #[arg(long, default_value_t = 1)]
    seeds: u32,
    /// The sweep folder (default runs/sweep-<scenario>-<keys>).
    #[arg(long)]
    out: Option<PathBuf>,
    /// Runs at a time (default: the number of cores).
    #[arg(long)]
    jobs: Option<usize>,
    /// Override the number of steps of every run.
    #[arg(long)]
    steps: Option<u32>,
    /// pheromone or exhaustive, for every run.
    #[arg(long)]
    strategy: Option<String>,
    /// Write into a non-empty sweep folder, overwriting its runs.
    #[arg(long)]
    force: bool,
    /// No line per finished run.
    #[arg(long)]
    quiet: bool,
}

/// mimalloc: glibc's allocator costs about a tenth of a place agent's CPU (many small message
/// vectors; docs/PERFORMANCE.md, "What was tried").
#[global_allocator]
static ALLOC: mimalloc::MiMalloc = mimalloc::MiMalloc;

fn main() -> ExitCode {
    msgs::ipc::process_setup();
    let cli = Cli::parse();
    match command(cli.cmd) {
        Ok(verdict) => verdict,
        Err(e) => {
            eprintln!("error: {e:#}");
            ExitCode::from(msgs::exit::exit_code(e.as_ref()))
        }
    }
}

/// How a command ended: its verdict (success, or 1 where it says a run folder differs), or
/// the error that stopped it, whose type says the exit code (`msgs::exit`: 2 for bad input,
/// 1 otherwise).
type Outcome = anyhow::Result<ExitCode>;

fn command(cmd: Cmd) -> Outcome {
    match cmd {
        Cmd::Run(raw) => run(*raw),
        Cmd::PlanAgents(raw) => {
            let o = (*raw).check().map_err(BadInput::new)?;
            print!("{}", orchestrator::runtime::run::agent_plan(&o));
            Ok(ExitCode::SUCCESS)
        }
        Cmd::PaperPlan { seeds, steps_100, lose_at } => paper_plan(seeds, steps_100, lose_at),
        Cmd::Scenario { name } => {
            print!("{}", msgs::Scenario::load(&name)?.to_toml());
            Ok(ExitCode::SUCCESS)
        }
        Cmd::Summary { run_dir, pids } => summary(&run_dir, &pids),
        Cmd::ChaosReport { chaos, reference } => chaos_report(&chaos, &reference),
        Cmd::NavCompare { scenario, seeds, first_seed, params, jobs } => nav_compare(scenario, seeds, first_seed, params, jobs),
        Cmd::NavStudy { kinds, models, seeds, steps, out, jobs } => nav_study(kinds, models, seeds, steps, out, jobs),
        Cmd::Sweep(a) => sweep(a),
        Cmd::Report { dir } => report_result(orchestrator::analysis::report::write_report(&dir).map(|p| p.display().to_string())),
        Cmd::Fig7Steps { run_dir } => report_result(orchestrator::analysis::report::fig7_steps(&run_dir)),
        Cmd::Plot { run_dir } => redraw(&run_dir, true),
        Cmd::View { run_dir } => redraw(&run_dir, false),
        Cmd::Pid { run_dir, role, which } => {
            use orchestrator::analysis::agents;
            let found = agents::Who::parse(&role, which.as_deref()).and_then(|who| agents::live_pid_of(&run_dir, &who));
            match found {
                Ok(pid) => {
                    println!("{pid}");
                    Ok(ExitCode::SUCCESS)
                }
                Err(e) if e.is_bad_input() => Err(BadInput::new(e).into()),
                Err(e) => Err(failure(e)),
            }
        }
        Cmd::Bench(a) => bench_command(a),
        Cmd::Ps => {
            let runs = orchestrator::runtime::status::live_runs().map_err(failure)?;
            if runs.is_empty() {
                println!("no live runs");
            } else {
                print!("{}", orchestrator::runtime::status::table(&runs));
            }
            Ok(ExitCode::SUCCESS)
        }
        Cmd::Stop { name, wait_s } => match orchestrator::runtime::status::stop(&name, std::time::Duration::from_secs(wait_s)) {
            Ok(s) => {
                println!(
                    "stopped run {} (orchestrator pid {}) near step {} of {}; its folder {} holds every recorded step",
                    s.run, s.pid, s.step, s.steps, s.out
                );
                Ok(ExitCode::SUCCESS)
            }
            Err(e) if e.is_bad_input() => Err(BadInput::new(e).into()),
            Err(e) => Err(failure(e)),
        },
        Cmd::Iox2Config { run_name, host, write } => iox2_config(&run_name, host, write.as_deref()),
        Cmd::Watch { run_name, port, wait_s } => {
            let o = orchestrator::watch::WatchOptions { run_name, port, wait: std::time::Duration::from_secs(wait_s) };
            match orchestrator::watch::watch(&o) {
                Ok(()) => Ok(ExitCode::SUCCESS),
                Err(e @ orchestrator::watch::WatchError::BadName(_)) => Err(BadInput::new(e).into()),
                Err(e) => Err(failure(e)),
            }
        }
    }
}

/// `orchestrator iox2-config RUN_NAME [--host H] [--write DIR]`.
fn iox2_config(run_name: &str, host: u16, write: Option<&std::path::Path>) -> Outcome {
    msgs::service::check_run_name(run_name).map_err(BadInput::new)?;
    if host >= msgs::hosts::MAX_HOSTS {
        return Err(BadInput::new(format!("--host {host}: a host is a number from 0 to {}", msgs::hosts::MAX_HOSTS - 1)).into());
    }
    let cfg = msgs::ipc::run_config_on(run_name, host).map_err(failure)?;
    let text = format!(
        "# iceoryx2 configuration of swarm run `{run_name}`, host {host} (orchestrator iox2-config)\n{}",
        toml::to_string(&cfg).map_err(|e| failure(format!("writing the configuration as TOML: {e}")))?
    );
    match write {
        None => print!("{text}"),
        Some(dir) => {
            let p = dir.join("config").join("iceoryx2.toml");
            std::fs::create_dir_all(p.parent().expect("a parent")).map_err(|e| BadInput::new(format!("{}: {e}", dir.display())))?;
            std::fs::write(&p, text).map_err(|e| BadInput::new(format!("writing {}: {e}", p.display())))?;
            println!("{} (run iox2 in {} to see run `{run_name}`: cd {} && iox2 service list)", p.display(), dir.display(), dir.display());
        }
    }
    Ok(ExitCode::SUCCESS)
}

/// A failure whose message names its cause, told as that one line (exit 1).
fn failure(e: impl std::fmt::Display) -> anyhow::Error {
    anyhow::anyhow!("{e}")
}

/// `orchestrator run`: bad options exit 2 before anything is written; so does a run name or
/// folder in use, or a folder it may not write.
fn run(raw: RawRunOptions) -> Outcome {
    let opts = raw.check().map_err(BadInput::new)?;
    let summary = orchestrator::run(&opts)?;
    println!("{}", orchestrator::runtime::run::short_summary(&summary, &opts.out));
    Ok(ExitCode::SUCCESS)
}

fn paper_plan(seeds: u32, steps_100: u32, lose_at: u32) -> Outcome {
    if let Some((flag, v)) = [("--seeds", seeds), ("--steps-100", steps_100), ("--lose-at", lose_at)].into_iter().find(|(_, v)| *v == 0) {
        return Err(BadInput::new(format!("{flag} {v}: must be at least 1")).into());
    }
    let o = orchestrator::paper::PlanOptions { seeds, steps_100, lose_at };
    print!("{}", orchestrator::paper::render(&orchestrator::paper::plan(o)));
    Ok(ExitCode::SUCCESS)
}

/// `orchestrator sweep`: exit 2 for bad input (nothing written), 1 if a run fails.
fn sweep(a: SweepArgs) -> Outcome {
    use orchestrator::experiments::sweep;
    let keys: Vec<&str> = a.params.iter().map(|p| p.split('=').next().unwrap_or("").trim()).collect();
    let base = std::path::Path::new(&a.scenario).file_stem().map(|s| s.to_string_lossy().into_owned()).unwrap_or_default();
    let req = sweep::SweepRequest {
        out: a.out.unwrap_or_else(|| PathBuf::from(format!("runs/sweep-{base}-{}", keys.join("-")))),
        scenario: a.scenario,
        params: a.params,
        seeds: a.seeds,
        jobs: a.jobs.unwrap_or_else(|| std::thread::available_parallelism().map_or(1, |n| n.get())),
        steps: a.steps,
        strategy: a.strategy,
        force: a.force,
    };
    let plan = sweep::plan(&req).map_err(BadInput::new)?;
    let started = std::time::Instant::now();
    let n = plan.points.len();
    let count = std::sync::atomic::AtomicUsize::new(0);
    let quiet = a.quiet;
    let done = |_: usize, r: &sweep::Row| {
        let k = count.fetch_add(1, std::sync::atomic::Ordering::SeqCst) + 1;
        if !quiet {
            let all = r.first_all_found_step.map_or("never".to_string(), |s| s.to_string());
            eprintln!("[{k}/{n}] {}: all found {all}, coverage {:.3}", r.folder, r.final_coverage);
        }
    };
    sweep::prepare_out(&plan.out, req.force)?;
    let rows = sweep::run_all(&plan, &done)?;
    let title = format!("sweep of {}: {} runs", base, rows.len());
    let (csv, png) = sweep::write_outputs(&plan, &rows, &title)?;
    let secs = started.elapsed().as_secs_f64();
    println!("{n} runs in {secs:.1} s on {} threads -> {} and {}", plan.jobs.min(n), csv.display(), png.display());
    Ok(ExitCode::SUCCESS)
}

/// Print what a report command made; exit 2 for bad input, 1 if writing failed.
fn report_result(r: Result<String, orchestrator::analysis::report::ReportError>) -> Outcome {
    match r {
        Ok(s) => {
            println!("{s}");
            Ok(ExitCode::SUCCESS)
        }
        Err(e) if e.is_input() => Err(BadInput::new(e).into()),
        Err(e) => Err(failure(e)),
    }
}

/// Rewrite a complete run folder's pictures (`orchestrator plot`: `plots/` and `view.html`;
/// `orchestrator view`: `view.html` alone, also of an incomplete folder, which stays
/// unmarked and whose page says so): `complete.json` is removed first and written
/// again last, so a redraw that fails while writing leaves the folder marked incomplete. A
/// missing, incomplete or malformed run folder is bad input, found before anything is
/// written: the folder stays as it was. Exit 1 if the pictures cannot be written.
fn redraw(dir: &std::path::Path, plots: bool) -> Outcome {
    use orchestrator::analysis::{folder, run_plots, view};
    use orchestrator::schema::mark_complete;
    if !dir.is_dir() {
        return Err(BadInput::new(format!("{} is not a folder", dir.display())).into());
    }
    if !plots && !folder::is_complete(dir) {
        // an interrupted run (Ctrl-C, a failure) can be looked at: the page says it is
        // incomplete, and the folder stays unmarked
        return match view::write_view(dir, true) {
            Ok(p) => {
                println!(
                    "{} ({} bytes; an incomplete run folder, and the page says so)",
                    p.display(),
                    std::fs::metadata(&p).map(|m| m.len()).unwrap_or(0)
                );
                Ok(ExitCode::SUCCESS)
            }
            Err(e @ view::ViewError::Write { .. }) => Err(failure(e)),
            Err(e) => Err(BadInput::new(e).into()),
        };
    }
    folder::check_complete(dir).map_err(BadInput::new)?;
    let marker = dir.join(orchestrator::schema::COMPLETE);
    std::fs::remove_file(&marker).map_err(|e| anyhow::anyhow!("removing {}: {e}", marker.display()))?;
    // bad input: nothing was written, so the folder is as complete as it was
    let unchanged = |e: BadInput| -> anyhow::Error {
        if let Err(m) = mark_complete(dir) {
            eprintln!("error: {m}");
        }
        e.into()
    };
    if plots {
        match run_plots::write_run_plots(dir) {
            Ok(files) => println!("{} plots in {}", files.len(), dir.join("plots").display()),
            Err(e @ run_plots::PlotError::Folder(_)) => return Err(unchanged(BadInput::new(e))),
            Err(e) => return Err(failure(e)),
        }
    }
    match view::write_view(dir, false) {
        Ok(p) => println!("{} ({} bytes)", p.display(), std::fs::metadata(&p).map(|m| m.len()).unwrap_or(0)),
        Err(e @ view::ViewError::Write { .. }) => return Err(failure(e)),
        Err(e) => return Err(unchanged(BadInput::new(e))),
    }
    mark_complete(dir).map_err(failure)?;
    Ok(ExitCode::SUCCESS)
}

/// `orchestrator summary RUN_DIR [--pids P,...]` (the end of run.sh).
fn summary(dir: &std::path::Path, pids: &[u32]) -> Outcome {
    use orchestrator::analysis::folder;
    let s = folder::read_summary(dir).map_err(BadInput::new)?;
    println!("{}", s.one_line());
    if !folder::is_complete(dir) {
        eprintln!("warning: {} is an incomplete run folder (no complete.json)", dir.display());
    }
    if !pids.is_empty() {
        if let Ok(a) = folder::read_agents(dir) {
            let theirs: std::collections::BTreeSet<u32> = a.agents.iter().map(|x| x.pid).collect();
            let ours: std::collections::BTreeSet<u32> = pids.iter().copied().collect();
            // pids started by the orchestrator are the replacements of agents that died
            let restarts = match &s.runtime {
                Some(orchestrator::schema::Runtime::MultiProcess(m)) => m.restarts as usize,
                _ => 0,
            };
            if theirs.difference(&ours).count() > restarts || theirs.intersection(&ours).count() + restarts < ours.len() {
                eprintln!(
                    "  warning: agents.json pids differ from the ones started here ({} foreign, {} missing)",
                    theirs.difference(&ours).count(),
                    ours.difference(&theirs).count()
                );
            }
        }
    }
    Ok(ExitCode::SUCCESS)
}

/// `orchestrator chaos-report`: exit 1 if the folders differ, 2 if one cannot be read.
fn chaos_report(chaos: &std::path::Path, reference: &std::path::Path) -> Outcome {
    use orchestrator::analysis::{equal, folder};
    let s = folder::read_summary(chaos).map_err(BadInput::new)?;
    let Some(orchestrator::schema::Runtime::MultiProcess(rt)) = s.runtime else {
        return Err(BadInput::new(format!("{}: no multi-process runtime figures in summary.json", chaos.display())).into());
    };
    let med = |v: &[f64]| orchestrator::stats::median(v).unwrap_or(f64::NAN);
    let worst = |v: &[f64]| v.iter().cloned().fold(f64::NAN, f64::max);
    println!("kills                  {} (restarts {})", rt.chaos_kills, rt.restarts);
    if !rt.detection_ms.is_empty() {
        println!("kill -> detection      median {:.0} ms, worst {:.0} ms", med(&rt.detection_ms), worst(&rt.detection_ms));
    }
    if !rt.recovery_ms.is_empty() {
        let all: Vec<i64> = rt.recovery_ms.iter().map(|r| r.round() as i64).collect();
        println!("detection -> resumed   median {:.0} ms, worst {:.0} ms, all {all:?}", med(&rt.recovery_ms), worst(&rt.recovery_ms));
    }
    println!("multi-process steps/s  {:.0} with the kills", rt.steps_per_s);
    match (equal::differences(reference, chaos), equal::compared(reference)) {
        (Ok(d), Ok(n)) if d.is_empty() => {
            println!("run folders identical  yes ({n} files compared)");
            Ok(ExitCode::SUCCESS)
        }
        (Ok(d), Ok(n)) => {
            println!("run folders identical  NO: {} ({n} files compared)", d.join(", "));
            Ok(ExitCode::from(1))
        }
        (Err(e), _) | (_, Err(e)) => Err(BadInput::new(e).into()),
    }
}

/// The summary table `bench` prints after its cases.
enum Table {
    None,
    Growth,
    Hosts,
}

/// `orchestrator bench`: exit 2 for bad input, 1 if a run fails or a folder differs.
fn bench_command(a: BenchArgs) -> Outcome {
    use orchestrator::experiments::bench::{self, Case};
    if a.runs == 0 {
        return Err(BadInput::new(format!("--runs must be at least 1, not {}", a.runs)).into());
    }
    let (sched, hosts) = (a.sched, a.hosts);
    let case = |hosts| Case { scenario: a.scenario.clone(), tiles: a.tiles.clone(), steps: a.steps, seed: a.seed, hosts, sched };
    let with_sched = |cases: Vec<(Case, Option<f64>)>| cases.into_iter().map(|(c, t)| (Case { sched, ..c }, t)).collect::<Vec<_>>();
    if a.compare_sched {
        return bench_policies(&case(1), a.runs, a.keep);
    }
    let (cases, table) = if a.suite {
        (with_sched(bench::suite().into_iter().map(|(c, t)| (c, Some(t))).collect()), Table::None)
    } else if a.scale {
        (with_sched(bench::scale()), Table::Growth)
    } else if hosts > 1 {
        (vec![(case(1), None), (case(hosts), None)], Table::Hosts)
    } else {
        (vec![(case(1), None)], Table::None)
    };
    let ceiling = match a.ceiling {
        Some(exe) if !exe.is_file() => return Err(BadInput::new(format!("--ceiling {}: no such file", exe.display())).into()),
        Some(_) if a.ceiling_steps == 0 => return Err(BadInput::new("--ceiling-steps must be at least 1, not 0").into()),
        Some(exe) => Some(bench::Ceiling { exe, steps: a.ceiling_steps }),
        None => None,
    };
    bench(cases, a.runs, table, a.keep, ceiling)
}

/// `bench --compare-sched`: one case under each policy this process may use.
fn bench_policies(case: &orchestrator::experiments::bench::Case, runs: usize, keep: Option<PathBuf>) -> Outcome {
    use orchestrator::experiments::bench;
    use orchestrator::runtime::config::SchedArg;
    let mut policies = vec![SchedArg::Other, SchedArg::Batch];
    if msgs::ipc::may_use(msgs::Sched::Fifo) {
        policies.push(SchedArg::Fifo);
    } else {
        println!("(fifo left out: this process may not use real-time scheduling; see `ulimit -r`)");
    }
    let (dir, remove) = bench::work_dir(keep.as_deref())?;
    let result = bench::measure_policies(case, &policies, runs, &dir);
    if remove {
        let _ = std::fs::remove_dir_all(&dir);
    }
    let ms = result?;
    for m in &ms {
        println!("{}", bench::render(m, None));
    }
    println!("{}", bench::policies_table(&ms));
    if ms.iter().all(|m| m.diffs.iter().all(|d| d.is_empty())) {
        Ok(ExitCode::SUCCESS)
    } else {
        eprintln!("error: a multi-process run folder differs from the in-process one");
        Ok(ExitCode::from(1))
    }
}

fn bench(
    cases: Vec<(orchestrator::experiments::bench::Case, Option<f64>)>,
    runs: usize,
    table: Table,
    keep: Option<PathBuf>,
    ceiling: Option<orchestrator::experiments::bench::Ceiling>,
) -> Outcome {
    use orchestrator::experiments::bench;
    let (dir, remove) = bench::work_dir(keep.as_deref())?;
    let mut ok = true;
    let mut measured = Vec::new();
    for (i, (case, target)) in cases.iter().enumerate() {
        match bench::measure(case, runs, &dir.join(format!("case-{i}")), ceiling.as_ref()) {
            Ok(m) => {
                ok &= m.diffs.iter().all(|d| d.is_empty());
                println!("{}", bench::render(&m, *target));
                measured.push(m);
            }
            Err(e) => {
                if remove {
                    let _ = std::fs::remove_dir_all(&dir);
                }
                return Err(e);
            }
        }
    }
    match table {
        Table::Growth => println!("{}", bench::growth(&measured)),
        Table::Hosts => println!("{}", bench::hosts_table(&measured)),
        Table::None => {}
    }
    if ceiling.is_some() {
        println!("{}", bench::ceiling_table(&measured));
        println!("where a step's CPU goes (medians; start-up left out; the model alone is the in-process run of the same tiling):");
        println!("{}", bench::cpu_table(&measured));
    }
    if remove {
        let _ = std::fs::remove_dir_all(&dir);
    } else {
        println!("run folders kept in {}", dir.display());
    }
    Ok(if ok { ExitCode::SUCCESS } else { ExitCode::from(1) })
}

/// `orchestrator nav-study`: exit 2 for bad input, 1 if a run or a file fails.
fn nav_study(kinds: Option<String>, models: Option<String>, seeds: u64, steps: u32, out: PathBuf, jobs: Option<usize>) -> Outcome {
    use orchestrator::experiments::nav_study;
    let jobs = jobs.unwrap_or_else(|| std::thread::available_parallelism().map_or(1, |n| n.get()));
    let req = nav_study::StudyRequest { kinds, models, seeds, steps, jobs };
    let (kinds, models) = req.check().map_err(BadInput::new)?;
    let rows = nav_study::study(&kinds, &models, seeds, steps, jobs).map_err(anyhow::Error::msg)?;
    print!("{}", nav_study::render(&rows));
    let title = format!("Navigation study: {} map kinds x {} models x {seeds} seeds, step limit {steps}", kinds.len(), models.len());
    let p = nav_study::write(&out, &rows, &title, steps)?;
    println!("-> {}", p.display());
    Ok(ExitCode::SUCCESS)
}

/// `orchestrator nav-compare`: exit 2 for bad input.
fn nav_compare(scenario: String, seeds: u64, first_seed: u64, params: Vec<String>, jobs: Option<usize>) -> Outcome {
    let s = msgs::Scenario::load(&scenario).and_then(|s| orchestrator::runtime::config::apply_params(s, &params))?;
    if !s.navigates() {
        return Err(BadInput::new(format!("scenario `{}` does not navigate (mission = detect)", s.name)).into());
    }
    if seeds < 1 || first_seed.checked_add(seeds - 1).is_none_or(|last| last > msgs::scenario::MAX_SEED) {
        let max = msgs::scenario::MAX_SEED;
        return Err(
            BadInput::new(format!("--seeds {seeds} from --first-seed {first_seed}: at least 1 seed, the last at most {max}")).into()
        );
    }
    let jobs = jobs.unwrap_or_else(|| std::thread::available_parallelism().map_or(1, |n| n.get()));
    let rows = orchestrator::experiments::compare::compare(&s, first_seed, seeds, jobs);
    print!("{}", orchestrator::experiments::compare::render(&s, &rows));
    Ok(ExitCode::SUCCESS)
}
