//! Replacing agents that die: how often each died at one step, the replacements that wait
//! for a dead-node cleanup round, the UAVs being restarted (and the answers they were
//! given), the lost ones, the run's epoch and the tiles' checkpoints, and the Recovering
//! phase's bookkeeping (the step the run is frozen at, the replacements it waits for).
//!
//! Plain data: deaths, hellos, locations and instants go in, [`Replacement`]s and
//! configurations come out; the supervisor spawns, publishes and records.
//!
//! - A UAV that dies is restarted while the clock runs: the place agents are asked where it
//!   is (`Locate`), and its replacement's hello is answered with that place.
//! - A place agent (or a gateway) that dies freezes the run at the last recorded checkpoint
//!   (Recovering): every report of the old epoch is of no use, and once every replacement is
//!   ready, every agent rolls back to that step in a new epoch. A second death meanwhile
//!   joins the recovery (epoch + 1 again).

use crate::runtime::supervisor::handshake::Expect;
use crate::runtime::world::start_states;
use msgs::{Role, RunConfig, StepReport, TileCheckpoint, TileId, UavState};
use std::collections::{BTreeMap, BTreeSet, HashMap};
use std::time::{Duration, Instant};

/// Deaths of one agent while the run stays at one step, before the run gives up.
pub const MAX_DEATHS_AT_ONE_STEP: u32 = 5;

/// How long a replacement waits for a cleanup round that does not come back (a hang inside
/// iceoryx2) before it starts without it.
pub const CLEANUP_GIVE_UP: Duration = Duration::from_secs(60);

/// How often `Locate` is asked again for a UAV nobody located (one lost to a full control
/// buffer).
const LOCATE_AGAIN: Duration = Duration::from_secs(1);

/// Which agents are replaced (the run's options).
#[derive(Debug, Clone)]
pub struct Policy {
    /// Restart a UAV that dies (`--no-respawn`: lose it).
    pub respawn_uavs: bool,
    /// Replace a place agent or gateway that dies (`--no-checkpoints`: give up).
    pub restart_places: bool,
    /// A planned loss (`--lose-uavs`): never replaced.
    pub lose_uavs: Vec<u16>,
}

impl Policy {
    fn replaces(&self, role: Role) -> bool {
        match role {
            Role::Uav(k) => self.respawn_uavs && !self.lose_uavs.contains(&k),
            Role::Place(_) | Role::Gateway(_) => self.restart_places,
        }
    }
}

/// An agent that died: its process `pid` ended with `status` at `died`, while step `step`
/// was being recorded.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Death {
    pub role: Role,
    pub pid: u32,
    pub status: String,
    pub died: Instant,
    pub step: u32,
}

/// What to do about a death whose cleanup is done.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Replacement {
    /// Before the clock started nothing has happened that a replacement would need: start
    /// the agent again as if for the first time.
    Again,
    /// Start a new process for UAV k and ask the place agents where it is (`Locate`).
    RestartUav(u16),
    /// The swarm carries on without UAV k: tell the place agents (`Lost`).
    LoseUav(u16),
    /// Start a new place agent or gateway; the run is frozen at `frozen`. `roll_back`: the
    /// run froze just now, so the clock forgets the old epoch's reports.
    Replace { frozen: u32, roll_back: bool },
    /// The run cannot go on without it.
    GiveUp { before_start: bool },
}

/// A restarted UAV's hello, to be answered.
#[derive(Debug, Clone, PartialEq)]
pub struct Resumed {
    pub uav: u16,
    pub pid: u32,
    pub config: RunConfig,
    pub died: Instant,
}

/// Every replacement is ready: every agent rolls back to `frozen` in `epoch`.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct RolledBack {
    pub epoch: u32,
    pub frozen: u32,
    /// The agents replaced, and when each died.
    pub replaced: Vec<(Role, Instant)>,
}

/// A death whose replacement waits for the dead-node cleanup round `round`.
struct Deferred {
    death: Death,
    round: u64,
}

/// A UAV being restarted.
struct Restart {
    died: Instant,
    /// The pid of the replacement that said hello (its hello is answered once located).
    hello: Option<u32>,
    located: Option<(u32, UavState)>,
    /// When `Locate` was last published for it (asked again every second until answered).
    asked: Instant,
}

/// A place agent or a gateway being replaced.
struct PlaceRestart {
    died: Instant,
    ready: bool,
}

/// The Recovering phase: the run is frozen at `frozen`, the last recorded checkpoint, until
/// every replacement in `roles` is ready.
struct Replacing {
    frozen: u32,
    roles: BTreeMap<Role, PlaceRestart>,
}

pub struct Recovery {
    policy: Policy,
    /// The start-of-run configuration, which every answer is made from.
    base: RunConfig,
    epoch: u32,
    /// Each tile's state after the last recorded checkpoint step: what its replacement
    /// starts from.
    checkpoints: HashMap<TileId, TileCheckpoint>,
    /// Per role: the step of its last death and how many deaths at that step.
    deaths: HashMap<Role, (u32, u32)>,
    /// Deaths whose replacement waits for its cleanup round, in the order they died.
    deferred: Vec<Deferred>,
    restarting: BTreeMap<u16, Restart>,
    /// The answer each restarted UAV's process (by pid) got: a hello it sends again, because
    /// the answer crossed its resent hello, gets the same (`ipc::fetch_config` resends after
    /// 500 ms), never the start-of-run configuration.
    resumed: BTreeMap<u16, (u32, RunConfig)>,
    replacing: Option<Replacing>,
    lost: BTreeSet<u16>,
}

impl Recovery {
    pub fn new(policy: Policy, base: RunConfig) -> Recovery {
        Recovery {
            policy,
            base,
            epoch: 0,
            checkpoints: HashMap::new(),
            deaths: HashMap::new(),
            deferred: Vec::new(),
            restarting: BTreeMap::new(),
            resumed: BTreeMap::new(),
            replacing: None,
            lost: BTreeSet::new(),
        }
    }

    /// Place agents or gateways are being replaced: the run is frozen.
    pub fn recovering(&self) -> bool {
        self.replacing.is_some()
    }

    /// The UAVs lost for good.
    pub fn lost(&self) -> &BTreeSet<u16> {
        &self.lost
    }

    pub fn checkpoints(&self) -> &HashMap<TileId, TileCheckpoint> {
        &self.checkpoints
    }

    /// A step report of `epoch` counts: of this epoch, and the run not frozen.
    pub fn fresh(&self, epoch: u32) -> bool {
        epoch == self.epoch && !self.recovering()
    }

    /// Nothing is being replaced or restarted (chaos may strike).
    pub fn calm(&self) -> bool {
        !self.recovering() && self.restarting.is_empty()
    }

    /// Replacements wait for their cleanup round.
    pub fn deferring(&self) -> bool {
        !self.deferred.is_empty()
    }

    /// UAVs wait for a restart while the clock runs: the swarm waits for them.
    pub fn uavs_waiting(&self) -> bool {
        (!self.deferred.is_empty() || !self.restarting.is_empty()) && !self.recovering()
    }

    /// The agents being replaced right now (for the live view).
    pub fn busy(&self) -> Vec<Role> {
        let mut v: Vec<Role> = self.restarting.keys().map(|&k| Role::Uav(k)).collect();
        v.extend(self.deferred.iter().map(|d| d.death.role));
        if let Some(r) = &self.replacing {
            v.extend(r.roles.keys().copied());
        }
        v
    }

    /// Whether a death of `role`'s agent is news: not lost for good, nor being replaced.
    pub fn watches(&self, role: Role) -> bool {
        let replaced = match role {
            Role::Uav(k) => self.restarting.contains_key(&k) || self.lost.contains(&k),
            r => self.replacing_role(r),
        };
        !replaced && !self.deferred.iter().any(|d| d.death.role == role)
    }

    fn replacing_role(&self, r: Role) -> bool {
        self.replacing.as_ref().is_some_and(|p| p.roles.contains_key(&r))
    }

    /// What recovery waits for from a hello of `role` by process `pid`.
    pub fn expects(&self, role: Role, pid: u32) -> Expect {
        match role {
            Role::Uav(k) if self.restarting.contains_key(&k) => Expect::Restart,
            Role::Uav(k) if self.resumed.get(&k).is_some_and(|(p, _)| *p == pid) => Expect::Resumed,
            r if self.replacing_role(r) => Expect::Replacement,
            _ => Expect::Nothing,
        }
    }

    /// A recorded step's reports: their checkpoints are kept (taken out of the reports).
    pub fn keep_checkpoints(&mut self, reports: &mut [StepReport]) {
        for r in reports {
            if let Some(cp) = r.checkpoint.take() {
                self.checkpoints.insert(r.tile, cp);
            }
        }
    }

    /// A death of `role` at step `step`; `Err(times)` when it died more than
    /// [`MAX_DEATHS_AT_ONE_STEP`] times at that step (a replacement that cannot open its
    /// ports, say, would be restarted for ever).
    pub fn count_death(&mut self, role: Role, step: u32) -> Result<(), u32> {
        let d = self.deaths.entry(role).or_insert((step, 0));
        *d = if d.0 == step { (step, d.1 + 1) } else { (step, 1) };
        if d.1 > MAX_DEATHS_AT_ONE_STEP {
            return Err(d.1);
        }
        Ok(())
    }

    /// The replacement of `death` waits for cleanup round `round`.
    pub fn defer(&mut self, death: Death, round: u64) {
        self.deferred.push(Deferred { death, round });
    }

    /// The deferred deaths whose cleanup round came back (`done`), or that waited
    /// [`CLEANUP_GIVE_UP`] for it, in the order they died; each with whether its round came
    /// back.
    pub fn due(&mut self, now: Instant, done: impl Fn(u64) -> bool) -> Vec<(Death, bool)> {
        let (due, waiting): (Vec<_>, Vec<_>) = std::mem::take(&mut self.deferred)
            .into_iter()
            .partition(|d| done(d.round) || now.saturating_duration_since(d.death.died) > CLEANUP_GIVE_UP);
        self.deferred = waiting;
        due.into_iter().map(|d| (d.death, done(d.round))).collect()
    }

    /// What to do about `death`, once what it left is gone (`started`: the clock runs).
    pub fn replace(&mut self, death: &Death, started: bool, now: Instant) -> Replacement {
        let role = death.role;
        if !started {
            return if self.policy.replaces(role) { Replacement::Again } else { Replacement::GiveUp { before_start: true } };
        }
        match role {
            Role::Uav(k) if self.policy.replaces(role) => {
                self.restarting.insert(k, Restart { died: death.died, hello: None, located: None, asked: now });
                Replacement::RestartUav(k)
            }
            Role::Uav(k) => {
                self.lost.insert(k);
                Replacement::LoseUav(k)
            }
            // A gateway's death loses what was in flight between hosts: the same roll-back.
            Role::Place(_) | Role::Gateway(_) if self.policy.replaces(role) => {
                let roll_back = self.replacing.is_none();
                // roll back to the last checkpoint recorded; what came after is redone (the
                // steps recorded since, again, and their reports are not written twice)
                let frozen = self.checkpoint_step();
                let r = self.replacing.get_or_insert_with(|| Replacing { frozen, roles: BTreeMap::new() });
                r.roles.insert(role, PlaceRestart { died: death.died, ready: false });
                self.epoch += 1;
                Replacement::Replace { frozen: r.frozen, roll_back }
            }
            Role::Place(_) | Role::Gateway(_) => Replacement::GiveUp { before_start: false },
        }
    }

    /// The step of the kept checkpoints (every tile's is of the same step: they come with
    /// the reports of one step, merged together), or 0 before the first.
    fn checkpoint_step(&self) -> u32 {
        let step = self.checkpoints.values().map(|c| c.step).max().unwrap_or(0);
        debug_assert!(self.checkpoints.values().all(|c| c.step == step), "the checkpoints are of one step");
        step
    }

    /// Every UAV's state after step `r`, the last recorded one: the start states, or the
    /// `expected` of the tiles' checkpoints of `r`.
    fn states_after(&self, r: u32) -> HashMap<u16, UavState> {
        if r == 0 {
            return start_states(&self.base.scenario).into_iter().map(|u| (u.uav, u)).collect();
        }
        self.checkpoints.values().filter(|cp| cp.step == r).flat_map(|cp| cp.expected.iter().map(|u| (u.uav, *u))).collect()
    }

    /// The UAVs to ask `Locate` again for: nobody said where they are for a second. (While
    /// the run recovers, the checkpoints will say.)
    pub fn locate_again(&mut self, now: Instant) -> Vec<u16> {
        if self.recovering() {
            return Vec::new();
        }
        let again: Vec<u16> = (self.restarting.iter())
            .filter(|(_, r)| r.located.is_none() && now.saturating_duration_since(r.asked) > LOCATE_AGAIN)
            .map(|(k, _)| *k)
            .collect();
        for k in &again {
            self.restarting.get_mut(k).expect("listed").asked = now;
        }
        again
    }

    /// A place agent says where UAV `uav` resumes: the window of `step` in `state`. During a
    /// recovery the answer is of the old epoch: the UAV resumes from the checkpoints instead.
    pub fn on_located(&mut self, uav: u16, step: u32, state: UavState) {
        if self.recovering() {
            return;
        }
        if let Some(r) = self.restarting.get_mut(&uav) {
            r.located = Some((step, state));
        }
    }

    /// The restarting UAV `k`'s new process `pid` said hello.
    pub fn uav_said_hello(&mut self, k: u16, pid: u32) {
        if let Some(r) = self.restarting.get_mut(&k) {
            r.hello = Some(pid);
        }
    }

    /// The restarted UAVs that said hello and were located: their answers (kept for a hello
    /// sent again). Not while the run recovers.
    pub fn answer_located(&mut self) -> Vec<Resumed> {
        if self.recovering() {
            return Vec::new();
        }
        let done: Vec<u16> = self.restarting.iter().filter(|(_, r)| r.hello.is_some() && r.located.is_some()).map(|(k, _)| *k).collect();
        let mut out = Vec::new();
        for k in done {
            let r = self.restarting.remove(&k).expect("listed");
            let (pid, resume) = (r.hello.expect("filtered"), r.located.expect("filtered"));
            let config = RunConfig { resume: Some(resume), epoch: self.epoch, ..self.base.clone() };
            self.resumed.insert(k, (pid, config.clone()));
            out.push(Resumed { uav: k, pid, config, died: r.died });
        }
        out
    }

    /// The answer restarted UAV `k`'s process was given.
    pub fn resumed_config(&self, k: u16) -> &RunConfig {
        &self.resumed[&k].1
    }

    /// A replacement place agent's (or gateway's) first hello: the kept checkpoint and the
    /// new epoch.
    pub fn replacement_config(&self, role: Role) -> RunConfig {
        let frozen = self.replacing.as_ref().expect("asked only while recovering").frozen;
        let tile_resume = match role {
            Role::Place(t) => (frozen > 0).then(|| self.checkpoints[&t].clone()),
            _ => None,
        };
        RunConfig { epoch: self.epoch, tile_resume, ..self.base.clone() }
    }

    /// A replacement is ready: it counts towards the roll-back.
    pub fn replacement_ready(&mut self, role: Role) {
        if let Some(p) = self.replacing.as_mut().and_then(|r| r.roles.get_mut(&role)) {
            p.ready = true;
        }
    }

    /// Once every replacement is ready, everyone rolls back to the last recorded step. A UAV
    /// restarting meanwhile resumes where the roll-back puts it: its state after `frozen`,
    /// from the checkpoints (whatever a place agent said before is of the old epoch).
    pub fn finish(&mut self) -> Option<RolledBack> {
        if !self.replacing.as_ref()?.roles.values().all(|r| r.ready) {
            return None;
        }
        let Replacing { frozen, roles } = self.replacing.take().expect("checked");
        let after = self.states_after(frozen);
        for (k, r) in self.restarting.iter_mut() {
            r.located = after.get(k).map(|s| (frozen + 1, *s));
        }
        Some(RolledBack { epoch: self.epoch, frozen, replaced: roles.into_iter().map(|(role, p)| (role, p.died)).collect() })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::runtime::supervisor::clock::tests::report;
    use msgs::{Scenario, Tiling};

    const A: TileId = TileId { tx: 0, ty: 0 };
    const B: TileId = TileId { tx: 1, ty: 0 };

    fn base() -> RunConfig {
        let scenario = Scenario::preset("paper-50").expect("a preset");
        let tiling = Tiling::even(scenario.width, scenario.height, 2, 1, 1).expect("a tiling");
        RunConfig {
            steps: scenario.steps,
            scenario,
            tiling,
            dump_steps: Vec::new(),
            lookahead: 8,
            resume: None,
            orchestrator_pid: 1,
            epoch: 0,
            tile_resume: None,
            checkpoints: true,
            lose_at: 0,
            lose_uavs: Vec::new(),
            hosts: 1,
            sched: msgs::Sched::default(),
        }
    }

    fn policy() -> Policy {
        Policy { respawn_uavs: true, restart_places: true, lose_uavs: vec![7] }
    }

    fn death(role: Role, died: Instant, step: u32) -> Death {
        Death { role, pid: 99, status: "signal: 9 (SIGKILL)".into(), died, step }
    }

    /// The reports of `step` from both tiles, with checkpoints that expect UAV 0 at `state`.
    fn keep_step(r: &mut Recovery, step: u32, state: UavState) {
        let mut v: Vec<StepReport> = [A, B].into_iter().map(|t| report(t, step)).collect();
        for x in &mut v {
            let expected = if x.tile == A { vec![state] } else { Vec::new() };
            x.checkpoint = Some(TileCheckpoint { step, tile: x.tile, expected, ..Default::default() });
        }
        r.keep_checkpoints(&mut v);
        assert!(v.iter().all(|x| x.checkpoint.is_none()), "the checkpoints are taken out of the reports");
    }

    fn uav0(r: &Recovery) -> UavState {
        start_states(&r.base.scenario)[0]
    }

    #[test]
    fn a_place_death_while_running_freezes_the_run_at_the_last_recorded_checkpoint() {
        let t0 = Instant::now();
        let mut r = Recovery::new(policy(), base());
        let s = uav0(&r);
        keep_step(&mut r, 8, s);
        assert!(r.fresh(0));
        let d = death(Role::Place(B), t0, 12);
        assert_eq!(r.replace(&d, true, t0), Replacement::Replace { frozen: 8, roll_back: true });
        assert!(r.recovering() && !r.fresh(0) && !r.fresh(1), "reports of either epoch wait for the roll-back");
        assert_eq!(r.epoch, 1);
        assert_eq!(r.expects(Role::Place(B), 5), Expect::Replacement);
        assert_eq!(r.expects(Role::Place(A), 5), Expect::Nothing);
        assert!(!r.watches(Role::Place(B)), "a role being replaced is not reported dead again");
        assert_eq!(r.busy(), vec![Role::Place(B)]);
        let cfg = r.replacement_config(Role::Place(B));
        assert_eq!((cfg.epoch, cfg.tile_resume.map(|c| (c.step, c.tile))), (1, Some((8, B))), "the replacement starts from its checkpoint");
        assert_eq!(r.finish(), None, "rolled back before the replacement is ready");
        r.replacement_ready(Role::Place(B));
        assert_eq!(r.finish(), Some(RolledBack { epoch: 1, frozen: 8, replaced: vec![(Role::Place(B), t0)] }));
        assert!(!r.recovering() && r.fresh(1) && !r.fresh(0), "the old epoch's reports are stale");
    }

    #[test]
    fn a_second_death_during_recovery_bumps_the_epoch_and_the_roll_back_waits_for_both() {
        let t0 = Instant::now();
        let mut r = Recovery::new(policy(), base());
        assert_eq!(r.replace(&death(Role::Place(A), t0, 3), true, t0), Replacement::Replace { frozen: 0, roll_back: true });
        let cfg = r.replacement_config(Role::Place(A));
        assert_eq!((cfg.epoch, cfg.tile_resume), (1, None), "before the first checkpoint a replacement starts from scratch");
        let t1 = t0 + Duration::from_millis(300);
        assert_eq!(r.replace(&death(Role::Gateway(1), t1, 3), true, t1), Replacement::Replace { frozen: 0, roll_back: false });
        assert_eq!(r.epoch, 2);
        assert_eq!(r.replacement_config(Role::Place(A)).epoch, 2, "a hello after the second death gets the newest epoch");
        r.replacement_ready(Role::Place(A));
        assert_eq!(r.finish(), None, "the gateway is not ready yet");
        r.replacement_ready(Role::Gateway(1));
        let done = r.finish().expect("both ready");
        assert_eq!((done.epoch, done.frozen, done.replaced.len()), (2, 0, 2));
    }

    #[test]
    fn an_agent_that_dies_too_often_at_one_step_ends_the_run() {
        let mut r = Recovery::new(policy(), base());
        let role = Role::Place(A);
        for _ in 0..MAX_DEATHS_AT_ONE_STEP {
            assert_eq!(r.count_death(role, 4), Ok(()));
        }
        assert_eq!(r.count_death(Role::Uav(0), 4), Ok(()), "counted per role");
        assert_eq!(r.count_death(role, 4), Err(MAX_DEATHS_AT_ONE_STEP + 1));
        let mut r = Recovery::new(policy(), base());
        for step in 0..3 * MAX_DEATHS_AT_ONE_STEP {
            assert_eq!(r.count_death(role, step / 3 + 1), Ok(()), "a run that moves on between deaths goes on");
        }
    }

    #[test]
    fn a_deferred_replacement_waits_for_its_cleanup_round_and_at_most_the_give_up_time() {
        let t0 = Instant::now();
        let mut r = Recovery::new(policy(), base());
        // round 1 ran when the first died, so its replacement needs round 2, begun after it
        r.defer(death(Role::Uav(1), t0, 5), 2);
        r.defer(death(Role::Uav(2), t0, 5), 3);
        assert!(r.deferring() && r.uavs_waiting() && !r.watches(Role::Uav(1)));
        assert_eq!(r.busy(), vec![Role::Uav(1), Role::Uav(2)]);
        assert!(r.due(t0, |round| round <= 1).is_empty(), "replaced after a round that began before its death");
        let due = r.due(t0, |round| round <= 2);
        assert_eq!(due.iter().map(|(d, cleaned)| (d.role, *cleaned)).collect::<Vec<_>>(), vec![(Role::Uav(1), true)]);
        assert!(r.due(t0 + CLEANUP_GIVE_UP, |round| round <= 2).is_empty());
        let due = r.due(t0 + CLEANUP_GIVE_UP + Duration::from_millis(1), |round| round <= 2);
        assert_eq!(
            due.iter().map(|(d, cleaned)| (d.role, *cleaned)).collect::<Vec<_>>(),
            vec![(Role::Uav(2), false)],
            "a hung round is given up on"
        );
        assert!(!r.deferring());
    }

    #[test]
    fn a_restarted_uav_is_answered_once_located_and_its_resent_hello_gets_the_same_answer() {
        let t0 = Instant::now();
        let mut r = Recovery::new(policy(), base());
        let s = uav0(&r);
        assert_eq!(r.replace(&death(Role::Uav(0), t0, 30), true, t0), Replacement::RestartUav(0));
        assert!(!r.calm() && r.uavs_waiting());
        assert_eq!(r.expects(Role::Uav(0), 50), Expect::Restart);
        assert!(r.locate_again(t0 + Duration::from_millis(900)).is_empty());
        assert_eq!(r.locate_again(t0 + Duration::from_millis(1100)), vec![0], "Locate is asked again after a second");
        assert!(r.locate_again(t0 + Duration::from_millis(1500)).is_empty());
        r.uav_said_hello(0, 50);
        assert!(r.answer_located().is_empty(), "answered before a place agent said where it is");
        r.on_located(0, 29, s);
        assert!(r.locate_again(t0 + Duration::from_secs(10)).is_empty(), "a located UAV is not asked for again");
        let answered = r.answer_located();
        assert_eq!(answered.len(), 1);
        let a = &answered[0];
        assert_eq!((a.uav, a.pid, a.config.resume, a.config.epoch, a.died), (0, 50, Some((29, s)), 0, t0));
        assert!(r.calm());
        assert_eq!(r.expects(Role::Uav(0), 50), Expect::Resumed);
        assert_eq!(r.resumed_config(0), &a.config, "the same answer again, not the start-of-run configuration");
        assert_eq!(r.expects(Role::Uav(0), 51), Expect::Nothing, "another process is not that UAV's");
    }

    #[test]
    fn a_uav_restarting_during_a_recovery_resumes_from_the_checkpoints() {
        let t0 = Instant::now();
        let mut r = Recovery::new(policy(), base());
        let mut s = uav0(&r);
        s.route = 3;
        keep_step(&mut r, 16, s);
        r.replace(&death(Role::Uav(0), t0, 20), true, t0);
        r.uav_said_hello(0, 60);
        r.replace(&death(Role::Place(A), t0, 20), true, t0);
        assert!(!r.uavs_waiting(), "the clock is not repeated while the run is frozen");
        r.on_located(0, 19, uav0(&r));
        assert!(r.answer_located().is_empty(), "not answered from the old epoch");
        assert!(r.locate_again(t0 + Duration::from_secs(5)).is_empty(), "the checkpoints will say");
        r.replacement_ready(Role::Place(A));
        assert!(r.finish().is_some());
        let a = r.answer_located();
        assert_eq!(a.len(), 1);
        assert_eq!((a[0].config.resume, a[0].config.epoch), (Some((17, s)), 1), "after the roll-back, at the checkpoint's step");
    }

    #[test]
    fn the_policy_says_who_is_replaced_lost_or_ends_the_run() {
        let t0 = Instant::now();
        let mut r = Recovery::new(policy(), base());
        assert_eq!(r.replace(&death(Role::Uav(7), t0, 9), true, t0), Replacement::LoseUav(7), "a planned loss is never replaced");
        assert!(r.lost().contains(&7) && !r.watches(Role::Uav(7)) && r.calm());
        assert_eq!(r.replace(&death(Role::Uav(7), t0, 0), false, t0), Replacement::GiveUp { before_start: true });
        assert_eq!(r.replace(&death(Role::Uav(1), t0, 0), false, t0), Replacement::Again, "before the start: again, from scratch");
        assert!(r.calm(), "a restart before the start is no restart");
        let none = Policy { respawn_uavs: false, restart_places: false, lose_uavs: Vec::new() };
        let mut r = Recovery::new(none, base());
        assert_eq!(r.replace(&death(Role::Uav(1), t0, 9), true, t0), Replacement::LoseUav(1));
        assert_eq!(r.replace(&death(Role::Place(A), t0, 9), true, t0), Replacement::GiveUp { before_start: false });
        assert_eq!(r.replace(&death(Role::Place(A), t0, 0), false, t0), Replacement::GiveUp { before_start: true });
        assert!(!r.recovering());
    }
}
