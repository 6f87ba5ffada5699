//! A standalone reproducer of the lost wake-up in iceoryx2 0.10's event listener
//! (`iceoryx2-cal` `src/event/common.rs`, `Waiter::drain_events`), and a check of the fix
//! this workspace patches in (`vendor/iceoryx2-cal`, see
//! `docs/upstream-iceoryx2-event-race.md`).
//!
//! The notifier and the listener are replayed operation by operation, with the same
//! primitives iceoryx2 uses: an atomic notification state (IDLE, PENDING, NOTIFIED), a
//! bit set of activations, and a real non-blocking trigger that carries one byte per
//! wake-up: a Unix datagram socket, as upstream, and a named FIFO, as the vendored
//! iceoryx2-cal has it on Linux. Every interleaving of a listener's drain with a notifier
//! that is finishing and a second notifier that starts is run; after each, a third notifier
//! notifies, and the test asks whether the listener's file descriptor is readable while an
//! activation is pending. If it is not, the listener sleeps for ever: a lost wake-up.
//!
//! The stock drain order loses the wake-up in some interleavings (the test proves it finds
//! them); the patched order loses it in none.

use std::io::{Read, Write};
use std::os::unix::net::UnixDatagram;
use std::sync::atomic::{AtomicU64, AtomicU8, Ordering::SeqCst};

const IDLE: u8 = 0;
const PENDING: u8 = 1;
const NOTIFIED: u8 = 2;

/// What carries the wake-up byte: iceoryx2's unix datagram socket, or the named FIFO the
/// vendored iceoryx2-cal uses on Linux (`trigger::fifo`: a byte stream, so one read takes
/// every byte waiting, where a socket read takes one datagram).
#[derive(Clone, Copy, PartialEq, Eq, Debug)]
enum Trigger {
    Datagram,
    Fifo,
}

enum Channel {
    Datagram { tx: UnixDatagram, rx: UnixDatagram },
    Fifo { tx: std::fs::File, rx: std::fs::File },
}

/// The shared part of one event service: state, activations, the trigger.
struct Event {
    state: AtomicU8,
    bits: AtomicU64,
    channel: Channel,
}

impl Event {
    fn new(trigger: Trigger) -> Event {
        let channel = match trigger {
            Trigger::Datagram => {
                let (tx, rx) = UnixDatagram::pair().unwrap();
                tx.set_nonblocking(true).unwrap();
                rx.set_nonblocking(true).unwrap();
                Channel::Datagram { tx, rx }
            }
            Trigger::Fifo => {
                use std::os::unix::fs::OpenOptionsExt;
                // opened as the trigger opens it: the listener read-write, the notifier
                // write-only, both non-blocking; the name goes at once, the ends stay
                static N: AtomicU64 = AtomicU64::new(0);
                let path = std::env::temp_dir().join(format!("event-race-{}-{}", std::process::id(), N.fetch_add(1, SeqCst)));
                let c = std::ffi::CString::new(path.to_str().unwrap()).unwrap();
                // SAFETY: a valid NUL-terminated path.
                assert_eq!(unsafe { libc::mkfifo(c.as_ptr(), 0o600) }, 0, "mkfifo {}", path.display());
                let open =
                    |read: bool| std::fs::OpenOptions::new().read(read).write(true).custom_flags(libc::O_NONBLOCK).open(&path).unwrap();
                let rx = open(true);
                let tx = open(false);
                std::fs::remove_file(&path).unwrap();
                Channel::Fifo { tx, rx }
            }
        };
        Event { state: AtomicU8::new(IDLE), bits: AtomicU64::new(0), channel }
    }
    fn send(&self) {
        match &self.channel {
            Channel::Datagram { tx, .. } => tx.send(&[0]).map(drop).unwrap(),
            Channel::Fifo { tx, .. } => (&*tx).write_all(&[0]).unwrap(),
        }
    }
    /// One `try_receive` of the listener: true if anything was read (a datagram, or for
    /// the FIFO every byte waiting, up to 32).
    fn read_one(&self) -> bool {
        let mut buf = [0u8; 32];
        match &self.channel {
            Channel::Datagram { rx, .. } => rx.recv(&mut buf).is_ok(),
            Channel::Fifo { rx, .. } => (&*rx).read(&mut buf).is_ok_and(|n| n > 0),
        }
    }
    /// Whether the descriptor is readable (a WaitSet would wake).
    fn readable(&self) -> bool {
        use std::os::fd::AsRawFd;
        let fd = match &self.channel {
            Channel::Datagram { rx, .. } => rx.as_raw_fd(),
            Channel::Fifo { rx, .. } => rx.as_raw_fd(),
        };
        let mut p = libc::pollfd { fd, events: libc::POLLIN, revents: 0 };
        // SAFETY: one valid pollfd, timeout 0.
        unsafe { libc::poll(&mut p, 1, 0) > 0 }
    }
}

/// `Notifier::notify` of `iceoryx2-cal` 0.10, one step per call.
struct Notifier {
    bit: u64,
    pc: u8,
    done: bool,
}

impl Notifier {
    fn new(bit: u64) -> Notifier {
        Notifier { bit, pc: 0, done: false }
    }
    /// One finishing: it has activated, moved IDLE -> PENDING and sent; only the
    /// PENDING -> NOTIFIED is left.
    fn finishing(e: &Event, bit: u64) -> Notifier {
        e.bits.fetch_or(bit, SeqCst);
        e.state.store(PENDING, SeqCst);
        e.send();
        Notifier { bit, pc: 3, done: false }
    }
    fn step(&mut self, e: &Event) {
        match self.pc {
            0 => {
                e.bits.fetch_or(self.bit, SeqCst);
            }
            1 => {
                // `Err(NOTIFIED) => Ok(())`: the early return that sends nothing
                if e.state.compare_exchange(IDLE, PENDING, SeqCst, SeqCst) == Err(NOTIFIED) {
                    self.done = true;
                }
            }
            2 => {
                e.send();
            }
            _ => {
                let _ = e.state.compare_exchange(PENDING, NOTIFIED, SeqCst, SeqCst);
                self.done = true;
            }
        }
        self.pc += 1;
    }
    fn steps(&self) -> usize {
        4 - self.pc as usize
    }
}

#[derive(Clone, Copy, PartialEq, Eq, Debug)]
enum Order {
    /// iceoryx2 0.10: reset the state, then empty the socket.
    Stock,
    /// The patch: empty the socket, then reset the state.
    Patched,
}

/// `Waiter::drain_events` (the `try_wait` path), one step per call.
struct Listener {
    order: Order,
    ops: Vec<&'static str>,
    pc: usize,
    got: u64,
}

impl Listener {
    fn new(order: Order, e: &Event) -> Listener {
        let notified = e.state.load(SeqCst) == NOTIFIED;
        let ops = match (order, notified) {
            // NOTIFIED -> IDLE, then drain (empty_buffer reads one datagram, then the bits)
            (Order::Stock, true) => vec!["cas_idle", "read_one", "bits"],
            // wait_call (one datagram), store IDLE, then drain
            (Order::Stock, false) => vec!["read_one", "store_idle", "read_one", "bits"],
            (Order::Patched, true) => vec!["read_all", "store_idle", "bits"],
            (Order::Patched, false) => vec!["read_one", "read_all", "store_idle", "bits"],
        };
        Listener { order, ops, pc: 0, got: 0 }
    }
    fn step(&mut self, e: &Event) {
        match self.ops[self.pc] {
            "cas_idle" => {
                let _ = e.state.compare_exchange(NOTIFIED, IDLE, SeqCst, SeqCst);
            }
            "store_idle" => e.state.store(IDLE, SeqCst),
            "read_one" => {
                e.read_one();
            }
            "read_all" => while e.read_one() {},
            "bits" => self.got |= e.bits.swap(0, SeqCst),
            op => unreachable!("{op}"),
        }
        self.pc += 1;
    }
}

/// Run one schedule: `who[i]` says which actor takes step `i` (0 listener, 1 the finishing
/// notifier, 2 the starting one). Then a third notifier notifies in full. Returns true if
/// the listener is left asleep with an activation pending.
fn lost(trigger: Trigger, order: Order, start_notified: bool, who: &[u8]) -> bool {
    let e = Event::new(trigger);
    let mut a = Notifier::finishing(&e, 1);
    if start_notified {
        a.step(&e); // the PENDING -> NOTIFIED too
    }
    let mut l = Listener::new(order, &e);
    assert_eq!(l.order, order);
    let mut b = Notifier::new(2);
    for &w in who {
        match w {
            0 => l.step(&e),
            1 if !a.done => a.step(&e),
            2 if !b.done => b.step(&e),
            _ => {}
        }
    }
    let mut c = Notifier::new(4);
    while !c.done {
        c.step(&e);
    }
    let pending = e.bits.load(SeqCst) != 0;
    pending && !e.readable()
}

/// Every schedule of `n[0]` listener steps, `n[1]` and `n[2]` notifier steps.
fn schedules(n: [usize; 3]) -> Vec<Vec<u8>> {
    fn go(left: [usize; 3], cur: &mut Vec<u8>, out: &mut Vec<Vec<u8>>) {
        if left == [0, 0, 0] {
            out.push(cur.clone());
            return;
        }
        for w in 0..3 {
            if left[w] > 0 {
                let mut l = left;
                l[w] -= 1;
                cur.push(w as u8);
                go(l, cur, out);
                cur.pop();
            }
        }
    }
    let mut out = Vec::new();
    go(n, &mut Vec::new(), &mut out);
    out
}

fn count_lost(trigger: Trigger, order: Order) -> (usize, usize) {
    let mut lost_n = 0;
    let mut total = 0;
    for start_notified in [false, true] {
        let probe = Event::new(trigger);
        let mut a = Notifier::finishing(&probe, 1);
        if start_notified {
            a.step(&probe);
        }
        let l = Listener::new(order, &probe);
        for s in schedules([l.ops.len(), a.steps(), 4]) {
            total += 1;
            if lost(trigger, order, start_notified, &s) {
                lost_n += 1;
            }
        }
    }
    (lost_n, total)
}

#[test]
fn the_stock_drain_order_loses_wake_ups() {
    for trigger in [Trigger::Datagram, Trigger::Fifo] {
        let (lost_n, total) = count_lost(trigger, Order::Stock);
        assert!(lost_n > 0, "{trigger:?}: no interleaving of {total} lost a wake-up: the reproducer no longer reproduces");
        eprintln!("{trigger:?}, stock order: {lost_n} of {total} interleavings leave the listener asleep with an activation pending");
    }
}

#[test]
fn the_patched_drain_order_loses_none() {
    for trigger in [Trigger::Datagram, Trigger::Fifo] {
        let (lost_n, total) = count_lost(trigger, Order::Patched);
        assert_eq!(lost_n, 0, "{trigger:?}: {lost_n} of {total} interleavings lose a wake-up with the patched order");
    }
}

/// The interleaving of the upstream report, spelled out: the listener wakes on A's byte
/// before A has set NOTIFIED, stores IDLE, B sends, the listener's `empty_buffer` swallows
/// B's byte, A and B set NOTIFIED: from then on every `notify()` returns early.
#[test]
fn the_reported_interleaving() {
    // listener: read_one, store_idle; B: activate, IDLE->PENDING, send; listener: read_one
    // (swallows B's byte), bits; A: PENDING->NOTIFIED; B: PENDING->NOTIFIED (fails, already)
    let s = [0, 0, 2, 2, 2, 0, 0, 1, 2];
    for trigger in [Trigger::Datagram, Trigger::Fifo] {
        assert!(lost(trigger, Order::Stock, false, &s), "{trigger:?}");
        assert!(!lost(trigger, Order::Patched, false, &s), "{trigger:?}");
    }
}
