//! Decisions lost on their way to a robot whose session survived, sent again.
//!
//! Zenoh delivers in order or not at all: a decision is lost when a link is cut
//! and comes back within the session's lease, or when a congested link drops it.
//! An agent takes a master's decisions in order ([`InOrder`]) and holds those
//! that come after a gap, so its heartbeat's `decision_seq` stays at the last one
//! before the gap. A heartbeat that shows a robot still lacking decisions that
//! were out when its previous heartbeat came, with nothing taken since, has lost
//! them: the master sends them again, the first [`RESEND_AT_ONCE`] after the last
//! one taken, sealed as they were. Every agent hears them; those that have them
//! know them as duplicates.
//!
//! [`InOrder`]: manyhands_shared::protocol::InOrder

use super::{Core, Effect, RESEND_AT_ONCE};

impl Core {
    /// Sends again to `robot` the decisions of this master after `taken`, the last
    /// one its heartbeat says it took.
    pub(crate) fn resend(&mut self, robot: &str, taken: u64) {
        let missing: Vec<_> = self
            .recent
            .iter()
            .filter(|d| d.seq > taken)
            .take(RESEND_AT_ONCE)
            .cloned()
            .collect();
        let Some(first) = missing.first() else {
            return;
        };
        let run = self.settings.fleet.as_str();
        if first.seq > taken + 1 && taken + 1 >= self.first_seq {
            // Older than the decisions kept: the agent holds what came after, and
            // no decision will close its gap; only its loss and recovery will.
            tracing::warn!(
                run,
                robot,
                taken,
                kept_from = first.seq,
                "a robot lacks decisions older than those kept to send again"
            );
        }
        tracing::warn!(
            run,
            robot,
            taken,
            from = first.seq,
            n = missing.len(),
            "a robot lacks decisions that were out a heartbeat ago: sending them again"
        );
        if let Some(r) = self.registry.robots.get_mut(robot) {
            r.resent += missing.len() as u64;
        }
        self.effects.extend(missing.into_iter().map(Effect::Resend));
    }
}
