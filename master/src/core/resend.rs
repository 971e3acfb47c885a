//! Decisions lost on their way to a robot whose session survived, sent again.
//!
//! Zenoh delivers in order or not at all: a decision is lost when a link is cut
//! and comes back within the session's lease, or when a congested link drops it.
//! An agent takes a master's decisions in order ([`InOrder`]): it holds those that
//! come after a gap, and a master's beat, published after the decisions it counts,
//! tells it of a lost one with nothing after it. Either way its heartbeat says it
//! is `lacking`, and its robot holds. The master then sends again, sealed as they
//! were, the first [`RESEND_AT_ONCE`] of its decisions after the last one the
//! agent took — at most once per beat period for a robot, and each decision at
//! most once per beat period for all of them: every agent hears them, and those
//! that have them know them as duplicates.
//!
//! A gap older than the [`RESEND_KEPT`](super::RESEND_KEPT) decisions kept is not
//! filled: the robot holds until it is lost (its heartbeats stop) and an agent
//! restarts, or until a master restarts.
//!
//! [`InOrder`]: manyhands_shared::protocol::InOrder

use std::time::Instant;

use super::{Core, Effect, RESEND_AT_ONCE};

impl Core {
    /// Sends again, for `robot`, the decisions of this master after `taken`, the
    /// last one its heartbeat (arrived at `at`) says it took.
    pub(crate) fn resend(&mut self, robot: &str, taken: u64, at: Instant) {
        let period = self.settings.deadlines.beat_period();
        let recently =
            |t: Option<Instant>| t.is_some_and(|t| at.saturating_duration_since(t) < period);
        let Some(r) = self.registry.robots.get_mut(robot) else {
            return;
        };
        if recently(r.resent_at) {
            return;
        }
        let mut missing = Vec::new();
        let mut first = None;
        for (d, sent_at) in self.recent.iter_mut().filter(|(d, _)| d.seq > taken) {
            first.get_or_insert(d.seq);
            if missing.len() == RESEND_AT_ONCE {
                break;
            }
            if !recently(*sent_at) {
                *sent_at = Some(at);
                missing.push(d.clone());
            }
        }
        let run = self.settings.fleet.as_str();
        let Some(first) = first else {
            return;
        };
        // The first one it lacks: the next after `taken`, or this master's first
        // if it took none of them.
        if first > (taken + 1).max(self.first_seq) {
            tracing::warn!(
                run,
                robot,
                taken,
                kept_from = first,
                "a robot lacks decisions older than those kept to send again"
            );
        }
        if missing.is_empty() {
            return;
        }
        r.resent_at = Some(at);
        r.resent += missing.len() as u64;
        tracing::warn!(
            run,
            robot,
            taken,
            from = missing[0].seq,
            n = missing.len(),
            "a robot lacks decisions: sending them again"
        );
        self.effects.extend(missing.into_iter().map(Effect::Resend));
    }
}
