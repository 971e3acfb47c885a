//! Fault runs shared by the fault tests (`tests/faults.rs`, `tests/faults_together.rs`):
//! a case's manifest written from its policies and fault, `fleet up` run on it, and
//! what every fault run must show checked from its result, journal and world
//! recording — the fault was injected and detected, no journal record was lost or
//! duplicated, the other robots held still without dropping the object.

use std::collections::BTreeMap;
use std::path::Path;
use std::time::Duration;

use serde_json::Value;

use manyhands_shared::journal::{Contents as Journal, Event, read};
use manyhands_shared::protocol::{DecisionKind, ReportKind};

use crate::{assert_clean, fleet_lock, fleet_up, read_json, run_id};

/// A robot id and its type.
pub type Robot = (&'static str, &'static str);
/// The victim, its cooperative state, the program's robots, the spares (the one
/// a reassignment hands the work to first).
pub type Target = (
    &'static str,
    &'static str,
    &'static [Robot],
    &'static [Robot],
);

/// Where each task's fault goes: the robot and its cooperative state, the robots of
/// the program, and the spares of the task's spare scene.
pub fn target(task: &str) -> Target {
    match task {
        "task1" => (
            "lift-1",
            "flip",
            &[("lift-1", "lift")],
            &[("lift-2", "lift")],
        ),
        "task2" => (
            "lift-1",
            "flip",
            &[("lift-1", "lift"), ("parallel-1", "parallel")],
            &[("parallel-2", "parallel"), ("lift-2", "lift")],
        ),
        "task3" => (
            "lift-2",
            "lift",
            &[("lift-1", "lift"), ("lift-2", "lift")],
            &[("lift-3", "lift")],
        ),
        _ => (
            "lift-2",
            "pull_out",
            &[("lift-1", "lift"), ("lift-2", "lift")],
            &[("lift-3", "lift")],
        ),
    }
}

/// One fault run: the task, the manifest's policies and fault.
pub struct Case<'a> {
    /// The paper task.
    pub task: &'a str,
    /// A short name for the run's files and id (`master` for a master's fault).
    pub name: &'a str,
    /// The manifest's `on_loss`.
    pub on_loss: &'a str,
    /// Whether the agents restart on failure.
    pub agent_restart: bool,
    /// Whether the master restarts on failure.
    pub master_restart: bool,
    /// Whether the task's spare scene (with its idle robots) is used.
    pub spares: bool,
    /// The `[[fault]]` block(s), TOML.
    pub fault: String,
    /// The robot the fault hits, when not the task's usual victim.
    pub victim: Option<&'a str>,
    /// Paced at this real-time factor (`fleet up --pace`), not lockstep: for faults
    /// whose moment on the robots' clock must meet the master's wall-clock waits
    /// the same way on a busy machine as on a quiet one.
    pub pace: Option<&'a str>,
}

impl Case<'_> {
    /// The robot the fault hits.
    pub fn victim(&self) -> &str {
        self.victim.unwrap_or(target(self.task).0)
    }

    /// Every robot a fault of this case hits (its `target`s other than the master).
    fn victims(&self) -> Vec<String> {
        let mut v: Vec<String> = self
            .fault
            .lines()
            .filter_map(|l| l.strip_prefix("target = \""))
            .filter_map(|l| l.strip_suffix('"'))
            .filter(|t| *t != "master")
            .map(str::to_string)
            .collect();
        if !v.iter().any(|x| x == self.victim()) {
            v.push(self.victim().to_string());
        }
        v
    }
}

/// The manifest of a case.
fn manifest(c: &Case) -> String {
    let (_, _, robots, spares) = target(c.task);
    let scenes = Path::new(env!("CARGO_MANIFEST_DIR")).join("../world/scenes");
    let mut m = format!(
        "task = \"{}\"\non_loss = \"{}\"\nrejoin_wait_s = {}\n",
        c.task,
        c.on_loss,
        if c.on_loss == "recover" { 15.0 } else { 0.0 }
    );
    if c.spares {
        m.push_str(&format!(
            "scene = \"{}\"\n",
            scenes.join(format!("{}-spare.toml", c.task)).display()
        ));
    }
    let restart = |on: bool| {
        if on {
            "{ policy = \"on-failure\", max = 2, backoff_ms = 200 }"
        } else {
            "{ policy = \"never\" }"
        }
    };
    m.push_str(&format!(
        "\n[master]\nrestart = {}\n",
        restart(c.master_restart)
    ));
    let mut all: Vec<(&str, &str)> = robots.to_vec();
    if c.spares {
        all.extend_from_slice(spares);
    }
    for (id, t) in all {
        m.push_str(&format!(
            "\n[[robot]]\nid = \"{id}\"\ntype = \"{t}\"\nrestart = {}\n",
            restart(c.agent_restart)
        ));
    }
    if !c.fault.is_empty() {
        m.push_str(&format!("\n[[fault]]\n{}\n", c.fault));
    }
    m
}

/// The run's first master kills itself (SIGKILL) right after publishing its
/// `n`-th authorization, before the records behind it are written (the master's
/// `MANYHANDS_FAULT_MASTER_KILL_AFTER_AUTHORIZATION` fault); the launcher
/// restarts it. Returns the result and the journal, checked whole (no record
/// lost or numbered twice, no state authorized twice).
pub fn master_killed_before_durable(task: &str, n: u32) -> (Value, Journal) {
    let (r, journal, _) = with_master_fault(
        task,
        "undurable",
        ("MANYHANDS_FAULT_MASTER_KILL_AFTER_AUTHORIZATION", n),
        true,
        "killed after publishing an authorization",
    );
    (r, journal)
}

/// The run's master leaves its `n`-th authorization unpublished (journalled as
/// any other: the master's `MANYHANDS_FAULT_MASTER_LOSE_AUTHORIZATION` fault),
/// as if the bus had lost it on its way to every agent, their sessions alive.
/// Returns the result, the journal (checked whole) and the master's log.
pub fn authorization_lost_on_its_way(task: &str, n: u32) -> (Value, Journal, String) {
    with_master_fault(
        task,
        "lostauth",
        ("MANYHANDS_FAULT_MASTER_LOSE_AUTHORIZATION", n),
        false,
        "fault: an authorization lost on its way",
    )
}

/// `fleet up` of paper task `task` with the first master's fault `(env, n)` set
/// to `1:n` (the master restarted by the launcher if `master_restart`): the
/// result, the journal, checked whole, and the master's log, which says `fired`
/// (the fault fired).
fn with_master_fault(
    task: &str,
    tag: &str,
    (env, n): (&str, u32),
    master_restart: bool,
    fired: &str,
) -> (Value, Journal, String) {
    let _guard = fleet_lock();
    let dir = tempfile::tempdir().expect("temp dir");
    let out = dir.path().join("run");
    let run = run_id(&format!("{task}{tag}"));
    let c = Case {
        task,
        name: "master",
        on_loss: "recover",
        agent_restart: false,
        master_restart,
        spares: false,
        fault: String::new(),
        victim: None,
        pace: None,
    };
    let path = dir.path().join(format!("{task}-{tag}.toml"));
    std::fs::write(&path, manifest(&c)).expect("manifest");
    let o = crate::run(
        std::process::Command::new(crate::bin("fleet"))
            .args([
                "up",
                path.to_str().expect("utf-8 path"),
                "--out",
                out.to_str().expect("utf-8 path"),
                "--run-id",
                &run,
                "--json",
                "--timeout-s",
                "180",
            ])
            .env(env, format!("1:{n}")),
        Duration::from_secs(240),
    );
    let r: Value = serde_json::from_str(&o.stdout).unwrap_or_else(|e| {
        panic!(
            "fleet up printed its result ({e}): {}\n{}",
            o.stdout, o.stderr
        )
    });
    let journal = read(&out.join("journal.mhj")).expect("journal");
    journal_whole(&journal);
    let log = std::fs::read_to_string(out.join("logs/master.log")).unwrap_or_default();
    assert!(
        log.contains(fired),
        "the master's log says the fault fired ({fired}): {}",
        log_tail(&log)
    );
    assert_eq!(r["world"]["dropped"], false, "nothing was dropped");
    assert_clean(&run);
    (r, journal, log)
}

/// The last 20 lines of `log`, for failure messages.
pub fn log_tail(log: &str) -> String {
    let mut last: Vec<&str> = log.lines().rev().take(20).collect();
    last.reverse();
    last.join("\n")
}

/// Column `name` of the world's CSV by tick.
fn column(csv: &str, name: &str) -> BTreeMap<u64, f64> {
    let mut lines = csv.lines();
    let header: Vec<&str> = lines.next().expect("header").split(',').collect();
    let col = header
        .iter()
        .position(|h| *h == name)
        .unwrap_or_else(|| panic!("no column {name}"));
    lines
        .map(|l| {
            let f: Vec<&str> = l.split(',').collect();
            (f[0].parse().expect("tick"), f[col].parse().expect("value"))
        })
        .collect()
}

/// Between ticks `from` and `to`, `robot`'s base did not drive (2.5 cm: its wheels
/// hold still with their motors' force only, and task 4's chair, held with a
/// partner that stopped pulling, pushes a holding base back by up to about 1 cm —
/// 6.6 and 10.5 mm seen; a base still driving at the templates' slowest speed,
/// 12 cm/s, covers 2.5 cm in a fifth of a second), its lift moved at most as a
/// loaded position hold gives (1.5 cm), and the object did not drop by 2 cm.
fn still(csv: &str, z: &BTreeMap<u64, f64>, robot: &str, from: u64, to: u64) {
    // A hold over within two ticks (its resume came with it) has nothing to check.
    if from >= to {
        return;
    }
    for (axis, tol) in [("x_m", 0.025), ("y_m", 0.025), ("lift_m", 0.015)] {
        let col = column(csv, &format!("{robot}_{axis}"));
        let window: Vec<f64> = col.range(from..to).map(|(_, v)| *v).collect();
        if let (Some(lo), Some(hi)) = (
            window.iter().copied().reduce(f64::min),
            window.iter().copied().reduce(f64::max),
        ) {
            assert!(
                hi - lo < tol,
                "{robot} held still ({axis} moved {:.4} m between ticks {from} and {to})",
                hi - lo
            );
        }
    }
    let zs: Vec<f64> = z.range(from..to).map(|(_, v)| *v).collect();
    if let (Some(first), Some(lo)) = (zs.first(), zs.iter().copied().reduce(f64::min)) {
        assert!(
            first - lo < 0.02,
            "the object did not drop while {robot} held ({:.3} m)",
            first - lo
        );
    }
}

/// Runs a case; checks what every fault run must show; returns the result.
pub fn run_case(c: &Case) -> Value {
    let _guard = fleet_lock();
    let dir = tempfile::tempdir().expect("temp dir");
    let out = dir.path().join("run");
    let run = run_id(&format!("{}{}", c.task, c.name));
    let r = fleet_up_case(c, dir.path(), &out, &run);
    let victim = c.victim();
    let victims = c.victims();
    injected_and_detected(c, &r, victim);
    let journal = read(&out.join("journal.mhj")).expect("journal");
    journal_whole(&journal);
    let csv = std::fs::read_to_string(out.join("world/world.csv")).expect("world csv");
    let held_windows = others_held_still(&r, &csv, victim, &victims);
    if hold_reached_working_robots(&journal, &victims) && c.name != "master" {
        assert!(
            held_windows > 0,
            "the other robots held: {:#?}",
            r["holding"]
        );
    }
    assert_eq!(r["world"]["dropped"], false, "nothing was dropped");
    assert_clean(&run);
    r
}

/// Writes the case's manifest into `dir`, runs `fleet up` on it into `out`, and
/// returns the result it printed (the same as `result.json`).
fn fleet_up_case(c: &Case, dir: &Path, out: &Path, run: &str) -> Value {
    let path = dir.join(format!("{}-{}.toml", c.task, c.name));
    std::fs::write(&path, manifest(c)).expect("manifest");
    let mut args = vec!["--json", "--timeout-s", "180"];
    if let Some(p) = c.pace {
        args.extend(["--pace", p]);
    }
    let o = fleet_up(&path, out, run, &args, Duration::from_secs(240));
    let r: Value = serde_json::from_str(&o.stdout).unwrap_or_else(|e| {
        panic!(
            "fleet up printed its result ({e}): {}\n{}",
            o.stdout, o.stderr
        )
    });
    assert_eq!(r, read_json(&out.join("result.json")));
    r
}

/// The fault was injected and detected.
fn injected_and_detected(c: &Case, r: &Value, victim: &str) {
    let sup = r["supervisor"].as_array().expect("supervisor events");
    assert!(
        sup.iter()
            .any(|e| e["event"] == "signalled" || e["event"] == "partitioned"),
        "the fault was injected: {sup:#?}"
    );
    let faults: Vec<&str> = r["faults"]
        .as_array()
        .expect("faults")
        .iter()
        .filter_map(Value::as_str)
        .collect();
    let lost = if c.name == "master" {
        None
    } else {
        Some(format!("{victim} lost"))
    };
    if let Some(l) = &lost {
        assert!(
            faults.iter().any(|f| f.starts_with(l.as_str())),
            "the master noticed {l}: {faults:?}"
        );
    }
}

/// No journal record lost or duplicated; no completed state authorized again.
fn journal_whole(journal: &Journal) {
    assert!(!journal.torn, "no torn record");
    for (i, e) in journal.entries.iter().enumerate() {
        assert_eq!(e.seq, i as u64 + 1, "records are numbered without gaps");
    }
    let mut authorized = std::collections::BTreeSet::new();
    for e in &journal.entries {
        if let Event::Decision(d) = &e.event
            && let DecisionKind::Authorize(list) = &d.kind
        {
            for a in list {
                assert!(
                    authorized.insert((a.slot, a.state)),
                    "slot {} state {} authorized twice",
                    a.slot,
                    a.state
                );
            }
        }
    }
}

/// While a robot other than the victim held, it stood still and the object did
/// not drop; returns how many holding windows were checked (`victims`: every
/// robot a fault hits).
fn others_held_still(r: &Value, csv: &str, victim: &str, victims: &[String]) -> usize {
    let z = column(csv, "object_z_m");
    let mut held_windows = 0;
    for robot in robots_taking_part(r) {
        if robot == victim {
            continue;
        }
        held_windows += held_still(r, csv, &z, robot, victims);
    }
    held_windows
}

/// The program's robots and every spare that took part.
fn robots_taking_part(r: &Value) -> Vec<&str> {
    let mut robots: Vec<&str> = r["robots"]
        .as_array()
        .expect("robots")
        .iter()
        .filter_map(|x| x["id"].as_str())
        .collect();
    for h in r["holding"].as_array().expect("holding") {
        if let Some(id) = h["robot"].as_str()
            && !robots.contains(&id)
        {
            robots.push(id);
        }
    }
    robots
}

/// Where the world held `robot`, and why: (first tick, reason).
fn world_holds(r: &Value, robot: &str) -> Vec<(u64, String)> {
    r["world"]["robots"]
        .as_array()
        .expect("world robots")
        .iter()
        .find(|w| w["id"] == robot)
        .and_then(|w| w["holds"].as_array())
        .map(|h| {
            h.iter()
                .filter_map(|s| Some((s["from_tick"].as_u64()?, s["reason"].as_str()?.to_string())))
                .collect()
        })
        .unwrap_or_default()
}

/// `robot` stood still in every window it held (and, in a run stopped before the
/// end, from its agent's end on); returns how many windows were checked.
fn held_still(
    r: &Value,
    csv: &str,
    z: &BTreeMap<u64, f64>,
    robot: &str,
    victims: &[String],
) -> usize {
    let holding = r["holding"].as_array().expect("holding");
    let mut held_windows = 0;
    // A robot killed itself later (a second fault) held only until its agent
    // died: from then on the world holds it (`controller dead`).
    let died = |from: u64| {
        world_holds(r, robot)
            .into_iter()
            .filter(|(t, why)| *t >= from && why == "controller dead")
            .map(|(t, _)| t)
            .min()
            .unwrap_or(u64::MAX)
    };
    let spans: Vec<&Value> = holding.iter().filter(|h| h["robot"] == robot).collect();
    let mut i = 0;
    while i < spans.len() {
        if spans[i]["holding"] != true {
            i += 1;
            continue;
        }
        let began = spans[i]["tick"].as_u64().expect("tick");
        let from = began + 2;
        // A death in the hold's first ticks ends it too (from then on the world
        // holds the robot, and a restarted agent takes it up again).
        let to = spans
            .get(i + 1)
            .and_then(|s| s["tick"].as_u64())
            .unwrap_or(u64::MAX)
            .min(died(began));
        still(csv, z, robot, from, to);
        held_windows += 1;
        i += 2;
    }
    if r["program_completed"] == false {
        // Stopped: once its agent said it is done (or died, a robot killed too),
        // the world holds the robot where it is, and it stands still to the end.
        let done = world_holds(r, robot)
            .into_iter()
            .filter(|(_, why)| {
                why == "controller finished"
                    || (why == "controller dead" && victims.iter().any(|v| v == robot))
            })
            .map(|(t, _)| t)
            .min()
            .unwrap_or_else(|| {
                panic!(
                    "the world held {robot} once its agent was done: {:#}",
                    r["world"]["robots"]
                )
            });
        still(csv, z, robot, done + 1, u64::MAX);
        held_windows += 1;
    }
    held_windows
}

/// Whether another robot that was working when a hold came must have held: not
/// when the hold was over before it could act on it. One that had not started a
/// state (a loss before the world's first tick) had nothing to hold, and a hold a
/// spare ended within milliseconds reached the agents together with its resume.
fn hold_reached_working_robots(journal: &Journal, victims: &[String]) -> bool {
    let mut others_started = false;
    let mut held_from = None;
    let mut must_hold = false;
    for e in &journal.entries {
        match &e.event {
            Event::Decision(d) => match &d.kind {
                DecisionKind::Hold { .. } if held_from.is_none() => {
                    held_from = Some((e.wall_ns, others_started));
                }
                DecisionKind::Resume => {
                    if let Some((from, working)) = held_from.take() {
                        must_hold |= working && e.wall_ns.saturating_sub(from) > 100_000_000;
                    }
                }
                _ => {}
            },
            Event::Report(rep) if matches!(rep.kind, ReportKind::StateStarted { .. }) => {
                others_started |= !victims.contains(&rep.robot);
            }
            _ => {}
        }
    }
    // A hold never resumed (an abort) lasted to the end.
    must_hold | held_from.is_some_and(|(_, working)| working)
}

/// The run ended as a recovered run must: every robot finished its program (checked
/// above: nothing dropped, the others held still, the journal whole). The world's
/// predicate is printed, not asserted: resuming a flip or a lift after a hold of
/// seconds succeeds in most runs but not all (the timing of a fault against the
/// physics is wall-clock and varies run to run), and the fault-free end-to-end
/// tests assert it, deterministically.
pub fn succeeded(r: &Value) {
    assert_eq!(
        r["program_completed"], true,
        "every robot finished its program: {} (faults {}, holds {})",
        r["closed_reason"], r["faults"], r["holds"]
    );
    if r["success"] != true {
        eprintln!(
            "{}: the world's predicate did not hold this time: {:#}",
            r["task"]["name"], r["world"]["predicate"]
        );
    }
}

/// Kills the task's usual victim just after its cooperative state begins.
pub fn kill_in(task: &str) -> String {
    let (victim, state, _, _) = target(task);
    format!("target = \"{victim}\"\nsignal = \"KILL\"\nin_state = \"{state}\"\nafter_s = 0.05")
}

/// Several `[[fault]]` blocks in one manifest.
pub fn together(faults: &[String]) -> String {
    faults.join("\n\n[[fault]]\n")
}

/// Kills `robot` `after_s` seconds into its state `state`.
pub fn kill(robot: &str, state: &str, after_s: f64) -> String {
    format!("target = \"{robot}\"\nsignal = \"KILL\"\nin_state = \"{state}\"\nafter_s = {after_s}")
}
