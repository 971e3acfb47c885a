//! `fleet timeline` on real runs: task 4's merged trace read by an independent
//! reader (with an arrow from every authorization to the state it started, and the
//! master's decisions with their arguments), the picture with its legend and its
//! colours, and the synchronization summary checked against the journal; task 2's
//! support drawn holding through the flip; a run with a robot killed in its pull-out
//! showing the fault, the hold, the resynchronisation and the resumed state.

use std::collections::BTreeMap;
use std::path::Path;
use std::process::Command;
use std::time::Duration;

use serde_json::Value;

use manyhands_shared::journal::{Event, read};
use manyhands_tests::{
    assert_clean, fleet, fleet_lock, fleet_run_task, fleet_up, python, python_script, read_json,
    run, run_id,
};

/// Runs `fleet timeline RUN` and returns `timeline.json`.
fn timeline_of(out: &Path) -> Value {
    fleet(
        &["timeline", out.to_str().expect("utf-8")],
        Duration::from_secs(60),
    )
    .assert_success();
    read_json(&out.join("timeline/timeline.json"))
}

/// A state's name without the " (2)" of a repeat.
fn base(state: &str) -> &str {
    match state.rsplit_once(" (") {
        Some((b, n)) if n.trim_end_matches(')').parse::<u32>().is_ok() => b,
        _ => state,
    }
}

/// The picture has a legend naming every state, and fills each state's bars with
/// the colour `timeline.json` gives it.
fn picture_has_legend_and_colours(out: &Path, t: &Value) {
    let svg = std::fs::read_to_string(out.join("timeline/timeline.svg")).expect("svg");
    let colours = t["colours"].as_object().expect("colours");
    for s in t["spans"].as_array().expect("spans") {
        if s["kind"] == "state" || s["kind"] == "resumed" {
            let name = base(s["state"].as_str().expect("state"));
            let c = colours[name]
                .as_str()
                .unwrap_or_else(|| panic!("no colour for {name}"));
            assert!(
                svg.to_lowercase().contains(&format!("fill=\"{c}\"")),
                "{name}'s bars are drawn in {c}"
            );
        }
    }
    if svg.contains("<text") {
        for word in [
            "legend",
            "authorization",
            "fault",
            "resynchronised",
            "support keeps its hold",
        ] {
            assert!(svg.contains(word), "the legend explains {word:?}");
        }
        for name in colours.keys() {
            assert!(svg.contains(name.as_str()), "the legend names {name}");
        }
    } else {
        eprintln!(
            "no TrueType font (.ci/prepare installs one): the legend's words are not checked"
        );
    }
}

#[test]
fn timeline_of_task4_shows_every_state_and_who_waited() {
    let dir = tempfile::tempdir().expect("temp dir");
    let out = dir.path().join("run");
    let out_s = out.to_str().expect("utf-8");
    fleet_run_task("task4", &out, "timeline");
    let result = read_json(&out.join("result.json"));
    let mut states_of: BTreeMap<String, usize> = BTreeMap::new();
    for s in result["states"].as_array().expect("states") {
        *states_of
            .entry(s["robot"].as_str().expect("robot").to_string())
            .or_default() += 1;
    }
    assert_eq!(states_of.len(), 2, "two robots ran states: {states_of:?}");

    // A damaged trace line (a process killed mid-write) is skipped, and said so.
    let agent_trace = out.join("trace/agent-lift-1.jsonl");
    let mut text = std::fs::read_to_string(&agent_trace).expect("agent trace");
    text.push_str("{\"timestamp\":\"2026-12-13T2");
    std::fs::write(&agent_trace, text).expect("damage");

    let o = fleet(&["timeline", out_s], Duration::from_secs(60));
    o.assert_success();
    assert!(
        o.stderr.contains("1 trace line(s) were not JSON"),
        "{}",
        o.stderr
    );
    let tl = out.join("timeline");
    for f in [
        "trace.json",
        "timeline.json",
        "summary.txt",
        "timeline.svg",
        "timeline.png",
    ] {
        assert!(
            o.stdout.contains(tl.join(f).to_str().expect("utf-8")),
            "{f} written: {}",
            o.stdout
        );
    }

    trace_has_every_state_and_decision(&out, &tl, &result, &states_of);
    picture_has_a_bar_per_state(&tl, &states_of);
    summary_agrees_with_the_journal(&out, &tl, &result);
}

/// The independent reader finds one state span per state the journal recorded,
/// behaviors inside them, and the processes of the run.
fn trace_has_every_state_and_decision(
    out: &Path,
    tl: &Path,
    result: &serde_json::Value,
    states_of: &BTreeMap<String, usize>,
) {
    let r = run(
        Command::new(python())
            .arg(python_script("read_trace.py"))
            .arg(tl.join("trace.json")),
        Duration::from_secs(60),
    );
    r.assert_success();
    let v: serde_json::Value = serde_json::from_str(r.stdout.trim()).expect("reader prints JSON");
    for (robot, n) in states_of {
        assert_eq!(
            v["spans"][robot]["state"], *n as u64,
            "{robot}'s state spans: {v}"
        );
        assert!(
            v["spans"][robot]["behavior"].as_u64().unwrap_or(0) >= *n as u64,
            "{robot}'s behaviors: {v}"
        );
        assert!(
            v["instants"][robot].as_u64().unwrap_or(0) > 0,
            "events about {robot}: {v}"
        );
    }
    // An arrow from every authorization to the state it started.
    for (robot, n) in states_of {
        assert_eq!(
            v["flows"][robot], *n as u64,
            "{robot}'s authorization arrows: {v}"
        );
    }
    // The master's decisions, each with its arguments as the journal has them.
    let journal = read(&out.join("journal.mhj")).expect("journal");
    let decided = journal
        .entries
        .iter()
        .filter(|e| matches!(e.event, Event::Decision(_)))
        .count();
    let decisions = v["decisions"].as_array().expect("decisions");
    assert_eq!(decisions.len(), decided, "one decision event per decision");
    for a in result["authorizations"].as_array().expect("authorizations") {
        let d = decisions
            .iter()
            .find(|d| d["decision"]["seq"] == a["seq"])
            .unwrap_or_else(|| panic!("decision {} in the trace", a["seq"]));
        assert_eq!(d["name"], "decision: authorize");
        assert!(
            d["decision"]["authorizations"]
                .as_array()
                .expect("arguments")
                .iter()
                .any(|x| x["robot"] == a["robot"] && x["state"] == a["state"]),
            "decision {} names {} and {}: {d}",
            a["seq"],
            a["robot"],
            a["state"]
        );
    }
    let procs: Vec<&str> = v["processes"]
        .as_array()
        .expect("processes")
        .iter()
        .filter_map(|p| p.as_str())
        .collect();
    assert_eq!(procs, ["agent-lift-1", "agent-lift-2", "master", "world"]);
}

/// The picture: SVG with a bar per state, and a PNG.
fn picture_has_a_bar_per_state(tl: &Path, states_of: &BTreeMap<String, usize>) {
    let svg = std::fs::read_to_string(tl.join("timeline.svg")).expect("svg");
    assert!(svg.starts_with("<svg"), "an SVG document");
    let total: usize = states_of.values().sum();
    assert!(svg.matches("<rect").count() >= total, "a bar per state");
    let png = std::fs::read(tl.join("timeline.png")).expect("png");
    assert_eq!(&png[..8], b"\x89PNG\r\n\x1a\n");
}

/// The summary agrees with the journal: every authorization that started states
/// is there, joint ones with both robots, each wait = start - ready.
fn summary_agrees_with_the_journal(out: &Path, tl: &Path, result: &serde_json::Value) {
    let out_s = out.to_str().expect("utf-8");
    let t = read_json(&tl.join("timeline.json"));
    picture_has_legend_and_colours(out, &t);
    assert_eq!(
        marker_counts(out),
        (1, 1),
        "no fault, no resync: the legend's only"
    );
    let syncs = t["syncs"].as_array().expect("syncs");
    let numbers: Vec<u64> = syncs.iter().filter_map(|s| s["n"].as_u64()).collect();
    assert_eq!(
        numbers,
        (1..=syncs.len() as u64).collect::<Vec<_>>(),
        "synchronization points numbered without gaps"
    );
    let authorized: std::collections::BTreeSet<u64> = result["authorizations"]
        .as_array()
        .expect("authorizations")
        .iter()
        .filter_map(|a| a["seq"].as_u64())
        .collect();
    assert_eq!(
        syncs
            .iter()
            .filter_map(|s| s["seq"].as_u64())
            .collect::<std::collections::BTreeSet<_>>(),
        authorized
    );
    let pull = syncs
        .iter()
        .find(|s| {
            s["waits"]
                .as_array()
                .is_some_and(|w| w.iter().any(|w| w["state"] == "pull_out"))
        })
        .expect("the pull-out synchronization");
    assert_eq!(pull["joint"], true);
    assert_eq!(
        pull["waits"].as_array().expect("waits").len(),
        2,
        "both robots start pulling together"
    );
    for s in syncs {
        for w in s["waits"].as_array().expect("waits") {
            let (ready, start, waited) = (
                w["ready_s"].as_f64().expect("ready_s"),
                w["start_s"].as_f64().expect("start_s"),
                w["waited_s"].as_f64().expect("waited_s"),
            );
            assert!(
                (start - ready - waited).abs() < 1e-6 && waited >= 0.0,
                "{w}"
            );
        }
    }
    let o = fleet(&["timeline", out_s, "--summary"], Duration::from_secs(60));
    o.assert_success();
    assert!(
        o.stdout.contains("joint start") && o.stdout.contains("lift-2       -> pull_out"),
        "{}",
        o.stdout
    );
    assert_eq!(
        o.stdout,
        std::fs::read_to_string(tl.join("summary.txt")).expect("summary")
    );
}

/// Task 2's support robot finishes its last state ("support", once its hold is
/// established) long before the flip it supports; the picture goes on drawing its
/// hold, to the end of its grip in the world's record.
#[test]
fn timeline_of_task2_draws_the_support_holding_through_the_flip() {
    let dir = tempfile::tempdir().expect("temp dir");
    let out = dir.path().join("run");
    fleet_run_task("task2", &out, "tlsupport");
    let t = timeline_of(&out);
    let spans = t["spans"].as_array().expect("spans");
    let span = |robot: &str, state: &str| {
        spans
            .iter()
            .find(|s| s["robot"] == robot && s["state"] == state)
            .unwrap_or_else(|| panic!("{robot} {state} in {spans:#?}"))
    };
    let support = span("parallel-1", "support");
    let flip = span("lift-1", "flip");
    let hold = spans
        .iter()
        .find(|s| s["kind"] == "support_hold")
        .unwrap_or_else(|| panic!("a support hold in {spans:#?}"));
    assert_eq!(hold["robot"], "parallel-1");
    assert_eq!(hold["start_s"], support["end_s"], "from its last state on");
    assert!(
        hold["end_s"].as_f64().expect("end") >= flip["end_s"].as_f64().expect("flip end"),
        "through the flip: {hold} against {flip}"
    );
    // Its end is the world's: the grip's end, or the run's.
    let world = read_json(&out.join("world/world-result.json"));
    let ended = world["grip_events"]
        .as_array()
        .expect("grip events")
        .iter()
        .filter(|e| e["robot"] == "parallel-1" && e["kind"]["event"] != "gripped")
        .filter_map(|e| e["tick"].as_f64())
        .map(|tick| tick * 0.01)
        .chain(std::iter::once(t["end_s"].as_f64().expect("end")))
        .any(|s| (s - hold["end_s"].as_f64().expect("end")).abs() < 0.011);
    assert!(ended, "the hold ends where the grip did: {hold}");
    picture_has_legend_and_colours(&out, &t);
    let o = fleet(
        &["timeline", out.to_str().expect("utf-8"), "--summary"],
        Duration::from_secs(60),
    );
    assert!(
        o.stdout.contains("parallel-1 keeps its hold"),
        "{}",
        o.stdout
    );
}

/// Task 4 with lift-2 killed in its pull-out and restarted: the picture marks the
/// fault, the fleet's hold and the resynchronisation, and draws lift-2's pull-out
/// as resumed; its joint start lists both robots; every state of the result is there.
#[test]
fn timeline_of_a_fault_marks_it_and_shows_the_resumed_state() {
    let _guard = fleet_lock();
    let dir = tempfile::tempdir().expect("temp dir");
    let manifest = dir.path().join("kill.toml");
    // Paced, so the pull-out lasts long enough in wall time for the kill to land in it.
    let restart = "{ policy = \"on-failure\", max = 2, backoff_ms = 200 }";
    std::fs::write(
        &manifest,
        format!(
            "task = \"task4\"\nclock = \"paced\"\nrtf = 4.0\non_loss = \"recover\"\nrejoin_wait_s = 15.0\n\
             [[robot]]\nid = \"lift-1\"\ntype = \"lift\"\nrestart = {restart}\n\
             [[robot]]\nid = \"lift-2\"\ntype = \"lift\"\nrestart = {restart}\n\
             [[fault]]\ntarget = \"lift-2\"\nsignal = \"KILL\"\nin_state = \"pull_out\"\nafter_s = 0.05\n"
        ),
    )
    .expect("manifest");
    let out = dir.path().join("run");
    let run = run_id("tlfault");
    let o = fleet_up(
        &manifest,
        &out,
        &run,
        &["--json", "--timeout-s", "180"],
        Duration::from_secs(240),
    );
    assert!(o.status.success(), "{}\n{}", o.stdout, o.stderr);
    assert_clean(&run);
    let result = read_json(&out.join("result.json"));
    let t = timeline_of(&out);
    let marks = t["marks"].as_array().expect("marks");
    let mark = |kind: &str| {
        marks
            .iter()
            .find(|m| m["kind"] == kind && m["robot"] == "lift-2")
            .unwrap_or_else(|| panic!("a {kind} mark for lift-2 in {marks:#?}"))
    };
    let (fault, resync) = (mark("fault"), mark("resync"));
    assert!(
        fault["text"]
            .as_str()
            .expect("text")
            .contains("lift-2 lost")
    );
    let holds = t["holds"].as_array().expect("holds");
    assert!(
        holds.iter().any(|h| h["to_s"].is_number()),
        "a hold that ended: {holds:#?}"
    );
    // The hold begins where the world saw lift-2's controller die (its record's
    // hold, "controller dead"), not at lift-2's last report before (its pull-out
    // began long before the kill).
    let dead_s = result["world"]["robots"]
        .as_array()
        .and_then(|rs| rs.iter().find(|r| r["id"] == "lift-2"))
        .and_then(|r| r["holds"].as_array())
        .and_then(|hs| hs.iter().find(|h| h["reason"] == "controller dead"))
        .and_then(|h| h["from_tick"].as_f64())
        .map(|tick| tick * 0.01)
        .unwrap_or_else(|| {
            panic!(
                "the world's record of lift-2's death: {:#}",
                result["world"]["robots"]
            )
        });
    let first = holds[0]["from_s"].as_f64().expect("from_s");
    assert!(
        (first - dead_s).abs() <= 0.011,
        "the drawn hold starts at {first} s, the world saw the death at {dead_s} s"
    );
    let spans = t["spans"].as_array().expect("spans");
    let pull = spans
        .iter()
        .find(|s| s["robot"] == "lift-2" && s["state"] == "pull_out")
        .unwrap_or_else(|| panic!("lift-2's pull-out in {spans:#?}"));
    // Resumed at a resynchronisation of lift-2 (the restart's; a further one, a
    // robot taken back again after a loss at start-up, may follow it).
    let resyncs: Vec<&Value> = marks
        .iter()
        .filter(|m| m["kind"] == "resync" && m["robot"] == "lift-2")
        .collect();
    assert!(
        resyncs.iter().any(|m| m["at_s"] == pull["resumed_at_s"]),
        "resumed at a resync: {pull} (resyncs {resyncs:?}, the first {resync})"
    );
    assert!(pull["end_s"].is_number(), "and finished: {pull}");
    let syncs = t["syncs"].as_array().expect("syncs");
    let joint = syncs
        .iter()
        .find(|s| {
            s["waits"]
                .as_array()
                .is_some_and(|w| w.iter().any(|w| w["state"] == "pull_out"))
        })
        .expect("the pull-out's synchronization");
    let robots: Vec<&str> = joint["waits"]
        .as_array()
        .expect("waits")
        .iter()
        .filter_map(|w| w["robot"].as_str())
        .collect();
    assert!(
        robots.contains(&"lift-1") && robots.contains(&"lift-2"),
        "{joint}"
    );
    for s in result["states"].as_array().expect("states") {
        assert!(
            spans
                .iter()
                .any(|x| x["robot"] == s["robot"] && x["state"] == s["state"]),
            "the result's {} {} is drawn",
            s["robot"],
            s["state"]
        );
    }
    picture_has_legend_and_colours(&out, &t);
    // Beyond the legend's own sample of each mark, one on the picture.
    let (faults, resyncs) = marker_counts(&out);
    assert!(
        faults >= 2,
        "a fault marker besides the legend's ({faults})"
    );
    assert!(
        resyncs >= 2,
        "a resync marker besides the legend's ({resyncs})"
    );
}

/// How many fault and resync markers the picture has (the legend shows one of each).
fn marker_counts(out: &Path) -> (usize, usize) {
    let svg = std::fs::read_to_string(out.join("timeline/timeline.svg")).expect("svg");
    let count = |tag: &str, fill: &str| {
        svg.split('<')
            .filter(|e| e.starts_with(tag) && e.contains(&format!("fill=\"{fill}\"")))
            .count()
    };
    (count("polygon", "#960000"), count("circle", "#143CC8"))
}

#[test]
fn timeline_of_something_that_is_not_a_run_says_so() {
    let dir = tempfile::tempdir().expect("temp dir");
    let o = fleet(
        &["timeline", dir.path().to_str().expect("utf-8")],
        Duration::from_secs(30),
    );
    assert_eq!(o.code(), Some(1));
    assert!(
        o.stderr.contains("is not a run directory (no journal.mhj)"),
        "{}",
        o.stderr
    );
}
