//! The fleet protocol between the master and the agents, by direction, with one codec;
//! [`in_order`]: which of a master's decisions an agent takes, in which order.

pub mod agent_to_master;
pub mod codec;
pub mod in_order;
pub mod master_to_agent;

pub use agent_to_master::{
    Heartbeat, RefusedCounts, Report, ReportKind, WITNESS_KEPT, Witness, keep_witness,
};
pub use codec::{Kind, Message, PROTOCOL_VERSION, WireError, decode, encode};
pub use in_order::{Heard, InOrder};
pub use master_to_agent::{
    Authorization, Decision, DecisionKind, MasterBeat, Seal, StepBaseline, seal, sealed_by,
    unjournalled,
};
