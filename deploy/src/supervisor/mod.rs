//! The supervisor: starts a fleet as the manifest places it — the world, the master,
//! one agent per robot, on this machine or in network namespaces standing in for
//! hosts — restarts processes by their policies, injects the manifest's and the
//! operator's faults on the robot's clock, answers `fleet status/kill/partition/down`
//! on a Unix socket in the run directory, and ends with everything stopped and
//! cleaned up, saying truly what ended the run.
//!
//! - [`launch`]: the checks before anything starts, where each process runs and
//!   finds its files (its command line is [`crate::argv`]'s);
//! - `restart`: supervised processes and their restart policies;
//! - `faults`: faults waiting for their moment on the world's clock;
//! - `inject`: the master's authorizations and the robots' reports watched, due
//!   faults applied;
//! - [`control`]: the control socket's typed requests and answers;
//! - `usage`: CPU and memory per process, from `/proc`.
//!
//! On one host each agent reaches the master through a [`Link`] the supervisor
//! owns, so a partition cuts exactly one robot off the bus.

pub mod control;
mod faults;
mod inject;
pub mod launch;
mod restart;
mod usage;

use std::collections::BTreeMap;
use std::sync::mpsc::Receiver;
use std::time::{Duration, Instant};

use anyhow::{Context, Result};
use nix::sys::signal::Signal as NixSignal;
use serde_json::{Value, json};

use manyhands_shared::runtime::FaultTarget;

use crate::proxy::Link;

pub use control::{Request, Response, request, socket_path};
pub use launch::{Plan, stop_reason_path};
pub use restart::describe;
pub use usage::usage_of;

use control::ControlSocket;
use faults::{Faults, RobotClock, WallClock};
use inject::Heard;
use restart::{Exit, Supervised};

/// Why the supervisor's loop ended.
#[derive(Debug, Clone, PartialEq)]
pub enum End {
    /// The master ended the run (completed or aborted) and exited with this code.
    MasterDone(Option<i32>),
    /// `fleet down`.
    Down,
    /// The world died: the robots' simulation is gone.
    WorldDied(String),
    /// The master exited and its restart policy gives up.
    MasterGaveUp(String),
    /// The run took too long.
    TimedOut(Duration),
    /// The launcher was asked to stop by a signal (Ctrl-C: SIGINT; SIGTERM): an
    /// operator's stop.
    Interrupted(NixSignal),
}

impl End {
    /// In words: what the run's result says ended it.
    pub fn reason(&self) -> String {
        match self {
            End::MasterDone(_) => "the master ended the run".into(),
            End::Down => "stopped by the operator (fleet down)".into(),
            End::WorldDied(exit) => format!("the world {exit}: the robots' simulation is gone"),
            End::MasterGaveUp(exit) => {
                format!("the master {exit} and its restart policy gives up")
            }
            End::TimedOut(t) => format!("the run did not finish within {} s", t.as_secs_f64()),
            End::Interrupted(sig) => format!("stopped by the operator ({})", sig.as_str()),
        }
    }

    /// The exit status `fleet run`/`fleet up` ends with for this end, when it is
    /// not the run's own outcome: 128 + the signal's number for an operator's
    /// signal (130 for Ctrl-C, 143 for SIGTERM).
    pub fn exit_status(&self) -> Option<u8> {
        match self {
            End::Interrupted(sig) => Some(manyhands_telemetry::signals::exit_status(*sig)),
            _ => None,
        }
    }

    /// As `result.json`'s `ended`.
    pub fn json(&self) -> Value {
        match self {
            End::MasterDone(code) => json!({"by": "master", "exit": code}),
            End::Down => json!({"by": "fleet down", "why": self.reason()}),
            End::WorldDied(_) => json!({"by": "world", "why": self.reason()}),
            End::MasterGaveUp(_) => json!({"by": "master died", "why": self.reason()}),
            End::TimedOut(_) => json!({"by": "timeout", "why": self.reason()}),
            End::Interrupted(sig) => {
                json!({"by": "operator", "signal": sig.as_str(), "why": self.reason()})
            }
        }
    }
}

/// Why the world stopped, as its `world-result.json` says (None: it wrote none).
fn world_stopped(dir: &std::path::Path) -> Option<String> {
    let bytes = std::fs::read(dir.join("world").join("world-result.json")).ok()?;
    let v: Value = serde_json::from_slice(&bytes).ok()?;
    v["stopped"].as_str().map(str::to_string)
}

/// The master's exit code when it ended a run that did not complete (aborted, or
/// stopped): not 2, which is a usage error.
pub const MASTER_EXIT_NOT_COMPLETED: i32 = 4;

/// A running, supervised fleet.
pub struct Supervisor {
    /// The plan.
    pub plan: Plan,
    /// The master's endpoint.
    pub endpoint: String,
    procs: Vec<Supervised>,
    links: BTreeMap<String, Link>,
    faults: Faults,
    clock: Box<dyn RobotClock>,
    /// How the bus is secured: the pki directory (None: insecure).
    pki: Option<std::path::PathBuf>,
    /// How the launcher's own session (fault triggers) is secured.
    own_security: manyhands_fleet_bus::Security,
    /// What the supervisor did: restarts, injections, decisions it saw.
    pub events: Vec<Value>,
    /// Faults of the run's processes it saw (the master's deaths among them).
    pub process_faults: Vec<String>,
    started: Instant,
    control: Option<ControlSocket>,
    decisions: Option<(manyhands_fleet_bus::zenoh::Session, Receiver<Heard>)>,
    /// What [`Supervisor::wait_heard`] woke on, for `on_decisions`.
    heard_early: Option<Heard>,
    watch_tried: Option<Instant>,
    env: Vec<(String, String)>,
    /// What the processes left in shared memory (removed at shutdown).
    pub leftovers: Vec<String>,
    down: bool,
    sampled_at: Instant,
    /// Set by the launcher's SIGINT/SIGTERM handler: the operator's stop.
    interrupt: Option<std::sync::Arc<std::sync::atomic::AtomicBool>>,
}

impl std::fmt::Debug for Supervisor {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Supervisor")
            .field("run", &self.plan.run)
            .field("endpoint", &self.endpoint)
            .finish_non_exhaustive()
    }
}

impl Supervisor {
    /// Starts everything. Checks first what can fail before anything runs (hosts
    /// that do not answer, a port in use), so a refused launch leaves nothing
    /// running.
    pub fn launch(plan: Plan) -> Result<Supervisor> {
        let at = launch::check(&plan)?;
        let endpoint = at.endpoint();
        let dir = plan.dir.clone();
        std::fs::create_dir_all(dir.join("logs"))
            .with_context(|| format!("cannot create {}", dir.display()))?;
        let control = ControlSocket::bind(&dir)?;
        let scene_path = dir.join("scene.toml");
        let catalog_path = dir.join("catalog.toml");
        manyhands_shared::fsutil::write_atomic(&scene_path, plan.scene.to_toml().as_bytes())?;
        manyhands_shared::fsutil::write_atomic(&catalog_path, plan.catalog.to_toml().as_bytes())?;
        let env = vec![
            (
                "MANYHANDS_LOG".to_string(),
                manyhands_telemetry::process_filter(),
            ),
            (
                manyhands_telemetry::TRACE_DIR_ENV.to_string(),
                dir.join("trace").display().to_string(),
            ),
        ];
        let files = launch::files(&plan, &at, &scene_path, &catalog_path);
        let fleet = plan.fleet();
        let mut procs = vec![
            launch::supervised(&plan, crate::argv::world(fleet, &files)),
            launch::supervised(&plan, crate::argv::master(fleet, &files, &endpoint)),
        ];
        // On one host every agent reaches the master through its own cuttable link.
        let mut links = BTreeMap::new();
        let upstream: std::net::SocketAddr = format!("{}:{}", at.master_host.address, at.port)
            .parse()
            .context("master address")?;
        for r in &plan.manifest.robot {
            let connect = if at.multi_host {
                endpoint.clone()
            } else {
                let link = Link::start(upstream).context("cannot start a robot's link")?;
                // TLS passes through the link untouched: the agent still
                // verifies the master's certificate for 127.0.0.1.
                let e = link.endpoint(at.scheme());
                links.insert(r.id.clone(), link);
                e
            };
            let agent = crate::argv::agent(fleet, &files, r, &connect)?;
            procs.push(launch::supervised(&plan, agent));
        }
        let faults = Faults::new(&plan.manifest.fault);
        let mut s = Supervisor {
            endpoint,
            procs,
            links,
            faults,
            pki: at.pki.as_ref().map(|(d, _)| d.clone()),
            own_security: at.security_of(crate::pki::SUPERVISOR),
            clock: Box::new(WallClock {
                started: Instant::now(),
            }),
            events: Vec::new(),
            process_faults: Vec::new(),
            started: Instant::now(),
            control: Some(control),
            decisions: None,
            heard_early: None,
            watch_tried: None,
            env,
            leftovers: Vec::new(),
            down: false,
            sampled_at: Instant::now(),
            interrupt: None,
            plan,
        };
        // The world and the master first (`procs` begins with them); a fault that
        // waits for a state watches the master's decisions before any agent
        // starts, so a run fast enough to reach that state before a late watcher
        // connected cannot miss it.
        for i in 0..2 {
            s.procs[i].spawn(&s.plan.dir, &s.env)?;
        }
        s.watch_before_agents();
        for i in 2..s.procs.len() {
            s.procs[i].spawn(&s.plan.dir, &s.env)?;
        }
        s.started = Instant::now();
        // Faults count the world's time; the wall clock stands in only if the
        // world's clock cannot be opened.
        s.clock = match manyhands_basic_nodes::clock::WorldClock::open(&s.plan.run) {
            Ok(clock) => Box::new(faults::WorldTime { clock }),
            Err(e) => {
                tracing::warn!(error = %e, "cannot read the world's clock: faults count wall time");
                Box::new(WallClock { started: s.started })
            }
        };
        s.write_state();
        Ok(s)
    }

    fn index(&self, name: &str) -> Option<usize> {
        self.procs.iter().position(|p| p.name == name)
    }

    /// Records what the supervisor did: at wall time `t_s` since the launch and robot
    /// time `robot_s` (the world's clock; what the run's other times count).
    fn record(&mut self, what: &str, detail: Value) {
        let t = self.started.elapsed().as_secs_f64();
        let robot_s = self.clock.now_ns().map(|ns| ns as f64 / 1e9);
        tracing::info!(run = %self.plan.run, %what, %detail, "supervisor");
        self.events
            .push(json!({"t_s": t, "robot_s": robot_s, "event": what, "detail": detail}));
    }

    /// Samples every local process's CPU time and peak memory, every 50 ms (a
    /// process's last 50 ms of CPU before it exits are not counted).
    fn sample_usage(&mut self) {
        if self.sampled_at.elapsed() < Duration::from_millis(50) {
            return;
        }
        self.sampled_at = Instant::now();
        for sv in &mut self.procs {
            let pid = sv.pid();
            sv.usage.sample(pid);
        }
    }

    /// A process stopped (SIGSTOP) by someone else than a fault of the run is hung:
    /// after the fleet's heartbeat deadline it is killed, and its end is handled as
    /// any other (its restart policy; the world's death ends the run). Returns the
    /// end when the frozen one was the world.
    fn unfreeze(&mut self) -> Option<End> {
        let deadline = Duration::from_millis(self.plan.manifest.heartbeat_deadline_ms);
        let now = Instant::now();
        for i in 0..self.procs.len() {
            let sv = &mut self.procs[i];
            let frozen = !sv.stopped && sv.pid().is_some_and(usage::is_stopped);
            if !frozen {
                sv.frozen_since = None;
                continue;
            }
            let since = *sv.frozen_since.get_or_insert(now);
            if now.saturating_duration_since(since) < deadline {
                continue;
            }
            let name = sv.name.clone();
            let why = format!(
                "was stopped (SIGSTOP) from outside the run for {:.1} s: killed as hung",
                now.saturating_duration_since(since).as_secs_f64()
            );
            if let Some(p) = sv.proc.as_mut() {
                p.signal(NixSignal::SIGKILL);
                p.wait(Duration::from_secs(5));
            }
            sv.frozen_since = None;
            self.process_faults.push(format!("{name} {why}"));
            self.record("killed", json!({"process": name, "why": why}));
            if name == "world" {
                self.procs[i].proc = None;
                self.procs[i].last_exit = Some(why.clone());
                return Some(End::WorldDied(why));
            }
        }
        None
    }

    /// The operator's stop: SIGINT or SIGTERM to the launcher sets `flag` (its
    /// handler is the caller's), and the run ends as [`End::Interrupted`].
    pub fn stop_on(&mut self, flag: std::sync::Arc<std::sync::atomic::AtomicBool>) {
        self.interrupt = Some(flag);
    }

    fn interrupted(&self) -> Option<End> {
        let flag = self.interrupt.as_ref()?;
        flag.load(std::sync::atomic::Ordering::Relaxed).then(|| {
            End::Interrupted(manyhands_telemetry::signals::received().unwrap_or(NixSignal::SIGTERM))
        })
    }

    /// A second signal to the launcher: stop waiting, kill what is left.
    fn hurried(&self) -> bool {
        self.interrupt.is_some() && manyhands_telemetry::signals::count() >= 2
    }

    /// Per process: CPU seconds over all its incarnations, and peak resident memory.
    pub fn usage(&self) -> Value {
        self.procs
            .iter()
            .map(|sv| (sv.name.clone(), sv.usage.json(sv.restarts + 1)))
            .collect::<serde_json::Map<String, Value>>()
            .into()
    }

    /// Faults of the manifest or the operator that never came.
    pub fn faults_not_fired(&self) -> Vec<String> {
        self.faults.not_fired()
    }

    /// Restarts exited processes by their policies; tells whether the run goes on.
    fn supervise(&mut self) -> Result<Option<End>> {
        let now = Instant::now();
        for i in 0..self.procs.len() {
            let Some(status) = self.procs[i].proc.as_mut().and_then(|p| p.poll()) else {
                continue;
            };
            let name = self.procs[i].name.clone();
            let exit = describe(status);
            // A master that exits by itself (0: completed, 4: ended otherwise) has
            // ended the run.
            if name == "master"
                && matches!(status.code(), Some(0) | Some(MASTER_EXIT_NOT_COMPLETED))
            {
                return Ok(Some(End::MasterDone(status.code())));
            }
            if name == "world" {
                self.procs[i].proc = None;
                self.procs[i].last_exit = Some(exit.clone());
                // The world's one normal end: every controller finished, told to
                // stop by the master, which is closing the run. Any other end
                // (a signal, its maximum simulated time, an error) leaves the robots
                // without their world: the run ends now, not at its timeout.
                let stopped = world_stopped(&self.plan.dir);
                if status.success()
                    && stopped.as_deref() == Some(manyhands_world::runner::STOPPED_FINISHED)
                {
                    continue;
                }
                // Its own words add to the exit status unless they only repeat
                // the signal.
                let why = stopped
                    .filter(|w| !w.starts_with(manyhands_world::runner::STOPPED_REQUESTED))
                    .map_or(exit.clone(), |w| format!("{exit} ({w})"));
                self.process_faults.push(format!("the world {why}"));
                return Ok(Some(End::WorldDied(why)));
            }
            if self.procs[i].restart_at.is_some() {
                continue;
            }
            match self.procs[i].exited(status, now) {
                Exit::Restarting { wait, n } => {
                    if name == "master" {
                        self.process_faults.push(format!(
                            "the master {exit}; restarting it (restart {n}), it resumes from its journal"
                        ));
                    }
                    self.record("exited", json!({"process": name, "exit": exit, "restart_in_ms": wait.as_millis() as u64, "restart": n}));
                }
                Exit::GivenUp => {
                    self.record(
                        "exited",
                        json!({"process": name, "exit": exit, "restart": null}),
                    );
                    if name == "master" {
                        self.process_faults.push(format!("the master {exit}"));
                        return Ok(Some(End::MasterGaveUp(exit)));
                    }
                }
            }
        }
        let due: Vec<usize> = (0..self.procs.len())
            .filter(|&i| self.procs[i].restart_at.is_some_and(|t| now >= t))
            .collect();
        for i in due {
            self.procs[i].spawn(&self.plan.dir, &self.env)?;
            let name = self.procs[i].name.clone();
            let n = self.procs[i].restarts;
            self.record("restarted", json!({"process": name, "restart": n}));
            self.write_state();
        }
        Ok(None)
    }

    /// The supervisor's view, for `fleet status` and `fleet.json`.
    pub fn state(&self) -> Value {
        json!({
            "run": self.plan.run,
            "dir": self.plan.dir,
            "endpoint": self.endpoint,
            "security": match &self.pki {
                Some(dir) => json!({"mode": "mtls", "pki": dir, "operator": {
                    "ca": dir.join("ca.pem"),
                    "cert": dir.join(format!("{}.pem", crate::pki::OPERATOR)),
                    "key": dir.join(format!("{}.key", crate::pki::OPERATOR)),
                }}),
                None => json!({"mode": "none"}),
            },
            "supervisor_pid": std::process::id(),
            "uptime_s": self.started.elapsed().as_secs_f64(),
            "processes": self.procs.iter().map(|p| json!({
                "name": p.name,
                "pid": p.pid(),
                "running": p.proc.is_some() && !p.stopped,
                "stopped": p.stopped,
                "restarts": p.restarts,
                "restart_policy": p.restart.policy,
                "last_exit": p.last_exit,
                "netns": p.netns,
            })).collect::<Vec<_>>(),
            "partitioned": self.links.iter().filter(|(_, l)| l.is_cut()).map(|(r, _)| r.clone()).collect::<Vec<_>>(),
            "pending_faults": self.faults.pending.iter().filter(|f| f.fired_ns.is_none()).map(|f| json!(f.spec)).collect::<Vec<_>>(),
        })
    }

    fn write_state(&self) {
        let _ = manyhands_shared::fsutil::write_atomic(
            &self.plan.dir.join("fleet.json"),
            serde_json::to_string_pretty(&self.state())
                .unwrap_or_default()
                .as_bytes(),
        );
    }

    fn serve_control(&mut self) {
        let Some(sock) = self.control.take() else {
            return;
        };
        sock.serve(|req| self.answer(req));
        self.control = Some(sock);
    }

    fn answer(&mut self, req: Result<Request, String>) -> Response {
        let req = match req {
            Ok(r) => r,
            Err(e) => return Response::refused(e),
        };
        match req {
            Request::Status => Response {
                supervisor: Some(self.state()),
                ..Response::ok()
            },
            Request::Down => {
                self.down = true;
                Response::ok()
            }
            Request::Fault { fault } => {
                if let Err(e) = fault.check(&self.plan.manifest.robot) {
                    return Response::refused(e);
                }
                if let Err(e) = fault.check_state(&crate::manifest::state_names(&self.plan.program))
                {
                    return Response::refused(e);
                }
                if fault.partition_s.is_some()
                    && let FaultTarget::Robot(r) = &fault.target
                    && !self.links.contains_key(r)
                {
                    return Response::refused(format!(
                        "robot {r} has no link of its own to cut (partitions work on one host)"
                    ));
                }
                let now = self.clock.now_ns();
                self.faults.add(fault, now);
                Response::ok()
            }
        }
    }

    /// Runs until the run ends, `fleet down`, a failure, or the timeout; calls
    /// `during` every loop.
    pub fn run_until_done(
        &mut self,
        mut during: impl FnMut(&mut Supervisor) -> Result<()>,
    ) -> Result<End> {
        let deadline = self.started + self.plan.timeout;
        loop {
            if let Some(end) = self.supervise()? {
                return Ok(end);
            }
            if self.down {
                return Ok(End::Down);
            }
            if let Some(end) = self.interrupted() {
                return Ok(end);
            }
            if Instant::now() >= deadline {
                return Ok(End::TimedOut(self.plan.timeout));
            }
            self.sample_usage();
            if let Some(end) = self.unfreeze() {
                return Ok(end);
            }
            self.watch_decisions();
            self.on_decisions();
            self.inject()?;
            self.serve_control();
            during(self)?;
            self.wait_heard(Duration::from_millis(5));
        }
    }

    /// Stops everything: the master ends the run (agents hold, then exit) and closes
    /// its journal with `end`'s reason, the world writes its outputs; stragglers are
    /// terminated.
    pub fn shutdown(&mut self, end: &End) {
        self.control = None;
        if !matches!(end, End::MasterDone(_)) {
            let _ = manyhands_shared::fsutil::write_atomic(
                &stop_reason_path(&self.plan.dir),
                end.reason().as_bytes(),
            );
        }
        for p in &mut self.procs {
            if p.stopped
                && let Some(x) = &p.proc
            {
                x.signal(NixSignal::SIGCONT);
            }
        }
        for l in self.links.values() {
            l.set_cut(false);
        }
        self.clock.release();
        // The master first: it stops the run cleanly, and the agents leave on its stop.
        // A second signal to the launcher meanwhile cuts every wait short.
        let hurried = self.interrupt.is_some();
        let hurry = move || hurried && manyhands_telemetry::signals::count() >= 2;
        if let Some(i) = self.index("master")
            && let Some(m) = self.procs[i].proc.as_mut()
        {
            m.stop_unless(Duration::from_secs(5), &hurry);
        }
        let agents: Vec<usize> = (0..self.procs.len())
            .filter(|&i| self.procs[i].program == "robot-agent")
            .collect();
        let until = Instant::now() + Duration::from_secs(5);
        for &i in &agents {
            if let Some(a) = self.procs[i].proc.as_mut() {
                a.wait_unless(until.saturating_duration_since(Instant::now()), &hurry);
                a.stop_unless(Duration::from_secs(3), &hurry);
            }
        }
        if let Some(i) = self.index("world")
            && let Some(w) = self.procs[i].proc.as_mut()
            && w.wait_unless(Duration::from_secs(10), &hurry).is_none()
        {
            w.stop_unless(Duration::from_secs(30), &hurry);
        }
        if self.hurried() {
            self.record(
                "hurried",
                json!({"why": "a second signal: every process killed without waiting"}),
            );
        }
        self.decisions = None;
        self.links.clear();
        // The launcher's own node (the world's clock) goes before it looks at what
        // the run left.
        self.clock = Box::new(WallClock {
            started: self.started,
        });
        self.leftovers = manyhands_basic_nodes::config::leftovers(&self.plan.run);
        if !self.leftovers.is_empty() {
            let _ = manyhands_basic_nodes::config::remove_run(&self.plan.run);
        }
        // Every process is gone now: fleet.json must not list a dead pid as running.
        for p in &mut self.procs {
            if let Some(mut x) = p.proc.take() {
                let status = x.poll();
                p.last_exit = status.map(describe).or(p.last_exit.take());
            }
            p.stopped = false;
        }
        self.write_state();
    }
}
