//! The fleet's master: one per fleet (the paper's master node, Fig. 9). Executes the
//! coordination net and authorizes every state transition over zenoh, keeps a
//! durable journal, notices lost robots, holds the fleet, recovers or reassigns.
//!
//! [`coordinator`] is the net's execution (pure); [`server`] the loop around it;
//! [`recovery`] assembling and fault recovery; [`status`] the status answer.

pub mod bus;
pub mod cli;
pub mod coordinator;
pub mod recovery;
pub mod registry;
pub mod server;
pub mod status;
