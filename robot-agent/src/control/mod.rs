//! An agent's control, pure: the master's decisions and the robot's sensor frames
//! come in with the time, motor commands and reports go out. States are entered
//! only when the master authorizes them; every step and state completion is
//! reported; the robot holds when the master says so or is lost. No transport and
//! no clock of its own ([`crate::run`] is the loop around it), so it runs in unit
//! tests and beside a master core on a mock clock.
//!
//! - `active`: the state in progress and its tracing spans;
//! - `decisions`: what each decision does (an `Admit` gives the incarnation);
//! - this file: the control's state, joining ([`Control::on_time`] says `Joined`
//!   until admitted), reports, and [`Control::on_tick`]: one tick of the robot.

mod active;
mod decisions;

use std::collections::VecDeque;
use std::sync::Arc;
use std::time::{Duration, Instant};

use manyhands_basic_nodes::payload::{Answer, Commands, SensorFrame, Stamp, answer_flags};
use manyhands_shared::program::{FleetProgram, ProgramHash};
use manyhands_shared::protocol::{RefusedCounts, Report, ReportKind};
use manyhands_shared::runtime::Deadlines;

use crate::behavior::{Progress, Site, StateRun, baseline_of};
use active::Active;

/// How often an agent not yet admitted says `Joined` again.
pub const JOIN_REPEAT: Duration = Duration::from_millis(500);
/// How many of its reports an agent keeps to send again after a resync.
pub const REPORTS_KEPT: usize = 4096;

/// Why the control loop ended.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Ending {
    /// The master stopped the run.
    Stopped {
        /// Its reason.
        reason: String,
        /// Whether every robot finished.
        completed: bool,
    },
    /// A stop was requested (signal).
    Interrupted,
}

/// Who the agent is.
#[derive(Debug, Clone)]
pub struct Identity {
    /// The robot's id.
    pub robot: String,
    /// Its catalog type.
    pub robot_type: String,
    /// The agent's zenoh session id (hex): names this process to the master.
    pub session: String,
    /// The agent's process id, for the master's records.
    pub pid: u32,
}

/// A robot's control.
pub struct Control {
    who: Identity,
    program: Arc<FleetProgram>,
    hash: ProgramHash,
    site: Site,
    deadlines: Deadlines,
    slot: Option<u16>,
    /// The incarnation the master issued (0 until admitted).
    incarnation: u64,
    last_joined: Option<Instant>,
    report_seq: u64,
    /// Reports of this incarnation, to send again after a resync.
    sent: VecDeque<Report>,
    /// Reports to publish now.
    outbox: Vec<Report>,
    /// The master's decisions taken, in its order, and those held after a gap.
    order: manyhands_shared::protocol::InOrder,
    /// The latest decision number the master's beat announced.
    beat_seq: u64,
    /// The newest master's beat (its epoch, and what its journal held of the
    /// masters before it).
    beat_master: Option<manyhands_shared::protocol::MasterBeat>,
    /// The latest authorizations taken (any robot's: every agent hears them all),
    /// oldest first: the witnesses a restarted master may need.
    kept: VecDeque<manyhands_shared::protocol::Decision>,
    ready: bool,
    held: bool,
    master_alive: bool,
    last_master: Option<Instant>,
    awaiting: Option<u64>,
    /// The last state this agent finished (slot, state), reported or not.
    finished: Option<(u16, u16)>,
    /// A hold that came while catching up: it stops the catching up too, until the
    /// master resyncs this robot again (or resumes the fleet).
    hold_catch_up: bool,
    active: Option<Active>,
    catch_up: VecDeque<(u16, u16)>,
    /// The catch-up being replayed or last finished: `(slot, states, done)`.
    plan: Option<(u16, Vec<u16>, bool)>,
    resume_after: Option<(
        u16,
        u16,
        u16,
        Option<manyhands_shared::protocol::StepBaseline>,
    )>,
    caught_up_pending: Option<u16>,
    answered_tick: Option<u64>,
    last_stamp: Stamp,
    refused: RefusedCounts,
    /// Whether the last `Holding` report said holding.
    reported_holding: bool,
    ending: Option<Ending>,
}

impl std::fmt::Debug for Control {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Control")
            .field("robot", &self.who.robot)
            .field("incarnation", &self.incarnation)
            .field("slot", &self.slot)
            .finish_non_exhaustive()
    }
}

impl Control {
    /// The control of `who` running `program` (it serves its slot, or stands by).
    pub fn new(
        who: Identity,
        program: Arc<FleetProgram>,
        hash: ProgramHash,
        site: Site,
        deadlines: Deadlines,
    ) -> Control {
        let slot = program.robot_index(&who.robot).map(|i| i as u16);
        Control {
            who,
            program,
            hash,
            site,
            deadlines,
            slot,
            incarnation: 0,
            last_joined: None,
            report_seq: 0,
            sent: VecDeque::new(),
            outbox: Vec::new(),
            order: manyhands_shared::protocol::InOrder::default(),
            beat_seq: 0,
            beat_master: None,
            kept: VecDeque::new(),
            ready: false,
            held: false,
            master_alive: false,
            last_master: None,
            awaiting: None,
            finished: None,
            hold_catch_up: false,
            active: None,
            catch_up: VecDeque::new(),
            plan: None,
            resume_after: None,
            caught_up_pending: None,
            answered_tick: None,
            last_stamp: Stamp::default(),
            refused: RefusedCounts::default(),
            reported_holding: false,
            ending: None,
        }
    }

    /// Makes a report of this incarnation (sent from the outbox).
    fn report(&mut self, kind: ReportKind) -> u64 {
        self.report_seq += 1;
        let r = Report {
            program: self.hash,
            robot: self.who.robot.clone(),
            incarnation: self.incarnation,
            seq: self.report_seq,
            tick: self.last_stamp.tick,
            time_ns: self.last_stamp.time_ns,
            kind,
        };
        tracing::debug!(robot = %self.who.robot, seq = r.seq, kind = ?r.kind, "report");
        if self.sent.len() == REPORTS_KEPT {
            self.sent.pop_front();
        }
        self.sent.push_back(r.clone());
        self.outbox.push(r);
        self.report_seq
    }

    /// Reports to publish, in order.
    pub fn take_reports(&mut self) -> Vec<Report> {
        std::mem::take(&mut self.outbox)
    }

    /// Says the robot begins or stops holding (a `Holding` report, from the last
    /// tick seen on).
    fn note_holding(&mut self, holding: bool, now: Instant) {
        self.reported_holding = holding;
        let reason = match (holding, self.held, self.master_ok(now)) {
            (false, _, _) => String::new(),
            (true, false, true) if self.order.lacking() => "decisions missing".to_string(),
            (true, true, _) => "master hold".to_string(),
            (true, false, false) => "master lost".to_string(),
            (true, false, true) => "not ready".to_string(),
        };
        let tick = self.last_stamp.tick;
        tracing::info!(run = %self.hash.short(), robot = %self.who.robot, holding, %reason, tick, "holding");
        self.report(ReportKind::Holding { holding, reason });
    }

    /// Whether the robot is holding, as last said.
    pub fn holding_reported(&self) -> bool {
        self.reported_holding
    }

    /// Until the master has admitted it, the agent says `Joined` every
    /// [`JOIN_REPEAT`]; a master gone silent is noticed on time, not on the world's
    /// next tick (which a slow or waiting world may not send for a while). Call
    /// this on every turn of the loop.
    pub fn on_time(&mut self, now: Instant) {
        if self.ready && !self.reported_holding && (!self.master_ok(now) || self.order.lacking()) {
            self.note_holding(true, now);
        }
        if self.incarnation == 0
            && self
                .last_joined
                .is_none_or(|t| now.saturating_duration_since(t) >= JOIN_REPEAT)
        {
            self.last_joined = Some(now);
            // `Joined` is numbered like every report, but not kept to send again:
            // the master answers it, or it comes again.
            self.report_seq += 1;
            self.outbox.push(Report {
                program: self.hash,
                robot: self.who.robot.clone(),
                incarnation: 0,
                seq: self.report_seq,
                tick: self.last_stamp.tick,
                time_ns: self.last_stamp.time_ns,
                kind: ReportKind::Joined {
                    robot_type: self.who.robot_type.clone(),
                    pid: self.who.pid,
                    slot: self.slot,
                    session: self.who.session.clone(),
                },
            });
        }
    }

    fn master_ok(&self, now: Instant) -> bool {
        self.master_alive
            && self.last_master.is_some_and(|t| {
                now.saturating_duration_since(t) < self.deadlines.agent_hold_after()
            })
    }

    /// Whether the robot must hold now.
    ///
    /// A robot catching up with a slot (a spare replaying a lost robot's approach
    /// and grasp) moves while the master holds the rest of the fleet: the hold is
    /// for it, unless the master stopped its catch-up too. A robot whose agent
    /// knows it lacks decisions (one came after a gap, or the master's beat
    /// counts one not taken) holds until they come: the missing one may be a
    /// hold.
    pub fn holding(&self, now: Instant) -> bool {
        let catching_up = !self.hold_catch_up && self.active.as_ref().is_some_and(|a| a.catch_up);
        !self.ready || (self.held && !catching_up) || !self.master_ok(now) || self.order.lacking()
    }

    fn begin(&mut self, slot: u16, state: u16, delay_ms: u32, catch_up: bool) {
        let st = self.program.machines[slot as usize].states[state as usize].clone();
        let start_at =
            (delay_ms > 0).then(|| self.last_stamp.time_ns + u64::from(delay_ms) * NS_PER_MS);
        tracing::info!(robot = %self.who.robot, state = %st.name, catch_up, "state authorized");
        self.active = Some(Active::new(slot, state, st, self.site, start_at, catch_up));
    }

    fn next_catch_up(&mut self) {
        if let Some((slot, s)) = self.catch_up.pop_front() {
            self.begin(slot, s, 0, true);
            return;
        }
        if let Some((_, _, done)) = self.plan.as_mut() {
            *done = true;
        }
        if let Some((slot, state, step, baseline)) = self.resume_after.take() {
            let st = self.program.machines[slot as usize].states[state as usize].clone();
            let run = StateRun::resume(st, self.site, step as usize, baseline);
            let mut a = Active::resumed(slot, state, run);
            a.open_spans(&self.who.robot, &self.hash.short(), self.order.seq());
            self.active = Some(a);
        }
    }

    /// Reports `CaughtUp` once the catch-up is over.
    fn caught_up_if_done(&mut self) {
        if !self.active.as_ref().is_some_and(|x| x.catch_up)
            && self.catch_up.is_empty()
            && let Some(slot) = self.caught_up_pending.take()
        {
            self.report(ReportKind::CaughtUp { slot });
        }
    }

    /// One tick of the robot at `now`: the commands and the answer for `frame`.
    pub fn on_tick(&mut self, frame: &SensorFrame, now: Instant) -> (Commands, Answer) {
        let stamp = frame.stamp;
        let dt_ns = stamp.time_ns.saturating_sub(self.last_stamp.time_ns);
        self.last_stamp = stamp;
        let holding = self.holding(now);
        // A held state's clocks stand still: its timeouts count working time only.
        if holding && let Some(a) = self.active.as_mut() {
            a.run.pause(dt_ns);
            if let Some(t) = a.start_at_ns.as_mut() {
                *t += dt_ns;
            }
        }
        // Say when the robot begins or stops holding, once the run has started.
        if self.ready && holding != self.reported_holding {
            self.note_holding(holding, now);
        }
        let mut cmd = StateRun::hold();
        if !holding && let Some(a) = self.active.take() {
            cmd = self.run_active(a, frame);
        }
        self.answered_tick = Some(stamp.tick);
        (cmd, self.answer(stamp, self.flags(now)))
    }

    /// Runs the active state for one tick; returns the commands.
    fn run_active(&mut self, mut a: Active, frame: &SensorFrame) -> Commands {
        let stamp = frame.stamp;
        if a.start_at_ns.is_some_and(|t| stamp.time_ns < t) {
            self.active = Some(a);
            return StateRun::hold();
        }
        // The names of the spans are made only when a span opens: not on every tick.
        if !a.started {
            a.started = true;
            a.open_spans(&self.who.robot, &self.hash.short(), self.order.seq());
            if !a.catch_up {
                let (slot, state) = (a.slot, a.state);
                self.report(ReportKind::StateStarted {
                    slot,
                    state,
                    baseline: baseline_of(frame),
                });
            }
        }
        let (cmd, progress) = a.run.tick(frame);
        match progress {
            Progress::Running => self.active = Some(a),
            Progress::StepDone(i) => {
                a.next_step(&self.who.robot, &self.hash.short());
                let event = a.run.state().steps[i].until.to_string();
                let (slot, state) = (a.slot, a.state);
                self.active = Some(a);
                self.report(ReportKind::StepDone {
                    slot,
                    state,
                    step: i as u16,
                    event,
                    next_baseline: baseline_of(frame),
                });
            }
            Progress::StateDone if a.catch_up => {
                tracing::info!(robot = %self.who.robot, state = a.state, "caught up a state");
                self.next_catch_up();
                self.caught_up_if_done();
            }
            Progress::StateDone => {
                let seq = self.report(ReportKind::StateCompleted {
                    slot: a.slot,
                    state: a.state,
                });
                self.awaiting = Some(seq);
                self.finished = Some((a.slot, a.state));
            }
            Progress::TimedOut { step, event } => {
                self.report(ReportKind::Fault {
                    slot: Some(a.slot),
                    state: Some(a.state),
                    reason: format!("step {step} timed out waiting for {event}"),
                });
                // The robot holds where it is until the master decides.
                self.held = true;
            }
        }
        cmd
    }

    /// What the agent tells the world with every answer: ready, standing by (no
    /// slot), awaiting the master's reply to a completion, done.
    fn flags(&self, now: Instant) -> u32 {
        let mut flags = 0;
        if self.ready {
            flags |= answer_flags::READY;
        }
        if self.slot.is_none() {
            flags |= answer_flags::STANDBY;
        }
        if self.awaiting.is_some() && self.master_ok(now) {
            flags |= answer_flags::AWAITING;
        }
        if self.ending.is_some() {
            flags |= answer_flags::DONE;
        }
        if self.ready && !self.master_ok(now) {
            flags |= answer_flags::MASTER_LOST;
        }
        flags
    }

    fn answer(&self, stamp: Stamp, flags: u32) -> Answer {
        Answer {
            stamp,
            decision_seq: self.order.seq(),
            flags,
            pid: self.who.pid,
        }
    }

    /// The answer to a start-gate frame: whether the agent is ready, nothing else.
    pub fn gate_answer(&self, stamp: Stamp, now: Instant) -> Answer {
        self.answer(
            stamp,
            self.flags(now) & (answer_flags::READY | answer_flags::STANDBY),
        )
    }

    /// The answer to re-send for the tick already answered (after a decision came in).
    pub fn reanswer(&self, now: Instant) -> Option<Answer> {
        self.answered_tick
            .map(|_| self.answer(self.last_stamp, self.flags(now)))
    }

    /// Latest decision taken (those after a gap wait: see [`Control::decisions_held`]).
    pub fn decision_seq(&self) -> u64 {
        self.order.seq()
    }

    /// How many decisions wait for missing ones before them.
    pub fn decisions_held(&self) -> usize {
        self.order.held()
    }

    /// Whether it knows it lacks decisions (held after a gap, or announced by
    /// the master's beat and not taken): its robot holds, and its heartbeat says
    /// so, for the master to send them again.
    pub fn lacking(&self) -> bool {
        self.order.lacking()
    }
    /// The incarnation issued (0 until admitted).
    pub fn incarnation(&self) -> u64 {
        self.incarnation
    }
    /// The slot served.
    pub fn slot(&self) -> Option<u16> {
        self.slot
    }
    /// Whether the master's run has started for this robot.
    pub fn ready(&self) -> bool {
        self.ready
    }
    /// What the agent has refused so far.
    pub fn refused(&self) -> RefusedCounts {
        self.refused
    }
    /// Why the loop should end, if it should.
    pub fn ending(&self) -> Option<&Ending> {
        self.ending.as_ref()
    }
    /// The robot's id.
    pub fn robot(&self) -> &str {
        &self.who.robot
    }
}

/// Nanoseconds per millisecond.
const NS_PER_MS: u64 = 1_000_000;

#[cfg(test)]
mod tests;
