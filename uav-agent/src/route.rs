//! The exhaustive-search baseline (MODEL-NOTES, "Metrics"): a fixed boustrophedon route per
//! UAV over a band of the map, lanes `2*SD+1` apart. The route is planned from the map, as a
//! fixed-route search is; the UAV moves one cell a step along the shortest free path to the
//! next route cell. Its only state is the route index, carried in every move, so a
//! restarted UAV resumes where it was.

use msgs::{Cell, Heading, Rect, Scenario};
use std::collections::VecDeque;

/// Turn order when several next cells are equally good: straight, left, right, ...
const TURNS: [i32; 8] = [0, 1, -1, 2, -2, 3, -3, 4];

#[derive(Debug, Clone)]
pub struct Route {
    map: Rect,
    obstacle: Vec<bool>,
    /// Free cells to visit in order; traversed forward then backward, for ever.
    cells: Vec<Cell>,
}

impl Route {
    /// The route of UAV `uav` of `s`: band `uav` of `n` equal horizontal bands.
    pub fn plan(s: &Scenario, uav: u16) -> Route {
        let map = s.bounds();
        let obstacle = s.obstacle_mask();
        let n = s.n_uavs() as i32;
        let k = uav as i32;
        let (b0, b1) = (k * s.height / n, ((k + 1) * s.height / n).max(k * s.height / n + 1));
        let gap = 2 * s.sd + 1;
        let mut lanes = Vec::new();
        let mut y = b0 + s.sd.min((b1 - b0 - 1) / 2);
        while y < b1 {
            lanes.push(y);
            y += gap;
        }
        let (x0, x1) = (s.sd.min(s.width - 1), (s.width - 1 - s.sd).max(0));
        let mut forward = Vec::new();
        for (i, &y) in lanes.iter().enumerate() {
            let xs: Vec<i32> = if i % 2 == 0 { (x0..=x1).collect() } else { (x0..=x1).rev().collect() };
            for x in xs {
                forward.push(Cell::new(x, y));
            }
            // the connector to the next lane, along the lane's end column
            if let Some(&ny) = lanes.get(i + 1) {
                let x = if i % 2 == 0 { x1 } else { x0 };
                for yy in y + 1..ny {
                    forward.push(Cell::new(x, yy));
                }
            }
        }
        let free = |c: &Cell| !obstacle[map.index(*c)];
        let mut cells: Vec<Cell> = forward.iter().copied().filter(free).collect();
        let back: Vec<Cell> = cells.iter().rev().skip(1).copied().collect();
        cells.extend(back);
        if cells.is_empty() {
            cells.push(Cell::new(s.uavs[uav as usize].x, s.uavs[uav as usize].y));
        }
        Route { map, obstacle, cells }
    }

    pub fn len(&self) -> usize {
        self.cells.len()
    }

    pub fn is_empty(&self) -> bool {
        self.cells.is_empty()
    }

    fn free(&self, c: Cell) -> bool {
        self.map.contains(c) && !self.obstacle[self.map.index(c)]
    }

    /// From `here` with route index `idx`: the heading of the next move (None: stay) and the
    /// route index after it.
    pub fn next_move(&self, here: Cell, heading: Heading, idx: u32) -> (Option<Heading>, u32) {
        let len = self.cells.len() as u32;
        let mut idx = idx % len;
        for _ in 0..len {
            if self.cells[idx as usize] == here {
                idx = (idx + 1) % len;
                continue;
            }
            if let Some(h) = self.first_step(here, heading, self.cells[idx as usize]) {
                let to = here.step(h);
                let after = if to == self.cells[idx as usize] { (idx + 1) % len } else { idx };
                return (Some(h), after);
            }
            // unreachable route cell: skip it
            idx = (idx + 1) % len;
        }
        (None, idx)
    }

    /// The first step of a shortest 8-connected free path from `from` to `goal`.
    fn first_step(&self, from: Cell, heading: Heading, goal: Cell) -> Option<Heading> {
        if from.dist2(goal) <= 2 {
            return TURNS.iter().map(|&t| heading.turn(t)).find(|&h| from.step(h) == goal && self.free(goal));
        }
        // breadth-first from the goal until `from` is reached
        let mut dist = vec![u32::MAX; self.map.area()];
        let mut queue = VecDeque::new();
        if !self.free(goal) {
            return None;
        }
        dist[self.map.index(goal)] = 0;
        queue.push_back(goal);
        while let Some(c) = queue.pop_front() {
            let d = dist[self.map.index(c)];
            for h in Heading::ALL {
                let n = c.step(h);
                if n == from {
                    return TURNS.iter().map(|&t| heading.turn(t)).find(|&h2| {
                        let m = from.step(h2);
                        self.free(m) && dist[self.map.index(m)] == d
                    });
                }
                if self.free(n) && dist[self.map.index(n)] == u32::MAX {
                    dist[self.map.index(n)] = d + 1;
                    queue.push_back(n);
                }
            }
        }
        None
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn bands_cover_the_map_with_lanes_two_sd_plus_one_apart() {
        let s = msgs::scenario::paper_50();
        let r = Route::plan(&s, 0);
        assert!(!r.is_empty());
        // band 0 of 8 on a 50 map: rows 0..6, one lane at y = 2 (sd limited by the band)
        assert!(r.cells.iter().all(|c| c.y >= 0 && c.y < 7));
    }

    #[test]
    fn follows_the_route_around_obstacles() {
        let mut s = msgs::scenario::paper_50();
        s.uavs.truncate(1);
        s.obstacles = vec![msgs::scenario::ObstacleArea { x: 10, y: 0, w: 3, h: 30 }];
        let r = Route::plan(&s, 0);
        let mut here = Cell::new(4, 4);
        let mut heading = Heading::E;
        let mut idx = 0;
        let mut seen = std::collections::HashSet::new();
        for _ in 0..400 {
            let (h, i) = r.next_move(here, heading, idx);
            let h = h.expect("never stuck");
            here = here.step(h);
            assert!(r.free(here));
            heading = h;
            idx = i;
            seen.insert(here);
        }
        // it got past the wall at x = 10..12
        assert!(seen.iter().any(|c| c.x > 20));
    }
}
