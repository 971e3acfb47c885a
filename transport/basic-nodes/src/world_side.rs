//! The robot's side of the basic nodes: what the world (or a real robot's driver)
//! opens to publish its sensor frames and take its controller's command frames.

use iceoryx2::port::listener::Listener;
use iceoryx2::port::notifier::Notifier;
use iceoryx2::port::publisher::Publisher;
use iceoryx2::port::subscriber::Subscriber;
use iceoryx2::prelude::*;

use manyhands_shared::keys::RobotFrame;

use crate::error::{PortError, io_err};
use crate::payload::{CommandFrame, SensorFrame};
use crate::services::{Event, event, latest, publisher, pubsub, send, subscriber};

/// One robot's basic nodes, world side.
pub struct RobotNodes {
    robot: String,
    sensors: Publisher<ipc::Service, SensorFrame, ()>,
    commands: Subscriber<ipc::Service, CommandFrame, ()>,
    tick: Notifier<ipc::Service>,
    answered: Listener<ipc::Service>,
}

impl std::fmt::Debug for RobotNodes {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("RobotNodes")
            .field("robot", &self.robot)
            .finish_non_exhaustive()
    }
}

impl RobotNodes {
    /// Opens robot `robot`'s nodes on `node`.
    pub fn open(node: &Node<ipc::Service>, robot: &str) -> Result<RobotNodes, PortError> {
        let sensors = publisher(
            &pubsub::<SensorFrame>(node, robot, RobotFrame::Sensors)?,
            &format!("{robot} sensors"),
        )?;
        let commands = subscriber(
            &pubsub::<CommandFrame>(node, robot, RobotFrame::Commands)?,
            &format!("{robot} commands"),
        )?;
        let (tick, _) = event(node, robot, Event::Tick, true, false)?;
        let (_, answered) = event(node, robot, Event::Answer, false, true)?;
        Ok(RobotNodes {
            robot: robot.to_string(),
            sensors,
            commands,
            tick: tick.expect("asked for a notifier"),
            answered: answered.expect("asked for a listener"),
        })
    }

    /// The robot's id.
    pub fn robot(&self) -> &str {
        &self.robot
    }

    /// Publishes one tick's sensor frame, then notifies the controller: one sample
    /// and one wake-up.
    pub fn publish(&self, f: &SensorFrame) -> Result<(), PortError> {
        send(&self.sensors, *f, "sensors")?;
        self.tick
            .notify()
            .map(|_| ())
            .map_err(|e| io_err(format!("{} tick", self.robot), e))
    }

    /// The controller's newest command frame, if one arrived since the last read.
    pub fn receive(&self) -> Result<Option<CommandFrame>, PortError> {
        latest(&self.commands)
    }

    /// The listener woken by the controller's answers (attach it to a WaitSet).
    pub fn answered(&self) -> &Listener<ipc::Service> {
        &self.answered
    }
}
