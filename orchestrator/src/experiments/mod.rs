//! Many runs, then their analysis: the only place besides [`crate::run`] that uses both
//! [`crate::runtime`] and [`crate::analysis`].

pub mod bench;
pub mod compare;
pub mod nav_study;
pub mod sweep;
