//! The master's logic, pure: reports, heartbeats, liveliness changes and the time
//! go in; what to journal, what to make durable and what to publish come out, in
//! order, as [`Effect`]s the server carries out. No network, no file and no clock
//! of its own, so it runs in a unit test, on a mock clock, and under property tests
//! that restart it from its own journal.
//!
//! - [`mod@self`]: the state of a run and its accessors;
//! - `decide`: decisions (numbered, journalled before published), authorizations,
//!   the end of the run, carrying out the recovery's actions;
//! - `inbound`: reports, heartbeats, liveliness tokens, the timers;
//! - `resend`: decisions a robot's heartbeat shows were lost on their way, sent
//!   again;
//! - `facts`: what the recovery asks of the fleet;
//! - `replay`: a restarted master rebuilt from the journal.

mod decide;
mod facts;
mod inbound;
mod replay;
mod resend;

use std::sync::Arc;
use std::time::{Duration, Instant};

use manyhands_shared::journal::Event;
use manyhands_shared::program::{FleetProgram, ProgramHash};
use manyhands_shared::protocol::{Decision, MasterBeat, StepBaseline};
use manyhands_shared::runtime::Deadlines;

use crate::coordinator::Coordinator;
use crate::recovery::{Policy, Recovery};
use crate::refused::{RefusalLog, Refused};
use crate::registry::Registry;

/// Something the server must do, in the order given.
#[derive(Debug, Clone, PartialEq)]
pub enum Effect {
    /// Append a record to the journal.
    Journal(Event),
    /// Make every record appended so far durable before going on.
    Sync,
    /// Make every record appended so far durable soon, without waiting (after an
    /// authorization is published: the agents are its witnesses meanwhile).
    SyncSoon,
    /// Publish a decision (already journalled).
    Publish(Decision),
    /// Publish again a decision published before: a robot's heartbeat shows it
    /// was lost on its way there ([`RESEND_AT_ONCE`]).
    Resend(Decision),
    /// Log a summary of refused messages.
    LogRefusals(String),
}

/// Per slot: the state in progress and where it is.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct SlotProgress {
    /// The state running, if one runs.
    pub active: Option<u16>,
    /// Its step.
    pub step: u16,
    /// The step's baseline, from the robot's report.
    pub baseline: Option<StepBaseline>,
    /// Since when (robot time of the report, ns).
    pub since_ns: Option<u64>,
    /// Since when, on the master's clock.
    pub since: Option<Instant>,
}

/// Where the run is.
#[derive(Debug, Clone, PartialEq)]
pub enum Phase {
    /// Waiting for every robot of the program, until the deadline.
    Assembling {
        /// When the master gives up.
        deadline: Instant,
    },
    /// Running the net (a recovery may hold the fleet: see [`Core::recovery`]).
    Running,
    /// Over.
    Done {
        /// Whether every robot finished its program.
        completed: bool,
        /// Why it ended.
        reason: String,
    },
}

/// What a master is made with.
#[derive(Debug, Clone)]
pub struct Settings {
    /// The fleet's id.
    pub fleet: String,
    /// How long to wait for the fleet to assemble.
    pub assemble_timeout: Duration,
    /// When a robot is lost.
    pub deadlines: Deadlines,
    /// What to do then.
    pub policy: Policy,
    /// The run's decision key: every master of the run seals its decisions with
    /// it, and takes back only sealed ones from the agents' witnesses.
    pub decision_key: [u8; 32],
}

/// How far a restarted master's decision numbers jump past the journal's last,
/// per master that may have published decisions the journal lacks: the last
/// decision's author and every master that opened the journal after it (decisions
/// not yet on disk when one died may have been heard, and a number is never issued
/// twice). Masters before the last decision's author need no room: it numbered past
/// them already. So the jump stays one gap per restart, within what agents accept
/// (a gap counted per master that ever opened the journal outgrew the agents'
/// slack at the fourth restart, and every agent refused the master).
pub const SEQ_GAP_ON_RESUME: u64 = 1 << 20;

/// How many of its latest decisions a master keeps to send again.
pub const RESEND_KEPT: usize = 4096;
/// How many decisions a master sends again at once to a robot whose heartbeat
/// says it lacks decisions: the agent holds what came after the gap and takes it
/// all once the missing ones come. A robot is sent decisions again at most once
/// per beat period, and a decision at most once per beat period for all of them
/// (every agent hears it).
pub const RESEND_AT_ONCE: usize = 32;

/// How often refused messages are summarised in the log.
pub const REFUSAL_SUMMARY_INTERVAL: Duration = Duration::from_secs(5);

/// The master's state.
#[derive(Debug, Clone)]
pub struct Core {
    settings: Settings,
    program: Arc<FleetProgram>,
    hash: ProgramHash,
    epoch: u32,
    seq: u64,
    coord: Coordinator,
    slot_robot: Vec<String>,
    progress: Vec<SlotProgress>,
    registry: Registry,
    recovery: Recovery,
    phase: Phase,
    faults: Vec<String>,
    refused: RefusalLog,
    started: Instant,
    /// When the master last ran its timers, and since when it has been attentive:
    /// after a stall (the machine busy), heartbeat silence counts from its end.
    last_tick: Option<Instant>,
    attentive_since: Instant,
    /// Incarnations this master issued so far.
    issued_count: u64,
    /// Per earlier master (epoch), the last of its decisions the journal held
    /// when this master started.
    journal_heads: Vec<(u32, u64)>,
    /// This master's first decision number: every earlier master's are below.
    first_seq: u64,
    /// A restarted master gathers the agents' witnesses until then, at most: it
    /// resynchronises nobody and authorizes nothing before every robot serving a
    /// slot has witnessed (`inbound::gathering`).
    gather_until: Option<Instant>,
    /// Whether the journal shows the run started (its first authorization is
    /// durable): until then an authorization is synced before it is published,
    /// since a master that finds the run not started assembles it again and
    /// gathers no witnesses.
    run_on_disk: bool,
    /// Decisions of earlier masters it adopted from a witness (those the journal
    /// held are known from `journal_heads`).
    adopted: std::collections::BTreeSet<u64>,
    /// This master's latest decisions, oldest first, to send again (at most
    /// [`RESEND_KEPT`]), each with when it was last sent again.
    recent: std::collections::VecDeque<(Decision, Option<Instant>)>,
    effects: Vec<Effect>,
}

impl Core {
    /// A first master of `program`: opens the journal's run and waits for the fleet.
    pub fn new(
        settings: Settings,
        program: Arc<FleetProgram>,
        hash: ProgramHash,
        now: Instant,
    ) -> Core {
        let n = program.robots.len();
        let mut c = Core {
            slot_robot: program.robots.iter().map(|r| r.id.clone()).collect(),
            progress: vec![SlotProgress::default(); n],
            coord: Coordinator::new(program.clone()),
            recovery: Recovery::new(settings.policy, n),
            phase: Phase::Assembling {
                deadline: now + settings.assemble_timeout,
            },
            program,
            hash,
            epoch: 1,
            seq: 0,
            registry: Registry::default(),
            faults: Vec::new(),
            refused: RefusalLog::new(REFUSAL_SUMMARY_INTERVAL),
            started: now,
            last_tick: None,
            attentive_since: now,
            issued_count: 0,
            journal_heads: Vec::new(),
            first_seq: 1,
            gather_until: None,
            run_on_disk: false,
            adopted: std::collections::BTreeSet::new(),
            recent: std::collections::VecDeque::new(),
            effects: Vec::new(),
            settings,
        };
        c.open_journal();
        c
    }

    fn open_journal(&mut self) {
        self.effects.push(Effect::Journal(Event::Opened {
            program: self.hash,
            epoch: self.epoch,
            fleet: self.settings.fleet.clone(),
        }));
        self.effects.push(Effect::Sync);
    }

    /// What the server must do now, in order.
    pub fn take_effects(&mut self) -> Vec<Effect> {
        std::mem::take(&mut self.effects)
    }

    /// The master's beat.
    pub fn beat(&self) -> MasterBeat {
        MasterBeat {
            program: self.hash,
            epoch: self.epoch,
            seq: self.seq,
            first_seq: self.first_seq,
            journal: self.journal_heads.clone(),
        }
    }

    /// The fleet id.
    pub fn fleet(&self) -> &str {
        &self.settings.fleet
    }
    /// The program.
    pub fn program(&self) -> &FleetProgram {
        &self.program
    }
    /// Its hash.
    pub fn hash(&self) -> ProgramHash {
        self.hash
    }
    /// This master's incarnation.
    pub fn epoch(&self) -> u32 {
        self.epoch
    }
    /// The last decision's number.
    pub fn seq(&self) -> u64 {
        self.seq
    }
    /// The net's execution.
    pub fn coordinator(&self) -> &Coordinator {
        &self.coord
    }
    /// Who serves each slot.
    pub fn slot_robots(&self) -> &[String] {
        &self.slot_robot
    }
    /// Each slot's progress.
    pub fn progress(&self) -> &[SlotProgress] {
        &self.progress
    }
    /// The robots seen.
    pub fn registry(&self) -> &Registry {
        &self.registry
    }
    /// The recovery.
    pub fn recovery(&self) -> &Recovery {
        &self.recovery
    }
    /// Where the run is.
    pub fn phase(&self) -> &Phase {
        &self.phase
    }
    /// Faults so far, in words.
    pub fn faults(&self) -> &[String] {
        &self.faults
    }
    /// Messages refused.
    pub fn refused(&self) -> &Refused {
        self.refused.counts()
    }
    /// When this master started.
    pub fn started(&self) -> Instant {
        self.started
    }
    /// The deadlines it judges robots by.
    pub fn deadlines(&self) -> Deadlines {
        self.settings.deadlines
    }
    /// Whether the run is over.
    pub fn done(&self) -> Option<(bool, &str)> {
        match &self.phase {
            Phase::Done { completed, reason } => Some((*completed, reason)),
            _ => None,
        }
    }
}

#[cfg(test)]
mod tests;
