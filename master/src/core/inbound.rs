//! What comes to the master: reports, heartbeats, liveliness tokens, bad bytes and
//! the time. Every message is checked before it changes anything (its program,
//! its robot and key, an incarnation this master issued, its order); a refused one
//! is counted and changes nothing.

use std::time::Instant;

use manyhands_shared::journal::Event;
use manyhands_shared::protocol::{
    Decision, DecisionKind, Heartbeat, Report, ReportKind, sealed_by, unjournalled,
};

use super::facts::Facts;
use super::{Core, Effect, Phase, SlotProgress};
use crate::recovery::{Plan, Recovery, SlotRecovery};
use crate::refused::Reason;

impl Core {
    /// Bytes on key `key` that are not a message of the protocol (`why`: garbage,
    /// or longer than its kind may be).
    pub fn on_bad(&mut self, key: &str, why: Reason, now: Instant) {
        self.refuse(key, why, now);
    }

    fn refuse(&mut self, key: &str, reason: Reason, now: Instant) {
        self.refused.count(key, reason);
        if let Some(line) = self.refused.summary(now) {
            self.effects.push(Effect::LogRefusals(line));
        }
    }

    /// Whether `robot` belongs to the fleet: a slot's, or a spare of the catalog.
    fn known(&self, robot: &str) -> bool {
        self.slot_robot.iter().any(|s| s == robot)
            || self.program.robot_index(robot).is_some()
            || self
                .program
                .catalog
                .robots()
                .iter()
                .any(|(id, _)| id == robot)
    }

    /// A liveliness token of `robot` (type `robot_type`) from zenoh session
    /// `session` appeared (`up`) or went.
    pub fn on_token(
        &mut self,
        robot: &str,
        robot_type: &str,
        session: &str,
        up: bool,
        now: Instant,
    ) {
        if !self.known(robot) {
            self.refuse(&format!("alive/robot/{robot}"), Reason::UnknownRobot, now);
            return;
        }
        let r = self.registry.entry(robot);
        if up {
            if r.tokens.iter().any(|s| s == session) {
                return;
            }
            if r.robot_type.is_empty() {
                r.robot_type = robot_type.to_string();
            }
            // A token of a session that has not joined (yet: an agent declares its
            // token before its `Joined` arrives) is kept, a bounded few per robot,
            // the oldest such going first; it reaches the journal only once its
            // session is admitted (`on_joined`).
            let joined = r.session == session;
            if !joined
                && r.tokens.iter().filter(|t| **t != r.session).count()
                    >= crate::registry::MAX_UNJOINED_TOKENS
                && let Some(i) = r.tokens.iter().position(|t| *t != r.session)
            {
                r.tokens.remove(i);
                self.refuse(&format!("alive/robot/{robot}"), Reason::ForeignToken, now);
            }
            let r = self.registry.entry(robot);
            r.tokens.push(session.to_string());
            if joined {
                self.effects.push(Effect::Journal(Event::RobotUp {
                    robot: robot.into(),
                    robot_type: robot_type.into(),
                }));
            }
            return;
        }
        r.tokens.retain(|s| s != session);
        // Only the token of the session that joined as the robot tells its death.
        if r.session != session {
            return;
        }
        let incarnation = r.incarnation;
        if let Some(slot) = self.slot_robot.iter().position(|s| s == robot) {
            self.lose(
                slot as u16,
                robot,
                incarnation,
                "its liveliness token went away (the agent died)",
                now,
            );
        }
    }

    /// A heartbeat that arrived at `at` on key `key`.
    pub fn on_heartbeat(&mut self, key: &str, h: Heartbeat, at: Instant) {
        if h.program != self.hash {
            self.refuse(key, Reason::WrongHash, at);
            return;
        }
        if !key.ends_with(&format!("/{}", h.robot)) {
            self.refuse(key, Reason::WrongKey, at);
            return;
        }
        let Some(r) = self.registry.robots.get_mut(&h.robot) else {
            if !self.known(&h.robot) {
                self.refuse(key, Reason::UnknownRobot, at);
            }
            return;
        };
        if h.incarnation == 0 {
            // Not admitted yet: says nothing of a robot the master counts on.
            return;
        }
        if h.incarnation != r.incarnation {
            let reason = if r.issued.contains(&h.incarnation) {
                Reason::Stale
            } else {
                Reason::Unissued
            };
            self.refuse(key, reason, at);
            return;
        }
        // The agent knows it lacks decisions (it holds some after a gap, or a
        // beat counted one it never got): they were lost on the way.
        let lacking = h.lacking;
        r.last_heartbeat = Some(at);
        r.holding = h.holding;
        r.decision_seq = h.decision_seq;
        r.refused = h.refused;
        if let Some(w) = h.witness.filter(|w| w.epoch == self.epoch) {
            if !w.decisions.is_empty() && !r.witnessed {
                tracing::info!(robot = %h.robot, seqs = ?w.decisions.iter().map(|d| d.seq).collect::<Vec<_>>(), "a witness of authorizations");
            }
            r.witnessed = true;
            for d in w.decisions {
                self.adopt(key, &h.robot, d, at);
            }
        }
        if lacking {
            self.resend(&h.robot, h.decision_seq, at);
        }
        let Some(r) = self.registry.robots.get_mut(&h.robot) else {
            return;
        };
        let token = r.token_up();
        // A lost robot heard again — it was cut off or frozen, not dead: this
        // heartbeat came after its loss, and its session's token is up. Or a newer
        // incarnation of it, admitted before a master restarted: it is back, and
        // sends no `Joined` again.
        let waiting = self.recovery.slots().iter().any(|s| match s {
            SlotRecovery::AwaitRejoin {
                robot,
                lost_incarnation,
                ..
            }
            | SlotRecovery::AwaitSpare {
                lost: robot,
                lost_incarnation,
                ..
            } => *robot == h.robot && *lost_incarnation <= h.incarnation,
            _ => false,
        });
        if waiting && token && matches!(self.phase, Phase::Running) && !self.gathering(at) {
            let (robot, inc) = (h.robot.clone(), h.incarnation);
            self.run_recovery(|rec, f| rec.heard(&robot, inc, f, at));
        }
    }

    /// A report that arrived at `at` on key `key`.
    pub fn on_report(&mut self, key: &str, r: Report, at: Instant) {
        if r.program != self.hash {
            self.refuse(key, Reason::WrongHash, at);
            return;
        }
        if !self.known(&r.robot) {
            self.refuse(key, Reason::UnknownRobot, at);
            return;
        }
        if !key.ends_with(&format!("/{}", r.robot)) {
            self.refuse(key, Reason::WrongKey, at);
            return;
        }
        if let ReportKind::Joined {
            robot_type,
            slot,
            session,
            ..
        } = &r.kind
        {
            self.on_joined(key, &r, robot_type, *slot, session, at);
            return;
        }
        let info = self.registry.entry(&r.robot);
        if r.incarnation == 0 && info.incarnation != 0 {
            // Said before its admission reached it: refused, but its number is
            // used, so the next report follows it without a gap.
            info.report_seq = info.report_seq.max(r.seq);
        }
        if r.incarnation == 0 || r.incarnation != info.incarnation {
            let reason = if info.issued.contains(&r.incarnation) {
                Reason::Stale
            } else {
                Reason::Unissued
            };
            self.refuse(key, reason, at);
            return;
        }
        if r.seq <= info.report_seq {
            self.refuse(key, Reason::Stale, at);
            return;
        }
        if r.seq > info.report_seq + 1 {
            // Reports in between never arrived (a cut link drops what was sent
            // meanwhile): taking this one would skip them. The robot is lost until
            // heard again, then resynchronised with what the master has seen, and
            // sends the missing reports again, in order.
            let (seen, inc) = (info.report_seq, info.incarnation);
            self.refuse(key, Reason::Gap, at);
            if let Some(slot) = self.slot_robot.iter().position(|s| *s == r.robot) {
                let why = format!(
                    "{} lost: its reports {}–{} never arrived",
                    r.robot,
                    seen + 1,
                    r.seq - 1
                );
                self.lose(slot as u16, &r.robot, inc, &why, at);
            }
            return;
        }
        info.report_seq = r.seq;
        info.last_report = Some(at);
        self.effects.push(Effect::Journal(Event::Report(r.clone())));
        // Debug: the journal holds every report (`master journal`), and a line per
        // report on the authorization path costs more than the rest of it.
        tracing::debug!(run = %self.settings.fleet, robot = %r.robot, seq = r.seq, tick = r.tick, kind = report_name(&r.kind), "report");
        self.take_report(key, &r, at);
    }

    /// An accepted report's effect.
    fn take_report(&mut self, key: &str, r: &Report, at: Instant) {
        let serving = |c: &Core, slot: u16| {
            c.slot_robot
                .get(slot as usize)
                .is_some_and(|s| *s == r.robot)
        };
        match &r.kind {
            ReportKind::Joined { .. } => {}
            ReportKind::StateStarted { slot, .. } | ReportKind::StepDone { slot, .. } => {
                if serving(self, *slot) {
                    self.track(r, Some(at));
                } else {
                    self.refuse(key, Reason::Foreign, at);
                }
            }
            ReportKind::StateCompleted { slot, state } => {
                if !serving(self, *slot) {
                    self.refuse(key, Reason::Foreign, at);
                    return;
                }
                match self.coord.finish(*slot, *state) {
                    Ok(()) => {
                        if let Some(t) = self.coord.last_fired() {
                            self.effects
                                .push(Effect::Journal(Event::Fired { transition: t }));
                        }
                        self.track(r, Some(at));
                        if self.gathering(at) {
                            // What it enables may be what a lost authorization
                            // granted: granted (or adopted) once the witnesses
                            // are in, with the resume.
                            self.decide(DecisionKind::Ack, Some((r.robot.clone(), r.seq)));
                        } else if matches!(self.phase, Phase::Running) {
                            self.authorize(Some((r.robot.clone(), r.seq)));
                        }
                    }
                    Err(_) if self.coord.past(*slot, *state) => {
                        // Sent again after a resync: the master has it from a
                        // witness already (or took it before).
                        self.track(r, Some(at));
                        self.decide(DecisionKind::Ack, Some((r.robot.clone(), r.seq)));
                    }
                    Err(e) => {
                        tracing::debug!(robot = %r.robot, error = %e, "refused a completion");
                        self.refuse(key, Reason::Foreign, at);
                        self.decide(DecisionKind::Ack, Some((r.robot.clone(), r.seq)));
                    }
                }
            }
            ReportKind::CaughtUp { slot } => {
                self.run_recovery(|rec, f| rec.caught_up(&r.robot, r.incarnation, *slot, f, at));
            }
            // Journalled; the timeline and the fault checks read it.
            ReportKind::Holding { .. } => {}
            ReportKind::Fault { reason, .. } => {
                let reason = format!("{} reported: {reason}", r.robot);
                self.faults.push(reason.clone());
                self.effects.push(Effect::Journal(Event::Fault {
                    robot: Some(r.robot.clone()),
                    reason: reason.clone(),
                }));
                self.decide(
                    DecisionKind::Hold {
                        reason: reason.clone(),
                    },
                    None,
                );
                self.finish(false, reason);
            }
        }
    }

    /// Runs one input through the recovery and carries out what it says.
    pub(crate) fn run_recovery(
        &mut self,
        f: impl FnOnce(&mut Recovery, &Facts<'_>) -> Vec<crate::recovery::Action>,
    ) {
        // The recovery is taken out while it runs: the facts it reads are the rest
        // of the master's state.
        let mut rec = std::mem::replace(&mut self.recovery, Recovery::new(self.settings.policy, 0));
        let actions = f(&mut rec, &Facts(self));
        self.recovery = rec;
        self.apply(actions);
    }

    /// `Joined`: admit the agent (a new incarnation, or the one already issued to its
    /// session), or refuse a robot of the wrong type.
    fn on_joined(
        &mut self,
        key: &str,
        r: &Report,
        robot_type: &str,
        slot: Option<u16>,
        session: &str,
        at: Instant,
    ) {
        if let Some(i) = self.program.robot_index(&r.robot)
            && self.program.robots[i].robot_type != robot_type
        {
            let reason = format!(
                "{} is a {robot_type} robot, but the program's slot {} needs a {}: refused",
                r.robot, self.program.robots[i].id, self.program.robots[i].robot_type
            );
            if !self.faults.contains(&reason) {
                tracing::error!("{reason}");
                self.faults.push(reason.clone());
                self.effects.push(Effect::Journal(Event::Fault {
                    robot: Some(r.robot.clone()),
                    reason,
                }));
            }
            return;
        }
        let mut replaced = None;
        let incarnation = match self.registry.issued_for(&r.robot, session) {
            // Its `Joined` again: the admission may have been lost. The retry used
            // a report number too: seen, so the next report follows it without a gap.
            Some(inc) => {
                let info = self.registry.entry(&r.robot);
                if info.incarnation == inc {
                    info.report_seq = info.report_seq.max(r.seq);
                }
                inc
            }
            None => {
                if r.incarnation != 0 {
                    // Claims an admission this master has no record of.
                    self.refuse(key, Reason::Unissued, at);
                    return;
                }
                replaced = self
                    .registry
                    .get(&r.robot)
                    .map(|x| x.incarnation)
                    .filter(|&old| old != 0);
                self.issued_count += 1;
                let inc = ((self.epoch as u64) << 32) | self.issued_count;
                self.registry.admit(&r.robot, robot_type, session, inc);
                let info = self.registry.entry(&r.robot);
                info.joined_slot = slot;
                info.report_seq = r.seq;
                info.last_report = Some(at);
                // It is heard now: its first heartbeat may come after this.
                info.last_heartbeat = Some(at);
                self.effects.push(Effect::Journal(Event::Report(r.clone())));
                if info.tokens.iter().any(|t| t == session) {
                    self.effects.push(Effect::Journal(Event::RobotUp {
                        robot: r.robot.clone(),
                        robot_type: robot_type.into(),
                    }));
                }
                tracing::info!(robot = %r.robot, incarnation = inc, "admitted");
                inc
            }
        };
        // A new agent in the place of one the master had not seen go (it restarted
        // before its token's end arrived): the old one is lost, once.
        if let (Some(old), Some(slot)) =
            (replaced, self.slot_robot.iter().position(|s| *s == r.robot))
        {
            self.lose(
                slot as u16,
                &r.robot,
                old,
                "a new agent joined in its place",
                at,
            );
        }
        self.decide(
            DecisionKind::Admit {
                robot: r.robot.clone(),
                session: session.to_string(),
                incarnation,
            },
            Some((r.robot.clone(), r.seq)),
        );
        // While a restarted master gathers witnesses its heartbeats take it up.
        if matches!(self.phase, Phase::Running) && !self.gathering(at) {
            let robot = r.robot.clone();
            self.run_recovery(|rec, f| rec.heard(&robot, incarnation, f, at));
        }
    }

    /// Follows a slot's progress from a report (live, or replayed).
    pub(crate) fn track(&mut self, r: &Report, at: Option<Instant>) {
        match &r.kind {
            ReportKind::StateStarted {
                slot,
                state,
                baseline,
            } => {
                if let Some(s) = self.progress.get_mut(*slot as usize) {
                    *s = SlotProgress {
                        active: Some(*state),
                        step: 0,
                        baseline: Some(*baseline),
                        since_ns: Some(r.time_ns),
                        since: at,
                    };
                }
            }
            ReportKind::StepDone {
                slot,
                state,
                step,
                next_baseline,
                ..
            } => {
                if let Some(s) = self.progress.get_mut(*slot as usize)
                    && s.active == Some(*state)
                {
                    s.step = step + 1;
                    s.baseline = Some(*next_baseline);
                }
            }
            ReportKind::StateCompleted { slot, .. } => {
                if let Some(s) = self.progress.get_mut(*slot as usize) {
                    *s = SlotProgress::default();
                }
            }
            _ => {}
        }
    }

    /// Robot `robot`, incarnation `incarnation`, serving `slot`, is lost.
    fn lose(&mut self, slot: u16, robot: &str, incarnation: u64, why: &str, now: Instant) {
        if !matches!(self.phase, Phase::Running) {
            return;
        }
        self.run_recovery(|rec, f| rec.lost(slot, robot, incarnation, why, f, now));
    }

    /// The operator (or the launcher) stops the run: every robot told to stop and
    /// hold, the journal closed.
    pub fn stop(&mut self, reason: &str) {
        if !matches!(self.phase, Phase::Done { .. }) {
            tracing::info!(%reason, "stop requested: ending the run");
            self.finish(false, reason.to_string());
        }
    }

    /// Time passed: the assembly's deadline, heartbeat deadlines, the recovery's
    /// waits, the refusals' summary.
    pub fn tick(&mut self, now: Instant) -> Result<(), String> {
        let deadline = self.settings.deadlines.heartbeat_deadline;
        if let Some(last) = self.last_tick
            && now.saturating_duration_since(last) > deadline / 2
        {
            // The master itself was not running (the machine busy): heartbeats that
            // came meanwhile are read only now, so silence counts from here.
            tracing::warn!(
                stalled_ms = now.saturating_duration_since(last).as_millis() as u64,
                "the master was stalled: heartbeat deadlines count from now"
            );
            self.attentive_since = now;
        }
        self.last_tick = Some(now);
        if let Some(line) = self.refused.summary(now) {
            self.effects.push(Effect::LogRefusals(line));
        }
        match self.phase.clone() {
            Phase::Assembling { deadline } => self.assemble(now, deadline)?,
            Phase::Running => {
                let since = self.attentive_since;
                let silent: Vec<(u16, String, u64)> = self
                    .slot_robot
                    .iter()
                    .enumerate()
                    .filter_map(|(i, id)| {
                        let r = self.registry.get(id)?;
                        let heard = r.last_heartbeat?.max(since);
                        (r.incarnation != 0 && now.saturating_duration_since(heard) > deadline)
                            .then(|| (i as u16, id.clone(), r.incarnation))
                    })
                    .collect();
                for (slot, id, inc) in silent {
                    let why = format!("no heartbeat for {} ms", deadline.as_millis());
                    self.lose(slot, &id, inc, &why, now);
                }
                // A reassignment's catch-up is planned from where the slot is:
                // not before the witnesses may have moved it.
                if matches!(self.phase, Phase::Running) && !self.gathering(now) {
                    self.run_recovery(|rec, f| rec.tick(f, now));
                }
                // A robot heard again after a master restart.
                self.confirm_present(now);
            }
            Phase::Done { .. } => {}
        }
        Ok(())
    }

    /// An authorization an earlier master published that an agent witnesses back
    /// (this master's journal may not hold it: the master publishes first and
    /// makes it durable after). Taken once, and only with the seal of the run's
    /// decision key, numbered past this master's journal and before its own
    /// decisions: its firings are replayed — the finish of every state of its
    /// slots before the granted one, then the grant — and it is journalled as the
    /// earlier master would have. A decision that does not fit the net (its
    /// firings are not enabled) changes nothing.
    fn adopt(&mut self, key: &str, witness: &str, d: Decision, at: Instant) {
        if !unjournalled(&self.journal_heads, &d) || self.adopted.contains(&d.seq) {
            return;
        }
        let DecisionKind::Authorize(list) = &d.kind else {
            return;
        };
        if !sealed_by(&self.settings.decision_key, &d)
            || d.program != self.hash
            || d.epoch >= self.epoch
            || d.seq >= self.first_seq
        {
            self.refuse(key, Reason::Unsealed, at);
            return;
        }
        // Granted again already (its only witness was cut off until after the
        // gathering, the others lost it on its way): nothing to adopt, and the
        // journal keeps one authorization of each state.
        if list
            .iter()
            .all(|a| self.coord.active(a.slot) == Some(a.state) || self.coord.past(a.slot, a.state))
        {
            self.adopted.insert(d.seq);
            tracing::info!(run = %self.settings.fleet, seq = d.seq, args = %super::decide::decision_args(&d.kind), "a witnessed authorization granted again since: nothing to adopt");
            return;
        }
        // On a copy first: all of it fits the net, or none of it is taken.
        let mut c = self.coord.clone();
        let before = c.fired().len();
        for a in list {
            while let Some(k) = c.active(a.slot) {
                if k >= a.state || c.finish(a.slot, k).is_err() {
                    break;
                }
            }
        }
        for a in list {
            if c.active(a.slot) != Some(a.state) && !c.past(a.slot, a.state) {
                let _ = c.start(a.slot, a.state);
            }
        }
        if !list
            .iter()
            .all(|a| c.active(a.slot) == Some(a.state) || c.past(a.slot, a.state))
        {
            tracing::warn!(run = %self.settings.fleet, seq = d.seq, args = %super::decide::decision_args(&d.kind), "a witnessed authorization that does not fit the net: left alone");
            return;
        }
        self.adopted.insert(d.seq);
        self.coord = c;
        let fired: Vec<u32> = self.coord.fired()[before..].to_vec();
        tracing::info!(run = %self.settings.fleet, seq = d.seq, epoch = d.epoch, args = %super::decide::decision_args(&d.kind), fired = fired.len(), "adopted a witnessed authorization");
        for t in fired {
            self.effects
                .push(Effect::Journal(Event::Fired { transition: t }));
        }
        let slots: Vec<u16> = list.iter().map(|a| a.slot).collect();
        self.effects.push(Effect::Journal(Event::Decision(d)));
        self.effects.push(Effect::Sync);
        if self.gather_until.is_none() && matches!(self.phase, Phase::Running) {
            // A witness late for the gathering (its link was cut): its slots' other
            // robots were resynchronised with where the journal had them. Each is
            // told again where its slot is now — the robot that missed the grant
            // enters it; one already in it goes on.
            for slot in slots {
                let robot = self.slot_robot[slot as usize].clone();
                if robot == witness {
                    continue;
                }
                let plan = match &self.recovery.slots()[slot as usize] {
                    SlotRecovery::CatchingUp { plan, .. } => plan.clone(),
                    _ => Plan::resume(),
                };
                self.resync(&robot, slot, plan);
            }
        }
    }

    /// Whether a restarted master still gathers the agents' witnesses: until every
    /// robot serving an unfinished slot has witnessed, or a heartbeat deadline
    /// passed (a live agent witnesses within two beats of hearing the master). Meanwhile nobody is
    /// resynchronised with a position a witness still to come may move, and
    /// nothing is authorized that a lost authorization may have granted already.
    pub(crate) fn gathering(&mut self, now: Instant) -> bool {
        let Some(until) = self.gather_until else {
            return false;
        };
        let missing = (0..self.slot_robot.len()).any(|slot| {
            !self.coord.done(slot as u16)
                && !self
                    .registry
                    .get(&self.slot_robot[slot])
                    .is_some_and(|r| r.witnessed)
        });
        if now < until && missing {
            return true;
        }
        tracing::info!(run = %self.settings.fleet, complete = !missing, "the agents' witnesses are in");
        self.gather_until = None;
        false
    }

    /// Robots a restarted master waits to hear from, heard now (once the
    /// witnesses are in).
    fn confirm_present(&mut self, now: Instant) {
        let deadline = self.settings.deadlines.heartbeat_deadline;
        if self.gathering(now) {
            return;
        }
        for slot in 0..self.slot_robot.len() {
            if !matches!(
                self.recovery.slots()[slot],
                SlotRecovery::Unconfirmed { .. }
            ) {
                continue;
            }
            let id = self.slot_robot[slot].clone();
            if let Some(r) = self.registry.get(&id)
                && r.present(now, deadline)
            {
                let inc = r.incarnation;
                self.run_recovery(|rec, f| rec.heard(&id, inc, f, now));
            }
        }
    }

    /// Waits for every robot of the program; starts the run when all are there.
    fn assemble(&mut self, now: Instant, deadline: Instant) -> Result<(), String> {
        let hb = self.settings.deadlines.heartbeat_deadline;
        let missing: Vec<String> = self
            .slot_robot
            .iter()
            .enumerate()
            .filter_map(|(i, id)| {
                let want = &self.program.robots[i].robot_type;
                match self.registry.get(id) {
                    None => Some(format!("{id} (not heard from)")),
                    Some(r) if r.incarnation == 0 => Some(format!("{id} (no Joined report yet)")),
                    Some(r) if r.robot_type != *want => Some(format!(
                        "{id} (is a {} robot, the slot needs a {want})",
                        r.robot_type
                    )),
                    Some(r) if !r.token_up() => Some(format!("{id} (no liveliness token)")),
                    Some(r) if !r.present(now, hb) => Some(format!("{id} (no fresh heartbeat)")),
                    Some(_) => None,
                }
            })
            .collect();
        if missing.is_empty() {
            for (i, id) in self.slot_robot.clone().iter().enumerate() {
                self.effects.push(Effect::Journal(Event::SlotServed {
                    slot: i as u16,
                    robot: id.clone(),
                }));
            }
            self.phase = Phase::Running;
            // The first decision authorizes the initial states and starts the run at
            // once: agents become ready on it, so the world's first tick and the
            // first states coincide (a separate start decision would let the world
            // run ahead of the authorizations, and runs would not repeat).
            let before = self.seq;
            self.authorize(None);
            if self.seq == before {
                self.decide(DecisionKind::Start, None);
            }
            return Ok(());
        }
        if now >= deadline {
            return Err(format!(
                "the fleet did not assemble within {} s: missing {}",
                self.settings.assemble_timeout.as_secs_f64(),
                missing.join(", ")
            ));
        }
        Ok(())
    }
}

/// A report's kind, for traces.
pub fn report_name(k: &ReportKind) -> &'static str {
    match k {
        ReportKind::Joined { .. } => "joined",
        ReportKind::StateStarted { .. } => "state started",
        ReportKind::StepDone { .. } => "step done",
        ReportKind::StateCompleted { .. } => "state completed",
        ReportKind::CaughtUp { .. } => "caught up",
        ReportKind::Holding { .. } => "holding",
        ReportKind::Fault { .. } => "fault",
    }
}
