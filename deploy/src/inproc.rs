//! Running a fleet program against the simulated world inside one process: the
//! master's pure core ([`Core`]), each robot's real agent control ([`Control`])
//! and the world, stepped together. No transport: messages are handed over in
//! order, the way lockstep delivers them — every report of a tick reaches the
//! master, and every decision the robots, before the world's next tick. The clock
//! is the world's (a tick is 10 ms of it), so a run repeats exactly. This is the
//! quick way to see what a program does to the physics (`fleet sim`, the trials).

use std::sync::Arc;
use std::time::{Duration, Instant};

use anyhow::{Context, Result, bail};
use serde::Serialize;

use manyhands_agent::behavior::Site;
use manyhands_agent::control::{Control, Identity};
use manyhands_basic_nodes::payload::hold_reason;
use manyhands_master::config::policy;
use manyhands_master::core::{Core, Effect, Settings};
use manyhands_shared::keys::FleetKeys;
use manyhands_shared::program::{FleetProgram, ProgramHash, encode_program};
use manyhands_shared::protocol::{Heartbeat, Report, ReportKind};
use manyhands_shared::runtime::{DEFAULT_ASSEMBLE_TIMEOUT_S, Deadlines, OnLoss};
use manyhands_world::{Scene, World};

/// The fleet id of in-process runs (it names the keys the master checks).
const FLEET: &str = "inproc";
/// The "session" every in-process agent has.
const SESSION: &str = "inproc";
/// Ticks the world runs on after the run ended (the object settles), 1.5 s.
const SETTLE_TICKS: u64 = 150;
/// Rounds of messages within one tick before the run is called stuck.
const MAX_ROUNDS: usize = 1000;

/// A state as it ran.
#[derive(Debug, Clone, Serialize)]
pub struct StateSpanRun {
    /// Robot id.
    pub robot: String,
    /// State name.
    pub state: String,
    /// First tick.
    pub start_tick: u64,
    /// Tick it completed (or faulted).
    pub end_tick: Option<u64>,
    /// How it ended.
    pub outcome: String,
}

/// What an in-process run did.
#[derive(Debug, Clone, Serialize)]
pub struct Outcome {
    /// The world's predicate held.
    pub success: bool,
    /// Every robot finished its program.
    pub complete: bool,
    /// Ticks simulated.
    pub ticks: u64,
    /// The states, in start order.
    pub states: Vec<StateSpanRun>,
    /// Faults (timeouts), as text.
    pub faults: Vec<String>,
    /// The predicate's tracker.
    pub success_detail: manyhands_world::success::Success,
    /// Grip events.
    pub grips: Vec<manyhands_world::grasp::GripEvent>,
    /// Collisions.
    pub collisions: Vec<manyhands_world::success::Collision>,
    /// Whether an object was dropped.
    pub dropped: bool,
    /// Trajectory digest.
    pub digest: String,
}

/// One robot's agent.
struct Agent {
    control: Control,
    /// Its robot's index in the world.
    body: usize,
    report_key: String,
    heartbeat_key: String,
}

/// The master, the agents, and what their reports told.
struct Fleet {
    program: Arc<FleetProgram>,
    hash: ProgramHash,
    master: Core,
    agents: Vec<Agent>,
    /// Time zero of the world's clock.
    base: Instant,
    states: Vec<StateSpanRun>,
    faults: Vec<String>,
}

impl Fleet {
    /// A master and one agent per slot of `program`, each robot found in `world`.
    fn new(program: Arc<FleetProgram>, world: &World, base: Instant) -> Result<Fleet> {
        let (_, hash) = encode_program(&program);
        let keys = FleetKeys::new(FLEET);
        let settings = Settings {
            fleet: FLEET.into(),
            assemble_timeout: Duration::from_secs_f64(DEFAULT_ASSEMBLE_TIMEOUT_S),
            deadlines: Deadlines::default(),
            // Nothing is lost in one process; were it, the run ends.
            policy: policy(OnLoss::Abort, Duration::ZERO, Duration::ZERO),
            // One process and no journal: no master restarts, nothing to seal
            // against a forger.
            decision_key: [0; 32],
        };
        let mut master = Core::new(settings, program.clone(), hash, base);
        let mut agents = Vec::new();
        for slot in &program.robots {
            let body = world
                .robot_index(&slot.id)
                .with_context(|| format!("the scene has no robot {}", slot.id))?;
            let robot = &world.robots[body];
            let site = Site {
                grasp_height_m: robot.grasp_height_m,
                has_lift: robot.spec.has_lift(),
                lift_travel_m: robot.spec.lift_travel_m() as f32,
            };
            let who = Identity {
                robot: slot.id.clone(),
                robot_type: slot.robot_type.clone(),
                session: SESSION.into(),
                pid: std::process::id(),
            };
            master.on_token(&slot.id, &slot.robot_type, SESSION, true, base);
            let mut control = Control::new(who, program.clone(), hash, site, Deadlines::default());
            control.on_master_alive(true, base);
            agents.push(Agent {
                control,
                body,
                report_key: keys.report(&slot.id),
                heartbeat_key: keys.heartbeat(&slot.id),
            });
        }
        Ok(Fleet {
            program,
            hash,
            master,
            agents,
            base,
            states: Vec::new(),
            faults: Vec::new(),
        })
    }

    /// The world's time `time_ns` on the fleet's clock.
    fn at(&self, time_ns: u64) -> Instant {
        self.base + Duration::from_nanos(time_ns)
    }

    /// The beats both ways (a heartbeat period is longer than a tick: once a tick
    /// is plenty), then reports to the master and decisions to the agents until
    /// nothing more is said.
    fn exchange(&mut self, tick: u64, now: Instant) -> Result<()> {
        let beat = self.master.beat();
        for a in &mut self.agents {
            a.control.on_beat(&beat, now);
            let c = &a.control;
            let hb = Heartbeat {
                program: self.hash,
                robot: c.robot().to_string(),
                incarnation: c.incarnation(),
                decision_seq: c.decision_seq(),
                lacking: c.lacking(),
                tick,
                holding: c.holding(now),
                refused: c.refused(),
                witness: c.witness(),
            };
            self.master.on_heartbeat(&a.heartbeat_key, hb, now);
        }
        for _ in 0..MAX_ROUNDS {
            let mut said = false;
            for i in 0..self.agents.len() {
                self.agents[i].control.on_time(now);
                for r in self.agents[i].control.take_reports() {
                    said = true;
                    self.record(&r);
                    self.master.on_report(&self.agents[i].report_key, r, now);
                }
            }
            self.master.tick(now).map_err(anyhow::Error::msg)?;
            for e in self.master.take_effects() {
                match e {
                    Effect::Publish(d) | Effect::Resend(d) => {
                        said = true;
                        for a in &mut self.agents {
                            a.control.on_decision(d.clone(), now);
                        }
                    }
                    Effect::LogRefusals(line) => tracing::warn!("in-process master: {line}"),
                    Effect::Journal(_) | Effect::Sync | Effect::SyncSoon => {}
                }
            }
            if !said {
                return Ok(());
            }
        }
        bail!(
            "the master and the agents were still talking after {MAX_ROUNDS} rounds at tick {tick}"
        )
    }

    /// What a report tells of the states as they ran.
    fn record(&mut self, r: &Report) {
        let name = |slot: u16, state: u16| {
            self.program
                .state_name(slot, state)
                .unwrap_or("?")
                .to_string()
        };
        match &r.kind {
            ReportKind::StateStarted { slot, state, .. } => self.states.push(StateSpanRun {
                robot: r.robot.clone(),
                state: name(*slot, *state),
                start_tick: r.tick,
                end_tick: None,
                outcome: "running".into(),
            }),
            ReportKind::StateCompleted { .. } => self.end(&r.robot, r.tick, "completed".into()),
            ReportKind::Fault {
                slot,
                state,
                reason,
            } => {
                let state = match (slot, state) {
                    (Some(slot), Some(state)) => name(*slot, *state),
                    _ => "?".into(),
                };
                self.faults.push(format!("{} {state:?}: {reason}", r.robot));
                self.end(&r.robot, r.tick, reason.clone());
            }
            _ => {}
        }
    }

    /// `robot`'s running state ended at `tick`.
    fn end(&mut self, robot: &str, tick: u64, how: String) {
        if let Some(span) = self
            .states
            .iter_mut()
            .rev()
            .find(|x| x.robot == robot && x.end_tick.is_none())
        {
            span.end_tick = Some(tick);
            span.outcome = how;
        }
    }
}

/// Runs `program` in `scene` for at most `max_ticks`, plus 1.5 s after the run ends.
pub fn run(
    program: Arc<FleetProgram>,
    scene: Scene,
    seed: u64,
    noise: f32,
    max_ticks: u64,
) -> Result<(Outcome, World)> {
    quietly(move || {
        let catalog = scene.catalog();
        let mut world = World::new(scene, &catalog, seed, noise)?;
        let mut fleet = Fleet::new(program, &world, Instant::now())?;
        for i in 0..world.robots.len() {
            world.set_hold(i, hold_reason::NONE);
        }
        let mut ended_at: Option<u64> = None;
        loop {
            let now = fleet.at(world.time_ns());
            fleet.exchange(world.tick, now)?;
            let frames = world.sense();
            for a in &mut fleet.agents {
                let (cmd, _) = a.control.on_tick(&frames[a.body], now);
                world.command(a.body, &cmd);
            }
            // This tick's reports are answered before the world moves on.
            fleet.exchange(world.tick, now)?;
            world.step();
            if ended_at.is_none() && fleet.master.done().is_some() {
                ended_at = Some(world.tick);
            }
            if ended_at.is_some_and(|e| world.tick >= e + SETTLE_TICKS) || world.tick >= max_ticks {
                break;
            }
        }
        let complete = fleet.master.coordinator().complete();
        let outcome = Outcome {
            success: world.success.succeeded(),
            complete,
            ticks: world.tick,
            states: fleet.states,
            faults: fleet.faults,
            success_detail: world.success.clone(),
            grips: world.grip_events.clone(),
            collisions: world.collisions.clone(),
            dropped: world.dropped(),
            digest: world.digest(),
        };
        Ok((outcome, world))
    })
}

/// Runs `f` with only warnings and errors logged, unless `MANYHANDS_LOG` says
/// otherwise: the master's and the agents' INFO lines belong in their processes'
/// logs, and in one process they would bury what `fleet sim` prints.
fn quietly<T>(f: impl FnOnce() -> T) -> T {
    if std::env::var_os(manyhands_telemetry::LOG_ENV).is_some() {
        return f();
    }
    let quiet = tracing_subscriber::fmt()
        .with_writer(std::io::stderr)
        .with_max_level(tracing::Level::WARN)
        .finish();
    tracing::subscriber::with_default(quiet, f)
}

#[cfg(test)]
mod tests {
    use super::*;
    use manyhands_shared::PaperTask;

    fn task(t: PaperTask) -> (Arc<FleetProgram>, Scene) {
        let p = crate::paper::compile_paper_task(t, 1).expect("the paper task compiles");
        (Arc::new(p), Scene::paper(t, false))
    }

    #[test]
    fn a_paper_task_runs_state_by_state_through_the_master_and_the_agents() {
        let (program, scene) = task(PaperTask::Task1);
        let (o, _) = run(program.clone(), scene, 1, 1.0, 12_000).expect("runs");
        assert!(
            o.success && o.complete,
            "{:?} {:?}",
            o.faults,
            o.success_detail
        );
        let names: Vec<&str> = o.states.iter().map(|s| s.state.as_str()).collect();
        let want: Vec<&str> = program.machines[0]
            .states
            .iter()
            .map(|s| s.name.as_str())
            .collect();
        assert_eq!(names, want, "every state once, in order");
        for w in o.states.windows(2) {
            // The next state is authorized on the completion's tick and starts on
            // the next one, as in lockstep.
            assert_eq!(w[0].end_tick.map(|t| t + 1), Some(w[1].start_tick), "{w:?}");
        }
        assert!(o.states.iter().all(|s| s.outcome == "completed"));
    }

    #[test]
    fn a_step_that_times_out_holds_the_fleet_and_ends_the_run() {
        let (program, scene) = task(PaperTask::Task4);
        let mut p = (*program).clone();
        // lift-2's first state gets 1 ms per step: a step that takes longer than a
        // tick times out, as a stuck robot's would.
        for step in &mut p.machines[1].states[0].steps {
            step.timeout_ms = 1;
        }
        let (o, _) = run(Arc::new(p), scene, 1, 1.0, 12_000).expect("runs");
        assert!(!o.complete, "{:?}", o.states);
        assert_eq!(o.faults.len(), 1, "{:?}", o.faults);
        assert!(o.faults[0].starts_with("lift-2 "), "{:?}", o.faults);
        let fault_tick = o
            .states
            .iter()
            .find(|s| s.outcome.contains("timed out"))
            .and_then(|s| s.end_tick)
            .expect("the state that timed out");
        assert!(
            o.states.iter().all(|s| s.start_tick <= fault_tick),
            "nothing starts after the fault: {:?}",
            o.states
        );
        assert!(o.ticks < 12_000, "the run ended when the master stopped it");
    }
}
