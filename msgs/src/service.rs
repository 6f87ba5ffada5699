//! Service names, built in one place. Every run has its own iceoryx2 prefix (see
//! [`iox_prefix`]), so the names themselves need not carry the run.

use crate::grid::TileId;

/// The iceoryx2 file-name prefix of a run: `iox2_<run>_`. Only `[A-Za-z0-9_-]` survive.
pub fn iox_prefix(run: &str) -> String {
    let clean: String = run.chars().map(|c| if c.is_ascii_alphanumeric() || c == '-' || c == '_' { c } else { '_' }).collect();
    format!("iox2_{clean}_")
}

/// Check a run name (the iceoryx2 namespace): 1 to 64 of `[A-Za-z0-9_-]`, so that it is a
/// valid file-name prefix as it stands and two names never map to one prefix.
pub fn check_run_name(name: &str) -> Result<String, String> {
    let ok = !name.is_empty() && name.len() <= 64 && name.chars().all(|c| c.is_ascii_alphanumeric() || c == '_' || c == '-');
    if ok {
        Ok(name.to_string())
    } else {
        Err(format!("`{name}`: a run name is 1 to 64 letters, digits, '_' or '-'"))
    }
}

/// Request-response: agents ask the orchestrator for the run configuration.
pub fn config() -> String {
    "swarm/config".into()
}
/// Publish-subscribe: the orchestrator's [`crate::Control`] (history 1).
pub fn control() -> String {
    "swarm/control".into()
}
/// Publish-subscribe: every place agent's [`crate::StepReport`] to the orchestrator.
pub fn reports() -> String {
    "swarm/reports".into()
}
/// Event: wakes the orchestrator.
pub fn orchestrator_event() -> String {
    "swarm/orchestrator".into()
}
/// Request-response: UAVs to the place agent of tile `t`.
pub fn tile_requests(t: TileId) -> String {
    format!("swarm/tile/{t}/requests")
}
/// Publish-subscribe: tile `t`'s [`crate::ToNeighbours`] (moves and strips) to its neighbours.
pub fn tile_neighbours(t: TileId) -> String {
    format!("swarm/tile/{t}/neighbours")
}
/// Publish-subscribe: how far the place agent of tile `t` has published ([`crate::progress`]).
pub fn tile_progress(t: TileId) -> String {
    format!("swarm/tile/{t}/progress")
}
/// Event: wakes the place agent of tile `t`.
pub fn tile_event(t: TileId) -> String {
    format!("swarm/tile/{t}")
}
/// Event: wakes UAV `k`.
pub fn uav_event(k: u16) -> String {
    format!("swarm/uav/{k}")
}
/// Publish-subscribe: the leader's [`crate::Beacon`] to every follower (its own radio;
/// history kept for followers that join late).
pub fn leader_beacon() -> String {
    "swarm/leader".into()
}
/// Event: wakes the followers when the leader has published.
pub fn leader_event() -> String {
    "swarm/leader/event".into()
}
/// Publish-subscribe: the orchestrator's [`crate::view::ViewFrame`] per merged step and per
/// supervision tick, for watchers (`orchestrator watch`); lossy by design.
pub fn view() -> String {
    "swarm/view".into()
}
/// Publish-subscribe: the whole map's fields ([`crate::view::ViewFields`]) for watchers, now and then.
pub fn view_fields() -> String {
    "swarm/view/fields".into()
}
/// Event: wakes the watchers after a view frame.
pub fn view_event() -> String {
    "swarm/view/event".into()
}
