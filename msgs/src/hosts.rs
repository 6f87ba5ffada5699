//! Placement of a run over several hosts, and what crosses between them. Pure: the
//! orchestrator, the agents (to wake their host's gateway) and the gateways compute the same
//! answers from the [`crate::RunConfig`].
//!
//! A *host* is a group of processes that share one iceoryx2 namespace (`ipc::run_config`);
//! hosts talk only through their gateways (crate `gateway`, over Zenoh). The rule:
//! - the tiles are cut into `n` blocks of whole columns, west to east: tile `(tx, ty)` lives
//!   on host `tx * n / nx`;
//! - a UAV lives on the host of the tile that owns its start cell, for the whole run (a UAV
//!   process never migrates: when its cell moves to a tile on another host, its requests go
//!   through the two gateways);
//! - the orchestrator, and with it the run's lock, lives on host 0.
//!
//! Every service has one *owner* host, where its receivers are (or its sender, for a
//! broadcast); [`Plan::topic_hosts`] and [`Plan::event_owner`] say which gateways carry what.

use crate::grid::{TileId, Tiling};
use crate::Scenario;
use serde::{Deserialize, Serialize};

/// The most hosts a run may have.
pub const MAX_HOSTS: u16 = 16;

/// A publish-subscribe service, as gateways name it (see `service`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash, Serialize, Deserialize)]
pub enum TopicRoute {
    /// `swarm/control`: the orchestrator to every agent.
    Control,
    /// `swarm/reports`: every tile to the orchestrator.
    Reports,
    /// `swarm/tile/X_Y/neighbours`: a tile to its neighbours.
    Neighbours(TileId),
    /// `swarm/tile/X_Y/progress`: a tile to the tiles two away (routed to the hosts of all
    /// tiles within two, a superset).
    Progress(TileId),
    /// `swarm/leader`: the leader to every follower.
    Beacon,
}

/// An event service, as gateways name it.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash, Serialize, Deserialize)]
pub enum EventRoute {
    Tile(TileId),
    Uav(u16),
    Orchestrator,
    Leader,
}

/// A request-response service, as gateways name it.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash, Serialize, Deserialize)]
pub enum EndpointRoute {
    /// `swarm/config`, served by the orchestrator.
    Config,
    /// `swarm/tile/X_Y/requests`, served by that tile's place agent.
    Tile(TileId),
}

/// Why a host count cannot be used.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum HostsError {
    #[error("--hosts {hosts}: a run has 1 to {MAX_HOSTS} hosts")]
    Range { hosts: u16 },
    #[error("--hosts {hosts}: each host needs a column of tiles, and the tiling has {nx} columns")]
    Columns { hosts: u16, nx: usize },
}

/// Where every agent of a run lives.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Plan {
    hosts: u16,
    nx: usize,
    tiles: Vec<TileId>,
    uav_hosts: Vec<u16>,
    leader: bool,
}

/// Check a host count against a tiling.
pub fn check(hosts: u16, tiling: &Tiling) -> Result<(), HostsError> {
    if hosts == 0 || hosts > MAX_HOSTS {
        return Err(HostsError::Range { hosts });
    }
    if hosts as usize > tiling.nx() {
        return Err(HostsError::Columns { hosts, nx: tiling.nx() });
    }
    Ok(())
}

/// The host of tile `t` in a cut `nx` tiles wide over `hosts` hosts: hosts own bands of
/// whole tile columns, west to east.
pub fn tile_host(hosts: u16, nx: usize, t: TileId) -> u16 {
    ((t.tx as usize * hosts.max(1) as usize) / nx.max(1)) as u16
}

impl Plan {
    /// The plan of a run (`hosts` checked by [`check`]; 1 is one host and no gateway).
    pub fn new(hosts: u16, scenario: &Scenario, tiling: &Tiling) -> Plan {
        let mut p = Plan { hosts, nx: tiling.nx(), tiles: tiling.tiles().collect(), uav_hosts: Vec::new(), leader: scenario.navigates() };
        p.uav_hosts = crate::start_states_of(scenario).iter().map(|u| p.tile_host(tiling.owner(u.cell))).collect();
        p
    }

    pub fn hosts(&self) -> u16 {
        self.hosts
    }

    /// Whether the run spans more than one host (then it has gateways).
    pub fn is_multi_host(&self) -> bool {
        self.hosts > 1
    }

    pub fn tile_host(&self, t: TileId) -> u16 {
        tile_host(self.hosts, self.nx, t)
    }

    pub fn uav_host(&self, k: u16) -> u16 {
        self.uav_hosts.get(k as usize).copied().unwrap_or(0)
    }

    /// The tiles within `d` (Chebyshev) of `t`, `t` excluded.
    fn within(&self, t: TileId, d: u16) -> impl Iterator<Item = TileId> + '_ {
        self.tiles.iter().copied().filter(move |u| *u != t && u.tx.abs_diff(t.tx) <= d && u.ty.abs_diff(t.ty) <= d)
    }

    /// The host that publishes `r`, and every other host with a subscriber of it.
    pub fn topic_hosts(&self, r: TopicRoute) -> (u16, Vec<u16>) {
        let all_but = |src: u16, of: &mut dyn Iterator<Item = u16>| {
            let mut v: Vec<u16> = of.filter(|&h| h != src).collect();
            v.sort_unstable();
            v.dedup();
            v
        };
        match r {
            TopicRoute::Control => (0, (1..self.hosts).collect()),
            // every tile publishes reports; the owner (host 0) is the one receiver
            TopicRoute::Reports => (0, Vec::new()),
            TopicRoute::Neighbours(t) => {
                let src = self.tile_host(t);
                (src, all_but(src, &mut self.within(t, 1).map(|u| self.tile_host(u))))
            }
            TopicRoute::Progress(t) => {
                let src = self.tile_host(t);
                (src, all_but(src, &mut self.within(t, 2).map(|u| self.tile_host(u))))
            }
            TopicRoute::Beacon => {
                let src = self.uav_host(0);
                let followers = (1..self.uav_hosts.len() as u16).map(|k| self.uav_host(k));
                (src, if self.leader { all_but(src, &mut followers.into_iter()) } else { Vec::new() })
            }
        }
    }

    /// Whether a publisher of `r` on host `here` has a subscriber on another host, so that
    /// it must wake its gateway after every send.
    pub fn crosses(&self, r: TopicRoute, here: u16) -> bool {
        if !self.is_multi_host() {
            return false;
        }
        match r {
            TopicRoute::Reports => here != 0,
            _ => {
                let (src, to) = self.topic_hosts(r);
                src == here && !to.is_empty()
            }
        }
    }

    /// The host whose listener an event wakes; `None` for the leader's event, which every
    /// host with followers listens to (its notifier is the leader's host).
    pub fn event_owner(&self, e: EventRoute) -> Option<u16> {
        match e {
            EventRoute::Tile(t) => Some(self.tile_host(t)),
            EventRoute::Uav(k) => Some(self.uav_host(k)),
            EventRoute::Orchestrator => Some(0),
            EventRoute::Leader => None,
        }
    }

    /// The host that serves `e`.
    pub fn endpoint_owner(&self, e: EndpointRoute) -> u16 {
        match e {
            EndpointRoute::Config => 0,
            EndpointRoute::Tile(t) => self.tile_host(t),
        }
    }

    /// Every tile, and the tiles of host `h`.
    pub fn tiles(&self) -> &[TileId] {
        &self.tiles
    }

    pub fn tiles_of(&self, h: u16) -> impl Iterator<Item = TileId> + '_ {
        self.tiles.iter().copied().filter(move |&t| self.tile_host(t) == h)
    }

    /// The UAVs of host `h`.
    pub fn uavs_of(&self, h: u16) -> impl Iterator<Item = u16> + '_ {
        (0..self.uav_hosts.len() as u16).filter(move |&k| self.uav_host(k) == h)
    }

    /// The number of UAVs.
    pub fn uavs(&self) -> usize {
        self.uav_hosts.len()
    }

    /// The local receivers to wake when a gateway delivers a sample of `r` on host `h`: for
    /// control, every agent of the host; for a neighbour exchange, the neighbours of its
    /// sender on the host. (A receiver may have read the sender's progress on its own copy
    /// before the sample arrived, and the sender may have read a stale copy of the
    /// receiver's: neither would wake the other. The delivery does.)
    pub fn wake_on_delivery(&self, r: TopicRoute, h: u16) -> Vec<EventRoute> {
        match r {
            TopicRoute::Control => self.tiles_of(h).map(EventRoute::Tile).chain(self.uavs_of(h).map(EventRoute::Uav)).collect(),
            TopicRoute::Neighbours(t) => self.within(t, 1).filter(|&u| self.tile_host(u) == h).map(EventRoute::Tile).collect(),
            _ => Vec::new(),
        }
    }

    /// Whether the leader's event must be forwarded from host `h` (the leader's) to others.
    pub fn leader_crosses(&self) -> bool {
        !self.topic_hosts(TopicRoute::Beacon).1.is_empty()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn plan(hosts: u16, tiles: (i32, i32)) -> Plan {
        let s = Scenario::preset("paper-100").expect("preset");
        let tiling = Tiling::even(s.width, s.height, tiles.0, tiles.1, 4).expect("tiling");
        check(hosts, &tiling).expect("hosts");
        Plan::new(hosts, &s, &tiling)
    }

    #[test]
    fn columns_are_cut_into_contiguous_blocks() {
        let p = plan(2, (4, 4));
        let hosts: Vec<u16> = (0..4).map(|tx| p.tile_host(TileId::new(tx, 0))).collect();
        assert_eq!(hosts, vec![0, 0, 1, 1]);
        let p = plan(4, (4, 2));
        assert_eq!((0..4).map(|tx| p.tile_host(TileId::new(tx, 1))).collect::<Vec<_>>(), vec![0, 1, 2, 3]);
        // every UAV lives where its start cell is
        let s = Scenario::preset("paper-100").expect("preset");
        let tiling = Tiling::even(s.width, s.height, 4, 2, 4).expect("tiling");
        for (k, u) in crate::start_states_of(&s).iter().enumerate() {
            assert_eq!(p.uav_host(k as u16), p.tile_host(tiling.owner(u.cell)));
        }
    }

    #[test]
    fn bad_host_counts_name_the_value() {
        let s = Scenario::preset("paper-50").expect("preset");
        let tiling = Tiling::even(s.width, s.height, 2, 2, 4).expect("tiling");
        assert_eq!(check(3, &tiling), Err(HostsError::Columns { hosts: 3, nx: 2 }));
        assert!(check(0, &tiling).unwrap_err().to_string().contains("--hosts 0"));
        assert!(check(2, &tiling).is_ok());
    }

    #[test]
    fn only_border_tiles_cross() {
        let p = plan(2, (4, 4));
        // tile (1, y) borders host 1's column 2; tile (0, y) is two columns away
        assert_eq!(p.topic_hosts(TopicRoute::Neighbours(TileId::new(1, 2))), (0, vec![1]));
        assert_eq!(p.topic_hosts(TopicRoute::Neighbours(TileId::new(0, 2))), (0, vec![]));
        // progress reaches two tiles away
        assert_eq!(p.topic_hosts(TopicRoute::Progress(TileId::new(0, 2))), (0, vec![1]));
        assert!(p.crosses(TopicRoute::Neighbours(TileId::new(2, 0)), 1));
        assert!(!p.crosses(TopicRoute::Neighbours(TileId::new(3, 0)), 1));
        assert!(p.crosses(TopicRoute::Reports, 1) && !p.crosses(TopicRoute::Reports, 0));
        assert!(p.crosses(TopicRoute::Control, 0) && !p.crosses(TopicRoute::Control, 1));
        // one host: nothing crosses
        let one = plan(1, (4, 4));
        assert!(!one.crosses(TopicRoute::Control, 0) && !one.crosses(TopicRoute::Neighbours(TileId::new(1, 1)), 0));
    }

    #[test]
    fn deliveries_wake_the_receivers_of_their_host() {
        let p = plan(2, (4, 4));
        let w = p.wake_on_delivery(TopicRoute::Neighbours(TileId::new(1, 0)), 1);
        assert_eq!(w, vec![EventRoute::Tile(TileId::new(2, 0)), EventRoute::Tile(TileId::new(2, 1))]);
        let c = p.wake_on_delivery(TopicRoute::Control, 1);
        assert_eq!(c.iter().filter(|e| matches!(e, EventRoute::Tile(_))).count(), 8);
        assert_eq!(c.iter().filter(|e| matches!(e, EventRoute::Uav(_))).count(), p.uavs_of(1).count());
        assert!(p.wake_on_delivery(TopicRoute::Reports, 0).is_empty());
    }
}
