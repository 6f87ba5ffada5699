//! Field frames: a compact display copy of the pheromone fields through a run, recorded by
//! default in `field-frames.bin` beside the run folder's model files, for the replay page.
//!
//! The exact fields stay `--dump-fields`' CSV files; a frame is for the eye. Each layer of a
//! frame is quantized to one byte a cell over its own range, so a frame of a 100x100 map is
//! 30 KB (40 with the guiding field), and a run keeps at most [`FRAME_BUDGET`] of them.
//!
//! The file (all little-endian):
//!
//! | bytes | what |
//! |---|---|
//! | 4 | `SWFF` |
//! | 2 | format version, [`VERSION`] |
//! | 1 | layers: 3 (`target`, `obstacle`, `path`) or 4 (and `nav`) |
//! | 1 | 0 |
//! | 4, 4 | width, height |
//! | per frame | step (u32); per layer: `lo`, `hi` (f32), then width x height codes (u8, row-major, `y` outer) |
//!
//! A linear layer's code `c` stands for `lo + c / 255 (hi - lo)`, `lo` and `hi` its minimum
//! and maximum. The guiding field (`nav`) spans many decades, so its codes are of `log10`:
//! code 0 is a cell without field (`<= 0`), code `c >= 1` stands for
//! `10^(lo + (c - 1) / 254 (hi - lo))`.
//!
//! Everything here is a function of the fields, so equivalent runs write the same bytes.

use msgs::CellFields;
use std::io::Write;
use std::path::Path;

/// The file name in a run folder.
pub const FILE: &str = "field-frames.bin";
/// The file's format version.
pub const VERSION: u16 = 1;
const MAGIC: &[u8; 4] = b"SWFF";
const HEADER: usize = 16;
/// The most bytes of codes a run records: it bounds the page for any run length.
pub const FRAME_BUDGET: u64 = 4 << 20;
/// The least steps between two frames (the densest recording, for short runs).
pub const MIN_EVERY: u32 = 50;
/// The frames a long run aims for.
pub const TARGET_FRAMES: u32 = 100;

/// The layer names, in the file's order.
pub const LAYERS: [&str; 4] = ["target", "obstacle", "path", "nav"];

/// Why a frame file cannot be read.
#[derive(Debug, thiserror::Error)]
pub enum FramesError {
    #[error("{path}: {reason}")]
    Malformed { path: String, reason: String },
    #[error("reading {path}: {source}")]
    Read { path: String, source: std::io::Error },
}

/// How often a run of `steps` steps over `cells` cells records a frame: every
/// [`MIN_EVERY`] steps, or rarer so that there are about [`TARGET_FRAMES`], and never more
/// than [`FRAME_BUDGET`] bytes of codes; a round number (a multiple of 10).
pub fn auto_every(steps: u32, cells: usize, navigates: bool) -> u32 {
    let layers = if navigates { 4 } else { 3 } as u64;
    let per_frame = (cells as u64 * layers).max(1);
    let most = (FRAME_BUDGET / per_frame).max(1);
    let by_count = steps.div_ceil(TARGET_FRAMES);
    let by_bytes = (u64::from(steps).div_ceil(most)).min(u64::from(u32::MAX)) as u32;
    let every = MIN_EVERY.max(by_count).max(by_bytes);
    every.div_ceil(10) * 10
}

/// The steps that get a frame: every `every`-th, and the last step (none for `every` 0).
pub fn frame_steps(steps: u32, every: u32) -> Vec<u32> {
    if every == 0 || steps == 0 {
        return Vec::new();
    }
    let mut v: Vec<u32> = (1..=steps / every).map(|k| k * every).collect();
    if v.last() != Some(&steps) {
        v.push(steps);
    }
    v
}

fn range(v: impl Iterator<Item = f64>) -> Option<(f64, f64)> {
    v.fold(None, |r, x| match r {
        None => Some((x, x)),
        Some((lo, hi)) => Some((lo.min(x), hi.max(x))),
    })
}

/// One layer's `lo`, `hi` and codes, linear (see the module's table).
pub fn quantize_linear(v: &[f64]) -> (f32, f32, Vec<u8>) {
    let (lo, hi) = range(v.iter().copied().filter(|x| x.is_finite())).unwrap_or((0.0, 0.0));
    let span = hi - lo;
    let codes = v
        .iter()
        .map(|&x| if span > 0.0 && x.is_finite() { ((x - lo) / span * 255.0).round().clamp(0.0, 255.0) as u8 } else { 0 })
        .collect();
    (lo as f32, hi as f32, codes)
}

/// One layer's `lo`, `hi` (of `log10`) and codes, logarithmic (see the module's table).
pub fn quantize_log(v: &[f64]) -> (f32, f32, Vec<u8>) {
    let (lo, hi) = range(v.iter().filter(|x| **x > 0.0 && x.is_finite()).map(|x| x.log10())).unwrap_or((0.0, 0.0));
    let span = hi - lo;
    let codes = v
        .iter()
        .map(|&x| match x > 0.0 && x.is_finite() {
            false => 0,
            true if span > 0.0 => 1 + ((x.log10() - lo) / span * 254.0).round().clamp(0.0, 254.0) as u8,
            true => 255,
        })
        .collect();
    (lo as f32, hi as f32, codes)
}

/// The value a linear code stands for.
pub fn dequantize_linear(lo: f32, hi: f32, c: u8) -> f64 {
    f64::from(lo) + f64::from(c) / 255.0 * (f64::from(hi) - f64::from(lo))
}

/// Appends frames to a run folder's [`FILE`].
pub struct FrameWriter {
    out: std::io::BufWriter<std::fs::File>,
    cells: usize,
    nav: bool,
}

impl FrameWriter {
    /// Create `dir/field-frames.bin` and write its header.
    pub fn create(dir: &Path, width: i32, height: i32, nav: bool) -> std::io::Result<FrameWriter> {
        let mut out = std::io::BufWriter::new(std::fs::File::create(dir.join(FILE))?);
        out.write_all(MAGIC)?;
        out.write_all(&VERSION.to_le_bytes())?;
        out.write_all(&[if nav { 4 } else { 3 }, 0])?;
        out.write_all(&(width as u32).to_le_bytes())?;
        out.write_all(&(height as u32).to_le_bytes())?;
        Ok(FrameWriter { out, cells: (width.max(0) as usize) * (height.max(0) as usize), nav })
    }

    /// Append the frame of `step` (the whole map's fields, row-major) and flush it.
    pub fn push(&mut self, step: u32, f: &[CellFields]) -> std::io::Result<()> {
        debug_assert_eq!(f.len(), self.cells);
        self.out.write_all(&step.to_le_bytes())?;
        let mut layer = |q: (f32, f32, Vec<u8>)| -> std::io::Result<()> {
            self.out.write_all(&q.0.to_le_bytes())?;
            self.out.write_all(&q.1.to_le_bytes())?;
            self.out.write_all(&q.2)
        };
        let col = |g: fn(&CellFields) -> f64| f.iter().map(g).collect::<Vec<f64>>();
        layer(quantize_linear(&col(|c| c.tau)))?;
        layer(quantize_linear(&col(|c| c.eps)))?;
        layer(quantize_linear(&col(|c| c.sigma)))?;
        if self.nav {
            layer(quantize_log(&col(|c| c.nav)))?;
        }
        // whole frames on disk: an interrupted run keeps every frame it recorded
        self.out.flush()
    }

    pub fn finish(mut self) -> std::io::Result<()> {
        self.out.flush()
    }
}

/// A frame file read back: its size, its layers and its frames' steps, and the frames'
/// bytes as the file has them (the page decodes them).
#[derive(Debug, Clone, PartialEq)]
pub struct Frames {
    pub width: u32,
    pub height: u32,
    pub layers: usize,
    pub steps: Vec<u32>,
    /// The frames, each `4 + layers * (8 + width * height)` bytes.
    pub bytes: Vec<u8>,
    /// A trailing part of a frame (an interrupted write) was left out.
    pub partial: bool,
}

impl Frames {
    /// Bytes of one frame.
    pub fn frame_len(&self) -> usize {
        4 + self.layers * (8 + (self.width * self.height) as usize)
    }

    /// Layer `l` of frame `k`: `lo`, `hi` and the codes.
    pub fn layer(&self, k: usize, l: usize) -> (f32, f32, &[u8]) {
        let cells = (self.width * self.height) as usize;
        let at = k * self.frame_len() + 4 + l * (8 + cells);
        let f = |i: usize| f32::from_le_bytes(self.bytes[i..i + 4].try_into().expect("4 bytes"));
        (f(at), f(at + 4), &self.bytes[at + 8..at + 8 + cells])
    }
}

/// Read `dir/field-frames.bin`: `None` if the folder has none. The header must match the
/// map (`width`, `height`), frames must come in increasing steps; a trailing part of a frame
/// is left out and said so ([`Frames::partial`]).
pub fn read(dir: &Path, width: i32, height: i32) -> Result<Option<Frames>, FramesError> {
    let p = dir.join(FILE);
    let path = p.display().to_string();
    let bytes = match std::fs::read(&p) {
        Ok(b) => b,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(None),
        Err(e) => return Err(FramesError::Read { path, source: e }),
    };
    let bad = |reason: String| FramesError::Malformed { path: path.clone(), reason };
    if bytes.len() < HEADER || &bytes[..4] != MAGIC {
        return Err(bad("not a field-frame file (no SWFF header)".into()));
    }
    let u32_at = |i: usize| u32::from_le_bytes(bytes[i..i + 4].try_into().expect("4 bytes"));
    let version = u16::from_le_bytes([bytes[4], bytes[5]]);
    if version != VERSION {
        return Err(bad(format!("format version {version}, this build reads {VERSION}")));
    }
    let layers = bytes[6] as usize;
    if !(layers == 3 || layers == 4) {
        return Err(bad(format!("{layers} layers (3 or 4 expected)")));
    }
    let (w, h) = (u32_at(8), u32_at(12));
    if i64::from(w) != i64::from(width) || i64::from(h) != i64::from(height) {
        return Err(bad(format!("frames of a {w}x{h} map, the world is {width}x{height}")));
    }
    let mut f = Frames { width: w, height: h, layers, steps: Vec::new(), bytes: Vec::new(), partial: false };
    let len = f.frame_len();
    let body = &bytes[HEADER..];
    let whole = body.len() / len;
    f.partial = body.len() % len != 0;
    for k in 0..whole {
        let s = u32::from_le_bytes(body[k * len..k * len + 4].try_into().expect("4 bytes"));
        if f.steps.last().is_some_and(|&p| p >= s) {
            return Err(bad(format!("frame {k} is of step {s}, not after step {}", f.steps[k - 1])));
        }
        f.steps.push(s);
    }
    f.bytes = body[..whole * len].to_vec();
    Ok(Some(f))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn cells(n: usize, g: impl Fn(usize) -> CellFields) -> Vec<CellFields> {
        (0..n).map(g).collect()
    }

    #[test]
    fn the_presets_get_their_frames() {
        // paper-50: 3,000 steps on 50x50; paper-100: 10,000 on 100x100
        assert_eq!(auto_every(3000, 2500, false), 50);
        assert_eq!(auto_every(10_000, 10_000, false), 100);
        assert!(frame_steps(3000, 50).windows(2).all(|w| w[1] - w[0] <= 50));
        // a million steps stay within the budget
        let every = auto_every(1_000_000, 10_000, false);
        let n = frame_steps(1_000_000, every).len() as u64;
        assert!(n * 30_000 <= FRAME_BUDGET + 30_000, "{n} frames");
        assert!(n >= 90, "{n} frames");
        // a big map is thinned by bytes
        let every = auto_every(2000, 40_000, true);
        assert!(frame_steps(2000, every).len() as u64 * 160_000 <= FRAME_BUDGET + 160_000, "every {every}");
    }

    #[test]
    fn frame_steps_end_with_the_last_step() {
        assert_eq!(frame_steps(120, 50), vec![50, 100, 120]);
        assert_eq!(frame_steps(100, 50), vec![50, 100]);
        assert_eq!(frame_steps(30, 50), vec![30]);
        assert!(frame_steps(100, 0).is_empty());
    }

    #[test]
    fn quantization_keeps_each_value_within_half_a_code() {
        let v: Vec<f64> = (0..1000).map(|i| (i as f64 * 0.37).sin() * 3.0 + 5.0).collect();
        let (lo, hi, c) = quantize_linear(&v);
        let step = (f64::from(hi) - f64::from(lo)) / 255.0;
        for (x, &k) in v.iter().zip(&c) {
            assert!((dequantize_linear(lo, hi, k) - x).abs() <= step * 0.5 + 1e-5, "{x} -> {k}");
        }
        assert_eq!(c.iter().min(), Some(&0));
        assert_eq!(c.iter().max(), Some(&255));
        // a flat layer is all zeros
        assert_eq!(quantize_linear(&[2.0; 5]).2, vec![0; 5]);
    }

    #[test]
    fn log_quantization_keeps_decades_and_marks_empty_cells() {
        let v = [0.0, 1e-12, 1e-6, 1.0, -3.0];
        let (lo, hi, c) = quantize_log(&v);
        assert_eq!((lo, hi), (-12.0, 0.0));
        assert_eq!(c, vec![0, 1, 128, 255, 0]);
    }

    #[test]
    fn frames_round_trip_and_a_partial_frame_is_left_out() {
        let d = std::env::temp_dir().join(format!("swarm-frames-{}", std::process::id()));
        std::fs::create_dir_all(&d).unwrap();
        let mut w = FrameWriter::create(&d, 3, 2, true).unwrap();
        let f = |k: f64| cells(6, |i| CellFields { tau: i as f64 * k, eps: 1.0, sigma: -(i as f64), nav: 10f64.powi(i as i32) });
        w.push(50, &f(1.0)).unwrap();
        w.push(100, &f(2.0)).unwrap();
        w.finish().unwrap();
        let r = read(&d, 3, 2).unwrap().unwrap();
        assert_eq!((r.steps.clone(), r.layers, r.partial), (vec![50, 100], 4, false));
        let (lo, hi, codes) = r.layer(1, 0);
        assert_eq!((lo, hi, codes), (0.0, 10.0, &[0, 51, 102, 153, 204, 255][..]));
        assert_eq!(r.layer(0, 3).2, &[1, 52, 103, 153, 204, 255]);
        // half a frame more: the two whole frames stay
        let mut bytes = std::fs::read(d.join(FILE)).unwrap();
        bytes.extend_from_slice(&[7, 0, 0]);
        std::fs::write(d.join(FILE), &bytes).unwrap();
        let r = read(&d, 3, 2).unwrap().unwrap();
        assert_eq!((r.steps.len(), r.partial), (2, true));
        // another map's frames are refused, naming both sizes
        let e = read(&d, 4, 2).unwrap_err().to_string();
        assert!(e.contains("3x2") && e.contains("4x2"), "{e}");
        // steps out of order are refused
        let len = r.frame_len();
        bytes[HEADER + len..HEADER + len + 4].copy_from_slice(&50u32.to_le_bytes());
        std::fs::write(d.join(FILE), &bytes).unwrap();
        let e = read(&d, 3, 2).unwrap_err().to_string();
        assert!(e.contains("step 50"), "{e}");
        let _ = std::fs::remove_dir_all(&d);
    }
}
