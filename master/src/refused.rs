//! Messages the master refused: counted per reason and per key, never echoed one
//! line each (a flood of garbage must not flood the log). One summary line per
//! interval says what was refused since the last one; the counts are in status.

use std::collections::BTreeMap;
use std::time::{Duration, Instant};

use serde::Serialize;

/// Why a message was refused.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Reason {
    /// Bytes that are not a message of the protocol.
    Garbage,
    /// A message longer than its kind may be, or announcing more (refused before
    /// anything of it was allocated).
    Oversized,
    /// A message for another program.
    WrongHash,
    /// From a robot neither in the program nor in its catalog.
    UnknownRobot,
    /// Older than one already taken (a duplicate, reordering, an old incarnation).
    Stale,
    /// About a slot the robot does not serve, or a state it is not in.
    Foreign,
    /// Carrying an incarnation the master never issued to that robot.
    Unissued,
    /// A liveliness token of a session that did not join as the robot.
    ForeignToken,
    /// On a key whose robot differs from the message's.
    WrongKey,
    /// A witnessed decision without a master's seal, or one no earlier master
    /// could have issued.
    Unsealed,
    /// A report whose predecessors never arrived (a link cut drops what was sent
    /// meanwhile): the robot is resynchronised and sends them again, in order.
    Gap,
}

impl Reason {
    /// In words, for the log.
    pub fn words(self) -> &'static str {
        match self {
            Reason::Garbage => "malformed message",
            Reason::Oversized => "oversized message",
            Reason::WrongHash => "message for another program",
            Reason::UnknownRobot => "message from an unknown robot",
            Reason::Stale => "stale message",
            Reason::Foreign => "report about a slot or state not the robot's",
            Reason::Unissued => "incarnation the master never issued",
            Reason::ForeignToken => "liveliness token of a session that did not join",
            Reason::WrongKey => "message on another robot's key",
            Reason::Gap => "report whose predecessors never arrived",
            Reason::Unsealed => "witnessed decision no master of the run issued",
        }
    }
}

/// The counts, as status shows them.
#[derive(Debug, Clone, Default, Serialize)]
pub struct Refused {
    /// Bytes that are not a message of the protocol.
    pub garbage: u64,
    /// Messages longer than their kind may be.
    pub oversized: u64,
    /// Messages for another program.
    pub wrong_hash: u64,
    /// Messages from a robot neither in the program nor in its catalog.
    pub unknown_robot: u64,
    /// Reports older than one already taken.
    pub stale: u64,
    /// Reports about a slot the robot does not serve, or a state it is not in.
    pub foreign: u64,
    /// Messages carrying an incarnation the master never issued.
    pub unissued: u64,
    /// Liveliness tokens of a session that did not join as the robot.
    pub foreign_token: u64,
    /// Messages on another robot's key.
    pub wrong_key: u64,
    /// Reports whose predecessors never arrived.
    pub gap: u64,
    /// Witnessed decisions no master of the run issued.
    pub unsealed: u64,
    /// Per key, per reason: at most [`MAX_KEYS`] keys, the rest counted under
    /// [`OTHER_KEYS`] (a peer that makes up keys cannot grow this table).
    pub by_key: BTreeMap<String, BTreeMap<Reason, u64>>,
}

impl Refused {
    fn field(&mut self, r: Reason) -> &mut u64 {
        match r {
            Reason::Garbage => &mut self.garbage,
            Reason::Oversized => &mut self.oversized,
            Reason::WrongHash => &mut self.wrong_hash,
            Reason::UnknownRobot => &mut self.unknown_robot,
            Reason::Stale => &mut self.stale,
            Reason::Foreign => &mut self.foreign,
            Reason::Unissued => &mut self.unissued,
            Reason::ForeignToken => &mut self.foreign_token,
            Reason::Gap => &mut self.gap,
            Reason::WrongKey => &mut self.wrong_key,
            Reason::Unsealed => &mut self.unsealed,
        }
    }

    /// Every refusal so far.
    pub fn total(&self) -> u64 {
        self.by_key.values().flat_map(|m| m.values()).sum()
    }
}

/// The most keys [`Refused::by_key`] and a summary name one by one.
pub const MAX_KEYS: usize = 256;
/// Where refusals on keys beyond [`MAX_KEYS`] are counted.
pub const OTHER_KEYS: &str = "(other keys)";

/// `key`, or [`OTHER_KEYS`] once `table` names [`MAX_KEYS`] others.
fn bounded<'a, V>(table: &BTreeMap<String, V>, key: &'a str) -> &'a str {
    if table.contains_key(key) || table.len() < MAX_KEYS {
        key
    } else {
        OTHER_KEYS
    }
}

/// The counter and its summary log.
#[derive(Debug, Clone)]
pub struct RefusalLog {
    counts: Refused,
    /// Since the last summary line, per (reason, key).
    recent: BTreeMap<(Reason, String), u64>,
    last_summary: Option<Instant>,
    interval: Duration,
}

impl RefusalLog {
    /// A log summarising every `interval`.
    pub fn new(interval: Duration) -> RefusalLog {
        RefusalLog {
            counts: Refused::default(),
            recent: BTreeMap::new(),
            last_summary: None,
            interval,
        }
    }

    /// Counts one refusal.
    pub fn count(&mut self, key: &str, reason: Reason) {
        *self.counts.field(reason) += 1;
        let key = bounded(&self.counts.by_key, key);
        *self
            .counts
            .by_key
            .entry(key.to_string())
            .or_default()
            .entry(reason)
            .or_default() += 1;
        *self.recent.entry((reason, key.to_string())).or_default() += 1;
    }

    /// The counts.
    pub fn counts(&self) -> &Refused {
        &self.counts
    }

    /// The summary line due at `now`, if any refusal came since the last one and
    /// the interval has passed (the first refusal is summarised at once).
    pub fn summary(&mut self, now: Instant) -> Option<String> {
        if self.recent.is_empty()
            || self
                .last_summary
                .is_some_and(|t| now.saturating_duration_since(t) < self.interval)
        {
            return None;
        }
        self.last_summary = Some(now);
        let total: u64 = self.recent.values().sum();
        let parts: Vec<String> = std::mem::take(&mut self.recent)
            .into_iter()
            .map(|((reason, key), n)| format!("{} ×{n} on {key}", reason.words()))
            .collect();
        Some(format!("refused {total} message(s): {}", parts.join("; ")))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_flood_is_one_line_per_interval() {
        let t0 = Instant::now();
        let mut log = RefusalLog::new(Duration::from_secs(5));
        for _ in 0..100_000 {
            log.count("mh/f/report/lift-1", Reason::Garbage);
        }
        let line = log.summary(t0).expect("a summary");
        assert!(
            line.contains("malformed message ×100000 on mh/f/report/lift-1"),
            "{line}"
        );
        log.count("mh/f/report/lift-1", Reason::Garbage);
        assert_eq!(log.summary(t0 + Duration::from_secs(1)), None);
        assert!(log.summary(t0 + Duration::from_secs(5)).is_some());
        assert_eq!(
            log.summary(t0 + Duration::from_secs(11)),
            None,
            "nothing new"
        );
        assert_eq!(log.counts().garbage, 100_001);
        assert_eq!(log.counts().total(), 100_001);
    }

    #[test]
    fn made_up_keys_cannot_grow_the_table() {
        let mut log = RefusalLog::new(Duration::from_secs(5));
        for i in 0..10_000 {
            log.count(&format!("mh/f/report/robot-{i}"), Reason::Oversized);
        }
        let line = log.summary(Instant::now()).expect("a summary");
        assert!(line.contains("(other keys)"), "{line}");
        let c = log.counts();
        assert_eq!(c.oversized, 10_000);
        assert_eq!(c.by_key.len(), MAX_KEYS + 1);
        assert_eq!(
            c.by_key[OTHER_KEYS][&Reason::Oversized],
            10_000 - MAX_KEYS as u64
        );
        assert_eq!(c.total(), 10_000);
    }
}
