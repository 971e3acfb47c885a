//! Verifying a coordination net before it is emitted or trusted: every transition can
//! fire, no deadlock is reachable, every robot reaches its final state, and the net
//! stays safe (never two tokens on one condition).
//!
//! Two methods, one verdict:
//!
//! - [`check_exhaustive`] visits every reachable marking ([`super::explore`]) and
//!   reports how many there are and how many are dead — the figures the PNML test
//!   compares with pm4py's reachability graph. It gives up beyond
//!   [`EXHAUSTIVE_LIMIT`] markings.
//! - [`check_reduced`] explores the stubborn-set reduced graph ([`super::reduce`]),
//!   which has exactly the reachable dead markings, for nets proved safe
//!   ([`super::safe`]). Its figures are the reduced graph's markings (for a compiled
//!   net, one firing sequence: transitions + 1) and the dead ones (the same as the
//!   exhaustive count). A net that is not proved safe, or a net with competing
//!   transitions where some transition did not fire in the reduced graph, is checked
//!   exhaustively instead.
//!
//! [`check`] (the teacher's `compile` and `inspect`) tries the exhaustive method within
//! a memory budget and reduces beyond it, so small nets keep their full figures;
//! [`super::verify()`] (every decode: master, agents) always reduces, so its time and
//! memory grow with the net's size, not with its interleavings. A deadlock is always
//! explained from the least dead marking (in [`Marking`]'s order), so both methods
//! name the same one.

use std::fmt;

use super::explore::{Exploration, Problem, explore};
use super::net::{CoordinationNet, Marking, PlaceKind, TransitionKind};
use super::reduce::explore_reduced;
use super::safe::prove_safe;

/// Most markings an exhaustive exploration visits.
pub const EXHAUSTIVE_LIMIT: usize = 200_000;

/// Most markings a reduced exploration visits (a compiled net needs its transitions
/// plus one).
pub const REDUCED_LIMIT: usize = 1_000_000;

/// Most markings [`check`] lets its exhaustive attempt visit before it reduces
/// instead: enough for every paper task and generated PNML figure (thousands), small
/// enough that a big program compiles in a fraction of a second.
pub const CHECK_EXHAUSTIVE_LIMIT: usize = 50_000;

/// Memory [`check`] lets its exhaustive attempt use before it reduces instead, bytes
/// (estimated with [`marking_bytes`]; it binds for nets of hundreds of robots).
pub const CHECK_EXHAUSTIVE_BUDGET_BYTES: usize = 16 << 20;

/// Estimated bytes an exploration keeps per stored marking of `net`: the bit words,
/// the vector header and the hash table's share (entry and control byte, at its
/// worst load). The breadth-first queue may hold a copy as well.
pub fn marking_bytes(net: &CoordinationNet) -> usize {
    net.places.len().div_ceil(64) * 8 + 24 + 24
}

/// How the net was checked.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Method {
    /// Every reachable marking visited.
    Exhaustive {
        /// How many.
        markings: usize,
        /// How many of them are dead (nothing can fire): in a net that passes, only
        /// the final marking.
        dead: usize,
    },
    /// The stubborn-set reduced graph visited: a subgraph of the reachability graph
    /// with the same dead markings.
    Reduced {
        /// Markings of the reduced graph (not of the reachability graph).
        markings: usize,
        /// Its dead markings: exactly the reachable ones.
        dead: usize,
    },
}

impl Method {
    /// Markings the method visited and stored.
    pub fn markings(&self) -> usize {
        match *self {
            Method::Exhaustive { markings, .. } | Method::Reduced { markings, .. } => markings,
        }
    }
}

impl fmt::Display for Method {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Method::Exhaustive { markings, dead } => {
                write!(
                    f,
                    "all {markings} reachable markings explored, {dead} dead (the final marking)"
                )
            }
            Method::Reduced { markings, dead } => {
                write!(
                    f,
                    "partial-order reduction: {markings} markings explored (stubborn sets), \
                     {dead} dead (the final marking), the same dead markings as the full graph"
                )
            }
        }
    }
}

/// The figures of a complete exploration.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Exhaustive {
    /// Reachable markings.
    pub markings: usize,
    /// Dead markings among them (nothing can fire).
    pub dead: usize,
}

/// Why a net is refused.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[non_exhaustive]
pub enum NetError {
    /// A reachable marking where nothing can fire and not every robot is done.
    #[error("deadlock: {0}")]
    Deadlock(String),
    /// A transition that can never fire.
    #[error("transition {0:?} can never fire")]
    Dead(String),
    /// Firing would put a second token on a condition.
    #[error("unsafe net: firing {transition:?} would mark {place:?} twice")]
    Unsafe {
        /// The transition.
        transition: String,
        /// The place already marked.
        place: String,
    },
    /// No run ends with every robot done (the net cycles without end).
    #[error("the final marking (every robot done) is never reached")]
    Unfinished,
    /// Too large to explore with the method that applies.
    #[error("the net cannot be verified: {0}")]
    TooLarge(String),
}

/// Explains a deadlock: for each start transition with some but not all inputs
/// marked, which conditions it still waits for.
fn explain_deadlock(net: &CoordinationNet, m: &Marking) -> String {
    let mut waits = Vec::new();
    for t in &net.transitions {
        let TransitionKind::Start { .. } = t.kind else {
            continue;
        };
        let have: Vec<u32> = t.pre.iter().copied().filter(|&p| m.has(p)).collect();
        if have.is_empty() || have.len() == t.pre.len() {
            continue;
        }
        let missing: Vec<&str> = t
            .pre
            .iter()
            .filter(|&&p| !m.has(p))
            .map(|&p| net.places[p as usize].name.as_str())
            .collect();
        waits.push(format!("{} waits for {}", t.name, missing.join(" and ")));
    }
    if waits.is_empty() {
        let marked: Vec<&str> = m
            .places()
            .iter()
            .map(|&p| net.places[p as usize].name.as_str())
            .collect();
        return format!("nothing can fire with {} marked", marked.join(", "));
    }
    format!("these states wait on each other: {}", waits.join("; "))
}

/// Checks the net as `teacher compile` and `inspect` do: exhaustively when its
/// reachable markings fit [`CHECK_EXHAUSTIVE_LIMIT`] and
/// [`CHECK_EXHAUSTIVE_BUDGET_BYTES`], by the reduced exploration otherwise.
pub fn check(net: &CoordinationNet) -> Result<Method, NetError> {
    let limit = (CHECK_EXHAUSTIVE_BUDGET_BYTES / marking_bytes(net)).min(CHECK_EXHAUSTIVE_LIMIT);
    match exhaustive_within(net, limit)? {
        Some(Exhaustive { markings, dead }) => Ok(Method::Exhaustive { markings, dead }),
        None => check_reduced(net),
    }
}

/// Checks the net on every reachable marking; refuses one with more than
/// [`EXHAUSTIVE_LIMIT`] of them as too large.
pub fn check_exhaustive(net: &CoordinationNet) -> Result<Method, NetError> {
    match exhaustive(net)? {
        Some(Exhaustive { markings, dead }) => Ok(Method::Exhaustive { markings, dead }),
        None => Err(NetError::TooLarge(format!(
            "it has more than {EXHAUSTIVE_LIMIT} reachable markings"
        ))),
    }
}

/// Checks the net on its stubborn-set reduced graph (see the module docs for when it
/// checks exhaustively instead).
pub fn check_reduced(net: &CoordinationNet) -> Result<Method, NetError> {
    if prove_safe(net).is_err() {
        // Contacts may matter: only the exhaustive exploration sees them all.
        return check_exhaustive(net);
    }
    let x = explore_reduced(net, REDUCED_LIMIT);
    judge(net, &x)?;
    if !x.complete {
        return Err(NetError::TooLarge(format!(
            "its reduced graph has more than {REDUCED_LIMIT} markings"
        )));
    }
    if let Some(t) = x.fired.iter().position(|f| !f) {
        if net.conflict_free() {
            // One maximal firing sequence of a persistent net: exact (Keller).
            return Err(NetError::Dead(net.transitions[t].name.clone()));
        }
        return check_exhaustive(net);
    }
    if !x.final_reached(net) {
        return Err(NetError::Unfinished);
    }
    Ok(Method::Reduced {
        markings: x.markings,
        dead: x.dead.len(),
    })
}

fn unsafe_error(net: &CoordinationNet, t: usize, p: u32) -> NetError {
    NetError::Unsafe {
        transition: net.transitions[t].name.clone(),
        place: net.places[p as usize].name.clone(),
    }
}

/// The problem an exploration met, as the checker's error: a contact, or the least
/// deadlock it collected.
fn judge(net: &CoordinationNet, x: &Exploration) -> Result<(), NetError> {
    match &x.problem {
        Some(Problem::Contact { transition, place }) => Err(unsafe_error(net, *transition, *place)),
        Some(Problem::Deadlock(first)) => {
            let least = x.deadlocks(net).min().unwrap_or(first);
            Err(NetError::Deadlock(explain_deadlock(net, least)))
        }
        None => Ok(()),
    }
}

/// Exhaustive exploration; `None` when the net has more than [`EXHAUSTIVE_LIMIT`]
/// reachable markings and no problem was met among those visited.
pub fn exhaustive(net: &CoordinationNet) -> Result<Option<Exhaustive>, NetError> {
    exhaustive_within(net, EXHAUSTIVE_LIMIT)
}

/// Exhaustive exploration of at most `limit` markings; `None` when there are more
/// and no problem was met among those visited.
pub fn exhaustive_within(
    net: &CoordinationNet,
    limit: usize,
) -> Result<Option<Exhaustive>, NetError> {
    let x = explore(net, limit);
    judge(net, &x)?;
    if !x.complete {
        return Ok(None);
    }
    if let Some(t) = x.fired.iter().position(|f| !f) {
        return Err(NetError::Dead(net.transitions[t].name.clone()));
    }
    if !x.final_reached(net) {
        return Err(NetError::Unfinished);
    }
    Ok(Some(Exhaustive {
        markings: x.markings,
        dead: x.dead.len(),
    }))
}

/// Robots that never reach their `Done` place in the final marking of a run —
/// used by messages; the checks above already guarantee none.
pub fn done_places(net: &CoordinationNet) -> Vec<u32> {
    net.places
        .iter()
        .enumerate()
        .filter(|(_, p)| matches!(p.kind, PlaceKind::Done { .. }))
        .map(|(i, _)| i as u32)
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::program::random::outline_machines as machines;
    use crate::program::sync::{Sync, build_net};

    #[test]
    fn a_cycle_is_a_deadlock_naming_both_waits() {
        let m = machines(&[2, 2]);
        let syncs = vec![
            Sync::AfterFinish {
                before: (1, 1),
                after: (0, 1),
            },
            Sync::AfterFinish {
                before: (0, 1),
                after: (1, 1),
            },
        ];
        let net = build_net(&m, &syncs).expect("builds");
        let e = check(&net).unwrap_err().to_string();
        assert!(
            e.contains("robot-0 \"s1\"") && e.contains("robot-1 \"s1\"") && e.contains("waits for"),
            "{e}"
        );
        assert_eq!(check_reduced(&net), check(&net));
    }

    #[test]
    fn joint_start_fires_only_when_both_are_ready() {
        let m = machines(&[2, 1]);
        let net = build_net(
            &m,
            &[Sync::Together {
                states: vec![(0, 1), (1, 0)],
            }],
        )
        .expect("builds");
        let mut mk = net.initial_marking();
        let start = net.start_of(1, 0).expect("joint start");
        assert!(!net.enabled(&mk, start), "robot-0 has not finished s0 yet");
        let s0 = net.start_of(0, 0).expect("start");
        net.fire(&mut mk, s0);
        net.fire(&mut mk, net.finish_of(0, 0).expect("finish"));
        assert!(net.enabled(&mk, start));
        assert!(matches!(check(&net), Ok(Method::Exhaustive { .. })));
    }
}
