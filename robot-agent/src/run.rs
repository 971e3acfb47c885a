//! The agent's loop around its [`Control`]: waits on a WaitSet for the world's
//! ticks and for wake-ups from the bus (it never spins), hands every message and
//! frame to the control with the time, sends the control's reports and commands.
//!
//! Runs on one thread (iceoryx2 ports are not `Send`).

use std::sync::Arc;
use std::sync::atomic::Ordering;
use std::sync::mpsc::Receiver;
use std::time::Duration;

use manyhands_basic_nodes::iceoryx2::prelude::*;
use manyhands_basic_nodes::payload::{GATE_TICK, hold_reason};
use manyhands_basic_nodes::services::drain;
use manyhands_basic_nodes::wake::wake_listener;
use manyhands_basic_nodes::{ControllerNodes, PortError};
use manyhands_shared::clock::Clock;

use crate::bus::{Bus, Inbound, Shared};
use crate::control::{Control, Ending};

fn open_err(what: &str, e: impl std::fmt::Debug) -> PortError {
    PortError::Open {
        what: what.into(),
        reason: format!("{e:?}"),
    }
}

/// Hands one bus message to the control.
fn take(control: &mut Control, m: Inbound, now: std::time::Instant) {
    match m {
        Inbound::MasterAlive(alive) => control.on_master_alive(alive, now),
        Inbound::Beat(b) => control.on_beat(&b, now),
        Inbound::Garbage(_) => control.on_garbage(),
        Inbound::Decision(d) => control.on_decision(d, now),
    }
}

/// The longest the loop sleeps without a tick or a message: a master gone silent
/// is noticed this late at most, even while the world sends no tick.
const IDLE_WAKE: Duration = Duration::from_millis(50);

/// Runs the loop until the master stops the run or `shared.stop` is set.
pub fn run(
    node: &Node<ipc::Service>,
    nodes: &ControllerNodes,
    bus: &Bus,
    inbox: &Receiver<Inbound>,
    control: &mut Control,
    shared: &Arc<Shared>,
    clock: &Arc<dyn Clock>,
) -> Result<Ending, PortError> {
    let wake = wake_listener(node, control.robot())?;
    let waitset = WaitSetBuilder::new()
        .signal_handling_mode(SignalHandlingMode::Disabled)
        .create::<ipc::Service>()
        .map_err(|e| open_err("waitset", e))?;
    let g_tick = waitset
        .attach_notification(nodes.ticked())
        .map_err(|e| open_err("attach tick", e))?;
    let g_wake = waitset
        .attach_notification(&wake)
        .map_err(|e| open_err("attach wake", e))?;
    let mut last_tick: Option<u64> = None;
    loop {
        let now = clock.now();
        let was_holding = control.holding_reported();
        control.on_time(now);
        // A hold noticed on time goes to the world at once (its answer says the
        // master is lost and awaits nothing), not with the next tick.
        if control.holding_reported() != was_holding
            && let Some(a) = control.reanswer(now)
        {
            nodes.answer_only(a)?;
        }
        for r in control.take_reports() {
            bus.report(&r);
        }
        // Only the listeners that were notified are drained: each drain is a
        // system call, and most wake-ups are a tick alone.
        let (mut ticked, mut drained) = (false, Ok(0));
        waitset
            .wait_and_process_once_with_timeout(
                |id| {
                    if id.has_event_from(&g_tick) {
                        drained = drain(nodes.ticked()).inspect(|&n| ticked = n > 0);
                    }
                    if id.has_event_from(&g_wake)
                        && let Err(e) = drain(&wake)
                    {
                        drained = Err(e);
                    }
                    CallbackProgression::Continue
                },
                IDLE_WAKE,
            )
            .map_err(|e| PortError::Io {
                what: "waitset".into(),
                reason: format!("{e:?}"),
            })?;
        drained?;
        let now = clock.now();
        let mut decided = false;
        let mut beaten = false;
        while let Ok(m) = inbox.try_recv() {
            decided |= matches!(m, Inbound::Decision(_));
            beaten |= matches!(m, Inbound::Beat(_));
            take(control, m, now);
        }
        for r in control.take_reports() {
            bus.report(&r);
        }
        if shared.stop.load(Ordering::Relaxed) {
            return Ok(Ending::Interrupted);
        }
        if let Some(e) = control.ending() {
            // Tell the world this controller is done, so it can end the run.
            if let Some(a) = control.reanswer(now) {
                nodes.answer_only(a)?;
            }
            return Ok(e.clone());
        }
        let frame = nodes.read()?;
        let tick = frame.stamp.tick;
        if ticked && frame.status.hold_reason == hold_reason::STARTING {
            // The world's start gate: say whether we are ready, act on nothing.
            nodes.answer_only(control.gate_answer(frame.stamp, now))?;
        } else if ticked && last_tick != Some(tick) {
            // A new tick: run the behaviors once for it.
            let (cmd, answer) = control.on_tick(&frame, now);
            for r in control.take_reports() {
                bus.report(&r);
            }
            nodes.send(&cmd, answer)?;
            last_tick = Some(tick);
        } else if (ticked || decided)
            && let Some(a) = control.reanswer(now)
        {
            // The same tick again (the world waits at its start gate), or a decision
            // came in after answering: say what we know now.
            nodes.answer_only(a)?;
        }
        shared
            .decision_seq
            .store(control.decision_seq(), Ordering::Relaxed);
        shared.lacking.store(control.lacking(), Ordering::Relaxed);
        shared
            .incarnation
            .store(control.incarnation(), Ordering::Relaxed);
        if tick != GATE_TICK {
            shared.tick.store(tick, Ordering::Relaxed);
        }
        shared
            .holding
            .store(control.holding(now), Ordering::Relaxed);
        if let Ok(mut r) = shared.refused.lock() {
            *r = control.refused();
        }
        if (decided || beaten)
            && let Ok(mut w) = shared.witness.lock()
        {
            let now_w = control.witness();
            if let Some(n) = &now_w
                && !n.decisions.is_empty()
                && w.as_ref() != Some(n)
            {
                tracing::info!(robot = %control.robot(), epoch = n.epoch, seqs = ?n.decisions.iter().map(|d| d.seq).collect::<Vec<_>>(), "witnessing authorizations to a restarted master");
            }
            *w = now_w;
        }
    }
}
