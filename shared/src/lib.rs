//! Transport-free types shared by every part of manyhands.
//!
//! This crate owns the vocabulary: hands, units, the teaching-data model, the robot
//! catalog, the task's classification, the compiled fleet program and its codec, the
//! fleet protocol's messages, the journal's records and every key and service name —
//! and how every binary ends when its output is closed ([`broken_pipe`]).
//! It does not own any transport, runtime, physics or file format beyond TOML/JSON
//! parsing of its own types: zenoh, iceoryx2, rapier3d and tokio never appear here.
//!
//! Layout:
//!
//! | module | owns |
//! |---|---|
//! | [`hand`], [`math`] | the two hands; the vector and quaternion algebra of the teaching data |
//! | [`teaching`] | the teaching-data model: glove samples, video frames, states and answers |
//! | [`paper`] | the paper's four evaluation tasks, by name |
//! | [`catalog`] | the robot catalog: types, counts, what their tools can do |
//! | [`task`] | a classified task's vocabulary: styles, bimanual classes, grasps, roles, units |
//! | [`program`] | the fleet program IR: state machines, synchronisation, the coordination net, its verification, PNML, its hash |
//! | [`codec`] | the one binary codec (bincode 2), used by the program and the protocol |
//! | [`protocol`] | the fleet protocol by direction (`master_to_agent`, `agent_to_master`), one encode/decode, the order agents take decisions in (`in_order`) |
//! | [`journal`] | the master's journal records and their file (length-prefixed, checksummed) |
//! | [`keys`] | every zenoh key and iceoryx2 service name |
//! | [`runtime`] | typed runtime settings: loss policy, clock mode, signals, fault targets, deadlines and their defaults |
//! | [`clock`] | the one clock trait (system and mock) |
//! | [`fsutil`] | writing files atomically |
//! | [`broken_pipe`] | ending quietly when standard output is closed |

pub mod broken_pipe;
pub mod catalog;
pub mod clock;
pub mod codec;
pub mod fsutil;
pub mod hand;
pub mod journal;
pub mod keys;
pub mod math;
pub mod paper;
pub mod program;
pub mod protocol;
pub mod runtime;
pub mod task;
pub mod teaching;

pub use catalog::{Catalog, CatalogError, RobotType};
pub use hand::Hand;
pub use math::{Quat, Vec3};
pub use paper::PaperTask;
