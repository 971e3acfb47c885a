//! The master's loop: assemble the fleet, execute the coordination net, publish every
//! authorization, journal everything, watch the robots' health and recover.

use std::path::PathBuf;
use std::sync::Arc;
use std::sync::mpsc::{Receiver, RecvTimeoutError, channel};
use std::time::{Duration, Instant};

use manyhands_fleet_bus::zenoh::liveliness::LivelinessToken;
use manyhands_fleet_bus::zenoh::{Session, Wait};
use manyhands_fleet_bus::{LEASE_MS, Role, open};
use manyhands_shared::journal::{Entry, Event, Writer};
use manyhands_shared::keys::FleetKeys;
use manyhands_shared::program::{FleetProgram, ProgramHash, decode_program};
use manyhands_shared::protocol::{
    Authorization, Decision, DecisionKind, Heartbeat, Kind, MasterBeat, Report, ReportKind,
    StepBaseline, encode,
};

use crate::bus::{In, declare};
use crate::coordinator::{Coordinator, Grant};
use crate::registry::{Refused, Registry};

/// What to do when a robot is lost.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Policy {
    /// Wait this long for the lost robot's agent to come back (a supervisor restarts it).
    pub rejoin_wait: Duration,
    /// Then hand its work to an idle robot of the same capability, if there is one.
    pub reassign: bool,
    /// Give up on a recovery after this long.
    pub recovery_timeout: Duration,
}

/// Where the program comes from.
#[derive(Debug, Clone)]
pub enum ProgramSource {
    /// A `.fleet` file.
    File(PathBuf),
    /// Published by the teacher on `mh/F/program`.
    Published,
}

/// How the master runs.
#[derive(Debug, Clone)]
pub struct Config {
    /// The fleet's id.
    pub fleet: String,
    /// How it joins the bus.
    pub role: Role,
    /// The program.
    pub program: ProgramSource,
    /// The journal file.
    pub journal: PathBuf,
    /// How long to wait for the fleet to assemble.
    pub assemble_timeout: Duration,
    /// A robot without a heartbeat for this long is lost.
    pub heartbeat_deadline: Duration,
    /// The fault policy.
    pub policy: Policy,
}

/// Per slot: the state in progress and where it is.
#[derive(Debug, Clone, Default)]
pub(crate) struct SlotState {
    pub active: Option<u16>,
    pub step: u16,
    pub baseline: Option<StepBaseline>,
    pub since: Option<Instant>,
}

/// Where the run is.
#[derive(Debug, Clone, PartialEq)]
pub(crate) enum Phase {
    /// Waiting for every robot of the program.
    Assembling { deadline: Instant },
    /// Running the net.
    Running,
    /// A robot is lost; the fleet holds.
    Recovering {
        slot: u16,
        lost: String,
        since: Instant,
        stage: Stage,
    },
    /// A restarted master waits for the fleet to catch up.
    Resuming {
        pending: Vec<String>,
        since: Instant,
    },
    /// Over.
    Done { completed: bool, reason: String },
}

/// Stages of a recovery.
#[derive(Debug, Clone, PartialEq)]
pub(crate) enum Stage {
    /// Waiting for the lost robot's agent to come back.
    AwaitRejoin { until: Instant },
    /// A robot (the restarted one, or a spare) is catching up with the slot.
    AwaitCatchUp { robot: String },
}

/// The master.
pub struct Master {
    pub(crate) cfg: Config,
    pub(crate) session: Session,
    pub(crate) keys: FleetKeys,
    pub(crate) program: Arc<FleetProgram>,
    pub(crate) bytes: Vec<u8>,
    pub(crate) hash: ProgramHash,
    pub(crate) epoch: u32,
    pub(crate) seq: u64,
    pub(crate) coord: Coordinator,
    pub(crate) slot_robot: Vec<String>,
    pub(crate) slots: Vec<SlotState>,
    pub(crate) registry: Registry,
    pub(crate) phase: Phase,
    pub(crate) journal: Writer,
    pub(crate) refused: Refused,
    pub(crate) faults: Vec<String>,
    pub(crate) started: Instant,
    rx: Receiver<In>,
    _token: LivelinessToken,
    last_beat: Instant,
}

impl std::fmt::Debug for Master {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Master")
            .field("fleet", &self.cfg.fleet)
            .field("phase", &self.phase)
            .finish_non_exhaustive()
    }
}

fn wait_for_program(rx: &Receiver<In>, within: Duration) -> anyhow::Result<Vec<u8>> {
    let deadline = Instant::now() + within;
    loop {
        let left = deadline.saturating_duration_since(Instant::now());
        match rx.recv_timeout(left) {
            Ok(In::Published(b)) => match decode_program(&b) {
                Ok(_) => return Ok(b),
                Err(e) => tracing::warn!(error = %e, "refused a published program"),
            },
            Ok(In::Status(q)) => {
                let _ = q
                    .reply(q.key_expr().clone(), r#"{"phase":"waiting for a program"}"#)
                    .wait();
            }
            Ok(_) => {}
            Err(RecvTimeoutError::Timeout) => {
                anyhow::bail!("no program was published within {within:?}")
            }
            Err(RecvTimeoutError::Disconnected) => anyhow::bail!("the bus closed"),
        }
    }
}

impl Master {
    /// Opens the bus and the journal, loads the program (or resumes from the journal).
    pub fn start(cfg: Config) -> anyhow::Result<Master> {
        let keys = FleetKeys::new(&cfg.fleet);
        // A program file is read and verified before anything starts.
        let from_file = match &cfg.program {
            ProgramSource::File(p) => {
                let bytes = std::fs::read(p)
                    .map_err(|e| anyhow::anyhow!("{}: cannot read: {e}", p.display()))?;
                let decoded = decode_program(&bytes)
                    .map_err(|e| anyhow::anyhow!("{}: the program is refused: {e}", p.display()))?;
                Some((bytes, decoded))
            }
            ProgramSource::Published => None,
        };
        let session = open(&cfg.role, LEASE_MS)?;
        let (tx, rx) = channel();
        declare(&session, &keys, tx)?;
        let (bytes, (program, hash)) = match from_file {
            Some(x) => x,
            None => {
                let bytes = wait_for_program(&rx, cfg.assemble_timeout)?;
                let decoded = decode_program(&bytes)
                    .map_err(|e| anyhow::anyhow!("the published program is refused: {e}"))?;
                (bytes, decoded)
            }
        };
        let program = Arc::new(program);
        let (journal, old, torn) = Writer::open(&cfg.journal, Duration::from_millis(5))?;
        if torn {
            tracing::warn!(journal = %cfg.journal.display(), "dropped a torn last journal record");
        }
        let token = session
            .liveliness()
            .declare_token(keys.master_alive())
            .wait()
            .map_err(|e| anyhow::anyhow!("master liveliness token: {e}"))?;
        let n = program.robots.len();
        let mut m = Master {
            slot_robot: program.robots.iter().map(|r| r.id.clone()).collect(),
            slots: vec![SlotState::default(); n],
            coord: Coordinator::new(program.clone()),
            program,
            bytes,
            hash,
            epoch: 1,
            seq: 0,
            keys,
            session,
            registry: Registry::default(),
            phase: Phase::Assembling {
                deadline: Instant::now() + cfg.assemble_timeout,
            },
            journal,
            refused: Refused::default(),
            faults: Vec::new(),
            started: Instant::now(),
            rx,
            _token: token,
            last_beat: Instant::now() - Duration::from_secs(1),
            cfg,
        };
        m.replay(&old)?;
        m.journal.append(Event::Opened {
            program: hash,
            epoch: m.epoch,
            fleet: m.cfg.fleet.clone(),
        })?;
        m.journal.sync()?;
        Ok(m)
    }

    /// Rebuilds the run from the journal of a previous master.
    fn replay(&mut self, old: &[Entry]) -> anyhow::Result<()> {
        if old.is_empty() {
            return Ok(());
        }
        let mut prior_epoch = 0;
        for e in old {
            match &e.event {
                Event::Opened { program, epoch, .. } => {
                    if *program != self.hash {
                        anyhow::bail!(
                            "{}: the journal is of program {}, this is {}",
                            self.cfg.journal.display(),
                            program.short(),
                            self.hash.short()
                        );
                    }
                    prior_epoch = prior_epoch.max(*epoch);
                }
                Event::Decision(d) => self.seq = self.seq.max(d.seq),
                Event::Fired { transition } => self.coord.replay(*transition)?,
                Event::SlotServed { slot, robot } => {
                    if let Some(s) = self.slot_robot.get_mut(*slot as usize) {
                        *s = robot.clone();
                    }
                }
                Event::Report(r) => {
                    // Who had joined, and the reports already taken (later copies
                    // are stale): a running agent does not join again.
                    let info = self.registry.entry(&r.robot, "");
                    if r.incarnation > info.incarnation {
                        info.incarnation = r.incarnation;
                        info.report_seq = r.seq;
                    } else if r.incarnation == info.incarnation {
                        info.report_seq = info.report_seq.max(r.seq);
                    }
                    if let ReportKind::Joined {
                        robot_type, slot, ..
                    } = &r.kind
                    {
                        info.robot_type = robot_type.clone();
                        info.joined = true;
                        info.joined_slot = *slot;
                    }
                    self.track(r)
                }
                Event::Closed { completed, reason } => {
                    self.phase = Phase::Done {
                        completed: *completed,
                        reason: reason.clone(),
                    };
                }
                _ => {}
            }
        }
        self.epoch = prior_epoch + 1;
        // Decisions not yet on disk when the old master died may have been heard:
        // numbers continue well past anything a batch could have held.
        // One gap per master that opened the journal before: a master that died
        // before syncing any decision of its own left no trace of its numbers but
        // its `Opened` record.
        if self.seq > 0 {
            let masters = old
                .iter()
                .filter(|e| matches!(e.event, Event::Opened { .. }))
                .count() as u64;
            self.seq += SEQ_GAP_ON_RESUME * masters.max(1);
        }
        if !matches!(self.phase, Phase::Done { .. }) && self.seq > 0 {
            tracing::info!(
                epoch = self.epoch,
                seq = self.seq,
                "resuming from the journal"
            );
            self.phase = Phase::Resuming {
                pending: self.slot_robot.clone(),
                since: Instant::now(),
            };
        }
        Ok(())
    }

    /// Follows a slot's progress from a report (live, or replayed).
    pub(crate) fn track(&mut self, r: &Report) {
        match &r.kind {
            ReportKind::StateStarted {
                slot,
                state,
                baseline,
            } => {
                if let Some(s) = self.slots.get_mut(*slot as usize) {
                    *s = SlotState {
                        active: Some(*state),
                        step: 0,
                        baseline: Some(*baseline),
                        since: Some(Instant::now()),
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
                if let Some(s) = self.slots.get_mut(*slot as usize)
                    && s.active == Some(*state)
                {
                    s.step = step + 1;
                    s.baseline = Some(*next_baseline);
                }
            }
            ReportKind::StateCompleted { slot, .. } => {
                if let Some(s) = self.slots.get_mut(*slot as usize) {
                    *s = SlotState::default();
                }
            }
            _ => {}
        }
    }

    /// Publishes a decision (journaled durably first).
    pub(crate) fn decide(
        &mut self,
        kind: DecisionKind,
        in_reply_to: Option<(String, u64)>,
    ) -> anyhow::Result<()> {
        self.seq += 1;
        let d = Decision {
            program: self.hash,
            epoch: self.epoch,
            seq: self.seq,
            in_reply_to,
            kind,
        };
        self.journal.append(Event::Decision(d.clone()))?;
        // What lets robots move (or ends the run) is durable before anyone hears of
        // it, so a restarted master never grants it twice. An `Ack` grants nothing
        // and a `Hold` only stops robots: they go out at once and reach the disk with
        // the next batch (a restarted master skips ahead in sequence numbers, so one
        // lost with a crash is never reused).
        if !matches!(d.kind, DecisionKind::Ack | DecisionKind::Hold { .. }) {
            self.journal.sync()?;
        }
        let run = self.cfg.fleet.as_str();
        tracing::info!(run, seq = d.seq, kind = ?d.kind, "decision");
        if let DecisionKind::Authorize(list) = &d.kind {
            for a in list {
                let state = self.program.state_name(a.slot, a.state).unwrap_or("?");
                tracing::info!(run, robot = %a.robot, state, slot = a.slot, seq = d.seq, "authorized");
            }
        }
        self.session
            .put(self.keys.decision(), encode(Kind::Decision, &d))
            .wait()
            .map_err(|e| anyhow::anyhow!("publish decision: {e}"))?;
        Ok(())
    }

    /// Authorizes what the net allows now, answering `in_reply_to` (an `Ack` if nothing).
    pub(crate) fn authorize(&mut self, in_reply_to: Option<(String, u64)>) -> anyhow::Result<()> {
        let before = self.coord.fired().len();
        let grants: Vec<Grant> = self.coord.grants();
        // One record per firing: a joint start grants several robots at once.
        for &t in &self.coord.fired()[before..].to_vec() {
            self.journal.append(Event::Fired { transition: t })?;
        }
        let mut seen = std::collections::BTreeSet::new();
        for g in &grants {
            seen.insert(g.transition);
        }
        let auths: Vec<Authorization> = grants
            .iter()
            .map(|g| Authorization {
                robot: self.slot_robot[g.robot as usize].clone(),
                slot: g.robot,
                state: g.state,
                delay_ms: g.delay_ms,
            })
            .collect();
        if auths.is_empty() {
            if self.coord.complete() {
                // The last completion is answered by the end of the run itself, so
                // the world stops on the same tick every time.
                return self.finish_replying(
                    true,
                    "every robot finished its program".into(),
                    in_reply_to,
                );
            }
            if in_reply_to.is_some() {
                self.decide(DecisionKind::Ack, in_reply_to)?;
            }
        } else {
            self.decide(DecisionKind::Authorize(auths), in_reply_to)?;
        }
        if self.coord.complete() {
            self.finish(true, "every robot finished its program".into())?;
        }
        Ok(())
    }

    /// Ends the run.
    pub(crate) fn finish(&mut self, completed: bool, reason: String) -> anyhow::Result<()> {
        self.finish_replying(completed, reason, None)
    }

    /// Ends the run, answering a report.
    fn finish_replying(
        &mut self,
        completed: bool,
        reason: String,
        in_reply_to: Option<(String, u64)>,
    ) -> anyhow::Result<()> {
        if matches!(self.phase, Phase::Done { .. }) {
            return Ok(());
        }
        self.decide(
            DecisionKind::Stop {
                reason: reason.clone(),
                completed,
            },
            in_reply_to,
        )?;
        self.journal.append(Event::Closed {
            completed,
            reason: reason.clone(),
        })?;
        self.journal.sync()?;
        tracing::info!(completed, %reason, "run over");
        self.phase = Phase::Done { completed, reason };
        Ok(())
    }

    fn beat(&mut self) {
        if self.last_beat.elapsed() >= Duration::from_millis(100) {
            self.last_beat = Instant::now();
            let b = MasterBeat {
                program: self.hash,
                epoch: self.epoch,
                seq: self.seq,
            };
            let _ = self
                .session
                .put(self.keys.master_beat(), encode(Kind::MasterBeat, &b))
                .wait();
        }
    }

    fn on_heartbeat(&mut self, h: Heartbeat) {
        if h.program != self.hash {
            self.refused.wrong_hash += 1;
            return;
        }
        let t = self.registry.entry(&h.robot, "").clone();
        let r = self.registry.entry(&h.robot, &t.robot_type);
        r.last_heartbeat = Some(Instant::now());
        r.holding = h.holding;
        r.decision_seq = h.decision_seq;
        r.refused = h.refused;
    }

    /// Runs until the run is over; then keeps answering status for `linger`.
    pub fn run(&mut self, linger: Duration) -> anyhow::Result<(bool, String)> {
        self.run_until(linger, &std::sync::atomic::AtomicBool::new(false))
    }

    /// Runs until the run is over or `stop` is set (SIGTERM: `fleet down`); a stop
    /// ends the run cleanly — every robot told to stop and hold, the journal closed.
    pub fn run_until(
        &mut self,
        linger: Duration,
        stop: &std::sync::atomic::AtomicBool,
    ) -> anyhow::Result<(bool, String)> {
        let mut done_at: Option<Instant> = None;
        loop {
            if stop.load(std::sync::atomic::Ordering::Relaxed)
                && !matches!(self.phase, Phase::Done { .. })
            {
                tracing::info!("stop requested: ending the run");
                self.finish(false, "stopped by the operator (SIGTERM)".into())?;
            }
            match self.rx.recv_timeout(Duration::from_millis(10)) {
                Ok(m) => self.handle(m)?,
                Err(RecvTimeoutError::Timeout) => {}
                Err(RecvTimeoutError::Disconnected) => anyhow::bail!("the bus closed"),
            }
            self.beat();
            self.journal.tick()?;
            self.periodic()?;
            if let Phase::Done { completed, reason } = &self.phase {
                let at = *done_at.get_or_insert_with(Instant::now);
                if at.elapsed() >= linger {
                    return Ok((*completed, reason.clone()));
                }
            }
        }
    }

    fn handle(&mut self, m: In) -> anyhow::Result<()> {
        match m {
            In::Report(r) => self.on_report(r)?,
            In::Heartbeat(h) => self.on_heartbeat(h),
            In::Bad(key, why) => {
                self.refused.garbage += 1;
                tracing::warn!(%key, %why, "refused a malformed message");
            }
            In::Robot(robot, rtype, up) => self.on_token(&robot, &rtype, up)?,
            In::Status(q) => {
                let body = crate::status::json(self).to_string();
                let _ = q.reply(q.key_expr().clone(), body).wait();
            }
            In::Program(q) => {
                let _ = q.reply(q.key_expr().clone(), self.bytes.clone()).wait();
            }
            In::Published(b) => {
                if decode_program(&b).map(|(_, h)| h) != Ok(self.hash) {
                    tracing::warn!(
                        "a different program was published while this one runs: ignored"
                    );
                }
            }
        }
        Ok(())
    }

    fn on_token(&mut self, robot: &str, rtype: &str, up: bool) -> anyhow::Result<()> {
        let r = self.registry.entry(robot, rtype);
        r.robot_type = rtype.to_string();
        r.token = up;
        if up {
            self.journal.append(Event::RobotUp {
                robot: robot.into(),
                robot_type: rtype.into(),
            })?;
        } else if let Some(slot) = self.slot_robot.iter().position(|s| s == robot)
            && !matches!(self.phase, Phase::Done { .. } | Phase::Assembling { .. })
        {
            self.lose(
                slot as u16,
                robot,
                "its liveliness token went away (the agent died)",
            )?;
        }
        Ok(())
    }

    fn known(&self, robot: &str) -> bool {
        self.slot_robot.iter().any(|s| s == robot)
            || self
                .program
                .catalog
                .robots()
                .iter()
                .any(|(id, _)| id == robot)
    }

    fn on_report(&mut self, r: Report) -> anyhow::Result<()> {
        if r.program != self.hash {
            self.refused.wrong_hash += 1;
            tracing::warn!(robot = %r.robot, "refused a report for another program");
            return Ok(());
        }
        if !self.known(&r.robot) {
            self.refused.unknown_robot += 1;
            tracing::warn!(robot = %r.robot, "refused a report from an unknown robot");
            return Ok(());
        }
        let rtype = self
            .registry
            .get(&r.robot)
            .map(|x| x.robot_type.clone())
            .unwrap_or_default();
        let info = self.registry.entry(&r.robot, &rtype);
        if r.incarnation < info.incarnation
            || (r.incarnation == info.incarnation && r.seq <= info.report_seq)
        {
            self.refused.stale += 1;
            tracing::warn!(robot = %r.robot, seq = r.seq, incarnation = r.incarnation, "refused a stale report");
            return Ok(());
        }
        let rejoined = r.incarnation > info.incarnation && info.incarnation != 0;
        info.incarnation = r.incarnation;
        info.report_seq = r.seq;
        info.last_report = Some(Instant::now());
        self.journal.append(Event::Report(r.clone()))?;
        tracing::info!(run = %self.cfg.fleet, robot = %r.robot, seq = r.seq, tick = r.tick, kind = report_name(&r.kind), "report");
        let serving = |m: &Master, slot: u16| {
            m.slot_robot
                .get(slot as usize)
                .is_some_and(|s| *s == r.robot)
        };
        match &r.kind {
            ReportKind::Joined {
                robot_type, slot, ..
            } => {
                let info = self.registry.entry(&r.robot, robot_type);
                info.robot_type = robot_type.clone();
                info.joined = true;
                info.joined_slot = *slot;
                if let Some(i) = self.program.robot_index(&r.robot)
                    && self.program.robots[i].robot_type != *robot_type
                {
                    let reason = format!(
                        "{} is a {robot_type} robot, but the program's slot {} needs a {}: refused",
                        r.robot, self.program.robots[i].id, self.program.robots[i].robot_type
                    );
                    tracing::error!("{reason}");
                    self.registry.entry(&r.robot, robot_type).joined = false;
                    if !self.faults.contains(&reason) {
                        self.faults.push(reason.clone());
                        self.journal.append(Event::Fault {
                            robot: Some(r.robot.clone()),
                            reason,
                        })?;
                    }
                    return Ok(());
                }
                crate::recovery::on_joined(self, &r.robot, rejoined)?;
            }
            ReportKind::StateStarted { slot, .. } | ReportKind::StepDone { slot, .. } => {
                if serving(self, *slot) {
                    self.track(&r);
                } else {
                    self.refused.foreign += 1;
                }
            }
            ReportKind::StateCompleted { slot, state } => {
                if !serving(self, *slot) {
                    self.refused.foreign += 1;
                    return Ok(());
                }
                match self.coord.finish(*slot, *state) {
                    Ok(()) => {
                        if let Some(t) = self.coord.last_fired() {
                            self.journal.append(Event::Fired { transition: t })?;
                        }
                        self.track(&r);
                        self.authorize(Some((r.robot.clone(), r.seq)))?;
                    }
                    Err(e) => {
                        self.refused.foreign += 1;
                        tracing::warn!(robot = %r.robot, error = %e, "refused a completion");
                        self.decide(DecisionKind::Ack, Some((r.robot.clone(), r.seq)))?;
                    }
                }
            }
            ReportKind::CaughtUp { slot } => crate::recovery::on_caught_up(self, &r.robot, *slot)?,
            // Journaled above; the timeline and the fault checks read it.
            ReportKind::Holding { .. } => {}
            ReportKind::Fault { reason, .. } => {
                let reason = format!("{} reported: {reason}", r.robot);
                self.faults.push(reason.clone());
                self.journal.append(Event::Fault {
                    robot: Some(r.robot.clone()),
                    reason: reason.clone(),
                })?;
                self.decide(
                    DecisionKind::Hold {
                        reason: reason.clone(),
                    },
                    None,
                )?;
                self.finish(false, reason)?;
            }
        }
        Ok(())
    }

    /// Robot `robot` serving `slot` is lost.
    pub(crate) fn lose(&mut self, slot: u16, robot: &str, why: &str) -> anyhow::Result<()> {
        if self.registry.get(robot).is_some_and(|r| r.lost) {
            return Ok(());
        }
        self.registry.entry(robot, "").lost = true;
        let reason = format!("{robot} lost: {why}");
        tracing::warn!(run = %self.cfg.fleet, robot, %reason, "fault");
        self.faults.push(reason.clone());
        self.journal.append(Event::Fault {
            robot: Some(robot.into()),
            reason: reason.clone(),
        })?;
        if matches!(
            self.phase,
            Phase::Running | Phase::Resuming { .. } | Phase::Recovering { .. }
        ) {
            self.decide(
                DecisionKind::Hold {
                    reason: reason.clone(),
                },
                None,
            )?;
        }
        crate::recovery::on_loss(self, slot, robot)
    }

    fn periodic(&mut self) -> anyhow::Result<()> {
        match self.phase.clone() {
            Phase::Assembling { deadline } => crate::recovery::assemble(self, deadline)?,
            Phase::Running | Phase::Resuming { .. } | Phase::Recovering { .. } => {
                let deadline = self.cfg.heartbeat_deadline;
                let lost: Vec<(u16, String)> = self
                    .slot_robot
                    .iter()
                    .enumerate()
                    .filter(|(_, id)| {
                        self.registry.get(id).is_some_and(|r| {
                            !r.lost && r.last_heartbeat.is_some_and(|t| t.elapsed() > deadline)
                        })
                    })
                    .map(|(i, id)| (i as u16, id.clone()))
                    .collect();
                for (slot, id) in lost {
                    self.lose(
                        slot,
                        &id,
                        &format!("no heartbeat for {} ms", deadline.as_millis()),
                    )?;
                }
                crate::recovery::tick(self)?;
            }
            Phase::Done { .. } => {}
        }
        Ok(())
    }
}

/// How far a restarted master's decision numbers jump past the journal's last.
const SEQ_GAP_ON_RESUME: u64 = 1 << 20;

/// A report's kind, for traces.
fn report_name(k: &ReportKind) -> &'static str {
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
