//! The four paper tasks end to end as real processes — world, master, one agent per
//! robot — over loopback zenoh and iceoryx2 shared memory, checked from the run's
//! `result.json` and, independently, from its journal and program.

use std::collections::BTreeMap;
use std::path::Path;
use std::time::Duration;

use manyhands_shared::journal::{Event, read};
use manyhands_shared::program::decode_program;
use manyhands_shared::protocol::{DecisionKind, ReportKind};
use manyhands_tests::{assert_clean, fleet, fleet_lock, free_port, read_json, run_id, teacher};

/// One authorization as the journal recorded it.
#[derive(Debug, Clone)]
struct Authorized {
    decision: u64,
    wall_ns: u64,
    robot: String,
    state: String,
}

/// What the journal says about a run.
struct Journal {
    authorized: Vec<Authorized>,
    /// `(robot, state name) → simulated start, ns`.
    started_ns: BTreeMap<(String, String), u64>,
    completed: Option<bool>,
}

fn journal(dir: &Path) -> Journal {
    let (program, _) = decode_program(&std::fs::read(dir.join("task.fleet")).expect("program"))
        .expect("valid program");
    let c = read(&dir.join("journal.mhj")).expect("journal reads");
    assert!(!c.torn, "a cleanly ended run has no torn record");
    for (i, e) in c.entries.iter().enumerate() {
        assert_eq!(
            e.seq,
            i as u64 + 1,
            "journal records are numbered without gaps or repeats"
        );
    }
    let name = |slot: u16, state: u16| {
        program.machines[slot as usize].states[state as usize]
            .name
            .clone()
    };
    let mut j = Journal {
        authorized: Vec::new(),
        started_ns: BTreeMap::new(),
        completed: None,
    };
    for e in &c.entries {
        match &e.event {
            Event::Decision(d) => {
                if let DecisionKind::Authorize(list) = &d.kind {
                    for a in list {
                        j.authorized.push(Authorized {
                            decision: d.seq,
                            wall_ns: e.wall_ns,
                            robot: a.robot.clone(),
                            state: name(a.slot, a.state),
                        });
                    }
                }
            }
            Event::Report(r) => {
                if let ReportKind::StateStarted { slot, state, .. } = r.kind {
                    j.started_ns
                        .insert((r.robot.clone(), name(slot, state)), r.time_ns);
                }
            }
            Event::Closed { completed, .. } => j.completed = Some(*completed),
            _ => {}
        }
    }
    // Every state of every robot's program was authorized exactly once.
    for (slot, m) in program.machines.iter().enumerate() {
        for s in &m.states {
            let n = j
                .authorized
                .iter()
                .filter(|a| a.robot == program.robots[slot].id && a.state == s.name)
                .count();
            assert_eq!(
                n, 1,
                "{} {:?} authorized {n} times",
                program.robots[slot].id, s.name
            );
        }
    }
    j
}

impl Journal {
    fn auth(&self, robot: &str, state: &str) -> &Authorized {
        self.authorized
            .iter()
            .find(|a| a.robot == robot && a.state == state)
            .unwrap_or_else(|| {
                panic!(
                    "{robot} {state:?} was never authorized: {:#?}",
                    self.authorized
                )
            })
    }

    /// Asserts two robots' states were authorized by one decision and started on the
    /// same simulated tick.
    fn together(&self, a: (&str, &str), b: (&str, &str)) {
        let (x, y) = (self.auth(a.0, a.1), self.auth(b.0, b.1));
        assert_eq!(
            x.decision, y.decision,
            "{a:?} and {b:?} are authorized by one decision"
        );
        assert_eq!(x.wall_ns, y.wall_ns, "one decision, one journal time");
        let sx = self.started_ns[&(a.0.to_string(), a.1.to_string())];
        let sy = self.started_ns[&(b.0.to_string(), b.1.to_string())];
        assert_eq!(sx, sy, "{a:?} and {b:?} start on the same tick");
    }
}

/// `fleet run TARGET --json EXTRA…` into `dir/run`, with its own port and run id;
/// returns what it printed and the run id.
fn fleet_run(dir: &Path, target: &str, extra: &[&str]) -> (manyhands_tests::Output, String) {
    let mut with_json = vec!["--json"];
    with_json.extend_from_slice(extra);
    fleet_run_printing(dir, target, &with_json)
}

/// [`fleet_run`] printing what a person sees (no `--json` unless in `extra`).
fn fleet_run_printing(
    dir: &Path,
    target: &str,
    extra: &[&str],
) -> (manyhands_tests::Output, String) {
    let out = dir.join("run");
    let run = run_id(target.rsplit('/').next().unwrap_or(target));
    let port = free_port().to_string();
    let mut args = vec![
        "run",
        target,
        "--out",
        out.to_str().expect("utf-8 path"),
        "--run-id",
        &run,
        "--port",
        &port,
        "--timeout-s",
        "240",
    ];
    args.extend_from_slice(extra);
    (fleet(&args, Duration::from_secs(300)), run)
}

/// Runs `task` with its own port and run id; returns the result and the run dir.
fn run_task(task: &str) -> (serde_json::Value, tempfile::TempDir) {
    let _guard = fleet_lock();
    let dir = tempfile::tempdir().expect("temp dir");
    let out = dir.path().join("run");
    let (o, run) = fleet_run(dir.path(), task, &[]);
    o.assert_success();
    let printed: serde_json::Value =
        serde_json::from_str(&o.stdout).expect("--json prints the result");
    let written = read_json(&out.join("result.json"));
    assert_eq!(printed, written, "--json prints what result.json holds");
    assert_eq!(written["success"], true, "{task} succeeds: {written:#}");
    assert_eq!(
        written["world"]["success"], true,
        "the world's predicate holds"
    );
    assert_eq!(written["world"]["dropped"], false, "nothing was dropped");
    for f in [
        "logs/world.log",
        "logs/master.log",
        "journal.mhj",
        "world/world.mcap",
        "task.fleet",
        "scene.toml",
    ] {
        assert!(out.join(f).exists(), "the run directory has {f}");
    }
    for r in written["robots"].as_array().expect("robots") {
        let id = r["id"].as_str().expect("id");
        assert!(
            out.join(format!("logs/agent-{id}.log")).exists(),
            "agent {id} has a log"
        );
    }
    // Every state has an end, in simulated time, after its start.
    for s in written["states"].as_array().expect("states") {
        let (a, b) = (s["start_s"].as_f64().expect("start"), s["end_s"].as_f64());
        assert!(b.is_some_and(|b| b >= a), "state ran to its end: {s}");
    }
    assert_eq!(
        written["leftovers_removed"].as_array().map(Vec::len),
        Some(0),
        "every process cleaned up after itself"
    );
    assert_clean(&run);
    (written, dir)
}

#[test]
fn task1_one_lift_robot_flips_the_briefcase() {
    let (r, dir) = run_task("task1");
    let j = journal(&dir.path().join("run"));
    assert_eq!(j.completed, Some(true));
    assert_eq!(r["robots"].as_array().map(Vec::len), Some(1));
    let order: Vec<&str> = j.authorized.iter().map(|a| a.state.as_str()).collect();
    assert_eq!(order, ["approach", "grasp", "flip", "release"]);
}

#[test]
fn task2_the_lift_robot_waits_for_the_parallel_robots_support() {
    let (r, dir) = run_task("task2");
    let j = journal(&dir.path().join("run"));
    assert_eq!(j.completed, Some(true));
    let types: Vec<&str> = r["robots"]
        .as_array()
        .expect("robots")
        .iter()
        .map(|x| x["type"].as_str().expect("type"))
        .collect();
    assert_eq!(types, ["lift", "parallel"]);
    // The support robot holds the scale before the lift robot may even approach.
    let support = j.auth("parallel-1", "support");
    let approach = j.auth("lift-1", "approach");
    assert!(
        approach.decision > support.decision,
        "lift-1 approaches after the support is authorized"
    );
    let held = j.started_ns[&("parallel-1".to_string(), "support".to_string())];
    let went = j.started_ns[&("lift-1".to_string(), "approach".to_string())];
    assert!(went > held, "lift-1 starts after parallel-1 supports");
}

#[test]
fn task3_two_lift_robots_lift_together() {
    let (_, dir) = run_task("task3");
    let j = journal(&dir.path().join("run"));
    assert_eq!(j.completed, Some(true));
    j.together(("lift-1", "lift"), ("lift-2", "lift"));
    j.together(("lift-1", "grasp"), ("lift-2", "grasp"));
}

#[test]
fn task4_each_hand_one_robot_and_they_pull_out_together() {
    let (_, dir) = run_task("task4");
    let j = journal(&dir.path().join("run"));
    assert_eq!(j.completed, Some(true));
    j.together(("lift-1", "pull_out"), ("lift-2", "pull_out"));
    // The left hand (lift-2) comes in only after the right one holds the chair.
    assert!(
        j.auth("lift-2", "searching vertical").decision
            > j.auth("lift-1", "hold vertical").decision
    );
}

/// The support is what makes task 2 work: the same demonstration answered "the
/// object did not slip" compiles to the lift robot alone, and on task 2's floor its
/// flip drags the scale's pivot away instead of tipping it over.
#[test]
fn task2_without_the_support_the_scale_slides_away() {
    let _guard = fleet_lock();
    let dir = tempfile::tempdir().expect("temp dir");
    let demo = dir.path().join("demo");
    teacher(&[
        "synth",
        "--task",
        "task2",
        "--out",
        demo.to_str().expect("utf-8 path"),
    ])
    .assert_success();
    let states = demo.join("states.toml");
    let text = std::fs::read_to_string(&states).expect("states");
    assert!(
        text.contains("slipped = true"),
        "task 2's answer: it slipped"
    );
    std::fs::write(&states, text.replace("slipped = true", "slipped = false")).expect("write");
    let (o, run) = fleet_run_printing(
        dir.path(),
        demo.to_str().expect("utf-8 path"),
        &["--scene", "task2"],
    );
    let r = read_json(&dir.path().join("run/result.json"));
    assert!(!o.status.success(), "the run reports failure: {r:#}");
    let ids: Vec<&str> = r["robots"]
        .as_array()
        .expect("robots")
        .iter()
        .map(|x| x["id"].as_str().expect("id"))
        .collect();
    assert_eq!(ids, ["lift-1"], "no support robot was allocated");
    assert_eq!(r["world"]["success"], false, "the flip failed: {r:#}");
    let shift = r["world"]["predicate"]["last"]["pivot_shift_m"]
        .as_f64()
        .expect("pivot shift");
    assert!(
        shift > 0.2,
        "the scale's pivot slid away ({shift:.3} m): the floor is too slippery to flip it unsupported"
    );
    // The failure says which condition failed, with its value, when the task
    // came undone or that it never held, and what the robot was doing then —
    // in result.json and in what `fleet run` printed.
    let why = r["why"].as_str().expect("a failed run says why");
    assert!(
        why.starts_with("the task is not done: ")
            && why.contains(&format!(
                "the scale's pivot edge moved ≤ 8 cm: {:.1} cm at the end",
                shift * 100.0
            )),
        "{why}"
    );
    let failed: Vec<&str> = r["world"]["conditions"]
        .as_array()
        .expect("conditions")
        .iter()
        .filter(|c| c["holds"] == false)
        .map(|c| c["measure"].as_str().expect("measure"))
        .collect();
    assert!(failed.contains(&"pivot_shift_m"), "{failed:?}");
    assert!(o.stdout.contains(&format!("  why: {why}")), "{}", o.stdout);
    // What a person reads: events as sentences in robot time (no raw JSON), and
    // how to draw the timeline at the end.
    let lines: Vec<&str> = o.stdout.lines().collect();
    assert!(
        lines
            .iter()
            .filter(|l| l.trim_start().starts_with("at "))
            .all(|l| l.contains(" s robot time: ") && !l.contains('{')),
        "{}",
        o.stdout
    );
    assert!(
        lines
            .last()
            .is_some_and(|l| l.starts_with("timeline: `fleet timeline ")),
        "{}",
        o.stdout
    );
    assert_clean(&run);
}
