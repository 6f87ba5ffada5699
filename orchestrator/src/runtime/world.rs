//! The in-process reference run: every tile and every UAV of a run in one process, stepped
//! with the very functions the agents run, connected by plain function calls instead of
//! shared memory. Any tiling gives the same bits; `1x1` is the fastest.

use msgs::{Move, Scenario, StepReport, TileId, Tiling, UavState};
use place_agent::TileModel;
use uav_agent::{act, Brain, Route};

pub struct World {
    tiling: Tiling,
    tiles: Vec<TileModel>,
    /// For each tile, the tiles whose cells its strips reach: all tiles meeting its halo
    /// band and the ring beyond it (`halo + 1`, as `msgs::bounds::strip_rect`), so that even
    /// tiles narrower than the halo work in-process.
    peers: Vec<Vec<usize>>,
    uavs: Vec<UavState>,
    brain: Brain,
    routes: Vec<Option<Route>>,
    /// UAVs lost for good (a planned failure): they no longer act.
    lost: Vec<bool>,
}

impl World {
    pub fn new(scenario: &Scenario, tiling: &Tiling) -> World {
        let ids: Vec<TileId> = tiling.tiles().collect();
        // The guiding field's warm-up is the same for every tile: computed once here.
        let warm = scenario.navigates().then(|| place_agent::tile::warmup(scenario));
        let tiles: Vec<TileModel> = ids.iter().map(|&t| TileModel::with_warmup(scenario, tiling, t, warm.as_deref())).collect();
        let map = scenario.bounds();
        let peers = ids
            .iter()
            .map(|&t| {
                let halo = tiling.rect(t).grow_clipped(scenario.halo() + 1, &map);
                ids.iter().enumerate().filter(|&(_, &o)| o != t && overlaps(&halo, &tiling.rect(o))).map(|(i, _)| i).collect()
            })
            .collect();
        let uavs = start_states(scenario);
        let routes = (0..scenario.n_uavs())
            .map(|k| (scenario.strategy == msgs::Strategy::Exhaustive).then(|| Route::plan(scenario, k as u16)))
            .collect();
        let lost = vec![false; uavs.len()];
        World { tiling: tiling.clone(), tiles, peers, uavs, brain: Brain::from_scenario(scenario), routes, lost }
    }

    pub fn uavs(&self) -> &[UavState] {
        &self.uavs
    }

    /// UAV `k` is gone for good from the next step on (as `--no-respawn` after a death).
    pub fn lose(&mut self, k: u16) {
        self.lost[k as usize] = true;
    }

    pub fn tiling(&self) -> &Tiling {
        &self.tiling
    }

    fn tile_index(&self, t: TileId) -> usize {
        t.ty as usize * self.tiling.nx() + t.tx as usize
    }

    /// One step `t`: decide, move, mark, update the fields, exchange borders. Returns one
    /// report per tile, as the place agents would send them.
    pub fn step(&mut self, t: u32, dump: bool) -> Vec<StepReport> {
        // 1-2. Sense, decide and move: every UAV reads S(t-1) from the tile that owns its cell.
        let mut moves: Vec<Move> = Vec::with_capacity(self.uavs.len());
        let mut served_by = Vec::with_capacity(self.uavs.len());
        // Followers read the leader's state after step t-1 (its broadcast).
        let leader = self.uavs.first().and_then(|u| u.nav);
        for (k, st) in self.uavs.iter().enumerate() {
            if self.lost[k] {
                continue;
            }
            let ti = self.tile_index(self.tiling.owner(st.cell));
            let w = self.tiles[ti].window(t, st);
            let m = act(&self.brain, self.routes[k].as_ref(), &w, *st, t, leader.as_ref()).expect("a window served in-process always fits");
            moves.push(m);
            served_by.push(ti);
        }
        // The exchange, as between place agents: every tile gets its peers' strips of S(t-1)
        // (its band already holds them, computed; the outer ring is new), then advances its
        // band itself, so that the windows of step t+1 come from its own computation.
        if self.tiles.len() > 1 {
            let strips: Vec<Vec<msgs::Strip>> = self
                .peers
                .iter()
                .enumerate()
                .map(|(ti, ps)| {
                    let rect = self.tiling.rect(self.tiles[ti].id);
                    ps.iter().map(|&p| self.tiles[p].strip_for(self.tiles[ti].id, &rect)).collect()
                })
                .collect();
            for (ti, ss) in strips.iter().enumerate() {
                for s in ss {
                    let ok = self.tiles[ti].apply_strip(s);
                    debug_assert!(ok, "in-process strips always fit");
                }
            }
        }
        // 3-5. Each tile takes the moves it needs.
        let mut reports = Vec::with_capacity(self.tiles.len());
        for (ti, tile) in self.tiles.iter_mut().enumerate() {
            let wanted: Vec<Move> = moves.iter().filter(|m| tile.wants(m)).copied().collect();
            let out = tile.step(t, &wanted);
            reports.push(StepReport {
                step: t,
                tile: tile.id,
                moves: moves.iter().zip(&served_by).filter(|&(_, &s)| s == ti).map(|(m, _)| *m).collect(),
                events: out.events,
                covered_free: out.covered_free,
                found: out.found,
                fields: dump.then(|| tile.fields()),
                dropped: 0,
                messages: 0,
                wakeups: 0,
                healed: 0,
                checkpoint: None,
            });
        }
        for m in &moves {
            self.uavs[m.uav as usize] = m.state_after();
        }
        reports
    }
}

fn overlaps(a: &msgs::Rect, b: &msgs::Rect) -> bool {
    a.x0 < b.x0 + b.w && b.x0 < a.x0 + a.w && a.y0 < b.y0 + b.h && b.y0 < a.y0 + a.h
}

pub use place_agent::tile::start_states;

#[cfg(test)]
mod tests {
    use super::*;
    use crate::runtime::record::{merge, StepRecord};
    use msgs::scenario::ObstacleArea;
    use proptest::prelude::*;

    fn small(seed: u64, strategy: msgs::Strategy) -> Scenario {
        sized(seed, strategy, 23, 17)
    }

    /// A map of `w x h` (at least 23 x 17) with obstacles that straddle typical cuts.
    fn sized(seed: u64, strategy: msgs::Strategy, w: i32, h: i32) -> Scenario {
        let mut s = msgs::scenario::paper_50();
        s.width = w;
        s.height = h;
        s.seed = seed;
        s.period = 6;
        s.strategy = strategy;
        s.targets = vec![[3, 3], [19, 13], [11, 8], [20, 2]];
        s.obstacles = vec![ObstacleArea { x: 6, y: 9, w: 4, h: 3 }, ObstacleArea { x: 14, y: 3, w: 2, h: 6 }];
        s.uavs.truncate(5);
        for (k, u) in s.uavs.iter_mut().enumerate() {
            u.x = 2 + 4 * k as i32;
            u.y = 1;
        }
        s
    }

    fn records(s: &Scenario, tiling: &Tiling, steps: u32) -> Vec<StepRecord> {
        let mut w = World::new(s, tiling);
        (1..=steps).map(|t| merge(t, w.step(t, true), tiling, s)).collect()
    }

    fn bits(r: &StepRecord) -> Vec<u64> {
        r.fields.as_ref().unwrap().iter().flat_map(|c| [c.tau.to_bits(), c.eps.to_bits(), c.sigma.to_bits(), c.nav.to_bits()]).collect()
    }

    fn cuts(len: i32, raw: &[i32]) -> Vec<i32> {
        let mut v: Vec<i32> = raw.iter().map(|r| 1 + r.rem_euclid(len - 1)).collect();
        v.push(0);
        v.push(len);
        v.sort_unstable();
        v.dedup();
        v
    }

    proptest! {
        #![proptest_config(ProptestConfig { cases: 24, ..ProptestConfig::default() })]
        /// Any cut of the map, uneven and narrow tiles included, gives exactly the bits of
        /// the whole map in one tile: fields, moves, events, coverage.
        #[test]
        fn tiled_equals_untiled(seed in 1u64..1000, w in 23i32..48, h in 17i32..40, xs in proptest::collection::vec(any::<i32>(), 0..4), ys in proptest::collection::vec(any::<i32>(), 0..3), exhaustive in any::<bool>()) {
            let s = sized(seed, if exhaustive { msgs::Strategy::Exhaustive } else { msgs::Strategy::Pheromone }, w, h);
            let tiling = Tiling { xs: cuts(s.width, &xs), ys: cuts(s.height, &ys) };
            let whole = records(&s, &Tiling::single(s.width, s.height), 150);
            let tiled = records(&s, &tiling, 150);
            for (a, b) in whole.iter().zip(&tiled) {
                prop_assert_eq!(&a.moves, &b.moves, "moves at step {}", a.step);
                prop_assert_eq!(&a.events, &b.events, "events at step {}", a.step);
                prop_assert_eq!((a.covered_free, a.found), (b.covered_free, b.found));
                prop_assert!(bits(a) == bits(b), "fields differ at step {} with {:?}", a.step, tiling);
            }
        }
    }

    /// A tile narrower than the halo: the ring beyond a neighbour's band lies in the tile
    /// after this one, which must send its strip too (found by `tiled_equals_untiled`).
    #[test]
    fn the_ring_beyond_the_band_may_lie_two_tiles_away() {
        let s = sized(1, msgs::Strategy::Pheromone, 36, 34);
        let tiling = Tiling { xs: vec![0, 5, 9, 36], ys: vec![0, 34] };
        let whole = records(&s, &Tiling::single(s.width, s.height), 150);
        let tiled = records(&s, &tiling, 150);
        for (a, b) in whole.iter().zip(&tiled) {
            assert_eq!(a.moves, b.moves, "moves at step {}", a.step);
            assert!(bits(a) == bits(b), "fields differ at step {}", a.step);
        }
    }

    /// A UAV senses the diagonal ring corner of a tile from outside `SD + 1` of the tile:
    /// the tile must still take its move, or the corner's obstacle deposit arrives late.
    #[test]
    fn a_ring_corner_sensed_from_afar_is_marked_in_time() {
        let mut s = small(1, msgs::Strategy::Pheromone);
        s.width = 30;
        s.height = 30;
        s.targets = vec![[2, 28]];
        s.obstacles = vec![ObstacleArea { x: 14, y: 14, w: 1, h: 1 }];
        s.uavs = vec![msgs::scenario::UavStart { x: 10, y: 14, heading: msgs::Heading::W }];
        let tiling = Tiling { xs: vec![0, 15, 30], ys: vec![0, 15, 30] };
        let whole = records(&s, &Tiling::single(30, 30), 3);
        let tiled = records(&s, &tiling, 3);
        for (a, b) in whole.iter().zip(&tiled) {
            assert!(bits(a) == bits(b), "fields differ at step {}", a.step);
        }
    }

    /// A small navigation map with a communication radius and a cut drawn at random, under a
    /// reading of Section 5 (`None`: the printed one, no key set).
    fn small_nav_model(seed: u64, comm_r: f64, model: Option<msgs::scenario::NavModel>) -> Scenario {
        let mut s = msgs::scenario::nav_100();
        s.width = 40;
        s.height = 36;
        s.seed = seed;
        s.region_x = 26;
        s.region_y = 22;
        s.region_w = 10;
        s.region_h = 10;
        s.targets = vec![[28, 24], [33, 29], [30, 30]];
        s.obstacles = vec![ObstacleArea { x: 16, y: 12, w: 2, h: 9 }];
        s.random_obstacles = 3;
        s.nav_warmup = 300;
        s.comm_r = comm_r;
        s.period = 20;
        s.nav_model = model;
        s.validate().unwrap();
        s
    }

    proptest! {
        #![proptest_config(ProptestConfig { cases: 8, ..ProptestConfig::default() })]
        /// Followers' peers, the leader's wide window and the guiding field cross any cut of
        /// the map unchanged, whatever the communication radius.
        #[test]
        fn navigation_on_random_cuts_and_radii(seed in 1u64..500, r in 1.0f64..7.0, grounded in any::<bool>(), xs in proptest::collection::vec(any::<i32>(), 0..3), ys in proptest::collection::vec(any::<i32>(), 0..3)) {
            let s = small_nav_model(seed, r, grounded.then_some(msgs::scenario::NavModel::Grounded));
            let tiling = Tiling { xs: cuts(s.width, &xs), ys: cuts(s.height, &ys) };
            let whole = records(&s, &Tiling::single(s.width, s.height), 70);
            let tiled = records(&s, &tiling, 70);
            for (a, b) in whole.iter().zip(&tiled) {
                prop_assert_eq!(&a.moves, &b.moves, "moves at step {} with {:?}", a.step, tiling);
                prop_assert_eq!(&a.events, &b.events);
                prop_assert!(bits(a) == bits(b), "fields differ at step {} with {:?}", a.step, tiling);
            }
        }
    }

    /// The whole navigation mission (leader, followers with peers across tile borders, the
    /// guiding field, the switch to detection) gives the same bits on any cut of the map.
    #[test]
    fn navigation_tiled_equals_untiled() {
        navigation_tiled_equals_untiled_under(None);
    }

    /// The same with every grounded ingredient on (free-cell field, line of sight, followers
    /// that climb the field).
    #[test]
    fn grounded_navigation_tiled_equals_untiled() {
        navigation_tiled_equals_untiled_under(Some(msgs::scenario::NavModel::Grounded));
    }

    fn navigation_tiled_equals_untiled_under(model: Option<msgs::scenario::NavModel>) {
        let mut s = msgs::scenario::nav_100();
        s.seed = 5;
        s.nav_model = model;
        let whole = records(&s, &Tiling::single(100, 100), 90);
        assert!(whole.iter().flat_map(|r| &r.events).any(|e| matches!(e, msgs::Event::LeaderArrived { .. })), "the leader never arrived");
        for tiling in [Tiling { xs: vec![0, 33, 71, 100], ys: vec![0, 50, 100] }, Tiling { xs: vec![0, 100], ys: vec![0, 12, 55, 61, 100] }]
        {
            let tiled = records(&s, &tiling, 90);
            for (a, b) in whole.iter().zip(&tiled) {
                assert_eq!(a.moves, b.moves, "moves at step {} with {tiling:?}", a.step);
                assert_eq!(a.events, b.events, "events at step {}", a.step);
                assert!(bits(a) == bits(b), "fields differ at step {} with {tiling:?}", a.step);
            }
        }
    }

    #[test]
    fn the_small_scenario_exercises_every_event() {
        let s = small(3, msgs::Strategy::Pheromone);
        let recs = records(&s, &Tiling::single(s.width, s.height), 200);
        let ev: Vec<&msgs::Event> = recs.iter().flat_map(|r| &r.events).collect();
        assert!(ev.iter().any(|e| matches!(e, msgs::Event::ObstacleMarked { .. })));
        assert!(ev.iter().any(|e| matches!(e, msgs::Event::TargetFound { .. })));
        assert!(ev.iter().any(|e| matches!(e, msgs::Event::RevisitSignal { .. })));
        assert!(ev.iter().any(|e| matches!(e, msgs::Event::TargetRevisited { .. })));
    }
}
