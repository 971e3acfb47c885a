//! The teacher: from one glove demonstration to a fleet program.
//!
//! Owns importing and storing teaching data ([`demo`]), synthesising the paper's
//! demonstrations ([`synth`]). Transport-free: publishing a program over zenoh is
//! the one place it touches the network.

pub mod demo;
pub mod synth;
