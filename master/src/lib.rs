//! The fleet's master: one per fleet (the paper's master node, Fig. 9). Executes the
//! coordination net and authorizes every state transition over zenoh, keeps a
//! durable journal, notices lost robots, holds the fleet, recovers or reassigns.
//!
//! Layout, from the pure core outwards (each module uses only those above it):
//! - [`coordinator`]: the net's execution — which states may start, what a
//!   completion changes;
//! - [`recovery`]: recovering from any number of lost robots, as a state machine;
//! - [`registry`]: what the master knows of each robot (incarnations issued,
//!   tokens, heartbeats);
//! - [`refused`]: messages refused, counted per reason and key;
//! - [`core`]: the master's logic, pure — inputs and the time in, effects
//!   (journal, sync, publish) out; restarting from a journal;
//! - [`status`]: the status answer, in words;
//! - [`config`]: how a master runs;
//! - [`decision_key`]: the run's key sealing decisions, beside the journal;
//! - [`journal_thread`]: the journal written and synced on a thread of its own;
//! - [`bus`]: the zenoh subscriptions feeding the loop;
//! - [`server`]: the process around the core — bus, journal file, clock;
//! - [`cli`]: the `master` command line.

pub mod bus;
pub mod cli;
pub mod config;
pub mod coordinator;
pub mod core;
pub mod decision_key;
pub mod journal_thread;
pub mod recovery;
pub mod refused;
pub mod registry;
pub mod server;
pub mod status;
