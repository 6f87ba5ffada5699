//! `huge_code` on a binary linked as the workspace links them (`.cargo/config.toml`): this
//! test binary itself. Its own binary, so that no other test's threads run from the code
//! while its mapping grows.

#![cfg(feature = "ipc")]

use msgs::ipc::{huge_code, pmd_mapped, HugeCode};

/// The code mapping of this executable: start, end, file offset.
fn code_mapping() -> (usize, usize, usize) {
    let exe = std::fs::read_link("/proc/self/exe").unwrap().to_string_lossy().into_owned();
    let maps = std::fs::read_to_string("/proc/self/maps").unwrap();
    let line = maps.lines().find(|l| l.contains(" r-xp ") && l.ends_with(&exe)).expect("the executable's code mapping");
    let f: Vec<&str> = line.split_whitespace().collect();
    let (a, b) = f[0].split_once('-').unwrap();
    let hex = |s: &str| usize::from_str_radix(s, 16).unwrap();
    (hex(a), hex(b), hex(f[2]))
}

fn thp_never() -> bool {
    std::fs::read_to_string("/sys/kernel/mm/transparent_hugepage/enabled").map_or(true, |s| s.contains("[never]"))
}

#[test]
fn the_code_is_aligned_extended_and_mapped_in_huge_pages_where_the_kernel_can() {
    const HUGE: usize = 2 << 20;
    let (start, end, offset) = code_mapping();
    // the workspace's link flags are in effect
    assert_eq!(start % HUGE, 0, "code at {start:#x} is not 2 MiB aligned: .cargo/config.toml's rustflags were not used");
    assert_eq!(offset % HUGE, 0, "code at file offset {offset:#x}");
    let before = (end - start).next_multiple_of(HUGE);
    match huge_code() {
        HugeCode::Mapped { start: s, len, huge } => {
            assert_eq!(s, start);
            assert!(len == before || len == before - HUGE, "asked for {len:#x} of a mapping {:#x} long", end - start);
            assert_eq!(len % HUGE, 0);
            // the mapping grew to what was asked, and the code is still there to run
            let (s2, e2, _) = code_mapping();
            assert_eq!(s2, start);
            assert!(e2 >= start + len, "the mapping ends at {e2:#x}, below {:#x}", start + len);
            assert_eq!(Some(huge), pmd_mapped(start), "the report disagrees with /proc/self/smaps");
            assert!(huge <= len);
            if !thp_never() {
                println!("{huge} of {len} bytes of code in 2 MiB pages");
            }
        }
        HugeCode::Unchanged(why) => {
            // only a kernel without transparent huge pages for this mapping may refuse
            assert!(why.contains("MADV_HUGEPAGE") || thp_never(), "left unchanged: {why}");
            assert_eq!(code_mapping(), (start, end, offset), "a refusal changed the mapping");
        }
    }
    // the code still runs (a function far from this one, in the standard library)
    assert_eq!(format!("{:?}", vec![1u8, 2]), "[1, 2]");
}
