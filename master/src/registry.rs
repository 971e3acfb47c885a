//! What the master knows of each robot: its token, heartbeats, reports, health.

use std::collections::BTreeMap;
use std::time::Instant;

use serde::Serialize;

/// One robot as the master sees it.
#[derive(Debug, Clone)]
pub struct RobotInfo {
    /// Catalog type (from its liveliness token).
    pub robot_type: String,
    /// Whether its liveliness token is up.
    pub token: bool,
    /// Its agent's incarnation (from reports).
    pub incarnation: u64,
    /// Latest report sequence of that incarnation.
    pub report_seq: u64,
    /// Last heartbeat.
    pub last_heartbeat: Option<Instant>,
    /// Last report.
    pub last_report: Option<Instant>,
    /// Whether it has joined with the program (a `Joined` report).
    pub joined: bool,
    /// Slot it said it serves (None: standing by).
    pub joined_slot: Option<u16>,
    /// Whether its agent says it is holding.
    pub holding: bool,
    /// Latest decision it has seen.
    pub decision_seq: u64,
    /// Whether the master counts it as lost.
    pub lost: bool,
    /// What its agent says it has refused (from its heartbeats).
    pub refused: manyhands_shared::protocol::RefusedCounts,
}

impl RobotInfo {
    fn new(robot_type: &str) -> RobotInfo {
        RobotInfo {
            robot_type: robot_type.to_string(),
            token: false,
            incarnation: 0,
            report_seq: 0,
            last_heartbeat: None,
            last_report: None,
            joined: false,
            joined_slot: None,
            holding: false,
            decision_seq: 0,
            lost: false,
            refused: Default::default(),
        }
    }
}

/// Messages the master refused, by reason.
#[derive(Debug, Clone, Default, Serialize)]
pub struct Refused {
    /// Bytes that are not a message of the protocol.
    pub garbage: u64,
    /// Messages for another program.
    pub wrong_hash: u64,
    /// Messages from a robot neither in the program nor in its catalog.
    pub unknown_robot: u64,
    /// Reports older than one already taken (duplicates, reordering, an old incarnation).
    pub stale: u64,
    /// Reports about a slot the robot does not serve, or a state it is not in.
    pub foreign: u64,
}

/// Every robot seen.
#[derive(Debug, Clone, Default)]
pub struct Registry {
    /// By id.
    pub robots: BTreeMap<String, RobotInfo>,
}

impl Registry {
    /// The robot, created on first sight.
    pub fn entry(&mut self, id: &str, robot_type: &str) -> &mut RobotInfo {
        self.robots
            .entry(id.to_string())
            .or_insert_with(|| RobotInfo::new(robot_type))
    }

    /// The robot, if seen.
    pub fn get(&self, id: &str) -> Option<&RobotInfo> {
        self.robots.get(id)
    }
}
