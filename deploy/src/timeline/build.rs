//! Building a [`Timeline`] from the master's journal (and the world's grip events).
//!
//! What each record contributes:
//! - an authorization opens a synchronization point; the robots' start reports
//!   close its waits and open their states' bars, completions close the bars;
//! - a hold and the next resume bound a hold band; a fault is a mark on its robot's
//!   row. A decision and a fault carry no robot time of their own: they are placed
//!   at the first report after them (the held robots' `Holding` reports, which come
//!   at once), not at the last one before — a robot killed in a long state made its
//!   last report long before its loss;
//! - a resynchronisation is a mark too, and re-enters its robot into a state
//!   without a start report (the agent resumes it where the journal says): a bar
//!   still open goes on, marked resumed; a state that never got its start report
//!   (the robot was lost between the authorization and its first tick), or a spare
//!   taking the slot over, gets a *resumed* bar from that moment, and the
//!   authorization's wait is closed there, so a joint start lists every robot;
//!   states a spare replays first are one *catch-up* bar, to its caught-up report;
//! - a support robot (rule 8) keeps its grip after its program's last state, for as
//!   long as the others work: a *support hold* bar from there to the end of its
//!   grip in the world's record (or to the end of the run).

use std::collections::BTreeMap;

use serde_json::Value;

use manyhands_shared::journal::{Entry, Event};
use manyhands_shared::program::{FleetProgram, Sync as Requirement};
use manyhands_shared::protocol::{Authorization, DecisionKind, ReportKind};
use manyhands_shared::task::Role;

use super::{Hold, Mark, MarkKind, Span, SpanKind, Sync, Timeline, Wait};

/// A resynchronisation waiting for its robot to catch up.
struct Resuming {
    slot: u16,
    state: u16,
    start: bool,
}

/// The state of the walk through the journal.
struct Walk<'a> {
    program: &'a FleetProgram,
    t: Timeline,
    /// Robot time each robot became ready for its next state.
    ready: BTreeMap<String, f64>,
    /// Authorized, not yet started: (slot, state) -> index in `syncs`.
    pending: BTreeMap<(u16, u16), usize>,
    /// Robot time of the latest report, s.
    last_s: f64,
    /// Which robot serves each slot.
    served: BTreeMap<u16, String>,
    /// Robots resynchronised and not yet caught up.
    resuming: BTreeMap<String, Resuming>,
    /// Marks and holds (by index) waiting for the robot time of the next report.
    unplaced_marks: Vec<usize>,
    unplaced_holds: Vec<usize>,
}

/// Builds the timeline of `entries` (a journal) against `program`; `world` is the
/// world's result (`world-result.json`), for the end of a support's grip.
pub fn build(program: &FleetProgram, entries: &[Entry], world: Option<&Value>) -> Timeline {
    let mut w = Walk {
        program,
        t: Timeline {
            robots: program.robots.iter().map(|r| r.id.clone()).collect(),
            ..Timeline::default()
        },
        ready: BTreeMap::new(),
        pending: BTreeMap::new(),
        last_s: 0.0,
        served: BTreeMap::new(),
        resuming: BTreeMap::new(),
        unplaced_marks: Vec::new(),
        unplaced_holds: Vec::new(),
    };
    for e in entries {
        match &e.event {
            Event::Decision(d) => w.decision(d.seq, &d.kind),
            Event::SlotServed { slot, robot } => w.served(*slot, robot),
            Event::Report(r) => {
                let now = r.time_ns as f64 / 1e9;
                w.place(now);
                w.last_s = w.last_s.max(now);
                w.report(&r.robot, now, &r.kind);
            }
            Event::Fault { robot, reason } => w.fault(robot.clone(), reason),
            Event::Lost { robot, reason, .. } => w.fault(Some(robot.clone()), reason),
            _ => {}
        }
    }
    // Authorizations never acted on (the run stopped first) are no sync.
    w.t.syncs.retain(|s| !s.waits.is_empty());
    for (i, s) in w.t.syncs.iter_mut().enumerate() {
        s.n = i + 1;
    }
    w.t.end_s = w.last_s;
    support_holds(program, &mut w.t, world);
    undone(&mut w.t, world);
    w.t
}

/// Marks when the task came undone, from the world's record: the predicate
/// stopped holding at `fell_at_s` and the run failed by it (`why_not`).
fn undone(t: &mut Timeline, world: Option<&Value>) {
    let Some(w) = world else { return };
    if w["success"].as_bool() != Some(false) {
        return;
    }
    if let (Some(at_s), Some(why)) = (w["fell_at_s"].as_f64(), w["why_not"].as_str()) {
        t.marks.push(Mark {
            at_s,
            robot: None,
            kind: MarkKind::Undone,
            text: format!("the task came undone: {why}"),
        });
        t.end_s = t.end_s.max(at_s);
    }
}

impl Walk<'_> {
    fn name(&self, slot: u16, state: u16) -> String {
        self.program
            .state_name(slot, state)
            .map_or_else(|| format!("state {state}"), str::to_string)
    }

    /// A fault of `robot`, placed at the next report.
    fn fault(&mut self, robot: Option<String>, reason: &str) {
        self.unplaced_marks.push(self.t.marks.len());
        self.t.marks.push(Mark {
            at_s: self.last_s,
            robot,
            kind: MarkKind::Fault,
            text: reason.to_string(),
        });
    }

    /// A report at robot time `now` places the faults and holds before it (a
    /// restarted agent's report before its first frame, at 0, places nothing).
    fn place(&mut self, now: f64) {
        if now < self.last_s {
            return;
        }
        for i in self.unplaced_marks.drain(..) {
            self.t.marks[i].at_s = now;
        }
        for i in self.unplaced_holds.drain(..) {
            self.t.holds[i].from_s = now;
        }
    }

    fn decision(&mut self, seq: u64, kind: &DecisionKind) {
        match kind {
            DecisionKind::Authorize(list) => self.authorize(seq, list),
            DecisionKind::Hold { reason } => {
                self.unplaced_holds.push(self.t.holds.len());
                self.t.holds.push(Hold {
                    from_s: self.last_s,
                    to_s: None,
                    reason: reason.clone(),
                });
            }
            DecisionKind::Resume => {
                // A resume ends every hold still open (a hold said again for a
                // robot taken back, or a restarted master's hold over a loss's).
                self.unplaced_holds.clear();
                for h in self.t.holds.iter_mut().filter(|h| h.to_s.is_none()) {
                    h.to_s = Some(self.last_s.max(h.from_s));
                }
            }
            DecisionKind::Resync {
                robot,
                slot,
                catch_up,
                state,
                start,
                ..
            } => {
                self.t.marks.push(Mark {
                    at_s: self.last_s,
                    robot: Some(robot.clone()),
                    kind: MarkKind::Resync,
                    text: format!(
                        "{robot} resynchronised into {:?}{}",
                        self.name(*slot, *state),
                        if catch_up.is_empty() {
                            String::new()
                        } else {
                            format!(" after catching up {} state(s)", catch_up.len())
                        }
                    ),
                });
                self.resuming.insert(
                    robot.clone(),
                    Resuming {
                        slot: *slot,
                        state: *state,
                        start: *start,
                    },
                );
                if catch_up.is_empty() {
                    self.resume(robot, self.last_s);
                } else {
                    self.t.spans.push(Span {
                        robot: robot.clone(),
                        state: format!("catch-up ({} states)", catch_up.len()),
                        start_s: self.last_s,
                        end_s: None,
                        kind: SpanKind::CatchUp,
                        resumed_at_s: None,
                    });
                }
            }
            _ => {}
        }
    }

    fn authorize(&mut self, seq: u64, list: &[Authorization]) {
        let joint = self.program.syncs.iter().any(|sy| match sy {
            Requirement::Together { states } => {
                states
                    .iter()
                    .filter(|st| list.iter().any(|a| (a.slot, a.state) == **st))
                    .count()
                    > 1
            }
            _ => false,
        });
        self.t.syncs.push(Sync {
            n: 0,
            seq,
            at_s: f64::NAN,
            joint,
            waits: Vec::new(),
        });
        for a in list {
            self.pending
                .insert((a.slot, a.state), self.t.syncs.len() - 1);
        }
    }

    fn served(&mut self, slot: u16, robot: &str) {
        if !self.t.robots.iter().any(|r| r == robot) {
            self.t.robots.push(robot.to_string());
        }
        // Handed over: the lost robot's running state ends there.
        if let Some(before) = self.served.insert(slot, robot.to_string())
            && before != robot
        {
            let at = self.last_s;
            for s in self
                .t
                .spans
                .iter_mut()
                .filter(|s| s.robot == before && s.end_s.is_none())
            {
                s.end_s = Some(at);
            }
        }
    }

    /// Closes the wait of `robot` for `(slot, state)`, if that was authorized.
    fn started(&mut self, robot: &str, slot: u16, state: u16, now: f64, resumed: bool) {
        let Some(i) = self.pending.remove(&(slot, state)) else {
            return;
        };
        let from = self.ready.get(robot).copied().unwrap_or(0.0);
        let state = self.name(slot, state);
        let s = &mut self.t.syncs[i];
        s.at_s = if s.at_s.is_nan() {
            now
        } else {
            s.at_s.min(now)
        };
        s.waits.push(Wait {
            robot: robot.to_string(),
            state,
            ready_s: from,
            start_s: now,
            waited_s: (now - from).max(0.0),
            resumed,
        });
    }

    fn report(&mut self, robot: &str, now: f64, kind: &ReportKind) {
        match kind {
            ReportKind::StateStarted { slot, state, .. } => {
                self.t.spans.push(Span {
                    robot: robot.to_string(),
                    state: self.name(*slot, *state),
                    start_s: now,
                    end_s: None,
                    kind: SpanKind::State,
                    resumed_at_s: None,
                });
                self.started(robot, *slot, *state, now, false);
            }
            ReportKind::StateCompleted { slot, state } => {
                let n = self.name(*slot, *state);
                if let Some(s) = self
                    .t
                    .spans
                    .iter_mut()
                    .rev()
                    .find(|s| s.robot == robot && s.state == n && s.end_s.is_none())
                {
                    s.end_s = Some(now.max(s.start_s));
                }
                self.ready.insert(robot.to_string(), now);
            }
            // A restarted agent may report before its first frame (robot time 0):
            // it caught up no earlier than it was resynchronised.
            ReportKind::CaughtUp { .. } => {
                let at = now.max(self.last_s);
                if let Some(s) =
                    self.t.spans.iter_mut().rev().find(|s| {
                        s.robot == robot && s.kind == SpanKind::CatchUp && s.end_s.is_none()
                    })
                {
                    s.end_s = Some(at);
                    self.resume(robot, at);
                }
            }
            _ => {}
        }
    }

    /// `robot`, resynchronised, re-enters its state at robot time `at`.
    fn resume(&mut self, robot: &str, at: f64) {
        let Some(r) = self.resuming.remove(robot) else {
            return;
        };
        if !r.start {
            return;
        }
        let name = self.name(r.slot, r.state);
        match self
            .t
            .spans
            .iter_mut()
            .rev()
            .find(|s| s.robot == robot && s.state == name && s.end_s.is_none())
        {
            Some(open) => open.resumed_at_s = Some(at),
            None => self.t.spans.push(Span {
                robot: robot.to_string(),
                state: name,
                start_s: at,
                end_s: None,
                kind: SpanKind::Resumed,
                resumed_at_s: Some(at),
            }),
        }
        self.started(robot, r.slot, r.state, at, true);
    }
}

/// The robot time a grip of `robot` that held at `at_s` ended, from the world's
/// grip events (ticks of [`manyhands_world::sim::DT_S`]).
fn grip_end_s(world: &Value, robot: &str, at_s: f64) -> Option<f64> {
    let dt = f64::from(manyhands_world::sim::DT_S);
    let mut gripped_since: Option<f64> = None;
    for e in world["grip_events"].as_array()? {
        if e["robot"] != robot {
            continue;
        }
        let t = e["tick"].as_f64()? * dt;
        match e["kind"]["event"].as_str()? {
            "gripped" => gripped_since = Some(t),
            _ if gripped_since.is_some_and(|g| g <= at_s) && t >= at_s => return Some(t),
            _ => gripped_since = None,
        }
    }
    None
}

/// Adds the hold each support robot keeps after its last state.
fn support_holds(program: &FleetProgram, t: &mut Timeline, world: Option<&Value>) {
    for slot in program.robots.iter().filter(|r| r.role == Role::Support) {
        let Some(last) = t.spans.iter().rev().find(|s| s.robot == slot.id) else {
            continue;
        };
        let Some(from) = last.end_s.filter(|e| *e < t.end_s) else {
            continue;
        };
        let to = world
            .and_then(|w| grip_end_s(w, &slot.id, from))
            .unwrap_or(t.end_s)
            .min(t.end_s);
        if to > from {
            t.spans.push(Span {
                robot: slot.id.clone(),
                state: "holding (support)".into(),
                start_s: from,
                end_s: Some(to),
                kind: SpanKind::SupportHold,
                resumed_at_s: None,
            });
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use manyhands_shared::PaperTask;
    use manyhands_shared::program::ProgramHash;
    use manyhands_shared::protocol::{Decision, Report, StepBaseline};

    struct Journal {
        program: FleetProgram,
        entries: Vec<Entry>,
        decisions: u64,
    }

    impl Journal {
        fn new(task: PaperTask) -> Journal {
            Journal {
                program: crate::paper::compile_paper_task(task, 1).expect("compiles"),
                entries: Vec::new(),
                decisions: 0,
            }
        }
        fn push(&mut self, event: Event) {
            let seq = self.entries.len() as u64 + 1;
            self.entries.push(Entry {
                seq,
                wall_ns: seq * 1_000_000,
                event,
            });
        }
        fn decide(&mut self, kind: DecisionKind) {
            self.decisions += 1;
            self.push(Event::Decision(Decision {
                program: ProgramHash([0; 32]),
                epoch: 1,
                seq: self.decisions,
                in_reply_to: None,
                kind,
                seal: [0; 16],
            }));
        }
        fn report(&mut self, robot: &str, t_s: f64, kind: ReportKind) {
            self.push(Event::Report(Report {
                program: ProgramHash([0; 32]),
                robot: robot.into(),
                incarnation: 1,
                seq: 0,
                tick: (t_s * 100.0) as u64,
                time_ns: (t_s * 1e9) as u64,
                kind,
            }));
        }
        fn state(&self, slot: u16, name: &str) -> u16 {
            self.program.machines[slot as usize]
                .states
                .iter()
                .position(|s| s.name == name)
                .expect("state") as u16
        }
    }

    fn authorize(robot: &str, slot: u16, state: u16) -> Authorization {
        Authorization {
            robot: robot.into(),
            slot,
            state,
            delay_ms: 0,
        }
    }

    fn started(slot: u16, state: u16) -> ReportKind {
        ReportKind::StateStarted {
            slot,
            state,
            baseline: StepBaseline::default(),
        }
    }

    /// Task 4's lift-2 is lost between the joint authorization of the pull-out and
    /// its first tick, so it never reports the start; the restarted agent is
    /// resynchronised into the state and finishes it.
    #[test]
    fn a_state_resumed_without_a_start_report_is_drawn_and_joins_its_sync() {
        let mut j = Journal::new(PaperTask::Task4);
        let (p0, p1) = (j.state(0, "pull_out"), j.state(1, "pull_out"));
        j.decide(DecisionKind::Authorize(vec![
            authorize("lift-1", 0, p0),
            authorize("lift-2", 1, p1),
        ]));
        j.report("lift-1", 12.83, started(0, p0));
        j.push(Event::Fault {
            robot: Some("lift-2".into()),
            reason: "lift-2 lost".into(),
        });
        j.decide(DecisionKind::Hold {
            reason: "lift-2 lost".into(),
        });
        j.report(
            "lift-1",
            13.1,
            ReportKind::Holding {
                holding: true,
                reason: "master hold".into(),
            },
        );
        // From its JSON form, which names only what this test looks at and what
        // any version of the record has.
        let resync: DecisionKind = serde_json::from_value(serde_json::json!({"Resync": {
            "robot": "lift-2", "slot": 1, "catch_up": [], "state": p1, "start": true,
            "step": 0, "baseline": null, "reports_seen": 0,
        }}))
        .expect("a resync");
        j.decide(resync);
        j.report("lift-2", 0.0, ReportKind::CaughtUp { slot: 1 });
        j.decide(DecisionKind::Resume);
        j.report(
            "lift-2",
            18.5,
            ReportKind::StateCompleted { slot: 1, state: p1 },
        );
        j.report(
            "lift-1",
            18.7,
            ReportKind::StateCompleted { slot: 0, state: p0 },
        );
        let t = build(&j.program, &j.entries, None);

        let resumed: Vec<&Span> = t.spans.iter().filter(|s| s.robot == "lift-2").collect();
        assert_eq!(resumed.len(), 1, "{:#?}", t.spans);
        assert_eq!(resumed[0].kind, SpanKind::Resumed);
        assert_eq!(resumed[0].state, "pull_out");
        assert_eq!((resumed[0].start_s, resumed[0].end_s), (13.1, Some(18.5)));
        assert_eq!(t.syncs.len(), 1);
        let robots: Vec<(&str, bool)> = t.syncs[0]
            .waits
            .iter()
            .map(|w| (w.robot.as_str(), w.resumed))
            .collect();
        assert_eq!(robots, [("lift-1", false), ("lift-2", true)]);
        assert!(t.syncs[0].joint);
        assert_eq!(t.syncs[0].n, 1);
        let kinds: Vec<MarkKind> = t.marks.iter().map(|m| m.kind).collect();
        assert_eq!(kinds, [MarkKind::Fault, MarkKind::Resync]);
        assert_eq!(t.holds.len(), 1);
        // From lift-1's first report after the hold (its `Holding`), not its last
        // report before.
        assert_eq!(t.holds[0].from_s, 13.1);
        assert_eq!(t.holds[0].to_s, Some(13.1));
        assert_eq!(t.marks[0].at_s, 13.1, "the loss where the fleet noticed it");
        assert!(
            t.summary()
                .contains("began when resynchronised after a fault")
        );
    }

    /// Synchronization points are numbered 1, 2, 3 whatever the decisions between.
    #[test]
    fn synchronization_points_are_numbered_without_gaps() {
        let mut j = Journal::new(PaperTask::Task1);
        let names: Vec<String> = j.program.machines[0]
            .states
            .iter()
            .map(|s| s.name.clone())
            .collect();
        let mut t_s = 0.0;
        for (i, _) in names.iter().enumerate() {
            j.decide(DecisionKind::Authorize(vec![authorize(
                "lift-1", 0, i as u16,
            )]));
            j.decide(DecisionKind::Ack);
            j.report("lift-1", t_s, started(0, i as u16));
            t_s += 1.0;
            j.report(
                "lift-1",
                t_s,
                ReportKind::StateCompleted {
                    slot: 0,
                    state: i as u16,
                },
            );
        }
        let t = build(&j.program, &j.entries, None);
        let n: Vec<usize> = t.syncs.iter().map(|s| s.n).collect();
        assert_eq!(n, (1..=names.len()).collect::<Vec<_>>());
        let seq: Vec<u64> = t.syncs.iter().map(|s| s.seq).collect();
        assert_eq!(
            seq,
            (0..names.len() as u64)
                .map(|k| 2 * k + 1)
                .collect::<Vec<_>>()
        );
    }

    /// Task 2's parallel robot keeps its hold after its "support" state, until the
    /// world says its grip ended.
    #[test]
    fn the_support_hold_lasts_through_the_supported_flip() {
        let mut j = Journal::new(PaperTask::Task2);
        // The support first, as rule 8 has the others wait for its hold.
        let slots: Vec<(u16, usize)> = j
            .program
            .machines
            .iter()
            .enumerate()
            .rev()
            .map(|(i, m)| (i as u16, m.states.len()))
            .collect();
        assert_eq!(j.program.robots[slots[0].0 as usize].role, Role::Support);
        let mut t_s = 0.0;
        for (slot, n) in slots {
            let robot = j.program.robots[slot as usize].id.clone();
            for k in 0..n as u16 {
                j.decide(DecisionKind::Authorize(vec![authorize(&robot, slot, k)]));
                j.report(&robot, t_s, started(slot, k));
                t_s += 2.0;
                j.report(&robot, t_s, ReportKind::StateCompleted { slot, state: k });
            }
        }
        let world = serde_json::json!({"grip_events": [
            {"robot": "parallel-1", "tick": 300, "kind": {"event": "gripped"}},
            {"robot": "parallel-1", "tick": 1200, "kind": {"event": "slipped"}},
        ]});
        let t = build(&j.program, &j.entries, Some(&world));
        let hold = t
            .spans
            .iter()
            .find(|s| s.kind == SpanKind::SupportHold)
            .expect("a support hold");
        assert_eq!(hold.robot, "parallel-1");
        assert_eq!(hold.start_s, 6.0, "from the end of its last state");
        assert!(
            (hold.end_s.expect("end") - 12.0).abs() < 1e-5,
            "to the slip"
        );
        let without = build(&j.program, &j.entries, None);
        let hold = without
            .spans
            .iter()
            .find(|s| s.kind == SpanKind::SupportHold)
            .expect("a support hold");
        assert_eq!(
            hold.end_s,
            Some(without.end_s),
            "to the end without a record"
        );
    }
}
