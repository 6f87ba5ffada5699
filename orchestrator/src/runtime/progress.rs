//! The terminal's progress bar of a run, in process or multi-process.

/// A progress bar on a terminal, nothing otherwise.
pub fn progress_bar(enabled: bool, steps: u32) -> indicatif::ProgressBar {
    use std::io::IsTerminal;
    if enabled && std::io::stderr().is_terminal() {
        let pb = indicatif::ProgressBar::new(steps as u64);
        pb.set_style(
            indicatif::ProgressStyle::with_template("{elapsed_precise} [{bar:40}] {pos}/{len} steps ({per_sec})")
                .expect("valid template")
                .progress_chars("=> "),
        );
        pb
    } else {
        indicatif::ProgressBar::hidden()
    }
}
