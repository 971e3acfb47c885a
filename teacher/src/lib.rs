//! The teacher: from one glove demonstration to a fleet program.
//!
//! Layout, in the order a demonstration goes through it:
//! - [`demo`]: importing and storing teaching data (glove CSV, frame times, the
//!   teaching MCAP); [`synth`]: the paper's demonstrations, synthesised;
//! - [`states`]: the states file, read and checked against the recording;
//!   [`segment`]: states proposed from the data alone;
//! - [`signal`], [`motion`], [`features`]: force smoothing, a hand's motion from
//!   its IMU, each state's features;
//! - [`classify`], [`cooperation`]: the manipulation style and the bimanual class;
//! - [`allocate`]: rules 1–8, which robots and why;
//! - [`mapping`]: every state as steps of behaviors (templates, a mapping file);
//! - [`compile`]: state machines, synchronisation, the verified and hashed program;
//! - [`pipeline`]: all of the above in one place, for `teacher` and `fleet`;
//! - [`studio`]: the teaching studio, a local HTTP server for the browser (the
//!   crate's one server, behind its own module); [`bench`](mod@bench): `teacher import`
//!   timed in a process of its own;
//! - [`cli`]: the `teacher` command line.

pub mod allocate;
pub mod bench;
pub mod classify;
pub mod cli;
pub mod compile;
pub mod cooperation;
pub mod demo;
pub mod features;
pub mod mapping;
pub mod motion;
pub mod pipeline;
pub mod segment;
pub mod signal;
pub mod states;
pub mod studio;
pub mod synth;
