//! Every process's end is an event: TERM, INT, KILL and STOP sent from outside the
//! run to the world, the master, an agent and the launcher (`fleet run`) each end
//! with a true reason and leave nothing behind.
//!
//! A red-team pass found a SIGTERM to the world ending the run only at its
//! 600 s timeout (the world exited 0 and nobody noticed it was gone), and an agent
//! sent SIGTERM exiting 0, so its restart policy never applied. Now:
//!
//! | process | TERM, INT | KILL | STOP (from outside) |
//! |---|---|---|---|
//! | world | the run ends as the world's death | the same | killed after the heartbeat deadline: the world's death |
//! | master | the master stops the run (operator stop) | restarted, resumes from its journal | killed after the deadline, restarted |
//! | agent | exits 128+N, restarted by its policy | restarted | lost, killed after the deadline, restarted |
//! | launcher | operator stop, exit 130/143, `result.json` | children die, the next command cleans up (`endings.rs`) | the robots' links (the launcher's, on one host) freeze with it: the master loses the robot and ends the run; continued, the launcher writes that result |

use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::Duration;

use nix::sys::signal::{Signal, kill};
use nix::unistd::Pid;
use serde_json::Value;

use manyhands_tests::{
    ChildGuard, assert_clean, bin, fleet, fleet_lock, free_port, read_json, run_id, wait_for,
};

/// A paced task 1 fleet run, restarts allowed once.
struct Run {
    child: ChildGuard,
    run: String,
    out: PathBuf,
    _dir: tempfile::TempDir,
}

fn start(name: &str) -> Run {
    let dir = tempfile::tempdir().expect("temp dir");
    let out = dir.path().join("run");
    let run = run_id(name);
    let child = ChildGuard::spawn(
        Command::new(bin("fleet"))
            .args(["run", "task1", "--json", "--pace", "3", "--restarts", "1"])
            .args(["--timeout-s", "120", "--run-id", &run])
            .args(["--port", &free_port().to_string()])
            .arg("--out")
            .arg(&out)
            .stdin(Stdio::null())
            .stdout(Stdio::piped())
            .stderr(Stdio::null()),
    );
    running(Run {
        child,
        run,
        out,
        _dir: dir,
    })
}

/// `r` once the master has authorized the robot's first state.
fn running(r: Run) -> Run {
    wait_for(Duration::from_secs(60), "the run's first state", || {
        let o = fleet(
            &["status", "--json", "--run", r.out.to_str()?],
            Duration::from_secs(20),
        );
        let v: Value = serde_json::from_str(&o.stdout).ok()?;
        (v["master"]["decision_seq"].as_u64()? >= 2).then_some(())
    });
    r
}

impl Run {
    fn pid(&self, process: &str) -> i32 {
        let s = read_json(&self.out.join("fleet.json"));
        s["processes"]
            .as_array()
            .and_then(|ps| ps.iter().find(|p| p["name"] == process))
            .and_then(|p| p["pid"].as_i64())
            .unwrap_or_else(|| panic!("no pid for {process}: {s:#}")) as i32
    }

    fn signal(&self, process: &str, sig: Signal) {
        let pid = match process {
            "fleet" => self.child.0.as_ref().expect("child").id() as i32,
            p => self.pid(p),
        };
        kill(Pid::from_raw(pid), sig).expect("signal");
    }

    /// Waits for the launcher's end: its exit code and the result.
    fn end(mut self) -> (Option<i32>, Value) {
        let status = self.child.wait_timeout(Duration::from_secs(150));
        let result = read_json(&self.out.join("result.json"));
        assert_clean(&self.run);
        assert!(
            !self.out.join("fleet.sock").exists(),
            "the control socket is removed"
        );
        (status.code(), result)
    }
}

fn reason(r: &Value) -> &str {
    r["closed_reason"].as_str().unwrap_or("")
}

fn world_ends_the_run(sig: Signal, says: &str) {
    let _guard = fleet_lock();
    let r = start(&format!("w{}", sig as i32));
    r.signal("world", sig);
    let (code, result) = r.end();
    assert_eq!(code, Some(1), "the run failed: {result:#}");
    assert_eq!(result["ended"]["by"], "world", "{result:#}");
    assert!(reason(&result).contains(says), "{}", reason(&result));
    assert_eq!(result["program_completed"], false);
}

#[test]
fn a_world_sent_sigterm_ends_the_run_as_its_death() {
    world_ends_the_run(Signal::SIGTERM, "asked to stop by SIGTERM");
}

#[test]
fn a_world_sent_sigint_ends_the_run_as_its_death() {
    world_ends_the_run(Signal::SIGINT, "asked to stop by SIGINT");
}

#[test]
fn a_world_sent_sigkill_ends_the_run_as_its_death() {
    world_ends_the_run(Signal::SIGKILL, "killed by signal 9 (SIGKILL)");
}

#[test]
fn a_world_frozen_from_outside_ends_the_run_after_the_heartbeat_deadline() {
    world_ends_the_run(Signal::SIGSTOP, "stopped (SIGSTOP) from outside the run");
}

fn master_stops_the_run(sig: Signal) {
    let _guard = fleet_lock();
    let r = start(&format!("m{}", sig as i32));
    r.signal("master", sig);
    let (code, result) = r.end();
    assert_eq!(code, Some(1), "{result:#}");
    assert_eq!(
        reason(&result),
        format!("stopped by the operator ({})", sig.as_str())
    );
    assert_eq!(
        result["ended"],
        serde_json::json!({"by": "master", "exit": 4})
    );
    assert_eq!(result["journal"]["closed"][0], false);
}

#[test]
fn a_master_sent_sigterm_stops_the_run_as_an_operator_stop() {
    master_stops_the_run(Signal::SIGTERM);
}

#[test]
fn a_master_sent_sigint_stops_the_run_as_an_operator_stop() {
    master_stops_the_run(Signal::SIGINT);
}

/// The process comes back by its restart policy and the run completes.
fn restarted_and_completed(process: &str, sig: Signal, fault_says: &str) {
    let _guard = fleet_lock();
    let r = start(&format!("r{}{}", &process[..1], sig as i32));
    r.signal(process, sig);
    let (code, result) = r.end();
    assert_eq!(code, Some(0), "the run completed: {result:#}");
    assert_eq!(result["success"], true, "{result:#}");
    let restarted = result["supervisor"]
        .as_array()
        .into_iter()
        .flatten()
        .any(|e| e["event"] == "restarted" && e["detail"]["process"] == process);
    assert!(
        restarted,
        "{process} was restarted: {:#}",
        result["supervisor"]
    );
    let said = serde_json::to_string(&result["supervisor"]).expect("json")
        + &serde_json::to_string(&result["faults"]).expect("json");
    assert!(
        said.contains(fault_says),
        "the end is told truly ({fault_says}): {said}"
    );
}

#[test]
fn a_master_sent_sigkill_is_restarted_and_the_run_completes() {
    restarted_and_completed("master", Signal::SIGKILL, "killed by signal 9");
}

#[test]
fn a_master_frozen_from_outside_is_killed_restarted_and_the_run_completes() {
    restarted_and_completed("master", Signal::SIGSTOP, "stopped (SIGSTOP) from outside");
}

#[test]
fn an_agent_sent_sigterm_exits_non_zero_and_is_restarted() {
    restarted_and_completed(
        "agent-lift-1",
        Signal::SIGTERM,
        "exited with 143 (asked to stop by SIGTERM)",
    );
}

#[test]
fn an_agent_sent_sigint_exits_non_zero_and_is_restarted() {
    restarted_and_completed(
        "agent-lift-1",
        Signal::SIGINT,
        "exited with 130 (asked to stop by SIGINT)",
    );
}

#[test]
fn an_agent_sent_sigkill_is_restarted() {
    restarted_and_completed("agent-lift-1", Signal::SIGKILL, "killed by signal 9");
}

#[test]
fn an_agent_frozen_from_outside_is_killed_and_restarted() {
    restarted_and_completed(
        "agent-lift-1",
        Signal::SIGSTOP,
        "stopped (SIGSTOP) from outside",
    );
}

fn the_launcher_stops_as_the_operator(sig: Signal, code: i32) {
    let _guard = fleet_lock();
    let r = start(&format!("l{}", sig as i32));
    r.signal("fleet", sig);
    let (got, result) = r.end();
    assert_eq!(got, Some(code), "{result:#}");
    let says = format!("stopped by the operator ({})", sig.as_str());
    assert_eq!(reason(&result), says);
    assert_eq!(result["ended"]["by"], "operator");
    assert_eq!(result["ended"]["signal"], sig.as_str());
    // The master journalled the operator's stop, and the robot held.
    assert_eq!(result["journal"]["closed"][1], says.as_str());
    assert!(
        result["world"]["stopped"] == "every controller finished",
        "the world ended normally, its robots told to stop: {:#}",
        result["world"]
    );
}

#[test]
fn the_launcher_sent_sigterm_stops_the_fleet_as_the_operator() {
    the_launcher_stops_as_the_operator(Signal::SIGTERM, 143);
}

#[test]
fn the_launcher_sent_sigint_stops_the_fleet_as_the_operator() {
    the_launcher_stops_as_the_operator(Signal::SIGINT, 130);
}

#[test]
fn a_second_sigint_kills_at_once_and_says_what_it_left() {
    let _guard = fleet_lock();
    let mut r = start("l2int");
    r.signal("fleet", Signal::SIGINT);
    // A second ^C while the fleet stops. Two signals sent back to back may reach
    // the launcher as one (a pending signal is not queued twice), so it is sent
    // again until the launcher has ended: every one after the first hurries it.
    let deadline = std::time::Instant::now() + Duration::from_secs(60);
    while r.child.child().try_wait().expect("the launcher").is_none() {
        assert!(
            std::time::Instant::now() < deadline,
            "the launcher never ended"
        );
        r.signal("fleet", Signal::SIGINT);
        std::thread::sleep(Duration::from_millis(5));
    }
    let (got, result) = r.end();
    assert_eq!(got, Some(130), "{result:#}");
    assert_eq!(result["ended"]["by"], "operator");
    let hurried = result["supervisor"]
        .as_array()
        .expect("supervisor events")
        .iter()
        .any(|e| e["event"] == "hurried");
    assert!(
        hurried,
        "the second signal is recorded: {:#}",
        result["supervisor"]
    );
}

/// `fleet up` on a paced manifest of task 1 with its own port, as a process.
fn up(name: &str) -> Run {
    let dir = tempfile::tempdir().expect("temp dir");
    let out = dir.path().join("run");
    let run = run_id(name);
    let manifest = dir.path().join("task1.toml");
    let shipped = std::fs::read_to_string(
        Path::new(env!("CARGO_MANIFEST_DIR")).join("../deploy/manifests/task1-paced.toml"),
    )
    .expect("the shipped manifest");
    std::fs::write(
        &manifest,
        shipped.replace("[master]\n", &format!("[master]\nport = {}\n", free_port())),
    )
    .expect("manifest");
    let child = ChildGuard::spawn(
        Command::new(bin("fleet"))
            .args(["up", "--json", "--pace", "3", "--timeout-s", "120"])
            .arg(&manifest)
            .args(["--run-id", &run])
            .arg("--out")
            .arg(&out)
            .stdin(Stdio::null())
            .stdout(Stdio::piped())
            .stderr(Stdio::null()),
    );
    running(Run {
        child,
        run,
        out,
        _dir: dir,
    })
}

#[test]
fn fleet_up_sent_sigint_stops_the_fleet_as_the_operator() {
    let _guard = fleet_lock();
    let r = up("upint");
    r.signal("fleet", Signal::SIGINT);
    let (got, result) = r.end();
    assert_eq!(got, Some(130), "{result:#}");
    assert_eq!(reason(&result), "stopped by the operator (SIGINT)");
    assert_eq!(result["ended"]["by"], "operator");
    assert_eq!(
        result["journal"]["closed"][1],
        "stopped by the operator (SIGINT)"
    );
}

#[test]
fn a_frozen_launcher_continued_writes_the_end_the_master_gave_meanwhile() {
    let _guard = fleet_lock();
    let r = start("lstop");
    r.signal("fleet", Signal::SIGSTOP);
    // On one host each agent reaches the master through a link the launcher
    // forwards: frozen with it, the robot goes silent and the master, which goes
    // on, loses it and ends the run.
    wait_for(
        Duration::from_secs(60),
        "the master to close the run",
        || closed(&r.out.join("journal.mhj")).then_some(()),
    );
    r.signal("fleet", Signal::SIGCONT);
    let (code, result) = r.end();
    assert_eq!(code, Some(1), "{result:#}");
    assert_eq!(result["ended"]["by"], "master");
    assert!(
        reason(&result).contains("lift-1 was lost"),
        "{}",
        reason(&result)
    );
    assert!(
        result["faults"].as_array().is_some_and(|f| f
            .iter()
            .any(|x| x.as_str().is_some_and(|t| t.contains("no heartbeat")))),
        "{:#}",
        result["faults"]
    );
}

fn closed(journal: &Path) -> bool {
    manyhands_shared::journal::read(journal).is_ok_and(|c| {
        c.entries
            .iter()
            .any(|e| matches!(e.event, manyhands_shared::journal::Event::Closed { .. }))
    })
}
