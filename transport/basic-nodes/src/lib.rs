//! A robot's basic nodes — its sensors and motor controllers (the paper's Fig. 9) —
//! over iceoryx2 shared memory.
//!
//! [`payload`] is the contract: one `#[repr(C)]` type per node, gathered in two
//! frames. [`RobotNodes`] is the robot's side (the simulated world opens it; a real
//! robot's driver would too) and [`ControllerNodes`] the controller's side (the robot
//! agent). Each tick the robot publishes one [`payload::SensorFrame`] (every sensor's
//! reading) and notifies `tick`; the controller answers with one
//! [`payload::CommandFrame`] (every motor command and its answer) and notifies
//! `answer`: one sample and one wake-up each way. Service names come from
//! `manyhands_shared::keys`; every run has its own iceoryx2 prefix ([`config`]).
//! [`clock`] is the world's clock: its tick and robot time, and breakpoints that
//! pause it at a robot time ([`clock::WorldClock`], the client a supervisor opens).
//!
//! Layout:
//!
//! | module | owns |
//! |---|---|
//! | [`payload`] | the `#[repr(C)]` payload of every sensor and motor node, and the two frames that carry them |
//! | `world_side` | [`RobotNodes`]: the robot's side — publish sensor frames, take command frames |
//! | `robot_side` | [`ControllerNodes`]: the controller's side — read sensor frames, answer with command frames |
//! | [`services`] | opening a robot's frame and event services with one set of QoS settings |
//! | [`wake`] | waking a control loop from another thread (ports are not `Send`) |
//! | [`clock`] | the world's clock and its breakpoints |
//! | [`config`] | a run's iceoryx2 configuration (its prefix), and cleaning up after one |
//! | [`error`] | [`PortError`], the ports' errors |

pub mod clock;
pub mod config;
pub mod error;
pub mod payload;
mod robot_side;
pub mod services;
pub mod wake;
mod world_side;

pub use error::PortError;
pub use robot_side::ControllerNodes;
pub use world_side::RobotNodes;

/// Re-exported so users of the ports need not depend on iceoryx2 directly.
pub use iceoryx2;
