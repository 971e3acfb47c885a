//! The raw transports' echo peers:
//! - `zenoh-echo`: answers every ping on the bus with a pong, with the fleet's
//!   session configuration (the hub role the master has), over TCP or the
//!   fleet's mutual TLS;
//! - `iox-echo`: the same over iceoryx2, with the world's and agents' waiting
//!   strategy (a wait set on an event listener, the latest sample read).

use std::io::Write;
use std::time::{Duration, Instant};

use anyhow::{Context, Result};

use manyhands_basic_nodes::iceoryx2::prelude::*;
use manyhands_basic_nodes::services::{
    Event, drain, event, latest, publisher, pubsub, send, subscriber,
};
use manyhands_fleet_bus::zenoh::Wait;
use manyhands_fleet_bus::{Role, Security, open};
use manyhands_shared::keys::RobotFrame;

/// The zenoh keys of the raw ping-pong.
pub const PING_KEY: &str = "manyhands-bench/ping";
/// The answer's key.
pub const PONG_KEY: &str = "manyhands-bench/pong";
/// The iceoryx2 "robot" names of the raw ping-pong's services.
pub const IOX_PING: &str = "bench-ping";
/// The answer's.
pub const IOX_PONG: &str = "bench-pong";

/// Runs the zenoh echo, listening on `listen` secured by `security`, until it
/// gets `quit`.
pub fn zenoh_echo(listen: &str, security: &Security) -> Result<()> {
    let session = open(
        &Role::Router {
            listen: vec![listen.to_string()],
            acl: None,
        },
        security,
    )?;
    let publisher = session
        .declare_publisher(PONG_KEY)
        .wait()
        .map_err(|e| anyhow::anyhow!("{e}"))?;
    let sub = session
        .declare_subscriber(PING_KEY)
        .wait()
        .map_err(|e| anyhow::anyhow!("{e}"))?;
    println!("ready");
    let _ = std::io::stdout().flush();
    while let Ok(s) = sub.recv() {
        let bytes = s.payload().to_bytes();
        if bytes.as_ref() == b"quit" {
            break;
        }
        let _ = publisher.put(bytes.to_vec()).wait();
    }
    Ok(())
}

/// The iceoryx2 ping-pong's ports on one side.
pub struct IoxSide {
    /// The node (kept alive).
    pub node: Node<ipc::Service>,
    /// Sends.
    pub tx: manyhands_basic_nodes::iceoryx2::port::publisher::Publisher<ipc::Service, u64, ()>,
    /// Receives.
    pub rx: manyhands_basic_nodes::iceoryx2::port::subscriber::Subscriber<ipc::Service, u64, ()>,
    /// Notifies the other side.
    pub notify: manyhands_basic_nodes::iceoryx2::port::notifier::Notifier<ipc::Service>,
    /// Is notified.
    pub listen: manyhands_basic_nodes::iceoryx2::port::listener::Listener<ipc::Service>,
}

/// Opens one side: `pinger` sends on the ping services and hears the pong ones.
pub fn iox_side(run: &str, pinger: bool) -> Result<IoxSide> {
    let node = manyhands_basic_nodes::config::node(
        run,
        if pinger { "bench-pinger" } else { "bench-echo" },
    )?;
    let (out, inn) = if pinger {
        (IOX_PING, IOX_PONG)
    } else {
        (IOX_PONG, IOX_PING)
    };
    let tx = publisher(&pubsub::<u64>(&node, out, RobotFrame::Sensors)?, out)?;
    let rx = subscriber(&pubsub::<u64>(&node, inn, RobotFrame::Sensors)?, inn)?;
    let (n, _) = event(&node, out, Event::Tick, true, false)?;
    let (_, l) = event(&node, inn, Event::Tick, false, true)?;
    Ok(IoxSide {
        node,
        tx,
        rx,
        notify: n.context("notifier")?,
        listen: l.context("listener")?,
    })
}

/// A wait set as the world's and the agents' (signals left to the process).
pub fn waitset() -> Result<WaitSet<ipc::Service>> {
    WaitSetBuilder::new()
        .signal_handling_mode(SignalHandlingMode::Disabled)
        .create::<ipc::Service>()
        .map_err(|e| anyhow::anyhow!("waitset: {e:?}"))
}

/// Waits (with the world's strategy) for the next value on `side`, at most `timeout`.
pub fn iox_wait(
    side: &IoxSide,
    waitset: &WaitSet<ipc::Service>,
    timeout: Duration,
) -> Result<Option<u64>> {
    let deadline = Instant::now() + timeout;
    loop {
        if let Some(v) = latest(&side.rx)? {
            return Ok(Some(v));
        }
        let now = Instant::now();
        if now >= deadline {
            return Ok(None);
        }
        waitset
            .wait_and_process_once_with_timeout(|_| CallbackProgression::Continue, deadline - now)
            .map_err(|e| anyhow::anyhow!("waitset: {e:?}"))?;
        drain(&side.listen)?;
    }
}

/// Runs the iceoryx2 echo of run `run` for `count` pings.
pub fn iox_echo(run: &str, count: u64) -> Result<()> {
    let side = iox_side(run, false)?;
    let ws = waitset()?;
    let _g = ws
        .attach_notification(&side.listen)
        .map_err(|e| anyhow::anyhow!("attach: {e:?}"))?;
    println!("ready");
    let _ = std::io::stdout().flush();
    let mut answered = 0;
    while answered < count {
        match iox_wait(&side, &ws, Duration::from_secs(10))? {
            Some(v) => {
                send(&side.tx, v, "pong")?;
                side.notify
                    .notify()
                    .map_err(|e| anyhow::anyhow!("notify: {e:?}"))?;
                answered += 1;
            }
            None => anyhow::bail!("no ping for 10 s after {answered}"),
        }
    }
    Ok(())
}
