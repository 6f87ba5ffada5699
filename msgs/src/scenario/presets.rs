//! The built-in presets: the paper's two detection scenarios (Table 1), its navigation
//! scenario (Section 5, Table 2) and a larger swarm.

use super::*;

/// Table 1 values shared by both paper presets.
#[allow(clippy::too_many_arguments)]
fn table1(
    name: &str,
    size: i32,
    steps: u32,
    period: u32,
    targets: Vec<[i32; 2]>,
    obstacles: Vec<ObstacleArea>,
    uavs: Vec<UavStart>,
) -> Scenario {
    Scenario {
        name: name.to_string(),
        width: size,
        height: size,
        steps,
        seed: 1,
        strategy: Strategy::Pheromone,
        sd: 4,
        period,
        e_tau: 0.2,
        g_tau: 0.2,
        d_tau: 1.0,
        e_eps: 0.2,
        g_eps: 0.2,
        d_eps: 1.0,
        sigma0: 2.0,
        sigma_min: 0.1,
        d0: 4.0,
        q: 1.0,
        path_recovery: 0.0,
        lambda_ta: 1.0,
        lambda_th: -0.3,
        lambda_tr: 0.3,
        alpha: 1.0,
        beta: 1.0,
        p_random: 0.2,
        targets,
        obstacles,
        uavs,
        random_obstacles: 0,
        mission: Mission::Detect,
        leader: LeaderMode::Vector,
        region_x: 0,
        region_y: 0,
        region_w: 0,
        region_h: 0,
        sensor_ld: default_sensor_ld(),
        rho: default_rho(),
        flock_h: default_flock_h(),
        flock_eps: default_flock_eps(),
        c1: default_c1(),
        c2: default_c2(),
        comm_r: default_comm_r(),
        v_max: default_v_max(),
        nav_e: default_nav_e(),
        nav_g: default_nav_g(),
        nav_d: default_nav_d(),
        nav_warmup: default_nav_warmup(),
        nav_model: None,
        nav_field: None,
        nav_sight: None,
        nav_follow: None,
    }
}

fn area(x: i32, y: i32, w: i32, h: i32) -> ObstacleArea {
    ObstacleArea { x, y, w, h }
}

/// `n` UAVs on the southern edge, two cells apart, centred, facing north (a launch line).
fn launch_line(size: i32, n: i32) -> Vec<UavStart> {
    let x0 = size / 2 - n;
    (0..n).map(|k| UavStart { x: x0 + 2 * k, y: 1, heading: Heading::N }).collect()
}

/// `paper-50`: 50x50, 5 targets, T = 500, Nc = 3000, SD = 4; 8 UAVs, 4 obstacle areas.
pub fn paper_50() -> Scenario {
    table1(
        "paper-50",
        50,
        3000,
        500,
        vec![[6, 44], [43, 45], [25, 29], [11, 9], [45, 21]],
        vec![area(8, 30, 6, 8), area(30, 34, 10, 4), area(21, 12, 5, 9), area(37, 8, 4, 10)],
        launch_line(50, 8),
    )
}

/// `paper-100`: 100x100, 20 targets, T = 800, Nc = 10 000, SD = 4; 16 UAVs, 10 obstacle areas.
pub fn paper_100() -> Scenario {
    table1(
        "paper-100",
        100,
        10_000,
        800,
        vec![
            [5, 95],
            [95, 95],
            [50, 95],
            [25, 75],
            [75, 80],
            [45, 40],
            [90, 40],
            [10, 15],
            [50, 15],
            [85, 10],
            [65, 50],
            [30, 55],
            [95, 70],
            [5, 50],
            [60, 30],
            [35, 5],
            [75, 62],
            [15, 92],
            [55, 85],
            [88, 25],
        ],
        vec![
            area(10, 60, 12, 8),
            area(30, 20, 6, 18),
            area(55, 70, 18, 5),
            area(70, 25, 8, 12),
            area(40, 50, 10, 10),
            area(85, 55, 6, 15),
            area(15, 30, 8, 6),
            area(60, 5, 15, 4),
            area(20, 85, 10, 6),
            area(80, 85, 12, 5),
        ],
        launch_line(100, 16),
    )
}

/// `nav-100`: the whole mission of Section 5 (Table 2): a 100x100 task space with two
/// walls and 16 obstacle areas drawn from
/// the seed, a 20x20 target region with 6 targets in the east (centre (80, 55)), one leader
/// (UAV 0, sensorLD = 5, rho = 2) and 8 followers starting together in the south-west;
/// Nc = 500. After the leader arrives, the group detects and revisits (T = 100) inside the
/// region.
pub fn nav_100() -> Scenario {
    let mut uavs = vec![UavStart { x: 14, y: 14, heading: Heading::NE }];
    for y in [8, 10] {
        for x in [6, 8, 10, 12] {
            uavs.push(UavStart { x, y, heading: Heading::NE });
        }
    }
    let mut s = table1(
        "nav-100",
        100,
        500,
        100,
        vec![[73, 49], [86, 47], [79, 62], [71, 59], [84, 56], [77, 53]],
        // Walls: one across the diagonal south-west of the middle, one along the east.
        vec![area(30, 46, 26, 2), area(62, 12, 2, 28)],
        uavs,
    );
    s.mission = Mission::Navigate;
    s.random_obstacles = 16;
    s.region_x = 70;
    s.region_y = 45;
    s.region_w = 20;
    s.region_h = 20;
    s
}

/// `swarm-200`: the scale case. 200x200, 100 UAVs on a 10x10 grid of launch points (one
/// every 20 cells, so that every 25-cell tile of an 8x8 cut starts with one to four), 60 targets
/// and 12 obstacle areas, T = 800, Nc = 2000; every other value as Table 1. The targets are
/// spread by a fixed rule (a low-discrepancy sequence, off obstacles and launch points), not
/// drawn from the seed, so that every seed searches the same map.
pub fn swarm_200() -> Scenario {
    // each area's x or y range lies between two launch rows or columns
    let obstacles = vec![
        area(20, 42, 24, 6),
        area(72, 12, 6, 36),
        area(120, 32, 30, 6),
        area(162, 60, 6, 36),
        area(32, 112, 6, 28),
        area(80, 92, 36, 6),
        area(132, 122, 16, 16),
        area(60, 152, 30, 6),
        area(152, 165, 6, 25),
        area(100, 172, 8, 16),
        area(5, 172, 25, 6),
        area(172, 2, 12, 6),
    ];
    let blocked = |x: i32, y: i32| obstacles.iter().any(|a| x >= a.x && x < a.x + a.w && y >= a.y && y < a.y + a.h);
    let uavs: Vec<UavStart> =
        (0..10).flat_map(|j| (0..10).map(move |i| UavStart { x: 10 + 20 * i, y: 10 + 20 * j, heading: Heading::N })).collect();
    let launch = |x: i32, y: i32| uavs.iter().any(|u| u.x == x && u.y == y);
    // the 2-D Halton sequence (bases 2 and 3), skipping cells that are blocked or taken
    let halton = |mut i: u32, b: u32| {
        let (mut f, mut r) = (1.0f64, 0.0f64);
        while i > 0 {
            f /= b as f64;
            r += f * (i % b) as f64;
            i /= b;
        }
        r
    };
    let mut targets: Vec<[i32; 2]> = Vec::new();
    let mut i = 1;
    while targets.len() < 60 {
        let (x, y) = ((halton(i, 2) * 196.0) as i32 + 2, (halton(i, 3) * 196.0) as i32 + 2);
        if !blocked(x, y) && !launch(x, y) && !targets.contains(&[x, y]) {
            targets.push([x, y]);
        }
        i += 1;
    }
    let mut s = table1("swarm-200", 200, 2000, 800, targets, obstacles, Vec::new());
    s.uavs = uavs;
    s
}
