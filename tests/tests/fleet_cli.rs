//! An operator's day with `fleet`, from the shipped manifests as the README tells
//! it: start a paced fleet, watch it, kill an agent by hand (now, or when it enters
//! a state: with its restart policy the run still completes), read its logs, stop
//! it cleanly — and manifests that must be refused before anything starts.

use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::Duration;

use manyhands_tests::{
    ChildGuard, assert_clean, bin, fleet, fleet_lock, fleet_up, processes_with, read_json, run_id,
    wait_for,
};

/// A manifest shipped in deploy/manifests/.
fn shipped(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../deploy/manifests")
        .join(name)
}

fn s(p: &Path) -> &str {
    p.to_str().expect("utf-8 path")
}

fn status(dir: &std::path::Path) -> Option<serde_json::Value> {
    let o = fleet(
        &["status", "--run", dir.to_str()?, "--json"],
        Duration::from_secs(30),
    );
    (o.code() == Some(0))
        .then(|| serde_json::from_str(&o.stdout).ok())
        .flatten()
}

fn process<'a>(s: &'a serde_json::Value, name: &str) -> &'a serde_json::Value {
    s["supervisor"]["processes"]
        .as_array()
        .and_then(|ps| ps.iter().find(|p| p["name"] == name))
        .unwrap_or(&serde_json::Value::Null)
}

/// `fleet status` with an operator key of another fleet says which file is wrong
/// and exits 1 (not "master: not answering" and 0); with the key back it answers.
fn a_bad_operator_identity_says_so(out: &Path) {
    let state = read_json(&out.join("fleet.json"));
    let key = PathBuf::from(
        state["security"]["operator"]["key"]
            .as_str()
            .expect("the operator's key"),
    );
    let other = tempfile::tempdir().expect("temp dir");
    let foreign = other.path().join("pki");
    fleet(
        &[
            "pki",
            "make",
            s(&foreign),
            "--fleet",
            "other",
            "--robot",
            "lift-1",
        ],
        Duration::from_secs(30),
    )
    .assert_success();
    let kept = std::fs::read(&key).expect("key");
    std::fs::copy(foreign.join("operator.key"), &key).expect("a foreign key");
    let o = fleet(&["status", "--run", s(out)], Duration::from_secs(30));
    std::fs::write(&key, kept).expect("the key back");
    assert_eq!(o.code(), Some(1), "{}\n{}", o.stdout, o.stderr);
    assert!(
        o.stderr.contains("operator.key") && o.stderr.contains("is not the one"),
        "{}",
        o.stderr
    );
    assert!(
        status(out).is_some(),
        "with its own key back, status answers"
    );
}

#[test]
fn pki_check_names_a_certificate_of_another_authority_and_a_key_of_another_certificate() {
    let dir = tempfile::tempdir().expect("temp dir");
    let (a, b) = (dir.path().join("a"), dir.path().join("b"));
    for (d, fleet_id) in [(&a, "a"), (&b, "b")] {
        fleet(
            &[
                "pki",
                "make",
                s(d),
                "--fleet",
                fleet_id,
                "--robot",
                "lift-1",
            ],
            Duration::from_secs(30),
        )
        .assert_success();
    }
    fleet(&["pki", "check", s(&a)], Duration::from_secs(30)).assert_success();
    let check = |what: &str, expect: &str| {
        let o = fleet(&["pki", "check", s(&a)], Duration::from_secs(30));
        assert_eq!(o.code(), Some(1), "{what}: {}", o.stderr);
        assert!(o.stderr.contains(expect), "{what}: {}", o.stderr);
    };
    let pem = std::fs::read(a.join("agent-lift-1.pem")).expect("pem");
    std::fs::copy(b.join("agent-lift-1.pem"), a.join("agent-lift-1.pem")).expect("swap");
    check(
        "another authority's certificate",
        "agent-lift-1.pem: the certificate is not signed by the fleet's certificate authority",
    );
    std::fs::write(a.join("agent-lift-1.pem"), pem).expect("back");
    std::fs::copy(b.join("operator.key"), a.join("operator.key")).expect("swap");
    check(
        "a key of another certificate",
        "operator.key: this private key is not the one",
    );
}

#[test]
fn operator_kills_an_agent_then_stops_the_fleet() {
    let _guard = fleet_lock();
    let dir = tempfile::tempdir().expect("temp dir");
    // Paced at real time, so the run lasts long enough to be operated on.
    let manifest = shipped("task3-paced.toml");
    let out = dir.path().join("run");
    let run = run_id("cli");
    let mut up = ChildGuard::spawn(
        Command::new(bin("fleet"))
            .args([
                "up",
                manifest.to_str().expect("utf-8"),
                "--out",
                out.to_str().expect("utf-8"),
                "--run-id",
                &run,
                "--timeout-s",
                "120",
            ])
            .stdout(Stdio::null())
            .stderr(Stdio::null()),
    );
    // The fleet is up: both agents running, the master's view reachable over zenoh.
    let s = wait_for(
        Duration::from_secs(30),
        "the fleet up with the master answering",
        || {
            status(&out).filter(|s| {
                let robots = s["master"]["robots"]
                    .as_array()
                    .cloned()
                    .unwrap_or_default();
                process(s, "agent-lift-2")["running"] == true
                    && robots.len() == 2
                    && robots.iter().all(|r| r["state"].is_string())
            })
        },
    );
    assert_eq!(s["supervisor"]["run"], run.as_str());
    // Someone watches the run to its end: the whole status once, then changes.
    let mut watch = ChildGuard::spawn(
        Command::new(bin("fleet"))
            .args(["watch", "--run", out.to_str().expect("utf-8")])
            .stdout(Stdio::piped())
            .stderr(Stdio::null()),
    );
    let watched = watch.child().stdout.take().expect("watch's stdout");
    let lines = std::thread::spawn(move || {
        use std::io::BufRead;
        std::io::BufReader::new(watched)
            .lines()
            .map_while(Result::ok)
            .collect::<Vec<String>>()
    });
    killed_agent_is_restarted(&out, &s);
    logs_are_shown_by_process(&out);
    a_bad_operator_identity_says_so(&out);

    fleet(
        &["down", "--run", out.to_str().expect("utf-8")],
        Duration::from_secs(60),
    )
    .assert_success();
    let status = up.wait_timeout(Duration::from_secs(60));
    assert!(!status.success(), "a run stopped by hand did not succeed");
    watch.wait_timeout(Duration::from_secs(60));
    let events: Vec<serde_json::Value> = lines
        .join()
        .expect("the watch's lines")
        .iter()
        .map(|l| serde_json::from_str(l).expect("watch prints JSON lines"))
        .collect();
    let kinds: Vec<&str> = events
        .iter()
        .map(|e| e["event"].as_str().unwrap_or("?"))
        .collect();
    assert_eq!(
        kinds.iter().filter(|k| **k == "status").count(),
        1,
        "the whole status once: {kinds:?}"
    );
    let changed: Vec<&serde_json::Value> =
        events.iter().filter(|e| e["event"] == "changed").collect();
    assert!(!changed.is_empty(), "then what changed: {kinds:?}");
    assert!(
        changed
            .iter()
            .all(|e| e["changes"].as_object().is_some_and(|c| !c.is_empty())),
        "each change by its path: {changed:?}"
    );
    assert_eq!(kinds.last(), Some(&"end"), "{kinds:?}");
    let r = read_json(&out.join("result.json"));
    assert_eq!(r["ended"]["by"], "fleet down");
    assert_eq!(r["journal"]["torn"], false);
    assert_eq!(
        // The master journals the launcher's reason for stopping it.
        r["journal"]["closed"][1],
        "stopped by the operator (fleet down)",
        "{:#}",
        r["journal"]
    );
    let faults: Vec<&str> = r["faults"]
        .as_array()
        .expect("faults")
        .iter()
        .filter_map(|f| f.as_str())
        .collect();
    assert!(
        faults.iter().any(|f| f.starts_with("lift-2 lost")),
        "{faults:?}"
    );
    assert!(
        r["supervisor"]
            .as_array()
            .expect("events")
            .iter()
            .any(|e| e["event"] == "signalled" && e["detail"]["origin"] == "operator")
    );
    assert_clean(&run);
    let o = fleet(
        &["status", "--run", out.to_str().expect("utf-8")],
        Duration::from_secs(30),
    );
    assert_ne!(
        o.code(),
        Some(0),
        "no supervisor to ask once the fleet is down"
    );
}

/// `fleet kill lift-2 --signal KILL`: its agent is restarted, a new process
/// (`s`: the status before).
fn killed_agent_is_restarted(out: &Path, s: &serde_json::Value) {
    let pid_before = process(s, "agent-lift-2")["pid"].clone();

    let o = fleet(
        &[
            "kill",
            "lift-2",
            "--signal",
            "KILL",
            "--run",
            out.to_str().expect("utf-8"),
        ],
        Duration::from_secs(30),
    );
    o.assert_success();
    let s = wait_for(Duration::from_secs(30), "lift-2's agent restarted", || {
        status(out).filter(|s| {
            process(s, "agent-lift-2")["restarts"] == 1
                && process(s, "agent-lift-2")["running"] == true
        })
    });
    assert_ne!(
        process(&s, "agent-lift-2")["pid"],
        pid_before,
        "a new process"
    );
}

/// `fleet logs PROCESS`: the agent's log; an unknown process is an error.
fn logs_are_shown_by_process(out: &Path) {
    let o = fleet(
        &[
            "logs",
            "agent-lift-2",
            "--tail",
            "3",
            "--run",
            out.to_str().expect("utf-8"),
        ],
        Duration::from_secs(30),
    );
    o.assert_success();
    assert!(o.stdout.contains("agent"), "the agent's log: {}", o.stdout);
    let o = fleet(
        &["logs", "crane-9", "--run", out.to_str().expect("utf-8")],
        Duration::from_secs(30),
    );
    assert_ne!(o.code(), Some(0), "an unknown process is an error");
}

#[test]
fn a_kill_in_a_state_of_a_shipped_paced_fleet_is_survived() {
    let _guard = fleet_lock();
    let dir = tempfile::tempdir().expect("temp dir");
    let out = dir.path().join("run");
    let run = run_id("paced4");
    let up_out = dir.path().join("up.stdout");
    let mut up = ChildGuard::spawn(
        Command::new(bin("fleet"))
            .args(["up", s(&shipped("task4-paced.toml")), "--out", s(&out)])
            .args(["--run-id", &run, "--timeout-s", "180"])
            .stdout(std::fs::File::create(&up_out).expect("stdout file"))
            .stderr(Stdio::null()),
    );
    // Running: lift-1 in its first states while lift-2 waits for the chair to be
    // held up (it begins 9 s in).
    wait_for(Duration::from_secs(60), "the master answering", || {
        status(&out).filter(|s| {
            s["master"]["robots"]
                .as_array()
                .is_some_and(|r| r.len() == 2 && r[0]["state"].is_string())
        })
    });
    let o = fleet(&["status", "--run", s(&out)], Duration::from_secs(30));
    o.assert_success();
    assert!(
        o.stdout.contains("agent-lift-2") && o.stdout.contains("on-failure"),
        "status in words:\n{}",
        o.stdout
    );
    let o = fleet(
        &["kill", "lift-2", "--in-state", "pull_out", "--run", s(&out)],
        Duration::from_secs(30),
    );
    o.assert_success();
    assert_eq!(
        o.stdout.trim(),
        "lift-2 will get SIGKILL when it enters \"pull_out\""
    );
    // The agent dies in the joint pull, its policy restarts it, the master
    // resynchronises it, and the chair opens.
    let exit = up.wait_timeout(Duration::from_secs(240));
    let printed = std::fs::read_to_string(&up_out).expect("fleet up's stdout");
    let r = read_json(&out.join("result.json"));
    assert!(exit.success(), "{printed}\n{:#}", r["supervisor"]);
    assert!(printed.starts_with("task4: success"), "{printed}");
    assert_eq!(r["success"], true);
    let events = r["supervisor"].as_array().expect("events");
    assert!(
        events.iter().any(|e| e["event"] == "signalled"
            && e["detail"]["origin"] == "operator"
            && e["detail"]["in_state"] == "pull_out"
            && e["detail"]["process"] == "agent-lift-2"),
        "{events:#?}"
    );
    assert!(
        events
            .iter()
            .any(|e| e["event"] == "restarted" && e["detail"]["process"] == "agent-lift-2"),
        "{events:#?}"
    );
    assert!(
        r["faults"]
            .as_array()
            .expect("faults")
            .iter()
            .any(|f| f.as_str().is_some_and(|f| f.starts_with("lift-2 lost"))),
        "{:#}",
        r["faults"]
    );
    let log = std::fs::read_to_string(out.join("logs/fleet.log")).expect("fleet.log");
    assert!(log.contains("signalled"), "fleet's log:\n{log}");
    assert_clean(&run);
}

#[test]
fn pace_slows_a_lockstep_manifest_to_the_factor_asked() {
    let _guard = fleet_lock();
    let dir = tempfile::tempdir().expect("temp dir");
    let out = dir.path().join("run");
    let run = run_id("pace");
    let o = fleet_up(
        &shipped("task1.toml"),
        &out,
        &run,
        &["--pace", "4"],
        Duration::from_secs(240),
    );
    o.assert_success();
    let r = read_json(&out.join("result.json"));
    // No faster than 4x real time (the world's own measure; a busy machine is
    // only ever slower).
    let rtf = r["world"]["timing"]["real_time_factor"]
        .as_f64()
        .expect("real-time factor");
    assert!(rtf <= 4.4, "paced at 4x, ran at {rtf}x");
    let log = std::fs::read_to_string(out.join("logs/fleet.log")).expect("fleet.log");
    assert!(log.contains("clock=Paced rtf=4.0"), "{log}");
    assert_clean(&run);
    let o = fleet_up(
        &shipped("task1.toml"),
        &dir.path().join("refused"),
        &run_id("pace0"),
        &["--pace", "0"],
        Duration::from_secs(60),
    );
    // Refused as the command line is read (a usage error), with the range.
    assert_eq!(o.code(), Some(2), "{}", o.stderr);
    assert!(
        o.stderr.contains("'--pace <RTF>'") && o.stderr.contains("from 0.001 to 1000"),
        "{}",
        o.stderr
    );
}

/// Numeric flags are range-checked as the command line is read (a red-team find:
/// `--timeout-s nan` and `1e30` panicked): a usage error naming the flag, nothing
/// started.
#[test]
fn numeric_flags_out_of_range_are_usage_errors() {
    let dir = tempfile::tempdir().expect("temp dir");
    for (flag, value) in [
        ("--timeout-s", "nan"),
        ("--timeout-s", "1e30"),
        ("--timeout-s", "0"),
        ("--pace", "inf"),
    ] {
        let run = run_id("numflag");
        let o = fleet_up(
            &shipped("task1.toml"),
            &dir.path().join("never"),
            &run,
            &[flag, value],
            Duration::from_secs(60),
        );
        assert_eq!(o.code(), Some(2), "{flag} {value}: {}", o.stderr);
        assert!(
            o.stderr.contains(flag) && !o.stderr.contains("panicked"),
            "{flag} {value}: {}",
            o.stderr
        );
        assert!(
            !dir.path().join("never").exists(),
            "{flag} {value}: nothing made"
        );
        assert!(
            processes_with(&run).is_empty(),
            "{flag} {value}: nothing started"
        );
    }
}

#[test]
fn every_shipped_manifest_loads_and_the_paced_ones_are_paced() {
    use manyhands_deploy::manifest::Manifest;
    use manyhands_shared::runtime::ClockMode;
    for n in 1..=4 {
        let lockstep = Manifest::load(&shipped(&format!("task{n}.toml"))).expect("loads");
        let paced = Manifest::load(&shipped(&format!("task{n}-paced.toml"))).expect("loads");
        assert_eq!(lockstep.clock, ClockMode::Lockstep);
        assert_eq!((paced.clock, paced.rtf), (ClockMode::Paced, 1.0));
        assert_eq!(paced.task, lockstep.task);
        assert_eq!(paced.robot, lockstep.robot, "task{n}: the same fleet");
        assert!(
            paced.robot.iter().all(|r| r.restart.max > 0),
            "task{n}: every agent restarts after a kill"
        );
    }
}

/// `fleet up` on `manifest` fails with `expect` in its message and starts nothing.
fn refused(name: &str, manifest: &str, expect: &str) {
    let dir = tempfile::tempdir().expect("temp dir");
    let path = dir.path().join(format!("{name}.toml"));
    std::fs::write(&path, manifest).expect("manifest");
    let run = run_id(name);
    let out = dir.path().join("run");
    let o = fleet_up(&path, &out, &run, &[], Duration::from_secs(60));
    assert_eq!(o.code(), Some(1), "{name}: refused\n{}", o.stderr);
    assert!(
        o.stderr.contains(expect),
        "{name}: says {expect:?}:\n{}",
        o.stderr
    );
    assert!(!o.stderr.contains("panicked"), "{name}: no panic");
    assert!(processes_with(&run).is_empty(), "{name}: nothing started");
    assert!(
        !out.exists(),
        "{name}: the run directory it made is removed"
    );
    assert!(
        !o.stderr.contains("fleet status"),
        "{name}: no notice to watch a fleet that never came up:\n{}",
        o.stderr
    );
    assert_clean(&run);
}

#[test]
fn a_start_refused_for_a_busy_port_writes_nothing_and_moves_nothing() {
    let _guard = fleet_lock();
    let dir = tempfile::tempdir().expect("temp dir");
    // An earlier run, which runs/current points at.
    let runs = dir.path().join("runs");
    std::fs::create_dir_all(runs.join("earlier")).expect("earlier run");
    std::os::unix::fs::symlink(runs.join("earlier"), runs.join("current")).expect("current");
    let busy = std::net::TcpListener::bind("127.0.0.1:0").expect("a port");
    let port = busy.local_addr().expect("addr").port();
    let manifest = dir.path().join("busy.toml");
    std::fs::write(
        &manifest,
        format!("task = \"task1\"\n[master]\nport = {port}\n"),
    )
    .expect("manifest");
    let run = run_id("busyport");
    // The default run directory (runs/busy-SEED), as a person types it.
    let o = manyhands_tests::run(
        std::process::Command::new(manyhands_tests::bin("fleet"))
            .current_dir(dir.path())
            .args(["up", "busy.toml", "--run-id", &run]),
        Duration::from_secs(60),
    );
    assert_eq!(o.code(), Some(1), "{}", o.stderr);
    assert!(
        o.stderr
            .contains(&format!("port {port} on 127.0.0.1 is in use")),
        "{}",
        o.stderr
    );
    assert!(!o.stderr.contains("fleet status"), "{}", o.stderr);
    let mut left: Vec<String> = std::fs::read_dir(&runs)
        .expect("runs")
        .map(|e| e.expect("entry").file_name().to_string_lossy().into_owned())
        .collect();
    left.sort();
    assert_eq!(left, ["current", "earlier"], "nothing written under runs/");
    assert_eq!(
        std::fs::read_link(runs.join("current")).expect("link"),
        runs.join("earlier"),
        "runs/current still points at the earlier run"
    );
    drop(busy);
    assert_clean(&run);
}

#[test]
fn bad_manifests_are_refused_before_anything_starts() {
    let _guard = fleet_lock();
    refused(
        "unknown",
        "task = \"task1\"\ncolour = \"red\"\n",
        "unknown field `colour`",
    );
    refused(
        "robotfield",
        "task = \"task1\"\n[[robot]]\nid = \"lift-1\"\ntype = \"lift\"\nspeed = 3\n",
        "unknown field `speed`",
    );
    refused(
        "nohost",
        "task = \"task1\"\n[hosts.far]\naddress = \"10.77.0.2\"\nnetns = \"manyhands-no-such-ns\"\n[master]\nhost = \"far\"\n",
        "does not answer: network namespace \"manyhands-no-such-ns\" does not exist",
    );
    refused(
        "crane",
        "task = \"task1\"\n[[robot]]\nid = \"lift-1\"\ntype = \"lift\"\n[[robot]]\nid = \"crane-1\"\ntype = \"crane\"\n",
        "crane-1",
    );
    let busy = std::net::TcpListener::bind("127.0.0.1:0").expect("a port");
    let port = busy.local_addr().expect("addr").port();
    refused(
        "port",
        &format!("task = \"task1\"\n[master]\nport = {port}\n"),
        &format!("port {port} on 127.0.0.1 is in use"),
    );
    drop(busy);
}
