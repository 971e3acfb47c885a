//! What an agent tells the master, on `mh/F/report/R` and `mh/F/heartbeat/R`.

use serde::{Deserialize, Serialize};

use super::master_to_agent::StepBaseline;
use crate::program::ProgramHash;

/// What a report says.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, bincode::Encode, bincode::Decode)]
pub enum ReportKind {
    /// The agent is up with the program, serving a slot (or standing by).
    Joined {
        /// The robot's catalog type.
        robot_type: String,
        /// The agent's process id.
        pid: u32,
        /// The slot it serves, if it is in the program.
        slot: Option<u16>,
        /// The agent's zenoh session id (hex): unique to this agent process. The
        /// master's `Admit` names it, so the agent knows the incarnation issued is
        /// its own, and only the liveliness token of this session counts for the
        /// robot.
        session: String,
    },
    /// A state began (its first step's baseline).
    StateStarted {
        /// Slot.
        slot: u16,
        /// State.
        state: u16,
        /// Baseline of step 0.
        baseline: StepBaseline,
    },
    /// A step's stop event fired (the paper: every stop event is reported).
    StepDone {
        /// Slot.
        slot: u16,
        /// State.
        state: u16,
        /// The step done.
        step: u16,
        /// The stop event, in words.
        event: String,
        /// Baseline of the next step.
        next_baseline: StepBaseline,
    },
    /// A state's last step is done.
    StateCompleted {
        /// Slot.
        slot: u16,
        /// State.
        state: u16,
    },
    /// A robot taking over a slot has replayed its catch-up states.
    CaughtUp {
        /// Slot.
        slot: u16,
    },
    /// The robot began or stopped holding (base stopped, grip and lift kept), from
    /// the report's tick on.
    Holding {
        /// Holding now.
        holding: bool,
        /// Why (`master hold`, `master lost`), empty when it stops.
        reason: String,
    },
    /// Something failed: a step timed out, the robot's motors were found held.
    Fault {
        /// Slot.
        slot: Option<u16>,
        /// State.
        state: Option<u16>,
        /// What.
        reason: String,
    },
}

/// An agent's report.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, bincode::Encode, bincode::Decode)]
pub struct Report {
    /// The program the agent runs.
    pub program: ProgramHash,
    /// The robot.
    pub robot: String,
    /// The agent's incarnation, as the master issued it (`Admit`); 0 until then,
    /// which only a `Joined` report may carry.
    pub incarnation: u64,
    /// Sequence number of the report within the incarnation.
    pub seq: u64,
    /// World tick when it was made.
    pub tick: u64,
    /// Robot time, ns.
    pub time_ns: u64,
    /// What.
    pub kind: ReportKind,
}

/// Messages an agent refused, by reason.
#[derive(
    Debug,
    Clone,
    Copy,
    Default,
    PartialEq,
    Eq,
    Serialize,
    Deserialize,
    bincode::Encode,
    bincode::Decode,
)]
pub struct RefusedCounts {
    /// Bytes that are not a message of the protocol.
    pub garbage: u64,
    /// Decisions for another program.
    pub foreign: u64,
    /// Decisions older than one already taken (duplicates, replays).
    pub stale: u64,
    /// Decisions numbered beyond what the master could have issued (never adopted).
    pub implausible: u64,
}

impl super::Message for Report {
    const KIND: super::Kind = super::Kind::Report;
    const MAX_BYTES: usize = crate::codec::limit::REPORT;
    fn decode_body(bytes: &[u8]) -> Result<Self, crate::codec::DecodeError> {
        let r = crate::codec::from_bytes::<Self, { crate::codec::limit::REPORT }>(bytes)?;
        match &r.kind {
            ReportKind::StateStarted { baseline: b, .. }
            | ReportKind::StepDone {
                next_baseline: b, ..
            } => b.checked()?,
            _ => {}
        }
        Ok(r)
    }
}

impl super::Message for Heartbeat {
    const KIND: super::Kind = super::Kind::Heartbeat;
    const MAX_BYTES: usize = crate::codec::limit::HEARTBEAT;
    fn decode_body(bytes: &[u8]) -> Result<Self, crate::codec::DecodeError> {
        let h = crate::codec::from_bytes::<Self, { crate::codec::limit::HEARTBEAT }>(bytes)?;
        // The decisions it witnesses are the master's, and as checked as they.
        for d in h.witness.iter().flat_map(|w| &w.decisions) {
            d.numbers_checked()?;
        }
        Ok(h)
    }
}

/// An agent's heartbeat.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, bincode::Encode, bincode::Decode)]
pub struct Heartbeat {
    /// The program.
    pub program: ProgramHash,
    /// The robot.
    pub robot: String,
    /// Incarnation, as issued by the master (0 until admitted).
    pub incarnation: u64,
    /// Latest decision taken, in the master's order (those after a gap wait for
    /// the missing ones: the master sends them again when this stays behind).
    pub decision_seq: u64,
    /// Whether the agent knows it lacks decisions: it holds some that came after
    /// a gap, or its master's beat announced one it has not taken. The master
    /// sends again what follows `decision_seq`.
    pub lacking: bool,
    /// Latest tick seen.
    pub tick: u64,
    /// Whether the agent is holding its robot.
    pub holding: bool,
    /// What the agent has refused so far.
    pub refused: RefusedCounts,
    /// Once it has heard a master's beat: what it witnesses to that master.
    pub witness: Option<Witness>,
}

/// The authorizations an agent took from earlier masters that the master of
/// `epoch` may not have on disk (past what its beat says its journal holds of
/// their master, [`super::MasterBeat::journal`]), sealed
/// as they were issued. A master publishes an authorization first and makes it
/// durable after, so a master that died in between left it only with the agents;
/// its successor adopts what they witness before it decides anything. Every agent
/// hears every decision, so one witness of a decision is enough.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, bincode::Encode, bincode::Decode)]
pub struct Witness {
    /// The master incarnation witnessed to.
    pub epoch: u32,
    /// The decisions, oldest first.
    pub decisions: Vec<super::Decision>,
}

/// How many authorizations an agent keeps as witnesses: far more than a master
/// publishes between two syncs of its journal.
pub const WITNESS_KEPT: usize = 64;

/// Keeps authorization `d` among an agent's witnesses `kept` (oldest first, at
/// most [`WITNESS_KEPT`]) when the agent first hears it: taken at once, or held
/// after a gap — either way a decision its master issued (callers keep each once:
/// not again when one held is taken). Other decisions are not kept.
pub fn keep_witness(kept: &mut std::collections::VecDeque<super::Decision>, d: &super::Decision) {
    if !matches!(d.kind, super::DecisionKind::Authorize(_)) {
        return;
    }
    if kept.len() == WITNESS_KEPT {
        kept.pop_front();
    }
    kept.push_back(d.clone());
}

impl Witness {
    /// What an agent that kept `kept` (oldest first) witnesses to the master of
    /// `beat`: the authorizations of earlier masters its journal lacks.
    pub fn of<'a>(
        beat: &super::MasterBeat,
        kept: impl IntoIterator<Item = &'a super::Decision>,
    ) -> Witness {
        Witness {
            epoch: beat.epoch,
            decisions: kept
                .into_iter()
                .filter(|d| d.epoch < beat.epoch && super::unjournalled(&beat.journal, d))
                .cloned()
                .collect(),
        }
    }
}
