//! Who is who: the roles of the run, the agent (pid) that holds each, who is ready, and what
//! a hello gets. Plain data: hellos and instants go in, [`Answer`]s come out; the
//! configuration itself is sent by the supervisor.

use msgs::{Hello, Role};
use std::collections::{BTreeMap, BTreeSet};
use std::time::{Duration, Instant};

/// What recovery waits for from a role's agent (`Recovery::expects`).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Expect {
    /// Nothing: the role's agent is the one that said hello first.
    Nothing,
    /// A replacement place agent or gateway (the run is recovering).
    Replacement,
    /// A new process for a UAV that is being restarted.
    Restart,
    /// This very process of a restarted UAV, answered already.
    Resumed,
}

/// Why a hello is ignored (and counted as a dropped message).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Refusal {
    /// Not started by this run's launcher: it gives up after its connect timeout.
    WrongToken,
    /// A second agent for a role that has one: the one that said hello first keeps it.
    Taken,
    /// `ready` from an agent that did not say hello.
    ReadyWithoutHello,
}

/// What the supervisor does with a hello.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Answer {
    Refuse(Refusal),
    /// Answer with the start-of-run configuration.
    Start,
    /// A role the run does not have: answered anyway (the agent checks its role against the
    /// run and exits with an error that says why), and counted.
    Stranger,
    /// The agent is ready.
    Ready,
    /// A replacement place agent or gateway: answer with the configuration recovery gives it.
    Replacement,
    /// A replacement's `ready`: it counts towards the roll-back.
    ReplacementReady,
    /// A restarting UAV: its hello waits until a place agent says where it resumes.
    Restarting(u16),
    /// A restarted UAV's process asks again (the answer crossed its resent hello): the same
    /// answer it was given, never the start-of-run configuration.
    Again(u16),
}

pub struct Handshake {
    roles: Vec<Role>,
    /// The run's secret: a hello without it is not from an agent of this run.
    token: u64,
    /// The agent of each role that said hello, by pid (the latest, after a restart).
    hello: BTreeMap<Role, u32>,
    ready: BTreeSet<Role>,
    /// When an agent last moved the start-up on (`None` once the clock runs).
    moved: Option<Instant>,
    timeout: Duration,
}

impl Handshake {
    pub fn new(roles: Vec<Role>, token: u64, timeout: Duration, now: Instant) -> Handshake {
        Handshake { roles, token, hello: BTreeMap::new(), ready: BTreeSet::new(), moved: Some(now), timeout }
    }

    pub fn roles(&self) -> &[Role] {
        &self.roles
    }

    /// Every role's agent that said hello, by pid.
    pub fn agents(&self) -> &BTreeMap<Role, u32> {
        &self.hello
    }

    pub fn pid(&self, role: Role) -> Option<u32> {
        self.hello.get(&role).copied()
    }

    /// Every role has said hello.
    pub fn all_said_hello(&self) -> bool {
        self.hello.len() == self.roles.len()
    }

    /// Every role is ready: the clock may start (no message is sent before its receivers
    /// exist).
    pub fn all_ready(&self) -> bool {
        self.ready.len() == self.roles.len()
    }

    /// A hello (or `ready`) of `h.role`, of whom recovery expects `expect`.
    pub fn on_hello(&mut self, h: &Hello, expect: Expect, now: Instant) -> Answer {
        if h.token != self.token {
            return Answer::Refuse(Refusal::WrongToken);
        }
        let known = self.roles.contains(&h.role);
        let being_replaced = matches!(expect, Expect::Replacement | Expect::Restart);
        if !h.ready && self.hello.get(&h.role).is_some_and(|&p| p != h.pid) && !being_replaced {
            return Answer::Refuse(Refusal::Taken);
        }
        match h.role {
            Role::Place(_) | Role::Gateway(_) if expect == Expect::Replacement => {
                if h.ready {
                    return Answer::ReplacementReady;
                }
                self.hello.insert(h.role, h.pid);
                Answer::Replacement
            }
            _ if known && h.ready => {
                if self.hello.get(&h.role) != Some(&h.pid) {
                    return Answer::Refuse(Refusal::ReadyWithoutHello);
                }
                if self.ready.insert(h.role) {
                    self.move_on(now);
                }
                Answer::Ready
            }
            Role::Uav(k) if expect == Expect::Restart => {
                self.hello.insert(h.role, h.pid);
                Answer::Restarting(k)
            }
            Role::Uav(k) if expect == Expect::Resumed => Answer::Again(k),
            _ if known => {
                if self.hello.insert(h.role, h.pid).is_none() {
                    self.move_on(now);
                }
                Answer::Start
            }
            _ => Answer::Stranger,
        }
    }

    /// The start-up's deadline counts from the last agent that moved it on.
    fn move_on(&mut self, now: Instant) {
        if let Some(m) = &mut self.moved {
            *m = now;
        }
    }

    /// Something other than a hello keeps the start-up going (a replacement waits for its
    /// cleanup round).
    pub fn progress(&mut self, now: Instant) {
        self.move_on(now);
    }

    /// The clock started: the start-up has no deadline any more.
    pub fn complete(&mut self) {
        self.moved = None;
    }

    /// An agent that died before the clock started is started again as if for the first
    /// time: its role waits for a new hello.
    pub fn forget(&mut self, role: Role) {
        self.hello.remove(&role);
        self.ready.remove(&role);
    }

    /// The roles not ready, if no agent has moved the start-up on for the whole timeout (a
    /// slow start is not a failure: dead agents are noticed by their pids).
    pub fn timed_out(&self, now: Instant) -> Option<Vec<Role>> {
        let m = self.moved?;
        (now.saturating_duration_since(m) > self.timeout).then(|| self.roles.iter().filter(|r| !self.ready.contains(r)).copied().collect())
    }

    pub fn timeout(&self) -> Duration {
        self.timeout
    }

    /// How many roles are ready.
    pub fn ready_count(&self) -> usize {
        self.ready.len()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use msgs::TileId;

    const TOKEN: u64 = 42;
    const PLACE: Role = Role::Place(TileId { tx: 0, ty: 0 });
    const UAV: Role = Role::Uav(0);

    fn hello(role: Role, pid: u32, ready: bool) -> Hello {
        Hello { role, pid, ready, token: TOKEN }
    }

    fn handshake(t0: Instant) -> Handshake {
        Handshake::new(vec![PLACE, UAV], TOKEN, Duration::from_secs(20), t0)
    }

    #[test]
    fn the_clock_may_start_only_when_every_role_is_ready() {
        let t0 = Instant::now();
        let mut h = handshake(t0);
        assert_eq!(h.on_hello(&hello(PLACE, 10, false), Expect::Nothing, t0), Answer::Start);
        assert_eq!(h.on_hello(&hello(UAV, 11, false), Expect::Nothing, t0), Answer::Start);
        assert!(h.all_said_hello() && !h.all_ready());
        assert_eq!(h.on_hello(&hello(PLACE, 10, true), Expect::Nothing, t0), Answer::Ready);
        assert!(!h.all_ready(), "ready with one role of two");
        assert_eq!(h.on_hello(&hello(UAV, 11, true), Expect::Nothing, t0), Answer::Ready);
        assert!(h.all_ready());
        assert_eq!(h.agents().iter().map(|(r, p)| (*r, *p)).collect::<Vec<_>>(), vec![(PLACE, 10), (UAV, 11)]);
    }

    #[test]
    fn a_hello_with_a_wrong_token_is_refused_and_changes_nothing() {
        let t0 = Instant::now();
        let mut h = handshake(t0);
        let mut impostor = hello(PLACE, 10, false);
        impostor.token = TOKEN + 1;
        assert_eq!(h.on_hello(&impostor, Expect::Nothing, t0), Answer::Refuse(Refusal::WrongToken));
        impostor.ready = true;
        assert_eq!(h.on_hello(&impostor, Expect::Nothing, t0), Answer::Refuse(Refusal::WrongToken));
        assert!(h.agents().is_empty() && h.ready_count() == 0);
    }

    #[test]
    fn a_second_agent_for_a_role_is_refused_unless_the_role_is_being_replaced() {
        let t0 = Instant::now();
        let mut h = handshake(t0);
        h.on_hello(&hello(UAV, 11, false), Expect::Nothing, t0);
        assert_eq!(h.on_hello(&hello(UAV, 12, false), Expect::Nothing, t0), Answer::Refuse(Refusal::Taken));
        assert_eq!(h.on_hello(&hello(UAV, 12, true), Expect::Nothing, t0), Answer::Refuse(Refusal::ReadyWithoutHello));
        assert_eq!(h.pid(UAV), Some(11), "the first agent keeps its role");
        assert_eq!(h.on_hello(&hello(UAV, 11, false), Expect::Nothing, t0), Answer::Start, "its own hello again is answered");
        assert_eq!(h.on_hello(&hello(UAV, 12, false), Expect::Restart, t0), Answer::Restarting(0));
        assert_eq!(h.pid(UAV), Some(12), "the restarted UAV's process holds the role");
        h.on_hello(&hello(PLACE, 10, false), Expect::Nothing, t0);
        assert_eq!(h.on_hello(&hello(PLACE, 13, false), Expect::Replacement, t0), Answer::Replacement);
        assert_eq!(h.on_hello(&hello(PLACE, 13, true), Expect::Replacement, t0), Answer::ReplacementReady);
        assert_eq!(h.pid(PLACE), Some(13));
    }

    #[test]
    fn a_restarted_uav_asking_again_gets_its_answer_again_and_strangers_are_answered() {
        let t0 = Instant::now();
        let mut h = handshake(t0);
        assert_eq!(h.on_hello(&hello(UAV, 12, false), Expect::Resumed, t0), Answer::Again(0));
        assert_eq!(h.on_hello(&hello(Role::Uav(7), 20, false), Expect::Nothing, t0), Answer::Stranger);
        assert!(!h.agents().contains_key(&Role::Uav(7)), "a role of no run is not recorded");
    }

    #[test]
    fn the_start_up_times_out_only_after_no_agent_moved_it_on_for_the_timeout() {
        let t0 = Instant::now();
        let s = |secs: u64| t0 + Duration::from_secs(secs);
        let mut h = handshake(t0);
        assert_eq!(h.timed_out(s(20)), None, "timed out at the timeout itself");
        h.on_hello(&hello(PLACE, 10, false), Expect::Nothing, s(15));
        assert_eq!(h.timed_out(s(30)), None, "a hello moves the deadline");
        h.on_hello(&hello(PLACE, 10, false), Expect::Nothing, s(30));
        assert_eq!(h.timed_out(s(36)), Some(vec![PLACE, UAV]), "a hello repeated is no progress");
        h.on_hello(&hello(PLACE, 10, true), Expect::Nothing, s(36));
        assert_eq!(h.timed_out(s(57)), Some(vec![UAV]), "names the roles not ready");
        h.progress(s(50));
        assert_eq!(h.timed_out(s(57)), None);
        h.complete();
        assert_eq!(h.timed_out(s(1000)), None, "no deadline once the clock runs");
    }

    #[test]
    fn an_agent_that_died_before_the_start_says_hello_again() {
        let t0 = Instant::now();
        let mut h = handshake(t0);
        h.on_hello(&hello(PLACE, 10, false), Expect::Nothing, t0);
        h.on_hello(&hello(PLACE, 10, true), Expect::Nothing, t0);
        h.forget(PLACE);
        assert_eq!(h.pid(PLACE), None);
        assert_eq!(h.on_hello(&hello(PLACE, 14, false), Expect::Nothing, t0), Answer::Start, "the new process is not refused");
        assert_eq!(h.ready_count(), 0, "ready again only when the new process says so");
    }
}
