//! Light agents (`fleet bench-peer light`): the real agent control
//! ([`manyhands_agent::control::Control`]) of many robots in one process and one
//! zenoh session, without basic nodes or a world. Each robot's control gets the
//! master's decisions, beat and liveliness as a real agent's loop hands them over,
//! and a made-up sensor frame (`SensorFrame::default()` stamped with the robots'
//! clock) on every turn of the loop; what it reports goes out on the robot's key.
//! So a light agent says what a real agent says — `Joined` until the master's
//! `Admit`, `Holding`, `StateStarted`, `StepDone`, `StateCompleted`, heartbeats
//! with the issued incarnation — and a program of timed waits
//! ([`manyhands_shared::program::timed_program`]) completes on its timers.
//!
//! The robots' clock is this process's wall clock since it started; the loop turns
//! on every batch of bus messages, or after [`TICK`] without any, and every robot
//! ticks once per turn. A state waiting 0 ms completes on the first tick after its
//! authorization: the master is what a benchmark of light agents measures.
//!
//! An `Authorize` decision reaches each robot's control with only that robot's
//! authorizations (the control reads no other): a 256-robot joint start is not
//! copied 64 times per process.
//!
//! Output on stdout: `held <unix ns> <reason>` whenever robots here begin to hold
//! (the fault row reads the first after its signal); at the end one JSON line, a
//! [`LightSummary`].

use std::collections::{BTreeSet, HashMap};
use std::io::Write;
use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::mpsc::{Receiver, RecvTimeoutError, channel};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant, SystemTime, UNIX_EPOCH};

use anyhow::{Context, Result, bail};
use clap::Args;
use serde::{Deserialize, Serialize};

use manyhands_agent::behavior::Site;
use manyhands_agent::control::{Control, Ending, Identity};
use manyhands_basic_nodes::payload::{SensorFrame, Stamp};
use manyhands_fleet_bus::zenoh::sample::SampleKind;
use manyhands_fleet_bus::zenoh::{Session, Wait};
use manyhands_fleet_bus::{Role, open, publish, subscribe};
use manyhands_shared::keys::FleetKeys;
use manyhands_shared::program::{ProgramHash, decode_program};
use manyhands_shared::protocol::{
    Authorization, Decision, DecisionKind, Heartbeat, MasterBeat, RefusedCounts, ReportKind,
};
use manyhands_shared::runtime::{BEAT_PERIOD_MS, Deadlines};

use crate::bench::scratch::ns;

/// The longest a light agent's loop waits for the bus before its robots tick
/// (the world's tick).
pub const TICK: Duration = Duration::from_millis(10);

/// How the line a light process prints when its robots begin to hold begins.
pub const HELD: &str = "held ";

/// Arguments of the light agents.
#[derive(Debug, Args)]
pub struct LightArgs {
    /// The master's endpoint.
    #[arg(long)]
    connect: String,
    /// The fleet's id.
    #[arg(long)]
    fleet: String,
    /// The program (`.fleet`), the file the master runs.
    #[arg(long)]
    program: PathBuf,
    /// The robots served here (slot ids of the program), comma-separated.
    #[arg(long, value_delimiter = ',')]
    robots: Vec<String>,
    /// Mutual TLS with the bench's certificates here (plain TCP without).
    #[arg(long)]
    pki: Option<PathBuf>,
    /// The certificate this process presents (with --pki): the master's access
    /// control gives it exactly its robots' rights.
    #[arg(long, default_value = "light-0")]
    identity: String,
}

/// What one light process measured: its last line on stdout.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct LightSummary {
    /// Whether the master's `Stop` said every robot finished.
    pub completed: bool,
    /// Authorization round trips, ns: this process's last completion published →
    /// the next decision authorizing one of its robots received.
    pub rtt_ns: Vec<u64>,
    /// States authorized to this process's robots.
    pub authorized_states: u64,
    /// From the first authorization received to the `Stop`, seconds.
    pub authorizing_s: f64,
}

/// Wall clock, ns since the Unix epoch (the fault row compares it across processes).
pub fn unix_ns() -> u64 {
    SystemTime::now()
        .duration_since(UNIX_EPOCH)
        .map(ns)
        .unwrap_or(0)
}

/// What a light agent's bus hands to its loop.
enum Inbound {
    Decision(Decision),
    Beat(MasterBeat),
    MasterAlive(bool),
    Garbage,
}

/// A robot's figures for the heartbeat thread, as a real agent shares them.
#[derive(Debug, Default)]
struct Shared {
    incarnation: AtomicU64,
    decision_seq: AtomicU64,
    lacking: AtomicBool,
    tick: AtomicU64,
    holding: AtomicBool,
    refused: Mutex<RefusedCounts>,
}

struct Robot {
    control: Control,
    report_key: String,
    shared: Arc<Shared>,
}

/// The process's measurements.
#[derive(Debug, Default)]
struct Measures {
    rtt_ns: Vec<u64>,
    last_completion: Option<Instant>,
    authorized: BTreeSet<(u16, u16)>,
    first_auth: Option<Instant>,
}

/// Runs light agents until the master stops the run.
pub fn light(a: LightArgs) -> Result<()> {
    let bytes = std::fs::read(&a.program)
        .with_context(|| format!("cannot read {}", a.program.display()))?;
    let (program, hash) =
        decode_program(&bytes).with_context(|| format!("{}", a.program.display()))?;
    let program = Arc::new(program);
    let keys = FleetKeys::new(&a.fleet);
    let session = open(
        &Role::Client {
            connect: vec![a.connect.clone()],
        },
        &crate::bench::bus::peer_security(a.pki.as_deref(), &a.identity),
    )?;
    let zid = session.zid().to_string();
    let rx = listen(&session, &keys)?;
    let mut robots = Vec::new();
    let mut tokens = Vec::new();
    for id in &a.robots {
        let slot = program
            .robot_index(id)
            .with_context(|| format!("--robots: {id} is not a robot of the program"))?;
        let robot_type = program.robots[slot].robot_type.clone();
        tokens.push(
            session
                .liveliness()
                .declare_token(keys.robot_alive(id, &robot_type, &zid))
                .wait()
                .map_err(|e| anyhow::anyhow!("token: {e}"))?,
        );
        let who = Identity {
            robot: id.clone(),
            robot_type,
            session: zid.clone(),
            pid: std::process::id(),
        };
        robots.push(Robot {
            control: Control::new(
                who,
                program.clone(),
                hash,
                Site::default(),
                Deadlines::default(),
            ),
            report_key: keys.report(id),
            shared: Arc::new(Shared::default()),
        });
    }
    let quit = Arc::new(AtomicBool::new(false));
    let beats = heartbeats(&session, &keys, hash, &robots, quit.clone())?;
    let result = run(&session, &rx, &mut robots, hash);
    quit.store(true, Ordering::Relaxed);
    let _ = beats.join();
    drop(tokens);
    let summary = result?;
    let mut o = std::io::stdout().lock();
    writeln!(o, "{}", serde_json::to_string(&summary)?)?;
    o.flush()?;
    let _ = session.close().wait();
    Ok(())
}

/// Subscribes to what an agent hears: decisions, the master's beat and its token.
fn listen(session: &Session, keys: &FleetKeys) -> Result<Receiver<Inbound>> {
    let (tx, rx) = channel();
    let t = tx.clone();
    subscribe::<Decision, _>(session, &keys.decision(), move |_, _, m| {
        let _ = t.send(m.map_or(Inbound::Garbage, Inbound::Decision));
    })?;
    let t = tx.clone();
    subscribe::<MasterBeat, _>(session, &keys.master_beat(), move |_, _, m| {
        let _ = t.send(m.map_or(Inbound::Garbage, Inbound::Beat));
    })?;
    session
        .liveliness()
        .declare_subscriber(keys.master_alive())
        .history(true)
        .callback(move |s| {
            let _ = tx.send(Inbound::MasterAlive(s.kind() == SampleKind::Put));
        })
        .background()
        .wait()
        .map_err(|e| anyhow::anyhow!("watch the master: {e}"))?;
    Ok(rx)
}

/// Every robot's heartbeat each beat period, from one thread, as a real agent's.
fn heartbeats(
    session: &Session,
    keys: &FleetKeys,
    program: ProgramHash,
    robots: &[Robot],
    quit: Arc<AtomicBool>,
) -> Result<std::thread::JoinHandle<()>> {
    let session = session.clone();
    let each: Vec<(String, String, Arc<Shared>)> = robots
        .iter()
        .map(|r| {
            let id = r.control.robot().to_string();
            (keys.heartbeat(&id), id, r.shared.clone())
        })
        .collect();
    Ok(std::thread::Builder::new()
        .name("heartbeat".into())
        .spawn(move || {
            while !quit.load(Ordering::Relaxed) {
                for (key, robot, s) in &each {
                    let hb = Heartbeat {
                        program,
                        robot: robot.clone(),
                        incarnation: s.incarnation.load(Ordering::Relaxed),
                        decision_seq: s.decision_seq.load(Ordering::Relaxed),
                        lacking: s.lacking.load(Ordering::Relaxed),
                        tick: s.tick.load(Ordering::Relaxed),
                        holding: s.holding.load(Ordering::Relaxed),
                        refused: s.refused.lock().map(|r| *r).unwrap_or_default(),
                        // No bench restarts the master: nothing to witness.
                        witness: None,
                    };
                    let _ = publish(&session, key, &hb);
                }
                std::thread::sleep(Duration::from_millis(BEAT_PERIOD_MS));
            }
        })?)
}

/// The loop: the bus's messages to every control, a tick of every robot, their
/// reports out; until every control ends.
fn run(
    session: &Session,
    rx: &Receiver<Inbound>,
    robots: &mut [Robot],
    hash: ProgramHash,
) -> Result<LightSummary> {
    let index: HashMap<String, usize> = robots
        .iter()
        .enumerate()
        .map(|(i, r)| (r.control.robot().to_string(), i))
        .collect();
    let started = Instant::now();
    let mut m = Measures::default();
    let mut frame = SensorFrame::default();
    let mut tick = 0u64;
    loop {
        let now = Instant::now();
        for r in robots.iter_mut() {
            r.control.on_time(now);
        }
        send_reports(session, robots, &mut m);
        match rx.recv_timeout(TICK) {
            Ok(msg) => {
                let now = Instant::now();
                take(robots, &index, msg, hash, now, &mut m);
                while let Ok(msg) = rx.try_recv() {
                    take(robots, &index, msg, hash, now, &mut m);
                }
            }
            Err(RecvTimeoutError::Timeout) => {}
            Err(RecvTimeoutError::Disconnected) => bail!("the session closed"),
        }
        let now = Instant::now();
        tick += 1;
        frame.stamp = Stamp {
            tick,
            time_ns: ns(started.elapsed()),
        };
        for r in robots.iter_mut() {
            let _ = r.control.on_tick(&frame, now);
        }
        send_reports(session, robots, &mut m);
        for r in robots.iter() {
            let s = &r.shared;
            s.incarnation
                .store(r.control.incarnation(), Ordering::Relaxed);
            s.decision_seq
                .store(r.control.decision_seq(), Ordering::Relaxed);
            s.lacking.store(r.control.lacking(), Ordering::Relaxed);
            s.tick.store(tick, Ordering::Relaxed);
            s.holding.store(r.control.holding(now), Ordering::Relaxed);
            if let Ok(mut x) = s.refused.lock() {
                *x = r.control.refused();
            }
        }
        if let Some(completed) = ended(robots) {
            return Ok(LightSummary {
                completed,
                rtt_ns: m.rtt_ns,
                authorized_states: m.authorized.len() as u64,
                authorizing_s: m
                    .first_auth
                    .map(|t| t.elapsed().as_secs_f64())
                    .unwrap_or(0.0),
            });
        }
    }
}

/// Once every robot's control has ended: whether the run completed.
fn ended(robots: &[Robot]) -> Option<bool> {
    let mut completed = true;
    for r in robots {
        match r.control.ending()? {
            Ending::Stopped { completed: c, .. } => completed &= *c,
            Ending::Interrupted => completed = false,
        }
    }
    Some(completed)
}

/// Publishes what the controls reported; notes completions and holds.
fn send_reports(session: &Session, robots: &mut [Robot], m: &mut Measures) {
    let mut completed = false;
    let mut held = None;
    for r in robots.iter_mut() {
        for rep in r.control.take_reports() {
            match &rep.kind {
                ReportKind::StateCompleted { .. } => completed = true,
                ReportKind::Holding {
                    holding: true,
                    reason,
                } if held.is_none() => held = Some((unix_ns(), reason.clone())),
                _ => {}
            }
            let _ = publish(session, &r.report_key, &rep);
        }
    }
    if let Some((at_ns, reason)) = held {
        let mut o = std::io::stdout().lock();
        let _ = writeln!(o, "{HELD}{at_ns} {reason}");
        let _ = o.flush();
    }
    if completed {
        m.last_completion = Some(Instant::now());
    }
}

/// Hands one message from the bus to every control.
fn take(
    robots: &mut [Robot],
    index: &HashMap<String, usize>,
    msg: Inbound,
    hash: ProgramHash,
    now: Instant,
    m: &mut Measures,
) {
    match msg {
        Inbound::Decision(d) => decide(robots, index, d, hash, now, m),
        Inbound::Beat(b) => robots.iter_mut().for_each(|r| r.control.on_beat(&b, now)),
        Inbound::MasterAlive(up) => robots
            .iter_mut()
            .for_each(|r| r.control.on_master_alive(up, now)),
        Inbound::Garbage => robots.iter_mut().for_each(|r| r.control.on_garbage()),
    }
}

/// A decision to every control; an authorization's round trip measured.
fn decide(
    robots: &mut [Robot],
    index: &HashMap<String, usize>,
    d: Decision,
    hash: ProgramHash,
    now: Instant,
    m: &mut Measures,
) {
    let Decision {
        program,
        epoch,
        seq,
        in_reply_to,
        kind,
        seal,
    } = d;
    let DecisionKind::Authorize(list) = kind else {
        let d = Decision {
            program,
            epoch,
            seq,
            in_reply_to,
            kind,
            seal,
        };
        for r in robots.iter_mut() {
            r.control.on_decision(d.clone(), now);
        }
        return;
    };
    let mut mine: Vec<Vec<Authorization>> = vec![Vec::new(); robots.len()];
    let mut new = 0;
    for a in list {
        if let Some(&i) = index.get(&a.robot) {
            if program == hash && m.authorized.insert((a.slot, a.state)) {
                new += 1;
            }
            mine[i].push(a);
        }
    }
    if new > 0 {
        m.first_auth.get_or_insert(now);
        if let Some(t) = m.last_completion.take() {
            m.rtt_ns.push(ns(now.duration_since(t)));
        }
    }
    for (r, list) in robots.iter_mut().zip(mine) {
        let d = Decision {
            program,
            epoch,
            seq,
            in_reply_to: in_reply_to.clone(),
            kind: DecisionKind::Authorize(list),
            // Each control keeps only its own part: its seal no longer matches,
            // so these agents witness nothing (no bench restarts the master).
            seal,
        };
        r.control.on_decision(d, now);
    }
}
