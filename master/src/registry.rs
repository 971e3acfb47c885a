//! What the master knows of each robot: the incarnations it issued, the liveliness
//! tokens of the session that joined, heartbeats, reports.

use std::collections::BTreeMap;
use std::time::{Duration, Instant};

/// Tokens of sessions that have not joined kept per robot, at most: a robot's own
/// certificate could declare any number (a red-team pass declared 1,000).
pub const MAX_UNJOINED_TOKENS: usize = 8;
/// Incarnations remembered per robot (to tell an old one's message from a made-up
/// one), at most.
pub const MAX_ISSUED_KEPT: usize = 64;

/// One robot as the master sees it.
#[derive(Debug, Clone, Default)]
pub struct RobotInfo {
    /// Catalog type (from its liveliness token or its `Joined` report).
    pub robot_type: String,
    /// Sessions (zenoh ids) whose liveliness token for this robot is up.
    pub tokens: Vec<String>,
    /// The incarnation the master last issued it (0: never admitted).
    pub incarnation: u64,
    /// The zenoh session that incarnation joined from.
    pub session: String,
    /// Every incarnation ever issued to it, oldest first.
    pub issued: Vec<u64>,
    /// Latest report sequence of the current incarnation.
    pub report_seq: u64,
    /// When its last heartbeat (of the current incarnation) arrived.
    pub last_heartbeat: Option<Instant>,
    /// When its last report arrived.
    pub last_report: Option<Instant>,
    /// Slot it said it serves (None: standing by).
    pub joined_slot: Option<u16>,
    /// Whether its agent says it is holding.
    pub holding: bool,
    /// Latest decision it has taken (its heartbeats say).
    pub decision_seq: u64,
    /// Decisions sent again because its heartbeats said it lacked them.
    pub resent: u64,
    /// When decisions were last sent again for it.
    pub resent_at: Option<Instant>,
    /// What its agent says it has refused (from its heartbeats).
    pub refused: manyhands_shared::protocol::RefusedCounts,
    /// Whether its agent has witnessed to this master (a heartbeat carrying the
    /// authorizations it took from earlier masters, for this master's epoch).
    pub witnessed: bool,
}

impl RobotInfo {
    /// Whether the current incarnation's liveliness token is up.
    pub fn token_up(&self) -> bool {
        !self.session.is_empty() && self.tokens.contains(&self.session)
    }

    /// Whether it is admitted, its token up, and a heartbeat of it fresh at `now`.
    pub fn present(&self, now: Instant, deadline: Duration) -> bool {
        self.incarnation != 0
            && self.token_up()
            && self
                .last_heartbeat
                .is_some_and(|t| now.saturating_duration_since(t) < deadline)
    }
}

/// Every robot seen.
#[derive(Debug, Clone, Default)]
pub struct Registry {
    /// By id.
    pub robots: BTreeMap<String, RobotInfo>,
}

impl Registry {
    /// The robot, created on first sight.
    pub fn entry(&mut self, id: &str) -> &mut RobotInfo {
        self.robots.entry(id.to_string()).or_default()
    }

    /// The robot, if seen.
    pub fn get(&self, id: &str) -> Option<&RobotInfo> {
        self.robots.get(id)
    }

    /// Records that `robot` was issued `incarnation`, joining from `session`.
    pub fn admit(&mut self, robot: &str, robot_type: &str, session: &str, incarnation: u64) {
        let r = self.entry(robot);
        r.robot_type = robot_type.to_string();
        r.incarnation = incarnation;
        r.session = session.to_string();
        if !r.issued.contains(&incarnation) {
            if r.issued.len() == MAX_ISSUED_KEPT {
                r.issued.remove(0);
            }
            r.issued.push(incarnation);
        }
        r.report_seq = 0;
        r.last_heartbeat = None;
    }

    /// The incarnation issued to `robot` for `session`, if one was.
    pub fn issued_for(&self, robot: &str, session: &str) -> Option<u64> {
        self.get(robot)
            .filter(|r| r.session == session && r.incarnation != 0)
            .map(|r| r.incarnation)
    }
}
