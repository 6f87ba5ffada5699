//! Deciding a step allocates nothing: a UAV's step stays off the allocator (issue "Close to
//! its own ceiling", "no allocation per step"). Counted with the allocator the agents
//! run under (`msgs::alloc::Counting`), on the test's own thread
//! (`msgs::alloc::this_thread`): the unit tests beside it do not count.

use crate::{decide, UavParams};
use msgs::{window_offsets, Cell, Heading, Scenario, SensedTarget, UavState, Window};

/// The unit tests' allocator: counting, so that a test can count its own thread's.
#[global_allocator]
static ALLOC: msgs::alloc::Counting<std::alloc::System> = msgs::alloc::Counting::new(std::alloc::System);

/// The window of `s` served at `c` over a field that varies from cell to cell.
fn window(s: &Scenario, c: Cell, step: u32, target: Option<Cell>) -> Window {
    let map = s.bounds();
    let mut w = msgs::empty_window();
    (w.step, w.uav, w.center) = (step, 3, c);
    for (dx, dy) in window_offsets(s.sd) {
        let q = c.offset(dx, dy);
        if map.contains(q) {
            let v = f64::from((q.x * 7 + q.y * 13) % 11);
            w.tau.push(v);
            w.eps.push(v * 0.5);
            w.sigma.push(10.0 - v);
            w.obstacle.push((q.x + q.y) % 9 == 0);
        }
    }
    if let Some(t) = target {
        w.targets.push(SensedTarget { id: 1, cell: t });
    }
    w
}

#[test]
fn deciding_a_step_allocates_nothing() {
    let mut s = Scenario::preset("swarm-200").expect("a preset");
    // both subgroups of Eq. (9): the random one and the information one
    s.p_random = 0.5;
    let p = UavParams::from_scenario(&s);
    let (x1, y1) = (s.bounds().x0 + s.bounds().w - 1, s.bounds().y0 + s.bounds().h - 1);
    // interior cells, edges and corners (windows cut by the map), with and without a target
    let cells = [Cell::new(100, 100), Cell::new(0, 0), Cell::new(x1, y1), Cell::new(2, 50), Cell::new(50, y1 - 1), Cell::new(x1, 0)];
    let windows: Vec<(Window, UavState)> = (0..240u32)
        .map(|i| {
            let c = cells[i as usize % cells.len()];
            let target = (i % 5 == 0).then(|| c.offset(2, -1));
            let state = UavState { uav: 3, cell: c, heading: Heading::ALL[i as usize % 8], route: 0, nav: None };
            (window(&s, c, i + 1, target), state)
        })
        .collect();
    let mut modes = std::collections::BTreeSet::new();
    let mut moves = Vec::with_capacity(windows.len());
    let before = msgs::alloc::this_thread();
    for (w, state) in &windows {
        moves.push(decide(&p, None, w, *state, w.step).expect("a window of the UAV's cell"));
    }
    let allocations = msgs::alloc::this_thread() - before;
    for m in &moves {
        modes.insert(m.mode.name());
    }
    assert_eq!(allocations, 0, "{} decisions made {allocations} allocations", windows.len());
    // the decisions went through every path of Eqs. (9)-(11) that a detecting UAV takes
    for mode in ["target", "random", "info"] {
        assert!(modes.contains(mode), "no {mode} move among {modes:?}");
    }
}
