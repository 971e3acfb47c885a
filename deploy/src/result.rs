//! `result.json`: a run's outcome, from the world's predicate and the master's journal.

use std::path::Path;

use serde::Serialize;
use serde_json::{Value, json};

use manyhands_shared::journal::{Entry, Event, read};
use manyhands_shared::program::FleetProgram;
use manyhands_shared::protocol::{DecisionKind, ReportKind};

/// One state as it ran.
#[derive(Debug, Clone, Serialize, PartialEq)]
pub struct StateRun {
    /// Robot that ran it.
    pub robot: String,
    /// Slot.
    pub slot: u16,
    /// State name.
    pub state: String,
    /// Simulated start, seconds.
    pub start_s: f64,
    /// Simulated end, seconds.
    pub end_s: Option<f64>,
    /// Wall time of its authorization, seconds since the run's first journal record.
    pub authorized_wall_s: Option<f64>,
}

/// States, authorizations and faults read from a journal.
#[derive(Debug, Clone, Serialize, Default)]
pub struct FromJournal {
    /// States in start order.
    pub states: Vec<StateRun>,
    /// Every authorization: `(decision seq, wall s, robot, state)`.
    pub authorizations: Vec<Value>,
    /// Faults.
    pub faults: Vec<String>,
    /// Holds and resumes: `(wall s, what)`.
    pub holds: Vec<Value>,
    /// Whether the master closed the run, and how.
    pub closed: Option<(bool, String)>,
    /// Number of records, and whether a torn one was dropped.
    pub records: usize,
    /// Whether the record sequence has no gaps and no duplicates.
    pub sequence_ok: bool,
    /// Whether a torn last record was dropped.
    pub torn: bool,
    /// Master incarnations that opened the journal.
    pub masters: usize,
    /// When each robot began and stopped holding: `{robot, holding, tick, reason}`.
    pub holding: Vec<Value>,
    /// Slots handed from a lost robot to another: `{slot, from, to, wall_s}`.
    pub handovers: Vec<Value>,
}

/// Reads a run directory's journal against its program (`task.fleet`), when both
/// are there and readable.
pub fn from_run_dir(dir: &Path) -> Option<FromJournal> {
    let bytes = std::fs::read(dir.join("task.fleet")).ok()?;
    let (program, _) = manyhands_shared::program::decode_program(&bytes).ok()?;
    from_journal(&dir.join("journal.mhj"), &program).ok()
}

/// Reads the run's journal against its program.
pub fn from_journal(path: &Path, program: &FleetProgram) -> anyhow::Result<FromJournal> {
    let c = read(path)?;
    let entries: &[Entry] = &c.entries;
    let t0 = entries.first().map(|e| e.wall_ns).unwrap_or(0);
    let wall = |e: &Entry| (e.wall_ns.saturating_sub(t0)) as f64 / 1e9;
    let mut out = FromJournal {
        records: entries.len(),
        torn: c.torn,
        ..FromJournal::default()
    };
    out.sequence_ok = entries
        .iter()
        .enumerate()
        .all(|(i, e)| e.seq == i as u64 + 1);
    let name = |slot: u16, state: u16| {
        program
            .state_name(slot, state)
            .unwrap_or_default()
            .to_string()
    };
    let mut auth_at: std::collections::BTreeMap<(u16, u16), f64> = Default::default();
    let mut served: std::collections::BTreeMap<u16, String> = Default::default();
    for e in entries {
        match &e.event {
            Event::Decision(d) => match &d.kind {
                DecisionKind::Authorize(list) => {
                    for a in list {
                        auth_at.insert((a.slot, a.state), wall(e));
                        out.authorizations.push(json!({"seq": d.seq, "wall_s": wall(e), "robot": a.robot, "slot": a.slot, "state": name(a.slot, a.state)}));
                    }
                }
                DecisionKind::Hold { reason } => out.holds.push(json!({"wall_s": wall(e), "hold": reason})),
                DecisionKind::Resume => out.holds.push(json!({"wall_s": wall(e), "resume": true})),
                DecisionKind::Resync { robot, slot, catch_up, state, .. } => {
                    out.holds.push(json!({"wall_s": wall(e), "resync": robot, "slot": slot, "catch_up": catch_up.len(), "state": name(*slot, *state)}))
                }
                _ => {}
            },
            Event::Report(r) => match &r.kind {
                ReportKind::StateStarted { slot, state, .. } => out.states.push(StateRun {
                    robot: r.robot.clone(),
                    slot: *slot,
                    state: name(*slot, *state),
                    start_s: r.time_ns as f64 / 1e9,
                    end_s: None,
                    authorized_wall_s: auth_at.get(&(*slot, *state)).copied(),
                }),
                ReportKind::Holding { holding, reason } => out.holding.push(json!({
                    "robot": r.robot, "holding": holding, "tick": r.tick, "time_s": r.time_ns as f64 / 1e9, "reason": reason, "wall_s": wall(e),
                })),
                ReportKind::StateCompleted { slot, state } => {
                    let n = name(*slot, *state);
                    if let Some(s) = out.states.iter_mut().rev().find(|s| s.slot == *slot && s.state == n && s.end_s.is_none()) {
                        s.end_s = Some(r.time_ns as f64 / 1e9);
                    }
                }
                _ => {}
            },
            Event::Fault { reason, .. } | Event::Lost { reason, .. } => out.faults.push(reason.clone()),
            Event::SlotServed { slot, robot } => {
                // A restarted master serves the slots again with the same robots.
                if let Some(before) = served.insert(*slot, robot.clone())
                    && before != *robot
                {
                    out.handovers.push(json!({"slot": slot, "from": before, "to": robot, "wall_s": wall(e)}));
                }
            }
            Event::Opened { .. } => out.masters += 1,
            Event::Closed { completed, reason } => out.closed = Some((*completed, reason.clone())),
            _ => {}
        }
    }
    Ok(out)
}

/// What each robot was doing at robot time `t_s`, from the states as they ran;
/// `robots` are `(id, name of its program's last state)`: `lift-1 in "hold"`,
/// `lift-2 finished` (its last state had ended), `lift-3 after "grasp"` (between
/// states: waiting for another robot, or stopped), `parallel-1 not started`.
pub fn robots_at(states: &[StateRun], robots: &[(String, String)], t_s: f64) -> Vec<String> {
    robots
        .iter()
        .map(|(r, last)| {
            let mine: Vec<&StateRun> = states.iter().filter(|s| &s.robot == r).collect();
            let now = mine
                .iter()
                .rev()
                .find(|s| s.start_s <= t_s && s.end_s.is_none_or(|e| t_s < e));
            let before = mine.iter().rev().find(|s| s.start_s <= t_s);
            match (now, before) {
                (Some(s), _) => format!("{r} in {:?}", s.state),
                (None, Some(s)) if &s.state == last => format!("{r} finished"),
                (None, Some(s)) => format!("{r} after {:?}", s.state),
                (None, None) => format!("{r} not started"),
            }
        })
        .collect()
}

/// Why a run failed, in one sentence for people, or `None` when it succeeded: the
/// world's failed condition with its value and when it stopped holding, and what
/// each robot was doing then; else why the program did not complete; else the
/// faults that never came.
pub fn why_failed(
    world: &Value,
    completed: Option<bool>,
    closed_reason: &str,
    not_fired: &[String],
    states: &[StateRun],
    robots: &[(String, String)],
) -> Option<String> {
    let world_ok = world["success"].as_bool() == Some(true);
    if world_ok && completed == Some(true) && not_fired.is_empty() {
        return None;
    }
    let mut parts = Vec::new();
    if !world_ok {
        let mut s = match world["why_not"].as_str() {
            Some(w) => format!("the task is not done: {w}"),
            None => format!(
                "the task is not done ({})",
                world["error"].as_str().unwrap_or("the world said no more")
            ),
        };
        if let Some(t) = world["fell_at_s"].as_f64() {
            s.push_str(&format!(
                " (then: {})",
                robots_at(states, robots, t).join(", ")
            ));
        }
        parts.push(s);
    }
    if completed != Some(true) {
        parts.push(format!("the program did not complete: {closed_reason}"));
    }
    if !not_fired.is_empty() {
        parts.push(format!("faults that never came: {}", not_fired.join(", ")));
    }
    Some(parts.join("; "))
}

#[cfg(test)]
mod why_tests {
    use super::*;

    fn st(robot: &str, state: &str, start_s: f64, end_s: Option<f64>) -> StateRun {
        StateRun {
            robot: robot.into(),
            slot: 0,
            state: state.into(),
            start_s,
            end_s,
            authorized_wall_s: None,
        }
    }

    #[test]
    fn a_failed_run_names_the_condition_its_time_and_each_robot_then() {
        let states = [
            st("lift-1", "pull", 10.0, Some(14.0)),
            st("lift-1", "hold", 14.0, Some(17.5)),
            st("lift-2", "pull", 10.0, Some(14.0)),
            st("lift-3", "grasp", 20.0, Some(21.0)),
        ];
        let robots = [
            ("lift-1".to_string(), "hold".to_string()),
            ("lift-2".to_string(), "pull".to_string()),
            ("lift-3".to_string(), "grasp".to_string()),
        ];
        let world = json!({
            "success": false,
            "why_not": "the chair's hinge is open ≥ 30°: 0.0° at the end (34.4° at most); it held from 12.00 s and stopped holding at 17.10 s",
            "fell_at_s": 17.1,
        });
        let why = why_failed(
            &world,
            Some(true),
            "every robot finished its program",
            &[],
            &states,
            &robots,
        )
        .expect("a failure");
        assert_eq!(
            why,
            "the task is not done: the chair's hinge is open ≥ 30°: 0.0° at the end (34.4° at most); \
             it held from 12.00 s and stopped holding at 17.10 s \
             (then: lift-1 in \"hold\", lift-2 finished, lift-3 not started)"
        );
        let ok = json!({"success": true});
        assert_eq!(why_failed(&ok, Some(true), "", &[], &states, &robots), None);
        // Between states (its program goes on after "pull"): not finished.
        assert_eq!(
            robots_at(&states, &[("lift-2".into(), "release".into())], 15.0),
            ["lift-2 after \"pull\""]
        );
        assert_eq!(
            why_failed(
                &ok,
                Some(false),
                "the run was aborted: lift-2 lost",
                &[],
                &states,
                &robots
            )
            .as_deref(),
            Some("the program did not complete: the run was aborted: lift-2 lost")
        );
    }
}
