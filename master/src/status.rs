//! The fleet's state as JSON, answered on `mh/F/status` to any zenoh client.

use serde_json::{Value, json};

use crate::server::{Master, Phase};

fn phase_name(p: &Phase) -> Value {
    match p {
        Phase::Assembling { .. } => json!({"phase": "assembling"}),
        Phase::Running => json!({"phase": "running"}),
        Phase::Recovering { lost, stage, .. } => {
            json!({"phase": "recovering", "lost": lost, "stage": format!("{stage:?}")})
        }
        Phase::Resuming { pending, .. } => json!({"phase": "resuming", "waiting_for": pending}),
        Phase::Done { completed, reason } => {
            json!({"phase": "done", "completed": completed, "reason": reason})
        }
    }
}

/// The status object.
pub fn json(m: &Master) -> Value {
    let now = std::time::Instant::now();
    let ago = |t: Option<std::time::Instant>| t.map(|t| (now - t).as_secs_f64());
    let mut robots = Vec::new();
    let mut listed = std::collections::BTreeSet::new();
    for (slot, id) in m.slot_robot.iter().enumerate() {
        listed.insert(id.clone());
        let info = m.registry.get(id);
        let state = m.coord.active(slot as u16);
        let s = &m.slots[slot];
        let health = match info {
            None => "absent",
            Some(r) if r.lost => "lost",
            Some(r) if !r.token => "absent",
            Some(_) => "ok",
        };
        robots.push(json!({
            "id": id,
            "slot": slot,
            "type": m.program.robots[slot].robot_type,
            "state": state.map(|i| m.program.machines[slot].states[i as usize].name.clone()),
            "state_index": state,
            "step": s.step,
            "since_s": ago(s.since),
            "done": m.coord.done(slot as u16),
            "health": health,
            "holding": info.map(|r| r.holding),
            "last_report_s": info.and_then(|r| ago(r.last_report)),
            "last_heartbeat_s": info.and_then(|r| ago(r.last_heartbeat)),
            "incarnation": info.map(|r| r.incarnation),
            "refused": info.map(|r| r.refused),
        }));
    }
    for (id, r) in &m.registry.robots {
        if listed.contains(id) || !r.token {
            continue;
        }
        robots.push(json!({
            "id": id, "slot": null, "type": r.robot_type, "state": null, "health": if r.lost { "lost" } else { "standby" },
            "last_heartbeat_s": ago(r.last_heartbeat),
        }));
    }
    json!({
        "fleet": m.cfg.fleet,
        "program": m.hash.to_hex(),
        "task": m.program.task.name,
        "epoch": m.epoch,
        "status": phase_name(&m.phase),
        "decision_seq": m.seq,
        "uptime_s": m.started.elapsed().as_secs_f64(),
        "complete": m.coord.complete(),
        "robots": robots,
        "refused": m.refused,
        "faults": m.faults,
    })
}
