//! The fleet's state as JSON, answered on `mh/F/status`: in words and numbers, times
//! as seconds before now, never Rust's debug text.

use std::time::Instant;

use serde_json::{Value, json};

use crate::core::{Core, Phase};
use crate::recovery::SlotRecovery;

fn ago(now: Instant, t: Option<Instant>) -> Option<f64> {
    t.map(|t| now.saturating_duration_since(t).as_secs_f64())
}

fn until(now: Instant, t: Instant) -> f64 {
    t.saturating_duration_since(now).as_secs_f64()
}

/// One slot's recovery, in words.
fn recovery_json(s: &SlotRecovery, now: Instant) -> Value {
    let mut v = json!({"stage": s.name()});
    match s {
        SlotRecovery::Healthy => {}
        SlotRecovery::Unconfirmed { robot, since, .. } => {
            v["robot"] = json!(robot);
            v["for_s"] = json!(now.saturating_duration_since(*since).as_secs_f64());
        }
        SlotRecovery::AwaitRejoin {
            robot,
            since,
            until: u,
            ..
        } => {
            v["robot"] = json!(robot);
            v["for_s"] = json!(now.saturating_duration_since(*since).as_secs_f64());
            v["gives_up_in_s"] = json!(until(now, *u));
        }
        SlotRecovery::AwaitSpare {
            lost,
            since,
            until: u,
            ..
        } => {
            v["robot"] = json!(lost);
            v["for_s"] = json!(now.saturating_duration_since(*since).as_secs_f64());
            v["gives_up_in_s"] = json!(until(now, *u));
        }
        SlotRecovery::CatchingUp {
            robot,
            since,
            plan,
            spare,
            ..
        } => {
            v["robot"] = json!(robot);
            v["for_s"] = json!(now.saturating_duration_since(*since).as_secs_f64());
            v["replays"] = json!(plan.catch_up.len());
            v["spare"] = json!(spare);
        }
    }
    v
}

fn phase_json(c: &Core, now: Instant) -> Value {
    match c.phase() {
        Phase::Assembling { deadline } => {
            json!({"phase": "assembling", "gives_up_in_s": until(now, *deadline)})
        }
        Phase::Running if c.recovery().recovering() => {
            let slots: Vec<Value> = c
                .recovery()
                .slots()
                .iter()
                .enumerate()
                .filter(|(_, s)| **s != SlotRecovery::Healthy)
                .map(|(i, s)| {
                    let mut v = recovery_json(s, now);
                    v["slot"] = json!(i);
                    v
                })
                .collect();
            json!({"phase": "recovering", "holding": c.recovery().holding(), "slots": slots})
        }
        Phase::Running => json!({"phase": "running"}),
        Phase::Done { completed, reason } => {
            json!({"phase": "done", "completed": completed, "reason": reason})
        }
    }
}

/// The status object at `now`.
pub fn json(c: &Core, now: Instant) -> Value {
    let program = c.program();
    let deadline = c.deadlines().heartbeat_deadline;
    let mut robots = Vec::new();
    for (slot, id) in c.slot_robots().iter().enumerate() {
        let info = c.registry().get(id);
        let state = c.coordinator().active(slot as u16);
        let p = &c.progress()[slot];
        let rec = &c.recovery().slots()[slot];
        let health = match (rec, info) {
            (SlotRecovery::AwaitRejoin { .. } | SlotRecovery::AwaitSpare { .. }, _) => "lost",
            (SlotRecovery::Unconfirmed { .. }, _) => "unconfirmed",
            (_, None) => "absent",
            (_, Some(r)) if r.incarnation == 0 => "absent",
            // A robot that finished its program may stop talking: it is done, not
            // silent.
            _ if c.coordinator().done(slot as u16) && matches!(c.phase(), Phase::Done { .. }) => {
                "done"
            }
            (_, Some(r)) if !r.present(now, deadline) => "silent",
            (_, Some(_)) => "ok",
        };
        robots.push(json!({
            "id": id,
            "slot": slot,
            "type": program.robots[slot].robot_type,
            "state": state.map(|i| program.machines[slot].states[i as usize].name.clone()),
            "state_index": state,
            "step": p.step,
            "since_s": ago(now, p.since),
            "done": c.coordinator().done(slot as u16),
            "health": health,
            "recovery": rec.name(),
            "holding": info.map(|r| r.holding),
            "last_report_s": info.and_then(|r| ago(now, r.last_report)),
            "last_heartbeat_s": info.and_then(|r| ago(now, r.last_heartbeat)),
            "incarnation": info.map(|r| r.incarnation),
            "refused": info.map(|r| r.refused),
            "decisions_resent": info.map(|r| r.resent),
        }));
    }
    for (id, r) in &c.registry().robots {
        if c.slot_robots().contains(id) || r.incarnation == 0 {
            continue;
        }
        robots.push(json!({
            "id": id, "slot": null, "type": r.robot_type, "state": null,
            "health": if r.present(now, deadline) { "standby" } else { "silent" },
            "last_heartbeat_s": ago(now, r.last_heartbeat),
        }));
    }
    json!({
        "fleet": c.fleet(),
        "program": c.hash().to_hex(),
        "task": program.task.name,
        "epoch": c.epoch(),
        "status": phase_json(c, now),
        "decision_seq": c.seq(),
        "uptime_s": now.saturating_duration_since(c.started()).as_secs_f64(),
        "complete": c.coordinator().complete(),
        "robots": robots,
        "refused": c.refused(),
        "faults": c.faults(),
    })
}
