//! The master process around its [`Core`]: the bus, the journal file and the clock.
//! It reads what comes in, gives it to the core with the time, and carries out the
//! core's effects in order — journal, make durable, publish.

use std::path::PathBuf;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::mpsc::{Receiver, RecvTimeoutError, TryRecvError, channel};
use std::time::{Duration, Instant};

use anyhow::{Context, Result, bail};

use manyhands_fleet_bus::zenoh::liveliness::LivelinessToken;
use manyhands_fleet_bus::zenoh::{Session, Wait};
use manyhands_fleet_bus::{open, publish};
use manyhands_shared::clock::Clock;
use manyhands_shared::journal::{Event, Writer};
use manyhands_shared::keys::FleetKeys;
use manyhands_shared::program::decode_program;
use manyhands_shared::protocol::DecisionKind;

use crate::bus::{In, declare};
use crate::config::Config;
use crate::core::{Core, Effect, Settings};
use crate::journal_thread::JournalThread;

/// A fault for tests: `EPOCH:N` makes the master of epoch `EPOCH` kill itself with
/// SIGKILL right after publishing its `N`-th authorization, before the records
/// behind it are written: its successor must take them back from the agents. It
/// lets zenoh deliver the authorization first (50 ms, its loop stopped, nothing
/// more journalled): the case where every agent heard what the journal lost.
pub const KILL_AFTER_AUTHORIZATION_ENV: &str = "MANYHANDS_FAULT_MASTER_KILL_AFTER_AUTHORIZATION";

/// A fault for tests: `EPOCH:N` makes the master of epoch `EPOCH` leave
/// unpublished its `N`-th authorization (journalled as any other): a decision lost
/// on its way to every agent, their sessions alive. Their heartbeats show it
/// missing and the master sends it again (`core::resend`).
pub const LOSE_AUTHORIZATION_ENV: &str = "MANYHANDS_FAULT_MASTER_LOSE_AUTHORIZATION";

/// How long journal records wait to be batched to disk, at most.
const JOURNAL_BATCH: Duration = Duration::from_millis(5);

/// A running master.
pub struct Master {
    cfg: Config,
    session: Session,
    keys: FleetKeys,
    bytes: Vec<u8>,
    core: Core,
    journal: JournalThread,
    /// Records of the effects being carried out, handed to the journal's thread at
    /// the next sync (or the end of the effects): an authorization is published
    /// before them.
    pending: Vec<Event>,
    /// [`KILL_AFTER_AUTHORIZATION_ENV`]: (epoch, authorizations left before the kill).
    kill_after: Option<(u32, u64)>,
    /// [`LOSE_AUTHORIZATION_ENV`]: (epoch, authorizations left before the lost one).
    lose_at: Option<(u32, u64)>,
    rx: Receiver<In>,
    clock: Arc<dyn Clock>,
    token: Option<LivelinessToken>,
    last_beat: Option<Instant>,
    /// The access control's denials last said in the log: when, how many.
    acl_logged: (Option<Instant>, u64),
    /// Where the launcher writes why it stops the run, before it signals.
    stop_reason_file: Option<PathBuf>,
}

impl std::fmt::Debug for Master {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Master")
            .field("fleet", &self.cfg.fleet)
            .field("phase", self.core.phase())
            .finish_non_exhaustive()
    }
}

impl Master {
    /// Loads and verifies the program, opens the journal (resuming the run it
    /// holds; a corrupt journal is refused and left untouched) and the bus.
    pub fn start(cfg: Config, clock: Arc<dyn Clock>) -> Result<Master> {
        let p = &cfg.program;
        let bytes = std::fs::read(p).with_context(|| format!("{}: cannot read", p.display()))?;
        let (program, hash) = decode_program(&bytes)
            .map_err(|e| anyhow::anyhow!("{}: the program is refused: {e}", p.display()))?;
        let (journal, old, torn) = Writer::open(&cfg.journal, JOURNAL_BATCH)
            .map_err(|e| anyhow::anyhow!("{e}: the master refuses to resume from it"))?;
        if torn {
            tracing::warn!(journal = %cfg.journal.display(), "dropped a torn last journal record");
        }
        let decision_key = crate::decision_key::load_or_make(&cfg.journal, !old.is_empty())?;
        let settings = Settings {
            fleet: cfg.fleet.clone(),
            assemble_timeout: cfg.assemble_timeout,
            deadlines: cfg.deadlines,
            policy: cfg.policy,
            decision_key,
        };
        let core = Core::resume(settings, Arc::new(program), hash, &old, clock.now())
            .map_err(|e| anyhow::anyhow!("{}: {e}", cfg.journal.display()))?;
        let keys = FleetKeys::new(&cfg.fleet);
        let session = open(&cfg.role, &cfg.security)?;
        let (tx, rx) = channel();
        declare(&session, &keys, tx)?;
        let kill_after = fault_at(KILL_AFTER_AUTHORIZATION_ENV);
        let lose_at = fault_at(LOSE_AUTHORIZATION_ENV);
        let mut m = Master {
            session,
            keys,
            bytes,
            core,
            journal: JournalThread::start(journal, JOURNAL_BATCH)?,
            pending: Vec::new(),
            kill_after,
            lose_at,
            rx,
            clock,
            token: None,
            last_beat: None,
            acl_logged: (None, 0),
            stop_reason_file: None,
            cfg,
        };
        // A restarted master's hold goes out before its token: agents never see it
        // alive without it.
        m.carry_out()?;
        m.token = Some(
            m.session
                .liveliness()
                .declare_token(m.keys.master_alive())
                .wait()
                .map_err(|e| anyhow::anyhow!("master liveliness token: {e}"))?,
        );
        Ok(m)
    }

    /// Reads the reason of a stop from `path` when one is requested (the launcher
    /// writes it there before it signals).
    pub fn stop_reason_from(&mut self, path: PathBuf) {
        self.stop_reason_file = Some(path);
    }

    /// The master's state.
    pub fn core(&self) -> &Core {
        &self.core
    }

    /// Carries out the core's effects, in order: records go to the journal's
    /// thread at each sync (and at the end), so an authorization, which is not
    /// synced first, is published before its records are even written.
    fn carry_out(&mut self) -> Result<()> {
        for e in self.core.take_effects() {
            match e {
                Effect::Journal(ev) => self.pending.push(ev),
                Effect::Sync => {
                    self.hand_records()?;
                    self.journal.sync().context("journal sync")?;
                }
                Effect::SyncSoon => {
                    self.hand_records()?;
                    self.journal.sync_soon()?;
                }
                Effect::Publish(d) => {
                    let authorizes = matches!(d.kind, DecisionKind::Authorize(_));
                    if !(authorizes && self.lost_by_fault(d.epoch)) {
                        publish(&self.session, &self.keys.decision(), &d)?;
                    }
                    if authorizes {
                        self.count_down_to_kill(d.epoch);
                    }
                }
                Effect::Resend(d) => publish(&self.session, &self.keys.decision(), &d)?,
                Effect::LogRefusals(line) => tracing::warn!(run = %self.cfg.fleet, "{line}"),
            }
        }
        self.hand_records()
    }

    fn hand_records(&mut self) -> Result<()> {
        for ev in self.pending.drain(..) {
            self.journal.append(ev)?;
        }
        Ok(())
    }

    /// [`LOSE_AUTHORIZATION_ENV`]'s fault: whether this authorization of `epoch`
    /// is the one to leave unpublished.
    fn lost_by_fault(&mut self, epoch: u32) -> bool {
        if let Some((e, n)) = &mut self.lose_at
            && *e == epoch
            && *n > 0
        {
            *n -= 1;
            if *n == 0 {
                tracing::warn!(
                    epoch,
                    "fault: an authorization lost on its way (journalled, not published)"
                );
                return true;
            }
        }
        false
    }

    /// [`KILL_AFTER_AUTHORIZATION_ENV`]'s fault.
    fn count_down_to_kill(&mut self, epoch: u32) {
        if let Some((e, n)) = &mut self.kill_after
            && *e == epoch
        {
            *n = n.saturating_sub(1);
            if *n == 0 {
                tracing::warn!(
                    epoch,
                    "fault: killed after publishing an authorization, before journalling it"
                );
                std::thread::sleep(Duration::from_millis(50));
                let _ = nix::sys::signal::raise(nix::sys::signal::Signal::SIGKILL);
            }
        }
    }

    fn beat(&mut self, now: Instant) {
        if self
            .last_beat
            .is_none_or(|t| now.saturating_duration_since(t) >= self.core.deadlines().beat_period())
        {
            self.last_beat = Some(now);
            let _ = publish(&self.session, &self.keys.master_beat(), &self.core.beat());
        }
    }

    /// One line per [`ACL_LOG_INTERVAL`] at most says what the bus's access control
    /// denied since the last one (a flood of forgeries must not flood the log).
    fn log_acl(&mut self, now: Instant) {
        let (at, said) = self.acl_logged;
        if at.is_some_and(|t| now.saturating_duration_since(t) < ACL_LOG_INTERVAL) {
            return;
        }
        let d = manyhands_telemetry::acl::denials();
        if d.total == said {
            return;
        }
        self.acl_logged = (Some(now), d.total);
        let top: Vec<String> =
            d.by.iter()
                .take(8)
                .map(|(what, n)| format!("{what} ×{n}"))
                .collect();
        tracing::warn!(
            run = %self.cfg.fleet,
            "the bus's access control denied {} message(s) since the last summary ({} in all): {}",
            d.total - said,
            d.total,
            top.join("; ")
        );
    }

    fn handle(&mut self, m: In, now: Instant) {
        match m {
            In::Report(key, r, at) => self.core.on_report(&key, r, at),
            In::Heartbeat(key, h, at) => self.core.on_heartbeat(&key, h, at),
            In::Bad(key, why) => self.core.on_bad(&key, why, now),
            In::Robot(robot, rtype, zid, up) => self.core.on_token(&robot, &rtype, &zid, up, now),
            In::Status(q) => {
                let mut status = crate::status::json(&self.core, now);
                let acl = manyhands_telemetry::acl::denials();
                status["acl_denied"] = serde_json::json!({"total": acl.total, "by": acl.by});
                let body = status.to_string();
                let _ = q.reply(q.key_expr().clone(), body).wait();
            }
            In::Program(q) => {
                let _ = q.reply(q.key_expr().clone(), self.bytes.clone()).wait();
            }
        }
    }

    /// Runs until the run is over; then keeps answering status for `linger`.
    pub fn run(&mut self, linger: Duration) -> Result<(bool, String)> {
        self.run_until(linger, &AtomicBool::new(false))
    }

    /// Runs until the run is over or `stop` is set (SIGTERM); a stop ends the run
    /// cleanly — every robot told to stop and hold, the journal closed.
    pub fn run_until(&mut self, linger: Duration, stop: &AtomicBool) -> Result<(bool, String)> {
        let mut done_at: Option<Instant> = None;
        loop {
            if stop.load(Ordering::Relaxed) && self.core.done().is_none() {
                let why = self
                    .stop_reason_file
                    .as_ref()
                    .and_then(|p| std::fs::read_to_string(p).ok())
                    .map(|s| s.trim().to_string())
                    .filter(|s| !s.is_empty())
                    .unwrap_or_else(|| {
                        let sig = manyhands_telemetry::signals::received()
                            .map_or("a signal", manyhands_telemetry::signals::name);
                        format!("stopped by the operator ({sig})")
                    });
                self.core.stop(&why);
            }
            // Everything that came in is read before the timers judge silence.
            match self.rx.recv_timeout(Duration::from_millis(10)) {
                Ok(m) => {
                    let now = self.clock.now();
                    self.handle(m, now);
                    loop {
                        match self.rx.try_recv() {
                            Ok(m) => self.handle(m, now),
                            Err(TryRecvError::Empty) => break,
                            Err(TryRecvError::Disconnected) => bail!("the bus closed"),
                        }
                    }
                }
                Err(RecvTimeoutError::Timeout) => {}
                Err(RecvTimeoutError::Disconnected) => bail!("the bus closed"),
            }
            let now = self.clock.now();
            self.core.tick(now).map_err(anyhow::Error::msg)?;
            self.carry_out()?;
            self.beat(now);
            self.log_acl(now);
            self.journal.check()?;
            if let Some((completed, reason)) = self.core.done() {
                let at = *done_at.get_or_insert(now);
                if now.saturating_duration_since(at) >= linger {
                    return Ok((completed, reason.to_string()));
                }
            }
        }
    }
}

/// How often the access control's denials are summarised in the log, at most.
const ACL_LOG_INTERVAL: Duration = Duration::from_secs(5);

/// A fault's `EPOCH:N` from environment variable `name` (None: unset or not that).
fn fault_at(name: &str) -> Option<(u32, u64)> {
    let v = std::env::var(name).ok()?;
    let (e, n) = v.split_once(':')?;
    Some((e.parse().ok()?, n.parse().ok()?))
}
