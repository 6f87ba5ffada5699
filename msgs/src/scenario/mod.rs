//! Scenarios: every parameter of the paper's Table 1 plus those the paper omits.
//!
//! A scenario is a flat TOML document (flat so that any scalar can be named on a command
//! line, `p_random=0.1`). A file may start from a preset with `base = "paper-50"` and override
//! keys. Unknown keys and out-of-range values are errors that name the key and the value.
//! The scenario also travels on the wire (the orchestrator hands it to every agent), which is
//! why it lives in `msgs`.

mod presets;
mod validate;

pub use presets::{nav_100, paper_100, paper_50, swarm_200};
use validate::invalid;
pub use validate::ScenarioError;

use crate::grid::{Cell, Heading, Rect};
use serde::{Deserialize, Serialize};
use std::path::Path;

/// `NAMES`, `parse` and `name` of a scenario key whose values are names (the serde names).
macro_rules! text_enum {
    ($t:ty { $($v:ident = $s:literal),+ }) => {
        impl $t {
            /// The values the scenario key takes.
            pub const NAMES: &'static [&'static str] = &[$($s),+];
            pub fn parse(s: &str) -> Option<$t> {
                match s {
                    $($s => Some(<$t>::$v),)+
                    _ => None,
                }
            }
            pub fn name(self) -> &'static str {
                match self {
                    $(<$t>::$v => $s,)+
                }
            }
        }
    };
}

/// How the UAVs choose their moves.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Strategy {
    /// The paper's digital-pheromone detection and revisit (Section 4).
    Pheromone,
    /// The exhaustive-search baseline: a fixed boustrophedon route per UAV.
    Exhaustive,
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

/// How navigation (Section 5) reads the world: as printed, or grounded in how a physical
/// system would work (docs/MODEL.md, "Grounded navigation"). Sets the default of each
/// ingredient ([`NavField`], [`NavSight`], [`NavFollow`]); a key of its own overrides it.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum NavModel {
    /// The guiding field over all cells, sensors through walls, followers pulled straight.
    Printed,
    /// Place agents only in free cells, sensors in line of sight, followers that lose sight
    /// of the leader climb the guiding field.
    Grounded,
}

/// Where the guiding field lives.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum NavField {
    /// Eqs. (1)-(4) over every cell, obstacle cells included (MODEL-NOTES' `N(i)`).
    All,
    /// Only free cells hold it: each gives `G/8` toward each of its 8 directions and keeps
    /// the share of a direction that meets a wall, an obstacle or the map's edge.
    Free,
}

/// What a navigating UAV's sensor sees.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum NavSight {
    /// Every cell and peer within range, through walls.
    Through,
    /// Only free cells and peers whose straight segment meets no obstacle cell.
    Line,
}

/// How a follower moves when a wall stands between it and the leader.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum NavFollow {
    /// Eq. (19) pulls it straight toward the leader; after the arrival it takes the
    /// neighbour nearest the region.
    Leader,
    /// It climbs the guiding field as the leader does (Eqs. 12-15 over its own window), and
    /// so does a navigating UAV outside the region after the arrival.
    Field,
}

text_enum!(Strategy { Pheromone = "pheromone", Exhaustive = "exhaustive" });
text_enum!(Mission { Detect = "detect", Navigate = "navigate" });
text_enum!(LeaderMode { Vector = "vector", Scalar = "scalar" });
text_enum!(NavModel { Printed = "printed", Grounded = "grounded" });
text_enum!(NavField { All = "all", Free = "free" });
text_enum!(NavSight { Through = "through", Line = "line" });
text_enum!(NavFollow { Leader = "leader", Field = "field" });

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
    /// The reading of Section 5 ([`NavModel`]); absent means `printed`. TOML leaves a
    /// `None` out, so a printed scenario's `scenario.toml` carries none of the four (postcard,
    /// on the wire, writes every field).
    #[serde(default)]
    pub nav_model: Option<NavModel>,
    #[serde(default)]
    pub nav_field: Option<NavField>,
    #[serde(default)]
    pub nav_sight: Option<NavSight>,
    #[serde(default)]
    pub nav_follow: Option<NavFollow>,
}

/// The keys whose value is one of a few names, with those names.
const NAMED_KEYS: [(&str, &[&str]); 7] = [
    ("strategy", Strategy::NAMES),
    ("mission", Mission::NAMES),
    ("leader", LeaderMode::NAMES),
    ("nav_model", NavModel::NAMES),
    ("nav_field", NavField::NAMES),
    ("nav_sight", NavSight::NAMES),
    ("nav_follow", NavFollow::NAMES),
];

/// A value of a named key (and every UAV's `heading`) that is not one of its names is an
/// error naming the key, the value and the names, before serde would say only "unknown
/// variant" or "invalid type" without the key.
fn check_names(t: &toml::Table) -> Result<(), ScenarioError> {
    fn one_of(key: &str, v: &toml::Value, names: &[&str]) -> Result<(), ScenarioError> {
        if v.as_str().is_some_and(|s| names.contains(&s)) {
            return Ok(());
        }
        let list = names.iter().map(|n| format!("\"{n}\"")).collect::<Vec<_>>().join(", ");
        Err(invalid(key, v, format!("must be one of {list}")))
    }
    for (key, names) in NAMED_KEYS {
        if let Some(v) = t.get(key) {
            one_of(key, v, names)?;
        }
    }
    if let Some(toml::Value::Array(uavs)) = t.get("uavs") {
        let names: Vec<&str> = Heading::ALL.iter().map(|h| h.name()).collect();
        for (i, u) in uavs.iter().enumerate() {
            if let Some(h) = u.get("heading") {
                one_of(&format!("uavs[{i}].heading"), h, &names)?;
            }
        }
    }
    Ok(())
}

/// The scenario keys that may be absent from a scenario's table and still be set by
/// `--param` (all take text values).
pub const OPTIONAL_TEXT_KEYS: [&str; 4] = ["nav_model", "nav_field", "nav_sight", "nav_follow"];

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
                    .ok_or_else(|| invalid("base", format!("{base:?}"), "not a preset (paper-50, paper-100, nav-100, swarm-200)"))?;
                let mut t = preset.to_table();
                for (k, v) in table {
                    t.insert(k, v);
                }
                t
            }
            Some(other) => return Err(invalid("base", other, "must be a preset name in quotes")),
            None => table,
        };
        check_names(&merged)?;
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
        let text = toml::Value::String(String::new());
        let old = match t.get(key) {
            Some(v) => v,
            None if OPTIONAL_TEXT_KEYS.contains(&key) => &text,
            None => return Err(invalid(key, value, "no such scenario key")),
        };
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

    /// Whether this is the whole mission of Section 5.
    pub fn navigates(&self) -> bool {
        self.mission == Mission::Navigate
    }

    /// The reading of Section 5 (`printed` unless the scenario says otherwise).
    pub fn nav_model(&self) -> NavModel {
        self.nav_model.unwrap_or(NavModel::Printed)
    }

    /// Where the guiding field lives: the key, else what the model says.
    pub fn nav_field(&self) -> NavField {
        self.nav_field.unwrap_or(match self.nav_model() {
            NavModel::Printed => NavField::All,
            NavModel::Grounded => NavField::Free,
        })
    }

    /// What navigating sensors see: the key, else what the model says.
    pub fn nav_sight(&self) -> NavSight {
        self.nav_sight.unwrap_or(match self.nav_model() {
            NavModel::Printed => NavSight::Through,
            NavModel::Grounded => NavSight::Line,
        })
    }

    /// How a follower gets past a wall: the key, else what the model says.
    pub fn nav_follow(&self) -> NavFollow {
        self.nav_follow.unwrap_or(match self.nav_model() {
            NavModel::Printed => NavFollow::Leader,
            NavModel::Grounded => NavFollow::Field,
        })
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
        // a detection scenario checks every key's range, but not how the navigation keys fit
        // the map and the sensor, which it does not use
        assert!(Scenario::from_toml("base = \"paper-50\"\nv_max = 30.0\n", "t").is_ok());
        for bad in ["rho = nan", "sensor_ld = inf", "flock_h = -1.0", "c2 = nan", "nav_e = 1.5", "comm_r = 0.0"] {
            let e = err(&format!("base = \"paper-50\"\n{bad}\n"));
            let key = bad.split(' ').next().unwrap();
            assert!(e.contains(key), "{bad}: {e}");
        }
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
    fn a_bad_name_names_the_key_the_value_and_the_names() {
        let e = err("base = \"nav-100\"\nleader = \"sideways\"\n");
        assert!(e.contains("`leader` = \"sideways\"") && e.contains("\"vector\", \"scalar\""), "{e}");
        let e = err("base = \"nav-100\"\nnav_model = 3\n");
        assert!(e.contains("`nav_model` = 3") && e.contains("\"printed\", \"grounded\""), "{e}");
        let e = err("base = \"paper-50\"\nstrategy = \"random\"\n");
        assert!(e.contains("`strategy`") && e.contains("\"pheromone\", \"exhaustive\""), "{e}");
        let e = err("base = \"paper-50\"\nuavs = [{ x = 1, y = 1, heading = 0.0 }]\n");
        assert!(e.contains("`uavs[0].heading` = 0.0") && e.contains("\"NE\"") && e.contains("\"SE\""), "{e}");
        let e = paper_50().with_param("nav_sight", "x-ray").unwrap_err().to_string();
        assert!(e.contains("`nav_sight` = \"x-ray\"") && e.contains("\"through\", \"line\""), "{e}");
        assert_eq!(nav_100().with_param("nav_model", "grounded").unwrap().nav_field(), NavField::Free);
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
