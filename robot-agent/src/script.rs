//! A scripted controller: runs a list of states against a robot's basic nodes with no
//! master — for driving the simulated world in its own tests.

use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Duration;

use manyhands_basic_nodes::config::node;
use manyhands_basic_nodes::iceoryx2::prelude::*;
use manyhands_basic_nodes::payload::{Answer, answer_flags, hold_reason};
use manyhands_basic_nodes::services::drain;
use manyhands_basic_nodes::{ControllerNodes, PortError};
use manyhands_shared::keys::agent_node;
use manyhands_shared::program::RobotState;

use crate::behavior::{Progress, Site, StateRun};

/// What a scripted run did: `(state name, outcome)` per state.
pub type Outcome = Vec<(String, String)>;

/// Runs `states` one after the other on robot `robot` of run `run`, then keeps
/// holding until `stop` is set.
pub fn run(
    run: &str,
    robot: &str,
    states: Vec<RobotState>,
    site: Site,
    stop: &Arc<AtomicBool>,
) -> Result<Outcome, PortError> {
    let n = node(run, &agent_node(robot))?;
    let nodes = ControllerNodes::open(&n, robot)?;
    let ws = WaitSetBuilder::new()
        .signal_handling_mode(SignalHandlingMode::Disabled)
        .create::<ipc::Service>()
        .map_err(|e| PortError::Open {
            what: "waitset".into(),
            reason: format!("{e:?}"),
        })?;
    let _g = ws
        .attach_notification(nodes.ticked())
        .map_err(|e| PortError::Open {
            what: "attach".into(),
            reason: format!("{e:?}"),
        })?;
    let mut queue: std::collections::VecDeque<RobotState> = states.into();
    let mut current = queue.pop_front().map(|s| StateRun::new(s, site));
    let mut outcome = Vec::new();
    let mut last_tick = None;
    while !stop.load(Ordering::Relaxed) {
        ws.wait_and_process_once_with_timeout(
            |_| CallbackProgression::Continue,
            Duration::from_millis(100),
        )
        .map_err(|e| PortError::Io {
            what: "waitset".into(),
            reason: format!("{e:?}"),
        })?;
        if drain(nodes.ticked())? == 0 {
            continue;
        }
        let frame = nodes.read()?;
        let stamp = frame.stamp;
        let answer = Answer {
            stamp,
            decision_seq: 0,
            flags: answer_flags::READY,
            pid: std::process::id(),
        };
        if last_tick == Some(stamp.tick) || frame.status.hold_reason == hold_reason::STARTING {
            nodes.answer_only(answer)?;
            continue;
        }
        last_tick = Some(stamp.tick);
        let cmd = match &mut current {
            Some(run) => {
                let (cmd, p) = run.tick(&frame);
                let done = match p {
                    Progress::StateDone => Some("completed".to_string()),
                    Progress::TimedOut { step, event } => {
                        Some(format!("timed out in step {step} waiting for {event}"))
                    }
                    _ => None,
                };
                if let Some(how) = done {
                    outcome.push((run.state().name.clone(), how.clone()));
                    tracing::info!(robot, state = %run.state().name, %how, "scripted state ended");
                    current = if how == "completed" {
                        queue.pop_front().map(|s| StateRun::new(s, site))
                    } else {
                        None
                    };
                }
                cmd
            }
            None => StateRun::hold(),
        };
        nodes.send(&cmd, answer)?;
    }
    Ok(outcome)
}
