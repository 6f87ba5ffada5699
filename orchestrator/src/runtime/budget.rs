//! The memory a run will need, estimated from its options before anything is allocated,
//! and refused above a limit (`--max-memory-mib`, default half of this machine's memory).
//!
//! The estimate is arithmetic on sizes only (map, tiling, halo, UAVs, steps, dump steps,
//! lookahead): it allocates nothing proportional to them. Each term is an upper bound of
//! what one part holds at its peak (the sizes of the vectors in `place-agent/src/tile.rs`,
//! the samples that `msgs/src/bounds.rs` sizes, what the recorder and the pictures read
//! back); the per-process base is an allowance (16 MiB), not a measurement. It is meant to
//! refuse runs that cannot fit, with the reason, not to predict the resident size to the
//! megabyte.

use msgs::{Scenario, Strategy, Tiling};

const MIB: u64 = 1 << 20;
/// Resident memory of an agent or orchestrator process before its model: code, iceoryx2
/// node and the small services.
const PROCESS_BASE: u64 = 16 * MIB;
/// The pictures' fixed part: plot rasters, fonts, the page template.
const PICTURES_BASE: u64 = 64 * MIB;

/// Bytes per cell of a tile's model: over `ext` tau, eps, sigma (8 each), known, obstacle
/// (1 each), target index (4), pre_tau, pre_eps and the diffusion shares (8 each); over
/// `band` new_tau, new_eps (8 each); over `own` covered (1). Navigation adds the guiding
/// field, its source flag, its scratch and shares (8 + 1 + 16 over `ext`, 8 over `band`).
fn tile_model_bytes(ext: u64, band: u64, own: u64, nav: bool) -> u64 {
    let mut b = ext * 62 + band * 16 + own;
    if nav {
        b += ext * 25 + band * 8;
    }
    b
}

/// One step report of a tile with `own` cells, fields and checkpoint included (postcard:
/// 8 bytes a float, 1 a flag), plus every UAV's move and state and every target's record.
fn report_bytes(own: u64, uavs: u64, targets: u64, nav: bool) -> u64 {
    own * (32 + 24 + 2 + if nav { 8 } else { 0 }) + own * 8 + uavs * 96 + targets * 64 + 4096
}

/// A window of radius `r` (every cell of the square bounds the disc).
fn window_bytes(r: u64, uavs: u64, nav: bool) -> u64 {
    let n = (2 * r + 1) * (2 * r + 1);
    n * (25 + if nav { 8 } else { 0 }) + uavs * 64 + 1024
}

/// What a run will hold at its peak, in bytes, by part.
#[derive(Debug, Clone, PartialEq)]
pub struct Estimate {
    pub parts: Vec<(&'static str, u64)>,
}

impl Estimate {
    pub fn total(&self) -> u64 {
        self.parts.iter().map(|p| p.1).sum()
    }

    /// `place agents 12 MiB, UAVs 40 MiB, ...`.
    pub fn describe(&self) -> String {
        self.parts.iter().map(|(k, v)| format!("{k} {} MiB", v.div_ceil(MIB))).collect::<Vec<_>>().join(", ")
    }
}

/// The options the estimate depends on.
#[derive(Debug, Clone, Copy)]
pub struct Shape<'a> {
    pub scenario: &'a Scenario,
    pub tiling: &'a Tiling,
    pub steps: u32,
    pub dump_steps: usize,
    /// Field frames for the page ([`crate::frames`]).
    pub frames: usize,
    pub in_process: bool,
    pub lookahead: u32,
}

/// The estimate of a run of this shape. The run and its pictures do not overlap in time,
/// but both are counted (the pictures are drawn by the orchestrator while the agents exit).
pub fn estimate(sh: &Shape) -> Estimate {
    let s = sh.scenario;
    let nav = s.navigates();
    let map = s.bounds();
    let cells = map.area() as u64;
    let uavs = s.n_uavs() as u64;
    let targets = s.targets.len() as u64;
    let halo = s.halo();
    let (mut models, mut reports, mut shm) = (0u64, 0u64, 0u64);
    let buffers = 2 * (u64::from(sh.lookahead) + 5) + 1;
    for t in sh.tiling.tiles() {
        let own = sh.tiling.rect(t);
        let ext = own.grow_clipped(halo + 1, &map).area() as u64;
        let band = own.grow_clipped(halo, &map).area() as u64;
        let own_cells = own.area() as u64;
        models += tile_model_bytes(ext, band, own_cells, nav);
        let report = report_bytes(own_cells, uavs, targets, nav);
        reports += report;
        if !sh.in_process {
            // reports (lookahead + 4 deep, 2 subscribers), the neighbour exchange (strips and
            // moves; 18 subscribers, 4 deep), the window server (2 active requests of 2
            // responses per client, a client per UAV and a few spare)
            let border = (ext - own_cells) * (25 + if nav { 8 } else { 0 }) + 4096;
            shm += buffers * report + 91 * (border + uavs * 24) + (uavs + 8) * 4 * window_bytes(halo as u64, uavs, nav);
        }
    }
    // Every process that builds tiles or routes builds the obstacle mask; navigation
    // computes the whole map's guiding field once per process (warm-up: two map fields).
    let per_process_map = cells + if nav { cells * 24 } else { 0 };
    let tiles = sh.tiling.tiles().count() as u64;
    // the recorder: a dump step's reports and the merged map of fields (32 bytes a cell)
    let dump = if sh.dump_steps + sh.frames > 0 { cells * 32 + reports } else { 0 };
    let route = if s.strategy == Strategy::Exhaustive { cells * 5 + 2 * cells * 8 / uavs.max(1) } else { 0 };
    let uav_each = PROCESS_BASE + cells + route + 4 * window_bytes(halo as u64, uavs, nav);
    let mut parts = Vec::new();
    if sh.in_process {
        parts.push(("model", PROCESS_BASE + models + per_process_map + reports + uavs * (route + 1024)));
    } else {
        parts.push(("place agents", tiles * (PROCESS_BASE + per_process_map) + models));
        parts.push(("UAVs", uavs * uav_each));
        parts.push(("shared memory", shm));
        // the orchestrator keeps one checkpoint a tile and the view's copy of them
        parts.push(("orchestrator", PROCESS_BASE + per_process_map + 2 * reports));
    }
    parts.push(("recorder", dump));
    // pictures: every trajectory row read back (step, uav, x, y, heading, mode as numbers
    // and as the page's text), every dumped field read back and written into the page
    let rows = (u64::from(sh.steps) + 1) * uavs;
    parts.push(("pictures", PICTURES_BASE + rows * 96 + sh.dump_steps as u64 * cells * 96 + cells * 8 + sh.frames as u64 * cells * 12));
    Estimate { parts }
}

/// The default limit: half of this machine's memory (`MemTotal` of `/proc/meminfo`), or
/// 4096 MiB where that cannot be read.
pub fn default_limit_mib() -> u64 {
    let total_kib = std::fs::read_to_string("/proc/meminfo").ok().and_then(|m| {
        m.lines().find(|l| l.starts_with("MemTotal:")).and_then(|l| l.split_whitespace().nth(1)).and_then(|v| v.parse::<u64>().ok())
    });
    total_kib.map_or(4096, |k| (k / 1024 / 2).max(1))
}

/// A run that would need more than the limit.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error(
    "the run would need about {need_mib} MiB ({parts}), above --max-memory-mib {limit_mib}{default}: use a smaller map, fewer tiles, UAVs, steps or --dump-fields steps, or raise --max-memory-mib"
)]
pub struct MemoryError {
    pub need_mib: u64,
    pub limit_mib: u64,
    pub parts: String,
    pub default: &'static str,
}

/// Refuse a run whose estimate is above `limit_mib` (default [`default_limit_mib`]).
pub fn check(sh: &Shape, limit_mib: Option<u64>) -> Result<Estimate, MemoryError> {
    let e = estimate(sh);
    let limit = limit_mib.unwrap_or_else(default_limit_mib);
    let need = e.total().div_ceil(MIB);
    if need > limit {
        let default = if limit_mib.is_none() { " (the default: half of this machine's memory)" } else { "" };
        return Err(MemoryError { need_mib: need, limit_mib: limit, parts: e.describe(), default });
    }
    Ok(e)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn shape<'a>(s: &'a Scenario, t: &'a Tiling, dumps: usize, in_process: bool) -> Shape<'a> {
        Shape { scenario: s, tiling: t, steps: s.steps, dump_steps: dumps, frames: 0, in_process, lookahead: 8 }
    }

    #[test]
    fn the_presets_fit_in_a_few_hundred_mib_beside_the_process_base() {
        for name in msgs::scenario::PRESETS {
            let s = Scenario::preset(name).unwrap();
            let t = Tiling::even(s.width, s.height, 2, 2, 1).unwrap();
            let e = estimate(&shape(&s, &t, 3, false));
            // every process counts its base allowance; the rest is the model and its messages
            let processes = (t.tiles().count() + s.n_uavs() + 1) as u64;
            assert!(e.total() < 1024 * MIB + processes * PROCESS_BASE, "{name}: {}", e.describe());
            assert!(check(&shape(&s, &t, 3, true), Some(1024)).is_ok());
        }
    }

    #[test]
    fn a_huge_map_is_refused_naming_the_limit() {
        let mut s = msgs::scenario::paper_50();
        s.width = 10_000;
        s.height = 10_000;
        let t = Tiling::even(s.width, s.height, 2, 2, 1).unwrap();
        let e = check(&shape(&s, &t, 1, false), Some(8192)).unwrap_err();
        assert!(e.need_mib > 8192, "{e}");
        let text = e.to_string();
        assert!(text.contains("--max-memory-mib 8192") && text.contains("place agents"), "{text}");
        assert!(check(&shape(&s, &t, 1, false), Some(1 << 30)).is_ok(), "a limit can be raised");
    }

    #[test]
    fn the_estimate_grows_with_every_input() {
        let s = msgs::scenario::paper_50();
        let t = Tiling::even(50, 50, 2, 2, 1).unwrap();
        let base = estimate(&shape(&s, &t, 0, false)).total();
        assert!(estimate(&shape(&s, &t, 5, false)).total() > base, "dump steps");
        let mut longer = s.clone();
        longer.steps *= 10;
        assert!(estimate(&shape(&longer, &t, 0, false)).total() > base, "steps");
        let mut more = s.clone();
        more.uavs.extend(s.uavs.clone());
        assert!(estimate(&shape(&more, &t, 0, false)).total() > base, "UAVs");
        let t3 = Tiling::even(50, 50, 3, 3, 1).unwrap();
        assert!(estimate(&shape(&s, &t3, 0, false)).total() > base, "tiles");
        assert!(estimate(&shape(&s, &t, 0, true)).total() < base, "in-process: no agent processes");
    }

    #[test]
    fn the_default_limit_is_half_the_machine() {
        let l = default_limit_mib();
        assert!(l >= 1, "{l}");
    }
}
