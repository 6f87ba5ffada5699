//! The workspace's integration tests over real processes, shared memory and hosts, in one
//! binary: one link instead of ten, and the files' tests side by side on the test threads
//! (a long run of one file beside the short ones of another). Each file is a module; a test
//! is named by its file, e.g. `cargo test -p swarm-tests --test integration edges::`.
//! `mass_kill.rs` stays a binary of its own: it is load enough to run beside no other test.

mod common;

mod browser;
mod edges;
mod equivalence;
mod failures;
mod faults;
mod hardening;
mod hosts;
mod huge;
mod navigation;
mod watch;
