//! A running fleet and the zenoh clients around it: the operator may ask the master
//! for the fleet's status (here the Python `eclipse-zenoh` package, with the
//! operator's certificate), and — below the secured bus's access control, on a fleet
//! run `--insecure` so that any session can reach its keys — messages with a wrong
//! hash, an unknown robot, a stale sequence, an incarnation the master never issued,
//! a decision number beyond what the master could issue, or garbage bytes are
//! refused, counted (not echoed), and change nothing.

use std::path::PathBuf;
use std::process::{Command, Stdio};
use std::time::Duration;

use manyhands_fleet_bus::zenoh::{Session, Wait};
use manyhands_fleet_bus::{Role, Security, open};
use manyhands_shared::keys::FleetKeys;
use manyhands_shared::program::ProgramHash;
use manyhands_shared::protocol::{
    Decision, DecisionKind, Heartbeat, RefusedCounts, Report, ReportKind, encode,
};
use manyhands_tests::{
    ChildGuard, assert_clean, bin, fleet_lock, free_port, python, python_script, read_json, run,
    run_id, wait_for,
};

/// A fleet running `task` in lockstep paced to `rtf` (slow enough to talk to), in a
/// temp dir.
struct Running {
    child: ChildGuard,
    run: String,
    endpoint: String,
    out: PathBuf,
    _dir: tempfile::TempDir,
}

fn start(task: &str, name: &str, rtf: &str, insecure: bool) -> Running {
    let dir = tempfile::tempdir().expect("temp dir");
    let out = dir.path().join("run");
    let run = run_id(name);
    let port = free_port();
    let child = ChildGuard::spawn(
        Command::new(bin("fleet"))
            .args([
                "run",
                task,
                "--json",
                "--pace",
                rtf,
                "--timeout-s",
                "120",
                "--run-id",
                &run,
                "--port",
                &port.to_string(),
            ])
            .args(insecure.then_some("--insecure"))
            .arg("--out")
            .arg(&out)
            .stdin(Stdio::null())
            .stdout(Stdio::null())
            .stderr(Stdio::null()),
    );
    Running {
        child,
        run,
        endpoint: format!("{}/127.0.0.1:{port}", if insecure { "tcp" } else { "tls" }),
        out,
        _dir: dir,
    }
}

impl Running {
    /// Waits for the run to end; returns its result.
    fn finish(&mut self) -> serde_json::Value {
        let status = self.child.wait_timeout(Duration::from_secs(150));
        let result = read_json(&self.out.join("result.json"));
        assert!(status.success(), "the run succeeds: {result:#}");
        assert_clean(&self.run);
        result
    }
}

fn status(s: &Session, keys: &FleetKeys) -> Option<serde_json::Value> {
    let replies = s
        .get(keys.status())
        .timeout(Duration::from_secs(2))
        .wait()
        .ok()?;
    let reply = replies.recv().ok()?;
    let sample = reply.result().ok()?;
    serde_json::from_slice(&sample.payload().to_bytes()).ok()
}

#[test]
fn python_zenoh_client_reads_the_fleet_status() {
    let _guard = fleet_lock();
    let mut fleet = start("task3", "pystatus", "2", false);
    let pki = wait_for(Duration::from_secs(60), "the fleet's certificates", || {
        let p = fleet.out.join("pki");
        p.join("operator.key").exists().then_some(p)
    });
    let o = run(
        Command::new(python())
            .arg(python_script("query_status.py"))
            .args([&fleet.endpoint, &fleet.run, "60"])
            .arg(&pki),
        Duration::from_secs(90),
    );
    o.assert_success();
    let v: serde_json::Value =
        serde_json::from_str(o.stdout.trim()).expect("the script prints the status JSON");
    assert_eq!(v["fleet"], fleet.run.as_str());
    assert_eq!(v["task"], "task3");
    assert_eq!(v["status"]["phase"], "running");
    let robots = v["robots"].as_array().expect("robots");
    let ids: Vec<&str> = robots
        .iter()
        .map(|r| r["id"].as_str().expect("id"))
        .collect();
    assert_eq!(ids, ["lift-1", "lift-2"]);
    for r in robots {
        assert_eq!(r["type"], "lift");
        assert_eq!(r["health"], "ok", "{r}");
        assert!(
            r["last_heartbeat_s"].as_f64().is_some_and(|s| s < 2.0),
            "recent heartbeat: {r}"
        );
    }
    assert!(
        v["program"].as_str().is_some_and(|h| h.len() == 64),
        "the program hash is given"
    );
    let result = fleet.finish();
    assert_eq!(result["success"], true);
}

#[test]
fn bad_messages_on_the_fleet_keys_are_refused_counted_and_change_nothing() {
    let _guard = fleet_lock();
    let mut fleet = start("task3", "badmsg", "2", true);
    let keys = FleetKeys::new(&fleet.run);
    let s = wait_for(
        Duration::from_secs(30),
        "a zenoh session to the master",
        || {
            open(
                &Role::Client {
                    connect: vec![fleet.endpoint.clone()],
                },
                &Security::Insecure,
            )
            .ok()
        },
    );
    let running = wait_for(Duration::from_secs(60), "the fleet to run", || {
        status(&s, &keys).filter(|v| v["status"]["phase"] == "running")
    });
    let hash = ProgramHash::from_hex(running["program"].as_str().expect("hash")).expect("hex hash");
    let lift1 = running["robots"]
        .as_array()
        .and_then(|r| r.iter().find(|x| x["id"] == "lift-1"))
        .and_then(|x| x["incarnation"].as_u64())
        .expect("lift-1's incarnation");
    forge_for_the_master(&s, &keys, hash, lift1);
    forge_for_the_agents(&s, &keys, hash);

    let counted = wait_for(
        Duration::from_secs(30),
        "the refusals to be counted",
        || {
            let v = status(&s, &keys)?;
            let m = &v["refused"];
            let master_ok = m["garbage"].as_u64()? >= 2
                && m["wrong_hash"].as_u64()? >= 2
                && m["unknown_robot"].as_u64()? >= 1
                && m["stale"].as_u64()? >= 1
                && m["unissued"].as_u64()? >= 1;
            let agents_ok = v["robots"].as_array()?.iter().all(|r| {
                let a = &r["refused"];
                a["garbage"].as_u64() >= Some(1)
                    && a["foreign"].as_u64() >= Some(1)
                    && a["stale"].as_u64() >= Some(1)
                    && a["implausible"].as_u64() >= Some(1)
            });
            (master_ok && agents_ok).then_some(v)
        },
    );
    // Every robot is still healthy and nobody was held by the forged messages.
    for r in counted["robots"].as_array().expect("robots") {
        assert_ne!(r["health"], "lost", "{r}");
    }
    let _ = s.close().wait();
    let out = fleet.out.clone();
    let result = fleet.finish();
    assert_eq!(result["success"], true);
    assert_eq!(
        result["holds"].as_array().map(Vec::len),
        Some(0),
        "the forged hold was not taken: {:#}",
        result["holds"]
    );
    assert_eq!(
        result["faults"].as_array().map(Vec::len),
        Some(0),
        "the forged fault was not taken"
    );
    // Counted, not echoed: one summary line per interval names each reason.
    let master_log = std::fs::read_to_string(out.join("logs/master.log")).expect("master log");
    for words in [
        "malformed message",
        "message for another program",
        "message from an unknown robot",
        "stale message",
        "incarnation the master never issued",
    ] {
        assert!(
            master_log.contains(words),
            "the master's summary names {words:?}"
        );
    }
    let lines = master_log.lines().filter(|l| l.contains("refused")).count();
    assert!(
        lines <= 3,
        "a few summary lines, not one per message: {lines}"
    );
}

/// Another program's hash: what a message of another fleet carries.
const OTHER: ProgramHash = ProgramHash([7; 32]);

fn put(s: &Session, key: String, bytes: Vec<u8>) {
    s.put(key, bytes).wait().expect("put");
}

/// A forged fault report.
fn report(program: ProgramHash, robot: &str, incarnation: u64) -> Report {
    Report {
        program,
        robot: robot.into(),
        incarnation,
        seq: 1,
        tick: 0,
        time_ns: 0,
        kind: ReportKind::Fault {
            slot: Some(0),
            state: Some(0),
            reason: "forged".into(),
        },
    }
}

/// To the master: garbage, another program's report, an unknown robot, a stale
/// report (lift-1's first number again, `lift1` its incarnation), one with an
/// incarnation the master never issued, a garbage heartbeat, another program's
/// heartbeat.
fn forge_for_the_master(s: &Session, keys: &FleetKeys, hash: ProgramHash, lift1: u64) {
    put(s, keys.report("lift-1"), b"\x00\xffnot a message".to_vec());
    put(
        s,
        keys.report("lift-1"),
        encode(&report(OTHER, "lift-1", u64::MAX)),
    );
    put(
        s,
        keys.report("ghost-7"),
        encode(&report(hash, "ghost-7", u64::MAX)),
    );
    put(
        s,
        keys.report("lift-1"),
        encode(&report(hash, "lift-1", lift1)),
    );
    put(
        s,
        keys.report("lift-1"),
        encode(&report(hash, "lift-1", u64::MAX)),
    );
    put(s, keys.heartbeat("lift-1"), b"MHH\x01\xff\xff".to_vec());
    let hb = Heartbeat {
        program: OTHER,
        robot: "lift-2".into(),
        incarnation: 1,
        decision_seq: 0,
        lacking: false,
        tick: 0,
        holding: true,
        refused: RefusedCounts::default(),
        witness: None,
    };
    put(s, keys.heartbeat("lift-2"), encode(&hb));
}

/// To the agents: garbage, another program's stop, a stale hold, a decision
/// numbered beyond anything the master could have issued.
fn forge_for_the_agents(s: &Session, keys: &FleetKeys, hash: ProgramHash) {
    put(s, keys.decision(), vec![0x4d, 0x48]);
    let stop = Decision {
        program: OTHER,
        epoch: 9,
        seq: u64::MAX,
        in_reply_to: None,
        kind: DecisionKind::Stop {
            reason: "forged".into(),
            completed: false,
        },
        seal: [0; 16],
    };
    put(s, keys.decision(), encode(&stop));
    let hold = Decision {
        program: hash,
        epoch: 1,
        seq: 1,
        in_reply_to: None,
        kind: DecisionKind::Hold {
            reason: "forged".into(),
        },
        seal: [0; 16],
    };
    put(s, keys.decision(), encode(&hold));
    let forged = Decision {
        program: hash,
        epoch: 1,
        seq: 1 << 40,
        in_reply_to: None,
        kind: DecisionKind::Stop {
            reason: "forged".into(),
            completed: true,
        },
        seal: [0; 16],
    };
    put(s, keys.decision(), encode(&forged));
}
