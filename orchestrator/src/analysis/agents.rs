//! `orchestrator pid DIR ROLE [WHICH]`: the pid of one process of a running multi-process
//! run, from its folder's `agents.json` (what `launch-scripts/kill-agent.sh` kills).

use crate::schema::{AgentKind, Agents};
use std::path::{Path, PathBuf};

/// A process of a run, as a user names it.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Who {
    Place(String),
    Uav(u16),
    Gateway(u16),
    Orchestrator,
}

impl Who {
    /// `place TX,TY`, `uav K`, `gateway H` or `orchestrator`.
    pub fn parse(role: &str, which: Option<&str>) -> Result<Who, AgentsError> {
        let bad = |expected: &'static str| AgentsError::BadWho { role: role.to_string(), which: which.unwrap_or("").to_string(), expected };
        let number = |expected| which.and_then(|w| w.parse::<u16>().ok()).ok_or_else(|| bad(expected));
        match role {
            "place" => {
                let w = which.ok_or_else(|| bad("TX,TY"))?;
                let ok = w.split_once(',').is_some_and(|(a, b)| a.parse::<u16>().is_ok() && b.parse::<u16>().is_ok());
                ok.then(|| Who::Place(w.to_string())).ok_or_else(|| bad("TX,TY"))
            }
            "uav" => number("a UAV id").map(Who::Uav),
            "gateway" => number("a host number").map(Who::Gateway),
            "orchestrator" if which.is_none() => Ok(Who::Orchestrator),
            "orchestrator" => Err(bad("nothing after orchestrator")),
            _ => Err(AgentsError::BadWho {
                role: role.to_string(),
                which: which.unwrap_or("").to_string(),
                expected: "place, uav, gateway or orchestrator",
            }),
        }
    }

    /// The executable this process runs (what a pid must still run to be it).
    pub fn exe(&self) -> &'static str {
        match self {
            Who::Place(_) => "place-agent",
            Who::Uav(_) => "uav-agent",
            Who::Gateway(_) => "gateway",
            Who::Orchestrator => "orchestrator",
        }
    }
}

impl std::fmt::Display for Who {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Who::Place(t) => write!(f, "place {t}"),
            Who::Uav(k) => write!(f, "uav {k}"),
            Who::Gateway(h) => write!(f, "gateway {h}"),
            Who::Orchestrator => write!(f, "orchestrator"),
        }
    }
}

#[derive(Debug, thiserror::Error)]
pub enum AgentsError {
    #[error("`{role} {which}`: expected {expected}")]
    BadWho { role: String, which: String, expected: &'static str },
    #[error("{}: not found or unreadable ({source}); is the run multi-process and started?", path.display())]
    Unreadable { path: PathBuf, source: std::io::Error },
    #[error("{}: not an agents.json ({detail})", path.display())]
    Malformed { path: PathBuf, detail: String },
    #[error("no {who} in {}", path.display())]
    Absent { who: Who, path: PathBuf },
    #[error("{who}: pid {pid} is not a running {exe} (found `{found}`): it has ended")]
    Gone { who: Who, pid: u32, exe: &'static str, found: String },
}

impl AgentsError {
    /// A wrong folder or a wrong name, as opposed to a process that has ended.
    pub fn is_bad_input(&self) -> bool {
        !matches!(self, AgentsError::Gone { .. })
    }
}

/// [`pid_of`], and that pid still runs `who`'s binary (not a pid reused since).
pub fn live_pid_of(dir: &Path, who: &Who) -> Result<u32, AgentsError> {
    let pid = pid_of(dir, who)?;
    let found = std::fs::read_link(format!("/proc/{pid}/exe")).map(|p| p.display().to_string()).unwrap_or_default();
    // a binary rebuilt since the process started reads as `... (deleted)`
    let name = Path::new(found.trim_end_matches(" (deleted)")).file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_default();
    if name == who.exe() {
        Ok(pid)
    } else {
        Err(AgentsError::Gone { who: who.clone(), pid, exe: who.exe(), found })
    }
}

/// The pid `agents.json` of run folder `dir` gives `who`.
pub fn pid_of(dir: &Path, who: &Who) -> Result<u32, AgentsError> {
    let path = dir.join("agents.json");
    let text = std::fs::read_to_string(&path).map_err(|source| AgentsError::Unreadable { path: path.clone(), source })?;
    let agents: Agents = serde_json::from_str(&text).map_err(|e| AgentsError::Malformed { path: path.clone(), detail: e.to_string() })?;
    find(&agents, who).ok_or(AgentsError::Absent { who: who.clone(), path })
}

fn find(a: &Agents, who: &Who) -> Option<u32> {
    let hit = |kind: AgentKind, tile: Option<&str>, id: Option<u16>| {
        a.agents
            .iter()
            .find(|x| x.kind == kind && (tile.is_none() || x.tile.as_deref() == tile) && (id.is_none() || x.id == id))
            .map(|x| x.pid)
    };
    match who {
        Who::Orchestrator => Some(a.orchestrator),
        Who::Place(t) => hit(AgentKind::Place, Some(t), None),
        Who::Uav(k) => hit(AgentKind::Uav, None, Some(*k)),
        Who::Gateway(h) => hit(AgentKind::Gateway, None, Some(*h)),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::schema::AgentEntry;

    fn agents() -> Agents {
        let e = |kind, id, tile: Option<&str>, pid| AgentEntry { id, kind, pid, tile: tile.map(String::from) };
        Agents {
            agents: vec![
                e(AgentKind::Gateway, Some(1), None, 7),
                e(AgentKind::Place, None, Some("0,0"), 10),
                e(AgentKind::Place, None, Some("1,0"), 11),
                e(AgentKind::Uav, Some(0), None, 20),
                e(AgentKind::Uav, Some(1), None, 21),
            ],
            orchestrator: 5,
        }
    }

    #[test]
    fn every_role_is_found_by_its_name() {
        let a = agents();
        assert_eq!(find(&a, &Who::Place("1,0".into())), Some(11));
        assert_eq!(find(&a, &Who::Uav(1)), Some(21));
        assert_eq!(find(&a, &Who::Gateway(1)), Some(7));
        assert_eq!(find(&a, &Who::Orchestrator), Some(5));
        // a gateway's id is not a UAV's
        assert_eq!(find(&a, &Who::Gateway(0)), None);
        assert_eq!(find(&a, &Who::Place("2,0".into())), None);
    }

    #[test]
    fn names_are_parsed_and_bad_ones_named() {
        assert_eq!(Who::parse("place", Some("1,2")).unwrap(), Who::Place("1,2".into()));
        assert_eq!(Who::parse("uav", Some("3")).unwrap(), Who::Uav(3));
        assert_eq!(Who::parse("orchestrator", None).unwrap(), Who::Orchestrator);
        for (r, w) in [
            ("place", Some("1")),
            ("place", None),
            ("uav", Some("x")),
            ("gateway", Some("-1")),
            ("tile", Some("1,1")),
            ("orchestrator", Some("1")),
        ] {
            let e = Who::parse(r, w).unwrap_err().to_string();
            assert!(e.contains(r), "{r} {w:?}: {e}");
        }
    }

    #[test]
    fn a_missing_or_malformed_file_is_named() {
        let d = std::env::temp_dir().join(format!("swarm-agents-{}", std::process::id()));
        std::fs::create_dir_all(&d).unwrap();
        let e = pid_of(&d, &Who::Orchestrator).unwrap_err().to_string();
        assert!(e.contains("agents.json"), "{e}");
        std::fs::write(d.join("agents.json"), "{\"agents\": 3}").unwrap();
        assert!(matches!(pid_of(&d, &Who::Orchestrator), Err(AgentsError::Malformed { .. })));
        std::fs::write(d.join("agents.json"), serde_json::to_string(&agents()).unwrap()).unwrap();
        assert_eq!(pid_of(&d, &Who::Uav(0)).unwrap(), 20);
        let _ = std::fs::remove_dir_all(&d);
    }
}
