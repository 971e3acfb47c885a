//! Waking a control loop from another thread of the same process: iceoryx2 ports
//! are not `Send`, so the thread that receives the master's messages owns its own
//! node and notifier, and the control loop waits on the listener with its ticks.

use iceoryx2::port::listener::Listener;
use iceoryx2::port::notifier::Notifier;
use iceoryx2::prelude::*;

use crate::config::node;
use crate::error::{PortError, io_err};
use crate::services::{Event, event};

/// The notifying half, owned by one thread.
pub struct Waker {
    notifier: Notifier<ipc::Service>,
    _node: Node<ipc::Service>,
}

impl std::fmt::Debug for Waker {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str("Waker")
    }
}

impl Waker {
    /// Creates a waker for robot `robot`'s control loop in run `run`, with its own
    /// node (call it on the thread that will use it).
    pub fn new(run: &str, robot: &str) -> Result<Waker, PortError> {
        let n = node(run, &manyhands_shared::keys::waker_node(robot))?;
        let (notifier, _) = event(&n, robot, Event::Wake, true, false)?;
        Ok(Waker {
            notifier: notifier.expect("asked for a notifier"),
            _node: n,
        })
    }

    /// Wakes the control loop.
    pub fn wake(&self) -> Result<(), PortError> {
        self.notifier
            .notify()
            .map(|_| ())
            .map_err(|e| io_err("wake", e))
    }
}

/// The listening half, for the control loop's WaitSet.
pub fn wake_listener(
    node: &Node<ipc::Service>,
    robot: &str,
) -> Result<Listener<ipc::Service>, PortError> {
    let (_, l) = event(node, robot, Event::Wake, false, true)?;
    Ok(l.expect("asked for a listener"))
}
