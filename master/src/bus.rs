//! The master's side of the fleet bus: every subscription and queryable forwards
//! into one channel the master's loop reads; zenoh's callbacks never block.

use std::sync::mpsc::Sender;

use manyhands_fleet_bus::zenoh::query::Query;
use manyhands_fleet_bus::zenoh::sample::SampleKind;
use manyhands_fleet_bus::zenoh::{Session, Wait};
use manyhands_shared::keys::FleetKeys;
use manyhands_shared::protocol::{Heartbeat, Kind, Report, decode};

/// Something for the master's loop.
pub enum In {
    /// A report.
    Report(Report),
    /// A heartbeat.
    Heartbeat(Heartbeat),
    /// Bytes on the fleet's keys that are not a valid message: (key, why).
    Bad(String, String),
    /// A robot's liveliness token appeared or went: (robot, type, up).
    Robot(String, String, bool),
    /// A status query.
    Status(Query),
    /// A program query.
    Program(Query),
    /// A program published by the teacher.
    Published(Vec<u8>),
}

impl std::fmt::Debug for In {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            In::Report(r) => write!(f, "Report({} #{})", r.robot, r.seq),
            In::Heartbeat(h) => write!(f, "Heartbeat({})", h.robot),
            In::Bad(k, w) => write!(f, "Bad({k}: {w})"),
            In::Robot(r, t, up) => write!(f, "Robot({r}, {t}, {up})"),
            In::Status(_) => f.write_str("Status"),
            In::Program(_) => f.write_str("Program"),
            In::Published(b) => write!(f, "Published({} bytes)", b.len()),
        }
    }
}

/// Declares everything; returns the handles that must live as long as the master.
pub fn declare(session: &Session, keys: &FleetKeys, tx: Sender<In>) -> anyhow::Result<()> {
    let t = tx.clone();
    session
        .declare_subscriber(keys.reports())
        .callback(move |s| {
            let key = s.key_expr().to_string();
            let _ = t.send(
                match decode::<Report>(Kind::Report, &s.payload().to_bytes()) {
                    Ok(r) => In::Report(r),
                    Err(e) => In::Bad(key, e.to_string()),
                },
            );
        })
        .background()
        .wait()
        .map_err(|e| anyhow::anyhow!("subscribe reports: {e}"))?;
    let t = tx.clone();
    session
        .declare_subscriber(keys.heartbeats())
        .callback(move |s| {
            let key = s.key_expr().to_string();
            let _ = t.send(
                match decode::<Heartbeat>(Kind::Heartbeat, &s.payload().to_bytes()) {
                    Ok(h) => In::Heartbeat(h),
                    Err(e) => In::Bad(key, e.to_string()),
                },
            );
        })
        .background()
        .wait()
        .map_err(|e| anyhow::anyhow!("subscribe heartbeats: {e}"))?;
    let t = tx.clone();
    let k = keys.clone();
    session
        .liveliness()
        .declare_subscriber(keys.robots_alive())
        .history(true)
        .callback(move |s| {
            if let Some((robot, rtype)) = k.parse_robot_alive(s.key_expr().as_str()) {
                let _ = t.send(In::Robot(robot, rtype, s.kind() == SampleKind::Put));
            }
        })
        .background()
        .wait()
        .map_err(|e| anyhow::anyhow!("watch robots: {e}"))?;
    let t = tx.clone();
    session
        .declare_queryable(keys.status())
        .callback(move |q| {
            let _ = t.send(In::Status(q));
        })
        .background()
        .wait()
        .map_err(|e| anyhow::anyhow!("status queryable: {e}"))?;
    let t = tx.clone();
    session
        .declare_queryable(keys.program_get())
        .callback(move |q| {
            let _ = t.send(In::Program(q));
        })
        .background()
        .wait()
        .map_err(|e| anyhow::anyhow!("program queryable: {e}"))?;
    let t = tx;
    session
        .declare_subscriber(keys.program())
        .callback(move |s| {
            let _ = t.send(In::Published(s.payload().to_bytes().to_vec()));
        })
        .background()
        .wait()
        .map_err(|e| anyhow::anyhow!("subscribe programs: {e}"))?;
    Ok(())
}
