//! A tile's step, its windows and its strips allocate nothing once their buffers have grown
//! (issue "Close to its own ceiling", "no allocation per step"). Counted with the allocator
//! the agents run under (`msgs::alloc::Counting`), on the test's own thread
//! (`msgs::alloc::this_thread`): the unit tests beside it do not count.

use crate::TileModel;
use msgs::{Cell, Heading, Mode, Move, Scenario, TileId, Tiling, UavState, Window};

/// The unit tests' allocator: counting, so that a test can count its own thread's.
#[global_allocator]
static ALLOC: msgs::alloc::Counting<std::alloc::System> = msgs::alloc::Counting::new(std::alloc::System);

/// UAV `uav` moving east from `from` at step `t`.
fn east(t: u32, uav: u16, from: Cell) -> Move {
    Move { step: t, uav, from, to: from.offset(1, 0), heading: Heading::E, mode: Mode::Info, route: 0, nav: None }
}

#[test]
fn a_tile_step_and_what_it_serves_allocate_nothing() {
    // swarm-200 without targets: a step without events (an event is a record the report
    // carries away), with UAVs depositing, the fields diffusing and Eq. (7) summing
    let mut s = Scenario::preset("swarm-200").expect("a preset");
    s.targets.clear();
    let tiling = Tiling::even(200, 200, 8, 8, 1).expect("8x8 tiles");
    let id = TileId::new(3, 3);
    let mut tile = TileModel::new(&s, &tiling, id);
    let own = tiling.rect(id);
    let neighbours = tiling.neighbours(id);
    let (mut window, mut heads, mut exchange) = (msgs::empty_window(), Vec::new(), Vec::new());
    let stamp = msgs::layout::Stamp { run: 1, epoch: 0, step: 0 };
    // two UAVs crossing the tile, one leaving it by the east border; the exchange written
    // as the agent writes it (the cells from the fields into the sample's bytes)
    let step = |tile: &mut TileModel, t: u32, window: &mut Window, heads: &mut Vec<_>, exchange: &mut Vec<_>| {
        let a = Cell::new(own.x0 + (t as i32 % (own.w - 1)), own.y0 + 3);
        let b = Cell::new(own.x0 + own.w - 1, own.y0 + 10);
        let moves = [east(t, 1, a), east(t, 2, b)];
        let out = tile.step(t, &moves);
        assert!(out.events.is_empty(), "step {t} had events");
        tile.window_into(t + 1, &UavState { uav: 1, cell: moves[0].to, heading: Heading::E, route: 0, nav: None }, window);
        tile.strip_heads_into(&tiling, &neighbours, heads);
        let src = tile.strips(heads);
        exchange.resize(msgs::layout::exchange_len_from(msgs::layout::moves_len(&moves), &src), std::mem::MaybeUninit::new(0u8));
        msgs::layout::write_exchange_from(exchange, stamp, msgs::Exchange::Step, id, &moves, &src);
    };
    // the buffers grow to their size in the first steps
    step(&mut tile, 1, &mut window, &mut heads, &mut exchange);
    let first = window.clone();
    for t in 2..=40 {
        step(&mut tile, t, &mut window, &mut heads, &mut exchange);
    }
    let before = msgs::alloc::this_thread();
    for t in 41..=240 {
        step(&mut tile, t, &mut window, &mut heads, &mut exchange);
    }
    let allocations = msgs::alloc::this_thread() - before;
    assert_eq!(allocations, 0, "200 steps made {allocations} allocations");
    // the fields moved under the UAVs (the window is of the same offsets, further east)
    assert_eq!(window.sigma.len(), first.sigma.len());
    assert_ne!(window.sigma, first.sigma, "the path pheromone changed");
    assert_eq!(heads.len(), neighbours.len());
    // SAFETY: every byte of the buffer is initialised (resized with zeros, then written)
    let bytes: Vec<u8> = exchange.iter().map(|b| unsafe { b.assume_init() }).collect();
    let parsed = msgs::layout::ExchangeRef::parse(1, &bytes).expect("the last exchange parses");
    assert_eq!(parsed.moves.len(), 2);
}

#[test]
fn a_step_with_events_and_a_field_dump_allocates_nothing_once_their_vectors_come_back() {
    // swarm-200 with its obstacles and targets: a UAV sweeping the tile row by row senses
    // obstacles it marks (`ObstacleMarked`) and finds targets, step after step
    let s = Scenario::preset("swarm-200").expect("a preset");
    let tiling = Tiling::even(200, 200, 8, 8, 1).expect("8x8 tiles");
    let id = TileId::new(3, 3);
    let mut tile = TileModel::new(&s, &tiling, id);
    let own = tiling.rect(id);
    let at = |t: u32| Cell::new(own.x0 + (t as i32 % own.w), own.y0 + (t as i32 / own.w) % own.h);
    let mut fields = Vec::new();
    // the events of the step; the agent hands them back once the report went out, and dumps
    // the fields into the vector of the last dump
    let mut step = |tile: &mut TileModel, t: u32| -> usize {
        let out = tile
            .step(t, &[Move { step: t, uav: 1, from: at(t - 1), to: at(t), heading: Heading::E, mode: Mode::Info, route: 0, nav: None }]);
        let n = out.events.len();
        tile.give_back_events(out.events);
        tile.fields_into(&mut fields);
        n
    };
    // room for more events than a step can have
    tile.give_back_events(Vec::with_capacity(64));
    // the first two rows: the buffers grow as the UAV first reaches the tile's borders
    for t in 1..=60 {
        step(&mut tile, t);
    }
    let before = msgs::alloc::this_thread();
    let counted: usize = (61..=460).map(|t| step(&mut tile, t)).sum();
    let allocations = msgs::alloc::this_thread() - before;
    assert!(counted > 0, "no event in the counted steps");
    assert_eq!(allocations, 0, "400 steps with {counted} events and their field dumps made {allocations} allocations");
    assert_eq!(fields.len(), own.area(), "a dump holds every own cell");
    assert_eq!(fields, tile.fields(), "the reused dump is the dump");
}
