//! The executable's code in 2 MiB pages.
//!
//! A run is 165 processes on 2 CPUs, and each wake-up of an agent runs a few hundred KiB of
//! code that some other process ran last: with 4 KiB pages that is a TLB miss, and on a
//! virtual machine a two-level page walk, for nearly every page of it, on every wake-up.
//! Mapped in 2 MiB pages the whole of a binary's code takes one or two TLB entries.
//!
//! How: the workspace links every binary with its segments aligned to 2 MiB in the file and
//! in memory (`.cargo/config.toml`: `-z max-page-size=0x200000`,
//! `-z separate-loadable-segments`). At start-up [`huge_code`] extends the code's mapping
//! over the file's padding to the next 2 MiB boundary (the padding is the file's own bytes,
//! zeros up to the next segment, and the address space up to that segment's mapping is
//! free by the same alignment), then asks the kernel for huge pages there (`MADV_HUGEPAGE`)
//! and for them at once (`MADV_COLLAPSE`; a binary just written is first written back, as
//! the kernel collapses only clean pages). The page cache holds one copy that every process
//! of the binary maps. Whatever the kernel refuses (no transparent huge pages, a file system
//! without large folios, a binary linked otherwise) leaves the code as it was: the
//! processes run the same, in 4 KiB pages.

use std::fmt;

const HUGE: usize = 2 << 20;
/// `MADV_COLLAPSE` (Linux 6.1), not in every libc crate's list.
const MADV_COLLAPSE: libc::c_int = 25;

/// What [`huge_code`] did with the executable's code mapping.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum HugeCode {
    /// The code's range, extended to whole 2 MiB pages, and how much of it the kernel maps
    /// in huge pages now (`FilePmdMapped`; it may collapse the rest later).
    Mapped { start: usize, len: usize, huge: usize },
    /// Nothing was changed, and why.
    Unchanged(&'static str),
}

impl fmt::Display for HugeCode {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            HugeCode::Mapped { start, len, huge } => {
                write!(f, "code {start:#x}+{} KiB, {} KiB of it in 2 MiB pages", len >> 10, huge >> 10)
            }
            HugeCode::Unchanged(why) => write!(f, "code in 4 KiB pages: {why}"),
        }
    }
}

/// One line of `/proc/self/maps`.
#[derive(Debug, Clone, PartialEq, Eq)]
pub(crate) struct Mapping {
    pub start: usize,
    pub end: usize,
    pub perms: String,
    pub offset: usize,
    pub path: String,
}

pub(crate) fn parse_maps(text: &str) -> Vec<Mapping> {
    text.lines()
        .filter_map(|line| {
            let mut f = line.split_whitespace();
            let (range, perms, offset) = (f.next()?, f.next()?, f.next()?);
            let (_dev, _inode) = (f.next()?, f.next()?);
            let path = f.collect::<Vec<_>>().join(" ");
            let (a, b) = range.split_once('-')?;
            Some(Mapping {
                start: usize::from_str_radix(a, 16).ok()?,
                end: usize::from_str_radix(b, 16).ok()?,
                perms: perms.to_string(),
                offset: usize::from_str_radix(offset, 16).ok()?,
                path,
            })
        })
        .collect()
}

/// The range to ask huge pages for: the executable's code mapping `code` (2 MiB aligned in
/// memory and in the file), extended to the next 2 MiB boundary when the file reaches that
/// far (`file_len`) and no other mapping starts before it; else cut down to whole 2 MiB
/// pages. An error says why not when not even one whole page fits, or the code is not
/// aligned.
pub(crate) fn plan(code: &Mapping, next_start: Option<usize>, file_len: usize) -> Result<(usize, usize), &'static str> {
    if !code.start.is_multiple_of(HUGE) || !code.offset.is_multiple_of(HUGE) {
        return Err("the binary's code is not aligned to 2 MiB (linked without .cargo/config.toml's flags)");
    }
    let up = code.end.next_multiple_of(HUGE);
    let fits_file = code.offset + (up - code.start) <= file_len;
    let fits_space = next_start.is_none_or(|n| n >= up);
    let end = if fits_file && fits_space { up } else { code.end - code.end % HUGE };
    if end <= code.start {
        return Err("the code is smaller than one 2 MiB page");
    }
    Ok((code.start, end))
}

/// Map this process's code in 2 MiB pages where the kernel allows it (see the module docs).
/// Call it once, early; it never fails the process.
pub fn huge_code() -> HugeCode {
    let Ok(exe) = std::fs::read_link("/proc/self/exe") else { return HugeCode::Unchanged("no /proc/self/exe") };
    let Ok(maps) = std::fs::read_to_string("/proc/self/maps") else { return HugeCode::Unchanged("no /proc/self/maps") };
    let maps = parse_maps(&maps);
    let exe = exe.to_string_lossy();
    let Some(i) = maps.iter().position(|m| m.perms == "r-xp" && m.path == exe) else {
        return HugeCode::Unchanged("no code mapping of the executable (replaced on disk?)");
    };
    let code = &maps[i];
    let next = maps.get(i + 1).map(|m| m.start);
    let file_len = std::fs::metadata(&*exe).map_or(0, |m| m.len() as usize);
    let (start, end) = match plan(code, next, file_len) {
        Ok(r) => r,
        Err(why) => return HugeCode::Unchanged(why),
    };
    let addr = start as *mut libc::c_void;
    if end > code.end {
        // SAFETY: grows the executable's own read-only code mapping in place (no MREMAP_MAYMOVE:
        // the code does not move) over bytes of the same file; `plan` checked that the file
        // reaches the new end and that nothing is mapped there. On failure nothing changes.
        let r = unsafe { libc::mremap(addr, code.end - start, end - start, 0) };
        if r == libc::MAP_FAILED {
            // keep the whole pages the mapping holds as it is
            let whole = code.end - code.end % HUGE;
            if whole <= start {
                return HugeCode::Unchanged("the code mapping could not be extended to a whole 2 MiB page");
            }
            return advise(start, whole);
        }
    }
    advise(start, end)
}

fn advise(start: usize, end: usize) -> HugeCode {
    let addr = start as *mut libc::c_void;
    // SAFETY: advice on this process's own code mapping, which stays mapped and unchanged in
    // content; a kernel that does not know the advice returns EINVAL and does nothing.
    if unsafe { libc::madvise(addr, end - start, libc::MADV_HUGEPAGE) } != 0 {
        return HugeCode::Unchanged("the kernel has no transparent huge pages for this mapping (MADV_HUGEPAGE)");
    }
    // SAFETY: as above; MADV_COLLAPSE only changes how the same bytes are mapped.
    let collapse = || unsafe { libc::madvise(addr, end - start, MADV_COLLAPSE) };
    if collapse() != 0 && write_back_exe() {
        // a binary just built or copied is dirty in the page cache, which the kernel does not
        // collapse: written back once (the first process of the binary pays), then again
        collapse();
    }
    HugeCode::Mapped { start, len: end - start, huge: pmd_mapped(start).unwrap_or(0) }
}

/// Write the executable's dirty pages back to its file; whether that worked.
fn write_back_exe() -> bool {
    use std::os::fd::AsRawFd;
    let Ok(f) = std::fs::File::open("/proc/self/exe") else { return false };
    // SAFETY: fdatasync on a descriptor this function owns, open for the whole call.
    unsafe { libc::fdatasync(f.as_raw_fd()) == 0 }
}

/// `FilePmdMapped` of the mapping that starts at `start`, in bytes (`/proc/self/smaps`).
pub fn pmd_mapped(start: usize) -> Option<usize> {
    let smaps = std::fs::read_to_string("/proc/self/smaps").ok()?;
    let head = format!("{start:x}-");
    let mut inside = false;
    for line in smaps.lines() {
        let first = line.split_whitespace().next().unwrap_or("");
        let header =
            first.split_once('-').is_some_and(|(a, b)| usize::from_str_radix(a, 16).is_ok() && usize::from_str_radix(b, 16).is_ok());
        if header {
            inside = line.starts_with(&head);
        } else if inside {
            if let Some(v) = line.strip_prefix("FilePmdMapped:") {
                return v.trim().trim_end_matches("kB").trim().parse::<usize>().ok().map(|k| k << 10);
            }
        }
    }
    None
}

#[cfg(test)]
mod tests {
    use super::*;

    fn code(start: usize, end: usize, offset: usize) -> Mapping {
        Mapping { start, end, perms: "r-xp".into(), offset, path: "/bin/x".into() }
    }

    #[test]
    fn maps_lines_are_read_with_paths_that_hold_spaces() {
        let text = "55ee7f000000-55ee7f2d3000 r-xp 00200000 fe:00 10166280                   /tmp/a b/place-agent\n\
                    7ffd1000-7ffd2000 rw-p 00000000 00:00 0 \n";
        let m = parse_maps(text);
        assert_eq!(m.len(), 2);
        assert_eq!(
            m[0],
            Mapping {
                start: 0x55ee7f000000,
                end: 0x55ee7f2d3000,
                perms: "r-xp".into(),
                offset: 0x200000,
                path: "/tmp/a b/place-agent".into()
            }
        );
        assert_eq!(m[1].path, "");
    }

    #[test]
    fn the_range_grows_to_the_next_boundary_when_file_and_space_allow() {
        let c = code(0x4000_0000 + HUGE, 0x4000_0000 + HUGE + 0x2d3000, HUGE);
        let (s, e) = plan(&c, Some(0x4000_0000 + 3 * HUGE), 0x700000).unwrap();
        assert_eq!((s, e), (c.start, c.start + 2 * HUGE));
        // the next mapping starts before the boundary: whole pages only
        assert_eq!(plan(&c, Some(c.end + 0x1000), 0x700000).unwrap(), (c.start, c.start + HUGE));
        // the file ends before it (the extension would fault): whole pages only
        assert_eq!(plan(&c, None, HUGE + 0x2d3000).unwrap(), (c.start, c.start + HUGE));
    }

    #[test]
    fn misaligned_or_small_code_is_left_alone() {
        assert!(plan(&code(0x5647f178c000, 0x5647f1a60000, 0x104000), None, 1 << 30).is_err());
        // under one page, and no room to grow
        let c = code(0x4000_0000, 0x4000_0000 + 0x1000, 0);
        assert!(plan(&c, Some(c.end), 1 << 30).is_err());
    }
}
