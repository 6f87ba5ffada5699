#![no_main]
//! libFuzzer target: see `swarm_fuzz::decode` (fuzz/src/lib.rs).
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| swarm_fuzz::decode(data));
