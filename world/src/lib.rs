//! The simulated world: a headless rapier3d simulation of the paper's small robots
//! (Pioneer 3 bases with the lift and the parallel gripper, Table 2) and objects (a
//! briefcase, a weighing scale, a folding chair; Fig. 12), whose robots' sensors and
//! motors are served as basic nodes over iceoryx2.
//!
//! Owns the physics, the scenes, the grasp model, the success predicates, the world
//! process's clock (lockstep or real time) and its recording (MCAP, plots). Knows
//! nothing of programs, masters or zenoh: a robot is only its basic nodes.

pub mod cli;
pub mod grasp;
pub mod liveness;
pub mod objects;
pub mod physics;
pub mod plot;
pub mod record;
pub mod robot;
pub mod runner;
pub mod scene;
pub mod sim;
pub mod success;

pub use scene::{Scene, SceneError};
pub use sim::World;
