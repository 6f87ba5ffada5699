//! The step clock: which step is recorded next, how far the place agents may run ahead
//! (`Control::RunUntil`), the reports that wait for their step to be complete, and whether
//! the run is stalled. Plain data: reports and instants go in, what to publish comes out.

use msgs::{StepReport, TileId};
use std::collections::{BTreeMap, HashMap};
use std::time::{Duration, Instant};

/// How often the clock is repeated while agents are replaced (a UAV's query timeout is 5 s).
pub const CLOCK_REPEAT: Duration = Duration::from_secs(1);

/// What became of a step report of the current epoch.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Report {
    /// It waits for the other tiles' reports of its step.
    Pending,
    /// Its step is recorded already: a step redone after a roll-back to the last checkpoint.
    Stale,
    /// Its tile reported its step already: dropped.
    Duplicate,
    /// Of no step still to record, or of no tile of the run: dropped.
    Unexpected,
}

/// The clock opened further: publish `RunUntil(until)`, and wake the tiles that reached `old`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Advance {
    pub until: u32,
    pub old: u32,
}

pub struct Clock {
    steps: u32,
    lookahead: u32,
    tiles: Vec<TileId>,
    /// Each tile's place in `tiles`: the order a step's reports are merged in.
    by_tile: HashMap<TileId, usize>,
    /// The next step to record, and the reports received for it and later ones.
    next: u32,
    pending: BTreeMap<u32, Vec<StepReport>>,
    /// The last `RunUntil` published.
    published: u32,
    /// The last step each tile has reported (this epoch).
    reached: HashMap<TileId, u32>,
    started: Option<Instant>,
    last_progress: Instant,
    stall_timeout: Duration,
    /// When the clock was last repeated for UAVs that wait for a replacement.
    repeated: Option<Instant>,
}

impl Clock {
    /// The clock of a run of `steps` steps over `tiles`, not started yet.
    pub fn new(steps: u32, lookahead: u32, tiles: Vec<TileId>, stall_timeout: Duration, now: Instant) -> Clock {
        Clock {
            steps,
            lookahead,
            by_tile: tiles.iter().enumerate().map(|(i, t)| (*t, i)).collect(),
            tiles,
            next: 1,
            pending: BTreeMap::new(),
            published: 0,
            reached: HashMap::new(),
            started: None,
            last_progress: now,
            stall_timeout,
            repeated: None,
        }
    }

    /// Every agent is ready: the clock starts; the first `RunUntil`.
    pub fn start(&mut self, now: Instant) -> u32 {
        self.published = self.steps.min(self.lookahead);
        self.started = Some(now);
        self.last_progress = now;
        self.published
    }

    pub fn started(&self) -> Option<Instant> {
        self.started
    }

    /// The next step to record.
    pub fn next(&self) -> u32 {
        self.next
    }

    /// The last `RunUntil` published.
    pub fn published(&self) -> u32 {
        self.published
    }

    /// Every step is recorded.
    pub fn finished(&self) -> bool {
        self.next > self.steps
    }

    pub fn tiles(&self) -> &[TileId] {
        &self.tiles
    }

    /// The run moved on (a step recorded, a roll-back, a replacement under way): the stall
    /// deadline counts from `now`.
    pub fn progress(&mut self, now: Instant) {
        self.last_progress = now;
    }

    /// A step report of the current epoch (see `Recovery::fresh`).
    pub fn on_report(&mut self, r: StepReport) -> Report {
        if !self.by_tile.contains_key(&r.tile) || r.step > self.steps {
            return Report::Unexpected;
        }
        let reached = self.reached.entry(r.tile).or_default();
        *reached = (*reached).max(r.step);
        if r.step < self.next {
            return Report::Stale;
        }
        let v = self.pending.entry(r.step).or_default();
        if v.iter().any(|x| x.tile == r.tile) {
            return Report::Duplicate;
        }
        v.push(r);
        Report::Pending
    }

    /// The next step, if every tile has reported it: its number and its reports in the
    /// tiles' order. The clock moves on to the step after it.
    pub fn take_complete(&mut self, now: Instant) -> Option<(u32, Vec<StepReport>)> {
        if self.pending.get(&self.next).is_none_or(|v| v.len() != self.tiles.len()) {
            return None;
        }
        let mut v = self.pending.remove(&self.next).expect("checked");
        v.sort_by_key(|r| self.by_tile[&r.tile]);
        let step = self.next;
        self.next += 1;
        self.last_progress = now;
        Some((step, v))
    }

    /// Open the clock up to `lookahead` steps past the last recorded one, half a lookahead
    /// at a time (or to the end).
    pub fn advance(&mut self) -> Option<Advance> {
        self.started?;
        let want = self.steps.min(self.next - 1 + self.lookahead);
        if want > self.published && (want - self.published >= (self.lookahead / 2).max(1) || want == self.steps) {
            let old = std::mem::replace(&mut self.published, want);
            return Some(Advance { until: want, old });
        }
        None
    }

    /// The places (in `tiles`) of the tiles that have reported step `step` or a later one.
    pub fn tiles_at(&self, step: u32) -> Vec<usize> {
        (self.tiles.iter().enumerate()).filter(|(_, t)| self.reached.get(t).is_some_and(|&r| r >= step)).map(|(i, _)| i).collect()
    }

    /// Every agent rolls back: the reports of the old epoch are of no use.
    pub fn roll_back(&mut self) {
        self.pending.clear();
        self.reached.clear();
    }

    /// While UAVs wait for a replacement (`waiting`), the `RunUntil` to say again, once a
    /// [`CLOCK_REPEAT`].
    pub fn repeat(&mut self, waiting: bool, now: Instant) -> Option<u32> {
        if self.started.is_none() || !waiting {
            return None;
        }
        if self.repeated.is_some_and(|t| now.saturating_duration_since(t) < CLOCK_REPEAT) {
            return None;
        }
        self.repeated = Some(now);
        Some(self.published)
    }

    /// The tiles that have not reported the next step, if the run has made no progress for
    /// the stall timeout.
    pub fn stalled(&self, now: Instant) -> Option<Vec<TileId>> {
        if self.started.is_none() || now.saturating_duration_since(self.last_progress) <= self.stall_timeout {
            return None;
        }
        let have: Vec<TileId> = self.pending.get(&self.next).map(|v| v.iter().map(|r| r.tile).collect()).unwrap_or_default();
        Some(self.tiles.iter().filter(|t| !have.contains(t)).copied().collect())
    }

    pub fn stall_timeout(&self) -> Duration {
        self.stall_timeout
    }
}

#[cfg(test)]
pub(super) mod tests {
    use super::*;

    pub fn report(tile: TileId, step: u32) -> StepReport {
        StepReport {
            step,
            tile,
            moves: Vec::new(),
            events: Vec::new(),
            covered_free: 0,
            found: 0,
            fields: None,
            dropped: 0,
            messages: 0,
            wakeups: 0,
            healed: 0,
            checkpoint: None,
        }
    }

    fn tiles() -> Vec<TileId> {
        vec![TileId::new(0, 0), TileId::new(1, 0)]
    }

    fn clock(steps: u32, lookahead: u32, t0: Instant) -> Clock {
        Clock::new(steps, lookahead, tiles(), Duration::from_secs(30), t0)
    }

    /// Every tile reports `step`; the step is taken.
    fn record(c: &mut Clock, step: u32, now: Instant) {
        for t in tiles() {
            assert_eq!(c.on_report(report(t, step)), Report::Pending);
        }
        assert_eq!(c.take_complete(now).map(|(s, _)| s), Some(step));
    }

    #[test]
    fn the_clock_opens_up_to_lookahead_steps_past_the_last_recorded_half_a_lookahead_at_a_time() {
        let t0 = Instant::now();
        let mut c = clock(100, 8, t0);
        assert_eq!(c.advance(), None, "a clock that has not started publishes nothing");
        assert_eq!(c.start(t0), 8);
        for step in 1..=60 {
            record(&mut c, step, t0);
            if let Some(a) = c.advance() {
                assert_eq!(a.until, step + 8, "RunUntil goes to next + lookahead - 1, no further");
                assert!(a.until - a.old >= 4, "opened by less than half a lookahead");
            }
            assert!(c.published() <= c.next() - 1 + 8);
            assert!(c.published() + 4 > c.next() - 1 + 8, "the clock lags by half a lookahead or more");
        }
    }

    #[test]
    fn the_last_steps_are_opened_even_by_less_than_half_a_lookahead() {
        let t0 = Instant::now();
        let mut c = clock(10, 8, t0);
        c.start(t0);
        record(&mut c, 1, t0);
        assert_eq!(c.advance(), None);
        record(&mut c, 2, t0);
        assert_eq!(c.advance(), Some(Advance { until: 10, old: 8 }), "the end is published as soon as it is in reach");
        assert_eq!(c.advance(), None);
    }

    #[test]
    fn a_step_is_recorded_only_once_every_tile_reported_it() {
        let t0 = Instant::now();
        let mut c = clock(10, 4, t0);
        c.start(t0);
        let [a, b] = [tiles()[0], tiles()[1]];
        assert_eq!(c.on_report(report(b, 1)), Report::Pending);
        assert!(c.take_complete(t0).is_none(), "recorded with one tile of two");
        assert_eq!(c.on_report(report(b, 1)), Report::Duplicate);
        assert!(c.take_complete(t0).is_none(), "a duplicate counted as the other tile");
        assert_eq!(c.on_report(report(a, 1)), Report::Pending);
        let (step, v) = c.take_complete(t0).expect("complete");
        assert_eq!(step, 1);
        assert_eq!(v.iter().map(|r| r.tile).collect::<Vec<_>>(), vec![a, b], "merged in the tiles' order, not as they came");
        assert_eq!(c.next(), 2);
        assert!(c.take_complete(t0).is_none());
    }

    #[test]
    fn reports_for_later_steps_wait_in_pending_and_old_ones_are_stale() {
        let t0 = Instant::now();
        let mut c = clock(10, 4, t0);
        c.start(t0);
        for t in tiles() {
            assert_eq!(c.on_report(report(t, 3)), Report::Pending);
            assert_eq!(c.on_report(report(t, 2)), Report::Pending);
        }
        assert!(c.take_complete(t0).is_none(), "step 3 recorded before step 1");
        record(&mut c, 1, t0);
        assert_eq!(c.take_complete(t0).map(|(s, _)| s), Some(2));
        assert_eq!(c.take_complete(t0).map(|(s, _)| s), Some(3));
        assert_eq!(c.on_report(report(tiles()[0], 2)), Report::Stale, "a redone step is not recorded twice");
        assert_eq!(c.on_report(report(tiles()[0], 11)), Report::Unexpected, "past the last step");
        assert_eq!(c.on_report(report(TileId::new(5, 5), 4)), Report::Unexpected, "a tile the run does not have");
    }

    #[test]
    fn only_the_tiles_that_reached_the_old_limit_are_woken() {
        let t0 = Instant::now();
        let mut c = clock(100, 4, t0);
        c.start(t0);
        let [a, b] = [tiles()[0], tiles()[1]];
        for step in 1..=4 {
            c.on_report(report(a, step));
        }
        c.on_report(report(b, 1));
        c.on_report(report(b, 2));
        while c.take_complete(t0).is_some() {}
        let adv = c.advance().expect("two steps recorded: half a lookahead");
        assert_eq!(adv, Advance { until: 6, old: 4 });
        assert_eq!(c.tiles_at(adv.old), vec![0], "tile b, at step 2, reads the new limit itself");
        c.roll_back();
        assert!(c.tiles_at(0).is_empty(), "a roll-back forgets how far the tiles got");
    }

    #[test]
    fn a_stall_is_reported_after_the_stall_timeout_without_progress_and_not_before() {
        let t0 = Instant::now();
        let mut c = clock(10, 4, t0);
        let s = |secs: u64| t0 + Duration::from_secs(secs);
        assert_eq!(c.stalled(s(100)), None, "the handshake has its own deadline");
        c.start(t0);
        assert_eq!(c.stalled(s(30)), None, "stalled at the timeout itself");
        c.on_report(report(tiles()[1], 1));
        assert_eq!(c.stalled(s(31)), Some(vec![tiles()[0]]), "names the tile that did not report");
        c.on_report(report(tiles()[0], 1));
        assert!(c.take_complete(s(20)).is_some());
        assert_eq!(c.stalled(s(31)), None, "a recorded step is progress");
        c.progress(s(40));
        assert_eq!(c.stalled(s(60)), None);
        assert_eq!(c.stalled(s(71)), Some(tiles()));
    }

    #[test]
    fn the_clock_is_repeated_once_a_second_while_uavs_wait() {
        let t0 = Instant::now();
        let mut c = clock(100, 8, t0);
        assert_eq!(c.repeat(true, t0), None, "not before the clock started");
        c.start(t0);
        assert_eq!(c.repeat(false, t0), None, "nobody waits");
        assert_eq!(c.repeat(true, t0), Some(8));
        assert_eq!(c.repeat(true, t0 + Duration::from_millis(999)), None);
        assert_eq!(c.repeat(true, t0 + CLOCK_REPEAT), Some(8));
    }
}
