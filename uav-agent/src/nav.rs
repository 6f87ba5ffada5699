//! Navigation (Section 5) as plain functions: the leader's vector pheromones and decision
//! (Eqs. 12-16, Algorithm 2) and its scalar counterpart (Fig. 10b), the followers' modified
//! Olfati-Saber law (Eqs. 17-24, Algorithm 3), and moving without passing through walls or
//! obstacles. Positions are continuous; cell `(x, y)` is the unit square centred on the point
//! `(x, y)` ([`msgs::cell_of`]).

use glam::DVec2;
pub use msgs::sight::{segment_clear, segment_meets_cell};
use msgs::{Cell, Heading, Peer, Rect, Scenario};

/// What a navigating UAV needs of the scenario.
#[derive(Debug, Clone)]
pub struct NavParams {
    pub map: Rect,
    pub region: Rect,
    /// The centre of the target region (a cell's point).
    pub centre: DVec2,
    pub leader: msgs::scenario::LeaderMode,
    pub sensor_ld: f64,
    pub rho: f64,
    pub h: f64,
    pub eps: f64,
    pub c1: f64,
    pub c2: f64,
    pub r: f64,
    pub v_max: f64,
    pub lambda_ta: f64,
    pub lambda_th: f64,
    pub lambda_tr: f64,
    pub leader_window: i32,
    pub sd: i32,
    /// `nav_sight = "line"`: the sensor sees free cells in its line of sight only.
    pub line_of_sight: bool,
    /// `nav_follow = "field"`: a follower with a wall between it and the leader, and a
    /// navigating UAV outside the region after the arrival, climb the guiding field.
    pub follow_field: bool,
}

impl NavParams {
    pub fn from_scenario(s: &Scenario) -> Self {
        let c = s.region_centre();
        NavParams {
            map: s.bounds(),
            region: s.region(),
            centre: DVec2::new(c.x as f64, c.y as f64),
            leader: s.leader,
            sensor_ld: s.sensor_ld,
            rho: s.rho,
            h: s.flock_h,
            eps: s.flock_eps,
            c1: s.c1,
            c2: s.c2,
            r: s.comm_r,
            v_max: s.v_max,
            lambda_ta: s.lambda_ta,
            lambda_th: s.lambda_th,
            lambda_tr: s.lambda_tr,
            leader_window: s.leader_window(),
            sd: s.sd,
            line_of_sight: s.nav_sight() == msgs::scenario::NavSight::Line,
            follow_field: s.nav_follow() == msgs::scenario::NavFollow::Field,
        }
    }
}

/// Eq. (18), the sigma-norm: `(sqrt(1 + eps |z|^2) - 1) / eps`.
pub fn sigma_norm(z: DVec2, eps: f64) -> f64 {
    ((1.0 + eps * z.length_squared()).sqrt() - 1.0) / eps
}

/// Eq. (23), the bump function `rho_h`: 1 on `[0, h)`, a half cosine down to 0 on `[h, 1)`,
/// 0 elsewhere.
pub fn bump(z: f64, h: f64) -> f64 {
    if (0.0..h).contains(&z) {
        1.0
    } else if (h..1.0).contains(&z) {
        0.5 * (1.0 + (std::f64::consts::PI * (z - h) / (1.0 - h)).cos())
    } else {
        0.0
    }
}

/// Eq. (20) with the sign this project chooses: `phi_alpha(z) = -1/z`. Printed as `+1/z` the
/// term pulls a follower toward every neighbour the harder the closer it is, which collapses
/// the flock onto a point; the minus sign makes it the separation term of Olfati-Saber's
/// gradient-based term (cohesion comes from the leader terms `c1`, `c2`). See docs/MODEL.md.
pub fn phi_alpha(z: f64) -> f64 {
    -1.0 / z
}

/// Eq. (21): `n_kj = (q_j - q_k) / sqrt(1 + eps |q_j - q_k|^2)` (Olfati-Saber's
/// sigma-gradient; the printed `||.||_sigma^2` under the root is read as the plain norm).
pub fn n_kj(qk: DVec2, qj: DVec2, eps: f64) -> DVec2 {
    let d = qj - qk;
    d / (1.0 + eps * d.length_squared()).sqrt()
}

/// Eq. (22) as printed: `a_kj = rho_h(||q_j - q_k||_sigma / r)`.
pub fn a_kj(qk: DVec2, qj: DVec2, eps: f64, r: f64, h: f64) -> f64 {
    bump(sigma_norm(qj - qk, eps) / r, h)
}

/// The sector (0 = E, 1 = NE, ... counter-clockwise) of bearing `d`: bearings in
/// `[45 k - 22.5, 45 k + 22.5)` degrees belong to sector `k`. `None` for the zero vector.
pub fn sector(d: DVec2) -> Option<usize> {
    if d == DVec2::ZERO {
        return None;
    }
    let b = (d.y.atan2(d.x).to_degrees() + 22.5).rem_euclid(360.0);
    Some(((b / 45.0).floor() as usize).min(7))
}

/// The compass heading of sector `k`.
pub fn heading_of(k: usize) -> Heading {
    Heading::from_index(k as i32)
}

/// Eq. (12): the vector pheromone at the leader's point `qi` (concentration `vi`) from point
/// `qj` (concentration `vj`): `(vi - vj) / |qi - qj| * (qi - qj) / |qi - qj|`. It points
/// toward the higher concentration. Zero when the points coincide.
pub fn vector_pheromone(qi: DVec2, vi: f64, qj: DVec2, vj: f64) -> DVec2 {
    let d = qi - qj;
    let n2 = d.length_squared();
    if n2 == 0.0 {
        return DVec2::ZERO;
    }
    d * ((vi - vj) / n2)
}

/// One sensed point of the leader's disc: its position and the three concentrations
/// (target, obstacle, path). The leader's target pheromone is the region's guiding field
/// plus the targets' own.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Point {
    pub q: DVec2,
    pub tau: f64,
    pub eps: f64,
    pub sigma: f64,
}

/// Eqs. (13)-(14): `s_d = lambda_Ta tau_d + lambda_Th eps_d + lambda_Tr sigma_d` for the 8
/// sectors, each `x_d` the sum of Eq. (12) over the sector's points. `here` holds the
/// concentrations at the leader's point `q`.
pub fn sector_vectors(p: &NavParams, q: DVec2, here: (f64, f64, f64), points: &[Point]) -> [DVec2; 8] {
    let mut s = [DVec2::ZERO; 8];
    for pt in points {
        let Some(k) = sector(pt.q - q) else { continue };
        let t = vector_pheromone(q, here.0, pt.q, pt.tau);
        let e = vector_pheromone(q, here.1, pt.q, pt.eps);
        let g = vector_pheromone(q, here.2, pt.q, pt.sigma);
        s[k] += p.lambda_ta * t + p.lambda_th * e + p.lambda_tr * g;
    }
    s
}

/// Eq. (15): `v = rho * s / |s|` for the `s_d` of largest norm (ties: the lowest sector).
/// Zero when every `s_d` is zero.
pub fn vector_velocity(s: &[DVec2; 8], rho: f64) -> DVec2 {
    let mut best = DVec2::ZERO;
    let mut best_n = 0.0;
    for v in s {
        let n = v.length();
        if n > best_n {
            best_n = n;
            best = *v;
        }
    }
    if best_n == 0.0 {
        DVec2::ZERO
    } else {
        best * (rho / best_n)
    }
}

/// The scalar leader (Fig. 10b): the sector with the largest weighted mean concentration
/// `lambda_Ta mean(tau) + lambda_Th mean(eps) + lambda_Tr mean(sigma)` (ties: the lowest
/// sector), and a move at `rho` toward the centroid of that sector's points.
pub fn scalar_velocity(p: &NavParams, q: DVec2, points: &[Point]) -> DVec2 {
    let mut sum = [(0.0f64, 0.0f64, 0.0f64, DVec2::ZERO, 0u32); 8];
    for pt in points {
        let Some(k) = sector(pt.q - q) else { continue };
        let e = &mut sum[k];
        e.0 += pt.tau;
        e.1 += pt.eps;
        e.2 += pt.sigma;
        e.3 += pt.q;
        e.4 += 1;
    }
    let mut best: Option<(f64, DVec2)> = None;
    for &(t, e, g, c, n) in &sum {
        if n == 0 {
            continue;
        }
        let n = n as f64;
        let b = p.lambda_ta * t / n + p.lambda_th * e / n + p.lambda_tr * g / n;
        if best.is_none_or(|(bb, _)| b > bb) {
            best = Some((b, c / n));
        }
    }
    match best {
        Some((_, c)) if c != q => (c - q) * (p.rho / (c - q).length()),
        _ => DVec2::ZERO,
    }
}

/// `v` scaled down to length `v_max` if longer.
pub fn clamp_speed(v: DVec2, v_max: f64) -> DVec2 {
    let n = v.length();
    if n > v_max {
        v * (v_max / n)
    } else {
        v
    }
}

/// Eq. (19) for follower `k` at `qk` with velocity `vk`: its peers `N_k` (Eq. 17, within
/// `r`), the leader's position and velocity; limited to `v_max`.
pub fn follower_velocity(p: &NavParams, qk: DVec2, vk: DVec2, peers: &[Peer], leader: (DVec2, DVec2)) -> DVec2 {
    let mut v = DVec2::ZERO;
    for j in peers {
        if (j.pos - qk).length() >= p.r {
            continue; // Eq. (17): strictly within r
        }
        let z = sigma_norm(j.pos - qk, p.eps);
        if z > 0.0 {
            v += phi_alpha(z) * n_kj(qk, j.pos, p.eps);
        }
        v += a_kj(qk, j.pos, p.eps, p.r, p.h) * (j.vel - vk);
    }
    v += -p.c1 * (qk - leader.0) - p.c2 * (vk - leader.1);
    clamp_speed(v, p.v_max)
}

/// The displacement a UAV at `q` actually makes when it wants `v`: `v` if the way is clear;
/// else a slide along one axis at the same speed (the axis of the larger component first,
/// in that component's direction); else none. So a UAV never passes through or ends in a
/// blocked cell, and slides along a wall it meets.
pub fn constrained(q: DVec2, v: DVec2, blocked: &impl Fn(Cell) -> bool) -> DVec2 {
    if v == DVec2::ZERO || segment_clear(q, q + v, blocked) {
        return v;
    }
    let speed = v.length();
    let along_x = DVec2::new(speed.copysign(v.x), 0.0);
    let along_y = DVec2::new(0.0, speed.copysign(v.y));
    let slides = if v.x.abs() >= v.y.abs() { [along_x, along_y] } else { [along_y, along_x] };
    for s in slides {
        if segment_clear(q, q + s, blocked) {
            return s;
        }
    }
    DVec2::ZERO
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    fn params() -> NavParams {
        let mut s = msgs::scenario::nav_100();
        s.random_obstacles = 0;
        NavParams::from_scenario(&s)
    }

    fn close(a: f64, b: f64) -> bool {
        (a - b).abs() < 1e-12
    }

    #[test]
    fn sigma_norm_by_hand() {
        // |z| = 1, eps = 0.1: (sqrt(1.1) - 1) / 0.1 = 0.488088...
        assert!(close(sigma_norm(DVec2::new(1.0, 0.0), 0.1), (1.1f64.sqrt() - 1.0) / 0.1));
        assert!(close(sigma_norm(DVec2::new(3.0, 4.0), 0.1), (3.5f64.sqrt() - 1.0) / 0.1));
        assert_eq!(sigma_norm(DVec2::ZERO, 0.1), 0.0);
        // differentiable everywhere, close to |z|^2 / 2 near 0
        assert!((sigma_norm(DVec2::new(1e-4, 0.0), 0.1) - 0.5e-8).abs() < 1e-15);
    }

    #[test]
    fn bump_at_h_and_one() {
        let h = 0.5;
        assert_eq!(bump(0.0, h), 1.0);
        assert_eq!(bump(0.4999, h), 1.0);
        assert_eq!(bump(h, h), 1.0); // cos(0) = 1: continuous at h
        assert!(close(bump(0.75, h), 0.5)); // halfway down
        assert!(bump(0.9999, h) < 1e-6);
        assert_eq!(bump(1.0, h), 0.0);
        assert_eq!(bump(1.5, h), 0.0);
        assert_eq!(bump(-0.1, h), 0.0);
    }

    #[test]
    fn phi_and_n_by_hand() {
        assert_eq!(phi_alpha(2.0), -0.5);
        let n = n_kj(DVec2::ZERO, DVec2::new(3.0, 4.0), 0.1);
        assert!(close(n.x, 3.0 / 3.5f64.sqrt()) && close(n.y, 4.0 / 3.5f64.sqrt()));
        // a_kj: at distance 1, sigma-norm 0.488 / r = 4 -> 0.122 < h: 1
        assert_eq!(a_kj(DVec2::ZERO, DVec2::new(1.0, 0.0), 0.1, 4.0, 0.5), 1.0);
        // at distance 4: sigma-norm 6.12 / 4 > 1: 0
        assert_eq!(a_kj(DVec2::ZERO, DVec2::new(4.0, 0.0), 0.1, 4.0, 0.5), 0.0);
    }

    #[test]
    fn sectors_at_their_edges() {
        let at = |deg: f64| sector(DVec2::new(deg.to_radians().cos(), deg.to_radians().sin()));
        assert_eq!(at(0.0), Some(0));
        assert_eq!(at(22.4), Some(0));
        // every edge 45 k + 22.5: just below belongs to sector k, just above to k + 1
        for k in 0..8 {
            let edge = 45.0 * k as f64 + 22.5;
            assert_eq!(at(edge - 1e-9), Some(k), "below edge {edge}");
            assert_eq!(at(edge + 1e-9), Some((k + 1) % 8), "above edge {edge}");
        }
        // an exact lattice bearing on no edge: (2, 1) is 26.57 deg, NE; (3, 1) 18.43, E
        assert_eq!(sector(DVec2::new(2.0, 1.0)), Some(1));
        assert_eq!(sector(DVec2::new(3.0, 1.0)), Some(0));
        assert_eq!(at(-22.6), Some(7));
        assert_eq!(at(90.0), Some(2));
        assert_eq!(at(180.0), Some(4));
        assert_eq!(at(-90.0), Some(6));
        assert_eq!(sector(DVec2::ZERO), None);
        for k in 0..8 {
            assert_eq!(at(45.0 * k as f64), Some(k));
        }
    }

    #[test]
    fn a_single_point_vector_pheromone() {
        // leader at (0,0) with tau 1; point (2,0) with tau 3: (1-3)/2 * (-1, 0) = (1, 0):
        // toward the higher concentration, norm |1 - 3| / 2.
        let v = vector_pheromone(DVec2::ZERO, 1.0, DVec2::new(2.0, 0.0), 3.0);
        assert_eq!(v, DVec2::new(1.0, 0.0));
        // a lower point behind: also toward the higher concentration, away from it
        let w = vector_pheromone(DVec2::ZERO, 1.0, DVec2::new(0.0, -4.0), 0.0);
        assert_eq!(w, DVec2::new(0.0, 0.25));
        assert_eq!(vector_pheromone(DVec2::ONE, 5.0, DVec2::ONE, 1.0), DVec2::ZERO);
        // through Eqs. 13-15: only target pheromone, one point NE
        let p = params();
        let pt = Point { q: DVec2::new(3.0, 3.0), tau: 10.0, eps: 0.0, sigma: 0.0 };
        let s = sector_vectors(&p, DVec2::ZERO, (0.0, 0.0, 0.0), &[pt]);
        assert!(s.iter().enumerate().all(|(k, v)| (k == 1) == (*v != DVec2::ZERO)));
        let v = vector_velocity(&s, p.rho);
        assert!(close(v.length(), p.rho) && close(v.x, v.y) && v.x > 0.0);
        // obstacle pheromone repels (lambda_Th < 0)
        let ob = Point { q: DVec2::new(1.0, 0.0), tau: 0.0, eps: 5.0, sigma: 0.0 };
        let v = vector_velocity(&sector_vectors(&p, DVec2::ZERO, (0.0, 0.0, 0.0), &[ob]), p.rho);
        assert!(v.x < 0.0 && close(v.y, 0.0), "{v}");
    }

    #[test]
    fn scalar_leader_heads_for_the_best_sector_centroid() {
        let p = params();
        let pts = [
            Point { q: DVec2::new(0.0, 2.0), tau: 1.0, eps: 0.0, sigma: 0.0 },
            Point { q: DVec2::new(0.0, 4.0), tau: 3.0, eps: 0.0, sigma: 0.0 },
            Point { q: DVec2::new(2.0, 0.0), tau: 1.5, eps: 0.0, sigma: 0.0 },
        ];
        // N has mean 2 (> E's 1.5): centroid (0, 3)
        let v = scalar_velocity(&p, DVec2::ZERO, &pts);
        assert!(close(v.x, 0.0) && close(v.y, p.rho));
    }

    #[test]
    fn the_speed_limit() {
        assert_eq!(clamp_speed(DVec2::new(3.0, 4.0), 2.5), DVec2::new(1.5, 2.0));
        assert_eq!(clamp_speed(DVec2::new(1.0, 1.0), 2.5), DVec2::new(1.0, 1.0));
        // a follower far from its leader is held to v_max
        let p = params();
        let v = follower_velocity(&p, DVec2::ZERO, DVec2::ZERO, &[], (DVec2::new(30.0, 40.0), DVec2::ZERO));
        assert!(close(v.length(), p.v_max));
        assert!(close(v.x / v.y, 0.75));
    }

    #[test]
    fn follower_law_by_hand() {
        let p = params();
        // no peers: -c1 (q - qL) - c2 (v - vL)
        let v = follower_velocity(&p, DVec2::new(1.0, 0.0), DVec2::new(0.5, 0.0), &[], (DVec2::ZERO, DVec2::new(1.0, 0.0)));
        assert!(close(v.x, -0.6 * 1.0 - 0.4 * (0.5 - 1.0)) && close(v.y, 0.0));
        // one peer at distance 1 east, at rest, as we are; leader on us at rest: pure
        // separation phi(z) n = -1/0.488 * (1/sqrt(1.1)) west
        let peer = Peer { uav: 2, pos: DVec2::new(1.0, 0.0), vel: DVec2::ZERO };
        let v = follower_velocity(&p, DVec2::ZERO, DVec2::ZERO, &[peer], (DVec2::ZERO, DVec2::ZERO));
        let z = (1.1f64.sqrt() - 1.0) / 0.1;
        assert!(close(v.x, (-1.0 / z) / 1.1f64.sqrt()) && close(v.y, 0.0), "{v}");
        // a peer beyond r is ignored
        let far = Peer { uav: 2, pos: DVec2::new(4.0, 0.0), vel: DVec2::ONE };
        assert_eq!(follower_velocity(&p, DVec2::ZERO, DVec2::ZERO, &[far], (DVec2::ZERO, DVec2::ZERO)), DVec2::ZERO);
    }

    #[test]
    fn segments_and_cells() {
        // the segment (0,0) -> (2,0) meets cells (0,0), (1,0), (2,0); not (1,1)
        let (a, b) = (DVec2::ZERO, DVec2::new(2.0, 0.0));
        assert!(segment_meets_cell(a, b, Cell::new(1, 0)));
        assert!(!segment_meets_cell(a, b, Cell::new(1, 1)));
        // a diagonal through a corner touches both cells beside it (closed squares)
        let (a, b) = (DVec2::ZERO, DVec2::new(1.0, 1.0));
        assert!(segment_meets_cell(a, b, Cell::new(1, 0)) && segment_meets_cell(a, b, Cell::new(0, 1)));
        let wall = |c: Cell| c.x == 2;
        assert!(!segment_clear(DVec2::ZERO, DVec2::new(3.0, 0.0), &wall));
        // blocked head-on, slides along the wall (y)
        let d = constrained(DVec2::new(1.0, 0.0), DVec2::new(2.0, 0.5), &wall);
        assert_eq!(d, DVec2::new(0.0, 2.0_f64.hypot(0.5)));
        // boxed in: stays
        assert_eq!(constrained(DVec2::ZERO, DVec2::new(1.0, 1.0), &|c: Cell| c != Cell::new(0, 0)), DVec2::ZERO);
    }

    proptest! {
        /// Whatever it wants, a UAV never ends a step in a blocked cell nor crosses one.
        #[test]
        fn never_inside_or_through_an_obstacle(
            qx in 2.0f64..18.0, qy in 2.0f64..18.0, vx in -3.0f64..3.0, vy in -3.0f64..3.0,
            blocks in proptest::collection::vec((0i32..20, 0i32..20), 0..60),
        ) {
            let q = DVec2::new(qx, qy);
            let here = msgs::cell_of(q);
            let blocks: Vec<Cell> = blocks.into_iter().map(|(x, y)| Cell::new(x, y)).filter(|&c| c != here).collect();
            let blocked = |c: Cell| blocks.contains(&c) || c.x < 0 || c.y < 0 || c.x >= 20 || c.y >= 20;
            let d = constrained(q, DVec2::new(vx, vy), &blocked);
            let end = q + d;
            prop_assert!(!blocked(msgs::cell_of(end)), "ended in {:?}", msgs::cell_of(end));
            // sampled along the way
            for i in 0..=100 {
                let p = q + d * (i as f64 / 100.0);
                prop_assert!(!blocked(msgs::cell_of(p)), "passed through {:?}", msgs::cell_of(p));
            }
        }
    }
}
