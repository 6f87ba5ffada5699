//! `uav-agent`: one process per UAV. Parses the command line, sets up tracing, runs.

use clap::Parser;
use std::process::ExitCode;
use std::time::Duration;

#[derive(Parser)]
#[command(name = "uav-agent", version, about = "A UAV: senses, decides and moves, talking only to its place agent")]
struct Cli {
    /// The run to join (its iceoryx2 namespace).
    #[arg(long, value_parser = msgs::service::check_run_name)]
    run: String,
    /// The UAV's id (its index in the scenario).
    #[arg(long)]
    id: u16,
    /// How long to look for the run's orchestrator, in milliseconds (a loaded machine
    /// starting 165 processes can take seconds to get to it).
    #[arg(long, default_value_t = 10_000)]
    connect_timeout_ms: u64,
    /// How long a query may wait for its window, in milliseconds.
    #[arg(long, default_value_t = 5000)]
    request_timeout_ms: u64,
}

/// mimalloc: glibc's allocator costs about a tenth of a place agent's CPU (many small message
/// vectors; docs/PERFORMANCE.md, "What was tried").
#[global_allocator]
static ALLOC: msgs::alloc::Counting<mimalloc::MiMalloc> = msgs::alloc::Counting::new(mimalloc::MiMalloc);

fn main() -> ExitCode {
    msgs::alloc::install(|| ALLOC.count());
    msgs::ipc::process_setup();
    let cli = Cli::parse();
    let run = cli.run.clone();
    let args = uav_agent::agent::AgentArgs {
        run: cli.run.clone(),
        id: cli.id,
        connect_timeout: Duration::from_millis(cli.connect_timeout_ms),
        request_timeout: Duration::from_millis(cli.request_timeout_ms),
    };
    // a member of the run while its node lives: the last process out removes the run's files
    let member = match msgs::ipc::Member::join(&run) {
        Ok(m) => m,
        Err(e) => {
            eprintln!("uav-agent: error: {e}");
            return ExitCode::from(msgs::exit::FAILURE);
        }
    };
    let result = uav_agent::agent::run(args);
    drop(member);
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("uav-agent: error: {e:#}");
            ExitCode::from(msgs::exit::exit_code(e.as_ref()))
        }
    }
}
