//! Restarts and faults at chosen moments, each the case the property test found
//! (or the moment the issue names): a restart at every point of a joint start and
//! of a recovery, a journal torn after a completion or a stop, a robot back while
//! its partner is missing, a spare lost in its catch-up, many restarts in a row.
//! The world checks every invariant as it goes; each test says what it is about.

use std::sync::Arc;

use manyhands_shared::journal::Event;
use manyhands_shared::protocol::{Decision, DecisionKind, Heartbeat, Report, ReportKind};

use super::world::{Crash, SPARE, World, policy};
use crate::core::{Core, Effect, SEQ_GAP_ON_RESUME};
use crate::recovery::SlotRecovery;

/// A master resumed from the first `n` records of `w`'s journal.
fn resumed(w: &World, n: usize) -> Core {
    Core::resume(
        w.settings.clone(),
        Arc::clone(&w.program),
        w.hash,
        &w.entries(n),
        w.now(),
    )
    .expect("resumes")
}

/// The position of the first journal record `f` is true of.
fn record(w: &World, f: impl Fn(&Event) -> bool) -> usize {
    w.disk.iter().position(f).expect("the record")
}

/// The run ends once the faults do, every robot's program complete.
fn completes(w: &mut World) {
    w.calm(30_000);
    assert_eq!(
        w.core.done().map(|d| d.0),
        Some(true),
        "the run completes: {:?}\n{}",
        w.core.done(),
        w.story()
    );
    w.check_disk();
}

fn resyncs_of<'a>(w: &'a World, robot: &'a str) -> impl Iterator<Item = &'a Decision> + 'a {
    w.published
        .iter()
        .filter(move |d| matches!(&d.kind, DecisionKind::Resync { robot: r, .. } if r == robot))
}

fn is_admit(e: &Effect) -> bool {
    matches!(e, Effect::Publish(d) if matches!(d.kind, DecisionKind::Admit { .. }))
}

// --- restarts in a joint start and in a recovery ---------------------------------

#[test]
fn a_restart_anywhere_in_a_joint_start_authorizes_it_once_and_the_run_ends() {
    // At 320 ms t-0, t-1 and t-2 complete state 0 in one batch: t-0's completion
    // is acked, t-1's fires the joint start of state 1 (both authorized in one
    // decision), t-2's authorizes its state 1. The master dies at every effect of
    // it, the journal keeping any part of its unsynced tail.
    for after in 0..18 {
        for keep in 0..6 {
            let mut w = World::new(policy(5_000, false), false);
            w.advance(300);
            w.restart(Some(after), keep);
            w.advance(100);
            assert_eq!(w.restarts, 1, "crashed after {after} effects");
            completes(&mut w);
            for (i, r) in w.robots.iter().enumerate() {
                assert!(
                    r.performed.contains(&(i as u16, 1)),
                    "after {after}, keep {keep}: {} did its part of the joint state",
                    r.id
                );
            }
        }
    }
}

#[test]
fn a_restart_anywhere_in_a_recovery_resumes_it_and_records_the_loss_once() {
    // t-1 dies in the joint state (its token goes); the master dies at every
    // effect of the loss, or later while it waits, and t-1 comes back after.
    for (after, wait_ms) in (0..8)
        .map(|n| (Some(n), 0))
        .chain([(None, 300), (None, 1_000)])
    {
        for keep in [0, 1, 3, 8] {
            let mut w = World::new(policy(5_000, false), false);
            w.advance(400);
            if after.is_some() {
                w.restart(after, keep);
            }
            w.silence(1, true);
            w.advance(wait_ms);
            if after.is_none() {
                w.restart(None, keep);
            }
            w.advance(200);
            assert!(
                w.core.recovery().slots()[1].without_robot(),
                "slot 1 waits for its robot: {:?}",
                w.core.recovery().slots()
            );
            w.back(1);
            completes(&mut w);
        }
    }
}

#[test]
fn a_restart_during_a_spares_catch_up_has_it_replay_its_catch_up() {
    for wait_ms in [0, 100, 300, 500] {
        let mut w = World::new(policy(0, true), true);
        w.advance(700);
        // t-0 is in its state 2: the spare replays states 0 and 1 first.
        w.silence(0, true);
        w.advance(wait_ms);
        w.restart(None, 0);
        completes(&mut w);
        let spare = w.robots.iter().find(|r| r.id == SPARE).expect("the spare");
        assert!(spare.performed.contains(&(0, 0)) && spare.performed.contains(&(0, 1)));
        assert_eq!(w.core.slot_robots()[0], SPARE);
    }
}

// --- what the property test found ----------------------------------------------------

#[test]
fn a_robot_back_while_its_partner_is_missing_holds_until_the_fleet_resumes() {
    let mut w = World::new(policy(10_000, false), false);
    w.advance(400);
    assert_eq!(
        w.core.coordinator().active(0),
        Some(1),
        "the joint state runs"
    );
    // Both robots of the joint lift die; t-0 comes back first. Its new agent never
    // heard the fleet's hold: the master says it again before its resync.
    w.silence(0, true);
    w.silence(1, true);
    w.advance(100);
    w.back(0);
    w.advance(300);
    assert!(matches!(
        w.core.recovery().slots()[1],
        SlotRecovery::AwaitRejoin { .. }
    ));
    let at = w
        .published
        .iter()
        .rposition(|d| matches!(&d.kind, DecisionKind::Resync { robot, .. } if robot == "t-0"))
        .expect("t-0 resynced");
    assert!(matches!(
        w.published[at - 1].kind,
        DecisionKind::Hold { .. }
    ));
    let t0 = w.robots[0].proc.as_ref().expect("t-0 runs");
    assert!(t0.holding(), "t-0 holds while its partner is missing");
    w.back(1);
    completes(&mut w);
}

#[test]
fn decision_numbers_stay_within_what_agents_take_over_many_restarts() {
    let mut w = World::new(policy(10_000, false), false);
    w.advance(200);
    for _ in 0..8 {
        w.restart(None, 0);
        w.advance(150);
    }
    completes(&mut w);
    // Each restart jumps a gap past the last decision (two when the master
    // before it decided nothing durable), never one per master before it.
    for pair in w.published.windows(2) {
        if pair[1].epoch != pair[0].epoch {
            assert!(
                pair[1].seq - pair[0].seq <= 2 * SEQ_GAP_ON_RESUME,
                "{pair:?}"
            );
        }
    }
}

#[test]
fn a_joined_retry_answered_before_a_restart_uses_up_its_number() {
    let mut w = World::new(policy(10_000, false), false);
    // The master dies just after it journalled t-0's admission, before it was
    // published: t-0 says `Joined` again, the next master admits it again.
    w.crash_at(Crash::After(|e| matches!(e, Effect::Sync)), 0);
    w.advance(700);
    assert_eq!(w.restarts, 1);
    w.restart(None, 0);
    completes(&mut w);
    assert!(
        w.published.len() < 100,
        "no endless loss and resync: {}",
        w.story()
    );
}

#[test]
fn a_report_sent_before_its_resync_arrived_loses_no_robot_twice() {
    let mut w = World::new(policy(10_000, false), false);
    w.advance(400);
    let (inc, seen) = {
        let r = w.core.registry().get("t-0").expect("t-0");
        (r.incarnation, r.report_seq)
    };
    let report = |seq, holding| Report {
        program: w.hash,
        robot: "t-0".into(),
        incarnation: inc,
        seq,
        tick: 0,
        time_ns: 0,
        kind: ReportKind::Holding {
            holding,
            reason: String::new(),
        },
    };
    let (key, at) = ("mh/f/report/t-0", w.now());
    // Its report `seen + 1` is lost: the next shows a gap, t-0 is lost; heard
    // again, it is resynced — and a report it made before the resync reached it
    // arrives after it, the gap still open.
    w.core.on_report(key, report(seen + 2, true), at);
    let hb = Heartbeat {
        program: w.hash,
        robot: "t-0".into(),
        incarnation: inc,
        decision_seq: 0,
        lacking: false,
        tick: 0,
        holding: true,
        refused: Default::default(),
        witness: None,
    };
    w.core.on_heartbeat("mh/f/heartbeat/t-0", hb, at);
    w.core.on_report(key, report(seen + 3, false), at);
    let effects = w.core.take_effects();
    let lost = effects
        .iter()
        .filter(|e| matches!(e, Effect::Journal(Event::Lost { .. })))
        .count();
    let resyncs = effects
        .iter()
        .filter(
            |e| matches!(e, Effect::Publish(d) if matches!(d.kind, DecisionKind::Resync { .. })),
        )
        .count();
    assert_eq!((lost, resyncs), (1, 1), "one loss: {effects:#?}");
}

#[test]
fn a_completion_whose_firing_a_crash_tore_off_is_fired_by_the_next_master() {
    let mut w = World::new(policy(10_000, false), false);
    w.advance(400);
    let done = record(
        &w,
        |e| matches!(e, Event::Report(r) if matches!(r.kind, ReportKind::StateCompleted { slot: 2, state: 0 })),
    );
    assert!(matches!(w.disk[done + 1], Event::Fired { .. }));
    let mut c = resumed(&w, done + 1);
    assert_eq!(c.coordinator().active(2), None, "t-2 finished state 0");
    assert_eq!(c.coordinator().current(2), Some(1));
    assert!(
        c.take_effects()
            .iter()
            .any(|e| matches!(e, Effect::Journal(Event::Fired { .. })))
    );
}

#[test]
fn a_run_whose_end_a_crash_tore_off_ends_with_the_next_master() {
    let mut w = World::new(policy(10_000, false), false);
    completes(&mut w);
    let stop = record(
        &w,
        |e| matches!(e, Event::Decision(d) if matches!(d.kind, DecisionKind::Stop { .. })),
    );
    // Torn before the stop (every completion fired) or after it (not closed).
    for n in [stop, stop + 1] {
        let mut c = resumed(&w, n);
        assert_eq!(c.done().map(|d| d.0), Some(true), "torn at {n}");
        let effects = c.take_effects();
        assert!(effects.iter().any(|e| matches!(
            e,
            Effect::Journal(Event::Closed {
                completed: true,
                ..
            })
        )));
        assert!(effects.iter().any(
            |e| matches!(e, Effect::Publish(d) if matches!(d.kind, DecisionKind::Stop { .. }))
        ));
    }
}

#[test]
fn an_aborted_run_whose_closing_was_torn_off_stays_aborted() {
    let mut w = World::new(policy(0, false), false);
    w.advance(400);
    w.silence(0, true);
    w.advance(100);
    let (completed, reason) = w
        .core
        .done()
        .map(|(c, r)| (c, r.to_string()))
        .expect("aborted");
    assert!(!completed);
    let stop = record(
        &w,
        |e| matches!(e, Event::Decision(d) if matches!(d.kind, DecisionKind::Stop { .. })),
    );
    let c = resumed(&w, stop + 1);
    assert_eq!(c.done(), Some((false, reason.as_str())));
}

#[test]
fn a_spare_lost_in_its_catch_up_replays_it_when_it_comes_back() {
    let mut w = World::new(policy(0, true), true);
    w.advance(700);
    w.silence(0, true);
    w.advance(100);
    let spare = w.robots.len() - 1;
    w.silence(spare, true);
    w.advance(100);
    w.back(spare);
    w.advance(100);
    let last = resyncs_of(&w, SPARE).last().expect("the spare resynced");
    assert!(
        matches!(&last.kind, DecisionKind::Resync { catch_up, .. } if *catch_up == [0, 1]),
        "{last:?}"
    );
    completes(&mut w);
}

#[test]
fn a_restarted_master_waits_for_a_spare_lost_in_its_catch_up() {
    let mut w = World::new(policy(0, true), true);
    w.advance(700);
    w.silence(0, true);
    w.advance(100);
    let spare = w.robots.len() - 1;
    w.silence(spare, false);
    w.advance(600);
    assert!(
        w.disk
            .iter()
            .any(|e| matches!(e, Event::Lost { robot, .. } if robot == SPARE))
    );
    w.restart(None, usize::MAX);
    assert!(
        matches!(
            w.core.recovery().slots()[0],
            SlotRecovery::AwaitRejoin { .. } | SlotRecovery::AwaitSpare { .. }
        ),
        "{:?}",
        w.core.recovery().slots()
    );
    // Its new agent is the same loss's end, not a loss of its own.
    w.back(spare);
    completes(&mut w);
}

#[test]
fn a_newer_incarnation_admitted_before_a_restart_is_taken_back() {
    let mut w = World::new(policy(2_000, false), false);
    w.advance(400);
    // t-0's agent restarts before its old one is seen to go: the old is lost, the
    // new admitted — and the master dies right after the admission went out.
    w.silence(0, false);
    w.back(0);
    w.crash_at(Crash::After(is_admit), 0);
    w.advance(100);
    assert_eq!(w.restarts, 1);
    w.advance(500);
    assert!(
        !w.core.recovery().recovering(),
        "t-0's new agent is heard: {:?}",
        w.core.recovery().slots()
    );
    completes(&mut w);
}

#[test]
fn a_late_caught_up_of_the_robot_a_slot_was_handed_from_says_nothing_of_the_spare() {
    let mut w = World::new(policy(0, true), true);
    w.advance(700);
    w.silence(0, true);
    w.advance(40);
    assert_eq!(w.core.slot_robots()[0], SPARE);
    // t-0's answer to a resync of before, accepted and journalled after the
    // handover: it says nothing of the spare's catch-up.
    let t0 = w.core.registry().get("t-0").expect("t-0");
    let late = manyhands_shared::protocol::Report {
        program: w.hash,
        robot: "t-0".into(),
        incarnation: t0.incarnation,
        seq: t0.report_seq + 1,
        tick: 0,
        time_ns: 0,
        kind: ReportKind::CaughtUp { slot: 0 },
    };
    w.disk.push(Event::Report(late));
    let c = resumed(&w, w.disk.len());
    assert!(
        matches!(&c.recovery().slots()[0], SlotRecovery::Unconfirmed { robot, plan, .. } if robot == SPARE && plan.catch_up == [0, 1]),
        "{:?}",
        c.recovery().slots()
    );
}

/// A witness the run's masters did not seal — a forged authorization, or a real
/// one altered — is refused, counted, and changes nothing; a sealed one the
/// journal holds already is taken as known. (Adoption itself: the property test
/// and `tests/tests/faults.rs`.)
#[test]
fn a_restarted_master_adopts_only_sealed_witnesses() {
    use manyhands_shared::protocol::{Authorization, Witness, seal};
    let mut w = World::new(policy(2_000, false), false);
    w.advance(400);
    w.restart(None, 0);
    let epoch = w.core.epoch();
    let inc = w.core.registry().get("t-0").expect("t-0").incarnation;
    let before = w.core.coordinator().fired().to_vec();
    let mut d = Decision {
        program: w.hash,
        epoch: epoch - 1,
        seq: w.core.seq() - SEQ_GAP_ON_RESUME + 1,
        in_reply_to: None,
        kind: DecisionKind::Authorize(vec![Authorization {
            robot: "t-0".into(),
            slot: 0,
            state: 3,
            delay_ms: 0,
        }]),
        seal: [0; 16],
    };
    let hb = |d: &Decision| Heartbeat {
        program: w.hash,
        robot: "t-0".into(),
        incarnation: inc,
        decision_seq: 0,
        lacking: false,
        tick: 0,
        holding: true,
        refused: Default::default(),
        witness: Some(Witness {
            epoch,
            decisions: vec![d.clone()],
        }),
    };
    let at = w.now();
    w.core.on_heartbeat("mh/f/heartbeat/t-0", hb(&d), at);
    assert_eq!(
        w.core.refused().unsealed,
        1,
        "the unsealed witness is counted"
    );
    assert_eq!(w.core.coordinator().fired(), before, "and changes nothing");
    // Sealed with the run's key, then altered: refused too.
    d.seal = seal(&w.settings.decision_key, &d);
    let mut altered = d.clone();
    altered.seq += 1;
    w.core.on_heartbeat("mh/f/heartbeat/t-0", hb(&altered), at);
    assert_eq!(w.core.refused().unsealed, 2);
    assert_eq!(w.core.coordinator().fired(), before);
    // A genuine one the journal holds: known, nothing to do.
    let held = w
        .published
        .iter()
        .rev()
        .find(|x| matches!(x.kind, DecisionKind::Authorize(_)) && x.epoch < epoch)
        .cloned()
        .expect("the first master authorized something");
    w.core.on_heartbeat("mh/f/heartbeat/t-0", hb(&held), at);
    assert_eq!(w.core.refused().unsealed, 2);
    assert_eq!(w.core.coordinator().fired(), before);
}

// --- decisions lost on their way -------------------------------------------------

#[test]
fn a_decision_lost_on_its_way_is_sent_again_and_the_run_ends() {
    // Every robot loses one decision at some moment of the run (a hold or an
    // authorization, whichever comes next), its session alive: each one's
    // heartbeats show it lacking, the master sends it again, the run completes.
    for at_ms in [150, 320, 700, 1_000] {
        for robot in 0..3 {
            let mut w = World::new(policy(5_000, false), false);
            w.advance(at_ms);
            w.lose_next(robot);
            completes(&mut w);
            assert!(
                w.resent > 0 || w.robots[robot].lose_next,
                "robot {robot} at {at_ms} ms: a decision was lost and sent again\n{}",
                w.story()
            );
        }
    }
}

// --- what a peer can make the master keep -----------------------------------------

#[test]
fn made_up_liveliness_tokens_of_a_robot_neither_reach_the_journal_nor_grow_its_table() {
    // A red-team pass declared 1,000 tokens with made-up sessions from one agent's
    // certificate: each added a `RobotUp` record. Only the joined session's token is
    // journalled now, and a robot keeps a bounded few others.
    let mut w = World::new(policy(5_000, false), false);
    w.advance(300);
    let ups = |w: &World| {
        w.disk
            .iter()
            .filter(|e| matches!(e, Event::RobotUp { .. }))
            .count()
    };
    let before = ups(&w);
    let now = w.now();
    for i in 0..1_000 {
        w.core
            .on_token("t-0", "lift", &format!("forged{i:04}"), true, now);
    }
    w.advance(50);
    assert_eq!(ups(&w), before, "no forged token reached the journal");
    let tokens = w.core.registry().get("t-0").expect("t-0").tokens.len();
    assert!(
        tokens <= crate::registry::MAX_UNJOINED_TOKENS + 1,
        "{tokens} tokens kept"
    );
    assert_eq!(
        w.core.refused().foreign_token,
        1_000 - crate::registry::MAX_UNJOINED_TOKENS as u64
    );
    completes(&mut w);
}
