//! Exit codes by type, the same for every binary of the workspace: 2 when the error is the
//! user's input (a bad option, scenario, tiling or name; nothing was run or written), 1 for
//! any other failure. An error is bad input when it, or any error it was caused by, is a
//! [`BadInput`] or one of the input errors of this crate: [`crate::ScenarioError`],
//! [`crate::grid::TilingError`], [`crate::hosts::HostsError`], and a run name in use
//! (`ipc::IpcError::RunInUse`). What clap refuses on the command line it exits 2 for itself.
//!
//! ```
//! use msgs::exit::{exit_code, BadInput, BAD_INPUT, FAILURE};
//! let e: Box<dyn std::error::Error> = Box::new(BadInput::new("--runs 0: must be at least 1"));
//! assert_eq!(exit_code(e.as_ref()), BAD_INPUT);
//! let e: Box<dyn std::error::Error> = "the disk is full".into();
//! assert_eq!(exit_code(e.as_ref()), FAILURE);
//! ```

use std::error::Error;
use std::fmt;

/// The exit code of bad input.
pub const BAD_INPUT: u8 = 2;

/// The exit code of any other failure.
pub const FAILURE: u8 = 1;

/// An error that is the user's input: exit code [`BAD_INPUT`]. It reads as the error it
/// wraps, in one line: a bad input's message says what was wrong and where, so its causes
/// are not listed after it again.
pub struct BadInput(Box<dyn Error + Send + Sync + 'static>);

impl BadInput {
    /// `e` (an error, or a message) as bad input.
    pub fn new(e: impl Into<Box<dyn Error + Send + Sync + 'static>>) -> BadInput {
        BadInput(e.into())
    }

    /// The error it wraps.
    pub fn get_ref(&self) -> &(dyn Error + Send + Sync + 'static) {
        self.0.as_ref()
    }
}

impl fmt::Display for BadInput {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        fmt::Display::fmt(&self.0, f)
    }
}

impl fmt::Debug for BadInput {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        fmt::Debug::fmt(&self.0, f)
    }
}

impl Error for BadInput {}

/// Whether `e` itself (not its causes) is bad input.
fn is_bad_input(e: &(dyn Error + 'static)) -> bool {
    e.is::<BadInput>()
        || e.is::<crate::ScenarioError>()
        || e.is::<crate::grid::TilingError>()
        || e.is::<crate::hosts::HostsError>()
        || run_in_use(e)
}

#[cfg(feature = "ipc")]
fn run_in_use(e: &(dyn Error + 'static)) -> bool {
    matches!(e.downcast_ref::<crate::ipc::IpcError>(), Some(crate::ipc::IpcError::RunInUse { .. }))
}

#[cfg(not(feature = "ipc"))]
fn run_in_use(_: &(dyn Error + 'static)) -> bool {
    false
}

/// The exit code of a command that failed with `e` (an `anyhow::Error` gives it with
/// `e.as_ref()`): [`BAD_INPUT`] if `e` or any of its causes is bad input, else [`FAILURE`].
pub fn exit_code(e: &(dyn Error + 'static)) -> u8 {
    let mut cause = Some(e);
    while let Some(c) = cause {
        if is_bad_input(c) {
            return BAD_INPUT;
        }
        cause = c.source();
    }
    FAILURE
}

#[cfg(test)]
mod tests {
    use super::*;

    /// An error with a cause, as a context adds one.
    #[derive(Debug)]
    struct Because(&'static str, Box<dyn Error + Send + Sync>);

    impl fmt::Display for Because {
        fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
            f.write_str(self.0)
        }
    }

    impl Error for Because {
        fn source(&self) -> Option<&(dyn Error + 'static)> {
            Some(self.1.as_ref())
        }
    }

    #[test]
    fn bad_input_exits_2_wherever_it_is_in_the_chain_and_anything_else_1() {
        let scenario = crate::ScenarioError::Unknown("paper-77".into());
        assert_eq!(exit_code(&scenario), BAD_INPUT);
        assert_eq!(exit_code(&Because("loading", Box::new(scenario.clone()))), BAD_INPUT);
        let deep = Because("a run", Box::new(Because("its folder", Box::new(BadInput::new("not empty")))));
        assert_eq!(exit_code(&deep), BAD_INPUT);
        assert_eq!(exit_code(&crate::hosts::HostsError::Range { hosts: 0 }), BAD_INPUT);
        let io = std::io::Error::other("disk full");
        assert_eq!(exit_code(&io), FAILURE);
        assert_eq!(exit_code(&Because("writing", Box::new(io))), FAILURE);
    }

    #[test]
    fn bad_input_reads_as_what_it_wraps_in_one_line() {
        let inner = Because("outer", "inner".into());
        let e = BadInput::new(inner);
        assert_eq!(e.to_string(), "outer");
        assert!(e.source().is_none(), "its causes are in its message");
        assert!(e.get_ref().is::<Because>());
        assert_eq!(format!("{:?}", BadInput::new("x")), "\"x\"");
    }

    #[cfg(feature = "ipc")]
    #[test]
    fn a_run_name_in_use_is_bad_input_and_other_ipc_errors_are_not() {
        assert_eq!(exit_code(&crate::ipc::IpcError::RunInUse { run: "r1".into() }), BAD_INPUT);
        let other = crate::ipc::IpcError::NoOrchestrator { run: "r1".into(), name: "x".into(), waited: std::time::Duration::ZERO };
        assert_eq!(exit_code(&other), FAILURE);
    }
}
