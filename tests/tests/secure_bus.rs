//! The fleet bus is mutual TLS with access control, by default: an independent
//! client (the Python `eclipse-zenoh` package) without a certificate of the fleet's
//! authority, with one of another authority, or in plain TCP cannot connect; one
//! with a robot's certificate reaches only that robot's keys; the operator may ask
//! the status and put nothing. The attacks that worked on the open bus — a forged
//! decision numbered 2^40, a forged stop, a forged completion with an incarnation
//! the master never issued, a forged liveliness token and heartbeats for a robot
//! that is then really killed — leave the fleet unaffected, each checked on the
//! receiving side (the master's counters, the journal, the agents, the run's end).

use std::process::{Command, Stdio};
use std::time::Duration;

use serde_json::Value;

use manyhands_shared::program::ProgramHash;
use manyhands_shared::protocol::{Decision, DecisionKind, Heartbeat, Report, ReportKind, encode};
use manyhands_tests::secured::{Fleet, hex, refused_on, robot_ups, start};
use manyhands_tests::{ChildGuard, fleet, fleet_lock, python, python_script, wait_for};

#[test]
fn clients_without_the_fleets_certificates_cannot_connect_and_each_identity_reaches_only_its_keys()
{
    let _guard = fleet_lock();
    let mut f = start("task3", "tlsacl", "1", &[]);
    let running = f.running();
    let hash = ProgramHash::from_hex(running["program"].as_str().expect("hash")).expect("hex");

    strangers_cannot_connect(&f);
    a_robot_reaches_only_its_keys(&f, hash);
    the_operator_puts_nothing(&f, hash);

    let out = f.out.clone();
    let result = f.finish();
    assert_eq!(
        result["success"], true,
        "the fleet did its task: {:#}",
        result["closed_reason"]
    );
    // Nothing forged made a fault: no heartbeat deadline missed, no robot lost,
    // nothing reported, decided or stopped by a stranger.
    assert_eq!(
        result["faults"],
        serde_json::json!([]),
        "no fault from a forged message"
    );
    // lift-2's token came up once: the forged one never counted.
    let ups = robot_ups(&out.join("journal.mhj"), "lift-2");
    assert_eq!(
        ups, 1,
        "the forged token never reached the master: {ups} ups of lift-2's token"
    );
}

/// No certificate, another authority's, plain TCP: refused at connect.
fn strangers_cannot_connect(f: &Fleet) {
    let other = tempfile::tempdir().expect("dir");
    fleet(
        &["pki", "make"]
            .into_iter()
            .chain([other.path().to_str().expect("utf-8")])
            .chain(["--fleet", "intruder", "--robot", "lift-1"])
            .collect::<Vec<_>>(),
        Duration::from_secs(30),
    )
    .assert_success();
    let attempts = [
        (
            "no certificate",
            serde_json::json!({"endpoint": f.endpoint, "pki": f.pki()}),
        ),
        (
            "another authority's certificate",
            serde_json::json!({"endpoint": f.endpoint, "pki": other.path(), "name": "agent-lift-1"}),
        ),
        (
            "another authority's certificate, our CA trusted",
            serde_json::json!({"endpoint": f.endpoint, "pki": other.path(), "name": "agent-lift-1", "ca": f.pki().join("ca.pem")}),
        ),
        (
            "plain TCP",
            serde_json::json!({"endpoint": f.endpoint.replace("tls/", "tcp/")}),
        ),
    ];
    for (what, mut open) in attempts {
        // A refusal needs no long wait (zenoh retries until its connect timeout):
        // the fleet keeps running meanwhile, and lift-1's turn comes below.
        open["timeout_ms"] = 1000.into();
        let lines = f.client(serde_json::json!([{"open": open}]));
        assert_eq!(
            lines[0]["open"], false,
            "{what}: refused at connect: {lines:?}"
        );
    }
}

/// Lift-1's certificate: its own report arrives (garbage, so it is counted),
/// another robot's report, heartbeat and token, a forged decision numbered 2^40
/// and a forged stop do not. The forged completion with an incarnation the
/// master never issued arrives (it is lift-1's key) and is refused.
fn a_robot_reaches_only_its_keys(f: &Fleet, hash: ProgramHash) {
    let completion = hex(&encode(&Report {
        program: hash,
        robot: "lift-1".into(),
        incarnation: u64::MAX,
        seq: 1 << 30,
        tick: 0,
        time_ns: 0,
        kind: ReportKind::StateCompleted { slot: 0, state: 0 },
    }));
    let lift2_beat = hex(&encode(&Heartbeat {
        program: hash,
        robot: "lift-2".into(),
        incarnation: 1,
        decision_seq: 0,
        lacking: false,
        tick: 0,
        holding: false,
        refused: Default::default(),
        witness: None,
    }));
    let lines = f.client(serde_json::json!([
        f.open(Some("agent-lift-1")),
        {"put": {"key": f.key("report/lift-2"), "hex": "00ff"}},
        {"put": {"key": f.key("heartbeat/lift-2"), "hex": lift2_beat}},
        {"token": f.key("alive/robot/lift-2/lift/0123456789abcdef")},
        {"put": {"key": f.key("decision"), "hex": forged_decision(hash, 1 << 40, DecisionKind::Resume)}},
        {"put": {"key": f.key("decision"), "hex": forged_decision(hash, 1 << 40, DecisionKind::Stop { reason: "forged".into(), completed: true })}},
        {"put": {"key": f.key("report/lift-1"), "hex": completion}},
        // Last, on the same link: a marker the master counts once all the above
        // have been routed (or dropped).
        {"put": {"key": f.key("report/lift-1"), "hex": "00ff"}},
    ]));
    assert_eq!(
        lines[0]["open"], true,
        "lift-1's certificate connects: {lines:?}"
    );
    let counted = wait_for(Duration::from_secs(30), "the marker to be counted", || {
        let s = f.status();
        (s["refused"]["garbage"].as_u64() >= Some(1)).then_some(s)
    });
    assert_eq!(
        refused_on(&counted, &f.key("report/lift-1")),
        2,
        "its own key: both arrive, both refused: {:#}",
        counted["refused"]
    );
    assert_eq!(
        counted["refused"]["unissued"], 1,
        "the forged completion is refused"
    );
    assert_eq!(
        refused_on(&counted, &f.key("report/lift-2")),
        0,
        "another robot's report never arrives"
    );
    assert_eq!(refused_on(&counted, &f.key("heartbeat/lift-2")), 0);
    // What the access control dropped is counted by identity, action and key.
    let denied = &counted["acl_denied"];
    let by = denied["by"].as_object().expect("acl_denied.by");
    let forged_report = format!("agent-lift-1: Put (ingress) on {}", f.key("report/lift-2"));
    assert!(
        by.get(&forged_report).and_then(Value::as_u64) >= Some(1),
        "the denied put on lift-2's key is counted as lift-1's: {denied:#}"
    );
    assert!(
        by.keys().any(|k| k.contains(&f.key("decision"))),
        "the forged decisions are counted: {denied:#}"
    );
    for r in counted["robots"].as_array().expect("robots") {
        assert_eq!(r["health"], "ok", "{r}");
        let a = &r["refused"];
        assert_eq!(
            (
                a["garbage"].as_u64(),
                a["stale"].as_u64(),
                a["implausible"].as_u64()
            ),
            (Some(0), Some(0), Some(0)),
            "no forged decision reached {}: {a}",
            r["id"]
        );
    }
}

/// The operator: the status is answered, nothing it puts arrives.
fn the_operator_puts_nothing(f: &Fleet, hash: ProgramHash) {
    let lines = f.client(serde_json::json!([
        f.open(Some("operator")),
        {"put": {"key": f.key("report/lift-2"), "hex": "00ff"}},
        {"put": {"key": f.key("decision"), "hex": forged_decision(hash, 1 << 40, DecisionKind::Stop { reason: "forged".into(), completed: false })}},
        {"get": f.key("status")},
    ]));
    let s: Value =
        serde_json::from_str(lines[3]["replies"][0].as_str().expect("a status")).expect("JSON");
    assert_eq!(
        refused_on(&s, &f.key("report/lift-2")),
        0,
        "the operator's put never arrives"
    );
}

/// A forged decision of program `hash`, hex-encoded for the client.
fn forged_decision(hash: ProgramHash, seq: u64, kind: DecisionKind) -> String {
    hex(&encode(&Decision {
        program: hash,
        epoch: 1,
        seq,
        in_reply_to: None,
        kind,
        seal: [0; 16],
    }))
}

#[test]
fn a_forged_token_and_heartbeats_for_a_robot_do_not_hide_its_death() {
    let _guard = fleet_lock();
    let mut f = start("task3", "tlstoken", "2", &["--restarts", "2"]);
    let running = f.running();
    let hash = ProgramHash::from_hex(running["program"].as_str().expect("hash")).expect("hex");
    let beat = |incarnation: u64| {
        hex(&encode(&Heartbeat {
            program: hash,
            robot: "lift-2".into(),
            incarnation,
            decision_seq: 0,
            lacking: false,
            tick: 0,
            holding: false,
            refused: Default::default(),
            witness: None,
        }))
    };
    let real = running["robots"]
        .as_array()
        .and_then(|r| r.iter().find(|x| x["id"] == "lift-2"))
        .and_then(|x| x["incarnation"].as_u64())
        .expect("lift-2's incarnation");
    // With lift-2's own certificate (the access control lets it), a second session
    // holds a token for lift-2 and sends heartbeats — an issued incarnation's and a
    // made-up one — while the real lift-2 is killed.
    let mut holder = ChildGuard::spawn(
        Command::new(python())
            .arg(python_script("bus_client.py"))
            .arg(
                serde_json::json!([
                    f.open(Some("agent-lift-2")),
                    {"token": f.key("alive/robot/lift-2/lift/0123456789abcdef")},
                    {"put": {"key": f.key("heartbeat/lift-2"), "hex": beat(real)}},
                    {"put": {"key": f.key("heartbeat/lift-2"), "hex": beat(u64::MAX)}},
                    {"wait_stdin": true},
                ])
                .to_string(),
            )
            .stdin(Stdio::piped())
            .stdout(Stdio::null()),
    );
    wait_for(
        Duration::from_secs(30),
        "the forged heartbeats to be counted",
        || (f.status()["refused"]["unissued"].as_u64() >= Some(1)).then_some(()),
    );
    let o = fleet(
        &[
            "kill",
            "lift-2",
            "--signal",
            "KILL",
            "--run",
            f.out.to_str().expect("utf-8"),
        ],
        Duration::from_secs(30),
    );
    o.assert_success();
    let lost = wait_for(Duration::from_secs(30), "the master to notice", || {
        let s = f.status();
        s["faults"].as_array().and_then(|fs| {
            fs.iter().find_map(|x| {
                x.as_str()
                    .filter(|t| t.starts_with("lift-2 lost"))
                    .map(str::to_string)
            })
        })
    });
    assert!(
        lost.contains("liveliness token went away"),
        "its own session's token told its death at once, the forged one did not hide it: {lost}"
    );
    // Closing its stdin ends the forging client.
    drop(holder.child().stdin.take());
    holder.wait_timeout(Duration::from_secs(10));
    let result = f.finish();
    assert_eq!(
        result["program_completed"], true,
        "restarted, the fleet finished: {:#}",
        result["closed_reason"]
    );
    assert_eq!(
        result["faults"],
        serde_json::json!([lost]),
        "the kill was the run's one fault"
    );
}
