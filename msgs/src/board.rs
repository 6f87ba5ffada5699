//! The progress board of one host's namespace: a small shared-memory segment with one slot
//! per tile, in which each place agent raises its own progress ([`crate::progress`]) and
//! reads that of the tiles two away.
//!
//! It replaces what were 64 publish-subscribe services at 8x8 (one per tile, with up to 16
//! subscribers each): reading a tile's progress is now one atomic load in one page, where a
//! subscriber's `receive` touched a connection segment of its own, and writing it one atomic
//! `fetch_max`, where a publisher delivered into every connection and reclaimed from each.
//! A tile whose progress must reach another host (a run over several hosts) also publishes
//! it on its topic, which the gateways carry (`service::tile_progress`).
//!
//! - **Who creates it**: whoever opens it first (`O_CREAT`, never `O_EXCL`); every opener
//!   sizes it to the same length, so the order does not matter. It is zero-filled, and 0 is
//!   "published nothing".
//! - **Its name** carries the namespace's prefix (`<prefix>progress.board` in `/dev/shm`), so
//!   [`crate::ipc::remove_run_files`] removes it with the run's iceoryx2 files, also after a
//!   SIGKILL.
//! - **A slot only grows** (`fetch_max`): a replacement of a dead tile, or a zombie that
//!   writes late, can never move a tile's progress back. Progress grows with the epoch, so a
//!   roll-back's values are above every value of the epochs before it.
//! - **Ordering**: both operations are `SeqCst`, which is what the argument that no
//!   wake-up is lost needs (*write own progress; fence; read others*, `progress.rs`).

use crate::ipc::IpcError;
use std::ptr::NonNull;
use std::sync::atomic::{AtomicU64, Ordering};

/// Bytes per slot: one cache line, so that two tiles' writes never share one.
const SLOT: usize = 64;

/// A mapped progress board with `slots` slots.
pub struct ProgressBoard {
    base: NonNull<u8>,
    len: usize,
    slots: usize,
    name: String,
}

// SAFETY: the mapping is shared memory accessed only through atomics; the pointer stays valid
// until `drop` unmaps it.
unsafe impl Send for ProgressBoard {}
unsafe impl Sync for ProgressBoard {}

impl ProgressBoard {
    /// Open (or create) the board of the namespace `prefix` with `slots` slots.
    pub fn open(prefix: &str, slots: usize) -> Result<ProgressBoard, IpcError> {
        Self::open_named(crate::service::progress_board(prefix), slots)
    }

    /// Open (or create) the heal board of the namespace `prefix`: one slot per UAV, in which
    /// each UAV adds the lost wake-ups its ticks healed (`ipc::WaitStats::healed`), so that
    /// the orchestrator counts the UAVs' with the place agents' (which their step reports
    /// carry). A UAV has no message to the orchestrator of its own.
    pub fn open_heals(prefix: &str, uavs: usize) -> Result<ProgressBoard, IpcError> {
        Self::open_named(crate::service::heal_board(prefix), uavs)
    }

    fn open_named(name: String, slots: usize) -> Result<ProgressBoard, IpcError> {
        let err = |what: &str| IpcError::Port {
            what: "progress board",
            name: format!("/dev/shm/{name}"),
            detail: format!("{what}: {}", std::io::Error::last_os_error()),
        };
        let len = slots.max(1) * SLOT;
        let c_name = std::ffi::CString::new(format!("/{name}")).map_err(|_| IpcError::Port {
            what: "progress board",
            name: name.clone(),
            detail: "a NUL in the name".into(),
        })?;
        // SAFETY: plain POSIX calls on a descriptor this function owns and closes.
        unsafe {
            let fd = libc::shm_open(c_name.as_ptr(), libc::O_CREAT | libc::O_RDWR | libc::O_CLOEXEC, 0o600);
            if fd < 0 {
                return Err(err("shm_open"));
            }
            let mut st: libc::stat = std::mem::zeroed();
            let sized = libc::fstat(fd, &mut st) == 0
                && (st.st_size as usize == len || (st.st_size == 0 && libc::ftruncate(fd, len as libc::off_t) == 0));
            if !sized {
                let e = if st.st_size != 0 && st.st_size as usize != len {
                    IpcError::Port {
                        what: "progress board",
                        name: format!("/dev/shm/{name}"),
                        detail: format!("it holds {} bytes, this run needs {len} ({slots} slots)", st.st_size),
                    }
                } else {
                    err("sizing")
                };
                libc::close(fd);
                return Err(e);
            }
            let p = libc::mmap(std::ptr::null_mut(), len, libc::PROT_READ | libc::PROT_WRITE, libc::MAP_SHARED, fd, 0);
            libc::close(fd);
            if p == libc::MAP_FAILED {
                return Err(err("mmap"));
            }
            Ok(ProgressBoard { base: NonNull::new(p.cast()).expect("mmap returned a mapping"), len, slots, name })
        }
    }

    fn slot(&self, i: usize) -> &AtomicU64 {
        assert!(i < self.slots, "progress board {}: slot {i} of {}", self.name, self.slots);
        // SAFETY: in bounds (checked), 64-byte aligned (page-aligned base, SLOT stride), and
        // only ever accessed atomically by every process that maps it.
        unsafe { &*self.base.as_ptr().add(i * SLOT).cast::<AtomicU64>() }
    }

    /// Raise slot `i` to at least `v`.
    pub fn raise(&self, i: usize, v: u64) {
        self.slot(i).fetch_max(v, Ordering::SeqCst);
    }

    /// Add `v` to slot `i` (a counter: the heal board).
    pub fn add(&self, i: usize, v: u64) {
        self.slot(i).fetch_add(v, Ordering::SeqCst);
    }

    /// The sum of every slot.
    pub fn sum(&self) -> u64 {
        (0..self.slots).map(|i| self.read(i)).sum()
    }

    /// The value of slot `i`.
    pub fn read(&self, i: usize) -> u64 {
        self.slot(i).load(Ordering::SeqCst)
    }
}

/// Whether the control topic (`service::control`) holds anything new, without touching it.
///
/// An empty `receive` on a subscriber walks a dozen cold cache lines of iceoryx2's state;
/// an agent looks for control messages on every wake-up, and the topic carries one only
/// every few steps. So whoever publishes on it on a host (the orchestrator; on another
/// host, its gateway) counts each message on the namespace's control board *after* sending
/// it ([`ControlGate::sent`]), and a reader drains the topic only when the count moved
/// since it last looked ([`ControlGate::moved`]).
///
/// Why nothing is missed: a count the reader sees covers every message sent before it, and
/// a message whose count it has not seen yet is followed by its count, then by whatever
/// the sender does next: the wake-ups of its audience, or (the clock) *count; fence; read
/// the reports*, against the tile's *report; fence; look* (`supervisor::advance_clock`).
/// A message that wakes no one (the clock said again while UAVs restart) is read on the
/// reader's next tick, as before.
pub struct ControlGate {
    board: ProgressBoard,
    seen: u64,
}

impl ControlGate {
    /// Open (or create) the control board of the namespace `prefix`.
    pub fn open(prefix: &str) -> Result<ControlGate, IpcError> {
        Ok(ControlGate { board: ProgressBoard::open_named(crate::service::control_board(prefix), 1)?, seen: 0 })
    }

    /// The sender's half: one more message is on the topic (call after sending it).
    pub fn sent(&self) {
        self.board.add(0, 1);
    }

    /// The reader's half: whether messages were counted since the last call that returned
    /// true (then drain the topic).
    pub fn moved(&mut self) -> bool {
        let now = self.board.read(0);
        let moved = now != self.seen;
        self.seen = now;
        moved
    }
}

impl Drop for ProgressBoard {
    fn drop(&mut self) {
        // SAFETY: the mapping made in `open`, unmapped once.
        unsafe { libc::munmap(self.base.as_ptr().cast(), self.len) };
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn prefix(tag: &str) -> String {
        format!("iox2_boardtest_{tag}_{}_", std::process::id())
    }

    fn remove(prefix: &str) {
        let _ = std::fs::remove_file(format!("/dev/shm/{}", crate::service::progress_board(prefix)));
    }

    #[test]
    fn a_control_gate_moves_once_for_each_batch_of_messages_sent_before_it_looks() {
        let p = prefix("control");
        let sender = ControlGate::open(&p).unwrap();
        let mut reader = ControlGate::open(&p).unwrap();
        assert!(!reader.moved(), "nothing sent yet");
        sender.sent();
        assert!(reader.moved(), "one message counted");
        assert!(!reader.moved(), "no message since");
        sender.sent();
        sender.sent();
        assert!(reader.moved(), "two messages, one drain");
        assert!(!reader.moved());
        // a reader that opens late (a replacement) drains what is there at once
        let mut late = ControlGate::open(&p).unwrap();
        assert!(late.moved());
        drop((sender, reader, late));
        let _ = std::fs::remove_file(format!("/dev/shm/{}", crate::service::control_board(&p)));
    }

    #[test]
    fn two_openers_share_the_slots_and_a_slot_never_falls() {
        let p = prefix("share");
        let a = ProgressBoard::open(&p, 6).unwrap();
        let b = ProgressBoard::open(&p, 6).unwrap();
        assert_eq!(b.read(4), 0, "a new board reads 0");
        a.raise(4, 7);
        assert_eq!(b.read(4), 7);
        b.raise(4, 3);
        assert_eq!(a.read(4), 7, "a lower value leaves the slot as it was");
        b.raise(4, 9);
        assert_eq!(a.read(4), 9);
        assert_eq!(a.read(3), 0, "other slots untouched");
        drop((a, b));
        remove(&p);
    }

    #[test]
    fn the_heal_board_adds_up_what_each_uav_adds() {
        let p = prefix("heals");
        let a = ProgressBoard::open_heals(&p, 3).unwrap();
        let b = ProgressBoard::open_heals(&p, 3).unwrap();
        a.add(0, 2);
        b.add(0, 1);
        b.add(2, 4);
        assert_eq!((a.read(0), a.read(1), a.read(2), a.sum()), (3, 0, 4, 7), "slots are counters, summed");
        let progress = ProgressBoard::open(&p, 3).unwrap();
        assert_eq!(progress.sum(), 0, "the progress board is another segment");
        drop((a, b, progress));
        remove(&p);
        let _ = std::fs::remove_file(format!("/dev/shm/{}", crate::service::heal_board(&p)));
    }

    #[test]
    fn a_board_of_another_size_is_refused_with_both_sizes() {
        let p = prefix("size");
        let _a = ProgressBoard::open(&p, 4).unwrap();
        let e = ProgressBoard::open(&p, 8).err().expect("a board of 4 slots is not one of 8").to_string();
        assert!(e.contains("256 bytes") && e.contains("512"), "{e}");
        remove(&p);
    }

    #[test]
    #[should_panic(expected = "slot 5 of 5")]
    fn a_slot_outside_the_board_panics() {
        let p = prefix("range");
        let a = ProgressBoard::open(&p, 5).unwrap();
        remove(&p);
        a.read(5);
    }
}
