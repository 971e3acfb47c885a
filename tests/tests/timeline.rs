//! `fleet timeline` on a real run of task 4: the merged trace read by an independent
//! reader, the picture, and the synchronization summary checked against the journal.

use std::collections::BTreeMap;
use std::process::Command;
use std::time::Duration;

use manyhands_tests::{
    fleet, fleet_lock, free_port, python, python_script, read_json, run, run_id,
};

#[test]
fn timeline_of_task4_shows_every_state_and_who_waited() {
    let guard = fleet_lock();
    let dir = tempfile::tempdir().expect("temp dir");
    let out = dir.path().join("run");
    let out_s = out.to_str().expect("utf-8");
    let port = free_port().to_string();
    fleet(
        &[
            "run",
            "task4",
            "--out",
            out_s,
            "--run-id",
            &run_id("timeline"),
            "--port",
            &port,
            "--timeout-s",
            "240",
        ],
        Duration::from_secs(300),
    )
    .assert_success();
    drop(guard);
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

    // The independent reader finds one state span per state the journal recorded,
    // behaviors inside them, and the processes of the run.
    let r = run(
        Command::new(python())
            .arg(python_script("read_trace.py"))
            .arg(tl.join("trace.json")),
        Duration::from_secs(60),
    );
    r.assert_success();
    let v: serde_json::Value = serde_json::from_str(r.stdout.trim()).expect("reader prints JSON");
    for (robot, n) in &states_of {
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
    let procs: Vec<&str> = v["processes"]
        .as_array()
        .expect("processes")
        .iter()
        .filter_map(|p| p.as_str())
        .collect();
    assert_eq!(procs, ["agent-lift-1", "agent-lift-2", "master", "world"]);

    // The picture: SVG with a bar per state, and a PNG.
    let svg = std::fs::read_to_string(tl.join("timeline.svg")).expect("svg");
    assert!(svg.starts_with("<svg"), "an SVG document");
    let total: usize = states_of.values().sum();
    assert!(svg.matches("<rect").count() >= total, "a bar per state");
    let png = std::fs::read(tl.join("timeline.png")).expect("png");
    assert_eq!(&png[..8], b"\x89PNG\r\n\x1a\n");

    // The summary agrees with the journal: every authorization that started states
    // is there, joint ones with both robots, each wait = start - ready.
    let t = read_json(&tl.join("timeline.json"));
    let syncs = t["syncs"].as_array().expect("syncs");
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
                w["ready_s"].as_f64().unwrap(),
                w["start_s"].as_f64().unwrap(),
                w["waited_s"].as_f64().unwrap(),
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
