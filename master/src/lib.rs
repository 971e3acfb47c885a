//! The fleet's master: one per fleet. Executes the coordination net and authorizes
//! every state transition, keeps the journal, watches the robots' health.

pub mod coordinator;
