//! A robot agent: one process per robot, running its part of the fleet program
//! against the robot's basic nodes (iceoryx2), every state authorized by the master
//! (zenoh).
//!
//! [`behavior`] executes a state's steps (pure logic); [`control`] is the loop around
//! it; [`bus`] the zenoh side; [`script`] a master-less scripted controller for tests.

pub mod behavior;
pub mod bus;
pub mod cli;
pub mod control;
pub mod script;
