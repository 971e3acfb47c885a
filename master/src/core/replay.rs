//! A restarted master, rebuilt from the journal of the masters before it: the net's
//! firings, who serves each slot, the incarnations issued, the reports taken, the
//! losses not yet recovered. It holds the fleet until it has heard from every robot.

use std::sync::Arc;
use std::time::Instant;

use manyhands_shared::journal::{Entry, Event};
use manyhands_shared::program::{FleetProgram, ProgramHash};
use manyhands_shared::protocol::{Decision, DecisionKind, Report, ReportKind};

use super::facts::Facts;
use super::{Core, Effect, Phase, SEQ_GAP_ON_RESUME, Settings};
use crate::recovery::{Fleet, Plan, Recovery};

/// Per slot, what the journal says of its last loss, handover and catch-up (record
/// positions).
#[derive(Debug, Clone, Default)]
struct SlotHistory {
    lost: Option<(usize, String, u64)>,
    handed: Option<usize>,
    caught_up: Option<usize>,
}

/// A session's `Joined` report, until its admission: robot, session, the report's
/// seq, the slot it asked for, its type.
type Joined = (String, String, u64, Option<u16>, String);

/// What replaying the journal gathers beside the core's own state.
#[derive(Debug, Default)]
struct Replayed {
    /// The highest epoch of the masters before.
    prior_epoch: u32,
    /// How many masters may have published past the journal's last decision: its
    /// author, and every master that opened the journal after it.
    masters: u64,
    /// Whether the run had started (a slot served).
    started: bool,
    /// Per slot, its last loss, handover and catch-up.
    history: Vec<SlotHistory>,
    /// Each session's `Joined`, until its admission.
    joined: Vec<Joined>,
    /// Completions taken, `(slot, state)`: each one's firing follows it, unless a
    /// crash tore it off.
    completions: Vec<(u16, u16)>,
    /// The run's end as decided (and published), its `Closed` perhaps torn off.
    stopped: Option<(bool, String)>,
}

impl Core {
    /// A master resuming the run its journal `old` records (a first master when it
    /// is empty). Refuses a journal of another program or one the net disagrees with.
    pub fn resume(
        settings: Settings,
        program: Arc<FleetProgram>,
        hash: ProgramHash,
        old: &[Entry],
        now: Instant,
    ) -> Result<Core, String> {
        if old.is_empty() {
            return Ok(Core::new(settings, program, hash, now));
        }
        let mut c = Core::new(settings, program, hash, now);
        c.effects.clear();
        let mut r = Replayed {
            history: vec![SlotHistory::default(); c.slot_robot.len()],
            ..Replayed::default()
        };
        for (i, e) in old.iter().enumerate() {
            c.replay_entry(&mut r, i, e)?;
        }
        c.epoch = r.prior_epoch + 1;
        c.seq += SEQ_GAP_ON_RESUME * r.masters.max(1);
        c.first_seq = c.seq + 1;
        c.open_journal();
        if matches!(c.phase, Phase::Done { .. }) {
            return Ok(c);
        }
        if let Some((completed, reason)) = r.stopped {
            // The fleet was told the run is over (or would have been, had the old
            // master lived): it is, and the journal is closed now.
            c.finish(completed, reason);
            return Ok(c);
        }
        if !r.started {
            // The old master died while the fleet assembled: assemble again.
            return Ok(c);
        }
        tracing::info!(epoch = c.epoch, seq = c.seq, "resuming from the journal");
        c.phase = Phase::Running;
        c.gather_until = Some(now + c.settings.deadlines.heartbeat_deadline);
        c.run_on_disk = true;
        c.fire_lost_completions(&r.completions);
        let slots = c.slot_plans(&r.history);
        let (rec, actions) = Recovery::restarted(c.settings.policy, slots, &Facts(&c), now);
        c.recovery = rec;
        c.apply(actions);
        if c.coord.complete() {
            // Every robot had finished, the run's end torn off: nobody to hear
            // from, no resume to end it on.
            c.finish(true, "every robot finished its program".into());
        }
        Ok(c)
    }

    /// Replays record `i` of the old journal into the core and `r`.
    fn replay_entry(&mut self, r: &mut Replayed, i: usize, e: &Entry) -> Result<(), String> {
        match &e.event {
            Event::Opened { program, epoch, .. } => {
                if *program != self.hash {
                    return Err(format!(
                        "the journal is of program {}, this is {}",
                        program.short(),
                        self.hash.short()
                    ));
                }
                r.prior_epoch = r.prior_epoch.max(*epoch);
                r.masters += 1;
            }
            Event::Decision(d) => {
                self.seq = self.seq.max(d.seq);
                self.replay_head(d, r.prior_epoch);
                r.masters = 1;
                match &d.kind {
                    DecisionKind::Admit {
                        robot,
                        session,
                        incarnation,
                    } => {
                        let answered = d.in_reply_to.as_ref().map(|(_, seq)| *seq);
                        self.replay_admit(&r.joined, robot, session, *incarnation, answered);
                    }
                    DecisionKind::Stop { reason, completed } => {
                        r.stopped = Some((*completed, reason.clone()));
                    }
                    _ => {}
                }
            }
            Event::Fired { transition } => self
                .coord
                .replay(*transition)
                .map_err(|e| format!("record {}: {e}", i + 1))?,
            Event::SlotServed { slot, robot } => {
                r.started = true;
                if let Some(s) = self.slot_robot.get_mut(*slot as usize) {
                    if *s != *robot {
                        r.history[*slot as usize].handed = Some(i);
                    }
                    *s = robot.clone();
                }
            }
            Event::Report(rep) => self.replay_report(r, i, rep),
            Event::Lost {
                slot,
                robot,
                incarnation,
                reason,
            } => {
                self.faults.push(reason.clone());
                if let Some(h) = r.history.get_mut(*slot as usize) {
                    h.lost = Some((i, robot.clone(), *incarnation));
                }
            }
            Event::Fault { reason, .. } => self.faults.push(reason.clone()),
            Event::Closed { completed, reason } => {
                self.phase = Phase::Done {
                    completed: *completed,
                    reason: reason.clone(),
                };
            }
            Event::RobotUp { .. } => {}
        }
        Ok(())
    }

    /// An admission replayed: the registry takes the session's incarnation, with
    /// the seq and slot of the `Joined` it answered (`answered`: that report's seq,
    /// as the decision says).
    fn replay_admit(
        &mut self,
        joined: &[Joined],
        robot: &str,
        session: &str,
        incarnation: u64,
        answered: Option<u64>,
    ) {
        let (rtype, seq, slot) = joined
            .iter()
            .rev()
            .find(|j| j.0 == *robot && j.1 == *session)
            .map(|j| (j.4.clone(), j.2, j.3))
            .unwrap_or_default();
        if self.registry.issued_for(robot, session) != Some(incarnation) {
            self.registry.admit(robot, &rtype, session, incarnation);
            let info = self.registry.entry(robot);
            info.report_seq = seq;
            info.joined_slot = slot;
        } else if let Some(seq) = answered {
            // The admission again, answering a `Joined` retry: the retry used up
            // its report number (it is not journalled itself, and an agent never
            // sends a `Joined` again once admitted): without it the robot's next
            // report would seem to follow a gap, for ever.
            let info = self.registry.entry(robot);
            info.report_seq = info.report_seq.max(seq);
        }
    }

    /// A report replayed (record `i`): a `Joined` waits for its admission; any other
    /// advances its robot's report seq and is tracked as when it came.
    fn replay_report(&mut self, r: &mut Replayed, i: usize, rep: &Report) {
        if let ReportKind::Joined {
            robot_type,
            slot,
            session,
            ..
        } = &rep.kind
        {
            r.joined.push((
                rep.robot.clone(),
                session.clone(),
                rep.seq,
                *slot,
                robot_type.clone(),
            ));
            return;
        }
        let info = self.registry.entry(&rep.robot);
        if rep.incarnation == info.incarnation {
            info.report_seq = info.report_seq.max(rep.seq);
        }
        // Caught up, the robot serving the slot (a robot it was handed from may
        // answer its own resync late: it says nothing of the spare's catch-up).
        if let ReportKind::CaughtUp { slot } = rep.kind
            && self.slot_robot.get(slot as usize) == Some(&rep.robot)
            && let Some(h) = r.history.get_mut(slot as usize)
        {
            h.caught_up = Some(i);
        }
        // A completion taken: its firing follows it, unless torn off.
        if let ReportKind::StateCompleted { slot, state } = rep.kind
            && self.slot_robot.get(slot as usize) == Some(&rep.robot)
            && self.coord.active(slot) == Some(state)
        {
            r.completions.push((slot, state));
        }
        self.track(rep, None);
    }

    /// Per slot, the robot serving it, how it takes the slot up, and the
    /// incarnation lost if the journal says it was lost and not recovered.
    fn slot_plans(&self, history: &[SlotHistory]) -> Vec<(String, Plan, Option<u64>)> {
        (0..self.slot_robot.len())
            .map(|s| {
                let h = &history[s];
                let robot = self.slot_robot[s].clone();
                let after = |a: Option<usize>, b: Option<usize>| match (a, b) {
                    (Some(a), Some(b)) => a > b,
                    (Some(_), None) => true,
                    _ => false,
                };
                // Lost and not recovered since: waited for. A new incarnation of it
                // admitted since is back once heard (it sends no `Joined` again).
                let lost_since = |since: Option<usize>| match &h.lost {
                    Some((at, who, inc)) if *who == robot && after(Some(*at), since) => Some(*inc),
                    _ => None,
                };
                // A spare that had not caught up when the master died replays its
                // catch-up again (a robot already caught up says so at once); lost
                // in its catch-up, it is waited for, not waited to hear.
                if after(h.handed, h.caught_up) {
                    let plan = Plan {
                        catch_up: Facts(self).catch_up(s as u16),
                        from_step: false,
                    };
                    let lost = lost_since(h.handed);
                    return (robot, plan, lost);
                }
                let lost = lost_since(h.caught_up);
                (robot, Plan::resume(), lost)
            })
            .collect()
    }

    /// Completions the journal holds whose firing it lost (a crash tore the
    /// records after the report): fired now. The agent does not send such a report
    /// again — the journal says the master had it — so without this its slot would
    /// wait in a state its robot has finished, for ever.
    fn fire_lost_completions(&mut self, completions: &[(u16, u16)]) {
        for &(slot, state) in completions {
            if self.coord.active(slot) == Some(state) && self.coord.finish(slot, state).is_ok() {
                tracing::info!(slot, state, "a completion the journal lost the firing of");
                if let Some(t) = self.coord.last_fired() {
                    self.effects
                        .push(Effect::Journal(Event::Fired { transition: t }));
                }
            }
        }
    }
}

impl Core {
    /// Moves the journal's head of `d`'s master (what a beat says the journal
    /// holds of it) past `d`, read in a master of epoch `section`'s part of the
    /// journal. A master's own decisions come in order, each past the last. One of
    /// an earlier master, adopted from a witness, moves the head only if it is the
    /// next after it: witnesses may come out of order (an agent that lost one on
    /// its way witnesses those after it), and a head past a hole would tell the
    /// agents not to witness the decision missing. One past a hole is known, so
    /// its witnesses are not adopted twice; it moves the head once the hole is
    /// filled.
    fn replay_head(&mut self, d: &Decision, section: u32) {
        let own = d.epoch >= section;
        let head = self.journal_heads.iter_mut().find(|(e, _)| *e == d.epoch);
        match head {
            None => self.journal_heads.push((d.epoch, d.seq)),
            Some((_, last)) if own || d.seq == *last + 1 => {
                *last = (*last).max(d.seq);
                while self.adopted.remove(&(*last + 1)) {
                    *last += 1;
                }
            }
            Some((_, last)) if d.seq > *last => {
                self.adopted.insert(d.seq);
            }
            Some(_) => {}
        }
    }
}
