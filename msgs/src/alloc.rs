//! An allocator that counts: every process of the run wraps its global allocator in
//! [`Counting`], so that an agent can say how many allocations a step costs it (the place
//! agents and UAVs print it when they exit, `RUST_LOG=place_agent=info,uav_agent=info`).
//! One relaxed atomic increment per allocation; nothing else changes.

use std::alloc::{GlobalAlloc, Layout};
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::OnceLock;

static INSTALLED: OnceLock<fn() -> u64> = OnceLock::new();

thread_local! {
    // const-initialised, no destructor: reading it never allocates (it is read from inside
    // the allocator)
    static THREAD: std::cell::Cell<u64> = const { std::cell::Cell::new(0) };
}

/// The allocations and reallocations this thread made so far through a [`Counting`]
/// allocator: a test counts its own, whatever the test threads beside it do.
pub fn this_thread() -> u64 {
    THREAD.with(|c| c.get())
}

fn count_thread() {
    // `try_with`: nothing to count once the thread's locals are gone
    let _ = THREAD.try_with(|c| c.set(c.get() + 1));
}

/// Say where this process's count is (`main`, once: `install(|| ALLOC.count())`).
pub fn install(count: fn() -> u64) {
    let _ = INSTALLED.set(count);
}

/// The process's allocations so far, if its `main` installed a [`Counting`] allocator.
pub fn allocations() -> Option<u64> {
    INSTALLED.get().map(|f| f())
}

/// `f`'s result and the allocations the process made while it ran (0 without a
/// [`Counting`] allocator installed): what opening a port costs, kept apart from a step's.
pub fn counted<R>(f: impl FnOnce() -> R) -> (R, u64) {
    let before = allocations();
    let r = f();
    (r, allocations().zip(before).map_or(0, |(a, b)| a - b))
}

/// Allocations a step between two readings of [`allocations`] `steps` steps apart.
pub fn per_step(from: Option<u64>, to: Option<u64>, steps: u32) -> Option<f64> {
    Some(to?.saturating_sub(from?) as f64 / f64::from(steps.max(1)))
}

/// `A`, counting its allocations and reallocations.
pub struct Counting<A> {
    inner: A,
    count: AtomicU64,
}

impl<A> Counting<A> {
    pub const fn new(inner: A) -> Counting<A> {
        Counting { inner, count: AtomicU64::new(0) }
    }

    /// Allocations and reallocations so far.
    pub fn count(&self) -> u64 {
        self.count.load(Ordering::Relaxed)
    }
}

// SAFETY: every call is forwarded unchanged to `inner`, a `GlobalAlloc`; the counter has no
// effect on the memory handed out.
unsafe impl<A: GlobalAlloc> GlobalAlloc for Counting<A> {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        self.count.fetch_add(1, Ordering::Relaxed);
        count_thread();
        // SAFETY: the caller's contract is `inner`'s.
        unsafe { self.inner.alloc(layout) }
    }
    unsafe fn alloc_zeroed(&self, layout: Layout) -> *mut u8 {
        self.count.fetch_add(1, Ordering::Relaxed);
        count_thread();
        // SAFETY: as above.
        unsafe { self.inner.alloc_zeroed(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        // SAFETY: as above.
        unsafe { self.inner.dealloc(ptr, layout) }
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        self.count.fetch_add(1, Ordering::Relaxed);
        count_thread();
        // SAFETY: as above.
        unsafe { self.inner.realloc(ptr, layout, new_size) }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_allocation_and_reallocation_is_counted_and_memory_works() {
        let a = Counting::new(std::alloc::System);
        let layout = Layout::from_size_align(64, 8).unwrap();
        // SAFETY: a valid layout; the memory is written within it and freed with it.
        unsafe {
            let p = a.alloc(layout);
            assert!(!p.is_null());
            p.write_bytes(7, 64);
            let q = a.realloc(p, layout, 128);
            assert_eq!(*q.add(63), 7, "realloc keeps the contents");
            a.dealloc(q, Layout::from_size_align(128, 8).unwrap());
            let z = a.alloc_zeroed(layout);
            assert_eq!(*z.add(10), 0);
            a.dealloc(z, layout);
        }
        assert_eq!(a.count(), 3, "alloc, realloc, alloc_zeroed; a free is no allocation");
        // this thread's count has the same three (the test binary's own allocator is not a
        // `Counting` one, so nothing else adds to it)
        assert_eq!(this_thread(), 3);
    }
}
