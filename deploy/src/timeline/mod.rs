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
//! A synchronization point is one authorization decision of the master, numbered 1,
//! 2, … in decision order. A robot authorized there *waited* from the robot time it
//! finished its previous state (or from the run's start, for its first state) to the
//! robot time its new state began. Holds, faults and resynchronisations come from the
//! journal too, and states resumed after a fault without a start report are drawn
//! from the resynchronisation ([`build`]); a support robot's hold after its last
//! state lasts to the end of its grip in the world's record (`world-result.json`).

pub mod build;
pub mod chrome;
pub mod picture;

use std::path::Path;

use anyhow::{Context, Result};
use serde::Serialize;
use serde_json::Value;

use manyhands_shared::journal::{Entry, read};
use manyhands_shared::program::FleetProgram;

/// What a bar of the picture stands for.
#[derive(Debug, Clone, Copy, Serialize, PartialEq, Eq)]
#[serde(rename_all = "snake_case")]
pub enum SpanKind {
    /// A state of the robot's program, from its start report.
    State,
    /// A state the robot re-entered after a fault without a start report (the master
    /// resynchronised it: a restarted agent, or a spare taking the slot over).
    Resumed,
    /// States a spare replayed without authorization to catch a lost robot's slot up.
    CatchUp,
    /// A support robot keeping its hold after its program's last state (rule 8: it
    /// supports the others' states), until its grip ended or the run did.
    SupportHold,
}

/// One bar: a state of one robot, robot time.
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
    /// What it stands for.
    pub kind: SpanKind,
    /// When the master resynchronised the robot into this state after a fault, s.
    pub resumed_at_s: Option<f64>,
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
    /// The state began only once a fault was over (the robot was resynchronised).
    pub resumed: bool,
}

/// One authorization decision and the waits it ended.
#[derive(Debug, Clone, Serialize, PartialEq)]
pub struct Sync {
    /// Its number on the picture and in the summary: 1, 2, … in decision order.
    pub n: usize,
    /// The decision's sequence number in the journal (holds, resumes and
    /// resynchronisations are decisions too, so these have gaps).
    pub seq: u64,
    /// Robot time of the first authorized state's start, s.
    pub at_s: f64,
    /// Whether it started states the program requires to start together.
    pub joint: bool,
    /// Who waited, and how long.
    pub waits: Vec<Wait>,
}

/// A hold of the whole fleet, robot time.
#[derive(Debug, Clone, Serialize, PartialEq)]
pub struct Hold {
    /// Robot time of the last report before the hold, s.
    pub from_s: f64,
    /// Robot time of the last report before the resume, s (None: never resumed).
    pub to_s: Option<f64>,
    /// Why.
    pub reason: String,
}

/// What a mark on the picture says.
#[derive(Debug, Clone, Copy, Serialize, PartialEq, Eq)]
#[serde(rename_all = "snake_case")]
pub enum MarkKind {
    /// A fault the master recorded (a robot lost, a step timed out).
    Fault,
    /// The master resynchronised a robot into its slot's state.
    Resync,
    /// The task came undone: the world's predicate stopped holding and did not
    /// hold again (`world-result.json`'s `fell_at_s`, `why_not`).
    Undone,
}

/// A moment marked on a robot's row (or above every row), robot time.
#[derive(Debug, Clone, Serialize, PartialEq)]
pub struct Mark {
    /// When, s.
    pub at_s: f64,
    /// The robot concerned, if any.
    pub robot: Option<String>,
    /// What.
    pub kind: MarkKind,
    /// In words.
    pub text: String,
}

/// A run's timeline, robot time.
#[derive(Debug, Clone, Serialize, PartialEq, Default)]
pub struct Timeline {
    /// Robots in slot order (spares that took a slot over appended).
    pub robots: Vec<String>,
    /// Bars: states, resumed states, catch-ups, support holds.
    pub spans: Vec<Span>,
    /// Synchronization points, in decision order.
    pub syncs: Vec<Sync>,
    /// Holds of the fleet.
    pub holds: Vec<Hold>,
    /// Faults and resynchronisations.
    pub marks: Vec<Mark>,
    /// Robot time of the last report, s.
    pub end_s: f64,
}

impl Timeline {
    /// Reads `run_dir/journal.mhj` against `run_dir/task.fleet`, with the world's
    /// grip events (`run_dir/world/world-result.json`) when there are any; also
    /// returns the program and the journal's entries.
    pub fn read(run_dir: &Path) -> Result<(Timeline, FleetProgram, Vec<Entry>)> {
        let (program, _) = crate::run::read_program(&run_dir.join("task.fleet"))?;
        let path = run_dir.join("journal.mhj");
        let journal = read(&path).with_context(|| format!("cannot read {}", path.display()))?;
        let world: Option<Value> = std::fs::read(run_dir.join("world").join("world-result.json"))
            .ok()
            .and_then(|b| serde_json::from_slice(&b).ok());
        let t = build::build(&program, &journal.entries, world.as_ref());
        Ok((t, program, journal.entries))
    }

    /// Builds the timeline of a journal's entries (without the world's record).
    pub fn of(program: &FleetProgram, entries: &[Entry]) -> Timeline {
        build::build(program, entries, None)
    }

    /// The `--summary` text: per synchronization point, who waited and how long;
    /// then the holds, faults and resynchronisations.
    pub fn summary(&self) -> String {
        let states = self
            .spans
            .iter()
            .filter(|s| matches!(s.kind, SpanKind::State | SpanKind::Resumed))
            .count();
        let mut out = format!(
            "{} synchronization point(s), {states} state(s), {} robot(s), {:.2} s of robot time\n",
            self.syncs.len(),
            self.robots.len(),
            self.end_s
        );
        for s in &self.syncs {
            out.push_str(&format!(
                "#{:<3} t={:>7.2}s {} (decision {})\n",
                s.n,
                s.at_s,
                if s.joint { "joint start" } else { "start" },
                s.seq
            ));
            for w in &s.waits {
                out.push_str(&format!(
                    "       {:<12} -> {:<22} waited {:>6.2} s (ready at {:.2} s){}\n",
                    w.robot,
                    w.state,
                    w.waited_s,
                    w.ready_s,
                    if w.resumed {
                        ", began when resynchronised after a fault"
                    } else {
                        ""
                    }
                ));
            }
        }
        for h in &self.holds {
            let until = h
                .to_s
                .map_or_else(|| "to the end".to_string(), |t| format!("to {t:.2}s"));
            out.push_str(&format!(
                "hold   t={:>7.2}s {until}: {}\n",
                h.from_s, h.reason
            ));
        }
        for m in &self.marks {
            let what = match m.kind {
                MarkKind::Fault => "fault ",
                MarkKind::Resync => "resync",
                MarkKind::Undone => "undone",
            };
            out.push_str(&format!("{what} t={:>7.2}s {}\n", m.at_s, m.text));
        }
        for s in self
            .spans
            .iter()
            .filter(|s| s.kind == SpanKind::SupportHold)
        {
            out.push_str(&format!(
                "support t={:>6.2}s {} keeps its hold to {:.2}s\n",
                s.start_s,
                s.robot,
                s.end_s.unwrap_or(self.end_s)
            ));
        }
        out
    }
}
