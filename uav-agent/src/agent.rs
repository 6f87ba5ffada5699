//! The uav-agent process: a thin iceoryx2 adapter around [`decide`].
//!
//! Per step the UAV wakes once: the window of step `t` arrives from the place agent that
//! owns its cell; it decides, reports the move to that place agent, and asks the owner of
//! its new cell for the window of `t+1`. It never talks to other UAVs, and to no place
//! agent but the one owning its current cell. Every query has a deadline: a place agent
//! that stopped answering (a killed server still looks connected) ends the UAV with an
//! error the orchestrator reports.
//!
//! Navigation (Section 5): the leader publishes its state after every step on its own
//! broadcast service (`swarm/leader`, with history for followers that join late) and wakes
//! the followers; a follower decides step `t` once it has both its window and the leader's
//! state after `t-1`.

use crate::{act, Brain, Route};
use anyhow::{anyhow, bail, Context, Result};
use msgs::ipc::{self, Bus, Client, Kind, Limits, Notifier, Pending};
use msgs::{service, Beacon, Control, Nav, Role, Stamped, Strategy, TileId, UavRequest, UavState, Window};
use std::collections::{BTreeMap, HashMap, VecDeque};
use std::time::{Duration, Instant};
use tracing::{debug, info, warn};

#[derive(Debug, Clone)]
pub struct AgentArgs {
    pub run: String,
    pub id: u16,
    pub connect_timeout: Duration,
    /// How long a query may wait for its window.
    pub request_timeout: Duration,
}

struct Link {
    client: Client,
    event: Notifier,
}

pub fn run(args: AgentArgs) -> Result<()> {
    let span = tracing::info_span!("uav", id = args.id);
    let _g = span.enter();
    let mut bus = Bus::new(&args.run, &format!("uav-{}", args.id)).with_context(|| format!("joining run {}", args.run))?;
    let (cfg, config_client) =
        ipc::fetch_config(&bus, Role::Uav(args.id), args.connect_timeout).with_context(|| format!("uav {}: run {}", args.id, args.run))?;
    let n = cfg.scenario.n_uavs();
    if args.id as usize >= n {
        bail!("uav {} does not exist: the scenario has {n} UAVs (ids 0..{})", args.id, n.saturating_sub(1));
    }
    bus.limits = Some(Limits::for_run(cfg.tiling.nx() * cfg.tiling.ny(), n, cfg.lookahead));
    let brain = Brain::from_scenario(&cfg.scenario);
    let route = (cfg.scenario.strategy == Strategy::Exhaustive).then(|| Route::plan(&cfg.scenario, args.id));
    let starts = msgs::start_states_of(&cfg.scenario);
    let (mut step, mut state) = cfg.resume.unwrap_or((1, starts[args.id as usize]));
    let control = bus.subscriber(&service::control(), Kind::Control).context("control subscriber")?;
    let listener = bus.listener(&service::uav_event(args.id)).context("uav listener")?;
    // Navigation: the leader's radio, or a follower's receiver of it.
    let navigates = cfg.scenario.navigates();
    let is_leader = navigates && args.id == 0;
    let beacon_pub = if is_leader {
        Some((
            bus.publisher(&service::leader_beacon(), Kind::Beacon, msgs::bounds::beacon()).context("leader beacon publisher")?,
            bus.notifier(&service::leader_event()).context("leader event notifier")?,
        ))
    } else {
        None
    };
    let beacon_sub = if navigates && !is_leader {
        Some((
            bus.subscriber(&service::leader_beacon(), Kind::Beacon).context("leader beacon subscriber")?,
            bus.listener(&service::leader_event()).context("leader event listener")?,
        ))
    } else {
        None
    };
    // The leader's state after each step, as broadcast; after step 0 everyone knows it.
    let mut beacons: BTreeMap<u32, Option<Nav>> = BTreeMap::from([(0, starts[0].nav)]);
    let mut leader_lost = false;
    ipc::announce_ready(&config_client, &bus, Role::Uav(args.id)).context("announcing readiness")?;
    let mut links: HashMap<TileId, Link> = HashMap::new();
    let mut dropped = 0u32;

    use msgs::ipc::iceoryx2::port::update_connections::UpdateConnections;
    use msgs::ipc::iceoryx2::prelude::WaitSetBuilder;
    let ws = WaitSetBuilder::new().create::<ipc::Svc>().map_err(|e| anyhow!("waitset: {e:?}"))?;
    let guard = ws.attach_notification(&listener).map_err(|e| anyhow!("waitset attach: {e:?}"))?;
    let beacon_guard = match &beacon_sub {
        Some((_, l)) => Some(ws.attach_notification(l).map_err(|e| anyhow!("waitset attach: {e:?}"))?),
        None => None,
    };
    let tick = ws.attach_interval(ipc::AGENT_TICK).map_err(|e| anyhow!("waitset interval: {e:?}"))?;
    let publish_beacon = |b: Beacon, epoch: u32| -> Result<()> {
        if let Some((p, n)) = &beacon_pub {
            ipc::publish(p, bus.run, &Stamped { epoch, body: b }, "leader beacon")?;
            ipc::notify(n);
        }
        Ok(())
    };
    // A (re)started leader says where it is, for followers that wait on it.
    publish_beacon(Beacon { step: step - 1, nav: state.nav }, cfg.epoch)?;

    // Wait for the clock to start before the first query (every server exists by then).
    // A restarted UAV joins a running clock.
    let mut started = cfg.resume.is_some();
    let mut pending: Option<(Pending, TileId, Instant)> = None;
    // A window received, waiting for the leader's state (followers).
    let mut served: Option<(Window, TileId)> = None;
    let mut waiting_since = Instant::now();
    let mut finished = step > cfg.steps;
    let mut epoch = cfg.epoch;
    // The state after each recent step: what a roll-back returns to.
    let mut history: VecDeque<(u32, UavState)> = VecDeque::from([(step - 1, state)]);
    loop {
        let mut ctl: Vec<Result<Control, _>> = Vec::new();
        ipc::drain(&control, bus.run, &mut ctl)?;
        for c in ctl {
            match c {
                Ok(Control::RunUntil(_)) => started = true,
                // The leader is gone for good (`--no-respawn`): no beacon will come; its
                // followers stop following and detect (when depends on timing, as every
                // no-respawn loss does).
                Ok(Control::Lost(0)) if navigates && !is_leader => {
                    if !leader_lost {
                        warn!(step, "the leader is lost; following ends");
                    }
                    leader_lost = true;
                }
                Ok(Control::Locate(_) | Control::Lost(_)) => {}
                Ok(Control::Rollback { epoch: e, step: r }) if e > epoch => {
                    let Some(&(_, s)) = history.iter().find(|(t, _)| *t == r) else {
                        let have: Vec<u32> = history.iter().map(|(t, _)| *t).collect();
                        bail!("uav {}: cannot roll back to step {r}: states of steps {have:?} only", args.id);
                    };
                    info!(epoch = e, step = r, "rolled back");
                    epoch = e;
                    state = s;
                    step = r + 1;
                    history.retain(|(t, _)| *t <= r);
                    finished = step > cfg.steps;
                    pending = None;
                    served = None;
                    started = true;
                }
                Ok(Control::Rollback { .. }) => {}
                Ok(Control::Shutdown) => {
                    info!(step, "shutdown");
                    return Ok(());
                }
                Err(e) => {
                    dropped += 1;
                    warn!(%e, "dropped a control message");
                }
            }
        }
        if let Some((sub, _)) = &beacon_sub {
            let mut got: Vec<Result<Stamped<Beacon>, _>> = Vec::new();
            ipc::drain(sub, bus.run, &mut got)?;
            for b in got {
                match b {
                    // The leader is deterministic: a beacon of any epoch holds the same state.
                    Ok(b) => {
                        beacons.insert(b.body.step, b.body.nav);
                    }
                    Err(e) => {
                        dropped += 1;
                        warn!(%e, "dropped a beacon");
                    }
                }
            }
            let keep = step.saturating_sub(cfg.lookahead + 16);
            beacons.retain(|&t, _| t >= keep);
        }
        if started && pending.is_none() && served.is_none() && !finished {
            let tile = cfg.tiling.owner(state.cell);
            let link = link(&bus, &mut links, tile)?;
            let p = ipc::request(&link.client, bus.run, &Stamped { epoch, body: UavRequest::Query { step, state } }, "query")?;
            ipc::notify(&link.event);
            pending = Some((p, tile, Instant::now()));
        }
        if let Some((p, tile, since)) = &pending {
            let (tile, since) = (*tile, *since);
            let mut window = None;
            while let Some(resp) = p.receive().map_err(|e| anyhow!("window from tile {tile}: {e:?}"))? {
                match msgs::decode::<Stamped<Window>>(bus.run, resp.payload()) {
                    Ok(w) if w.epoch == epoch => window = Some(w.body),
                    Ok(w) => {
                        dropped += 1;
                        warn!(epoch = w.epoch, "dropped a window of another epoch");
                    }
                    Err(e) => {
                        dropped += 1;
                        warn!(%e, "dropped a window");
                    }
                }
            }
            if let Some(w) = window {
                pending = None;
                served = Some((w, tile));
                waiting_since = Instant::now();
            } else if since.elapsed() > args.request_timeout {
                bail!("uav {}: place agent {tile} did not answer the query for step {step} within {:?}", args.id, args.request_timeout);
            }
        }
        if let Some((w, tile)) = &served {
            // A navigating follower also needs the leader's state after the last step.
            let needs_beacon = navigates && !is_leader && state.nav.is_some();
            let leader = match beacons.get(&(step - 1)) {
                _ if !needs_beacon => Some(None),
                Some(b) => Some(*b),
                None if leader_lost => Some(None),
                None => None,
            };
            if let Some(leader) = leader {
                let tile = *tile;
                let m =
                    act(&brain, route.as_ref(), w, state, step, leader.as_ref()).with_context(|| format!("uav {} step {step}", args.id))?;
                served = None;
                let link = link(&bus, &mut links, tile)?;
                drop(ipc::request(&link.client, bus.run, &Stamped { epoch, body: UavRequest::Report(m) }, "report")?);
                ipc::notify(&link.event);
                debug!(step, to = %m.to, mode = m.mode.name(), "moved");
                state = m.state_after();
                if is_leader {
                    publish_beacon(Beacon { step, nav: state.nav }, epoch)?;
                }
                history.push_back((step, state));
                while history.len() > cfg.lookahead as usize + 4 {
                    history.pop_front();
                }
                if step == cfg.lose_at && cfg.lose_uavs.contains(&args.id) {
                    // A planned failure (--lose-uavs): die like a crash, after this step.
                    warn!(step, "planned loss: this UAV dies now");
                    ipc::kill_self();
                }
                if step == cfg.steps {
                    finished = true;
                } else {
                    step += 1;
                }
                continue;
            } else if waiting_since.elapsed() > Duration::from_secs(10) {
                warn!(step, "still waiting for the leader's state after step {}", step - 1);
                waiting_since = Instant::now();
            }
        }
        let wake = match (&beacon_guard, &beacon_sub) {
            (Some(g), Some((_, l))) => ipc::wait_any(&ws, &[(&guard, &listener), (g, l)], &tick)?,
            _ => ipc::wait_once(&ws, &guard, &tick, &listener)?,
        };
        let ticked = wake == ipc::Wake::Tick;
        if ticked {
            // deliver the beacon history to followers that joined since (restarts)
            if let Some((p, _)) = &beacon_pub {
                let _ = p.update_connections();
            }
        }
        if wake == ipc::Wake::Terminate {
            info!("termination requested");
            return Ok(());
        }
        if ticked && !ipc::process_alive(cfg.orchestrator_pid) {
            bail!("uav {}: the orchestrator (pid {}) is gone; exiting (dropped {dropped})", args.id, cfg.orchestrator_pid);
        }
    }
}

fn link<'a>(bus: &Bus, links: &'a mut HashMap<TileId, Link>, tile: TileId) -> Result<&'a Link> {
    use std::collections::hash_map::Entry;
    Ok(match links.entry(tile) {
        Entry::Occupied(e) => e.into_mut(),
        Entry::Vacant(e) => {
            let client =
                bus.client(&service::tile_requests(tile), msgs::bounds::uav_request()).with_context(|| format!("client of tile {tile}"))?;
            let event = bus.notifier(&service::tile_event(tile)).with_context(|| format!("notifier of tile {tile}"))?;
            e.insert(Link { client, event })
        }
    })
}
