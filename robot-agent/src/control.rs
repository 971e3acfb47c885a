//! The agent's control loop: on every sensor tick, the current state's behaviors in
//! priority order, each until its stop event; states entered only when the master
//! authorizes them; every step and state completion reported; the robot held when
//! the master says so or is lost.
//!
//! Runs on one thread (iceoryx2 ports are not `Send`), waiting on a WaitSet for the
//! world's ticks and for wake-ups from the bus: it never spins.

use std::collections::VecDeque;
use std::sync::Arc;
use std::sync::atomic::Ordering;
use std::sync::mpsc::Receiver;
use std::time::{Duration, Instant};

use manyhands_basic_nodes::iceoryx2::prelude::*;
use manyhands_basic_nodes::payload::{Answer, SensorFrame, answer_flags, hold_reason};
use manyhands_basic_nodes::services::drain;
use manyhands_basic_nodes::wake::wake_listener;
use manyhands_basic_nodes::{ControllerNodes, PortError};
use manyhands_shared::program::{FleetProgram, ProgramHash};
use manyhands_shared::protocol::{DecisionKind, RefusedCounts, Report, ReportKind, StepBaseline};

use crate::behavior::{Baseline, Progress, Site, StateRun};
use crate::bus::{Bus, Inbound, Shared};

/// How long without a word from the master before the robot holds.
pub const MASTER_DEADLINE: Duration = Duration::from_millis(800);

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

fn to_wire(b: Baseline) -> StepBaseline {
    StepBaseline {
        lift_m: b.lift_m,
        travelled_m: b.travelled_m,
        force_n: b.force_n,
        opening_m: b.opening_m,
        distance_m: b.distance_m,
        load_n: b.load_n,
        lift_load_n: b.lift_load_n,
        time_ns: b.time_ns,
    }
}

fn from_wire(b: StepBaseline) -> Baseline {
    Baseline {
        lift_m: b.lift_m,
        travelled_m: b.travelled_m,
        force_n: b.force_n,
        opening_m: b.opening_m,
        distance_m: b.distance_m,
        load_n: b.load_n,
        lift_load_n: b.lift_load_n,
        time_ns: b.time_ns,
    }
}

struct Active {
    slot: u16,
    state: u16,
    run: StateRun,
    /// Robot time before which the state does not begin (a net delay).
    start_at_ns: Option<u64>,
    started: bool,
    catch_up: bool,
    /// The state's tracing span (open while the state runs) and its current step's.
    span: Option<tracing::Span>,
    step_span: Option<tracing::Span>,
}

impl Active {
    /// Opens the state's span and its first step's, once the state begins.
    fn open_spans(&mut self, robot: &str, run: &str, seq: u64) {
        let st = self.run.state();
        let span = tracing::info_span!("state", run = %run, robot = %robot, state = %st.name, slot = self.slot, seq, catch_up = self.catch_up);
        self.step_span = Some(step_span(&span, st, self.run.step(), robot, run));
        self.span = Some(span);
    }

    /// The step moved on: close the last one's span, open the next one's.
    fn next_step(&mut self, robot: &str, run: &str) {
        self.step_span = None;
        if let Some(span) = &self.span
            && self.run.step() < self.run.state().steps.len()
        {
            self.step_span = Some(step_span(
                span,
                self.run.state(),
                self.run.step(),
                robot,
                run,
            ));
        }
    }
}

/// A behavior's span: the step's actions, until its stop event.
fn step_span(
    parent: &tracing::Span,
    st: &manyhands_shared::program::RobotState,
    i: usize,
    robot: &str,
    run: &str,
) -> tracing::Span {
    let behavior = st.steps.get(i).map(|s| {
        s.actions
            .iter()
            .map(|a| {
                let d = format!("{a:?}");
                d.split([' ', '(', '{']).next().unwrap_or("").to_string()
            })
            .collect::<Vec<_>>()
            .join("+")
    });
    let until = st.steps.get(i).map(|s| format!("{:?}", s.until));
    tracing::info_span!(parent: parent, "behavior", run = %run, robot = %robot, state = %st.name, step = i, behavior = behavior.as_deref().unwrap_or("?"), until = until.as_deref().unwrap_or("?"))
}

/// The loop's state.
pub struct Control {
    robot: String,
    program: Arc<FleetProgram>,
    hash: ProgramHash,
    site: Site,
    slot: Option<u16>,
    incarnation: u64,
    report_seq: u64,
    decision_seq: u64,
    epoch: u32,
    ready: bool,
    held: bool,
    master_alive: bool,
    last_master: Instant,
    awaiting: Option<u64>,
    /// The last state this agent finished (slot, state), reported or not.
    finished: Option<(u16, u16)>,
    /// A hold that came while catching up: it stops the catching up too.
    hold_catch_up: bool,
    active: Option<Active>,
    catch_up: VecDeque<(u16, u16)>,
    resume_after: Option<(u16, u16, u16, Option<StepBaseline>)>,
    caught_up_pending: Option<u16>,
    answered_tick: Option<u64>,
    last_stamp: manyhands_basic_nodes::payload::Stamp,
    refused: RefusedCounts,
    /// Whether the last `Holding` report said holding.
    reported_holding: bool,
    ending: Option<Ending>,
}

impl Control {
    /// A loop for `robot` running `program` (it serves `slot`, or stands by).
    pub fn new(
        robot: &str,
        program: Arc<FleetProgram>,
        hash: ProgramHash,
        site: Site,
        incarnation: u64,
    ) -> Control {
        let slot = program.robot_index(robot).map(|i| i as u16);
        Control {
            robot: robot.to_string(),
            program,
            hash,
            site,
            slot,
            incarnation,
            report_seq: 0,
            decision_seq: 0,
            epoch: 0,
            ready: false,
            held: false,
            master_alive: false,
            last_master: Instant::now(),
            awaiting: None,
            finished: None,
            hold_catch_up: false,
            active: None,
            catch_up: VecDeque::new(),
            resume_after: None,
            caught_up_pending: None,
            answered_tick: None,
            last_stamp: Default::default(),
            refused: RefusedCounts::default(),
            reported_holding: false,
            ending: None,
        }
    }

    fn report(&mut self, bus: &Bus, kind: ReportKind) -> u64 {
        self.report_seq += 1;
        let r = Report {
            program: self.hash,
            robot: self.robot.clone(),
            incarnation: self.incarnation,
            seq: self.report_seq,
            tick: self.last_stamp.tick,
            time_ns: self.last_stamp.time_ns,
            kind,
        };
        tracing::debug!(robot = %self.robot, seq = r.seq, kind = ?r.kind, "report");
        bus.report(&r);
        self.report_seq
    }

    fn master_ok(&self) -> bool {
        self.master_alive && self.last_master.elapsed() < MASTER_DEADLINE
    }

    /// Whether the robot must hold now.
    ///
    /// A robot catching up with a slot (a spare replaying a lost robot's approach
    /// and grasp) moves while the master holds the rest of the fleet: the hold is
    /// for it.
    pub fn holding(&self) -> bool {
        let catching_up = !self.hold_catch_up && self.active.as_ref().is_some_and(|a| a.catch_up);
        !self.ready || (self.held && !catching_up) || !self.master_ok()
    }

    fn begin(&mut self, slot: u16, state: u16, delay_ms: u32, catch_up: bool) {
        let st = self.program.machines[slot as usize].states[state as usize].clone();
        let start_at =
            (delay_ms > 0).then(|| self.last_stamp.time_ns + delay_ms as u64 * 1_000_000);
        tracing::info!(robot = %self.robot, state = %st.name, catch_up, "state authorized");
        self.active = Some(Active {
            slot,
            state,
            run: StateRun::new(st, self.site),
            start_at_ns: start_at,
            started: false,
            catch_up,
            span: None,
            step_span: None,
        });
    }

    /// Handles one message from the bus.
    pub fn on_inbound(&mut self, bus: &Bus, m: Inbound) {
        match m {
            Inbound::MasterAlive(alive) => {
                self.master_alive = alive;
                if alive {
                    self.last_master = Instant::now();
                }
                tracing::info!(robot = %self.robot, alive, "master liveliness");
            }
            Inbound::Beat(b) => {
                if b.program == self.hash {
                    self.last_master = Instant::now();
                    self.master_alive = true;
                }
            }
            Inbound::Garbage(what) => {
                self.refused.garbage += 1;
                tracing::warn!(robot = %self.robot, %what, "ignored a malformed message");
            }
            Inbound::Decision(d) => {
                if d.program != self.hash {
                    self.refused.foreign += 1;
                    tracing::warn!(robot = %self.robot, seq = d.seq, "ignored a decision for another program");
                    return;
                }
                if d.seq <= self.decision_seq && self.decision_seq != 0 {
                    self.refused.stale += 1;
                    tracing::warn!(robot = %self.robot, seq = d.seq, latest = self.decision_seq, "ignored a stale decision");
                    return;
                }
                self.last_master = Instant::now();
                self.master_alive = true;
                self.decision_seq = d.seq;
                self.epoch = self.epoch.max(d.epoch);
                if let (Some(awaited), Some((robot, seq))) = (self.awaiting, &d.in_reply_to)
                    && *robot == self.robot
                    && *seq == awaited
                {
                    self.awaiting = None;
                }
                match d.kind {
                    DecisionKind::Start => self.ready = true,
                    DecisionKind::Authorize(list) => {
                        self.ready = true;
                        let mine: Vec<_> =
                            list.into_iter().filter(|a| a.robot == self.robot).collect();
                        for a in mine {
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
                        tracing::info!(robot = %self.robot, %reason, "hold");
                        // A hold that comes while this robot catches up is a new one
                        // (another loss): it stops the catching up too.
                        if self.active.as_ref().is_some_and(|a| a.catch_up) {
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
                    } if robot == self.robot => {
                        tracing::info!(robot = %self.robot, slot, state, step, catch_up = ?catch_up, "resync");
                        self.hold_catch_up = false;
                        let same = self.ready
                            && self.slot == Some(slot)
                            && catch_up.is_empty()
                            && self.active.as_ref().is_some_and(|a| {
                                a.slot == slot && a.state == state && !a.catch_up && a.started
                            });
                        if same {
                            // Cut off but never lost: the state runs on where it held
                            // (restarting it would redo its steps from stale baselines).
                            self.report(bus, ReportKind::CaughtUp { slot });
                            return;
                        }
                        if self.ready
                            && self.slot == Some(slot)
                            && catch_up.is_empty()
                            && self.active.is_none()
                            && self.finished == Some((slot, state))
                        {
                            // The state was finished while cut off and the report lost:
                            // say so again rather than doing it twice.
                            self.report(bus, ReportKind::CaughtUp { slot });
                            let seq = self.report(bus, ReportKind::StateCompleted { slot, state });
                            self.awaiting = Some(seq);
                            return;
                        }
                        self.ready = true;
                        self.slot = Some(slot);
                        self.awaiting = None;
                        self.catch_up = catch_up.into_iter().map(|s| (slot, s)).collect();
                        self.resume_after = start.then_some((slot, state, step, baseline));
                        self.caught_up_pending = Some(slot);
                        self.active = None;
                        self.next_catch_up();
                        if !self.active.as_ref().is_some_and(|x| x.catch_up)
                            && let Some(slot) = self.caught_up_pending.take()
                        {
                            self.report(bus, ReportKind::CaughtUp { slot });
                        }
                    }
                    DecisionKind::Resync { .. } => {}
                    DecisionKind::Stop { reason, completed } => {
                        self.ending = Some(Ending::Stopped { reason, completed });
                    }
                }
            }
        }
    }

    fn next_catch_up(&mut self) {
        if let Some((slot, s)) = self.catch_up.pop_front() {
            self.begin(slot, s, 0, true);
            return;
        }
        if let Some((slot, state, step, baseline)) = self.resume_after.take() {
            let st = self.program.machines[slot as usize].states[state as usize].clone();
            self.active = Some(Active {
                slot,
                state,
                run: StateRun::resume(st, self.site, step as usize, baseline.map(from_wire)),
                start_at_ns: None,
                started: true,
                catch_up: false,
                span: None,
                step_span: None,
            });
            let (robot, run, seq) = (self.robot.clone(), self.hash.short(), self.decision_seq);
            if let Some(a) = self.active.as_mut() {
                a.open_spans(&robot, &run, seq);
            }
        }
    }

    /// One tick: commands and the answer for `frame`.
    pub fn on_tick(
        &mut self,
        bus: &Bus,
        frame: &SensorFrame,
    ) -> (manyhands_basic_nodes::payload::CommandFrame, Answer) {
        let stamp = frame.stamp();
        let dt_ns = stamp.time_ns.saturating_sub(self.last_stamp.time_ns);
        self.last_stamp = stamp;
        // Say when the robot begins or stops holding, once the run has started.
        let holding = self.holding();
        // A held state's clocks stand still: its timeouts count working time only.
        if holding && let Some(a) = self.active.as_mut() {
            a.run.pause(dt_ns);
            if let Some(t) = a.start_at_ns.as_mut() {
                *t += dt_ns;
            }
        }
        if self.ready && holding != self.reported_holding {
            self.reported_holding = holding;
            let reason = match (holding, self.held, self.master_ok()) {
                (false, _, _) => String::new(),
                (true, true, _) => "master hold".to_string(),
                (true, false, false) => "master lost".to_string(),
                (true, false, true) => "not ready".to_string(),
            };
            tracing::info!(run = %self.hash.short(), robot = %self.robot, holding, %reason, tick = stamp.tick, "holding");
            self.report(bus, ReportKind::Holding { holding, reason });
        }
        let mut cmd = StateRun::hold(stamp);
        if !self.holding()
            && let Some(mut a) = self.active.take()
        {
            let due = a.start_at_ns.is_none_or(|t| stamp.time_ns >= t);
            if due {
                if !a.started {
                    a.started = true;
                    a.open_spans(&self.robot, &self.hash.short(), self.decision_seq);
                    let (slot, state) = (a.slot, a.state);
                    if !a.catch_up {
                        self.report(
                            bus,
                            ReportKind::StateStarted {
                                slot,
                                state,
                                baseline: to_wire(Baseline::of(frame)),
                            },
                        );
                    }
                }
                let (c, progress) = a.run.tick(frame);
                cmd = c;
                match progress {
                    Progress::Running => self.active = Some(a),
                    Progress::StepDone(i) => {
                        a.next_step(&self.robot, &self.hash.short());
                        let event = format!("{:?}", a.run.state().steps[i].until);
                        self.report(
                            bus,
                            ReportKind::StepDone {
                                slot: a.slot,
                                state: a.state,
                                step: i as u16,
                                event,
                                next_baseline: to_wire(Baseline::of(frame)),
                            },
                        );
                        self.active = Some(a);
                    }
                    Progress::StateDone => {
                        if a.catch_up {
                            tracing::info!(robot = %self.robot, state = a.state, "caught up a state");
                            self.next_catch_up();
                            if self.catch_up.is_empty()
                                && !self.active.as_ref().is_some_and(|x| x.catch_up)
                                && let Some(slot) = self.caught_up_pending.take()
                            {
                                self.report(bus, ReportKind::CaughtUp { slot });
                            }
                        } else {
                            let seq = self.report(
                                bus,
                                ReportKind::StateCompleted {
                                    slot: a.slot,
                                    state: a.state,
                                },
                            );
                            self.awaiting = Some(seq);
                            self.finished = Some((a.slot, a.state));
                        }
                    }
                    Progress::TimedOut { step, event } => {
                        self.report(
                            bus,
                            ReportKind::Fault {
                                slot: Some(a.slot),
                                state: Some(a.state),
                                reason: format!("step {step} timed out waiting for {event}"),
                            },
                        );
                        // The robot holds where it is until the master decides.
                        self.held = true;
                    }
                }
            } else {
                self.active = Some(a);
            }
        }
        self.answered_tick = Some(stamp.tick);
        (cmd, self.answer(stamp, self.flags()))
    }

    /// What the agent tells the world with every answer: ready, standing by (no
    /// slot), awaiting the master's reply to a completion, done.
    fn flags(&self) -> u32 {
        let mut flags = 0;
        if self.ready {
            flags |= answer_flags::READY;
        }
        if self.slot.is_none() {
            flags |= answer_flags::STANDBY;
        }
        if self.awaiting.is_some() && self.master_ok() {
            flags |= answer_flags::AWAITING;
        }
        if self.ending.is_some() {
            flags |= answer_flags::DONE;
        }
        flags
    }

    fn answer(&self, stamp: manyhands_basic_nodes::payload::Stamp, flags: u32) -> Answer {
        Answer {
            stamp,
            decision_seq: self.decision_seq,
            flags,
            pid: std::process::id(),
        }
    }

    /// The answer to a start-gate frame: whether the agent is ready, nothing else.
    pub fn gate_answer(&self, stamp: manyhands_basic_nodes::payload::Stamp) -> Answer {
        self.answer(
            stamp,
            self.flags() & (answer_flags::READY | answer_flags::STANDBY),
        )
    }

    /// The answer to re-send for the tick already answered (after a decision came in).
    pub fn reanswer(&self) -> Option<Answer> {
        self.answered_tick
            .map(|_| self.answer(self.last_stamp, self.flags()))
    }

    /// Latest decision seen.
    pub fn decision_seq(&self) -> u64 {
        self.decision_seq
    }

    /// The slot served.
    pub fn slot(&self) -> Option<u16> {
        self.slot
    }

    /// What the agent has refused so far.
    pub fn refused(&self) -> RefusedCounts {
        self.refused
    }

    /// Why the loop should end, if it should.
    pub fn ending(&self) -> Option<&Ending> {
        self.ending.as_ref()
    }
}

/// Runs the loop until the master stops the run or `stop` is set.
pub fn run(
    node: &Node<ipc::Service>,
    nodes: &ControllerNodes,
    bus: &Bus,
    inbox: &Receiver<Inbound>,
    control: &mut Control,
    shared: &Arc<Shared>,
    robot_type: &str,
) -> Result<Ending, PortError> {
    let robot = control.robot.clone();
    let wake = wake_listener(node, &robot)?;
    let waitset = WaitSetBuilder::new()
        .signal_handling_mode(SignalHandlingMode::Disabled)
        .create::<ipc::Service>()
        .map_err(|e| PortError::Open {
            what: "waitset".into(),
            reason: format!("{e:?}"),
        })?;
    let _g1 = waitset
        .attach_notification(nodes.ticked())
        .map_err(|e| PortError::Open {
            what: "attach tick".into(),
            reason: format!("{e:?}"),
        })?;
    let _g2 = waitset
        .attach_notification(&wake)
        .map_err(|e| PortError::Open {
            what: "attach wake".into(),
            reason: format!("{e:?}"),
        })?;
    let slot = control.slot();
    control.report(
        bus,
        ReportKind::Joined {
            robot_type: robot_type.to_string(),
            pid: std::process::id(),
            slot,
        },
    );
    let mut last_joined = Instant::now();
    let mut last_tick: Option<u64> = None;
    loop {
        waitset
            .wait_and_process_once_with_timeout(
                |_| CallbackProgression::Continue,
                Duration::from_millis(100),
            )
            .map_err(|e| PortError::Io {
                what: "waitset".into(),
                reason: format!("{e:?}"),
            })?;
        drain(&wake)?;
        let ticked = drain(nodes.ticked())? > 0;
        let mut decided = false;
        while let Ok(m) = inbox.try_recv() {
            decided |= matches!(m, Inbound::Decision(_));
            control.on_inbound(bus, m);
        }
        if shared.stop.load(Ordering::Relaxed) {
            return Ok(Ending::Interrupted);
        }
        if let Some(e) = control.ending() {
            // Tell the world this controller is done, so it can end the run.
            if let Some(a) = control.reanswer() {
                nodes.answer_only(a)?;
            }
            return Ok(e.clone());
        }
        // Until the master has taken us in, say who we are now and then.
        if !control.ready && last_joined.elapsed() > Duration::from_millis(500) {
            last_joined = Instant::now();
            let slot = control.slot();
            control.report(
                bus,
                ReportKind::Joined {
                    robot_type: robot_type.to_string(),
                    pid: std::process::id(),
                    slot,
                },
            );
        }
        let frame = nodes.read()?;
        let tick = frame.stamp().tick;
        if ticked && frame.status.hold_reason == hold_reason::STARTING {
            // The world's start gate: say whether we are ready, act on nothing.
            nodes.answer_only(control.gate_answer(frame.stamp()))?;
        } else if ticked && last_tick != Some(tick) {
            // A new tick: run the behaviors once for it.
            let (cmd, answer) = control.on_tick(bus, &frame);
            nodes.send(&cmd, answer)?;
            last_tick = Some(tick);
        } else if (ticked || decided)
            && let Some(a) = control.reanswer()
        {
            // The same tick again (the world waits at its start gate), or a decision
            // came in after answering: say what we know now.
            nodes.answer_only(a)?;
        }
        shared
            .decision_seq
            .store(control.decision_seq(), Ordering::Relaxed);
        if tick != manyhands_basic_nodes::payload::GATE_TICK {
            shared.tick.store(tick, Ordering::Relaxed);
        }
        shared.holding.store(control.holding(), Ordering::Relaxed);
        if let Ok(mut r) = shared.refused.lock() {
            *r = control.refused();
        }
    }
}
