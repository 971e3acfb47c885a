//! The world process: serves every robot's basic nodes over iceoryx2 and advances the
//! simulation, in lockstep with the controllers or paced by the wall clock.
//!
//! **Lockstep**: each tick the world publishes every robot's sensors, then waits until
//! every attached controller has answered that tick — and until all of them have seen
//! the same latest master decision, so a decision made at tick k takes effect for
//! every robot at tick k+1 — before stepping. The wait is bounded: a controller that
//! does not answer within `answer_timeout` is *lagging* and not waited for again until
//! it answers; a dead one (its iceoryx2 node dead) is dropped at once. Runs go as fast
//! as the controllers allow and are deterministic.
//!
//! **Real time**: ticks are paced by the wall clock (times a real-time factor); the
//! world uses whatever commands have arrived.
//!
//! In both, a robot whose controller died, or missed [`HOLD_AFTER_MISSED_TICKS`]
//! ticks, holds its motors (base stopped, lift and gripper kept): hardware-style
//! safety. So does a robot whose controller said it is done. Nothing else in the
//! world stops.
//!
//! **The world's clock** (`world/clock` on iceoryx2, read with
//! `manyhands_basic_nodes::clock::WorldClock`): the tick and robot time, published
//! every tick. A supervisor may set **breakpoints** (at most 8): the world pauses at
//! the tick k with t(k) ≤ T < t(k+1) — before the step that would pass T — says so,
//! and waits, serving its links (answers read, deaths found) but neither sensing nor
//! stepping, until released or, after the breakpoint timeout, by itself (recorded as
//! timed out). Pacing counts from the release. So a fault at robot time T means the
//! same in every clock mode.
//!
//! The run, in order ([`run`]): open the links (`link`), hold the start gate until
//! every controller is ready (`gate`), then tick — publish the world's clock and
//! pause at a due breakpoint (`breakpoint`), sense, publish, wait at the barrier
//! (`lockstep`) or until the tick is due (`pacing`), apply the commands, step —
//! and sum up (`report`, with each robot's holds as the links recorded them,
//! `holds`). Every wall-clock reading goes through the injected [`Clock`], so
//! pacing and deadlines can be driven by a mock clock.
//!
//! [`HOLD_AFTER_MISSED_TICKS`]: crate::robot::HOLD_AFTER_MISSED_TICKS

mod breakpoint;
mod gate;
mod holds;
mod link;
mod lockstep;
mod pacing;
mod report;

use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Duration;

use manyhands_basic_nodes::PortError;
use manyhands_basic_nodes::payload::clock_state;
use manyhands_shared::clock::Clock;
use serde::Serialize;

use crate::sim::{DT_S, World};
use breakpoint::WorldClockPorts;
pub use breakpoint::{BreakpointReport, BreakpointsReport};
pub use holds::HoldSpan;
use link::{Link, Ports};
use pacing::Pacer;
use report::{Metrics, TickTimes};
pub use report::{Report, RobotReport, Timing};

/// How the world's clock runs.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
#[serde(tag = "clock", rename_all = "snake_case")]
pub enum ClockMode {
    /// Advance when every controller has answered.
    Lockstep,
    /// Lockstep, and no faster than the wall clock times `rtf` (deterministic like
    /// lockstep, slow enough to watch or to talk to).
    Paced {
        /// Simulated seconds per wall second, at most.
        rtf: f64,
    },
    /// Advance with the wall clock times `rtf`.
    Realtime {
        /// Simulated seconds per wall second.
        rtf: f64,
    },
}

/// In real time, commands up to this many ticks old still drive a robot.
pub const REALTIME_COMMAND_TICKS: u64 = 3;

/// How to run.
#[derive(Debug, Clone)]
pub struct RunConfig {
    /// The run's id (iceoryx2 prefix).
    pub run: String,
    /// How the world's clock runs.
    pub mode: ClockMode,
    /// Lockstep: how long to wait for a controller's answer, at most.
    pub answer_timeout: Duration,
    /// How long to wait for every robot's controller to be ready before the first tick.
    pub start_timeout: Duration,
    /// Stop after this much simulated time.
    pub max_sim_s: f64,
    /// How long the world stays paused at a breakpoint nobody releases.
    pub breakpoint_timeout: Duration,
    /// The wall clock of pacing and deadlines.
    pub wall: Arc<dyn Clock>,
}

/// Why a run stopped when every controller had finished: the one normal end.
pub const STOPPED_FINISHED: &str = "every controller finished";
/// Why a run stopped when `stop` was set (a signal, whose name the process adds).
pub const STOPPED_REQUESTED: &str = "stop requested";

/// Runs the world until `stop` is set or `max_sim_s` passes, calling `stepped`
/// after every step (the recording).
pub fn run(
    world: &mut World,
    cfg: &RunConfig,
    stop: &Arc<AtomicBool>,
    stepped: &mut dyn FnMut(&World),
) -> Result<Report, PortError> {
    let clock: &dyn Clock = cfg.wall.as_ref();
    let ids: Vec<String> = world.robots.iter().map(|r| r.id.clone()).collect();
    let ports = Ports::open(&cfg.run, &ids)?;
    let realtime = matches!(cfg.mode, ClockMode::Realtime { .. });
    let mut link = Link::new(&ports, &cfg.run, &ids, realtime, clock)?;
    let mut world_clock = WorldClockPorts::new(ports.clock()?);

    gate::open(&mut link, world, &mut world_clock, cfg, stop)?;

    let first_tick = world.tick;
    let mut pacer = Pacer::new(cfg.mode, clock.now(), first_tick);
    let mut metrics = Metrics::new(clock.now(), first_tick);
    let max_ticks = (cfg.max_sim_s / DT_S as f64).ceil() as u64;
    let stopped = loop {
        world_clock.serve(world, clock_state::RUNNING)?;
        if world.tick - first_tick >= max_ticks {
            break "maximum simulated time reached";
        }
        if stop.load(Ordering::Relaxed) {
            break STOPPED_REQUESTED;
        }
        if link.all_finished() {
            link.hold_finished(world);
            break STOPPED_FINISHED;
        }
        let paused =
            world_clock.pause_if_due(&mut link, world, cfg.breakpoint_timeout, stop, clock)?;
        if !paused.is_zero() {
            pacer.shift(paused);
            metrics.paused(paused);
            // What the pause changed (a stop, a controller gone) is looked at first.
            continue;
        }
        let times = tick(&mut link, world, cfg, stop, &mut pacer)?;
        stepped(world);
        metrics.add(&times);
    };
    if let Err(e) = world_clock.serve(world, clock_state::ENDED) {
        tracing::warn!(error = %e, "the world's clock could not say the run ended");
    }
    let report = report::summarize(
        world,
        &mut link,
        metrics,
        clock.now(),
        stopped.into(),
        world_clock.report(),
    );
    Ok(report)
}

/// One tick: sense, publish, wait for the answers (or the wall clock), apply the
/// commands, step.
fn tick(
    link: &mut Link<'_>,
    world: &mut World,
    cfg: &RunConfig,
    stop: &AtomicBool,
    pacer: &mut Pacer,
) -> Result<TickTimes, PortError> {
    let clock: &dyn Clock = cfg.wall.as_ref();
    let tick = world.tick;
    let sense = clock.now();
    let frames = world.sense();
    let publish = clock.now();
    if !matches!(cfg.mode, ClockMode::Realtime { .. }) {
        link.clear_pending();
    }
    link.publish(&frames)?;
    let answered = match cfg.mode {
        ClockMode::Realtime { .. } => {
            if let Some(due) = pacer.due(tick) {
                link.serve_until(world, tick, due, stop)?;
            }
            None
        }
        ClockMode::Lockstep | ClockMode::Paced { .. } => {
            lockstep::barrier(link, world, tick, cfg.answer_timeout, stop, clock)?
        }
    };
    // A lagging controller is not waited for, but the world does not race ahead of
    // it either: while one lags — or holds its robot because its master is silent,
    // or every controller is dead —
    // lockstep ticks go at wall-clock pace (a frozen agent meets a world moving as
    // the real one would). Answers are still read meanwhile: a lagging controller
    // that answers this tick is waited for again from the next.
    if matches!(cfg.mode, ClockMode::Lockstep) && (link.any_lagging() || link.nobody_alive()) {
        link.serve_until(world, tick, pacer.lagging_due(), stop)?;
    }
    pacer.ticked(clock.now());
    if let (ClockMode::Paced { .. }, Some(due)) = (cfg.mode, pacer.due(tick)) {
        // Nothing to wait for but the clock; keep draining notifications.
        link.wait_until(due, stop)?;
    }
    let apply = clock.now();
    link.apply_commands(world, tick);
    world.step();
    Ok(TickTimes {
        sense,
        publish,
        answered,
        apply,
        stepped: clock.now(),
    })
}
