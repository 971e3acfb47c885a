//! Single faults injected into running fleets of every paper task, through the
//! same manifests and supervisor users run (`fleet up`): an agent killed in its
//! cooperative state under each policy (restart, reassign to a spare, abort), the
//! master killed, an agent frozen (SIGSTOP) so only deadlines catch it, an agent cut
//! off the bus. Each run is checked from its result, journal and world recording
//! (`manyhands_tests::faults`): the fault was detected, the other robots held still
//! without dropping the object, no journal record was lost or duplicated, and the
//! run ended as the policy says. Faults that come together are in
//! `faults_together.rs`.

use serde_json::Value;

use manyhands_tests::faults::{Case, kill_in, run_case, succeeded, target};

fn restarted(task: &str) {
    let r = run_case(&Case {
        task,
        name: "restart",
        on_loss: "recover",
        agent_restart: true,
        master_restart: false,
        spares: false,
        fault: kill_in(task),
        victim: None,
        pace: None,
    });
    succeeded(&r);
    assert!(
        r["supervisor"]
            .as_array()
            .expect("events")
            .iter()
            .any(|e| e["event"] == "restarted"),
        "the agent was restarted"
    );
    assert!(
        r["holds"]
            .as_array()
            .expect("holds")
            .iter()
            .any(|h| h["resync"].is_string()),
        "the master resynchronised it"
    );
}

/// The robot a reassignment test loses, and its first state (before it has
/// anything in its jaws): task 2 loses its support; the other tasks lose their
/// usual victim.
fn reassign_victim(task: &str) -> (&'static str, &'static str) {
    match task {
        "task2" => ("parallel-1", "support approach"),
        "task4" => ("lift-2", "searching vertical"),
        _ => (target(task).0, "approach"),
    }
}

fn reassigned(task: &str) {
    let (victim, state) = reassign_victim(task);
    let fault = format!(
        // At once: in lockstep the approach lasts only tens of milliseconds of wall
        // time, and a robot lost in its grasp is not replaced (its jaws may hold).
        "target = \"{victim}\"\nsignal = \"KILL\"\nin_state = \"{state}\"\nafter_s = 0.0"
    );
    let r = run_case(&Case {
        task,
        name: "reassign",
        on_loss: "reassign",
        agent_restart: false,
        master_restart: false,
        spares: true,
        fault,
        victim: Some(victim),
        pace: None,
    });
    let (spare, _) = target(task).3[0];
    let handed = r["handovers"].as_array().expect("handovers");
    assert!(
        handed
            .iter()
            .any(|h| h["from"] == victim && h["to"] == spare),
        "the spare took over: {handed:?} ({} / {:?})",
        r["closed_reason"],
        r["faults"]
    );
    succeeded(&r);
    // Lost before it touched anything, the victim's work is done whole by the
    // spare: the world's predicate holds, not only the program's end.
    assert_eq!(
        r["success"], true,
        "the task succeeded with the spare: {:#}",
        r["world"]["predicate"]
    );
}

fn gripping_not_reassigned(task: &str) {
    let r = run_case(&Case {
        task,
        name: "grip",
        on_loss: "reassign",
        agent_restart: false,
        master_restart: false,
        spares: true,
        fault: kill_in(task),
        victim: None,
        pace: None,
    });
    assert_eq!(r["program_completed"], false);
    let why = r["closed_reason"].as_str().expect("reason");
    assert!(
        why.contains("a grip no other robot can take over"),
        "the result says why the spare was not used: {why}"
    );
}

fn aborted(task: &str) {
    let r = run_case(&Case {
        task,
        name: "abort",
        on_loss: "abort",
        agent_restart: false,
        master_restart: false,
        spares: false,
        fault: kill_in(task),
        victim: None,
        pace: None,
    });
    assert_eq!(r["program_completed"], false);
    let why = r["closed_reason"].as_str().expect("reason");
    assert!(
        why.contains("aborted") && why.contains(target(task).0),
        "the result says why: {why}"
    );
}

fn master_killed(task: &str) {
    let (victim, state, _, _) = target(task);
    let fault = format!(
        "target = \"master\"\nsignal = \"KILL\"\nin_state = \"{victim}/{state}\"\nafter_s = 0.05"
    );
    let r = run_case(&Case {
        task,
        name: "master",
        on_loss: "recover",
        agent_restart: false,
        master_restart: true,
        spares: false,
        fault,
        victim: None,
        pace: None,
    });
    succeeded(&r);
    assert_eq!(
        r["journal"]["masters"], 2,
        "a second master resumed from the journal"
    );
}

fn frozen(task: &str) {
    let (victim, state, _, _) = target(task);
    let fault = format!(
        "target = \"{victim}\"\nsignal = \"STOP\"\nin_state = \"{state}\"\nafter_s = 0.05\nresume_after_s = 2.5"
    );
    let r = run_case(&Case {
        task,
        name: "stop",
        on_loss: "recover",
        agent_restart: false,
        master_restart: false,
        spares: false,
        fault,
        victim: None,
        pace: None,
    });
    let faults: Vec<&str> = r["faults"]
        .as_array()
        .expect("faults")
        .iter()
        .filter_map(Value::as_str)
        .collect();
    assert!(
        // Whichever detector fires first: the heartbeat deadline, or the frozen
        // session's lease ending its liveliness token (on a busy machine the
        // master's own stall may let the lease go first).
        faults
            .iter()
            .any(|f| f.contains("no heartbeat") || f.contains("liveliness token went away")),
        "a deadline caught the frozen agent: {faults:?}"
    );
    succeeded(&r);
}

fn partitioned(task: &str) {
    let (victim, state, _, _) = target(task);
    let fault =
        format!("target = \"{victim}\"\npartition_s = 2.5\nin_state = \"{state}\"\nafter_s = 0.05");
    let r = run_case(&Case {
        task,
        name: "cut",
        on_loss: "recover",
        agent_restart: false,
        master_restart: false,
        spares: false,
        fault,
        victim: None,
        pace: None,
    });
    let faults: Vec<&str> = r["faults"]
        .as_array()
        .expect("faults")
        .iter()
        .filter_map(Value::as_str)
        .collect();
    assert!(
        faults
            .iter()
            .any(|f| f.starts_with(&format!("{victim} lost"))),
        "the cut was noticed: {faults:?}"
    );
    succeeded(&r);
}

macro_rules! task_faults {
    ($m:ident, $task:literal) => {
        mod $m {
            #[test]
            fn killed_agent_restarts_and_resumes() {
                super::restarted($task);
            }
            #[test]
            fn killed_gripping_agent_is_not_replaced() {
                super::gripping_not_reassigned($task);
            }
            #[test]
            fn killed_agent_without_recovery_aborts_cleanly() {
                super::aborted($task);
            }
            #[test]
            fn killed_master_resumes_from_its_journal() {
                super::master_killed($task);
            }
            #[test]
            fn frozen_agent_is_caught_by_deadlines() {
                super::frozen($task);
            }
            #[test]
            fn partitioned_agent_rejoins() {
                super::partitioned($task);
            }
        }
    };
}

task_faults!(task1, "task1");

/// A lost robot's work goes to a spare of its task's spare scene, which reaches the
/// lost robot's grasp from where it stands: task 1's spare on the far side of the
/// briefcase, task 2's spare support on the far side of the scale (the flipped
/// scale comes to rest leaning on it), tasks 3 and 4's spares coming at the far rim
/// and the hinge tab obliquely, past the lost robot (see the README's
/// "Reassignment").
#[test]
fn task1_killed_agent_work_goes_to_a_spare() {
    reassigned("task1");
}

#[test]
fn task2_killed_support_work_goes_to_a_spare() {
    reassigned("task2");
}

#[test]
fn task3_killed_agent_work_goes_to_a_spare() {
    reassigned("task3");
}

#[test]
fn task4_killed_agent_work_goes_to_a_spare() {
    reassigned("task4");
}
task_faults!(task2, "task2");
task_faults!(task3, "task3");
task_faults!(task4, "task4");

/// The master publishes an authorization before it is durable: killed in
/// between, it leaves it only with the agents that heard it. Its successor takes
/// it back from their witnesses before it decides anything — it neither
/// authorizes the state again (the journal holds each state's authorization
/// once, the adopted one journalled by the second master) nor loses it (the run
/// completes and the world's predicate holds).
fn killed_between_publishing_and_journalling(task: &str, n: u32) {
    let (r, journal) = manyhands_tests::faults::master_killed_before_durable(task, n);
    succeeded(&r);
    assert_eq!(
        r["success"], true,
        "the task succeeded: {:#}",
        r["world"]["predicate"]
    );
    assert_eq!(r["journal"]["masters"], 2, "a second master resumed");
    // The adopted authorization: a decision of the first master journalled after
    // the second opened the journal.
    let mut opened = 0;
    let adopted: Vec<u64> = journal
        .entries
        .iter()
        .filter_map(|e| match &e.event {
            manyhands_shared::journal::Event::Opened { epoch, .. } => {
                opened = opened.max(*epoch);
                None
            }
            manyhands_shared::journal::Event::Decision(d) if d.epoch < opened => Some(d.seq),
            _ => None,
        })
        .collect();
    assert_eq!(
        adopted.len(),
        1,
        "the authorization the first master published last was taken back once from the witnesses: {adopted:?}"
    );
}

#[test]
fn task3_master_killed_between_publishing_and_journalling_an_authorization() {
    killed_between_publishing_and_journalling("task3", 3);
}

#[test]
fn task4_master_killed_between_publishing_and_journalling_an_authorization() {
    killed_between_publishing_and_journalling("task4", 2);
}

/// An authorization lost on its way to every agent, their sessions alive (the
/// master's `MANYHANDS_FAULT_MASTER_LOSE_AUTHORIZATION` fault): the agents'
/// heartbeats show it lacking, the master sends it again, and the run completes
/// with no state authorized twice, no master restarted and nobody lost.
fn lost_on_its_way(task: &str, n: u32) {
    let (r, journal, log) = manyhands_tests::faults::authorization_lost_on_its_way(task, n);
    succeeded(&r);
    assert_eq!(
        r["success"], true,
        "the task succeeded: {:#}",
        r["world"]["predicate"]
    );
    assert_eq!(r["journal"]["masters"], 1, "one master throughout");
    assert!(
        log.contains("sending them again"),
        "the master sent the lost authorization again: {}",
        manyhands_tests::faults::log_tail(&log)
    );
    let lost = journal
        .entries
        .iter()
        .filter(|e| matches!(e.event, manyhands_shared::journal::Event::Lost { .. }))
        .count();
    assert_eq!(lost, 0, "nobody was declared lost");
}

#[test]
fn task1_an_authorization_lost_on_its_way_is_sent_again() {
    lost_on_its_way("task1", 2);
}

#[test]
fn task3_an_authorization_of_a_joint_state_lost_on_its_way_is_sent_again() {
    lost_on_its_way("task3", 3);
}
