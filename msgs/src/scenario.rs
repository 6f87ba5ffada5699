//! Scenarios: every parameter of the paper's Table 1 plus those the paper omits.
//!
//! A scenario is a flat TOML document (flat so that any scalar can be named on a command
//! line, `p_random=0.1`). A file may start from a preset with `base = "paper-50"` and override
//! keys. Unknown keys and out-of-range values are errors that name the key and the value.
//! The scenario also travels on the wire (the orchestrator hands it to every agent), which is
//! why it lives in `msgs`.

use crate::grid::{Cell, Heading, Rect};
use serde::{Deserialize, Serialize};
use std::path::Path;

/// How the UAVs choose their moves.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Strategy {
    /// The paper's digital-pheromone detection and revisit (Section 4).
    Pheromone,
    /// The exhaustive-search baseline: a fixed boustrophedon route per UAV.
    Exhaustive,
}

impl Strategy {
    pub fn parse(s: &str) -> Option<Strategy> {
        match s {
            "pheromone" => Some(Strategy::Pheromone),
            "exhaustive" => Some(Strategy::Exhaustive),
            _ => None,
        }
    }
}

/// What the swarm does: the detection-and-revisit of Section 4 over the whole map, or the
/// whole mission of Section 5 (a leader on vector pheromones guides the followers to the
/// target region, where everyone switches to detection and revisit).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Mission {
    Detect,
    Navigate,
}

/// How the leader reads the pheromones (Section 5.1.1 and the comparison of Fig. 10).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum LeaderMode {
    /// Eqs. (12)-(15): the sector with the largest weighted vector pheromone.
    Vector,
    /// The same eight sectors with the weighted mean concentration; move toward the best
    /// sector's centre.
    Scalar,
}

impl LeaderMode {
    pub fn parse(s: &str) -> Option<LeaderMode> {
        match s {
            "vector" => Some(LeaderMode::Vector),
            "scalar" => Some(LeaderMode::Scalar),
            _ => None,
        }
    }
    pub fn name(self) -> &'static str {
        match self {
            LeaderMode::Vector => "vector",
            LeaderMode::Scalar => "scalar",
        }
    }
}

/// A rectangular obstacle area `[x, x+w) x [y, y+h)`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ObstacleArea {
    pub x: i32,
    pub y: i32,
    pub w: i32,
    pub h: i32,
}

/// Where a UAV starts and which way it faces.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct UavStart {
    pub x: i32,
    pub y: i32,
    pub heading: Heading,
}

/// Every parameter of a run. Field names are the TOML keys.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Scenario {
    /// A label for humans; presets use their own name.
    #[serde(default = "default_name")]
    pub name: String,
    /// Map width W (cells).
    pub width: i32,
    /// Map height H (cells).
    pub height: i32,
    /// Nc: number of steps.
    pub steps: u32,
    /// The scenario seed; every random draw derives from it.
    #[serde(default = "default_seed")]
    pub seed: u64,
    #[serde(default = "default_strategy")]
    pub strategy: Strategy,
    /// SD: sensor radius (cells).
    pub sd: i32,
    /// T: revisit period (steps).
    pub period: u32,
    /// E_tau, G_tau, d_tau: target pheromone evaporation, diffusion, deposit.
    pub e_tau: f64,
    pub g_tau: f64,
    pub d_tau: f64,
    /// E_eps, G_eps, d_eps: obstacle pheromone evaporation, diffusion, deposit.
    pub e_eps: f64,
    pub g_eps: f64,
    pub d_eps: f64,
    /// sigma_0, sigma_min: initial and minimum path pheromone.
    pub sigma0: f64,
    pub sigma_min: f64,
    /// D_0: range of influence of a UAV on the path pheromone; Q: attenuation coefficient.
    pub d0: f64,
    pub q: f64,
    /// Optional recovery of the path pheromone toward sigma_0 per step (0 = off, the paper).
    #[serde(default)]
    pub path_recovery: f64,
    /// lambda_Ta, lambda_Th, lambda_Tr: weights of the three pheromones in Eq. 9.
    pub lambda_ta: f64,
    pub lambda_th: f64,
    pub lambda_tr: f64,
    /// alpha, beta: exponents of Eq. 9.
    #[serde(default = "one")]
    pub alpha: f64,
    #[serde(default = "one")]
    pub beta: f64,
    /// Probability that a UAV is in the random subgroup at a step.
    #[serde(default = "default_p_random")]
    pub p_random: f64,
    /// Target cells `[x, y]`; the id of a target is its index.
    pub targets: Vec<[i32; 2]>,
    /// Obstacle areas.
    #[serde(default)]
    pub obstacles: Vec<ObstacleArea>,
    /// UAV start cells and headings; the id of a UAV is its index.
    pub uavs: Vec<UavStart>,
    /// Obstacle areas drawn from the seed, besides `obstacles` (see [`Scenario::obstacle_areas`]).
    #[serde(default)]
    pub random_obstacles: u32,

    // ---- Navigation (Section 5, Table 2); used when `mission = "navigate"`. UAV 0 leads.
    #[serde(default = "default_mission")]
    pub mission: Mission,
    #[serde(default = "default_leader")]
    pub leader: LeaderMode,
    /// The target region `[region_x, region_x + region_w) x [region_y, region_y + region_h)`.
    #[serde(default)]
    pub region_x: i32,
    #[serde(default)]
    pub region_y: i32,
    #[serde(default)]
    pub region_w: i32,
    #[serde(default)]
    pub region_h: i32,
    /// sensorLD: the leader's sensor radius (continuous, cells).
    #[serde(default = "default_sensor_ld")]
    pub sensor_ld: f64,
    /// rho: the leader's speed (Eq. 15), cells per step.
    #[serde(default = "default_rho")]
    pub rho: f64,
    /// h of the bump function (Eq. 23).
    #[serde(default = "default_flock_h")]
    pub flock_h: f64,
    /// epsilon of the sigma-norm (Eq. 18).
    #[serde(default = "default_flock_eps")]
    pub flock_eps: f64,
    /// c1, c2: weights of the leader's position and velocity in Eq. (19).
    #[serde(default = "default_c1")]
    pub c1: f64,
    #[serde(default = "default_c2")]
    pub c2: f64,
    /// r: the followers' communication radius (Eq. 17), cells. The paper gives none.
    #[serde(default = "default_comm_r")]
    pub comm_r: f64,
    /// The followers' speed limit, cells per step. Eq. (19) as printed is unbounded.
    #[serde(default = "default_v_max")]
    pub v_max: f64,
    /// The guiding field the target region emits: evaporation, diffusion, deposit per
    /// region cell and step (Eqs. 1-4 with its own values), and the steps it has been
    /// emitting before the mission starts.
    #[serde(default = "default_nav_e")]
    pub nav_e: f64,
    #[serde(default = "default_nav_g")]
    pub nav_g: f64,
    #[serde(default = "default_nav_d")]
    pub nav_d: f64,
    #[serde(default = "default_nav_warmup")]
    pub nav_warmup: u32,
}

fn default_name() -> String {
    "custom".to_string()
}
fn default_seed() -> u64 {
    1
}
fn default_strategy() -> Strategy {
    Strategy::Pheromone
}
fn one() -> f64 {
    1.0
}
fn default_p_random() -> f64 {
    0.2
}
fn default_mission() -> Mission {
    Mission::Detect
}
fn default_leader() -> LeaderMode {
    LeaderMode::Vector
}
fn default_sensor_ld() -> f64 {
    5.0
}
fn default_rho() -> f64 {
    2.0
}
fn default_flock_h() -> f64 {
    0.5
}
fn default_flock_eps() -> f64 {
    0.1
}
fn default_c1() -> f64 {
    0.6
}
fn default_c2() -> f64 {
    0.4
}
fn default_comm_r() -> f64 {
    4.0
}
fn default_v_max() -> f64 {
    2.5
}
fn default_nav_e() -> f64 {
    0.002
}
fn default_nav_g() -> f64 {
    0.9
}
fn default_nav_d() -> f64 {
    100.0
}
fn default_nav_warmup() -> u32 {
    1500
}

/// A scenario that cannot be used, naming the key and the value at fault.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ScenarioError {
    #[error("scenario key `{key}` = {value}: {reason}")]
    Invalid { key: String, value: String, reason: String },
    #[error("scenario {source_name}: {message}")]
    Parse { source_name: String, message: String },
    #[error("unknown scenario `{0}`: not a preset (paper-50, paper-100, nav-100) and not a readable file")]
    Unknown(String),
}

fn invalid(key: impl Into<String>, value: impl ToString, reason: impl Into<String>) -> ScenarioError {
    ScenarioError::Invalid { key: key.into(), value: value.to_string(), reason: reason.into() }
}

/// `v` in `[0, 1)`.
fn unit(key: &str, v: f64) -> Result<(), ScenarioError> {
    closed_open(key, v, 0.0, 1.0, "must lie in [0, 1)")
}

/// `v` in `(0, 1)`.
fn open(key: &str, v: f64) -> Result<(), ScenarioError> {
    if v.is_finite() && v > 0.0 && v < 1.0 {
        Ok(())
    } else {
        Err(invalid(key, v, "must lie in (0, 1)"))
    }
}

fn closed_open(key: &str, v: f64, lo: f64, hi: f64, reason: &str) -> Result<(), ScenarioError> {
    if v.is_finite() && (lo..hi).contains(&v) {
        Ok(())
    } else {
        Err(invalid(key, v, reason))
    }
}

/// `v` finite and `> 0`.
fn positive(key: &str, v: f64) -> Result<(), ScenarioError> {
    if v.is_finite() && v > 0.0 {
        Ok(())
    } else {
        Err(invalid(key, v, "must be a finite number > 0"))
    }
}

/// `v` in `[lo, hi]`.
fn closed(key: &str, v: f64, lo: f64, hi: f64) -> Result<(), ScenarioError> {
    if v.is_finite() && v >= lo && v <= hi {
        Ok(())
    } else {
        Err(invalid(key, v, format!("must lie in [{lo}, {hi}]")))
    }
}

/// `[x, x+w) x [y, y+h)` is non-empty and inside a `width x height` map (in 64 bits: any
/// `i32`s are fine).
fn inside(x: i32, y: i32, w: i32, h: i32, width: i32, height: i32) -> bool {
    let (x, y, w, h) = (i64::from(x), i64::from(y), i64::from(w), i64::from(h));
    w >= 1 && h >= 1 && x >= 0 && y >= 0 && x + w <= i64::from(width) && y + h <= i64::from(height)
}

/// The largest map side (cells): a map of at most 10^8 cells, whose indices fit `i32`.
pub const MAX_SIDE: i32 = 10_000;
/// The largest sensor radius `sd`: a window of about 31,000 cells.
pub const MAX_SD: i32 = 100;
/// The largest number of steps `Nc`.
pub const MAX_STEPS: u32 = 10_000_000;
/// The largest seed: TOML integers are `i64`, so a seed above `i64::MAX` could not be
/// written to `scenario.toml` and read back. Such seeds are refused, never wrapped.
pub const MAX_SEED: u64 = i64::MAX as u64;
/// Target ids and UAV ids are `u16` on the wire.
pub const MAX_TARGETS: usize = u16::MAX as usize;
pub const MAX_UAVS: usize = u16::MAX as usize;
pub const MAX_OBSTACLES: usize = 10_000;
pub const MAX_RANDOM_OBSTACLES: usize = 1_000;
/// `d0` beyond the diagonal of the largest map changes nothing.
pub const MAX_D0: f64 = 20_000.0;
/// The largest deposit, `sigma0`, `q`, `c1`, `c2`: fields stay finite over `MAX_STEPS` steps.
pub const MAX_AMOUNT: f64 = 1e6;
/// The largest `alpha`, `beta` of Eq. 9.
pub const MAX_EXPONENT: f64 = 10.0;

/// The largest scenario file read (bytes).
pub const MAX_FILE: u64 = 16 << 20;

/// The names of the built-in presets.
pub const PRESETS: [&str; 4] = ["paper-50", "paper-100", "nav-100", "swarm-200"];

impl Scenario {
    /// A preset by name.
    pub fn preset(name: &str) -> Option<Scenario> {
        match name {
            "paper-50" => Some(paper_50()),
            "paper-100" => Some(paper_100()),
            "nav-100" => Some(nav_100()),
            "swarm-200" => Some(swarm_200()),
            _ => None,
        }
    }

    /// A preset name or a path to a TOML file.
    pub fn load(name_or_path: &str) -> Result<Scenario, ScenarioError> {
        if let Some(s) = Scenario::preset(name_or_path) {
            return Ok(s);
        }
        use std::io::Read;
        let path = Path::new(name_or_path);
        let file = std::fs::File::open(path).map_err(|_| ScenarioError::Unknown(name_or_path.to_string()))?;
        // at most MAX_FILE bytes are read: `--scenario /dev/zero` must not eat the memory
        let mut bytes = Vec::new();
        file.take(MAX_FILE + 1).read_to_end(&mut bytes).map_err(|_| ScenarioError::Unknown(name_or_path.to_string()))?;
        if bytes.len() as u64 > MAX_FILE {
            return Err(ScenarioError::Parse { source_name: name_or_path.to_string(), message: format!("larger than {MAX_FILE} bytes") });
        }
        let text = String::from_utf8(bytes)
            .map_err(|e| ScenarioError::Parse { source_name: name_or_path.to_string(), message: format!("not UTF-8 text: {e}") })?;
        Scenario::from_toml(&text, name_or_path)
    }

    /// Parse and validate a TOML scenario. `base = "<preset>"` starts from that preset.
    pub fn from_toml(text: &str, source_name: &str) -> Result<Scenario, ScenarioError> {
        let table: toml::Table = text
            .parse()
            .map_err(|e: toml::de::Error| ScenarioError::Parse { source_name: source_name.to_string(), message: e.to_string() })?;
        Scenario::from_table(table, source_name)
    }

    fn from_table(mut table: toml::Table, source_name: &str) -> Result<Scenario, ScenarioError> {
        let merged = match table.remove("base") {
            Some(toml::Value::String(base)) => {
                let preset = Scenario::preset(&base)
                    .ok_or_else(|| invalid("base", format!("{base:?}"), "not a preset (paper-50, paper-100, nav-100)"))?;
                let mut t = preset.to_table();
                for (k, v) in table {
                    t.insert(k, v);
                }
                t
            }
            Some(other) => return Err(invalid("base", other, "must be a preset name in quotes")),
            None => table,
        };
        let s: Scenario = toml::Value::Table(merged).try_into().map_err(|e: toml::de::Error| ScenarioError::Parse {
            source_name: source_name.to_string(),
            message: e.message().to_string(),
        })?;
        s.validate()?;
        Ok(s)
    }

    /// The scenario as a TOML table (for `base` merges and overrides).
    pub fn to_table(&self) -> toml::Table {
        toml::Table::try_from(self).expect("a scenario always serialises")
    }

    pub fn to_toml(&self) -> String {
        toml::to_string(self).expect("a scenario always serialises")
    }

    /// Set one scalar key from its text form (`--param p_random=0.1`), then re-validate.
    pub fn with_param(&self, key: &str, value: &str) -> Result<Scenario, ScenarioError> {
        if self.seed > MAX_SEED {
            return Err(invalid("seed", self.seed, format!("must lie in 0..={MAX_SEED} (TOML integers are signed 64-bit)")));
        }
        let mut t = self.to_table();
        let old = t.get(key).ok_or_else(|| invalid(key, value, "no such scenario key"))?;
        let new = match old {
            toml::Value::Integer(_) => {
                value.parse::<i64>().map(toml::Value::Integer).map_err(|_| invalid(key, value, "expected an integer"))?
            }
            toml::Value::Float(_) => value.parse::<f64>().map(toml::Value::Float).map_err(|_| invalid(key, value, "expected a number"))?,
            toml::Value::String(_) => toml::Value::String(value.to_string()),
            _ => return Err(invalid(key, value, "not a scalar key")),
        };
        t.insert(key.to_string(), new);
        Scenario::from_table(t, "parameter override")
    }

    /// Check every range; the error names the first bad key and its value. The ranges are
    /// listed in docs/MODEL.md ("Validation ranges"); sizes and counts are checked before
    /// anything proportional to them is computed, in 64-bit arithmetic, so no input overflows.
    pub fn validate(&self) -> Result<(), ScenarioError> {
        self.validate_sizes()?;
        self.validate_rates()?;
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

    /// The scalar keys of Section 5 (Table 2).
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
        // A UAV moves only where its window shows it the cells (see docs/MODEL.md).
        if s.rho + 1.5 > s.leader_window() as f64 {
            return Err(invalid("rho", s.rho, format!("the leader must see where it moves: rho + 1.5 <= {}", s.leader_window())));
        }
        if s.v_max + 1.5 > s.sd as f64 {
            return Err(invalid("v_max", s.v_max, format!("a follower must see where it moves: v_max + 1.5 <= sd = {}", s.sd)));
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

    /// Whether this is the whole mission of Section 5.
    pub fn navigates(&self) -> bool {
        self.mission == Mission::Navigate
    }

    /// The target region (navigation).
    pub fn region(&self) -> Rect {
        Rect::new(self.region_x, self.region_y, self.region_w, self.region_h)
    }

    /// The centre of the target region: the cell in the middle (rounding up).
    pub fn region_centre(&self) -> Cell {
        Cell::new(self.region_x + self.region_w / 2, self.region_y + self.region_h / 2)
    }

    /// The radius of the leader's window: every cell whose point lies within `sensor_ld` of
    /// a position in the leader's cell.
    pub fn leader_window(&self) -> i32 {
        (self.sensor_ld + std::f64::consts::FRAC_1_SQRT_2).ceil() as i32
    }

    /// The radius of the largest window a place agent serves, and so of its halo.
    pub fn halo(&self) -> i32 {
        if self.navigates() {
            self.sd.max(self.leader_window())
        } else {
            self.sd
        }
    }

    /// The largest distance a UAV moves in one step (cells).
    pub fn max_speed(&self) -> f64 {
        if self.navigates() {
            self.rho.max(self.v_max).max(std::f64::consts::SQRT_2)
        } else {
            std::f64::consts::SQRT_2
        }
    }

    /// Every obstacle area: the fixed `obstacles`, then `random_obstacles` areas drawn from
    /// the seed. A drawn area is 3 to 8 cells a side, keeps 3 cells from every UAV start
    /// and every target, and (navigation) `sensor_ld + 2` cells from the target region; an
    /// area that cannot be placed in 200 draws is left out. Deterministic in the seed.
    pub fn obstacle_areas(&self) -> Vec<ObstacleArea> {
        let mut areas = self.obstacles.clone();
        if self.random_obstacles == 0 {
            return areas;
        }
        let mut state = self.seed ^ 0x6f62_7374_6163_6c65; // "obstacle"
        let mut next = move |n: i32| -> i32 {
            state = state.wrapping_add(0x9e37_79b9_7f4a_7c15);
            let mut z = state;
            z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
            z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
            z ^= z >> 31;
            (z % n.max(1) as u64) as i32
        };
        let keep: Vec<Cell> = self.uavs.iter().map(|u| Cell::new(u.x, u.y)).chain(self.target_cells()).collect();
        let region = self.region();
        let clear = (self.sensor_ld.ceil() as i32).saturating_add(2);
        for _ in 0..self.random_obstacles {
            for _ in 0..200 {
                let w = 3 + next(6);
                let h = 3 + next(6);
                if w > self.width || h > self.height {
                    break;
                }
                let x = next(self.width - w + 1);
                let y = next(self.height - h + 1);
                let grown = Rect::new(x - 3, y - 3, w + 6, h + 6);
                if keep.iter().any(|&c| grown.contains(c)) {
                    continue;
                }
                if self.navigates() {
                    let a = Rect::new(x - clear, y - clear, w + 2 * clear, h + 2 * clear);
                    let overlap =
                        a.x0 < region.x0 + region.w && region.x0 < a.x0 + a.w && a.y0 < region.y0 + region.h && region.y0 < a.y0 + a.h;
                    if overlap {
                        continue;
                    }
                }
                areas.push(ObstacleArea { x, y, w, h });
                break;
            }
        }
        areas
    }

    /// The whole map as a rectangle.
    pub fn bounds(&self) -> Rect {
        Rect::new(0, 0, self.width, self.height)
    }

    /// Row-major obstacle mask of the whole map.
    pub fn obstacle_mask(&self) -> Vec<bool> {
        let map = self.bounds();
        let mut m = vec![false; map.area()];
        for o in &self.obstacle_areas() {
            for y in o.y.max(0)..(o.y + o.h).min(self.height) {
                for x in o.x.max(0)..(o.x + o.w).min(self.width) {
                    m[map.index(Cell::new(x, y))] = true;
                }
            }
        }
        m
    }

    pub fn target_cells(&self) -> Vec<Cell> {
        self.targets.iter().map(|t| Cell::new(t[0], t[1])).collect()
    }

    pub fn n_uavs(&self) -> usize {
        self.uavs.len()
    }
}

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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn presets_are_valid_and_round_trip_through_toml() {
        for name in PRESETS {
            let s = Scenario::preset(name).unwrap();
            s.validate().unwrap();
            let back = Scenario::from_toml(&s.to_toml(), name).unwrap();
            assert_eq!(back, s);
        }
    }

    #[test]
    fn base_and_override() {
        let s = Scenario::from_toml("base = \"paper-50\"\nsteps = 10\np_random = 0.5\n", "t").unwrap();
        assert_eq!(s.steps, 10);
        assert_eq!(s.p_random, 0.5);
        assert_eq!(s.width, 50);
    }

    fn err(text: &str) -> String {
        Scenario::from_toml(text, "t").unwrap_err().to_string()
    }

    #[test]
    fn bad_input_names_key_and_value() {
        let e = err("base = \"paper-50\"\ne_tau = 1.0\n");
        assert!(e.contains("e_tau") && e.contains('1'), "{e}");
        let e = err("base = \"paper-50\"\nlambda_th = 0.3\n");
        assert!(e.contains("lambda_th") && e.contains("0.3"), "{e}");
        let e = err("base = \"paper-50\"\nbogus = 3\n");
        assert!(e.contains("bogus"), "{e}");
        let e = err("base = \"paper-50\"\ntargets = [[8, 30]]\n");
        assert!(e.contains("targets[0]") && e.contains("obstacle"), "{e}");
        let e = err("base = \"paper-50\"\nwidth = 8\n");
        assert!(e.contains("width") && e.contains('8'), "{e}");
        let e = err("base = \"paper-50\"\nuavs = []\n");
        assert!(e.contains("uavs"), "{e}");
        let e = err("base = \"paper-50\"\nsteps = 0\n");
        assert!(e.contains("steps") && e.contains('0'), "{e}");
    }

    #[test]
    fn navigation_keys_are_checked() {
        let e = err("base = \"nav-100\"\nregion_x = 95\n");
        assert!(e.contains("region") && e.contains("95"), "{e}");
        let e = err("base = \"nav-100\"\nv_max = 3.0\n");
        assert!(e.contains("v_max") && e.contains('3'), "{e}");
        let e = err("base = \"nav-100\"\nflock_h = 1.0\n");
        assert!(e.contains("flock_h"), "{e}");
        let e = err("base = \"nav-100\"\nleader = \"sideways\"\n");
        assert!(e.contains("sideways") || e.contains("leader"), "{e}");
        let e = err("base = \"nav-100\"\nrho = 5.0\n");
        assert!(e.contains("rho"), "{e}");
        // detection scenarios ignore the navigation keys
        assert!(Scenario::from_toml("base = \"paper-50\"\nv_max = 30.0\n", "t").is_ok());
    }

    #[test]
    fn seeded_obstacles_depend_on_the_seed_and_keep_clear_of_starts_targets_and_region() {
        let mut s = nav_100();
        let a = s.obstacle_areas();
        assert_eq!(a.len(), s.obstacles.len() + 16);
        s.seed = 2;
        let b = s.obstacle_areas();
        assert_ne!(a, b);
        assert_eq!(b, s.obstacle_areas(), "deterministic");
        let mask = s.obstacle_mask();
        let map = s.bounds();
        let region = s.region();
        for c in s.uavs.iter().map(|u| Cell::new(u.x, u.y)).chain(s.target_cells()) {
            assert!(!mask[map.index(c)], "{c} is covered");
        }
        for o in &b[s.obstacles.len()..] {
            let r = Rect::new(o.x, o.y, o.w, o.h);
            assert!(r.cells().all(|c| region.dist2_to(c) > 36), "{o:?} is too near the region");
        }
    }

    #[test]
    fn with_param_sets_and_checks() {
        let s = paper_50();
        assert_eq!(s.with_param("p_random", "0.4").unwrap().p_random, 0.4);
        assert_eq!(s.with_param("sd", "3").unwrap().sd, 3);
        assert!(s.with_param("p_random", "2").unwrap_err().to_string().contains("p_random"));
        assert!(s.with_param("nope", "2").is_err());
    }

    #[test]
    fn huge_values_are_refused_naming_key_and_value() {
        // issue 11: each of these hung, ate memory or panicked
        for (line, key, value) in [
            ("sd = 2147483647", "sd", "2147483647"),
            ("d0 = 1000000000.0", "d0", "1000000000"),
            ("width = 100000\nheight = 100000", "width", "100000"),
            ("steps = 4294967295", "steps", "4294967295"),
            ("obstacles = [{ x = 1, y = 1, w = 2147483647, h = 1 }]", "obstacles[0]", "2147483647"),
            ("obstacles = [{ x = 2147483647, y = 1, w = 2147483647, h = 1 }]", "obstacles[0]", "2147483647"),
            ("d_tau = 1e300", "d_tau", "1"),
            ("alpha = 1e9", "alpha", "1000000000"),
            ("targets = [[1, 1], [1, 1]]", "targets[1]", "[1, 1]"),
        ] {
            let e = err(&format!("base = \"paper-50\"\n{line}\n"));
            assert!(e.contains(key) && e.contains(value), "{line}: {e}");
        }
        let e = err("base = \"nav-100\"\nregion_w = 2147483647\n");
        assert!(e.contains("region") && e.contains("2147483647"), "{e}");
        let e = err("base = \"nav-100\"\nsensor_ld = 1e300\n");
        assert!(e.contains("sensor_ld"), "{e}");
        let many: Vec<String> = (0..=MAX_TARGETS).map(|i| format!("[{}, {}]", i % 50, i / 50)).collect();
        let e = err(&format!("base = \"paper-50\"\ntargets = [{}]\n", many.join(", ")));
        assert!(e.contains("targets") && e.contains("65536"), "{e}");
    }

    #[test]
    fn an_endless_scenario_file_is_refused_after_max_file_bytes() {
        let e = Scenario::load("/dev/zero").unwrap_err().to_string();
        assert!(e.contains("/dev/zero") && e.contains("larger than"), "{e}");
    }

    #[test]
    fn seeds_round_trip_up_to_i64_max_and_larger_ones_are_refused() {
        let mut s = paper_50();
        s.seed = MAX_SEED;
        s.validate().unwrap();
        assert_eq!(Scenario::from_toml(&s.to_toml(), "t").unwrap().seed, MAX_SEED);
        s.seed = u64::MAX;
        let e = s.validate().unwrap_err().to_string();
        assert!(e.contains("seed") && e.contains("18446744073709551615"), "{e}");
        // issue 11: an override after --seed serialised the scenario and panicked
        let e = s.with_param("p_random", "0.1").unwrap_err().to_string();
        assert!(e.contains("seed") && e.contains("18446744073709551615"), "{e}");
        assert!(paper_50().with_param("seed", "18446744073709551615").is_err());
        assert!(paper_50().with_param("seed", "-1").is_err());
    }

    proptest::proptest! {
        /// Any edit of a preset's TOML parses to a valid scenario that reads back equal, or
        /// is an error; never a panic. (The long run: launch-scripts/fuzz.sh scenario.)
        #[test]
        fn edited_presets_never_panic(line in 0usize..80, cut in 0usize..40, junk in "[ -~]{0,12}") {
            let text = paper_50().to_toml();
            let lines: Vec<&str> = text.lines().collect();
            let i = line % lines.len();
            let l = lines[i];
            let at = l.char_indices().map(|(k, _)| k).nth(cut).unwrap_or(l.len());
            let edited: String = lines.iter().enumerate()
                .map(|(k, x)| if k == i { format!("{}{junk}\n", &l[..at]) } else { format!("{x}\n") })
                .collect();
            if let Ok(s) = Scenario::from_toml(&edited, "t") {
                s.validate().unwrap();
                proptest::prop_assert_eq!(Scenario::from_toml(&s.to_toml(), "t").unwrap(), s);
            }
        }
    }
}
