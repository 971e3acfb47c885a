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

use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

use manyhands_basic_nodes::config::{census, node};
use manyhands_basic_nodes::iceoryx2::prelude::*;
use manyhands_basic_nodes::payload::{
    BaseCommand, CommandFrame, GATE_TICK, GripperCommand, LiftCommand, answer_flags, hold_reason,
};
use manyhands_basic_nodes::services::drain;
use manyhands_basic_nodes::{PortError, RobotNodes};
use manyhands_shared::keys::{WORLD_NODE, agent_node, waker_node};
use serde::Serialize;

use crate::liveness::Watch;
use crate::robot::HOLD_AFTER_MISSED_TICKS;
use crate::sim::{DT_S, World};

/// How the world's clock runs.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
#[serde(tag = "clock", rename_all = "snake_case")]
pub enum Clock {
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
    /// The clock.
    pub clock: Clock,
    /// Lockstep: how long to wait for a controller's answer, at most.
    pub answer_timeout: Duration,
    /// How long to wait for every robot's controller to be ready before the first tick.
    pub start_timeout: Duration,
    /// Stop after this much simulated time.
    pub max_sim_s: f64,
}

/// One interval during which a robot's motors held.
#[derive(Debug, Clone, Serialize)]
pub struct HoldSpan {
    /// First tick held.
    pub from_tick: u64,
    /// First tick no longer held (None: still held at the end).
    pub to_tick: Option<u64>,
    /// Why ([`hold_reason`]).
    pub reason: &'static str,
}

/// Per robot, what the world saw of its controller.
#[derive(Debug, Clone, Serialize)]
pub struct RobotReport {
    /// Robot id.
    pub id: String,
    /// Commands refused or clamped.
    pub rejected_commands: u32,
    /// Ticks without an answer while attached.
    pub missed_ticks: u64,
    /// Times the motors held.
    pub holds: Vec<HoldSpan>,
}

/// Where the time of a run went.
#[derive(Debug, Clone, Serialize)]
pub struct Timing {
    /// Ticks simulated.
    pub ticks: u64,
    /// Wall time of the ticking, seconds.
    pub wall_s: f64,
    /// Simulated time, seconds.
    pub sim_s: f64,
    /// Ticks per wall second.
    pub ticks_per_s: f64,
    /// Simulated seconds per wall second.
    pub real_time_factor: f64,
    /// Share of tick time in physics (sensing and stepping).
    pub physics_share: f64,
    /// Share of tick time in IPC and waiting for controllers.
    pub ipc_share: f64,
    /// Per tick, from publishing the sensors to having every controller's answer
    /// (lockstep and paced clocks, ticks every controller answered in time: the
    /// control loop's round trip through the agents), µs: median.
    pub tick_round_trip_p50_us: f64,
    /// The same, 99th percentile.
    pub tick_round_trip_p99_us: f64,
}

/// What a run of the world process produced.
#[derive(Debug, Clone, Serialize)]
pub struct Report {
    /// Per robot.
    pub robots: Vec<RobotReport>,
    /// Timing.
    pub timing: Timing,
    /// Why the run stopped.
    pub stopped: String,
}

struct Link {
    attached: bool,
    dead: bool,
    /// What the node list said of its processes.
    watch: Watch,
    lagging: bool,
    answered: Option<u64>,
    seq: u64,
    flags: u32,
    missed: u64,
    pending: Option<CommandFrame>,
    /// The newest command of each motor: a controller publishes them one by one, and
    /// a poll between two of them must not lose the first.
    parts: (
        Option<BaseCommand>,
        Option<LiftCommand>,
        Option<GripperCommand>,
    ),
    last_good: u64,
    holds: Vec<HoldSpan>,
}

fn reason_name(r: u8) -> &'static str {
    match r {
        hold_reason::NO_CONTROLLER => "no controller",
        hold_reason::STARTING => "starting",
        hold_reason::CONTROLLER_DEAD => "controller dead",
        hold_reason::CONTROLLER_SILENT => "controller silent",
        hold_reason::CONTROLLER_DONE => "controller finished",
        _ => "none",
    }
}

fn set_hold(world: &mut World, links: &mut [Link], i: usize, reason: u8) {
    let current = world.robots[i].hold;
    if current == reason {
        return;
    }
    let tick = world.tick;
    if current != hold_reason::NONE
        && let Some(h) = links[i].holds.last_mut()
        && h.to_tick.is_none()
    {
        h.to_tick = Some(tick);
    }
    if reason != hold_reason::NONE {
        links[i].holds.push(HoldSpan {
            from_tick: tick,
            to_tick: None,
            reason: reason_name(reason),
        });
    }
    world.set_hold(i, reason);
}

/// Runs the world until `stop` is set or `max_sim_s` passes.
pub fn run(
    world: &mut World,
    cfg: &RunConfig,
    stop: &Arc<AtomicBool>,
) -> Result<Report, PortError> {
    let realtime = matches!(cfg.clock, Clock::Realtime { .. });
    let node = node(&cfg.run, WORLD_NODE)?;
    let nodes: Vec<RobotNodes> = world
        .robots
        .iter()
        .map(|r| RobotNodes::open(&node, &r.id))
        .collect::<Result<_, _>>()?;
    let mut links: Vec<Link> = world
        .robots
        .iter()
        .map(|r| {
            Ok(Link {
                attached: false,
                dead: false,
                watch: Watch::new(&agent_node(&r.id), &waker_node(&r.id)),
                lagging: false,
                answered: None,
                seq: 0,
                flags: 0,
                missed: 0,
                pending: None,
                parts: (None, None, None),
                last_good: 0,
                holds: vec![HoldSpan {
                    from_tick: 0,
                    to_tick: None,
                    reason: reason_name(hold_reason::NO_CONTROLLER),
                }],
            })
        })
        .collect::<Result<_, PortError>>()?;
    let waitset = WaitSetBuilder::new()
        .signal_handling_mode(SignalHandlingMode::Disabled)
        .create::<ipc::Service>()
        .map_err(|e| PortError::Open {
            what: "waitset".into(),
            reason: format!("{e:?}"),
        })?;
    let mut guards = Vec::new();
    for n in &nodes {
        guards.push(
            waitset
                .attach_notification(n.answered())
                .map_err(|e| PortError::Open {
                    what: "waitset attach".into(),
                    reason: format!("{e:?}"),
                })?,
        );
    }

    let mut reap_at = Instant::now();
    // Reads every robot's latest answer and commands; returns whether anything came.
    let poll = |links: &mut [Link], tick: u64| -> Result<(), PortError> {
        for (l, n) in links.iter_mut().zip(&nodes) {
            drain(n.answered())?;
            let rx = n.receive()?;
            if let Some(a) = rx.answer {
                if !l.attached || l.dead {
                    l.attached = true;
                    l.dead = false;
                }
                l.flags = a.flags;
                l.seq = l.seq.max(a.decision_seq);
                if a.stamp.tick == tick {
                    l.answered = Some(tick);
                    l.lagging = false;
                }
            }
            // Lockstep takes only the commands of this tick; real time takes the
            // newest, up to a few ticks old (a late answer still drives the robot).
            let fresh = |t: u64| {
                if realtime {
                    t + REALTIME_COMMAND_TICKS >= tick
                } else {
                    t == tick
                }
            };
            if let Some(b) = rx.base {
                l.parts.0 = Some(b);
            }
            if let Some(li) = rx.lift {
                l.parts.1 = Some(li);
            }
            if let Some(g) = rx.gripper {
                l.parts.2 = Some(g);
            }
            if let (Some(b), Some(li), Some(g)) = l.parts
                && fresh(b.stamp.tick)
                && li.stamp.tick == b.stamp.tick
                && g.stamp.tick == b.stamp.tick
            {
                l.pending = Some(CommandFrame {
                    base: b,
                    lift: li,
                    gripper: g,
                });
            }
        }
        Ok(())
    };
    let reap = |links: &mut [Link],
                world: &mut World,
                force: bool,
                reap_at: &mut Instant|
     -> Result<(), PortError> {
        if !force && reap_at.elapsed() < Duration::from_millis(50) {
            return Ok(());
        }
        *reap_at = Instant::now();
        // See `crate::liveness` for when a controller counts as dead.
        let c = census(&cfg.run)?;
        for i in 0..links.len() {
            let done = links[i].flags & answer_flags::DONE != 0;
            let attached = links[i].attached;
            if links[i].watch.look(&c, attached, done) && !links[i].dead {
                links[i].dead = true;
                links[i].attached = false;
                set_hold(world, links, i, hold_reason::CONTROLLER_DEAD);
            }
        }
        Ok(())
    };
    let wait = |d: Duration| -> Result<(), PortError> {
        waitset
            .wait_and_process_once_with_timeout(|_| CallbackProgression::Continue, d)
            .map(|_| ())
            .map_err(|e| PortError::Io {
                what: "waitset".into(),
                reason: format!("{e:?}"),
            })
    };
    // Until `due` (or a stop): keep reading answers and watching for deaths.
    let pace_until = |links: &mut [Link],
                      world: &mut World,
                      reap_at: &mut Instant,
                      tick: u64,
                      due: Instant|
     -> Result<(), PortError> {
        loop {
            poll(links, tick)?;
            reap(links, world, false, reap_at)?;
            let now = Instant::now();
            if now >= due || stop.load(Ordering::Relaxed) {
                return Ok(());
            }
            wait((due - now).min(Duration::from_millis(5)))?;
        }
    };

    // Start gate: tick 0's sensors until every robot's controller is ready.
    let gate = Instant::now();
    // Sensed once: sensing draws sensor noise, and how long the gate lasts must not
    // change the run. The frames say `starting`: controllers answer them with flags
    // only, and take the first real tick as their first.
    for i in 0..links.len() {
        set_hold(world, &mut links, i, hold_reason::STARTING);
    }
    let mut frames = world.sense();
    for f in &mut frames {
        f.set_stamp(manyhands_basic_nodes::payload::Stamp {
            tick: GATE_TICK,
            time_ns: 0,
        });
    }
    loop {
        for (n, f) in nodes.iter().zip(&frames) {
            n.publish(f)?;
        }
        wait(Duration::from_millis(20))?;
        poll(&mut links, world.tick)?;
        // A controller that died at the gate does not hold the others back: its
        // robot holds, as after any death.
        reap(&mut links, world, false, &mut reap_at)?;
        let ready = links.iter().all(|l| {
            l.dead || (l.attached && l.flags & (answer_flags::READY | answer_flags::STANDBY) != 0)
        });
        if ready || stop.load(Ordering::Relaxed) {
            tracing::info!(run = %cfg.run, waited_ms = gate.elapsed().as_millis() as u64, flags = ?links.iter().map(|l| l.flags).collect::<Vec<_>>(), "every controller ready: first tick");
            break;
        }
        if gate.elapsed() > cfg.start_timeout {
            let missing: Vec<&str> = world
                .robots
                .iter()
                .zip(&links)
                .filter(|(_, l)| {
                    !(l.dead
                        || (l.attached
                            && l.flags & (answer_flags::READY | answer_flags::STANDBY) != 0))
                })
                .map(|(r, _)| r.id.as_str())
                .collect();
            return Err(PortError::Io {
                what: "start".into(),
                reason: format!(
                    "no ready controller within {:?} for: {}",
                    cfg.start_timeout,
                    missing.join(", ")
                ),
            });
        }
    }
    for i in 0..links.len() {
        if !links[i].dead {
            set_hold(world, &mut links, i, hold_reason::NONE);
        }
    }

    let started = Instant::now();
    let (mut physics_ns, mut ipc_ns) = (0u128, 0u128);
    let max_ticks = (cfg.max_sim_s / DT_S as f64).ceil() as u64;
    let mut stopped = "maximum simulated time reached".to_string();
    let first_tick = world.tick;
    let mut prev_tick_at = Instant::now();
    let mut round_trips_ns: Vec<u64> = Vec::new();
    while world.tick - first_tick < max_ticks {
        if stop.load(Ordering::Relaxed) {
            stopped = "stop requested".into();
            break;
        }
        // The run is over once a controller says so and every other has too, or is gone.
        if links.iter().any(|l| l.flags & answer_flags::DONE != 0)
            && links
                .iter()
                .all(|l| l.flags & answer_flags::DONE != 0 || l.dead || !l.attached)
        {
            stopped = "every controller finished".into();
            break;
        }
        let tick = world.tick;
        let mut answered_at: Option<Instant> = None;
        let t0 = Instant::now();
        let frames = world.sense();
        let t1 = Instant::now();
        if !realtime {
            for l in links.iter_mut() {
                l.pending = None;
            }
        }
        for (n, f) in nodes.iter().zip(&frames) {
            n.publish(f)?;
        }
        match cfg.clock {
            Clock::Lockstep | Clock::Paced { .. } => {
                let deadline = Instant::now() + cfg.answer_timeout;
                loop {
                    poll(&mut links, tick)?;
                    reap(&mut links, world, false, &mut reap_at)?;
                    let waiting: Vec<&Link> = links
                        .iter()
                        .filter(|l| l.attached && !l.dead && !l.lagging)
                        .collect();
                    let all_answered = waiting.iter().all(|l| l.answered == Some(tick));
                    let max_seq = waiting.iter().map(|l| l.seq).max().unwrap_or(0);
                    let agreed = waiting.iter().all(|l| l.seq == max_seq);
                    let awaiting = waiting
                        .iter()
                        .any(|l| l.flags & answer_flags::AWAITING != 0);
                    if all_answered && agreed && !awaiting {
                        answered_at = Some(Instant::now());
                        break;
                    }
                    if Instant::now() >= deadline {
                        for l in links.iter_mut() {
                            if l.attached && !l.dead && l.answered != Some(tick) {
                                l.lagging = true;
                            }
                        }
                        reap(&mut links, world, true, &mut reap_at)?;
                        break;
                    }
                    if stop.load(Ordering::Relaxed) {
                        break;
                    }
                    wait(
                        Duration::from_millis(5)
                            .min(deadline.saturating_duration_since(Instant::now())),
                    )?;
                }
            }
            Clock::Realtime { rtf } => {
                let due = started
                    + Duration::from_secs_f64(
                        (tick - first_tick + 1) as f64 * DT_S as f64 / rtf.max(1e-3),
                    );
                pace_until(&mut links, world, &mut reap_at, tick, due)?;
            }
        }
        // A lagging controller is not waited for, but the world does not race ahead
        // of it either: while one lags, lockstep ticks go at wall-clock pace (a
        // frozen agent meets a world moving as the real one would).
        if matches!(cfg.clock, Clock::Lockstep)
            && links.iter().any(|l| l.attached && !l.dead && l.lagging)
        {
            // Answers are still read meanwhile: a lagging controller that answers
            // this tick is waited for again from the next one.
            let due = prev_tick_at + Duration::from_secs_f64(DT_S as f64);
            pace_until(&mut links, world, &mut reap_at, tick, due)?;
        }
        prev_tick_at = Instant::now();
        if let Clock::Paced { rtf } = cfg.clock {
            let due = started
                + Duration::from_secs_f64(
                    (tick - first_tick + 1) as f64 * DT_S as f64 / rtf.max(1e-3),
                );
            let now = Instant::now();
            if now < due {
                // Nothing to wait for but the clock; keep draining notifications.
                wait(due - now)?;
            }
        }
        let t2 = Instant::now();
        for i in 0..links.len() {
            if links[i].flags & answer_flags::DONE != 0 {
                // Done means done: no command after the controller's last answer moves
                // the robot again.
                links[i].pending = None;
                set_hold(world, &mut links, i, hold_reason::CONTROLLER_DONE);
                continue;
            }
            match links[i].pending.take() {
                Some(c) if !links[i].dead => {
                    links[i].last_good = tick;
                    set_hold(world, &mut links, i, hold_reason::NONE);
                    world.command(i, &c);
                }
                _ => {
                    if links[i].attached && !links[i].dead {
                        links[i].missed += 1;
                        if tick.saturating_sub(links[i].last_good) >= HOLD_AFTER_MISSED_TICKS {
                            set_hold(world, &mut links, i, hold_reason::CONTROLLER_SILENT);
                        }
                    }
                }
            }
        }
        world.step();
        let t3 = Instant::now();
        physics_ns += (t1 - t0).as_nanos() + (t3 - t2).as_nanos();
        ipc_ns += (t2 - t1).as_nanos();
        // The control loop's round trip: only ticks every controller answered in
        // time, without the clock's pacing.
        if let Some(a) = answered_at {
            round_trips_ns.push((a - t1).as_nanos() as u64);
        }
    }
    let wall_s = started.elapsed().as_secs_f64();
    let ticks = world.tick - first_tick;
    let total = (physics_ns + ipc_ns).max(1) as f64;
    let sim_s = ticks as f64 * DT_S as f64;
    let end = world.tick;
    let robots = world
        .robots
        .iter()
        .zip(links.iter_mut())
        .map(|(r, l)| {
            for h in &mut l.holds {
                if h.to_tick.is_none() && r.hold == hold_reason::NONE {
                    h.to_tick = Some(end);
                }
            }
            RobotReport {
                id: r.id.clone(),
                rejected_commands: r.rejected,
                missed_ticks: l.missed,
                holds: l.holds.clone(),
            }
        })
        .collect();
    drop(guards);
    Ok(Report {
        robots,
        timing: Timing {
            ticks,
            wall_s,
            sim_s,
            ticks_per_s: ticks as f64 / wall_s.max(1e-9),
            real_time_factor: sim_s / wall_s.max(1e-9),
            physics_share: physics_ns as f64 / total,
            ipc_share: ipc_ns as f64 / total,
            tick_round_trip_p50_us: percentile_us(&mut round_trips_ns, 0.50),
            tick_round_trip_p99_us: percentile_us(&mut round_trips_ns, 0.99),
        },
        stopped,
    })
}

/// The `q` quantile of `ns`, in µs (0 when empty).
fn percentile_us(ns: &mut [u64], q: f64) -> f64 {
    if ns.is_empty() {
        return 0.0;
    }
    ns.sort_unstable();
    let i = ((ns.len() - 1) as f64 * q).round() as usize;
    ns[i] as f64 / 1e3
}
