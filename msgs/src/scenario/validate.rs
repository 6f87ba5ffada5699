//! Checking a scenario: every key's range, and how the keys fit together; an error names
//! the key and the value at fault.

use super::*;

/// A scenario that cannot be used, naming the key and the value at fault.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ScenarioError {
    #[error("scenario key `{key}` = {value}: {reason}")]
    Invalid { key: String, value: String, reason: String },
    #[error("scenario {source_name}: {message}")]
    Parse { source_name: String, message: String },
    #[error("unknown scenario `{0}`: not a preset (paper-50, paper-100, nav-100, swarm-200) and not a readable file")]
    Unknown(String),
}

pub(super) fn invalid(key: impl Into<String>, value: impl ToString, reason: impl Into<String>) -> ScenarioError {
    ScenarioError::Invalid { key: key.into(), value: value.to_string(), reason: reason.into() }
}

/// `v` in `[0, 1)`.
pub(super) fn unit(key: &str, v: f64) -> Result<(), ScenarioError> {
    closed_open(key, v, 0.0, 1.0, "must lie in [0, 1)")
}

/// `v` in `(0, 1)`.
pub(super) fn open(key: &str, v: f64) -> Result<(), ScenarioError> {
    if v.is_finite() && v > 0.0 && v < 1.0 {
        Ok(())
    } else {
        Err(invalid(key, v, "must lie in (0, 1)"))
    }
}

pub(super) fn closed_open(key: &str, v: f64, lo: f64, hi: f64, reason: &str) -> Result<(), ScenarioError> {
    if v.is_finite() && (lo..hi).contains(&v) {
        Ok(())
    } else {
        Err(invalid(key, v, reason))
    }
}

/// `v` finite and `> 0`.
pub(super) fn positive(key: &str, v: f64) -> Result<(), ScenarioError> {
    if v.is_finite() && v > 0.0 {
        Ok(())
    } else {
        Err(invalid(key, v, "must be a finite number > 0"))
    }
}

/// `v` in `[lo, hi]`.
pub(super) fn closed(key: &str, v: f64, lo: f64, hi: f64) -> Result<(), ScenarioError> {
    if v.is_finite() && v >= lo && v <= hi {
        Ok(())
    } else {
        Err(invalid(key, v, format!("must lie in [{lo}, {hi}]")))
    }
}

/// `[x, x+w) x [y, y+h)` is non-empty and inside a `width x height` map (in 64 bits: any
/// `i32`s are fine).
pub(super) fn inside(x: i32, y: i32, w: i32, h: i32, width: i32, height: i32) -> bool {
    let (x, y, w, h) = (i64::from(x), i64::from(y), i64::from(w), i64::from(h));
    w >= 1 && h >= 1 && x >= 0 && y >= 0 && x + w <= i64::from(width) && y + h <= i64::from(height)
}

impl Scenario {
    /// Check every range; the error names the first bad key and its value. The ranges are
    /// listed in docs/MODEL.md ("Validation ranges"); sizes and counts are checked before
    /// anything proportional to them is computed, in 64-bit arithmetic, so no input overflows.
    pub fn validate(&self) -> Result<(), ScenarioError> {
        self.validate_sizes()?;
        self.validate_rates()?;
        // every key's range, whatever the mission: a detection scenario records them too
        self.validate_navigation_ranges()?;
        if self.navigates() {
            // before the obstacle mask: the seeded areas keep clear of the region by sensor_ld
            self.validate_navigation_params()?;
        }
        self.validate_cells()?;
        if self.navigates() {
            self.validate_region()?;
        }
        Ok(())
    }

    /// The map, the sensor, the clock, the seed and the counts.
    fn validate_sizes(&self) -> Result<(), ScenarioError> {
        let s = self;
        for (key, v) in [("width", s.width), ("height", s.height)] {
            if !(1..=MAX_SIDE).contains(&v) {
                return Err(invalid(key, v, format!("must lie in 1..={MAX_SIDE} cells")));
            }
        }
        if !(1..=MAX_SD).contains(&s.sd) {
            return Err(invalid("sd", s.sd, format!("the sensor radius must lie in 1..={MAX_SD}")));
        }
        let diameter = 2 * s.sd + 1;
        if s.width < diameter {
            return Err(invalid("width", s.width, format!("the map is smaller than the sensor (2*sd+1 = {diameter})")));
        }
        if s.height < diameter {
            return Err(invalid("height", s.height, format!("the map is smaller than the sensor (2*sd+1 = {diameter})")));
        }
        if !(1..=MAX_STEPS).contains(&s.steps) {
            return Err(invalid("steps", s.steps, format!("must lie in 1..={MAX_STEPS}")));
        }
        if s.period < 1 {
            return Err(invalid("period", s.period, "the revisit period T must be at least 1"));
        }
        if s.seed > MAX_SEED {
            return Err(invalid(
                "seed",
                s.seed,
                format!("must lie in 0..={MAX_SEED}: TOML integers are signed 64-bit, and a larger seed could not be written to scenario.toml and read back"),
            ));
        }
        let counts = [
            ("targets", s.targets.len(), MAX_TARGETS),
            ("uavs", s.uavs.len(), MAX_UAVS),
            ("obstacles", s.obstacles.len(), MAX_OBSTACLES),
            ("random_obstacles", s.random_obstacles as usize, MAX_RANDOM_OBSTACLES),
        ];
        for (key, n, max) in counts {
            if n > max {
                let value = if key == "random_obstacles" { n.to_string() } else { format!("{n} entries") };
                return Err(invalid(key, value, format!("at most {max}")));
            }
        }
        if s.targets.is_empty() {
            return Err(invalid("targets", "[]", "at least one target is needed"));
        }
        if s.uavs.is_empty() {
            return Err(invalid("uavs", "[]", "at least one UAV is needed"));
        }
        Ok(())
    }

    /// The pheromone and decision parameters (Eqs. 1-9).
    fn validate_rates(&self) -> Result<(), ScenarioError> {
        let s = self;
        unit("e_tau", s.e_tau)?;
        unit("g_tau", s.g_tau)?;
        unit("e_eps", s.e_eps)?;
        unit("g_eps", s.g_eps)?;
        unit("path_recovery", s.path_recovery)?;
        closed("d_tau", s.d_tau, 0.0, MAX_AMOUNT)?;
        closed("d_eps", s.d_eps, 0.0, MAX_AMOUNT)?;
        closed("d0", s.d0, 0.0, MAX_D0)?;
        closed("alpha", s.alpha, 0.0, MAX_EXPONENT)?;
        closed("beta", s.beta, 0.0, MAX_EXPONENT)?;
        positive("sigma0", s.sigma0)?;
        closed("sigma0", s.sigma0, 0.0, MAX_AMOUNT)?;
        if !(s.sigma_min.is_finite() && s.sigma_min >= 0.0 && s.sigma_min <= s.sigma0) {
            return Err(invalid("sigma_min", s.sigma_min, format!("must lie in [0, sigma0 = {}]", s.sigma0)));
        }
        positive("q", s.q)?;
        closed("q", s.q, 0.0, MAX_AMOUNT)?;
        closed("lambda_ta", s.lambda_ta, 0.0, 1.0)?;
        closed("lambda_th", s.lambda_th, -1.0, 0.0)?;
        closed("lambda_tr", s.lambda_tr, 0.0, 1.0)?;
        closed("p_random", s.p_random, 0.0, 1.0)
    }

    /// Obstacle areas, targets and UAV starts: inside the map, not on obstacles.
    fn validate_cells(&self) -> Result<(), ScenarioError> {
        let s = self;
        let map = self.bounds();
        for (i, o) in s.obstacles.iter().enumerate() {
            if !inside(o.x, o.y, o.w, o.h, s.width, s.height) {
                return Err(invalid(
                    format!("obstacles[{i}]"),
                    format!("{{x = {}, y = {}, w = {}, h = {}}}", o.x, o.y, o.w, o.h),
                    "must be a non-empty rectangle inside the map",
                ));
            }
        }
        let obstacle = self.obstacle_mask();
        let mut seen = std::collections::HashSet::with_capacity(s.targets.len());
        for (i, t) in s.targets.iter().enumerate() {
            let c = Cell::new(t[0], t[1]);
            if !map.contains(c) {
                return Err(invalid(format!("targets[{i}]"), format!("[{}, {}]", t[0], t[1]), "outside the map"));
            }
            if obstacle[map.index(c)] {
                return Err(invalid(format!("targets[{i}]"), format!("[{}, {}]", t[0], t[1]), "lies on an obstacle"));
            }
            if !seen.insert(c) {
                return Err(invalid(format!("targets[{i}]"), format!("[{}, {}]", t[0], t[1]), "a second target on the same cell"));
            }
        }
        for (i, u) in s.uavs.iter().enumerate() {
            let c = Cell::new(u.x, u.y);
            if !map.contains(c) {
                return Err(invalid(format!("uavs[{i}]"), format!("{{x = {}, y = {}}}", u.x, u.y), "outside the map"));
            }
            if obstacle[map.index(c)] {
                return Err(invalid(format!("uavs[{i}]"), format!("{{x = {}, y = {}}}", u.x, u.y), "starts on an obstacle"));
            }
        }
        Ok(())
    }

    fn validate_region(&self) -> Result<(), ScenarioError> {
        let s = self;
        let map = s.bounds();
        let c = s.region_centre();
        if s.obstacle_mask()[map.index(c)] {
            return Err(invalid("region_x/region_y/region_w/region_h", format!("centre {c}"), "the region's centre lies on an obstacle"));
        }
        Ok(())
    }

    /// How the keys of Section 5 fit the map and the sensor (navigation only).
    fn validate_navigation_params(&self) -> Result<(), ScenarioError> {
        let s = self;
        let r = s.region();
        if !inside(r.x0, r.y0, r.w, r.h, s.width, s.height) {
            return Err(invalid(
                "region_x/region_y/region_w/region_h",
                format!("{}/{}/{}/{}", r.x0, r.y0, r.w, r.h),
                "the target region must be a non-empty rectangle inside the map",
            ));
        }
        // A UAV moves only where its window shows it the cells (see docs/MODEL.md).
        if s.rho + 1.5 > s.leader_window() as f64 {
            return Err(invalid("rho", s.rho, format!("the leader must see where it moves: rho + 1.5 <= {}", s.leader_window())));
        }
        if s.v_max + 1.5 > s.sd as f64 {
            return Err(invalid("v_max", s.v_max, format!("a follower must see where it moves: v_max + 1.5 <= sd = {}", s.sd)));
        }
        Ok(())
    }

    /// The ranges of the scalar keys of Section 5 (Table 2), checked for every mission; how
    /// they fit the map and the sensor only in navigation ([`Self::validate_navigation_params`]).
    fn validate_navigation_ranges(&self) -> Result<(), ScenarioError> {
        let s = self;
        positive("sensor_ld", s.sensor_ld)?;
        positive("rho", s.rho)?;
        positive("comm_r", s.comm_r)?;
        positive("v_max", s.v_max)?;
        if s.sensor_ld > 20.0 {
            return Err(invalid("sensor_ld", s.sensor_ld, "at most 20 cells"));
        }
        if s.comm_r > 20.0 {
            return Err(invalid("comm_r", s.comm_r, "at most 20 cells"));
        }
        open("flock_h", s.flock_h)?;
        open("flock_eps", s.flock_eps)?;
        closed("c1", s.c1, 0.0, MAX_AMOUNT)?;
        closed("c2", s.c2, 0.0, MAX_AMOUNT)?;
        closed("nav_d", s.nav_d, 0.0, MAX_AMOUNT)?;
        for (key, v) in [("nav_e", s.nav_e), ("nav_g", s.nav_g)] {
            unit(key, v)?;
        }
        if s.nav_warmup > 100_000 {
            return Err(invalid("nav_warmup", s.nav_warmup, "at most 100000 steps"));
        }
        Ok(())
    }
}
