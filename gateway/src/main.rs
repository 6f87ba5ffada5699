//! `gateway`: one process per host of a run over several hosts. Parses the command line,
//! sets up tracing, runs.

use clap::Parser;
use std::process::ExitCode;
use std::time::Duration;

#[derive(Parser)]
#[command(name = "gateway", version, about = "The gateway of one host: forwards what crosses hosts over Zenoh")]
struct Cli {
    /// The run to join.
    #[arg(long, value_parser = msgs::service::check_run_name)]
    run: String,
    /// This host (0 is the orchestrator's; its gateway is the Zenoh router).
    #[arg(long, value_parser = clap::value_parser!(u16).range(0..msgs::hosts::MAX_HOSTS as i64))]
    host: u16,
    /// The Zenoh endpoint of host 0's gateway, e.g. tcp/10.77.0.1:7447: host 0 listens on
    /// it, every other host connects to it.
    #[arg(long)]
    router: String,
    /// How long to wait for the orchestrator (host 0) or host 0's gateway, in milliseconds.
    #[arg(long, default_value_t = 10_000)]
    connect_timeout_ms: u64,
}

fn main() -> ExitCode {
    msgs::ipc::process_setup();
    let cli = Cli::parse();
    // a member of the run while its node lives: the last process out removes the run's files
    let member = match msgs::ipc::Member::join(&cli.run) {
        Ok(m) => m,
        Err(e) => {
            eprintln!("gateway: error: {e}");
            return ExitCode::from(msgs::exit::FAILURE);
        }
    };
    let args = gateway::GatewayArgs {
        run: cli.run,
        host: cli.host,
        router: cli.router,
        connect_timeout: Duration::from_millis(cli.connect_timeout_ms),
    };
    let result = gateway::run(args);
    drop(member);
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("gateway: error: {e:#}");
            ExitCode::from(msgs::exit::exit_code(e.as_ref()))
        }
    }
}
