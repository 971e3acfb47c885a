//! The control's inputs one by one, on made-up frames and a made-up clock: joining,
//! holding, decisions it must refuse, resynchronisation, catch-ups.

use std::sync::Arc;
use std::time::{Duration, Instant};

use manyhands_basic_nodes::payload::{SensorFrame, Stamp};
use manyhands_shared::program::{ProgramHash, encode_program, timed_program};
use manyhands_shared::protocol::{Authorization, Decision, DecisionKind, MasterBeat, ReportKind};
use manyhands_shared::runtime::Deadlines;

use super::*;

const TICK_NS: u64 = 10_000_000;

struct Rig {
    c: Control,
    hash: ProgramHash,
    t0: Instant,
    seq: u64,
    tick: u64,
}

fn rig(robot: &str) -> Rig {
    let p = timed_program("r", 2, 3, 100, false);
    let (_, hash) = encode_program(&p);
    let who = Identity {
        robot: robot.into(),
        robot_type: "lift".into(),
        session: "zid-a".into(),
        pid: 7,
    };
    Rig {
        c: Control::new(
            who,
            Arc::new(p),
            hash,
            Site::default(),
            Deadlines::default(),
        ),
        hash,
        t0: Instant::now(),
        seq: 0,
        tick: 0,
    }
}

impl Rig {
    fn at(&self, ms: u64) -> Instant {
        self.t0 + Duration::from_millis(ms)
    }
    /// The master's next decision, not yet delivered.
    fn next(&mut self, kind: DecisionKind) -> Decision {
        self.seq += 1;
        Decision {
            program: self.hash,
            epoch: 1,
            seq: self.seq,
            in_reply_to: None,
            kind,
            seal: [self.seq as u8; 16],
        }
    }
    /// A restarted master's first decision, a resume numbered past its gap, and
    /// its beat (its journal held the first master's decisions up to `held`).
    fn restarted_resume(&self, held: u64) -> (Decision, MasterBeat) {
        let d = Decision {
            program: self.hash,
            epoch: 2,
            seq: self.seq + (1 << 20),
            in_reply_to: None,
            kind: DecisionKind::Resume,
            seal: [0; 16],
        };
        let beat = MasterBeat {
            program: self.hash,
            epoch: 2,
            seq: d.seq,
            first_seq: d.seq,
            journal: vec![(1, held)],
        };
        (d, beat)
    }
    fn decide(&mut self, kind: DecisionKind, ms: u64) {
        let d = self.next(kind);
        self.c.on_decision(d, self.at(ms));
    }
    fn admit(&mut self, ms: u64) {
        self.c.on_master_alive(true, self.at(ms));
        let robot = self.c.robot().to_string();
        self.decide(
            DecisionKind::Admit {
                robot,
                session: "zid-a".into(),
                incarnation: (1 << 32) | 1,
            },
            ms,
        );
    }
    fn frame(&mut self) -> SensorFrame {
        self.tick += 1;
        SensorFrame {
            stamp: Stamp {
                tick: self.tick,
                time_ns: self.tick * TICK_NS,
            },
            ..SensorFrame::default()
        }
    }
    /// One tick at `ms`, with the master's beat just before it.
    fn tick(&mut self, ms: u64) -> Vec<ReportKind> {
        let b = MasterBeat {
            program: self.hash,
            epoch: 1,
            seq: self.seq,
            first_seq: 1,
            journal: Vec::new(),
        };
        self.c.on_beat(&b, self.at(ms));
        let f = self.frame();
        self.c.on_tick(&f, self.at(ms));
        self.reports()
    }
    fn reports(&mut self) -> Vec<ReportKind> {
        self.c.take_reports().into_iter().map(|r| r.kind).collect()
    }
    fn authorize(&mut self, state: u16, ms: u64) {
        let robot = self.c.robot().to_string();
        self.decide(
            DecisionKind::Authorize(vec![Authorization {
                robot,
                slot: 0,
                state,
                delay_ms: 0,
            }]),
            ms,
        );
    }
}

fn names(k: &[ReportKind]) -> Vec<&'static str> {
    k.iter()
        .map(|x| match x {
            ReportKind::Joined { .. } => "joined",
            ReportKind::StateStarted { .. } => "started",
            ReportKind::StepDone { .. } => "step",
            ReportKind::StateCompleted { .. } => "completed",
            ReportKind::CaughtUp { .. } => "caught up",
            ReportKind::Holding { holding: true, .. } => "holding",
            ReportKind::Holding { .. } => "moving",
            ReportKind::Fault { .. } => "fault",
        })
        .collect()
}

#[test]
fn an_agent_says_joined_until_admitted_by_its_own_session() {
    let mut r = rig("r-0");
    r.c.on_time(r.at(0));
    assert_eq!(names(&r.reports()), ["joined"]);
    r.c.on_time(r.at(100));
    assert!(r.reports().is_empty(), "not before the repeat period");
    r.c.on_time(r.at(500));
    assert_eq!(names(&r.reports()), ["joined"]);
    // An admission for another session is not this agent's.
    r.decide(
        DecisionKind::Admit {
            robot: "r-0".into(),
            session: "zid-other".into(),
            incarnation: 99,
        },
        600,
    );
    assert_eq!(r.c.incarnation(), 0);
    r.admit(700);
    assert_eq!(r.c.incarnation(), (1 << 32) | 1);
    r.c.on_time(r.at(5_000));
    assert!(r.reports().is_empty(), "admitted: no more Joined");
}

#[test]
fn an_agent_not_yet_admitted_ignores_authorizations_for_its_robot() {
    // A restarted agent hears the authorization its old incarnation was given: it
    // must not act on it (the master refuses its reports until it is admitted, and
    // takes it up with a resync then).
    let mut r = rig("r-0");
    r.authorize(0, 0);
    let mut before = Vec::new();
    for i in 0..5 {
        before.extend(r.tick(10 + i * 10));
    }
    assert!(
        !names(&before).contains(&"started"),
        "nothing started before the admission: {:?}",
        names(&before)
    );
    r.admit(60);
    r.authorize(0, 70);
    let mut after = Vec::new();
    for i in 0..20 {
        after.extend(r.tick(80 + i * 10));
    }
    assert_eq!(names(&after), ["started", "completed"]);
}

#[test]
fn a_state_runs_once_authorized_and_is_reported() {
    let mut r = rig("r-0");
    r.admit(0);
    assert_eq!(
        names(&r.tick(10)),
        Vec::<&str>::new(),
        "not ready: nothing to do"
    );
    r.authorize(0, 20);
    let mut all = Vec::new();
    for i in 0..20 {
        all.extend(r.tick(30 + i * 10));
    }
    // One step waiting 100 ms of robot time: started, then completed (the last
    // step's event completes the state).
    assert_eq!(names(&all), ["started", "completed"]);
}

#[test]
fn a_silent_master_holds_the_robot_before_it_would_declare_it_lost() {
    // The master declares a robot lost after 500 ms without a heartbeat; the
    // robot holds after 300 ms without a word from the master.
    for (silent_ms, holds) in [
        (0, false),
        (200, false),
        (299, false),
        (300, true),
        (500, true),
    ] {
        let mut r = rig("r-0");
        r.admit(0);
        r.authorize(0, 0);
        r.tick(0);
        let f = r.frame();
        r.c.on_tick(&f, r.at(silent_ms));
        assert_eq!(r.c.holding(r.at(silent_ms)), holds, "silent {silent_ms} ms");
    }
}

#[test]
fn a_decision_numbered_beyond_what_the_master_could_issue_is_refused() {
    let mut r = rig("r-0");
    r.admit(0);
    r.authorize(0, 0);
    let forged = Decision {
        program: r.hash,
        epoch: 1,
        seq: 1 << 40,
        in_reply_to: None,
        kind: DecisionKind::Stop {
            reason: "forged".into(),
            completed: true,
        },
        seal: [0; 16],
    };
    r.c.on_decision(forged, r.at(10));
    assert_eq!(r.c.refused().implausible, 1);
    assert!(r.c.ending().is_none(), "never adopted");
    // The master's real decisions are still taken.
    r.decide(DecisionKind::Hold { reason: "x".into() }, 20);
    assert!(r.c.holding(r.at(20)));
    assert_eq!(r.c.decision_seq(), r.seq);
    // So is a restarted master's, numbered past a gap (once its beat says
    // where its numbers begin).
    let (resumed, beat) = r.restarted_resume(r.seq);
    r.c.on_decision(resumed, r.at(30));
    assert!(r.c.holding(r.at(30)), "held until its beat");
    r.c.on_beat(&beat, r.at(30));
    assert!(!r.c.holding(r.at(30)));
}

#[test]
fn a_decision_after_a_gap_waits_for_the_missing_one_and_one_heard_again_is_no_refusal() {
    let mut r = rig("r-0");
    r.admit(0);
    r.authorize(0, 0);
    // A hold is lost on the way; the ack after it comes.
    let lost = r.next(DecisionKind::Hold { reason: "x".into() });
    let ack = r.next(DecisionKind::Ack);
    r.c.on_decision(ack.clone(), r.at(10));
    assert_eq!(r.c.decision_seq(), 2, "its heartbeat shows what it lacks");
    assert_eq!(r.c.decisions_held(), 1, "the ack waits for its turn");
    assert!(
        r.c.holding(r.at(10)),
        "it holds while it lacks a decision (the lost one may be a hold)"
    );
    // The master sends both again: they are taken in order.
    r.c.on_decision(lost, r.at(20));
    assert_eq!(r.c.decision_seq(), 4);
    assert_eq!(r.c.decisions_held(), 0);
    assert!(r.c.holding(r.at(20)), "the lost hold is taken");
    r.c.on_decision(ack.clone(), r.at(20));
    assert_eq!(
        r.c.refused().stale,
        0,
        "a decision heard again is no refusal"
    );
    // A decision numbered like one taken but not it is stale, and changes nothing.
    let mut other = ack;
    other.kind = DecisionKind::Resume;
    other.seal = [0xee; 16];
    r.c.on_decision(other, r.at(20));
    assert_eq!(r.c.refused().stale, 1);
    assert!(r.c.holding(r.at(20)));
    r.decide(DecisionKind::Resume, 30);
    assert!(!r.c.holding(r.at(30)));
}

#[test]
fn a_new_master_is_taken_past_a_gap_once_its_beat_came_and_ends_what_its_predecessor_left_held() {
    let mut r = rig("r-0");
    r.admit(0);
    r.authorize(0, 0);
    let _lost = r.next(DecisionKind::Ack);
    let early = r.next(DecisionKind::Hold { reason: "x".into() });
    r.c.on_decision(early, r.at(10));
    assert_eq!(r.c.decisions_held(), 1);
    let (resumed, beat) = r.restarted_resume(2);
    r.c.on_decision(resumed.clone(), r.at(20));
    assert_eq!(r.c.decisions_held(), 2, "a new master's wait for its beat");
    r.c.on_beat(&beat, r.at(20));
    assert_eq!(
        r.c.decision_seq(),
        resumed.seq,
        "a restarted master skips ahead"
    );
    assert_eq!(
        r.c.decisions_held(),
        0,
        "its predecessor's held decisions are over"
    );
    assert!(!r.c.holding(r.at(20)));
}

#[test]
fn a_hold_stops_the_robot_and_a_resume_releases_it() {
    let mut r = rig("r-0");
    r.admit(0);
    r.authorize(0, 0);
    r.tick(10);
    r.decide(
        DecisionKind::Hold {
            reason: "lift-2 lost".into(),
        },
        20,
    );
    assert_eq!(names(&r.tick(30)), ["holding"]);
    r.decide(DecisionKind::Resume, 40);
    assert_eq!(names(&r.tick(50)), ["moving"]);
}

#[test]
fn a_resync_sends_again_every_report_the_master_has_not_got() {
    let mut r = rig("r-0");
    r.admit(0);
    r.authorize(0, 0);
    let mut seqs = Vec::new();
    for i in 0..5 {
        r.tick(10 + i * 10);
        // (reports taken by the tick helper; their numbers are 2..)
    }
    seqs.extend(r.c.sent.iter().map(|x| x.seq));
    let robot = r.c.robot().to_string();
    r.decide(
        DecisionKind::Resync {
            robot,
            slot: 0,
            catch_up: vec![],
            state: 0,
            start: true,
            step: 0,
            baseline: None,
            reports_seen: seqs[0],
        },
        100,
    );
    let again: Vec<u64> = r.c.take_reports().iter().map(|x| x.seq).collect();
    // Every report after the one the master holds, then `CaughtUp` (a new one).
    assert_eq!(again[..again.len() - 1], seqs[1..]);
}

#[test]
fn a_catch_up_moves_while_the_fleet_holds_until_a_new_hold_stops_it() {
    let mut r = rig("r-1");
    r.admit(0);
    r.decide(
        DecisionKind::Hold {
            reason: "r-0 lost".into(),
        },
        0,
    );
    let robot = r.c.robot().to_string();
    let resync = |robot: String| DecisionKind::Resync {
        robot,
        slot: 0,
        catch_up: vec![0, 1],
        state: 2,
        start: false,
        step: 0,
        baseline: None,
        reports_seen: 0,
    };
    r.decide(resync(robot.clone()), 10);
    r.tick(20);
    assert!(
        !r.c.holding(r.at(20)),
        "the spare catches up while the fleet holds"
    );
    // Another robot is lost: the catch-up stops too.
    r.decide(
        DecisionKind::Hold {
            reason: "r-1 lost".into(),
        },
        30,
    );
    assert!(r.c.holding(r.at(30)));
    // The same resync again: it goes on where it was.
    r.decide(resync(robot), 40);
    assert!(!r.c.holding(r.at(40)));
    let mut all = Vec::new();
    for i in 0..40 {
        all.extend(r.tick(50 + i * 10));
    }
    assert!(names(&all).contains(&"caught up"), "{:?}", names(&all));
    assert!(r.c.holding(r.at(500)), "caught up, it holds with the fleet");
}

#[test]
fn a_cut_off_robot_that_kept_its_state_carries_on() {
    let mut r = rig("r-0");
    r.admit(0);
    r.authorize(0, 0);
    r.tick(10);
    r.tick(20);
    let robot = r.c.robot().to_string();
    r.decide(
        DecisionKind::Resync {
            robot,
            slot: 0,
            catch_up: vec![],
            state: 0,
            start: true,
            step: 0,
            baseline: None,
            reports_seen: u64::MAX,
        },
        30,
    );
    assert_eq!(names(&r.reports()), ["caught up"]);
}

#[test]
fn a_restarted_masters_beat_makes_the_agent_witness_what_its_journal_lacks() {
    let mut r = rig("r-0");
    assert_eq!(
        r.c.witness(),
        None,
        "no master heard yet: nothing to witness to"
    );
    r.admit(0);
    r.authorize(0, 10);
    r.authorize(1, 20);
    // The first master's journal held decisions up to 2 (the admission and the
    // first authorization); its successor, epoch 2, says so in its beat.
    let b = MasterBeat {
        program: r.hash,
        epoch: 2,
        seq: 1 << 20,
        first_seq: 1 << 20,
        journal: vec![(1, 2)],
    };
    r.c.on_beat(&b, r.at(30));
    let w = r.c.witness().expect("a witness for epoch 2");
    assert_eq!(w.epoch, 2);
    assert_eq!(
        w.decisions.iter().map(|d| d.seq).collect::<Vec<_>>(),
        [3],
        "only the authorization past the journal, sealed as it came"
    );
    // A master that has it all: nothing to witness.
    let b = MasterBeat {
        journal: vec![(1, 3)],
        epoch: 3,
        ..b
    };
    r.c.on_beat(&b, r.at(40));
    assert_eq!(r.c.witness().expect("witness").decisions, []);
}
