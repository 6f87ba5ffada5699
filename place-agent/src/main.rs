//! `place-agent`: one process per tile. Parses the command line, sets up tracing, runs.

use clap::Parser;
use std::process::ExitCode;
use std::time::Duration;

#[derive(Parser)]
#[command(name = "place-agent", version, about = "A place agent: the pheromone memory of one tile of the map")]
struct Cli {
    /// The run to join (its iceoryx2 namespace).
    #[arg(long, value_parser = msgs::service::check_run_name)]
    run: String,
    /// The tile to own, as TX,TY.
    #[arg(long, value_parser = parse_tile)]
    tile: msgs::TileId,
    /// How long to look for the run's orchestrator, in milliseconds (a loaded machine
    /// starting 165 processes can take seconds to get to it).
    #[arg(long, default_value_t = 10_000)]
    connect_timeout_ms: u64,
}

fn parse_tile(s: &str) -> Result<msgs::TileId, String> {
    let (a, b) = s.split_once(',').ok_or_else(|| format!("`{s}`: expected TX,TY"))?;
    let a: u16 = a.trim().parse().map_err(|_| format!("`{s}`: TX must be a small non-negative integer"))?;
    let b: u16 = b.trim().parse().map_err(|_| format!("`{s}`: TY must be a small non-negative integer"))?;
    Ok(msgs::TileId::new(a, b))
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
    let args = place_agent::agent::AgentArgs {
        run: cli.run.clone(),
        tile: cli.tile,
        connect_timeout: Duration::from_millis(cli.connect_timeout_ms),
    };
    // a member of the run while its node lives: the last process out removes the run's files
    let member = match msgs::ipc::Member::join(&run) {
        Ok(m) => m,
        Err(e) => {
            eprintln!("place-agent: error: {e}");
            return ExitCode::from(msgs::exit::FAILURE);
        }
    };
    let result = place_agent::agent::run(args);
    drop(member);
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("place-agent: error: {e:#}");
            ExitCode::from(msgs::exit::exit_code(e.as_ref()))
        }
    }
}
