//! What the master's words do to a robot's control: its liveliness and beat (the
//! master is there), and each decision — checked first: for this program, newer
//! than the last taken, and numbered within what the master could have issued.

use std::time::Instant;

use manyhands_shared::protocol::{
    Decision, DecisionKind, Heard, MasterBeat, ReportKind, StepBaseline, Witness, keep_witness,
};

use super::Control;

/// A resync's orders.
struct Resync {
    slot: u16,
    catch_up: Vec<u16>,
    state: u16,
    start: bool,
    step: u16,
    baseline: Option<StepBaseline>,
    reports_seen: u64,
}

impl Control {
    /// The master's liveliness token appeared (`true`) or went.
    pub fn on_master_alive(&mut self, alive: bool, now: Instant) {
        self.master_alive = alive;
        if alive {
            self.last_master = Some(now);
        }
        tracing::info!(robot = %self.who.robot, alive, "master liveliness");
    }

    /// The master's beat.
    pub fn on_beat(&mut self, b: &MasterBeat, now: Instant) {
        if b.program == self.hash && self.order.plausible(b.epoch, b.seq, self.beat_seq) {
            self.last_master = Some(now);
            self.master_alive = true;
            self.beat_seq = self.beat_seq.max(b.seq);
            if self.beat_master.as_ref().is_none_or(|m| b.epoch >= m.epoch) {
                self.beat_master = Some(b.clone());
            }
            // A new master's decisions wait for its beat (its first number).
            if let Some(d) = self.order.on_beat(b.epoch, b.first_seq, b.seq) {
                self.take(d);
                while let Some(d) = self.order.next_held() {
                    self.take(d);
                }
            }
        }
    }

    /// What this agent witnesses to the newest master it has heard: the
    /// authorizations it took from earlier masters numbered past what that
    /// master's journal held (`None` before any beat).
    pub fn witness(&self) -> Option<Witness> {
        Some(Witness::of(self.beat_master.as_ref()?, &self.kept))
    }

    /// Bytes on a decision key that are not a message (counted, never echoed).
    pub fn on_garbage(&mut self) {
        self.refused.garbage += 1;
    }

    /// A decision of the master, taken in the master's order
    /// ([`InOrder`](manyhands_shared::protocol::InOrder)): one
    /// after a gap waits for the missing ones, heard again it is a duplicate.
    pub fn on_decision(&mut self, d: Decision, now: Instant) {
        if d.program != self.hash {
            self.refused.foreign += 1;
            return;
        }
        if self.order.is_new(&d) && !self.order.plausible(d.epoch, d.seq, self.beat_seq) {
            self.refused.implausible += 1;
            tracing::warn!(robot = %self.who.robot, seq = d.seq, epoch = d.epoch, "refused a decision numbered beyond what the master could have issued");
            return;
        }
        let (after, seq) = (self.order.seq(), d.seq);
        match self.order.hear(d, self.incarnation != 0) {
            Heard::Stale => self.refused.stale += 1,
            Heard::Duplicate | Heard::Past => {}
            Heard::Held => {
                self.last_master = Some(now);
                self.master_alive = true;
                // An authorization held after a gap is witnessed too: its master
                // issued it.
                if let Some(d) = self.order.held_decision(seq) {
                    keep_witness(&mut self.kept, d);
                }
                if self.order.held() == 1 {
                    tracing::warn!(robot = %self.who.robot, after, "a gap in the master's decisions: holding the later ones until the missing come again");
                }
            }
            Heard::Take(d) => {
                self.last_master = Some(now);
                self.master_alive = true;
                // Those held after it were kept when they came.
                keep_witness(&mut self.kept, &d);
                self.take(d);
                while let Some(d) = self.order.next_held() {
                    self.take(d);
                }
            }
        }
    }

    /// Acts on decision `d`, the next in the master's order.
    fn take(&mut self, d: Decision) {
        if let (Some(awaited), Some((robot, seq))) = (self.awaiting, &d.in_reply_to)
            && *robot == self.who.robot
            && *seq == awaited
        {
            self.awaiting = None;
        }
        match d.kind {
            DecisionKind::Start => self.ready = true,
            DecisionKind::Admit {
                robot,
                session,
                incarnation,
            } => {
                if robot == self.who.robot && session == self.who.session && self.incarnation == 0 {
                    tracing::info!(robot = %robot, incarnation, "admitted");
                    self.incarnation = incarnation;
                }
            }
            // Not admitted yet (a restarted agent): an authorization naming this
            // robot was for its old incarnation; the master takes it up with a resync.
            DecisionKind::Authorize(_) if self.incarnation == 0 => {}
            DecisionKind::Authorize(list) => {
                self.ready = true;
                let me = self.who.robot.clone();
                for a in list.into_iter().filter(|a| a.robot == me) {
                    self.slot = Some(a.slot);
                    if self
                        .active
                        .as_ref()
                        .is_some_and(|x| x.slot == a.slot && x.state == a.state)
                    {
                        continue;
                    }
                    self.begin(a.slot, a.state, a.delay_ms, false);
                }
            }
            DecisionKind::Ack => {}
            DecisionKind::Hold { reason } => {
                tracing::info!(robot = %self.who.robot, %reason, "hold");
                // A hold that comes while this robot catches up is a new one
                // (another loss): it stops the catching up too.
                if self.active.as_ref().is_some_and(|a| a.catch_up) || !self.catch_up.is_empty() {
                    self.hold_catch_up = true;
                }
                self.held = true;
            }
            DecisionKind::Resume => {
                self.held = false;
                self.hold_catch_up = false;
            }
            DecisionKind::Resync {
                robot,
                slot,
                catch_up,
                state,
                start,
                step,
                baseline,
                reports_seen,
            } if robot == self.who.robot && self.incarnation != 0 => self.resync(Resync {
                slot,
                catch_up,
                state,
                start,
                step,
                baseline,
                reports_seen,
            }),
            DecisionKind::Resync { .. } => {}
            DecisionKind::Stop { reason, completed } => {
                self.ending = Some(super::Ending::Stopped { reason, completed });
            }
        }
    }

    /// Takes a slot up as the master says; first sends again every report the
    /// master has not got (made while no master listened, or while cut off).
    fn resync(&mut self, r: Resync) {
        tracing::info!(robot = %self.who.robot, slot = r.slot, state = r.state, step = r.step, catch_up = ?r.catch_up, reports_seen = r.reports_seen, "resync");
        let missed: Vec<_> = self
            .sent
            .iter()
            .filter(|x| x.seq > r.reports_seen)
            .cloned()
            .collect();
        self.outbox.extend(missed);
        let same_slot = self.ready && self.slot == Some(r.slot);
        if !r.catch_up.is_empty()
            && same_slot
            && self
                .plan
                .as_ref()
                .is_some_and(|(s, p, _)| *s == r.slot && *p == r.catch_up)
        {
            // The same catch-up again: go on where it stopped, or say it is done.
            self.hold_catch_up = false;
            if self.plan.as_ref().is_some_and(|(_, _, done)| *done) {
                self.report(ReportKind::CaughtUp { slot: r.slot });
            }
            return;
        }
        self.hold_catch_up = false;
        if r.catch_up.is_empty()
            && same_slot
            && self
                .active
                .as_ref()
                .is_some_and(|a| a.slot == r.slot && a.state == r.state && !a.catch_up && a.started)
        {
            // Cut off but never lost: the state runs on where it held (restarting
            // it would redo its steps from stale baselines).
            self.report(ReportKind::CaughtUp { slot: r.slot });
            return;
        }
        if r.catch_up.is_empty()
            && same_slot
            && self.active.is_none()
            && self.finished == Some((r.slot, r.state))
        {
            // The state was finished while cut off: its completion went out again
            // above; nothing to redo.
            self.report(ReportKind::CaughtUp { slot: r.slot });
            return;
        }
        self.ready = true;
        self.slot = Some(r.slot);
        self.awaiting = None;
        self.plan = (!r.catch_up.is_empty()).then(|| (r.slot, r.catch_up.clone(), false));
        self.catch_up = r.catch_up.into_iter().map(|s| (r.slot, s)).collect();
        self.resume_after = r.start.then_some((r.slot, r.state, r.step, r.baseline));
        self.caught_up_pending = Some(r.slot);
        self.active = None;
        self.next_catch_up();
        self.caught_up_if_done();
    }
}
