//! The master's side of the fleet bus: every subscription and queryable forwards
//! into one channel the master's loop reads, each message stamped with its arrival
//! time on zenoh's thread (a busy loop does not age a heartbeat); zenoh's callbacks
//! never block.

use std::sync::mpsc::Sender;
use std::time::Instant;

use manyhands_fleet_bus::zenoh::query::Query;
use manyhands_fleet_bus::zenoh::sample::SampleKind;
use manyhands_fleet_bus::zenoh::{Session, Wait};
use manyhands_fleet_bus::{BusError, subscribe};
use manyhands_shared::keys::FleetKeys;
use manyhands_shared::protocol::{Heartbeat, Report, WireError};

use crate::refused::Reason;

/// Why bytes on the fleet's keys were refused.
fn reason(e: &WireError) -> Reason {
    match e {
        WireError::Oversized { .. } | WireError::Announces { .. } => Reason::Oversized,
        _ => Reason::Garbage,
    }
}

/// Something for the master's loop.
pub enum In {
    /// A report, on its key, when it arrived.
    Report(String, Report, Instant),
    /// A heartbeat, on its key, when it arrived.
    Heartbeat(String, Heartbeat, Instant),
    /// Bytes on the fleet's keys that are not a valid message: (key, why).
    Bad(String, Reason),
    /// A robot's liveliness token appeared or went: (robot, type, session, up).
    Robot(String, String, String, bool),
    /// A status query.
    Status(Query),
    /// A program query.
    Program(Query),
}

impl std::fmt::Debug for In {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            In::Report(_, r, _) => write!(f, "Report({} #{})", r.robot, r.seq),
            In::Heartbeat(_, h, _) => write!(f, "Heartbeat({})", h.robot),
            In::Bad(k, w) => write!(f, "Bad({k}: {})", w.words()),
            In::Robot(r, t, z, up) => write!(f, "Robot({r}, {t}, {z}, {up})"),
            In::Status(_) => f.write_str("Status"),
            In::Program(_) => f.write_str("Program"),
        }
    }
}

fn io(what: &str, e: impl std::fmt::Display) -> BusError {
    BusError::Io {
        what: what.into(),
        reason: e.to_string(),
    }
}

/// Declares everything; the declarations live as long as the session.
pub fn declare(session: &Session, keys: &FleetKeys, tx: Sender<In>) -> Result<(), BusError> {
    let t = tx.clone();
    subscribe::<Report, _>(session, &keys.reports(), move |key, at, m| {
        let _ = t.send(match m {
            Ok(r) => In::Report(key.to_string(), r, at),
            Err(e) => In::Bad(key.to_string(), reason(&e)),
        });
    })?;
    let t = tx.clone();
    subscribe::<Heartbeat, _>(session, &keys.heartbeats(), move |key, at, m| {
        let _ = t.send(match m {
            Ok(h) => In::Heartbeat(key.to_string(), h, at),
            Err(e) => In::Bad(key.to_string(), reason(&e)),
        });
    })?;
    let t = tx.clone();
    let k = keys.clone();
    session
        .liveliness()
        .declare_subscriber(keys.robots_alive())
        .history(true)
        .callback(move |s| {
            let key = s.key_expr().as_str();
            let _ = t.send(match k.parse_robot_alive(key) {
                Some((robot, rtype, zid)) => {
                    In::Robot(robot, rtype, zid, s.kind() == SampleKind::Put)
                }
                None => In::Bad(key.to_string(), Reason::Garbage),
            });
        })
        .background()
        .wait()
        .map_err(|e| io("watch robots", e))?;
    let t = tx.clone();
    session
        .declare_queryable(keys.status())
        .callback(move |q| {
            let _ = t.send(In::Status(q));
        })
        .background()
        .wait()
        .map_err(|e| io("status queryable", e))?;
    let t = tx;
    session
        .declare_queryable(keys.program_get())
        .callback(move |q| {
            let _ = t.send(In::Program(q));
        })
        .background()
        .wait()
        .map_err(|e| io("program queryable", e))?;
    Ok(())
}
