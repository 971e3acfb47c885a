//! An agent's side of the master's numbering: which decisions it takes, in which
//! order, and which it refuses.
//!
//! A master numbers its decisions one after the other, without gaps; a restarted
//! master (the next epoch) skips ahead once. So an agent that hears decision `n + 2`
//! right after `n` has lost `n + 1` on the way: it holds `n + 2` until `n + 1` comes
//! again — the master sends again what an agent's heartbeat shows it lacks — and
//! takes both in order then. A new master's decisions wait for its beat, which
//! says its first number: one heard before it, or after a gap from it, is held
//! the same way. A decision heard again (sent again for another agent) is a
//! duplicate: taken once, and no refusal; so is one of the current master's from
//! before this agent first heard it (an agent started late). One numbered like a
//! decision taken but different from it is stale.
//!
//! Both the agent's control and the master's model agent (its property tests) go
//! by this one definition.

use std::collections::{BTreeMap, VecDeque};

use super::{Decision, Seal};

/// How far beyond the latest number an agent knows a decision's number may be,
/// per master incarnation it jumps: a restarted master skips `SEQ_GAP_ON_RESUME`
/// (2^20) per master since the journal's last decision, and a master issues far
/// fewer than 2^20 decisions while an agent is cut off.
pub const SEQ_SLACK: u64 = 1 << 21;
/// How many master incarnations a decision may jump at once.
pub const MAX_EPOCH_JUMP: u32 = 16;
/// How many decisions past a gap an agent holds for the missing ones; more are
/// dropped (the master sends them again after the missing ones, while it keeps
/// them).
pub const EARLY_KEPT: usize = 1024;
/// How many decisions taken an agent remembers, to know one heard again; one
/// of the current master numbered below them is past, whatever it is.
pub const TAKEN_KEPT: usize = 256;

/// What became of a decision heard.
// Returned by value and taken apart at once: boxing the decision would cost an
// allocation per decision per robot (a light agent serves hundreds).
#[allow(clippy::large_enum_variant)]
#[derive(Debug, Clone, PartialEq)]
pub enum Heard {
    /// Take it — then those held after a gap that it closes, from
    /// [`InOrder::next_held`].
    Take(Decision),
    /// Held: an earlier one is missing.
    Held,
    /// Taken already (heard again).
    Duplicate,
    /// Of the current master, from before the first of its decisions this agent
    /// took (sent again for another agent): it has no bearing here.
    Past,
    /// Numbered at or below the last taken, and not one taken.
    Stale,
}

/// The decisions an agent has taken and those it holds.
#[derive(Debug, Clone, Default)]
pub struct InOrder {
    /// The last decision taken (0: none yet).
    seq: u64,
    /// The newest master incarnation taken from (0: none yet).
    epoch: u32,
    /// The first decision taken from that master, or the first past a gap it
    /// skipped (not admitted): decisions before it were not this agent's.
    epoch_first: u64,
    /// The newest master a beat was heard from, and its first decision number.
    beat_first: Option<(u32, u64)>,
    /// The latest decision number a beat of the current master (or a newer one)
    /// announced.
    announced: u64,
    /// Decisions that came after a gap (or from a new master whose first number
    /// is not known yet).
    early: BTreeMap<u64, Decision>,
    /// The numbers and seals of the latest decisions taken.
    taken: VecDeque<(u64, Seal)>,
}

impl InOrder {
    /// The last decision taken (0: none yet).
    pub fn seq(&self) -> u64 {
        self.seq
    }

    /// The newest master incarnation taken from (0: none yet).
    pub fn epoch(&self) -> u32 {
        self.epoch
    }

    /// How many decisions are held after a gap.
    pub fn held(&self) -> usize {
        self.early.len()
    }

    /// Decision `seq`, if it is held after a gap.
    pub fn held_decision(&self, seq: u64) -> Option<&Decision> {
        self.early.get(&seq)
    }

    /// Whether decisions are known to be missing: some are held after a gap, or
    /// a beat announced one not taken. A master publishes a decision before the
    /// beat that counts it, on the same link, so a beat ahead of the decisions
    /// taken means one was lost on its way.
    pub fn lacking(&self) -> bool {
        !self.early.is_empty() || self.announced > self.seq
    }

    /// Whether a decision numbered `seq` by master incarnation `epoch` is one a
    /// master could have issued, given the decisions taken and the latest number a
    /// master's beat announced (`beat_seq`).
    pub fn plausible(&self, epoch: u32, seq: u64, beat_seq: u64) -> bool {
        let jump = epoch.saturating_sub(self.epoch);
        if self.epoch != 0 && jump > MAX_EPOCH_JUMP {
            return false;
        }
        let known = self.seq.max(beat_seq);
        seq <= known.saturating_add(SEQ_SLACK * (1 + u64::from(jump)))
    }

    /// Whether `d` is numbered past the last decision taken (or none was taken):
    /// a new one, to check for plausibility before [`InOrder::hear`] takes it.
    pub fn is_new(&self, d: &Decision) -> bool {
        self.seq == 0 || d.seq > self.seq
    }

    /// Hears decision `d` (of the right program, and plausible if new). An agent
    /// not admitted yet (`admitted` false) takes a decision past a gap at once:
    /// the master hears nothing from it but its `Joined`, so it could not send
    /// the missing ones again, and until its admission it acts on nothing but
    /// the admission.
    pub fn hear(&mut self, d: Decision, admitted: bool) -> Heard {
        if !self.is_new(&d) {
            let oldest_kept = match self.taken.front() {
                Some(&(seq, _)) if self.taken.len() == TAKEN_KEPT => seq,
                _ => 0,
            };
            return if self.taken.contains(&(d.seq, d.seal)) {
                Heard::Duplicate
            } else if d.epoch == self.epoch && (d.seq < self.epoch_first || d.seq < oldest_kept) {
                Heard::Past
            } else {
                Heard::Stale
            };
        }
        if admitted && self.seq != 0 && self.missing_before(&d) {
            if self.early.len() < EARLY_KEPT || self.early.contains_key(&d.seq) {
                self.early.insert(d.seq, d);
            }
            return Heard::Held;
        }
        if self.seq != 0 && d.seq > self.seq + 1 {
            // Past a gap, not admitted (or a new master): what was before is not
            // this agent's, sent again or not.
            self.epoch_first = d.seq;
        }
        self.took(&d);
        Heard::Take(d)
    }

    /// A master's beat: master incarnation `epoch`, whose first decision is
    /// numbered `first_seq` and latest `seq`. A new master's decisions wait for
    /// it: the first of them, if held, is taken now (then [`InOrder::next_held`]
    /// gives those after it).
    pub fn on_beat(&mut self, epoch: u32, first_seq: u64, seq: u64) -> Option<Decision> {
        if epoch >= self.epoch {
            self.announced = self.announced.max(seq);
        }
        if self.beat_first.is_some_and(|(e, _)| e >= epoch) {
            return None;
        }
        self.beat_first = Some((epoch, first_seq));
        let first = self
            .early
            .get(&first_seq)
            .filter(|d| d.epoch == epoch)?
            .clone();
        if self.missing_before(&first) {
            return None;
        }
        self.early.remove(&first_seq);
        self.took(&first);
        Some(first)
    }

    /// Whether decisions are missing before `d` (new, not a duplicate): within
    /// one master, any number skipped; from a new master, its decisions before
    /// `d`, or all of them while its first number is not known.
    fn missing_before(&self, d: &Decision) -> bool {
        if d.epoch == self.epoch {
            return d.seq > self.seq + 1;
        }
        match self.beat_first {
            Some((e, first)) if e == d.epoch => d.seq > first,
            _ => true,
        }
    }

    /// The next decision held after a gap now that the gap before it is closed
    /// (None: none). Call it until None after a [`Heard::Take`] or a beat's
    /// first decision: decisions are taken one at a time, in order.
    pub fn next_held(&mut self) -> Option<Decision> {
        let next = self.early.remove(&(self.seq + 1))?;
        self.took(&next);
        Some(next)
    }

    fn took(&mut self, d: &Decision) {
        if self.seq == 0 || d.epoch > self.epoch {
            self.epoch_first = d.seq;
            // A later master's word ends what an earlier one left held.
            let epoch = d.epoch;
            self.early.retain(|_, e| e.epoch >= epoch);
        }
        self.seq = d.seq;
        self.epoch = self.epoch.max(d.epoch);
        if self.taken.len() == TAKEN_KEPT {
            self.taken.pop_front();
        }
        self.taken.push_back((d.seq, d.seal));
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::program::ProgramHash;
    use crate::protocol::DecisionKind;

    fn d(epoch: u32, seq: u64, kind: DecisionKind) -> Decision {
        Decision {
            program: ProgramHash([0; 32]),
            epoch,
            seq,
            in_reply_to: None,
            kind,
            seal: [seq as u8; 16],
        }
    }

    impl InOrder {
        fn hear_admitted(&mut self, d: Decision) -> Heard {
            self.hear(d, true)
        }
    }

    /// What hearing `d` takes, in order (empty: nothing).
    fn takes(o: &mut InOrder, d: Decision, admitted: bool) -> Vec<u64> {
        match o.hear(d, admitted) {
            Heard::Take(d) => {
                let mut out = vec![d.seq];
                while let Some(n) = o.next_held() {
                    out.push(n.seq);
                }
                out
            }
            _ => Vec::new(),
        }
    }

    #[test]
    fn decisions_after_a_gap_wait_for_the_missing_one_then_come_in_order() {
        let mut o = InOrder::default();
        assert_eq!(takes(&mut o, d(1, 1, DecisionKind::Start), true), [1]);
        assert_eq!(o.hear_admitted(d(1, 3, DecisionKind::Ack)), Heard::Held);
        assert_eq!(o.hear_admitted(d(1, 4, DecisionKind::Resume)), Heard::Held);
        assert_eq!((o.seq(), o.held()), (1, 2), "what a heartbeat says it has");
        assert_eq!(takes(&mut o, d(1, 2, DecisionKind::Ack), true), [2, 3, 4]);
        assert_eq!((o.seq(), o.held()), (4, 0));
        // Sent again for another agent: a duplicate, each of them.
        for n in 1..=4 {
            assert_eq!(
                o.hear_admitted(d(1, n, DecisionKind::Ack)),
                Heard::Duplicate,
                "{n}"
            );
        }
        // Numbered like one taken, but another: stale.
        let mut other = d(1, 3, DecisionKind::Ack);
        other.seal = [0xee; 16];
        assert_eq!(o.hear_admitted(other), Heard::Stale);
        assert_eq!(o.seq(), 4, "and it changes nothing");
    }

    #[test]
    fn a_new_master_waits_for_its_beat_then_ends_what_the_old_one_left_held() {
        let mut o = InOrder::default();
        o.hear_admitted(d(1, 1, DecisionKind::Start));
        o.on_beat(1, 1, 1);
        assert_eq!(o.hear_admitted(d(1, 3, DecisionKind::Ack)), Heard::Held);
        let first = 3 + (1 << 20);
        // Its first decision: held until its beat says it is the first.
        assert_eq!(
            o.hear_admitted(d(2, first, DecisionKind::Hold { reason: "r".into() })),
            Heard::Held
        );
        assert_eq!(o.held(), 2);
        let taken = o
            .on_beat(2, first, first)
            .expect("taken once the beat came");
        assert_eq!(taken.seq, first);
        assert_eq!(o.next_held(), None);
        assert_eq!(
            (o.seq(), o.epoch(), o.held()),
            (first, 2, 0),
            "the old master's held are over"
        );
        assert_eq!(
            o.on_beat(2, first, first),
            None,
            "a beat again changes nothing"
        );
        // Its numbers run on without gaps.
        assert_eq!(
            o.hear_admitted(d(2, first + 2, DecisionKind::Ack)),
            Heard::Held
        );
    }

    #[test]
    fn a_new_masters_first_decision_lost_holds_the_rest_until_it_comes_again() {
        let mut o = InOrder::default();
        o.hear_admitted(d(1, 5, DecisionKind::Start));
        let first = 6 + (1 << 20);
        // Its opening hold is lost; its beat comes, then its second decision.
        assert_eq!(o.on_beat(2, first, first), None);
        assert!(o.lacking(), "the beat announced a decision not taken");
        assert_eq!(
            o.hear_admitted(d(2, first + 1, DecisionKind::Ack)),
            Heard::Held
        );
        assert_eq!(
            o.seq(),
            5,
            "its heartbeat shows it lacks the new master's decisions"
        );
        // Sent again: the hold, then the one held.
        assert_eq!(
            takes(
                &mut o,
                d(2, first, DecisionKind::Hold { reason: "r".into() }),
                true
            ),
            [first, first + 1]
        );
        assert!(!o.lacking());
    }

    #[test]
    fn a_lost_decision_with_nothing_after_it_is_known_from_the_beat() {
        let mut o = InOrder::default();
        o.hear_admitted(d(1, 1, DecisionKind::Start));
        o.on_beat(1, 1, 1);
        assert!(!o.lacking());
        // Decision 2 is lost; the next beat counts it.
        o.on_beat(1, 1, 2);
        assert!(o.lacking());
        assert_eq!(takes(&mut o, d(1, 2, DecisionKind::Ack), true), [2]);
        assert!(!o.lacking());
    }

    #[test]
    fn one_below_the_decisions_remembered_is_past() {
        let mut o = InOrder::default();
        for n in 1..=(TAKEN_KEPT as u64 + 10) {
            o.hear_admitted(d(1, n, DecisionKind::Ack));
        }
        let mut old = d(1, 3, DecisionKind::Ack);
        old.seal = [0xee; 16];
        assert_eq!(
            o.hear_admitted(old),
            Heard::Past,
            "sent again for an agent far behind"
        );
        let mut recent = d(1, TAKEN_KEPT as u64 + 5, DecisionKind::Ack);
        recent.seal = [0xee; 16];
        assert_eq!(o.hear_admitted(recent), Heard::Stale);
    }

    #[test]
    fn the_first_decision_heard_is_taken_whatever_its_number() {
        let mut o = InOrder::default();
        assert_eq!(takes(&mut o, d(3, 77, DecisionKind::Ack), true), [77]);
        // One of that master's from before, sent again for another agent.
        assert_eq!(o.hear_admitted(d(3, 70, DecisionKind::Ack)), Heard::Past);
        assert_eq!(
            o.hear_admitted(d(3, 78, DecisionKind::Ack)),
            Heard::Take(d(3, 78, DecisionKind::Ack))
        );
    }

    #[test]
    fn an_agent_not_admitted_takes_a_decision_past_a_gap() {
        let mut o = InOrder::default();
        o.hear(d(1, 1, DecisionKind::Start), false);
        assert_eq!(takes(&mut o, d(1, 5, DecisionKind::Ack), false), [5]);
        assert_eq!(
            o.hear(d(1, 3, DecisionKind::Ack), false),
            Heard::Past,
            "sent again"
        );
        assert_eq!(o.hear(d(1, 7, DecisionKind::Ack), true), Heard::Held);
    }

    #[test]
    fn at_most_so_many_are_held() {
        let mut o = InOrder::default();
        o.hear_admitted(d(1, 1, DecisionKind::Start));
        for n in 0..EARLY_KEPT as u64 + 10 {
            o.hear_admitted(d(1, 3 + n, DecisionKind::Ack));
        }
        assert_eq!(o.held(), EARLY_KEPT);
        let taken = takes(&mut o, d(1, 2, DecisionKind::Ack), true);
        assert_eq!(
            taken.len(),
            EARLY_KEPT + 1,
            "the missing one and those held"
        );
        assert_eq!(o.seq(), 2 + EARLY_KEPT as u64);
    }

    #[test]
    fn a_number_far_past_what_a_master_could_issue_is_implausible() {
        let mut o = InOrder::default();
        o.hear_admitted(d(1, 10, DecisionKind::Start));
        assert!(o.plausible(1, 11, 0));
        assert!(o.plausible(2, 10 + (1 << 20), 0), "a restarted master");
        assert!(!o.plausible(1, 1 << 40, 0));
        assert!(!o.plausible(1 + MAX_EPOCH_JUMP + 1, 11, 0));
        assert!(
            o.plausible(1, (1 << 40) + 5, 1 << 40),
            "announced by a beat"
        );
    }
}
