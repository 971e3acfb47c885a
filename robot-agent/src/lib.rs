//! A robot agent: one process per robot, running its part of the fleet program
//! against the robot's basic nodes, every state authorized by the master.

pub mod behavior;
