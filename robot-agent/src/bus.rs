//! The agent's side of the fleet bus (zenoh): its liveliness token, the master's
//! decisions and heartbeat in, reports and heartbeats out. zenoh's callbacks never
//! block: they hand messages to the control loop through a channel and a waker
//! thread that notifies the loop's iceoryx2 wake event.

use std::sync::Arc;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::mpsc::{Receiver, Sender, channel};
use std::time::Duration;

use manyhands_basic_nodes::wake::Waker;
use manyhands_fleet_bus::zenoh::sample::SampleKind;
use manyhands_fleet_bus::zenoh::{Session, Wait};
use manyhands_fleet_bus::{Role, open, publish, subscribe};
use manyhands_shared::keys::FleetKeys;
use manyhands_shared::program::ProgramHash;
use manyhands_shared::protocol::{
    Decision, Heartbeat, MasterBeat, RefusedCounts, Report, Witness, encode,
};
use manyhands_shared::runtime::BEAT_PERIOD_MS;

/// Something from the bus for the control loop.
#[derive(Debug, Clone)]
pub enum Inbound {
    /// A decision of the master.
    Decision(Decision),
    /// The master's heartbeat.
    Beat(MasterBeat),
    /// The master's liveliness token appeared (true) or went (false).
    MasterAlive(bool),
    /// A message on the fleet's keys that did not decode (counted, logged).
    Garbage(String),
}

/// Numbers the control loop shares with the heartbeat thread.
#[derive(Debug, Default)]
pub struct Shared {
    /// The program's hash, once known (no heartbeat goes out before).
    pub program: std::sync::Mutex<Option<ProgramHash>>,
    /// The incarnation the master issued (0 until admitted).
    pub incarnation: AtomicU64,
    /// Latest decision taken, in the master's order.
    pub decision_seq: AtomicU64,
    /// Whether the control knows it lacks decisions (`Control::lacking`).
    pub lacking: AtomicBool,
    /// Latest tick seen.
    pub tick: AtomicU64,
    /// Whether the robot is held.
    pub holding: AtomicBool,
    /// What the agent has refused so far.
    pub refused: std::sync::Mutex<RefusedCounts>,
    /// What it witnesses to the master (see `Control::witness`).
    pub witness: std::sync::Mutex<Option<Witness>>,
    /// Stop everything (set by SIGTERM/SIGINT too).
    pub stop: Arc<AtomicBool>,
}

/// The agent's bus: a session, a token, subscriptions and a publisher.
pub struct Bus {
    session: Session,
    keys: FleetKeys,
    robot: String,
    _token: manyhands_fleet_bus::zenoh::liveliness::LivelinessToken,
    out: Sender<Vec<u8>>,
    /// Ends this bus's threads (not the agent: a bus can be replaced).
    quit: Arc<AtomicBool>,
    /// The waker thread, which owns an iceoryx2 node: joined on drop, so the node
    /// is gone (and its files removed) before the process exits.
    waker: Option<std::thread::JoinHandle<()>>,
}

impl Drop for Bus {
    fn drop(&mut self) {
        self.quit.store(true, Ordering::Relaxed);
        if let Some(h) = self.waker.take() {
            let _ = h.join();
        }
    }
}

impl std::fmt::Debug for Bus {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Bus")
            .field("robot", &self.robot)
            .finish_non_exhaustive()
    }
}

/// Who an agent is on the bus.
#[derive(Debug, Clone, Copy)]
pub struct Identity<'a> {
    /// The run (iceoryx2 prefix).
    pub run: &'a str,
    /// The robot's id.
    pub robot: &'a str,
    /// The robot's catalog type.
    pub robot_type: &'a str,
}

/// Opens the bus for `who`. Inbound messages go to the returned receiver, each
/// followed by a wake of the control loop; heartbeats go out once `shared.program`
/// is known.
pub fn connect(
    role: &Role,
    security: &manyhands_fleet_bus::Security,
    keys: FleetKeys,
    who: Identity<'_>,
    shared: Arc<Shared>,
) -> anyhow::Result<(Bus, Receiver<Inbound>)> {
    let Identity {
        run,
        robot,
        robot_type,
    } = who;
    let session = open(role, security)?;
    let zid = session.zid().to_string();
    let (tx_in, rx_in) = channel::<Inbound>();
    let (tx_wake, rx_wake) = channel::<Inbound>();
    let quit = Arc::new(AtomicBool::new(false));
    let waker = spawn_waker(run, robot, tx_in, rx_wake, quit.clone())?;
    subscribe_inbound(&session, &keys, &tx_wake)?;
    let token = session
        .liveliness()
        .declare_token(keys.robot_alive(robot, robot_type, &zid))
        .wait()
        .map_err(|e| anyhow::anyhow!("liveliness token: {e}"))?;
    let out = spawn_reports(session.clone(), keys.report(robot))?;
    spawn_heartbeat(
        session.clone(),
        keys.heartbeat(robot),
        robot.to_string(),
        shared,
        quit.clone(),
    )?;
    Ok((
        Bus {
            session,
            keys,
            robot: robot.to_string(),
            _token: token,
            out,
            quit,
            waker: Some(waker),
        },
        rx_in,
    ))
}

/// The waker thread: it owns the iceoryx2 notifier (ports are not Send), passes
/// each inbound message on to `tx_in` and wakes the control loop after it.
fn spawn_waker(
    run: &str,
    robot: &str,
    tx_in: Sender<Inbound>,
    rx_wake: Receiver<Inbound>,
    quit: Arc<AtomicBool>,
) -> std::io::Result<std::thread::JoinHandle<()>> {
    let (run_s, robot_s) = (run.to_string(), robot.to_string());
    std::thread::Builder::new()
        .name("waker".into())
        .spawn(move || {
            let waker = match Waker::new(&run_s, &robot_s) {
                Ok(w) => w,
                Err(e) => {
                    tracing::error!(error = %e, "cannot create the waker");
                    return;
                }
            };
            loop {
                match rx_wake.recv_timeout(Duration::from_millis(50)) {
                    Ok(m) => {
                        if tx_in.send(m).is_err() {
                            break;
                        }
                        let _ = waker.wake();
                    }
                    Err(std::sync::mpsc::RecvTimeoutError::Timeout) => {}
                    Err(std::sync::mpsc::RecvTimeoutError::Disconnected) => break,
                }
                if quit.load(Ordering::Relaxed) {
                    break;
                }
            }
        })
}

/// The master's decisions, heartbeat and liveliness, each into `tx` (the waker's
/// channel).
fn subscribe_inbound(
    session: &Session,
    keys: &FleetKeys,
    tx_wake: &Sender<Inbound>,
) -> anyhow::Result<()> {
    let tx = tx_wake.clone();
    subscribe::<Decision, _>(session, &keys.decision(), move |_, _, m| {
        let _ = tx.send(match m {
            Ok(d) => Inbound::Decision(d),
            Err(e) => Inbound::Garbage(format!("decision: {e}")),
        });
    })?;
    let tx = tx_wake.clone();
    subscribe::<MasterBeat, _>(session, &keys.master_beat(), move |_, _, m| {
        let _ = tx.send(match m {
            Ok(b) => Inbound::Beat(b),
            Err(e) => Inbound::Garbage(format!("master beat: {e}")),
        });
    })?;
    let tx = tx_wake.clone();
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
    Ok(())
}

/// The reports thread: reports go out from one thread, in order. Returns where to
/// hand it their bytes.
fn spawn_reports(session: Session, report_key: String) -> std::io::Result<Sender<Vec<u8>>> {
    let (out, rx_out) = channel::<Vec<u8>>();
    std::thread::Builder::new()
        .name("reports".into())
        .spawn(move || {
            while let Ok(bytes) = rx_out.recv() {
                if let Err(e) = session.put(&report_key, bytes).wait() {
                    tracing::warn!(error = %e, "report not sent");
                }
            }
        })?;
    Ok(out)
}

/// The heartbeat thread: a heartbeat every beat period, once the program is known,
/// until the agent stops or the bus quits.
fn spawn_heartbeat(
    session: Session,
    hb_key: String,
    robot: String,
    shared: Arc<Shared>,
    quit: Arc<AtomicBool>,
) -> std::io::Result<()> {
    std::thread::Builder::new()
        .name("heartbeat".into())
        .spawn(move || {
            while !shared.stop.load(Ordering::Relaxed) && !quit.load(Ordering::Relaxed) {
                let program = shared.program.lock().ok().and_then(|p| *p);
                if let Some(program) = program {
                    let hb = Heartbeat {
                        program,
                        robot: robot.clone(),
                        incarnation: shared.incarnation.load(Ordering::Relaxed),
                        decision_seq: shared.decision_seq.load(Ordering::Relaxed),
                        lacking: shared.lacking.load(Ordering::Relaxed),
                        tick: shared.tick.load(Ordering::Relaxed),
                        holding: shared.holding.load(Ordering::Relaxed),
                        refused: shared.refused.lock().map(|r| *r).unwrap_or_default(),
                        witness: shared.witness.lock().ok().and_then(|w| w.clone()),
                    };
                    let _ = publish(&session, &hb_key, &hb);
                }
                std::thread::sleep(Duration::from_millis(BEAT_PERIOD_MS));
            }
        })?;
    Ok(())
}

impl Bus {
    /// Sends a report (in order, from the reports thread).
    pub fn report(&self, r: &Report) {
        let _ = self.out.send(encode(r));
    }

    /// This agent's zenoh session id (hex), which names it to the master.
    pub fn session_id(&self) -> String {
        self.session.zid().to_string()
    }

    /// Fetches the program from the master: its `.fleet` bytes.
    pub fn fetch_program(&self, within: Duration) -> anyhow::Result<Vec<u8>> {
        let deadline = std::time::Instant::now() + within;
        loop {
            let replies = self
                .session
                .get(self.keys.program_get())
                .timeout(Duration::from_millis(1000))
                .wait()
                .map_err(|e| anyhow::anyhow!("program query: {e}"))?;
            while let Ok(reply) = replies.recv() {
                if let Ok(sample) = reply.result() {
                    return Ok(sample.payload().to_bytes().to_vec());
                }
            }
            if std::time::Instant::now() >= deadline {
                anyhow::bail!(
                    "no master answered {} within {within:?}",
                    self.keys.program_get()
                );
            }
        }
    }

    /// Closes the session.
    pub fn close(self) {
        let _ = self.session.close().wait();
    }
}
