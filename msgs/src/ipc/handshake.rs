//! A process's start in its run: the run token, the hello that fetches the run's
//! configuration, and the hello that says the process is ready.

use super::{Bus, Client, IpcError};
use crate::service;
use std::time::{Duration, Instant};

/// The environment variable that carries a run's secret from its launcher to its agents.
pub const TOKEN_VAR: &str = "SWARM_RUN_TOKEN";

/// This process's run token: `SWARM_RUN_TOKEN`, or 0 (no launcher gave one: an impostor).
pub fn run_token() -> u64 {
    std::env::var(TOKEN_VAR).ok().and_then(|v| v.trim().parse().ok()).unwrap_or(0)
}

/// A fresh run token (never 0), from the kernel's random source.
pub fn new_run_token() -> u64 {
    use std::io::Read;
    let mut b = [0u8; 8];
    let ok = std::fs::File::open("/dev/urandom").and_then(|mut f| f.read_exact(&mut b)).is_ok();
    let t = if ok { u64::from_le_bytes(b) } else { (std::process::id() as u64) << 32 ^ Instant::now().elapsed().as_nanos() as u64 };
    t.max(1)
}

/// Say hello to the orchestrator of the bus's run and receive the run's configuration.
/// The config service has no event of its own, so this start-up exchange polls with
/// growing naps (at most 20 ms); it happens once per process.
/// The client is returned for [`announce_ready`].
pub fn fetch_config(
    bus: &Bus,
    role: crate::Role,
    wait: Duration,
) -> Result<(crate::RunConfig, Client<crate::Hello, crate::RunConfig>), IpcError> {
    let client = bus.config_client(wait)?;
    let hello = crate::Hello { role, pid: std::process::id(), ready: false, token: run_token() };
    let mut reply = client.request(bus.run, &hello)?;
    let start = Instant::now();
    let mut sent = start;
    let mut nap = Duration::from_micros(200);
    loop {
        match reply.receive(bus.run)? {
            // iceoryx2 delivers a response by connection slot, and a slot of an agent that
            // died can be this one's by now (docs/upstream-iceoryx2-response-slot.md): a
            // restarted UAV's configuration, meant for another, is dropped and asked again
            Some(Ok(cfg)) if !configures(&cfg, role) => {
                tracing::warn!(?role, resume = ?cfg.resume.map(|(step, s)| (step, s.uav)), "dropped a configuration meant for another agent");
            }
            Some(cfg) => {
                drop(reply);
                return Ok((cfg?, client));
            }
            None => {}
        }
        if start.elapsed() > wait {
            return Err(IpcError::Timeout { name: service::config_name().into(), waited: start.elapsed() });
        }
        // The service exists before the orchestrator's server port does: a hello sent in
        // between reaches nobody. Unanswered, it is sent again (the orchestrator answers a
        // repeated hello of the same process like the first).
        if sent.elapsed() > HELLO_RESEND {
            drop(reply);
            reply = client.request(bus.run, &hello)?;
            sent = Instant::now();
        }
        std::thread::sleep(nap);
        nap = (nap * 2).min(Duration::from_millis(20));
    }
}

/// Whether `cfg` can be the answer to `role`'s hello: a UAV resumes only its own state.
fn configures(cfg: &crate::RunConfig, role: crate::Role) -> bool {
    match (role, cfg.resume) {
        (crate::Role::Uav(k), Some((_, state))) => state.uav == k,
        _ => true,
    }
}

/// How long a hello waits for its answer before it is sent again.
const HELLO_RESEND: Duration = Duration::from_millis(500);

/// Tell the orchestrator that every port of this agent is open.
pub fn announce_ready(client: &Client<crate::Hello, crate::RunConfig>, bus: &Bus, role: crate::Role) -> Result<(), IpcError> {
    drop(client.request(bus.run, &crate::Hello { role, pid: std::process::id(), ready: true, token: run_token() })?);
    Ok(())
}
