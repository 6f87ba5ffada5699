//! The agent processes the orchestrator starts: spawning, reaping, and what `/proc` says
//! of them.

use crate::runtime::config::RunOptions;
use anyhow::{anyhow, bail, Context, Result};
use msgs::ipc;
use msgs::Role;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

/// Children started by this process; all of them are killed and reaped on drop, so no
/// failure path leaves an agent behind.
#[derive(Default)]
pub struct Children {
    pub list: Vec<(Role, Child)>,
}

impl Children {
    pub fn spawn(&mut self, role: Role, mut cmd: Command) -> Result<u32> {
        let child = cmd.spawn().with_context(|| format!("starting {} ({:?})", role_name(role), cmd.get_program()))?;
        let pid = child.id();
        self.list.push((role, child));
        Ok(pid)
    }

    /// The first child that has exited, with its status; it is removed from the list.
    pub fn first_exited(&mut self) -> Option<(Role, u32, std::process::ExitStatus)> {
        for i in 0..self.list.len() {
            if let Ok(Some(st)) = self.list[i].1.try_wait() {
                let (role, c) = self.list.remove(i);
                return Some((role, c.id(), st));
            }
        }
        None
    }

    /// Wait up to `grace` for every child to exit, then kill the rest. Reaps all.
    pub fn finish(&mut self, grace: Duration) {
        let deadline = Instant::now() + grace;
        for (_, c) in &mut self.list {
            loop {
                match c.try_wait() {
                    Ok(Some(_)) => break,
                    Ok(None) if Instant::now() < deadline => std::thread::sleep(Duration::from_millis(10)),
                    _ => {
                        let _ = c.kill();
                        let _ = c.wait();
                        break;
                    }
                }
            }
        }
        self.list.clear();
    }
}

impl Drop for Children {
    fn drop(&mut self) {
        for (_, c) in &mut self.list {
            let _ = c.kill();
            let _ = c.wait();
        }
    }
}

pub fn role_name(r: Role) -> String {
    match r {
        Role::Place(t) => format!("place agent {t}"),
        Role::Uav(k) => format!("uav {k}"),
        Role::Gateway(h) => format!("gateway of host {h}"),
    }
}

/// Where the agent binaries are: `--bin-dir`, else beside this executable.
pub fn bin_dir(o: &RunOptions) -> Result<PathBuf> {
    if let Some(d) = &o.bin_dir {
        return Ok(d.clone());
    }
    let exe = std::env::current_exe().context("locating the orchestrator executable")?;
    let dir = exe.parent().ok_or_else(|| anyhow!("{} has no folder", exe.display()))?;
    // test binaries live in target/<profile>/deps
    if dir.ends_with("deps") {
        return Ok(dir.parent().expect("deps has a parent").to_path_buf());
    }
    Ok(dir.to_path_buf())
}

pub fn agent_cmd(bin: &Path, name: &str, run: &str, extra: &[String]) -> Result<Command> {
    let path = bin.join(name);
    if !path.exists() {
        bail!("{} not found; build it with `cargo build --release --workspace` or pass --bin-dir", path.display());
    }
    let mut c = Command::new(path);
    c.arg("--run").arg(run).args(extra).stdin(Stdio::null());
    Ok(c)
}

/// Peak resident memory (KiB) and context switches of a live process, from /proc.
pub fn proc_stats(pid: u32) -> Option<(u64, u64)> {
    let s = std::fs::read_to_string(format!("/proc/{pid}/status")).ok()?;
    let field =
        |k: &str| s.lines().find(|l| l.starts_with(k)).and_then(|l| l.split_whitespace().nth(1)).and_then(|v| v.parse::<u64>().ok());
    Some((field("VmHWM:")?, field("voluntary_ctxt_switches:")? + field("nonvoluntary_ctxt_switches:").unwrap_or(0)))
}

/// How the orchestrator starts the agents of its run: the binaries, the run's name and
/// token, and on a run over several hosts where each one lives.
pub struct Launcher {
    pub bin: PathBuf,
    pub run: String,
    pub token: u64,
    /// Where every agent lives (a run over several hosts).
    pub plan: Option<msgs::hosts::Plan>,
    /// Host h's processes start in network namespace `<netns><h>`.
    pub netns: Option<String>,
    /// Host 0's Zenoh endpoint, `tcp/ADDR:PORT`.
    pub router: String,
}

impl Launcher {
    /// The host `role` lives on.
    pub fn host_of(&self, role: Role) -> u16 {
        match (&self.plan, role) {
            (None, _) => 0,
            (Some(p), Role::Place(t)) => p.tile_host(t),
            (Some(p), Role::Uav(k)) => p.uav_host(k),
            (Some(_), Role::Gateway(h)) => h,
        }
    }

    /// The command line of the agent for `role`, with the run's token (`ipc::TOKEN_VAR`)
    /// and its host (`ipc::HOST_VAR`) in its environment, in its host's network namespace.
    pub fn cmd(&self, role: Role) -> Result<Command> {
        let (name, extra): (&str, Vec<String>) = match role {
            Role::Place(t) => ("place-agent", vec!["--tile".into(), format!("{},{}", t.tx, t.ty)]),
            Role::Uav(k) => ("uav-agent", vec!["--id".into(), k.to_string()]),
            Role::Gateway(h) => ("gateway", vec!["--host".into(), h.to_string(), "--router".into(), self.router.clone()]),
        };
        let host = self.host_of(role);
        let mut c = match &self.netns {
            Some(prefix) => {
                let path = self.bin.join(name);
                if !path.exists() {
                    bail!("{} not found; build it (`cargo build --release -p {name}`) or pass --bin-dir", path.display());
                }
                let mut c = Command::new("ip");
                c.args(["netns", "exec", &format!("{prefix}{host}")])
                    .arg(path)
                    .arg("--run")
                    .arg(&self.run)
                    .args(&extra)
                    .stdin(Stdio::null());
                c
            }
            None => agent_cmd(&self.bin, name, &self.run, &extra)?,
        };
        c.env(ipc::TOKEN_VAR, self.token.to_string()).env(ipc::HOST_VAR, host.to_string());
        Ok(c)
    }
}
