//! Endings tell the truth and nothing is lost: a world killed mid-run is named as
//! the run's end and its recording stays readable; a journal with one damaged
//! record is refused, untouched, by the master and by `master journal`; a killed
//! launcher's leftovers are removed by the next `fleet` command, which writes the
//! dead run's result.

use std::path::Path;
use std::process::{Command, Stdio};
use std::time::Duration;

use manyhands_shared::journal::{MAGIC, read};
use manyhands_tests::{
    ChildGuard, assert_clean, bin, fleet, fleet_lock, fleet_up, python, python_script, read_json,
    run, run_id, wait_for,
};

fn write_manifest(dir: &Path, body: &str) -> std::path::PathBuf {
    let p = dir.join("m.toml");
    std::fs::write(&p, body).expect("manifest");
    p
}

#[test]
fn a_killed_world_is_named_as_the_end_and_its_recording_stays_readable() {
    let _guard = fleet_lock();
    let dir = tempfile::tempdir().expect("dir");
    let m = write_manifest(
        dir.path(),
        "task = \"task3\"\nclock = \"paced\"\nrtf = 2\n\n[[fault]]\ntarget = \"world\"\nsignal = \"KILL\"\nin_state = \"lift-1/lift\"\nafter_s = 0.3\n",
    );
    let out = dir.path().join("run");
    let id = run_id("worldkill");
    let o = fleet_up(
        &m,
        &out,
        &id,
        &["--json", "--timeout-s", "120"],
        Duration::from_secs(180),
    );
    assert!(!o.status.success(), "the run failed: {}", o.stderr);
    let r: serde_json::Value = serde_json::from_str(&o.stdout).expect("a JSON result on stdout");
    assert_eq!(r, read_json(&out.join("result.json")));
    let why = r["closed_reason"].as_str().expect("reason");
    assert!(
        why.contains("the world killed by signal 9 (SIGKILL)"),
        "the result names the world's death: {why}"
    );
    assert_eq!(r["ended"]["by"], "world");
    // The master journalled the same reason when it was told to stop.
    assert!(
        r["journal"]["closed"][1]
            .as_str()
            .is_some_and(|j| j.contains("the world killed"))
    );
    // The recording is readable up to shortly before the death.
    let mcap = out.join("world/world.mcap");
    let o = run(
        Command::new(python())
            .arg(python_script("read_mcap.py"))
            .arg("--stream")
            .arg(&mcap),
        Duration::from_secs(60),
    );
    o.assert_success();
    let csv = std::fs::read_to_string(out.join("world/world.csv")).expect("world csv");
    assert!(
        csv.lines().count() > 50,
        "the CSV holds the run up to the death"
    );
    assert_clean(&id);
}

#[test]
fn a_journal_with_a_damaged_middle_record_is_refused_and_left_untouched() {
    let _guard = fleet_lock();
    let dir = tempfile::tempdir().expect("dir");
    let out = dir.path().join("run");
    fleet(
        &[
            "run",
            "task1",
            "--json",
            "--out",
            out.to_str().expect("utf-8"),
        ],
        Duration::from_secs(120),
    )
    .assert_success();
    let journal = out.join("journal.mhj");
    let whole = read(&journal).expect("journal");
    assert!(whole.entries.len() > 10);
    // Flip one bit inside the third record.
    let mut bytes = std::fs::read(&journal).expect("bytes");
    let mut at = MAGIC.len();
    for _ in 0..2 {
        let len = u32::from_le_bytes(bytes[at..at + 4].try_into().expect("4")) as usize;
        at += 8 + len;
    }
    let third = at;
    bytes[third + 10] ^= 0x04;
    std::fs::write(&journal, &bytes).expect("damage");

    let o = run(
        Command::new(bin("master")).arg("journal").arg(&journal),
        Duration::from_secs(30),
    );
    assert_eq!(
        o.code(),
        Some(3),
        "master journal exits non-zero: {}",
        o.stderr
    );
    assert!(
        o.stderr
            .contains(&format!("record 3 at byte offset {third}"))
            && o.stderr.contains("corrupt"),
        "names the record and its offset: {}",
        o.stderr
    );
    assert_eq!(
        o.stdout.lines().count(),
        2,
        "the two records before it are printed"
    );

    let o = run(
        Command::new(bin("master"))
            .args(["run", "--fleet", "resumed", "--insecure", "--listen"])
            .arg(format!("tcp/127.0.0.1:{}", manyhands_tests::free_port()))
            .arg("--program")
            .arg(out.join("task.fleet"))
            .arg("--journal")
            .arg(&journal)
            .args(["--assemble-timeout-s", "5"]),
        Duration::from_secs(60),
    );
    assert!(!o.status.success());
    assert!(
        o.stderr.contains("record 3") && o.stderr.contains("refuses to resume"),
        "the master refuses to resume, naming the record: {}",
        o.stderr
    );
    assert_eq!(
        std::fs::read(&journal).expect("bytes"),
        bytes,
        "the file is untouched"
    );
}

#[test]
fn a_killed_launcher_is_cleaned_up_by_the_next_fleet_command() {
    let _guard = fleet_lock();
    let dir = tempfile::tempdir().expect("dir");
    let m = write_manifest(
        dir.path(),
        "task = \"task3\"\nclock = \"paced\"\nrtf = 0.5\n",
    );
    let out = dir.path().join("run");
    let run = run_id("launcherkill");
    let mut up = ChildGuard::spawn(
        Command::new(bin("fleet"))
            .arg("up")
            .arg(&m)
            .arg("--out")
            .arg(&out)
            .args(["--run-id", &run])
            .stdin(Stdio::null())
            .stdout(Stdio::null())
            .stderr(Stdio::null()),
    );
    wait_for(Duration::from_secs(60), "the fleet to be running", || {
        let s = read_json_opt(&out.join("fleet.json"))?;
        (manyhands_basic_nodes::config::leftovers(&run).len() > 3
            && s["processes"].as_array()?.len() >= 4)
            .then_some(())
    });
    up.child().kill().expect("SIGKILL fleet up");
    up.wait_timeout(Duration::from_secs(10));
    // Its children die with it; what they shared stays until someone cleans up.
    wait_for(Duration::from_secs(30), "the children to die", || {
        manyhands_tests::processes_with(&format!("--run-id {run}"))
            .is_empty()
            .then_some(())
    });
    assert!(
        !manyhands_basic_nodes::config::leftovers(&run).is_empty(),
        "a killed launcher leaves shared memory behind"
    );
    assert!(out.join("fleet.sock").exists());
    // The next command in that directory cleans up and says so.
    let o = fleet(
        &["status", "--run", out.to_str().expect("utf-8")],
        Duration::from_secs(30),
    );
    assert!(
        o.stderr.contains("ended with its launcher"),
        "it says what it cleaned up: {}",
        o.stderr
    );
    assert_clean(&run);
    assert!(!out.join("fleet.sock").exists());
    let r = read_json(&out.join("result.json"));
    assert_eq!(r["success"], false);
    assert_eq!(r["ended"]["by"], "launcher died");
    assert!(r["cleaned_up"].as_array().is_some_and(|c| !c.is_empty()));
    // Every field a result documents, whatever ended the run.
    let documented = documented_result();
    let missing: Vec<&String> = documented
        .as_object()
        .expect("an object")
        .keys()
        .filter(|k| r.get(k.as_str()).is_none())
        .collect();
    assert!(missing.is_empty(), "fields missing: {missing:?}");
    assert_eq!(r["security"], "mtls");
    assert_eq!(
        r["robots"].as_array().map(Vec::len),
        Some(2),
        "{:#}",
        r["robots"]
    );
}

/// The example `result.json` of docs/formats.md §13.
fn documented_result() -> serde_json::Value {
    let doc =
        std::fs::read_to_string(Path::new(env!("CARGO_MANIFEST_DIR")).join("../docs/formats.md"))
            .expect("docs/formats.md");
    let start = doc.find("```json formats:result").expect("the example");
    let body = &doc[start..];
    let body = &body[body.find('\n').expect("a line") + 1..];
    let end = body.find("```").expect("its end");
    serde_json::from_str(&body[..end]).expect("the example parses")
}

fn read_json_opt(p: &Path) -> Option<serde_json::Value> {
    serde_json::from_slice(&std::fs::read(p).ok()?).ok()
}

#[test]
fn a_faults_delay_counts_robot_time_even_in_lockstep() {
    let _guard = fleet_lock();
    let dir = tempfile::tempdir().expect("dir");
    // Lockstep: the whole lift takes well under a second of wall time, but its
    // 1.2 s of robot time are where the fault lands.
    let m = write_manifest(
        dir.path(),
        "task = \"task3\"\n\n[[robot]]\nid = \"lift-1\"\ntype = \"lift\"\n\n[[robot]]\nid = \"lift-2\"\ntype = \"lift\"\nrestart = { policy = \"on-failure\", max = 2, backoff_ms = 100 }\n\n[[fault]]\ntarget = \"lift-2\"\nsignal = \"KILL\"\nin_state = \"lift\"\nafter_s = 1.2\n",
    );
    let out = dir.path().join("run");
    let run = run_id("robotclock");
    let o = fleet_up(
        &m,
        &out,
        &run,
        &["--json", "--timeout-s", "120"],
        Duration::from_secs(180),
    );
    let r: serde_json::Value = serde_json::from_str(&o.stdout).expect("a JSON result");
    assert_eq!(
        r["faults_not_fired"],
        serde_json::json!([]),
        "the fault came: {}",
        o.stderr
    );
    let signalled = r["supervisor"]
        .as_array()
        .expect("events")
        .iter()
        .find(|e| e["event"] == "signalled")
        .expect("signalled");
    let at = signalled["detail"]["robot_time_s"]
        .as_f64()
        .expect("robot time");
    let lift = r["states"]
        .as_array()
        .expect("states")
        .iter()
        .find(|s| s["robot"] == "lift-2" && s["state"] == "lift")
        .and_then(|s| s["start_s"].as_f64())
        .expect("lift-2's lift");
    assert!(
        (at - lift - 1.2).abs() < 0.1,
        "killed 1.2 s of robot time into the lift: at {at:.3} s, the lift began at {lift:.3} s"
    );
    assert!(
        r["faults"].to_string().contains("lift-2 lost"),
        "{}",
        r["faults"]
    );
    assert_clean(&run);
}

#[test]
fn a_fault_that_never_comes_is_reported_and_fails_the_run() {
    let _guard = fleet_lock();
    let dir = tempfile::tempdir().expect("dir");
    let m = write_manifest(
        dir.path(),
        "task = \"task3\"\n\n[[fault]]\ntarget = \"lift-2\"\nsignal = \"KILL\"\nin_state = \"lift\"\nafter_s = 600\n",
    );
    let out = dir.path().join("run");
    let run = run_id("neverfault");
    let o = fleet_up(
        &m,
        &out,
        &run,
        &["--json", "--timeout-s", "120"],
        Duration::from_secs(180),
    );
    assert!(!o.status.success(), "a fault that never came fails the run");
    let r: serde_json::Value = serde_json::from_str(&o.stdout).expect("a JSON result");
    assert_eq!(r["program_completed"], true);
    assert_eq!(r["success"], false);
    let left = r["faults_not_fired"].as_array().expect("list");
    assert_eq!(left.len(), 1, "{left:?}");
    assert!(
        left[0]
            .as_str()
            .is_some_and(|t| t.contains("SIGKILL to lift-2") && t.contains("lift")),
        "{left:?}"
    );
    assert_clean(&run);
}

#[test]
fn a_fault_in_a_state_no_program_has_is_refused_before_anything_starts() {
    let dir = tempfile::tempdir().expect("dir");
    let m = write_manifest(
        dir.path(),
        "task = \"task4\"\n\n[[fault]]\ntarget = \"lift-2\"\nsignal = \"KILL\"\nin_state = \"pullout\"\n",
    );
    let out = dir.path().join("run");
    let o = fleet_up(
        &m,
        &out,
        "refusedstate",
        &["--json"],
        Duration::from_secs(60),
    );
    assert!(!o.status.success());
    let r: serde_json::Value = serde_json::from_str(&o.stdout).expect("a JSON result");
    let why = r["ended"]["why"].as_str().expect("why");
    assert!(
        why.contains("\"pullout\" is not a state of lift-2's program") && why.contains("pull_out"),
        "lists the valid states: {why}"
    );
    assert!(!out.exists(), "nothing was written");
}
