//! Faults applied: the master's authorizations and the robots' reports watched (a
//! fault may wait for a robot's state to begin, and counts from its start in robot
//! time), then, when one is due, a process signalled or a robot's link cut, healed
//! or a stopped process continued.

use std::sync::mpsc::channel;
use std::time::{Duration, Instant};

use anyhow::{Context, Result};
use nix::sys::signal::Signal as NixSignal;
use serde_json::json;

use manyhands_fleet_bus::Role;
use manyhands_shared::keys::FleetKeys;
use manyhands_shared::protocol::{Decision, DecisionKind, Report, ReportKind};
use manyhands_shared::runtime::{ClockMode, Signal};

use super::Supervisor;
use super::faults::{Due, nix_signal};
use crate::manifest::FaultSpec;

/// How long the supervisor waits for the master's decisions to be watched before
/// it starts the agents, when a fault waits for a state.
const WATCH_BEFORE_AGENTS: Duration = Duration::from_secs(20);

impl Supervisor {
    /// Opens the zenoh session that watches decisions, once the master listens.
    pub(super) fn watch_decisions(&mut self) {
        if self.decisions.is_some() || !self.faults.wants_states() {
            return;
        }
        // Tried now and then, briefly: the master may not listen yet, and the
        // supervisor's loop must go on meanwhile.
        if self
            .watch_tried
            .is_some_and(|t| t.elapsed() < Duration::from_millis(500))
        {
            return;
        }
        self.watch_tried = Some(Instant::now());
        let Ok(session) = manyhands_fleet_bus::open_within(
            &Role::Client {
                connect: vec![self.endpoint.clone()],
            },
            &self.own_security,
            Duration::from_millis(200),
        ) else {
            return;
        };
        let (tx, rx) = channel();
        let keys = FleetKeys::new(&self.plan.run);
        let reports_tx = tx.clone();
        let reports = manyhands_fleet_bus::subscribe::<Report, _>(
            &session,
            &keys.reports(),
            move |_, _, m| {
                if let Ok(r) = m {
                    let _ = reports_tx.send(Heard::Report(r));
                }
            },
        )
        .is_ok();
        let ok = reports
            && manyhands_fleet_bus::subscribe::<Decision, _>(
                &session,
                &keys.decision(),
                move |_, _, m| {
                    if let Ok(d) = m {
                        let _ = tx.send(Heard::Decision(d));
                    }
                },
            )
            .is_ok();
        if ok {
            self.decisions = Some((session, rx));
        }
    }

    /// Before the agents start: waits (at most [`WATCH_BEFORE_AGENTS`]) until the
    /// decisions are watched, when a fault waits for a state. A master that never
    /// listens is found out by the run itself; the fault then fires when its
    /// state is seen, if it is.
    pub(super) fn watch_before_agents(&mut self) {
        let deadline = Instant::now() + WATCH_BEFORE_AGENTS;
        while self.faults.wants_states() && self.decisions.is_none() && Instant::now() < deadline {
            self.watch_tried = None;
            self.watch_decisions();
            if self.decisions.is_none() {
                // The master is still starting (or already gone).
                let master = self.index("master");
                if master
                    .and_then(|i| self.procs[i].proc.as_mut())
                    .is_none_or(|p| p.poll().is_some())
                {
                    return;
                }
                std::thread::sleep(Duration::from_millis(20));
            }
        }
        if self.faults.wants_states() && self.decisions.is_none() {
            tracing::warn!(waited = ?WATCH_BEFORE_AGENTS, "the master's decisions are not watched yet: a fault in a state may miss it");
        }
    }

    /// States that began, from the master's authorizations: faults in them start
    /// their clocks.
    pub(super) fn on_decisions(&mut self) {
        let mut next = self.heard_early.take();
        let Some((_, rx)) = &self.decisions else {
            return;
        };
        let mut begun = Vec::new();
        let mut started = Vec::new();
        while let Some(h) = next.take().or_else(|| rx.try_recv().ok()) {
            match h {
                Heard::Decision(d) => {
                    if let DecisionKind::Authorize(list) = &d.kind {
                        for a in list {
                            if let Some(n) = self.plan.program.state_name(a.slot, a.state) {
                                begun.push((a.robot.clone(), n.to_string()));
                            }
                        }
                    }
                }
                Heard::Report(r) => {
                    if let ReportKind::StateStarted { slot, state, .. } = r.kind
                        && let Some(n) = self.plan.program.state_name(slot, state)
                    {
                        started.push((r.robot, n.to_string(), r.time_ns));
                    }
                }
            }
        }
        if !begun.is_empty() {
            let now_ns = self.clock.now_ns().unwrap_or(0);
            for (robot, state) in begun {
                tracing::debug!(%robot, %state, "state authorized (fault triggers)");
                self.faults.state_began(&robot, &state, now_ns);
            }
        }
        for (robot, state, at_ns) in started {
            tracing::debug!(%robot, %state, at_ns, "state started (fault triggers)");
            self.faults.state_started_at(&robot, &state, at_ns);
        }
    }

    /// Applies what is due on the robot's clock and the wall clock.
    pub(super) fn inject(&mut self) -> Result<()> {
        let paused = self.clock.paused_at();
        let robot_ns = paused.or_else(|| self.clock.now_ns());
        let breakpoints = self.plan.manifest.clock != ClockMode::Realtime;
        let due = self
            .faults
            .due(robot_ns, Instant::now(), self.clock.as_mut(), breakpoints);
        for d in due {
            match d {
                Due::Inject(i) => {
                    let p = self.faults.pending[i].clone();
                    self.apply(&p.spec, p.origin.name(), p.fired_ns)?;
                }
                Due::Heal(robot) => {
                    if let Some(l) = self.links.get(&robot) {
                        l.set_cut(false);
                    }
                    self.record("healed", json!({"robot": robot}));
                }
                Due::Continue(name) => {
                    if let Some(i) = self.index(&name) {
                        if let Some(p) = &self.procs[i].proc {
                            p.signal(NixSignal::SIGCONT);
                        }
                        self.procs[i].stopped = false;
                    }
                    self.record("continued", json!({"process": name}));
                }
            }
        }
        if paused.is_some() {
            self.clock.release();
        }
        Ok(())
    }

    fn apply(&mut self, f: &FaultSpec, origin: &str, robot_ns: Option<u64>) -> Result<()> {
        let robot_s = robot_ns.map(|n| n as f64 / 1e9);
        if let Some(secs) = f.partition_s {
            let robot = f.target.to_string();
            let link = self.links.get(&robot).with_context(|| {
                format!("robot {robot} has no link of its own to cut (partitions work on one host, where each agent reaches the master through the launcher)")
            })?;
            link.set_cut(true);
            self.faults.partitioned(&robot, Instant::now(), secs);
            self.record(
                "partitioned",
                json!({"robot": robot, "for_s": secs, "origin": origin, "robot_time_s": robot_s}),
            );
            return Ok(());
        }
        let sig = f.signal.context("fault without a signal")?;
        let name = f.target.process();
        let i = self
            .index(&name)
            .with_context(|| format!("no process {name}"))?;
        let pid = self.procs[i].pid();
        if let Some(p) = &self.procs[i].proc {
            p.signal(nix_signal(sig));
        }
        if sig == Signal::Stop {
            self.procs[i].stopped = true;
            if let Some(r) = f.resume_after_s {
                self.faults.frozen(&name, Instant::now(), r);
            }
        }
        self.record("signalled", json!({"process": name, "signal": sig, "pid": pid, "origin": origin, "in_state": f.in_state, "robot_time_s": robot_s}));
        Ok(())
    }
}

impl super::Supervisor {
    /// Waits up to `d` for the bus to say something the fault triggers follow (an
    /// authorization, a state begun), so the loop acts on it at once: in lockstep
    /// the world runs a second of robot time in a few milliseconds, and a fault
    /// `after_s` into a state must not wait for the loop's next turn.
    pub(super) fn wait_heard(&mut self, d: Duration) {
        match &self.decisions {
            Some((_, rx)) if self.heard_early.is_none() => {
                self.heard_early = rx.recv_timeout(d).ok();
            }
            _ => std::thread::sleep(d),
        }
    }
}

/// What the supervisor's session hears: authorizations (a state about to begin) and
/// reports (a state begun, at its robot time).
pub(super) enum Heard {
    Decision(Decision),
    Report(Report),
}
