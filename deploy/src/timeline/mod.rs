//! `fleet timeline`: who did what when, and who waited for whom.
//!
//! Two sources, each used for what it is the record of:
//! - the master's **journal** gives the states per robot in *robot time* (the
//!   world's simulated clock every report carries) and every authorization: the
//!   picture ([`picture`]) and the synchronization summary come from it, so they are
//!   the same for a lockstep run however fast the machine ran it, like the paper's
//!   Fig. 18a;
//! - every process's **tracing** file (`trace/<process>.jsonl`) gives the spans of
//!   states and behaviors and the events of reports, authorizations and faults in
//!   *wall time*: [`chrome`] merges them into one Chrome/Perfetto trace.
//!
//! A synchronization point is one authorization decision of the master. A robot
//! authorized there *waited* from the robot time it finished its previous state (or
//! from the run's start, for its first state) to the robot time its new state began.

pub mod chrome;
pub mod picture;

use std::collections::BTreeMap;
use std::path::Path;

use anyhow::{Context, Result};
use serde::Serialize;

use manyhands_shared::journal::{Event, read};
use manyhands_shared::program::{FleetProgram, Sync as Requirement};
use manyhands_shared::protocol::{DecisionKind, ReportKind};

/// One state of one robot, robot time.
#[derive(Debug, Clone, Serialize, PartialEq)]
pub struct Span {
    /// Robot.
    pub robot: String,
    /// State name.
    pub state: String,
    /// Start, s.
    pub start_s: f64,
    /// End, s (None: still running when the journal ends).
    pub end_s: Option<f64>,
}

/// One robot's wait at a synchronization point.
#[derive(Debug, Clone, Serialize, PartialEq)]
pub struct Wait {
    /// Robot.
    pub robot: String,
    /// The state it was authorized for.
    pub state: String,
    /// When it was ready (its previous state ended), s.
    pub ready_s: f64,
    /// When the state began, s.
    pub start_s: f64,
    /// `start_s - ready_s`.
    pub waited_s: f64,
}

/// One authorization decision and the waits it ended.
#[derive(Debug, Clone, Serialize, PartialEq)]
pub struct Sync {
    /// The decision's sequence number.
    pub seq: u64,
    /// Robot time of the first authorized state's start, s.
    pub at_s: f64,
    /// Whether it started states the program requires to start together.
    pub joint: bool,
    /// Who waited, and how long.
    pub waits: Vec<Wait>,
}

/// A run's timeline, robot time.
#[derive(Debug, Clone, Serialize, PartialEq, Default)]
pub struct Timeline {
    /// Robots in slot order (spares that took a slot over appended).
    pub robots: Vec<String>,
    /// States.
    pub spans: Vec<Span>,
    /// Synchronization points, in decision order.
    pub syncs: Vec<Sync>,
    /// Holds: robot time of the last report before the hold, and why.
    pub holds: Vec<(f64, String)>,
    /// Robot time of the last report, s.
    pub end_s: f64,
}

impl Timeline {
    /// Reads `run_dir/journal.mhj` against `run_dir/task.fleet`.
    pub fn read(run_dir: &Path) -> Result<Timeline> {
        let (program, _) = crate::run::read_program(&run_dir.join("task.fleet"))?;
        let path = run_dir.join("journal.mhj");
        let journal = read(&path).with_context(|| format!("cannot read {}", path.display()))?;
        Ok(Timeline::of(&program, &journal.entries))
    }

    /// Builds the timeline of a journal's entries.
    pub fn of(program: &FleetProgram, entries: &[manyhands_shared::journal::Entry]) -> Timeline {
        let name = |slot: u16, state: u16| {
            program
                .state_name(slot, state)
                .map_or_else(|| format!("state {state}"), str::to_string)
        };
        let mut t = Timeline {
            robots: program.robots.iter().map(|r| r.id.clone()).collect(),
            ..Timeline::default()
        };
        // Robot time each robot became ready for its next state.
        let mut ready: BTreeMap<String, f64> = BTreeMap::new();
        // Authorized, not yet started: (slot, state) -> index in `syncs`.
        let mut pending: BTreeMap<(u16, u16), usize> = BTreeMap::new();
        let mut last_s = 0.0f64;
        let mut served: BTreeMap<u16, String> = BTreeMap::new();
        for e in entries {
            match &e.event {
                Event::Decision(d) => match &d.kind {
                    DecisionKind::Authorize(list) => {
                        t.syncs.push(Sync {
                            seq: d.seq,
                            at_s: f64::NAN,
                            joint: program.syncs.iter().any(|sy| match sy {
                                Requirement::Together { states } => {
                                    states
                                        .iter()
                                        .filter(|st| list.iter().any(|a| (a.slot, a.state) == **st))
                                        .count()
                                        > 1
                                }
                                _ => false,
                            }),
                            waits: Vec::new(),
                        });
                        for a in list {
                            pending.insert((a.slot, a.state), t.syncs.len() - 1);
                        }
                    }
                    DecisionKind::Hold { reason } => t.holds.push((last_s, reason.clone())),
                    _ => {}
                },
                Event::SlotServed { slot, robot } => {
                    if !t.robots.contains(robot) {
                        t.robots.push(robot.clone());
                    }
                    // Handed over: the lost robot's running state ends there.
                    if let Some(before) = served.insert(*slot, robot.clone())
                        && before != *robot
                    {
                        for s in t
                            .spans
                            .iter_mut()
                            .filter(|s| s.robot == before && s.end_s.is_none())
                        {
                            s.end_s = Some(last_s);
                        }
                    }
                }
                Event::Report(r) => {
                    let now = r.time_ns as f64 / 1e9;
                    last_s = last_s.max(now);
                    match &r.kind {
                        ReportKind::StateStarted { slot, state, .. } => {
                            let state_name = name(*slot, *state);
                            t.spans.push(Span {
                                robot: r.robot.clone(),
                                state: state_name.clone(),
                                start_s: now,
                                end_s: None,
                            });
                            if let Some(i) = pending.remove(&(*slot, *state)) {
                                let from = ready.get(&r.robot).copied().unwrap_or(0.0);
                                let s = &mut t.syncs[i];
                                s.at_s = if s.at_s.is_nan() {
                                    now
                                } else {
                                    s.at_s.min(now)
                                };
                                s.waits.push(Wait {
                                    robot: r.robot.clone(),
                                    state: state_name,
                                    ready_s: from,
                                    start_s: now,
                                    waited_s: (now - from).max(0.0),
                                });
                            }
                        }
                        ReportKind::StateCompleted { slot, state } => {
                            let n = name(*slot, *state);
                            if let Some(s) =
                                t.spans.iter_mut().rev().find(|s| {
                                    s.robot == r.robot && s.state == n && s.end_s.is_none()
                                })
                            {
                                s.end_s = Some(now);
                            }
                            ready.insert(r.robot.clone(), now);
                        }
                        _ => {}
                    }
                }
                _ => {}
            }
        }
        // Authorizations never acted on (the run stopped first) are no sync.
        t.syncs.retain(|s| !s.waits.is_empty());
        t.end_s = last_s;
        t
    }

    /// The `--summary` text: per synchronization point, who waited and how long.
    pub fn summary(&self) -> String {
        let mut out = String::new();
        out.push_str(&format!(
            "{} synchronization point(s), {} state(s), {} robot(s), {:.2} s of robot time\n",
            self.syncs.len(),
            self.spans.len(),
            self.robots.len(),
            self.end_s
        ));
        for s in &self.syncs {
            out.push_str(&format!(
                "#{:<3} t={:>7.2}s {}\n",
                s.seq,
                s.at_s,
                if s.joint { "joint start" } else { "start" }
            ));
            for w in &s.waits {
                out.push_str(&format!(
                    "       {:<12} -> {:<22} waited {:>6.2} s (ready at {:.2} s)\n",
                    w.robot, w.state, w.waited_s, w.ready_s
                ));
            }
        }
        for (at, why) in &self.holds {
            out.push_str(&format!("hold   t={at:>7.2}s {why}\n"));
        }
        out
    }
}
