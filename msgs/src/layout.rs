//! The field payloads in a fixed little-endian layout: a tile's [`Window`]s to its UAVs and
//! its neighbour exchange (the moves and one strip of `S(t-1)` per neighbour). They are most
//! of the bytes a run moves. A sender writes them straight into the loaned shared-memory
//! sample ([`Writer`]), and a receiver reads them where they lie ([`WindowRef`],
//! [`ExchangeRef`], whose planes are [`F64s`] and [`Flags`] over the sample's bytes). The
//! control and report messages stay postcard ([`crate::encode`]).
//!
//! Every payload starts with the same header of 24 bytes (all little-endian):
//!
//! | offset | size | field |
//! |---|---|---|
//! | 0 | 2 | [`PROTOCOL_VERSION`] |
//! | 2 | 1 | kind: 1 window, 2 exchange |
//! | 3 | 1 | window: 1 if it carries the guiding field; exchange: 0 `Halo`, 1 `Step` |
//! | 4 | 4 | epoch |
//! | 8 | 8 | run id ([`crate::run_id`]) |
//! | 16 | 4 | step |
//! | 20 | 4 | length of the whole payload in bytes |
//!
//! **Window** (kind 1), after the header: `uav` u16, targets u16, peers u16, 0 u16,
//! `center` 2 x i32, cells `n` u32, 0 u32; then the planes `tau`, `eps`, `sigma` (and the
//! guiding field) of `n` f64 each, `obstacle` as `n` bytes 0 or 1, each target as
//! `id` u16, 0 u16, `cell` 2 x i32 (12 bytes) and each peer as `uav` u16, 6 zero bytes,
//! `pos` and `vel` 2 x f64 each (40 bytes).
//!
//! **Exchange** (kind 2), after the header: `from` 2 x u16, strips u16, 0 u16, the byte
//! length of the moves u32, 0 u32; the moves (postcard `Vec<Move>`), zero bytes up to a
//! multiple of 8; the strip table, for every strip `to` 2 x u16 and its offset from the
//! payload's start u32 (8 bytes each; a strip ends where the next begins, the last at the
//! payload's end), so that a receiver goes straight to its own strip and touches no other;
//! then every strip: `to` 2 x u16, 1 if it carries the guiding field u8,
//! 0 u8, targets u16, `rect` 4 x i32 (`x0`, `y0`, `w`, `h`), the planes of `w * h` cells as
//! in a window (`known` for `obstacle`), each target record in 24 bytes (`id` u16, flags
//! u8: 1 found, 2 signal on; 0 u8, `cell` 2 x i32, `found`, `last_visit`, `signal` u32,
//! 0 where absent), and zero bytes up to a multiple of 8.
//!
//! A reader checks the version, the run, the kind, that every count fits the length, that
//! the length is exact (no trailing bytes), that every flag byte is 0 or 1 and every reserved
//! or padding byte 0 (a payload has one spelling), before it hands out a view; what fails
//! is a [`WireError`], counted and dropped by the caller. An exchange's table is checked
//! whole when it is parsed (offsets in order, each a multiple of 8, within the payload); a
//! strip, its extent included, when it is read: a receiver reads only its own.
//! `golden_bytes_pin_the_layouts` pins the bytes.

use crate::grid::{Cell, Rect, TileId};
use crate::wire::dense::{F64s, Flags};
use crate::wire::{Exchange, Move, Peer, SensedTarget, Strip, TargetRecord, Window};
use crate::{WireError, PROTOCOL_VERSION};
use glam::DVec2;
use std::mem::MaybeUninit;

/// Bytes of the common header.
pub const HEADER: usize = 24;
const WINDOW_HEAD: usize = 24;
const EXCHANGE_HEAD: usize = 16;
const STRIP_HEAD: usize = 24;
/// One entry of an exchange's strip table: `to` and the strip's offset.
const STRIP_ENTRY: usize = 8;
const SENSED: usize = 12;
const PEER: usize = 40;
const RECORD: usize = 24;

const KIND_WINDOW: u8 = 1;
const KIND_EXCHANGE: u8 = 2;

/// The message type of a service whose payload is a [`Window`] in this layout.
#[derive(Debug, Clone, Copy)]
pub enum WindowMsg {}

/// The message type of a service whose payload is a neighbour exchange in this layout.
#[derive(Debug, Clone, Copy)]
pub enum ExchangeMsg {}

/// What every payload's header says besides its kind and length.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Stamp {
    pub run: u64,
    pub epoch: u32,
    pub step: u32,
}

fn pad8(n: usize) -> usize {
    n.next_multiple_of(8)
}

fn planes_len(cells: usize, nav: bool) -> usize {
    cells * 8 * if nav { 4 } else { 3 } + cells
}

/// The bytes of a window with `cells` cells, `targets` sensed targets and `peers` peers.
pub fn window_len(cells: usize, nav: bool, targets: usize, peers: usize) -> usize {
    HEADER + WINDOW_HEAD + planes_len(cells, nav) + targets * SENSED + peers * PEER
}

/// The bytes of `w` in this layout.
pub fn window_len_of(w: &Window) -> usize {
    window_len(w.tau.len(), !w.nav.is_empty(), w.targets.len(), w.peers.len())
}

/// The bytes of one strip of `cells` cells with `targets` target records.
pub fn strip_len(cells: usize, nav: bool, targets: usize) -> usize {
    pad8(STRIP_HEAD + planes_len(cells, nav) + targets * RECORD)
}

/// The bytes of an exchange whose moves encode to `moves_len` bytes, with `strips`.
pub fn exchange_len(moves_len: usize, strips: &[Strip]) -> usize {
    exchange_len_from(moves_len, strips)
}

/// The bytes of an exchange whose moves encode to `moves_len` bytes, with the strips of `src`.
pub fn exchange_len_from(moves_len: usize, src: &(impl StripSource + ?Sized)) -> usize {
    HEADER + EXCHANGE_HEAD + pad8(moves_len) + src.count() * STRIP_ENTRY + (0..src.count()).map(|i| src.head(i).len()).sum::<usize>()
}

/// What one strip of an exchange is, before its cells: whom it is for, its rectangle,
/// whether it carries the guiding field, and how many target records follow its cells.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct StripHead {
    pub to: TileId,
    pub rect: crate::grid::Rect,
    pub nav: bool,
    pub targets: usize,
}

impl StripHead {
    fn len(&self) -> usize {
        strip_len(self.rect.area(), self.nav, self.targets)
    }
}

/// Where an exchange's strips are written from: owned [`Strip`]s, or a tile's fields where
/// they lie (the place agent writes its cells straight into the loaned sample, with no
/// copy of its own in between). The bytes are the same either way.
pub trait StripSource {
    /// How many strips.
    fn count(&self) -> usize;
    /// Strip `i`'s head.
    fn head(&self, i: usize) -> StripHead;
    /// Strip `i`'s cells, row-major over its rectangle: tau, eps, sigma, then the guiding
    /// field when the head says so, then the known-obstacle flags, each through `out`.
    fn cells(&self, i: usize, out: &mut CellSink<'_, '_>);
    /// Strip `i`'s target records (as many as its head says), each through `f`.
    fn targets(&self, i: usize, f: &mut dyn FnMut(&TargetRecord));
}

impl StripSource for [Strip] {
    fn count(&self) -> usize {
        self.len()
    }
    fn head(&self, i: usize) -> StripHead {
        let s = &self[i];
        debug_assert_eq!(s.tau.len(), s.rect.area());
        StripHead { to: s.to, rect: s.rect, nav: !s.nav.is_empty(), targets: s.targets.len() }
    }
    fn cells(&self, i: usize, out: &mut CellSink<'_, '_>) {
        let s = &self[i];
        out.planes([&s.tau, &s.eps, &s.sigma, &s.nav], &s.known);
    }
    fn targets(&self, i: usize, f: &mut dyn FnMut(&TargetRecord)) {
        self[i].targets.iter().for_each(f);
    }
}

/// The part of a [`Writer`] a [`StripSource`] writes its cells through: runs of `f64`s and
/// of flags, little-endian, in the order the layout has them.
pub struct CellSink<'w, 'a>(&'w mut Writer<'a>);

impl CellSink<'_, '_> {
    /// Values of one field plane (or a run of them: a row).
    pub fn f64s(&mut self, v: &[f64]) {
        self.0.f64s(v);
    }
    /// Known-obstacle flags (or a run of them).
    pub fn flags(&mut self, v: &[bool]) {
        self.0.flags(v);
    }
    fn planes(&mut self, p: [&[f64]; 4], flags: &[bool]) {
        self.0.planes(p, flags);
    }
}

/// The postcard bytes of `moves` inside an exchange.
pub fn moves_len(moves: &[Move]) -> usize {
    postcard::serialize_with_flavor(moves, postcard::ser_flavors::Size::default()).expect("sizing moves cannot fail")
}

/// Writes a payload into a buffer of exactly its length, front to back; the buffer may be
/// uninitialised shared memory (every byte is written once).
pub struct Writer<'a> {
    buf: &'a mut [MaybeUninit<u8>],
    at: usize,
}

impl<'a> Writer<'a> {
    pub fn new(buf: &'a mut [MaybeUninit<u8>]) -> Writer<'a> {
        Writer { buf, at: 0 }
    }

    fn put(&mut self, b: &[u8]) {
        let dst = &mut self.buf[self.at..self.at + b.len()];
        // SAFETY: `MaybeUninit<u8>` has the layout of `u8`; the ranges do not overlap (one
        // is borrowed mutably) and have the same length.
        unsafe { std::ptr::copy_nonoverlapping(b.as_ptr(), dst.as_mut_ptr().cast::<u8>(), b.len()) };
        self.at += b.len();
    }
    fn zeros(&mut self, n: usize) {
        for b in &mut self.buf[self.at..self.at + n] {
            b.write(0);
        }
        self.at += n;
    }
    fn u8(&mut self, v: u8) {
        self.put(&[v]);
    }
    fn u16(&mut self, v: u16) {
        self.put(&v.to_le_bytes());
    }
    fn u32(&mut self, v: u32) {
        self.put(&v.to_le_bytes());
    }
    fn i32(&mut self, v: i32) {
        self.put(&v.to_le_bytes());
    }
    fn f64(&mut self, v: f64) {
        self.put(&v.to_le_bytes());
    }
    fn f64s(&mut self, v: &[f64]) {
        #[cfg(target_endian = "little")]
        {
            // SAFETY: f64 has no padding; the byte view covers exactly the slice's memory.
            self.put(unsafe { std::slice::from_raw_parts(v.as_ptr().cast::<u8>(), std::mem::size_of_val(v)) });
        }
        #[cfg(not(target_endian = "little"))]
        v.iter().for_each(|x| self.f64(*x));
    }
    fn flags(&mut self, v: &[bool]) {
        // SAFETY: a bool is one byte, 0 or 1.
        self.put(unsafe { std::slice::from_raw_parts(v.as_ptr().cast::<u8>(), v.len()) });
    }
    fn cell(&mut self, c: Cell) {
        self.i32(c.x);
        self.i32(c.y);
    }
    fn tile(&mut self, t: TileId) {
        self.u16(t.tx);
        self.u16(t.ty);
    }
    fn header(&mut self, kind: u8, aux: u8, s: Stamp, len: usize) {
        self.u16(PROTOCOL_VERSION);
        self.u8(kind);
        self.u8(aux);
        self.u32(s.epoch);
        self.put(&s.run.to_le_bytes());
        self.u32(s.step);
        self.u32(len as u32);
    }
    /// A window's or a strip's planes: tau, eps, sigma, the guiding field where there is one
    /// (`nav` empty: none), then the flags (obstacle or known).
    fn planes(&mut self, [tau, eps, sigma, nav]: [&[f64]; 4], flags: &[bool]) {
        for p in [tau, eps, sigma, nav] {
            self.f64s(p);
        }
        self.flags(flags);
    }
    fn pad_to(&mut self, n: usize) {
        let n = n - self.at;
        self.zeros(n);
    }
    /// Bytes written so far; a finished payload has written its whole buffer.
    pub fn written(&self) -> usize {
        self.at
    }
}

/// Write `w` (of run and epoch `stamp`; its step is the window's) into `out`, whose length
/// must be [`window_len_of`]`(w)`.
pub fn write_window(out: &mut [MaybeUninit<u8>], run: u64, epoch: u32, w: &Window) {
    let len = window_len_of(w);
    assert_eq!(out.len(), len, "a window's buffer has its exact length");
    let n = w.tau.len();
    let nav = !w.nav.is_empty();
    debug_assert!([w.eps.len(), w.sigma.len(), w.obstacle.len()].iter().all(|&l| l == n) && (!nav || w.nav.len() == n));
    let mut o = Writer::new(out);
    o.header(KIND_WINDOW, nav as u8, Stamp { run, epoch, step: w.step }, len);
    o.u16(w.uav);
    o.u16(w.targets.len() as u16);
    o.u16(w.peers.len() as u16);
    o.u16(0);
    o.cell(w.center);
    o.u32(n as u32);
    o.u32(0);
    o.planes([&w.tau, &w.eps, &w.sigma, &w.nav], &w.obstacle);
    for t in &w.targets {
        o.u16(t.id);
        o.u16(0);
        o.cell(t.cell);
    }
    for p in &w.peers {
        o.u16(p.uav);
        o.zeros(6);
        o.f64(p.pos.x);
        o.f64(p.pos.y);
        o.f64(p.vel.x);
        o.f64(p.vel.y);
    }
    assert_eq!(o.written(), len);
}

/// Write an exchange into `out`, whose length must be [`exchange_len`] of the same moves
/// and strips (each strip's fields must have its rectangle's cells).
pub fn write_exchange(out: &mut [MaybeUninit<u8>], stamp: Stamp, exchange: Exchange, from: TileId, moves: &[Move], strips: &[Strip]) {
    write_exchange_from(out, stamp, exchange, from, moves, strips)
}

/// [`write_exchange`] with the strips of `src`: `out`'s length must be
/// [`exchange_len_from`]`(moves_len(moves), src)`.
pub fn write_exchange_from(
    out: &mut [MaybeUninit<u8>],
    stamp: Stamp,
    exchange: Exchange,
    from: TileId,
    moves: &[Move],
    src: &(impl StripSource + ?Sized),
) {
    let m = moves_len(moves);
    let len = exchange_len_from(m, src);
    let strips = src.count();
    assert_eq!(out.len(), len, "an exchange's buffer has its exact length");
    let mut o = Writer::new(out);
    o.header(KIND_EXCHANGE, exchange_code(exchange), stamp, len);
    o.tile(from);
    o.u16(strips as u16);
    o.u16(0);
    o.u32(m as u32);
    o.u32(0);
    let at = o.at;
    // postcard into the (uninitialised) buffer: zero it first, then encode over it
    o.zeros(pad8(m));
    // SAFETY: the range was just initialised (zeroed).
    let dst = unsafe { std::slice::from_raw_parts_mut(o.buf[at..at + m].as_mut_ptr().cast::<u8>(), m) };
    postcard::to_slice(moves, dst).expect("the moves fit their own size");
    let mut offset = o.at + strips * STRIP_ENTRY;
    for i in 0..strips {
        let h = src.head(i);
        o.tile(h.to);
        o.u32(offset as u32);
        offset += h.len();
    }
    for i in 0..strips {
        let h = src.head(i);
        let start = o.at;
        o.tile(h.to);
        o.u8(h.nav as u8);
        o.u8(0);
        o.u16(h.targets as u16);
        o.i32(h.rect.x0);
        o.i32(h.rect.y0);
        o.i32(h.rect.w);
        o.i32(h.rect.h);
        src.cells(i, &mut CellSink(&mut o));
        assert_eq!(o.at - start, STRIP_HEAD + planes_len(h.rect.area(), h.nav), "strip {i}'s cells fill its rectangle");
        let mut records = 0;
        src.targets(i, &mut |r| {
            records += 1;
            o.u16(r.id);
            o.u8(r.found.is_some() as u8 | (r.signal.is_some() as u8) << 1);
            o.u8(0);
            o.cell(r.cell);
            o.u32(r.found.unwrap_or(0));
            o.u32(r.last_visit);
            o.u32(r.signal.unwrap_or(0));
        });
        assert_eq!(records, h.targets, "strip {i}'s target records are as many as its head says");
        o.pad_to(start + h.len());
    }
    assert_eq!(o.written(), len);
}

fn exchange_code(e: Exchange) -> u8 {
    match e {
        Exchange::Halo => 0,
        Exchange::Step => 1,
    }
}

/// Reads a payload front to back, every read checked against its end.
struct Reader<'a> {
    b: &'a [u8],
    at: usize,
}

fn malformed(what: impl std::fmt::Display) -> WireError {
    WireError::Malformed(what.to_string())
}

impl<'a> Reader<'a> {
    fn take(&mut self, n: usize, what: &str) -> Result<&'a [u8], WireError> {
        let end = self.at.checked_add(n).filter(|&e| e <= self.b.len()).ok_or_else(|| malformed(format!("{what} runs past the end")))?;
        let s = &self.b[self.at..end];
        self.at = end;
        Ok(s)
    }
    fn u8(&mut self) -> Result<u8, WireError> {
        Ok(self.take(1, "a byte")?[0])
    }
    /// `n` reserved or padding bytes, which must be 0 (so that a payload has one spelling).
    fn zero(&mut self, n: usize, what: &str) -> Result<(), WireError> {
        match self.take(n, what)?.iter().all(|&b| b == 0) {
            true => Ok(()),
            false => Err(malformed(format!("{what} not zero"))),
        }
    }
    fn u16(&mut self) -> Result<u16, WireError> {
        Ok(u16::from_le_bytes(self.take(2, "a u16")?.try_into().expect("2 bytes")))
    }
    fn u32(&mut self) -> Result<u32, WireError> {
        Ok(u32::from_le_bytes(self.take(4, "a u32")?.try_into().expect("4 bytes")))
    }
    fn i32(&mut self) -> Result<i32, WireError> {
        Ok(i32::from_le_bytes(self.take(4, "an i32")?.try_into().expect("4 bytes")))
    }
    fn u64(&mut self) -> Result<u64, WireError> {
        Ok(u64::from_le_bytes(self.take(8, "a u64")?.try_into().expect("8 bytes")))
    }
    fn cell(&mut self) -> Result<Cell, WireError> {
        Ok(Cell::new(self.i32()?, self.i32()?))
    }
    fn tile(&mut self) -> Result<TileId, WireError> {
        Ok(TileId::new(self.u16()?, self.u16()?))
    }
    fn f64s(&mut self, n: usize, what: &str) -> Result<F64s<'a>, WireError> {
        let bytes = n.checked_mul(8).ok_or_else(|| malformed(format!("{what}: {n} cells")))?;
        Ok(F64s::new(self.take(bytes, what)?))
    }
    fn flags(&mut self, n: usize, what: &str) -> Result<Flags<'a>, WireError> {
        let b = self.take(n, what)?;
        Flags::new(b).ok_or_else(|| malformed(format!("{what}: a flag other than 0 or 1")))
    }
    /// The planes [`Writer::planes`] writes, of `n` cells; `flags` names the flags plane.
    fn planes(&mut self, n: usize, nav: bool, flags: &str) -> Result<Planes<'a>, WireError> {
        let (tau, eps, sigma) = (self.f64s(n, "tau")?, self.f64s(n, "eps")?, self.f64s(n, "sigma")?);
        let nav = self.f64s(if nav { n } else { 0 }, "the guiding field")?;
        Ok(Planes { tau, eps, sigma, nav, flags: self.flags(n, flags)? })
    }
    /// The common header: checks version, kind and run; the length must be the payload's.
    fn header(&mut self, kind: u8, run: u64) -> Result<(u8, Stamp), WireError> {
        let version = self.u16()?;
        if version != PROTOCOL_VERSION {
            return Err(WireError::Version { got: version, expected: PROTOCOL_VERSION });
        }
        let k = self.u8()?;
        if k != kind {
            return Err(malformed(format!("payload of kind {k}, expected {kind}")));
        }
        let aux = self.u8()?;
        let epoch = self.u32()?;
        let got_run = self.u64()?;
        if got_run != run {
            return Err(WireError::OtherRun { got: got_run, expected: run });
        }
        let step = self.u32()?;
        let len = self.u32()? as usize;
        if len != self.b.len() {
            return Err(if len < self.b.len() {
                WireError::Trailing(self.b.len() - len)
            } else {
                malformed(format!("{len} bytes said, {} there", self.b.len()))
            });
        }
        Ok((aux, Stamp { run, epoch, step }))
    }
    fn end(&self) -> Result<(), WireError> {
        match self.b.len() - self.at {
            0 => Ok(()),
            n => Err(WireError::Trailing(n)),
        }
    }
}

/// A window's or a strip's planes, read in place.
struct Planes<'a> {
    tau: F64s<'a>,
    eps: F64s<'a>,
    sigma: F64s<'a>,
    nav: F64s<'a>,
    flags: Flags<'a>,
}

/// Fixed-size records read where they lie: a window's sensed targets and peers, a strip's
/// target records.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Records<'a, T> {
    bytes: &'a [u8],
    _t: std::marker::PhantomData<T>,
}

/// A record of a fixed size in this layout.
pub trait Record: Sized {
    const SIZE: usize;
    /// Read from exactly `SIZE` bytes that [`Record::check`] accepted.
    fn read(b: &[u8]) -> Self;
    /// Whether `b` (exactly `SIZE` bytes) holds a valid record.
    fn check(_b: &[u8]) -> bool {
        true
    }
}

fn le_u16(b: &[u8], at: usize) -> u16 {
    u16::from_le_bytes(b[at..at + 2].try_into().expect("2 bytes"))
}
fn le_u32(b: &[u8], at: usize) -> u32 {
    u32::from_le_bytes(b[at..at + 4].try_into().expect("4 bytes"))
}
fn le_i32(b: &[u8], at: usize) -> i32 {
    i32::from_le_bytes(b[at..at + 4].try_into().expect("4 bytes"))
}
fn le_f64(b: &[u8], at: usize) -> f64 {
    f64::from_le_bytes(b[at..at + 8].try_into().expect("8 bytes"))
}

fn zeros(b: &[u8]) -> bool {
    b.iter().all(|&x| x == 0)
}

impl Record for SensedTarget {
    const SIZE: usize = SENSED;
    fn read(b: &[u8]) -> Self {
        SensedTarget { id: le_u16(b, 0), cell: Cell::new(le_i32(b, 4), le_i32(b, 8)) }
    }
    fn check(b: &[u8]) -> bool {
        zeros(&b[2..4])
    }
}

impl Record for Peer {
    const SIZE: usize = PEER;
    fn read(b: &[u8]) -> Self {
        Peer { uav: le_u16(b, 0), pos: DVec2::new(le_f64(b, 8), le_f64(b, 16)), vel: DVec2::new(le_f64(b, 24), le_f64(b, 32)) }
    }
    fn check(b: &[u8]) -> bool {
        zeros(&b[2..8])
    }
}

impl Record for TargetRecord {
    const SIZE: usize = RECORD;
    fn read(b: &[u8]) -> Self {
        let flags = b[2];
        TargetRecord {
            id: le_u16(b, 0),
            cell: Cell::new(le_i32(b, 4), le_i32(b, 8)),
            found: (flags & 1 != 0).then(|| le_u32(b, 12)),
            last_visit: le_u32(b, 16),
            signal: (flags & 2 != 0).then(|| le_u32(b, 20)),
        }
    }
    fn check(b: &[u8]) -> bool {
        b[2] <= 3 && b[3] == 0 && (b[2] & 1 != 0 || zeros(&b[12..16])) && (b[2] & 2 != 0 || zeros(&b[20..24]))
    }
}

impl<'a, T: Record + 'a> Records<'a, T> {
    fn take(r: &mut Reader<'a>, n: usize, what: &str) -> Result<Self, WireError> {
        let bytes = r.take(n * T::SIZE, what)?;
        if !bytes.chunks_exact(T::SIZE).all(T::check) {
            return Err(malformed(format!("{what}: an invalid record")));
        }
        Ok(Records { bytes, _t: std::marker::PhantomData })
    }
    pub fn len(&self) -> usize {
        self.bytes.len() / T::SIZE
    }
    pub fn is_empty(&self) -> bool {
        self.bytes.is_empty()
    }
    pub fn iter(&self) -> impl Iterator<Item = T> + Clone + 'a {
        self.bytes.chunks_exact(T::SIZE).map(T::read)
    }
}

/// A [`Window`] read in place from a payload.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct WindowRef<'a> {
    pub epoch: u32,
    pub step: u32,
    pub uav: u16,
    pub center: Cell,
    pub tau: F64s<'a>,
    pub eps: F64s<'a>,
    pub sigma: F64s<'a>,
    pub obstacle: Flags<'a>,
    pub targets: Records<'a, SensedTarget>,
    /// Empty unless the window carries the guiding field.
    pub nav: F64s<'a>,
    pub peers: Records<'a, Peer>,
}

impl<'a> WindowRef<'a> {
    /// Read a window of run `run` (checked as the module says).
    pub fn parse(run: u64, b: &'a [u8]) -> Result<WindowRef<'a>, WireError> {
        let mut r = Reader { b, at: 0 };
        let (aux, stamp) = r.header(KIND_WINDOW, run)?;
        if aux > 1 {
            return Err(malformed(format!("window flags {aux}")));
        }
        let uav = r.u16()?;
        let (targets, peers) = (r.u16()? as usize, r.u16()? as usize);
        r.zero(2, "a reserved field")?;
        let center = r.cell()?;
        let n = r.u32()? as usize;
        r.zero(4, "a reserved field")?;
        let Planes { tau, eps, sigma, nav, flags: obstacle } = r.planes(n, aux == 1, "obstacle")?;
        let targets = Records::take(&mut r, targets, "targets")?;
        let peers = Records::take(&mut r, peers, "peers")?;
        r.end()?;
        Ok(WindowRef { epoch: stamp.epoch, step: stamp.step, uav, center, tau, eps, sigma, obstacle, targets, nav, peers })
    }

    /// The window as a [`Window`], into `w`, reusing its vectors (no allocation once they
    /// have grown to a window's size).
    pub fn copy_into(&self, w: &mut Window) {
        w.step = self.step;
        w.uav = self.uav;
        w.center = self.center;
        // each plane one copy of its bytes into the reused vector
        self.tau.read_into(&mut w.tau);
        self.eps.read_into(&mut w.eps);
        self.sigma.read_into(&mut w.sigma);
        self.nav.read_into(&mut w.nav);
        self.obstacle.read_into(&mut w.obstacle);
        w.targets.clear();
        w.targets.extend(self.targets.iter());
        w.peers.clear();
        w.peers.extend(self.peers.iter());
    }

    /// The window as a new [`Window`].
    pub fn to_window(&self) -> Window {
        let mut w = crate::wire::empty_window();
        self.copy_into(&mut w);
        w
    }
}

/// One strip of an exchange, read in place.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StripRef<'a> {
    pub to: TileId,
    pub rect: Rect,
    pub tau: F64s<'a>,
    pub eps: F64s<'a>,
    pub sigma: F64s<'a>,
    pub known: Flags<'a>,
    pub targets: Records<'a, TargetRecord>,
    /// Empty unless the strip carries the guiding field.
    pub nav: F64s<'a>,
}

impl StripRef<'_> {
    /// Into `dst`, which becomes the owned strip (the same values as [`StripRef::to_strip`]),
    /// in `dst`'s vectors: no allocation once they have the room.
    pub fn copy_into(&self, dst: &mut Strip) {
        dst.to = self.to;
        dst.rect = self.rect;
        self.tau.read_into(&mut dst.tau);
        self.eps.read_into(&mut dst.eps);
        self.sigma.read_into(&mut dst.sigma);
        self.known.read_into(&mut dst.known);
        dst.targets.clear();
        dst.targets.extend(self.targets.iter());
        self.nav.read_into(&mut dst.nav);
    }

    /// The owned strip (the same values).
    pub fn to_strip(&self) -> Strip {
        Strip {
            to: self.to,
            rect: self.rect,
            tau: self.tau.iter().collect(),
            eps: self.eps.iter().collect(),
            sigma: self.sigma.iter().collect(),
            known: self.known.iter().collect(),
            targets: self.targets.iter().collect(),
            nav: self.nav.iter().collect(),
        }
    }
}

/// A neighbour exchange read in place: its header, its moves (decoded: the receiver keeps
/// them) and its strips, all checked when it is parsed.
#[derive(Debug, Clone)]
pub struct ExchangeRef<'a> {
    pub epoch: u32,
    pub step: u32,
    pub exchange: Exchange,
    pub from: TileId,
    pub moves: Vec<Move>,
    /// The whole payload, and its strip table (checked: offsets in order, within `b`).
    b: &'a [u8],
    table: &'a [u8],
}

impl<'a> ExchangeRef<'a> {
    /// Read an exchange of run `run` (checked as the module says).
    pub fn parse(run: u64, b: &'a [u8]) -> Result<ExchangeRef<'a>, WireError> {
        Self::parse_with(run, b, Vec::new())
    }

    /// [`parse`](Self::parse), its moves decoded into `moves` (cleared first): a receiver that
    /// hands back the vectors of the exchanges it has used reads without allocating.
    pub fn parse_with(run: u64, b: &'a [u8], mut moves: Vec<Move>) -> Result<ExchangeRef<'a>, WireError> {
        let mut r = Reader { b, at: 0 };
        let (aux, stamp) = r.header(KIND_EXCHANGE, run)?;
        let exchange = match aux {
            0 => Exchange::Halo,
            1 => Exchange::Step,
            e => return Err(malformed(format!("exchange kind {e}"))),
        };
        let from = r.tile()?;
        let n = r.u16()? as usize;
        r.zero(2, "a reserved field")?;
        let m = r.u32()? as usize;
        r.zero(4, "a reserved field")?;
        let rest = decode_moves(r.take(m, "the moves")?, &mut moves)?;
        if !rest.is_empty() {
            return Err(WireError::Trailing(rest.len()));
        }
        r.zero(pad8(m) - m, "padding")?;
        // the table whole; each strip (its extent and contents) when it is read: a receiver
        // reads only the strip addressed to it
        let table = r.take(n * STRIP_ENTRY, "the strip table")?;
        let mut next = r.at;
        for (i, e) in table.chunks_exact(STRIP_ENTRY).enumerate() {
            let off = le_u32(e, 4) as usize;
            // the first strip right after the table, each after the one before it (at
            // least its head), all within the payload
            let fits = if i == 0 { off == next } else { off >= next } && off.is_multiple_of(8) && off + STRIP_HEAD <= b.len();
            if !fits {
                return Err(malformed(format!(
                    "strip {i} at offset {off} (the one before ends no earlier than {next}, the payload at {})",
                    b.len()
                )));
            }
            next = off + STRIP_HEAD;
        }
        if n == 0 {
            r.end()?;
        }
        Ok(ExchangeRef { epoch: stamp.epoch, step: stamp.step, exchange, from, moves, b, table })
    }

    /// Strip `i` of the table, read and checked: its entry's `to`, and exactly its extent.
    fn strip(&self, i: usize) -> Result<StripRef<'a>, WireError> {
        let e = &self.table[i * STRIP_ENTRY..];
        let start = le_u32(e, 4) as usize;
        let end = self.table.get((i + 1) * STRIP_ENTRY..).filter(|t| !t.is_empty()).map_or(self.b.len(), |t| le_u32(t, 4) as usize);
        let s = read_strip(&mut Reader { b: &self.b[start..end], at: 0 })?;
        if s.to != entry_tile(e) {
            return Err(malformed(format!("strip {i} is for {} but its table entry names {}", s.to, entry_tile(e))));
        }
        Ok(s)
    }

    /// Every strip, in the sender's order of its neighbours, each checked as it is read.
    pub fn strips(&self) -> impl Iterator<Item = Result<StripRef<'a>, WireError>> + '_ {
        (0..self.table.len() / STRIP_ENTRY).map(move |i| self.strip(i))
    }

    /// The strips addressed to `me`, each checked as it is read (the others are not touched:
    /// the table says where each strip lies).
    pub fn strips_for(&self, me: TileId) -> impl Iterator<Item = Result<StripRef<'a>, WireError>> + '_ {
        self.table.chunks_exact(STRIP_ENTRY).enumerate().filter(move |(_, e)| entry_tile(e) == me).map(move |(i, _)| self.strip(i))
    }
}

/// The tile a strip-table entry names.
fn entry_tile(e: &[u8]) -> TileId {
    TileId::new(le_u16(e, 0), le_u16(e, 2))
}

/// A postcard `Vec<Move>` (its length as a varint, then each move) decoded into `out`, which
/// keeps its allocation; what follows it.
fn decode_moves<'b>(b: &'b [u8], out: &mut Vec<Move>) -> Result<&'b [u8], WireError> {
    out.clear();
    // postcard writes a sequence's length as a varint usize: on the wire, a varint u64
    let (n, mut rest): (u64, &[u8]) = postcard::take_from_bytes(b).map_err(malformed)?;
    for _ in 0..n {
        // every move takes at least one byte: a length past the bytes fails at their end
        let (m, more): (Move, &[u8]) = postcard::take_from_bytes(rest).map_err(malformed)?;
        out.push(m);
        rest = more;
    }
    Ok(rest)
}

fn read_strip<'a>(r: &mut Reader<'a>) -> Result<StripRef<'a>, WireError> {
    let start = r.at;
    let to = r.tile()?;
    let nav = match r.u8()? {
        f @ (0 | 1) => f == 1,
        f => return Err(malformed(format!("strip flags {f}"))),
    };
    r.zero(1, "a reserved field")?;
    let targets = r.u16()? as usize;
    let rect = Rect::new(r.i32()?, r.i32()?, r.i32()?, r.i32()?);
    if rect.w < 0 || rect.h < 0 {
        return Err(malformed(format!("a strip of {} x {} cells", rect.w, rect.h)));
    }
    let cells = (rect.w as usize).checked_mul(rect.h as usize).ok_or_else(|| malformed("a strip too large"))?;
    let Planes { tau, eps, sigma, nav, flags: known } = r.planes(cells, nav, "known")?;
    let targets = Records::take(r, targets, "target records")?;
    let used = r.at - start;
    r.zero(pad8(used) - used, "padding")?;
    r.end()?;
    Ok(StripRef { to, rect, tau, eps, sigma, known, targets, nav })
}

/// An owned buffer of a payload (tests, the in-process checks): `write` fills it.
pub fn to_vec(len: usize, write: impl FnOnce(&mut [MaybeUninit<u8>])) -> Vec<u8> {
    let mut v: Vec<MaybeUninit<u8>> = vec![MaybeUninit::uninit(); len];
    write(&mut v);
    // SAFETY: every writer of this module writes every byte of its buffer (they assert it).
    v.into_iter().map(|b| unsafe { b.assume_init() }).collect()
}

/// `w` in this layout, as a vector.
pub fn window_bytes(run: u64, epoch: u32, w: &Window) -> Vec<u8> {
    to_vec(window_len_of(w), |out| write_window(out, run, epoch, w))
}

/// An exchange in this layout, as a vector.
pub fn exchange_bytes(stamp: Stamp, exchange: Exchange, from: TileId, moves: &[Move], strips: &[Strip]) -> Vec<u8> {
    to_vec(exchange_len(moves_len(moves), strips), |out| write_exchange(out, stamp, exchange, from, moves, strips))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::{Heading, Mode, Nav};
    use proptest::prelude::{any, prop_assert, prop_assert_eq, proptest};

    fn window() -> Window {
        Window {
            step: 5,
            uav: 3,
            center: Cell::new(2, -1),
            tau: vec![1.5, -0.25],
            eps: vec![0.0, 2.0],
            sigma: vec![0.5, 0.125],
            obstacle: vec![false, true],
            targets: vec![SensedTarget { id: 9, cell: Cell::new(3, 4) }],
            nav: vec![],
            peers: vec![],
        }
    }

    fn le(v: &[f64]) -> Vec<u8> {
        v.iter().flat_map(|x| x.to_le_bytes()).collect()
    }

    #[test]
    fn golden_bytes_pin_the_layouts() {
        let b = window_bytes(0x0102_0304_0506_0708, 2, &window());
        // header: version 14, kind 1, no guiding field, epoch 2, run, step 5, length 110
        let mut want = vec![14, 0, 1, 0, 2, 0, 0, 0, 8, 7, 6, 5, 4, 3, 2, 1, 5, 0, 0, 0, 110, 0, 0, 0];
        // uav 3, 1 target, 0 peers, 0; center (2, -1); 2 cells; 0
        want.extend([3, 0, 1, 0, 0, 0, 0, 0, 2, 0, 0, 0, 0xff, 0xff, 0xff, 0xff, 2, 0, 0, 0, 0, 0, 0, 0]);
        want.extend(le(&[1.5, -0.25, 0.0, 2.0, 0.5, 0.125]));
        want.extend([0, 1]); // obstacle
        want.extend([9, 0, 0, 0, 3, 0, 0, 0, 4, 0, 0, 0]); // target 9 at (3, 4)
        assert_eq!(b, want);
        assert_eq!(b.len(), window_len_of(&window()));
        let r = WindowRef::parse(0x0102_0304_0506_0708, &b).unwrap();
        assert_eq!((r.epoch, r.tau.get(1), r.obstacle.get(1), r.targets.len()), (2, -0.25, true, 1));
        assert_eq!(r.to_window(), window());

        let strip = Strip {
            to: TileId::new(1, 0),
            rect: Rect::new(2, 3, 1, 1),
            tau: vec![1.0],
            eps: vec![2.0],
            sigma: vec![3.0],
            known: vec![true],
            targets: vec![TargetRecord { id: 4, cell: Cell::new(2, 3), found: Some(7), last_visit: 8, signal: None }],
            nav: vec![],
        };
        let mv = Move {
            step: 5,
            uav: 1,
            from: Cell::new(0, 0),
            to: Cell::new(1, 0),
            heading: Heading::NW,
            mode: Mode::Info,
            route: 0,
            nav: None,
        };
        let b = exchange_bytes(Stamp { run: 7, epoch: 1, step: 5 }, Exchange::Step, TileId::new(0, 0), &[mv], std::slice::from_ref(&strip));
        // header: version 14, kind 2, Step, epoch 1, run 7, step 5, length 144
        let mut want = vec![14, 0, 2, 1, 1, 0, 0, 0, 7, 0, 0, 0, 0, 0, 0, 0, 5, 0, 0, 0, 144, 0, 0, 0];
        // from (0, 0), 1 strip, 0, 11 bytes of moves, 0
        want.extend([0, 0, 0, 0, 1, 0, 0, 0, 11, 0, 0, 0, 0, 0, 0, 0]);
        // the moves: postcard [move], then 5 bytes of padding
        want.extend([1, 5, 1, 0, 0, 2, 0, 3, 1, 0, 0, 0, 0, 0, 0, 0]);
        // the strip table: the strip for (1, 0) at offset 64
        want.extend([1, 0, 0, 0, 64, 0, 0, 0]);
        // strip: to (1, 0), no guiding field, 0, 1 target, rect (2, 3, 1, 1)
        want.extend([1, 0, 0, 0, 0, 0, 1, 0, 2, 0, 0, 0, 3, 0, 0, 0, 1, 0, 0, 0, 1, 0, 0, 0]);
        want.extend(le(&[1.0, 2.0, 3.0]));
        want.push(1); // known
                      // target 4, found, at (2, 3), found 7, last visit 8, no signal
        want.extend([4, 0, 1, 0, 2, 0, 0, 0, 3, 0, 0, 0, 7, 0, 0, 0, 8, 0, 0, 0, 0, 0, 0, 0]);
        want.extend([0; 7]); // padding to a multiple of 8
        assert_eq!(b, want);
        let r = ExchangeRef::parse(7, &b).unwrap();
        assert_eq!((r.epoch, r.step, r.exchange, r.from, r.moves.clone()), (1, 5, Exchange::Step, TileId::new(0, 0), vec![mv]));
        assert_eq!(r.strips_for(TileId::new(1, 0)).map(|s| s.unwrap().to_strip()).collect::<Vec<_>>(), vec![strip.clone()]);
        assert_eq!(r.strips_for(TileId::new(0, 1)).count(), 0);

        // A strip's contents are checked when it is read: a flag 2 in the strip for (1, 0)
        // leaves the message and the other strips readable, and that strip an error.
        let other = Strip { to: TileId::new(0, 1), ..strip.clone() };
        let mut b = exchange_bytes(Stamp { run: 7, epoch: 1, step: 5 }, Exchange::Step, TileId::new(0, 0), &[mv], &[strip, other]);
        let first = HEADER + EXCHANGE_HEAD + 16 + 2 * STRIP_ENTRY;
        let known = first + STRIP_HEAD + 3 * 8;
        assert_eq!(b[known], 1);
        b[known] = 2;
        let r = ExchangeRef::parse(7, &b).expect("the message's extent is sound");
        assert!(matches!(r.strips_for(TileId::new(1, 0)).next(), Some(Err(WireError::Malformed(m))) if m.contains("flag")));
        assert!(r.strips_for(TileId::new(0, 1)).next().unwrap().is_ok());
        // a strip whose own extent disagrees with the table fails when it is read, alone
        let w = first + 16;
        b[w..w + 4].copy_from_slice(&1000i32.to_le_bytes());
        let r = ExchangeRef::parse(7, &b).expect("the table is sound");
        assert!(matches!(r.strips_for(TileId::new(1, 0)).next(), Some(Err(WireError::Malformed(_)))));
        assert!(r.strips_for(TileId::new(0, 1)).next().unwrap().is_ok());
        // a table entry that points past the message, or out of order, fails the message
        let t = HEADER + EXCHANGE_HEAD + 16;
        let mut past = b.clone();
        past[t + 12..t + 16].copy_from_slice(&(b.len() as u32).to_le_bytes());
        assert!(matches!(ExchangeRef::parse(7, &past), Err(WireError::Malformed(m)) if m.contains("offset")));
        let mut unordered = b.clone();
        unordered[t + 4..t + 8].copy_from_slice(&((first + 8) as u32).to_le_bytes());
        assert!(ExchangeRef::parse(7, &unordered).is_err());
        // a table entry that names another tile than its strip's head
        let mut named = b.clone();
        named[t + 8] = 5;
        let r = ExchangeRef::parse(7, &named).expect("the table is sound");
        assert!(matches!(r.strips_for(TileId::new(5, 1)).next(), Some(Err(WireError::Malformed(m))) if m.contains("table entry")));
    }

    #[test]
    fn a_reader_refuses_what_is_not_exactly_a_payload() {
        let good = window_bytes(7, 0, &window());
        let err = |b: &[u8]| WindowRef::parse(7, b).expect_err("refused");
        assert!(matches!(WindowRef::parse(8, &good), Err(WireError::OtherRun { got: 7, expected: 8 })));
        let mut v = good.clone();
        v[0] = (PROTOCOL_VERSION + 1) as u8;
        assert!(matches!(err(&v), WireError::Version { got, .. } if got == PROTOCOL_VERSION + 1));
        let mut long = good.clone();
        long.push(0);
        assert_eq!(err(&long), WireError::Trailing(1), "one byte more than the length field says");
        let mut said = long.clone();
        said[20] += 1;
        assert_eq!(err(&said), WireError::Trailing(1), "one byte more than the planes and records");
        let mut short = good.clone();
        short[20] += 1;
        assert!(matches!(err(&short), WireError::Malformed(m) if m.contains("111 bytes said, 110 there")));
        assert!(matches!(err(&good[..good.len() - 1]), WireError::Malformed(_)));
        let obstacle = HEADER + WINDOW_HEAD + 6 * 8 + 1;
        let mut flag = good.clone();
        flag[obstacle] = 2;
        assert!(matches!(err(&flag), WireError::Malformed(m) if m.contains("flag")));
        let mut pad = good.clone();
        pad[HEADER + 6] = 1;
        assert!(matches!(err(&pad), WireError::Malformed(m) if m.contains("not zero")));
        let mut kind = good.clone();
        kind[2] = 2;
        assert!(ExchangeRef::parse(7, &good).is_err() && WindowRef::parse(7, &kind).is_err(), "a window is no exchange");
        // a count far past the end is refused, not allocated or read
        let mut cells = good.clone();
        cells[HEADER + 16..HEADER + 20].copy_from_slice(&u32::MAX.to_le_bytes());
        assert!(matches!(err(&cells), WireError::Malformed(m) if m.contains("past the end")));
    }

    fn arb_strip(k: usize, seed: f64, nav: bool) -> Strip {
        let v: Vec<f64> = (0..k).map(|i| seed * i as f64 - 1.0 / (i as f64 + 0.5)).collect();
        Strip {
            to: TileId::new(k as u16 % 3, 1),
            rect: Rect::new(-3, 4, k as i32, 1),
            tau: v.clone(),
            eps: v.iter().map(|x| -x).collect(),
            sigma: v.iter().map(|x| x * x).collect(),
            known: v.iter().map(|x| *x > 0.0).collect(),
            targets: (0..k % 3)
                .map(|i| TargetRecord {
                    id: i as u16,
                    cell: Cell::new(i as i32, 4),
                    found: (i % 2 == 0).then_some(k as u32),
                    last_visit: 3,
                    signal: (i == 1).then_some(9),
                })
                .collect(),
            nav: if nav { v } else { vec![] },
        }
    }

    proptest! {
        #[test]
        fn windows_round_trip_bit_exact(vals in proptest::collection::vec(any::<f64>(), 0..60), run in any::<u64>(), epoch in any::<u32>(), nav in any::<bool>()) {
            let w = Window {
                step: 9, uav: 2, center: Cell::new(3, 4),
                tau: vals.clone(), eps: vals.iter().map(|v| -v).collect(), sigma: vals.clone(),
                obstacle: vals.iter().map(|v| *v > 0.0).collect(),
                targets: vec![SensedTarget { id: 1, cell: Cell::new(5, 5) }],
                nav: if nav { vals.clone() } else { vec![] },
                peers: vec![Peer { uav: 4, pos: DVec2::new(vals.first().copied().unwrap_or(1.0), 2.0), vel: DVec2::ZERO }],
            };
            let b = window_bytes(run, epoch, &w);
            let r = WindowRef::parse(run, &b).unwrap();
            prop_assert_eq!(r.epoch, epoch);
            let back = r.to_window();
            for (a, b) in back.tau.iter().zip(&w.tau) { prop_assert_eq!(a.to_bits(), b.to_bits()); }
            for (a, b) in back.nav.iter().zip(&w.nav) { prop_assert_eq!(a.to_bits(), b.to_bits()); }
            prop_assert_eq!(back.nav.len(), w.nav.len());
            prop_assert_eq!(back.peers[0].pos.x.to_bits(), w.peers[0].pos.x.to_bits());
            prop_assert_eq!(&back.obstacle, &w.obstacle);
            // one spelling: what was read writes back to the same bytes
            prop_assert_eq!(window_bytes(run, epoch, &back), b);
        }

        #[test]
        fn a_strips_runs_copy_out_as_its_cells_one_by_one(k in 0usize..40, seed in -3.0f64..3.0, nav in any::<bool>(), from in 0usize..40, len in 0usize..40) {
            let strip = arb_strip(k, seed, nav);
            let b = exchange_bytes(Stamp { run: 1, epoch: 0, step: 2 }, Exchange::Step, TileId::new(0, 0), &[], std::slice::from_ref(&strip));
            let r = ExchangeRef::parse(1, &b).unwrap();
            let s = r.strips().next().unwrap().unwrap();
            let (from, len) = (from.min(k), len.min(k - from.min(k)));
            let mut got = vec![f64::NAN; len];
            let mut flags = vec![false; len];
            for (plane, want) in [(s.tau, &strip.tau), (s.eps, &strip.eps), (s.sigma, &strip.sigma)] {
                plane.copy_to(from, &mut got);
                prop_assert_eq!(got.iter().map(|v| v.to_bits()).collect::<Vec<_>>(), want[from..from + len].iter().map(|v| v.to_bits()).collect::<Vec<_>>());
                prop_assert!((0..len).all(|j| got[j].to_bits() == plane.get(from + j).to_bits()));
            }
            if nav {
                s.nav.copy_to(from, &mut got);
                prop_assert!((0..len).all(|j| got[j].to_bits() == strip.nav[from + j].to_bits()));
            }
            s.known.copy_to(from, &mut flags);
            prop_assert_eq!(&flags[..], &strip.known[from..from + len]);
        }

        #[test]
        fn a_strip_copied_into_a_reused_one_is_the_owned_strip(k in 0usize..40, before in 0usize..40, seed in -3.0f64..3.0, nav in any::<bool>(), nav_before in any::<bool>()) {
            let strip = arb_strip(k, seed, nav);
            let b = exchange_bytes(Stamp { run: 1, epoch: 0, step: 2 }, Exchange::Step, TileId::new(0, 0), &[], std::slice::from_ref(&strip));
            let r = ExchangeRef::parse(1, &b).unwrap();
            let s = r.strips().next().unwrap().unwrap();
            // a strip that held another one, larger or smaller, with or without the guiding field
            let mut reused = arb_strip(before, -seed, nav_before);
            s.copy_into(&mut reused);
            prop_assert_eq!(&reused, &s.to_strip());
            prop_assert_eq!(&reused, &strip);
            let bits = |v: &[f64]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
            prop_assert_eq!(bits(&reused.tau), bits(&strip.tau));
            prop_assert_eq!(bits(&reused.nav), bits(&strip.nav));
        }

        #[test]
        fn exchanges_round_trip(sizes in proptest::collection::vec(0usize..40, 0..9), seed in -3.0f64..3.0, nav in any::<bool>(), run in any::<u64>(), step in any::<u32>(), halo in any::<bool>()) {
            let strips: Vec<Strip> = sizes.iter().map(|&k| arb_strip(k, seed, nav)).collect();
            let moves: Vec<Move> = (0..sizes.len() as u16)
                .map(|u| Move { step, uav: u, from: Cell::new(-1, 2), to: Cell::new(0, 2), heading: Heading::E, mode: Mode::Random, route: u as u32, nav: (u % 2 == 0).then(|| Nav { pos: DVec2::new(seed, 1.0), vel: DVec2::ZERO, arrived: u == 2 }) })
                .collect();
            let exchange = if halo { Exchange::Halo } else { Exchange::Step };
            let stamp = Stamp { run, epoch: 3, step };
            let b = exchange_bytes(stamp, exchange, TileId::new(1, 2), &moves, &strips);
            prop_assert_eq!(b.len() % 8, 0);
            let r = ExchangeRef::parse(run, &b).unwrap();
            prop_assert_eq!((r.epoch, r.step, r.exchange, r.from), (3, step, exchange, TileId::new(1, 2)));
            prop_assert_eq!(&r.moves, &moves);
            let back: Vec<Strip> = r.strips().map(|s| s.unwrap().to_strip()).collect();
            prop_assert_eq!(&back, &strips);
            for s in &strips {
                prop_assert!(r.strips_for(s.to).any(|t| t.unwrap().to_strip() == *s));
            }
            prop_assert_eq!(exchange_bytes(stamp, exchange, TileId::new(1, 2), &r.moves, &back), b.clone());
            // the moves as postcard decodes a Vec<Move>, into a reused vector that keeps its
            // allocation (and loses what it held)
            let mut reused = Vec::with_capacity(16);
            reused.push(moves.first().copied().unwrap_or(Move { step: 0, uav: 99, from: Cell::new(0, 0), to: Cell::new(0, 0), heading: Heading::N, mode: Mode::Stay, route: 0, nav: None }));
            let ptr = reused.as_ptr();
            let again = ExchangeRef::parse_with(run, &b, reused).unwrap();
            prop_assert_eq!(&again.moves, &moves);
            if moves.len() <= 16 { prop_assert_eq!(again.moves.as_ptr(), ptr); }
            // the moves' bytes: after the 24-byte header, the sender, the strip count and the
            // moves' length (at 32), from byte 40
            let m = 40;
            let len = u32::from_le_bytes(b[32..36].try_into().unwrap()) as usize;
            let (plain, rest): (Vec<Move>, &[u8]) = postcard::take_from_bytes(&b[m..m + len]).unwrap();
            prop_assert!(rest.is_empty());
            prop_assert_eq!(plain, moves);
        }
    }
}
