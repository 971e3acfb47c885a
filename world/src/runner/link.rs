//! The world's link to every robot's controller: opening each robot's basic nodes
//! and the WaitSet on their answers, reading answers and commands, watching the
//! controllers' processes, and the hold bookkeeping of each robot.

use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

use manyhands_basic_nodes::clock::ClockServer;
use manyhands_basic_nodes::config::{census, node};
use manyhands_basic_nodes::iceoryx2::prelude::*;
use manyhands_basic_nodes::payload::{Commands, SensorFrame, answer_flags, hold_reason};
use manyhands_basic_nodes::services::{attach, drain, waitset};
use manyhands_basic_nodes::{PortError, RobotNodes};
use manyhands_shared::clock::Clock;
use manyhands_shared::keys::{WORLD_NODE, agent_node, waker_node};

use super::REALTIME_COMMAND_TICKS;
use super::holds::{HoldSpan, reason_name};
use crate::liveness::Watch;
use crate::robot::HOLD_AFTER_MISSED_TICKS;
use crate::sim::World;

/// How often the run's node list is read for deaths, at most (unless forced).
const REAP_EVERY: Duration = Duration::from_millis(50);

/// The world's iceoryx2 ports: its node, every robot's nodes, and the WaitSet woken
/// by the controllers' answers.
pub(super) struct Ports {
    /// The world's node, kept open for as long as the ports.
    node: Node<ipc::Service>,
    nodes: Vec<RobotNodes>,
    waitset: WaitSet<ipc::Service>,
}

impl Ports {
    /// Opens the world's node of run `run` and robot `robots`' nodes on it.
    pub(super) fn open(run: &str, robots: &[String]) -> Result<Ports, PortError> {
        let node = node(run, WORLD_NODE)?;
        let nodes = robots
            .iter()
            .map(|r| RobotNodes::open(&node, r))
            .collect::<Result<_, _>>()?;
        let waitset = waitset()?;
        Ok(Ports {
            node,
            nodes,
            waitset,
        })
    }

    /// The world's clock's services, on the world's node.
    pub(super) fn clock(&self) -> Result<ClockServer, PortError> {
        ClockServer::open(&self.node)
    }

    /// Attaches every robot's answer listener to the WaitSet; the guards detach them.
    pub(super) fn attach(&self) -> Result<Vec<WaitSetGuard<'_, '_, ipc::Service>>, PortError> {
        self.nodes
            .iter()
            .map(|n| attach(&self.waitset, n.answered()))
            .collect()
    }
}

/// What the world knows of one robot's controller.
pub(super) struct RobotLink {
    /// It has answered since it last died.
    pub(super) attached: bool,
    /// Its process died (and no successor answered yet).
    pub(super) dead: bool,
    /// What the node list said of its processes.
    watch: Watch,
    /// It did not answer a tick in time; not waited for until it answers one.
    pub(super) lagging: bool,
    /// The last tick it answered.
    pub(super) answered: Option<u64>,
    /// The latest master decision it has seen.
    pub(super) seq: u64,
    /// Its latest answer's [`answer_flags`].
    pub(super) flags: u32,
    /// Ticks without an answer while attached.
    pub(super) missed: u64,
    /// The commands to apply at the coming step.
    pending: Option<Commands>,
    /// The newest commands it sent and the tick they are for (an answer without
    /// commands, the start gate's, leaves them).
    commands: Option<(u64, Commands)>,
    /// The last tick its commands drove the robot.
    last_good: u64,
    /// The intervals its robot's motors held.
    pub(super) holds: Vec<HoldSpan>,
}

impl RobotLink {
    fn new(robot: &str) -> RobotLink {
        RobotLink {
            attached: false,
            dead: false,
            watch: Watch::new(&agent_node(robot), &waker_node(robot)),
            lagging: false,
            answered: None,
            seq: 0,
            flags: 0,
            missed: 0,
            pending: None,
            commands: None,
            last_good: 0,
            holds: vec![HoldSpan {
                from_tick: 0,
                to_tick: None,
                reason: reason_name(hold_reason::NO_CONTROLLER),
            }],
        }
    }

    /// It said it is done.
    pub(super) fn done(&self) -> bool {
        self.flags & answer_flags::DONE != 0
    }

    /// Attached, alive and not lagging: the barrier waits for it.
    pub(super) fn waited_for(&self) -> bool {
        self.attached && !self.dead && !self.lagging
    }

    /// Ready to start (or standing by as a spare), or dead: the start gate's test.
    pub(super) fn ready_or_dead(&self) -> bool {
        self.dead
            || (self.attached && self.flags & (answer_flags::READY | answer_flags::STANDBY) != 0)
    }
}

/// The world's side of every robot's link, for one run.
pub(super) struct Link<'p> {
    ports: &'p Ports,
    /// Every robot's answer listener attached to the WaitSet, scene order.
    guards: Vec<WaitSetGuard<'p, 'p, ipc::Service>>,
    /// Per robot, scene order.
    pub(super) robots: Vec<RobotLink>,
    run: String,
    realtime: bool,
    clock: &'p dyn Clock,
    reap_at: Instant,
}

impl<'p> Link<'p> {
    /// The link over `ports` for run `run`, robots in `ids`' order: every robot's
    /// answer listener attached to the WaitSet (detached when the link drops).
    pub(super) fn new(
        ports: &'p Ports,
        run: &str,
        ids: &[String],
        realtime: bool,
        clock: &'p dyn Clock,
    ) -> Result<Link<'p>, PortError> {
        Ok(Link {
            ports,
            guards: ports.attach()?,
            robots: ids.iter().map(|id| RobotLink::new(id)).collect(),
            run: run.to_string(),
            realtime,
            clock,
            reap_at: clock.now(),
        })
    }

    /// Publishes every robot's sensor frame and notifies its controller.
    pub(super) fn publish(&self, frames: &[SensorFrame]) -> Result<(), PortError> {
        for (n, f) in self.ports.nodes.iter().zip(frames) {
            n.publish(f)?;
        }
        Ok(())
    }

    /// Waits for an answer's notification (or `d`), and drains the listeners that
    /// were notified — only those: each drain is a system call.
    pub(super) fn wait(&self, d: Duration) -> Result<(), PortError> {
        let mut drained = Ok(());
        self.ports
            .waitset
            .wait_and_process_once_with_timeout(
                |id| {
                    for (g, n) in self.guards.iter().zip(&self.ports.nodes) {
                        if id.has_event_from(g)
                            && let Err(e) = drain(n.answered())
                        {
                            drained = Err(e);
                        }
                    }
                    CallbackProgression::Continue
                },
                d,
            )
            .map_err(|e| PortError::Io {
                what: "waitset".into(),
                reason: format!("{e:?}"),
            })?;
        drained
    }

    /// Waits until `due` by the wall clock (or a stop), draining notifications
    /// meanwhile. A notification ends one wait of the WaitSet, not this one: an
    /// answer's notification still pending after its barrier (the answer was read
    /// before its notification came) would otherwise end a paced tick early.
    pub(super) fn wait_until(&self, due: Instant, stop: &AtomicBool) -> Result<(), PortError> {
        loop {
            let now = self.clock.now();
            if now >= due || stop.load(Ordering::Relaxed) {
                return Ok(());
            }
            self.wait(due - now)?;
        }
    }

    /// Reads every robot's latest answer and commands for tick `tick`.
    pub(super) fn poll(&mut self, tick: u64) -> Result<(), PortError> {
        let realtime = self.realtime;
        for (l, n) in self.robots.iter_mut().zip(&self.ports.nodes) {
            if let Some(f) = n.receive()? {
                let a = f.answer;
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
                if let Some(c) = f.commands() {
                    l.commands = Some((a.stamp.tick, *c));
                }
            }
            // Lockstep takes only the commands of this tick; real time takes the
            // newest, up to a few ticks old (a late answer still drives the robot).
            let fresh = |t: u64| {
                if realtime {
                    t.saturating_add(REALTIME_COMMAND_TICKS) >= tick
                } else {
                    t == tick
                }
            };
            if let Some((t, c)) = l.commands
                && fresh(t)
            {
                l.pending = Some(c);
            }
        }
        Ok(())
    }

    /// Reads the run's node list (at most every [`REAP_EVERY`] unless `force`) and
    /// holds the robot of every controller that died since the last look.
    pub(super) fn reap(&mut self, world: &mut World, force: bool) -> Result<(), PortError> {
        let now = self.clock.now();
        if !force && now.saturating_duration_since(self.reap_at) < REAP_EVERY {
            return Ok(());
        }
        self.reap_at = now;
        // See `crate::liveness` for when a controller counts as dead.
        let c = census(&self.run)?;
        for i in 0..self.robots.len() {
            let l = &mut self.robots[i];
            let (done, attached) = (l.done(), l.attached);
            if l.watch.look(&c, attached, done) && !l.dead {
                l.dead = true;
                l.attached = false;
                self.set_hold(world, i, hold_reason::CONTROLLER_DEAD);
            }
        }
        Ok(())
    }

    /// Until `due` (or a stop): keeps reading answers and watching for deaths.
    pub(super) fn serve_until(
        &mut self,
        world: &mut World,
        tick: u64,
        due: Instant,
        stop: &AtomicBool,
    ) -> Result<(), PortError> {
        loop {
            self.poll(tick)?;
            self.reap(world, false)?;
            let now = self.clock.now();
            if now >= due || stop.load(Ordering::Relaxed) {
                return Ok(());
            }
            self.wait((due - now).min(Duration::from_millis(5)))?;
        }
    }

    /// Puts robot `i`'s motors in hold for `reason` (or lifts the hold), recording
    /// the interval.
    pub(super) fn set_hold(&mut self, world: &mut World, i: usize, reason: u8) {
        let current = world.robots[i].hold;
        if current == reason {
            return;
        }
        let tick = world.tick;
        let holds = &mut self.robots[i].holds;
        if current != hold_reason::NONE
            && let Some(h) = holds.last_mut()
            && h.to_tick.is_none()
        {
            h.to_tick = Some(tick);
        }
        if reason != hold_reason::NONE {
            holds.push(HoldSpan {
                from_tick: tick,
                to_tick: None,
                reason: reason_name(reason),
            });
        }
        world.set_hold(i, reason);
    }

    /// Forgets the commands not yet applied (lockstep: only a tick's own count).
    pub(super) fn clear_pending(&mut self) {
        for l in &mut self.robots {
            l.pending = None;
        }
    }

    /// Whether a controller lags (attached, alive, and late), or holds its robot
    /// because its master is silent: either way the world must not race ahead.
    pub(super) fn any_lagging(&self) -> bool {
        self.robots.iter().any(|l| {
            l.attached
                && !l.dead
                && (l.lagging
                    || l.flags & manyhands_basic_nodes::payload::answer_flags::MASTER_LOST != 0)
        })
    }

    /// Whether controllers died and none is left alive: nobody answers, so the
    /// lockstep world goes at the wall clock's pace until one is back, as the real
    /// one would, rather than racing through its simulated time (to its end, before
    /// the master had decided what the deaths mean).
    pub(super) fn nobody_alive(&self) -> bool {
        self.robots.iter().any(|l| l.dead) && self.robots.iter().all(|l| l.dead || !l.attached)
    }

    /// Holds the robot of every controller that said it is done (the run's last
    /// tick: the record shows each held where its controller left it).
    pub(super) fn hold_finished(&mut self, world: &mut World) {
        for i in 0..self.robots.len() {
            if self.robots[i].done() {
                self.robots[i].pending = None;
                self.set_hold(world, i, hold_reason::CONTROLLER_DONE);
            }
        }
    }

    /// The run is over once a controller says so and every other has too, or is gone.
    pub(super) fn all_finished(&self) -> bool {
        self.robots.iter().any(RobotLink::done)
            && self
                .robots
                .iter()
                .all(|l| l.done() || l.dead || !l.attached)
    }

    /// Gives every robot the commands its controller sent for tick `tick`, or holds
    /// it: done means done, dead means held, and a silent controller's robot holds
    /// after [`HOLD_AFTER_MISSED_TICKS`].
    pub(super) fn apply_commands(&mut self, world: &mut World, tick: u64) {
        for i in 0..self.robots.len() {
            if self.robots[i].done() {
                // Done means done: no command after the controller's last answer moves
                // the robot again.
                self.robots[i].pending = None;
                self.set_hold(world, i, hold_reason::CONTROLLER_DONE);
                continue;
            }
            let l = &mut self.robots[i];
            match l.pending.take() {
                Some(c) if !l.dead => {
                    l.last_good = tick;
                    self.set_hold(world, i, hold_reason::NONE);
                    world.command(i, &c);
                }
                _ => {
                    if l.attached && !l.dead {
                        l.missed += 1;
                        if tick.saturating_sub(l.last_good) >= HOLD_AFTER_MISSED_TICKS {
                            self.set_hold(world, i, hold_reason::CONTROLLER_SILENT);
                        }
                    }
                }
            }
        }
    }
}
