//! A well-behaved agent as the master's tests see it: the robot agent's decision
//! rules (robot-agent's `control`) without a robot. Every state is one timed step
//! of [`STATE_MS`] of working time; holds stop the clock. It joins, adopts the
//! incarnation its `Admit` names, sends heartbeats, reports every state it starts
//! and completes, answers a resync with `CaughtUp` after sending again the reports
//! the master has not got, and refuses a decision that is stale or numbered beyond
//! what a master could have issued — as the real agent does, so a master whose
//! numbers an agent would refuse fails the test.

use std::collections::VecDeque;

use manyhands_shared::program::ProgramHash;
use manyhands_shared::protocol::{
    Decision, DecisionKind, Heard, Heartbeat, InOrder, MasterBeat, RefusedCounts, Report,
    ReportKind, StepBaseline, Witness, keep_witness,
};

/// How long every state of the test program takes, ms of working time.
pub const STATE_MS: u64 = 300;
/// How often an agent not admitted says `Joined` again (the agent's `JOIN_REPEAT`).
const JOIN_REPEAT_MS: u64 = 500;
/// How long an agent goes without a word from its master before it holds (the
/// default deadlines' `agent_hold_after`).
const HOLD_AFTER_MS: u64 = 300;
/// The state an agent runs.
#[derive(Debug, Clone)]
struct Act {
    slot: u16,
    state: u16,
    started: bool,
    left_ms: u64,
    /// Replayed while taking a slot over, without authorization.
    catch_up: bool,
}

/// What an agent did with one slice of time.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Moved {
    pub slot: u16,
    pub state: u16,
    pub catch_up: bool,
    /// The state is over with this slice.
    pub finished: bool,
}

/// One agent process (a new one is a new incarnation).
#[derive(Debug, Clone)]
pub struct Proc {
    pub robot: String,
    pub session: String,
    joined_slot: Option<u16>,
    hash: ProgramHash,
    pub incarnation: u64,
    report_seq: u64,
    /// Reports of this incarnation, to send again after a resync.
    sent: Vec<Report>,
    outbox: Vec<Report>,
    /// The decisions taken, in the master's order ([`InOrder`], as the agent).
    order: InOrder,
    beat_seq: u64,
    /// The newest master's beat.
    beat_master: Option<MasterBeat>,
    /// Authorizations taken, the witnesses (the agent keeps its last 64).
    kept: VecDeque<Decision>,
    last_master_ms: Option<u64>,
    last_joined_ms: Option<u64>,
    now_ms: u64,
    slot: Option<u16>,
    ready: bool,
    held: bool,
    hold_catch_up: bool,
    active: Option<Act>,
    catch_up: VecDeque<u16>,
    plan: Option<(u16, Vec<u16>, bool)>,
    resume_after: Option<(u16, u16)>,
    caught_up_pending: Option<u16>,
    finished: Option<(u16, u16)>,
    reported_holding: bool,
    pub stopped: bool,
}

impl Proc {
    /// A new agent process of `robot` (serving `slot`, or standing by).
    pub fn new(robot: &str, session: String, slot: Option<u16>, hash: ProgramHash) -> Proc {
        Proc {
            robot: robot.to_string(),
            session,
            joined_slot: slot,
            hash,
            incarnation: 0,
            report_seq: 0,
            sent: Vec::new(),
            outbox: Vec::new(),
            order: InOrder::default(),
            beat_seq: 0,
            beat_master: None,
            kept: VecDeque::new(),
            last_master_ms: None,
            last_joined_ms: None,
            now_ms: 0,
            slot,
            ready: false,
            held: false,
            hold_catch_up: false,
            active: None,
            catch_up: VecDeque::new(),
            plan: None,
            resume_after: None,
            caught_up_pending: None,
            finished: None,
            reported_holding: false,
            stopped: false,
        }
    }

    fn report(&mut self, kind: ReportKind) {
        self.report_seq += 1;
        let r = Report {
            program: self.hash,
            robot: self.robot.clone(),
            incarnation: self.incarnation,
            seq: self.report_seq,
            tick: self.now_ms,
            time_ns: self.now_ms * 1_000_000,
            kind,
        };
        self.sent.push(r.clone());
        self.outbox.push(r);
    }

    /// Reports to send now, in order.
    pub fn take_reports(&mut self) -> Vec<Report> {
        std::mem::take(&mut self.outbox)
    }

    /// The time is `now_ms`: `Joined` again until admitted.
    pub fn on_time(&mut self, now_ms: u64) {
        self.now_ms = now_ms;
        if self.incarnation == 0
            && self
                .last_joined_ms
                .is_none_or(|t| now_ms.saturating_sub(t) >= JOIN_REPEAT_MS)
        {
            self.last_joined_ms = Some(now_ms);
            // Numbered like every report, never sent again.
            self.report_seq += 1;
            self.outbox.push(Report {
                program: self.hash,
                robot: self.robot.clone(),
                incarnation: 0,
                seq: self.report_seq,
                tick: now_ms,
                time_ns: now_ms * 1_000_000,
                kind: ReportKind::Joined {
                    robot_type: "lift".into(),
                    pid: 1,
                    slot: self.joined_slot,
                    session: self.session.clone(),
                },
            });
        }
    }

    /// The last decision it took.
    pub fn decision_seq(&self) -> u64 {
        self.order.seq()
    }

    /// Its heartbeat now.
    pub fn heartbeat(&self) -> Heartbeat {
        Heartbeat {
            program: self.hash,
            robot: self.robot.clone(),
            incarnation: self.incarnation,
            decision_seq: self.order.seq(),
            lacking: self.order.lacking(),
            tick: self.now_ms,
            holding: self.holding(),
            refused: RefusedCounts::default(),
            witness: self
                .beat_master
                .as_ref()
                .map(|b| Witness::of(b, &self.kept)),
        }
    }

    /// The master's beat.
    pub fn on_beat(&mut self, b: &MasterBeat) {
        if b.program == self.hash && self.order.plausible(b.epoch, b.seq, self.beat_seq) {
            self.last_master_ms = Some(self.now_ms);
            self.beat_seq = self.beat_seq.max(b.seq);
            if self.beat_master.as_ref().is_none_or(|m| b.epoch >= m.epoch) {
                self.beat_master = Some(b.clone());
            }
            if let Some(d) = self.order.on_beat(b.epoch, b.first_seq, b.seq) {
                self.take(&d);
                while let Some(d) = self.order.next_held() {
                    self.take(&d);
                }
            }
        }
    }

    fn master_ok(&self) -> bool {
        self.last_master_ms
            .is_some_and(|t| self.now_ms.saturating_sub(t) < HOLD_AFTER_MS)
    }

    /// Whether the robot holds now (a catch-up moves while the fleet holds).
    pub fn holding(&self) -> bool {
        let catching_up = !self.hold_catch_up && self.active.as_ref().is_some_and(|a| a.catch_up);
        !self.ready || (self.held && !catching_up) || !self.master_ok() || self.order.lacking()
    }

    /// A decision: refused (why) if stale or implausible, as the agent refuses it;
    /// one after a gap waits for the missing ones, one heard again changes nothing.
    pub fn on_decision(&mut self, d: &Decision) -> Result<(), String> {
        if d.program != self.hash {
            return Ok(());
        }
        if self.order.is_new(d) && !self.order.plausible(d.epoch, d.seq, self.beat_seq) {
            return Err(format!(
                "{} refuses decision {} of epoch {} as implausible (it knows {} of epoch {})",
                self.robot,
                d.seq,
                d.epoch,
                self.order.seq().max(self.beat_seq),
                self.order.epoch()
            ));
        }
        let taken = self.order.seq();
        match self.order.hear(d.clone(), self.incarnation != 0) {
            Heard::Stale => Err(format!(
                "{} refuses decision {} as stale (it took {taken})",
                self.robot, d.seq
            )),
            Heard::Duplicate | Heard::Past => Ok(()),
            Heard::Held => {
                self.last_master_ms = Some(self.now_ms);
                keep_witness(&mut self.kept, d);
                Ok(())
            }
            Heard::Take(d) => {
                self.last_master_ms = Some(self.now_ms);
                // Those held after it were kept when they came.
                keep_witness(&mut self.kept, &d);
                self.take(&d);
                while let Some(d) = self.order.next_held() {
                    self.take(&d);
                }
                Ok(())
            }
        }
    }

    /// Acts on decision `d`, the next in the master's order.
    fn take(&mut self, d: &Decision) {
        match &d.kind {
            DecisionKind::Start => self.ready = true,
            DecisionKind::Admit {
                robot,
                session,
                incarnation,
            } => {
                if *robot == self.robot && *session == self.session && self.incarnation == 0 {
                    self.incarnation = *incarnation;
                }
            }
            DecisionKind::Authorize(list) => {
                self.ready = true;
                // Unlike robot-agent's `control` (which takes them), an agent not
                // admitted yet leaves alone the authorizations of its robot: they
                // were for its previous incarnation, and the master refuses every
                // report it would make of them — the robot then finishes a state
                // the master never hears finished, for ever.
                let me = self.robot.clone();
                let admitted = self.incarnation != 0;
                for a in list.iter().filter(|a| a.robot == me && admitted) {
                    self.slot = Some(a.slot);
                    if self
                        .active
                        .as_ref()
                        .is_some_and(|x| x.slot == a.slot && x.state == a.state)
                    {
                        continue;
                    }
                    self.begin(a.slot, a.state, false);
                }
            }
            DecisionKind::Ack => {}
            DecisionKind::Hold { .. } => {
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
                reports_seen,
                ..
            } if *robot == self.robot && self.incarnation != 0 => {
                self.resync(*slot, catch_up, *state, *start, *reports_seen)
            }
            DecisionKind::Resync { .. } => {}
            DecisionKind::Stop { .. } => self.stopped = true,
        }
    }

    fn begin(&mut self, slot: u16, state: u16, catch_up: bool) {
        self.active = Some(Act {
            slot,
            state,
            started: false,
            left_ms: STATE_MS,
            catch_up,
        });
    }

    /// The agent's `resync`: the reports the master misses first, then the slot
    /// taken up (or, already where the master says, `CaughtUp` at once).
    fn resync(&mut self, slot: u16, catch_up: &[u16], state: u16, start: bool, seen: u64) {
        let missed: Vec<Report> = self.sent.iter().filter(|x| x.seq > seen).cloned().collect();
        self.outbox.extend(missed);
        let same_slot = self.ready && self.slot == Some(slot);
        if !catch_up.is_empty()
            && same_slot
            && self
                .plan
                .as_ref()
                .is_some_and(|(s, p, _)| *s == slot && p == catch_up)
        {
            self.hold_catch_up = false;
            if self.plan.as_ref().is_some_and(|(_, _, done)| *done) {
                self.report(ReportKind::CaughtUp { slot });
            }
            return;
        }
        self.hold_catch_up = false;
        let running = self
            .active
            .as_ref()
            .is_some_and(|a| a.slot == slot && a.state == state && !a.catch_up && a.started);
        let finished = self.active.is_none() && self.finished == Some((slot, state));
        if catch_up.is_empty() && same_slot && (running || finished) {
            self.report(ReportKind::CaughtUp { slot });
            return;
        }
        self.ready = true;
        self.slot = Some(slot);
        self.plan = (!catch_up.is_empty()).then(|| (slot, catch_up.to_vec(), false));
        self.catch_up = catch_up.iter().copied().collect();
        self.resume_after = start.then_some((slot, state));
        self.caught_up_pending = Some(slot);
        self.active = None;
        self.next_catch_up();
        self.caught_up_if_done();
    }

    fn next_catch_up(&mut self) {
        if let Some(s) = self.catch_up.pop_front() {
            let slot = self.plan.as_ref().map(|p| p.0).unwrap_or(0);
            self.begin(slot, s, true);
            return;
        }
        if let Some((_, _, done)) = self.plan.as_mut() {
            *done = true;
        }
        if let Some((slot, state)) = self.resume_after.take() {
            // Resumed where the master says it is: begun already, so no
            // `StateStarted` (the real agent resumes at the recorded step).
            self.active = Some(Act {
                slot,
                state,
                started: true,
                left_ms: STATE_MS,
                catch_up: false,
            });
        }
    }

    fn caught_up_if_done(&mut self) {
        if !self.active.as_ref().is_some_and(|x| x.catch_up)
            && self.catch_up.is_empty()
            && let Some(slot) = self.caught_up_pending.take()
        {
            self.report(ReportKind::CaughtUp { slot });
        }
    }

    /// `dt_ms` of the robot's time: it says when it begins or stops holding, and
    /// works on its state unless it holds. What it worked on, if anything.
    pub fn run(&mut self, dt_ms: u64) -> Option<Moved> {
        if self.stopped {
            return None;
        }
        let holding = self.holding();
        if self.ready && holding != self.reported_holding {
            self.reported_holding = holding;
            let reason = if holding { "master hold" } else { "" };
            self.report(ReportKind::Holding {
                holding,
                reason: reason.into(),
            });
        }
        if holding {
            return None;
        }
        let mut a = self.active.take()?;
        let mut moved = Moved {
            slot: a.slot,
            state: a.state,
            catch_up: a.catch_up,
            finished: false,
        };
        if !a.started {
            a.started = true;
            if !a.catch_up {
                self.report(ReportKind::StateStarted {
                    slot: a.slot,
                    state: a.state,
                    baseline: StepBaseline::default(),
                });
            }
        }
        a.left_ms = a.left_ms.saturating_sub(dt_ms);
        moved.finished = a.left_ms == 0;
        if a.left_ms > 0 {
            self.active = Some(a);
        } else if a.catch_up {
            self.next_catch_up();
            self.caught_up_if_done();
        } else {
            self.report(ReportKind::StateCompleted {
                slot: a.slot,
                state: a.state,
            });
            self.finished = Some((a.slot, a.state));
        }
        Some(moved)
    }
}
