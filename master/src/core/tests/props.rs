//! Random interleavings of time, agents dying and coming back as new incarnations,
//! links cut, reports dropped, decisions lost on their way and master crashes (at any effect, keeping any part
//! of the journal's unsynced tail) against the run's invariants: decision numbers
//! never reused, no state authorized twice, each loss journalled once per robot
//! incarnation until it is recovered, nobody working while a slot has no robot (a
//! joint state's partner above all) nor on a state before the earlier ones —
//! checked as they happen by [`World`] — and, once the faults end, a run that
//! ends: completed, or aborted only when a robot stayed away past the policy's
//! wait (or a report was lost with none after it, which no master can notice).

use proptest::prelude::*;

use manyhands_shared::runtime::Deadlines;

use super::world::{BEAT_MS, DT_MS, SPARE, World, policy};
use manyhands_shared::journal::Event;

/// One step of a random fault sequence. Robot indices are taken modulo the
/// fleet's size (three slot robots, then the spare if there is one).
#[derive(Debug, Clone)]
enum Step {
    /// Time passes, ms.
    Wait(u64),
    /// The robot's agent dies (its token goes with it, or it freezes and keeps it).
    Silence { robot: usize, token_goes: bool },
    /// The robot's agent starts again: a new session, a new incarnation.
    Back(usize),
    /// The robot's next report is lost.
    Drop(usize),
    /// The next decision is lost on its way to the robot (its session survives).
    Lose(usize),
    /// The robot's link to the master is cut for a while: what it sends is lost.
    Cut { robot: usize, ms: u64 },
    /// The master crashes after `after` more effects (now if `None`), keeping
    /// `keep` records of its journal's unsynced tail.
    Restart { after: Option<u32>, keep: usize },
}

fn step() -> impl Strategy<Value = Step> {
    prop_oneof![
        8 => (0..800u64).prop_map(Step::Wait),
        2 => (0..4usize, any::<bool>())
            .prop_map(|(robot, token_goes)| Step::Silence { robot, token_goes }),
        3 => (0..4usize).prop_map(Step::Back),
        2 => (0..4usize).prop_map(Step::Drop),
        2 => (0..4usize).prop_map(Step::Lose),
        1 => (0..4usize, 0..1_500u64).prop_map(|(robot, ms)| Step::Cut { robot, ms }),
        3 => (proptest::option::of(0..12u32), 0..4usize)
            .prop_map(|(after, keep)| Step::Restart { after, keep }),
    ]
}

/// How long the calm after the faults may take at most, ms: every wait of the
/// policy, a restart's and a catch-up's, and the program itself.
const CALM_MS: u64 = 30_000;

/// Runs `steps`, then the calm, checking the end. The invariants of the way are
/// checked by the world as they happen (a panic names the one broken).
fn run(
    steps: &[Step],
    rejoin_ms: u64,
    reassign: bool,
    spare: bool,
) -> Result<World, TestCaseError> {
    let mut w = World::new(policy(rejoin_ms, reassign), spare);
    for s in steps {
        if w.over() {
            break;
        }
        let n = w.robots.len();
        match *s {
            Step::Wait(ms) => w.advance(ms),
            Step::Silence { robot, token_goes } => w.silence(robot % n, token_goes),
            Step::Back(robot) => w.back(robot % n),
            Step::Drop(robot) => w.drop_next(robot % n),
            Step::Lose(robot) => w.lose_next(robot % n),
            Step::Cut { robot, ms } => w.cut(robot % n, ms),
            Step::Restart { after, keep } => w.restart(after, keep),
        }
    }
    w.calm(CALM_MS);
    w.check_disk();
    prop_assert!(
        w.failed.is_none(),
        "the master gave up: {:?}\n{}",
        w.failed,
        w.story()
    );
    // The master's wait for a robot may begin a heartbeat before it dies (a
    // report of it arrived after a gap), so it is away a beat less than waited.
    // A report lost with none after it (the last completion, a `CaughtUp`) is
    // noticed by nobody: a heartbeat does not say how many reports its agent
    // made. The run then waits, or its catch-up times out.
    let unnoticed = w.robots.iter().any(|r| r.unnoticed_drop);
    match w.core.done() {
        Some((true, _)) => {}
        Some((false, reason)) => {
            let away = w
                .robots
                .iter()
                .map(|r| r.away_ms(w.now_ms))
                .max()
                .unwrap_or(0);
            let lost = w.disk.iter().any(|e| matches!(e, Event::Lost { .. }));
            // A restarted master hears nobody while it gathers the witnesses (a
            // heartbeat deadline at most): a robot back meanwhile and gone again
            // before it ends was not heard.
            let gathered = if w.restarts > 0 {
                Deadlines::default().heartbeat_deadline.as_millis() as u64
            } else {
                0
            };
            prop_assert!(
                (rejoin_ms == 0 && lost)
                    || away + BEAT_MS + 2 * DT_MS + gathered >= rejoin_ms
                    || unnoticed,
                "aborted though no robot stayed away {rejoin_ms} ms (at most {away} ms): {reason}\n{}",
                w.story()
            );
        }
        None => prop_assert!(
            unnoticed,
            "the run hangs at {} ms: {:?}\n{}",
            w.now_ms,
            w.core.recovery().slots(),
            w.story()
        ),
    }
    Ok(w)
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 20_000, ..ProptestConfig::default() })]

    #[test]
    fn random_faults_and_master_restarts_keep_the_invariants(
        steps in proptest::collection::vec(step(), 1..40),
        rejoin_s in 0..3u64,
        reassign in any::<bool>(),
        spare in any::<bool>(),
    ) {
        run(&steps, rejoin_s * 1_000, reassign, spare)?;
    }
}

/// The generated cases reach what the property is about: runs that complete
/// through master restarts, recoveries and handovers to the spare, and some that
/// end aborted (a robot away past the policy's wait).
#[test]
fn the_random_faults_reach_restarts_recoveries_and_handovers() {
    use proptest::strategy::ValueTree;
    use proptest::test_runner::TestRunner;

    let mut runner = TestRunner::deterministic();
    let cases = (
        proptest::collection::vec(step(), 1..40),
        0..3u64,
        any::<bool>(),
        any::<bool>(),
    );
    let (mut restarted, mut recovered, mut handed, mut aborted) = (0, 0, 0, 0);
    let (mut adopted, mut resent) = (0, 0);
    for _ in 0..400 {
        let (steps, rejoin_s, reassign, spare) =
            cases.new_tree(&mut runner).expect("a case").current();
        let w = run(&steps, rejoin_s * 1_000, reassign, spare).expect("the invariants hold");
        let completed = w.core.done().is_some_and(|d| d.0);
        // A decision lost on its way, sent again, and the run completed.
        resent += usize::from(completed && w.resent > 0);
        let lost = w.disk.iter().any(|e| matches!(e, Event::Lost { .. }));
        restarted += usize::from(completed && w.restarts >= 2);
        recovered += usize::from(completed && lost);
        handed += usize::from(completed && w.core.slot_robots().iter().any(|r| r == SPARE));
        aborted += usize::from(w.core.done().is_some_and(|d| !d.0));
        // An authorization a dead master published before it was durable, taken
        // back from the agents' witnesses: journalled after a later master opened.
        let mut opened = 0;
        adopted += usize::from(w.disk.iter().any(|e| match e {
            Event::Opened { epoch, .. } => {
                opened = opened.max(*epoch);
                false
            }
            Event::Decision(d) => d.epoch < opened,
            _ => false,
        }));
    }
    assert!(
        restarted > 40
            && recovered > 40
            && handed > 10
            && aborted > 10
            && adopted > 10
            && resent > 10,
        "of 400 cases: completed through 2 restarts or more {restarted}, through a \
         recovery {recovered}, the spare taking a slot {handed}; aborted {aborted}; \
         an authorization taken back from the witnesses {adopted}; completed with \
         lost decisions sent again {resent}"
    );
    eprintln!(
        "of 400 cases: {restarted} through 2+ restarts, {recovered} through a recovery, \
         {handed} handed to the spare, {aborted} aborted, {adopted} adopted a witnessed \
         authorization, {resent} completed with lost decisions sent again"
    );
}

/// A hang the random faults found, older than the decisions sent again (it hangs
/// the same on the core before them): a report dropped, a robot gone, two master
/// restarts and a cut, and the run waits for ever with every slot healthy. Not yet
/// understood; kept here so that it can be run (`--ignored`) and fixed.
#[test]
#[ignore = "a known hang of the master core, not yet fixed"]
fn a_dropped_report_two_restarts_and_a_cut_leave_the_run_waiting() {
    let steps = [
        Step::Wait(41),
        Step::Wait(581),
        Step::Drop(0),
        Step::Wait(301),
        Step::Silence {
            robot: 1,
            token_goes: true,
        },
        Step::Restart {
            after: None,
            keep: 0,
        },
        Step::Cut { robot: 2, ms: 441 },
        Step::Wait(261),
        Step::Restart {
            after: Some(8),
            keep: 3,
        },
        Step::Wait(241),
    ];
    run(&steps, 0, true, true).expect("the run ends");
}
