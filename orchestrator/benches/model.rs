//! Benchmarks that print figures (run with `cargo bench -p orchestrator`):
//! one field update of paper-100 (the whole map in one tile, and one tile of 4x4), and the
//! whole paper-100 run of 10,000 steps in-process.

use msgs::{Scenario, TileId, Tiling};
use orchestrator::runtime::world::World;
use place_agent::TileModel;
use std::hint::black_box;
use std::time::Instant;

fn field_update(s: &Scenario, tiling: &Tiling, tile: TileId, label: &str) {
    // Warm the model up to a realistic state (pheromone spread, obstacles known).
    let mut world = World::new(s, &Tiling::single(s.width, s.height));
    for t in 1..=300 {
        world.step(t, false);
    }
    let moves: Vec<msgs::Move> = world
        .uavs()
        .iter()
        .map(|u| msgs::Move {
            step: 301,
            uav: u.uav,
            from: u.cell,
            to: u.cell,
            heading: u.heading,
            mode: msgs::Mode::Info,
            route: 0,
            nav: None,
        })
        .collect();
    let model = TileModel::new(s, tiling, tile);
    let wanted: Vec<msgs::Move> = moves.iter().filter(|m| model.wants(m)).copied().collect();
    let n = 400;
    let mut best = f64::MAX;
    for _ in 0..5 {
        let mut m = model.clone();
        let start = Instant::now();
        for t in 1..=n {
            black_box(m.step(t, &wanted));
        }
        best = best.min(start.elapsed().as_secs_f64() / n as f64);
    }
    let cells = tiling.rect(tile).area();
    println!("field update {label:<28} {:>8.1} us/step  {:>6.1} ns/cell", best * 1e6, best * 1e9 / cells as f64);
}

fn main() {
    let s = msgs::scenario::paper_100();
    field_update(&s, &Tiling::single(100, 100), TileId::new(0, 0), "paper-100, 1x1 (10000 cells)");
    let t4 = Tiling::even(100, 100, 4, 4, 1).unwrap();
    field_update(&s, &t4, TileId::new(1, 1), "paper-100, tile 1_1 of 4x4");

    let start = Instant::now();
    let mut world = World::new(&s, &Tiling::single(100, 100));
    for t in 1..=s.steps {
        black_box(world.step(t, false));
    }
    let secs = start.elapsed().as_secs_f64();
    println!(
        "whole run paper-100, {} steps in-process (model only, no files): {:.2} s = {:.0} steps/s",
        s.steps,
        secs,
        s.steps as f64 / secs
    );
}
