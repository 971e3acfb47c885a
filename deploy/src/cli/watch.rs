//! `fleet watch`: a running fleet's live view as JSON lines on stdout, for people
//! and for the teaching studio (which forwards each line to its page).
//!
//! It waits for the run directory's `fleet.json`, connects to the master as its
//! operator ([`crate::operator::Operator`], the one place that opens an operator's
//! session), polls the master's status every `--interval-ms` and prints one line per
//! change: events derived from two successive statuses (a robot's state, step,
//! wait, health, holding and completion; the fleet's phase, holds, resumes and
//! faults; the master starting or stopping to answer), then the whole status when
//! anything but its clocks changed. It ends when the master says the run is done,
//! when the run's `result.json` appears, or when the supervisor is gone and the
//! master silent. Every line carries `t_s` (seconds since the watch started) and
//! `unix_ms` (the wall clock when the status was answered). The lines are
//! documented in docs/studio-api.md.

use std::io::Write;
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::time::{Duration, Instant, SystemTime, UNIX_EPOCH};

use anyhow::{Context, Result, bail};
use serde_json::{Map, Value, json};

use crate::operator::Operator;

/// Arguments of `fleet watch`.
#[derive(Debug, clap::Args)]
pub struct WatchArgs {
    /// The run directory (default: runs/current, the last one started here).
    #[arg(long, default_value = "runs/current")]
    run: PathBuf,
    /// How often to ask the master for its status, milliseconds.
    #[arg(long, default_value_t = 50, value_parser = clap::value_parser!(u64).range(5..=60_000))]
    interval_ms: u64,
    /// How long to wait for the fleet to come up (its fleet.json), seconds.
    #[arg(long, default_value_t = 60.0, value_parser = crate::cli::wall_seconds)]
    wait_s: f64,
}

/// Status fields that change on every answer (clocks): left out when deciding
/// whether the status changed.
const CLOCK_FIELDS: [&str; 6] = [
    "since_s",
    "uptime_s",
    "last_report_s",
    "last_heartbeat_s",
    "for_s",
    "gives_up_in_s",
];

/// The status without its clocks.
fn without_clocks(v: &Value) -> Value {
    match v {
        Value::Object(o) => Value::Object(
            o.iter()
                .filter(|(k, _)| !CLOCK_FIELDS.contains(&k.as_str()))
                .map(|(k, x)| (k.clone(), without_clocks(x)))
                .collect::<Map<String, Value>>(),
        ),
        Value::Array(a) => Value::Array(a.iter().map(without_clocks).collect()),
        other => other.clone(),
    }
}

/// What differs from `a` to `b`, by slash-separated path, into `out` (a value
/// that is gone is `null`).
fn diff(a: &Value, b: &Value, path: &str, out: &mut Map<String, Value>) {
    let at = |k: &str| {
        if path.is_empty() {
            k.to_string()
        } else {
            format!("{path}/{k}")
        }
    };
    match (a, b) {
        (Value::Object(x), Value::Object(y)) => {
            for (k, v) in y {
                diff(x.get(k).unwrap_or(&Value::Null), v, &at(k), out);
            }
            for k in x.keys().filter(|k| !y.contains_key(*k)) {
                out.insert(at(k), Value::Null);
            }
        }
        (Value::Array(x), Value::Array(y)) if x.len() == y.len() => {
            for (i, (u, v)) in x.iter().zip(y).enumerate() {
                diff(u, v, &at(&i.to_string()), out);
            }
        }
        _ if a != b => {
            out.insert(path.to_string(), b.clone());
        }
        _ => {}
    }
}

fn phase(s: &Value) -> Option<&str> {
    s["status"]["phase"].as_str()
}

/// The fleet holds: a recovery holds every robot.
fn fleet_holding(s: &Value) -> bool {
    phase(s) == Some("recovering") && s["status"]["holding"] == true
}

/// Derives events from successive statuses; pure, so it is tested on its own.
#[derive(Debug, Default)]
pub struct Deriver {
    last: Option<Value>,
    last_shape: Option<Value>,
    /// Per robot slot, its states' names (for the state a waiting robot waits to start).
    states: Vec<Vec<String>>,
}

impl Deriver {
    /// A deriver that names the next state of a waiting robot from `states`.
    pub fn new(states: Vec<Vec<String>>) -> Deriver {
        Deriver {
            states,
            ..Deriver::default()
        }
    }

    fn next_state(&self, slot: Option<u64>, after: Option<u64>) -> Option<String> {
        let names = self.states.get(slot? as usize)?;
        let i = after.map_or(0, |a| a as usize + 1);
        names.get(i).cloned()
    }

    fn robot_events(&self, r: &Value, before: Option<&Value>, out: &mut Vec<Value>) {
        let id = &r["id"];
        let null = Value::Null;
        let was = |k: &str| before.map_or(&null, |b| &b[k]);
        if r["slot"].is_null() {
            if was("health") != &r["health"] {
                out.push(json!({"event": "health", "robot": id, "health": r["health"], "was": was("health")}));
            }
            return;
        }
        let state_changed = was("state") != &r["state"] || was("state_index") != &r["state_index"];
        if !r["state"].is_null() && state_changed {
            out.push(
                json!({"event": "state", "robot": id, "slot": r["slot"], "state": r["state"],
                "state_index": r["state_index"], "step": r["step"], "was": was("state")}),
            );
        } else if !r["state"].is_null() && was("step") != &r["step"] {
            out.push(json!({"event": "step", "robot": id, "state": r["state"], "step": r["step"]}));
        }
        if r["state"].is_null() && r["done"] != true && (state_changed || before.is_none()) {
            // Between two states: the next one waits for the master's authorization.
            let after = before.and_then(|b| b["state_index"].as_u64());
            out.push(json!({"event": "wait", "robot": id, "after": was("state"),
                "next": self.next_state(r["slot"].as_u64(), after)}));
        }
        if r["done"] == true && was("done") != &Value::Bool(true) {
            out.push(json!({"event": "done", "robot": id}));
        }
        if was("health") != &r["health"] {
            out.push(json!({"event": "health", "robot": id, "health": r["health"], "was": was("health")}));
        }
        if !r["holding"].is_null() && !was("holding").is_null() && was("holding") != &r["holding"] {
            out.push(json!({"event": "holding", "robot": id, "holding": r["holding"]}));
        }
    }

    /// The events between the last status and `s`, then `s` itself when more than
    /// its clocks changed.
    pub fn changes(&mut self, s: &Value) -> Vec<Value> {
        let mut out = Vec::new();
        let prev = self.last.take();
        let p = prev.as_ref();
        if p.and_then(phase) != phase(s) {
            out.push(
                json!({"event": "phase", "phase": phase(s), "was": p.and_then(phase),
                "detail": s["status"]}),
            );
        }
        let held = p.is_some_and(fleet_holding);
        if fleet_holding(s) && !held {
            out.push(json!({"event": "hold", "slots": s["status"]["slots"]}));
        } else if held && !fleet_holding(s) {
            out.push(json!({"event": "resume", "phase": phase(s)}));
        }
        let seen = p.and_then(|p| p["faults"].as_array()).map_or(0, Vec::len);
        for f in s["faults"].as_array().into_iter().flatten().skip(seen) {
            out.push(json!({"event": "fault", "fault": f}));
        }
        for r in s["robots"].as_array().into_iter().flatten() {
            let before = p
                .and_then(|p| p["robots"].as_array())
                .and_then(|rs| rs.iter().find(|b| b["id"] == r["id"]));
            self.robot_events(r, before, &mut out);
        }
        // The whole status once; then only what changed in it (clocks aside), by
        // path: `{"robots/1/health": "silent"}`.
        let shape = without_clocks(s);
        match &self.last_shape {
            None => out.push(json!({"event": "status", "status": s})),
            Some(before) if *before != shape => {
                let mut changes = Map::new();
                diff(before, &shape, "", &mut changes);
                out.push(json!({"event": "changed", "changes": changes}));
            }
            Some(_) => {}
        }
        self.last_shape = Some(shape);
        self.last = Some(s.clone());
        out
    }
}

fn unix_ms() -> f64 {
    SystemTime::now()
        .duration_since(UNIX_EPOCH)
        .map(|d| d.as_secs_f64() * 1000.0)
        .unwrap_or(0.0)
}

/// Prints lines, stamped; a closed stdout (the reader left) ends the watch.
struct Out {
    started: Instant,
}

impl Out {
    fn line(&self, mut v: Value, unix_ms: f64) -> Result<()> {
        if let Some(o) = v.as_object_mut() {
            o.insert("t_s".into(), json!(self.started.elapsed().as_secs_f64()));
            o.insert("unix_ms".into(), json!(unix_ms.round()));
        }
        let mut stdout = std::io::stdout().lock();
        writeln!(stdout, "{v}")
            .and_then(|_| stdout.flush())
            .context("stdout closed")
    }
}

/// The supervisor's state once it names the master's endpoint, or None when the
/// run has already ended (its result is there).
fn wait_for_fleet(dir: &Path, within: Duration, tick: Duration) -> Result<Option<Value>> {
    let deadline = Instant::now() + within;
    loop {
        if dir.join("result.json").exists() {
            return Ok(None);
        }
        let state = std::fs::read(dir.join("fleet.json"))
            .ok()
            .and_then(|b| serde_json::from_slice::<Value>(&b).ok());
        if let Some(s) = state.filter(|s| s["endpoint"].is_string() && s["run"].is_string()) {
            return Ok(Some(s));
        }
        if Instant::now() >= deadline {
            bail!(
                "no fleet came up in {} within {:.0} s (no fleet.json naming its master)",
                dir.display(),
                within.as_secs_f64()
            );
        }
        std::thread::sleep(tick);
    }
}

fn result_line(dir: &Path) -> Value {
    let r: Value = std::fs::read(dir.join("result.json"))
        .ok()
        .and_then(|b| serde_json::from_slice(&b).ok())
        .unwrap_or(Value::Null);
    json!({"event": "end", "by": "result", "success": r["success"], "closed_reason": r["closed_reason"]})
}

/// Runs `fleet watch`.
pub fn watch(a: WatchArgs) -> Result<ExitCode> {
    let dir = std::fs::canonicalize(&a.run).unwrap_or_else(|_| a.run.clone());
    let tick = Duration::from_millis(a.interval_ms);
    let out = Out {
        started: Instant::now(),
    };
    let Some(fleet) = wait_for_fleet(&dir, Duration::from_secs_f64(a.wait_s.max(0.0)), tick)?
    else {
        out.line(result_line(&dir), unix_ms())?;
        return Ok(ExitCode::SUCCESS);
    };
    let states = crate::run::read_program(&dir.join("task.fleet"))
        .map(|(p, _)| {
            p.machines
                .iter()
                .map(|m| m.states.iter().map(|s| s.name.clone()).collect())
                .collect()
        })
        .unwrap_or_default();
    // fleet.json is written as the processes start: the master may not listen yet.
    let deadline = Instant::now() + Duration::from_secs_f64(a.wait_s.max(0.0));
    let op = loop {
        match Operator::connect(&fleet) {
            Ok(op) => break op,
            Err(_) if dir.join("result.json").exists() => {
                out.line(result_line(&dir), unix_ms())?;
                return Ok(ExitCode::SUCCESS);
            }
            // A bad identity (a certificate of another authority, a key that is
            // not its certificate's, a key others can read) never gets better.
            Err(e) if crate::operator::is_identity_error(&e) => {
                return Err(e.context("cannot watch the fleet as its operator"));
            }
            Err(e) if Instant::now() >= deadline => return Err(e),
            Err(_) => std::thread::sleep(tick),
        }
    };
    out.line(
        json!({"event": "watching", "run": fleet["run"], "endpoint": fleet["endpoint"], "dir": dir}),
        unix_ms(),
    )?;
    let mut deriver = Deriver::new(states);
    let mut answering = None;
    let ask = tick.max(Duration::from_millis(250)) * 2;
    let end = loop {
        let polled = Instant::now();
        let status = op.status(ask);
        let at = unix_ms();
        if status.is_some() != answering.unwrap_or(false)
            && (answering.is_some() || status.is_some())
        {
            out.line(
                json!({"event": "master", "answering": status.is_some()}),
                at,
            )?;
        }
        answering = Some(status.is_some());
        match status {
            Some(s) => {
                for line in deriver.changes(&s) {
                    out.line(line, at)?;
                }
                if phase(&s) == Some("done") {
                    break json!({"event": "end", "by": "master", "completed": s["status"]["completed"],
                        "reason": s["status"]["reason"]});
                }
            }
            None if dir.join("result.json").exists() => break result_line(&dir),
            None if !crate::supervisor::socket_path(&dir).exists() => {
                break json!({"event": "end", "by": "gone",
                    "reason": "the supervisor is gone and the master does not answer"});
            }
            None => {}
        }
        if dir.join("result.json").exists() {
            break result_line(&dir);
        }
        std::thread::sleep(tick.saturating_sub(polled.elapsed()));
    };
    out.line(end, unix_ms())?;
    op.close();
    Ok(ExitCode::SUCCESS)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn robot(id: &str, slot: u64, state: Option<(&str, u64)>, step: u64, done: bool) -> Value {
        json!({"id": id, "slot": slot, "state": state.map(|s| s.0), "state_index": state.map(|s| s.1),
            "step": step, "done": done, "health": "ok", "holding": false, "since_s": 0.1})
    }

    fn status(phase: &str, holding: bool, robots: Vec<Value>, faults: &[&str]) -> Value {
        json!({"status": {"phase": phase, "holding": holding}, "robots": robots, "faults": faults,
            "uptime_s": 1.0, "decision_seq": 3})
    }

    fn kinds(v: &[Value]) -> Vec<String> {
        v.iter()
            .map(|e| e["event"].as_str().unwrap_or("?").to_string())
            .collect()
    }

    #[test]
    fn states_waits_and_completion_are_derived_from_two_statuses() {
        let names = vec![vec!["approach".to_string(), "grasp".to_string()]];
        let mut d = Deriver::new(names);
        let first = d.changes(&status(
            "running",
            false,
            vec![robot("lift-1", 0, None, 0, false)],
            &[],
        ));
        assert_eq!(kinds(&first), ["phase", "wait", "health", "status"]);
        assert_eq!(first[1]["next"], "approach");
        let e = d.changes(&status(
            "running",
            false,
            vec![robot("lift-1", 0, Some(("approach", 0)), 0, false)],
            &[],
        ));
        assert_eq!(kinds(&e), ["state", "changed"]);
        assert_eq!(e[0]["state"], "approach");
        // Only what changed, by path, not the whole status again.
        assert_eq!(
            e[1]["changes"],
            json!({"robots/0/state": "approach", "robots/0/state_index": 0})
        );
        let e = d.changes(&status(
            "running",
            false,
            vec![robot("lift-1", 0, Some(("approach", 0)), 1, false)],
            &[],
        ));
        assert_eq!(kinds(&e), ["step", "changed"]);
        let e = d.changes(&status(
            "running",
            false,
            vec![robot("lift-1", 0, None, 0, false)],
            &[],
        ));
        assert_eq!(kinds(&e), ["wait", "changed"]);
        assert_eq!(
            (&e[0]["after"], &e[0]["next"]),
            (&json!("approach"), &json!("grasp"))
        );
        let e = d.changes(&status(
            "done",
            false,
            vec![robot("lift-1", 0, None, 0, true)],
            &[],
        ));
        assert_eq!(kinds(&e), ["phase", "done", "changed"]);
    }

    #[test]
    fn only_clocks_changing_prints_nothing() {
        let mut d = Deriver::default();
        let mut s = status(
            "running",
            false,
            vec![robot("a", 0, Some(("x", 0)), 0, false)],
            &[],
        );
        d.changes(&s);
        s["uptime_s"] = json!(9.0);
        s["robots"][0]["since_s"] = json!(5.0);
        assert!(d.changes(&s).is_empty());
    }

    #[test]
    fn a_hold_its_fault_and_the_resume_are_told_once() {
        let mut d = Deriver::default();
        let r = || vec![robot("a", 0, Some(("x", 0)), 0, false)];
        d.changes(&status("running", false, r(), &[]));
        let e = d.changes(&status("recovering", true, r(), &["a lost"]));
        assert_eq!(kinds(&e), ["phase", "hold", "fault", "changed"]);
        assert_eq!(e[2]["fault"], "a lost");
        let e = d.changes(&status("running", false, r(), &["a lost"]));
        assert_eq!(kinds(&e), ["phase", "resume", "changed"]);
    }
}
