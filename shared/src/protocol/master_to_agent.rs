//! What the master tells the agents, on `mh/F/decision` (one stream, every agent
//! reads all of it: a decision's sequence number orders the fleet).

use serde::{Deserialize, Serialize};

use crate::program::ProgramHash;

/// One robot allowed into one state of its program.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, bincode::Encode, bincode::Decode)]
pub struct Authorization {
    /// The robot (its id as it is now serving the slot).
    pub robot: String,
    /// The program slot (robot index) it serves.
    pub slot: u16,
    /// The state index in the slot's machine.
    pub state: u16,
    /// Start this much robot time after receiving it, ms.
    pub delay_ms: u32,
}

/// Sensor values at the start of a step, for resuming a state after a restart.
#[derive(
    Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize, bincode::Encode, bincode::Decode,
)]
pub struct StepBaseline {
    /// Lift height, m.
    pub lift_m: f32,
    /// Odometry, m.
    pub travelled_m: f64,
    /// Jaw force, N.
    pub force_n: f32,
    /// Jaw opening, m.
    pub opening_m: f32,
    /// Range, m.
    pub distance_m: f32,
    /// Forward load, N.
    pub load_n: f32,
    /// Lift motor force, N.
    pub lift_load_n: f32,
    /// Robot time, ns.
    pub time_ns: u64,
}

impl StepBaseline {
    /// Whether every value is a finite number: a baseline of NaN or infinity
    /// satisfies no stop event it is compared in, so one from a peer is refused when
    /// it is decoded.
    pub fn is_finite(&self) -> bool {
        [
            self.lift_m,
            self.force_n,
            self.opening_m,
            self.distance_m,
            self.load_n,
            self.lift_load_n,
        ]
        .iter()
        .all(|x| x.is_finite())
            && self.travelled_m.is_finite()
    }

    /// `Ok` for a finite baseline, else the decode error that refuses its message.
    pub fn checked(&self) -> Result<(), crate::codec::DecodeError> {
        if self.is_finite() {
            Ok(())
        } else {
            Err(crate::codec::DecodeError::Malformed(
                "a step baseline holds a value that is not a finite number".into(),
            ))
        }
    }
}

/// What a decision says.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, bincode::Encode, bincode::Decode)]
pub enum DecisionKind {
    /// The fleet is assembled: the run starts (agents report ready to their robots).
    Start,
    /// The master took in the agent that joined from zenoh session `session` as
    /// `robot`'s incarnation `incarnation`: every later report and heartbeat of that
    /// agent carries it, and the master refuses any incarnation it did not issue.
    Admit {
        /// The robot.
        robot: String,
        /// The session its `Joined` report named (one per agent process).
        session: String,
        /// The incarnation issued.
        incarnation: u64,
    },
    /// Robots may enter these states.
    Authorize(Vec<Authorization>),
    /// A report was taken; nothing new is authorized.
    Ack,
    /// Every robot holds: base stopped, grip and lift kept.
    Hold {
        /// Why.
        reason: String,
    },
    /// The hold is over: robots go on with their states.
    Resume,
    /// A robot (restarted, or a spare taking over a slot) re-enters `state` of `slot` at
    /// `step`, re-reading its sensors; `catch_up` lists states it performs first
    /// (a spare replaying a lost robot's approach) without further authorization.
    Resync {
        /// The robot.
        robot: String,
        /// The slot it serves.
        slot: u16,
        /// States to perform first, in order.
        catch_up: Vec<u16>,
        /// The state to re-enter (or, when `start` is false, the state the slot is
        /// ready for once caught up).
        state: u16,
        /// Whether `state` is authorized: enter it after catching up.
        start: bool,
        /// The step to resume at.
        step: u16,
        /// The step's baseline, when it had begun.
        baseline: Option<StepBaseline>,
        /// The last report of the robot's incarnation the master holds: the agent
        /// sends again every later one it made (while no master listened, or while
        /// it was cut off), so the journal misses nothing it did.
        reports_seen: u64,
    },
    /// The run is over.
    Stop {
        /// Completed, or why it was aborted.
        reason: String,
        /// Whether every robot finished its program.
        completed: bool,
    },
}

/// A decision of the master.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, bincode::Encode, bincode::Decode)]
pub struct Decision {
    /// The program it is about.
    pub program: ProgramHash,
    /// The master's incarnation (a restarted master takes the next).
    pub epoch: u32,
    /// Sequence number over the run (continues across master restarts).
    pub seq: u64,
    /// The report this answers, `(robot, report seq)`.
    pub in_reply_to: Option<(String, u64)>,
    /// What it says.
    pub kind: DecisionKind,
    /// The master's seal: a keyed hash of everything above that only a master of
    /// this run can make ([`seal`]). Agents keep the authorizations they took and
    /// hand them back to a restarted master as witnesses ([`super::Witness`]); the
    /// seal tells it they are decisions its predecessor issued, not forgeries.
    pub seal: Seal,
}

/// Whether `d`, a decision of an earlier master, is past what a master's journal
/// holds of its master (`journal`: per epoch, the last decision held).
pub fn unjournalled(journal: &[(u32, u64)], d: &Decision) -> bool {
    journal
        .iter()
        .find(|(e, _)| *e == d.epoch)
        .is_none_or(|(_, last)| d.seq > *last)
}

/// A decision's seal (the first 16 bytes of a BLAKE3 keyed hash).
pub type Seal = [u8; 16];

/// The seal of `d` under `key` (the run's decision key, which only masters hold):
/// BLAKE3 keyed hash of the decision's encoding with its seal zeroed.
pub fn seal(key: &[u8; 32], d: &Decision) -> Seal {
    let mut unsealed = d.clone();
    unsealed.seal = [0; 16];
    let h = blake3::keyed_hash(key, &crate::codec::to_bytes(&unsealed));
    let mut out = [0; 16];
    out.copy_from_slice(&h.as_bytes()[..16]);
    out
}

/// Whether `d` carries the seal of `key`.
pub fn sealed_by(key: &[u8; 32], d: &Decision) -> bool {
    // Constant time is not needed: a wrong guess teaches nothing but that it is
    // wrong, and every refusal is counted.
    seal(key, d) == d.seal
}

impl Decision {
    /// `Ok` when every number the decision carries is finite (a resync's
    /// baseline), else the decode error that refuses it.
    pub fn numbers_checked(&self) -> Result<(), crate::codec::DecodeError> {
        match &self.kind {
            DecisionKind::Resync {
                baseline: Some(b), ..
            } => b.checked(),
            _ => Ok(()),
        }
    }
}

impl super::Message for Decision {
    const KIND: super::Kind = super::Kind::Decision;
    const MAX_BYTES: usize = crate::codec::limit::DECISION;
    fn decode_body(bytes: &[u8]) -> Result<Self, crate::codec::DecodeError> {
        let d = crate::codec::from_bytes::<Self, { crate::codec::limit::DECISION }>(bytes)?;
        d.numbers_checked()?;
        Ok(d)
    }
}

impl super::Message for MasterBeat {
    const KIND: super::Kind = super::Kind::MasterBeat;
    const MAX_BYTES: usize = crate::codec::limit::MASTER_BEAT;
    fn decode_body(bytes: &[u8]) -> Result<Self, crate::codec::DecodeError> {
        crate::codec::from_bytes::<Self, { crate::codec::limit::MASTER_BEAT }>(bytes)
    }
}

/// The master's heartbeat on `mh/F/master/beat`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, bincode::Encode, bincode::Decode)]
pub struct MasterBeat {
    /// The program.
    pub program: ProgramHash,
    /// Incarnation.
    pub epoch: u32,
    /// Latest decision's sequence number.
    pub seq: u64,
    /// This master's first decision number (a restarted master skips ahead): an
    /// agent that hears a later decision of it first has lost those before.
    pub first_seq: u64,
    /// Per earlier master (epoch), the last of its decisions the journal held when
    /// this master started: agents witness back every authorization of an earlier
    /// master numbered past its entry, or of a master missing here
    /// ([`super::Witness`]), since a master publishes an authorization before it
    /// is on disk.
    pub journal: Vec<(u32, u64)>,
}
