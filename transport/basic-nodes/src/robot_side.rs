//! The controller's side of the basic nodes: what a robot agent opens to read its
//! robot's sensor frames and answer them with its command frames. An agent cannot
//! tell a simulated robot from a real one with the same services.

use std::cell::Cell;

use iceoryx2::port::listener::Listener;
use iceoryx2::port::notifier::Notifier;
use iceoryx2::port::publisher::Publisher;
use iceoryx2::port::subscriber::Subscriber;
use iceoryx2::prelude::*;

use manyhands_shared::keys::RobotFrame;

use crate::error::{PortError, io_err};
use crate::payload::{Answer, CommandFrame, Commands, SensorFrame};
use crate::services::{Event, event, latest, publisher, pubsub, send, subscriber};

/// One robot's basic nodes, controller side.
pub struct ControllerNodes {
    robot: String,
    sensors: Subscriber<ipc::Service, SensorFrame, ()>,
    commands: Publisher<ipc::Service, CommandFrame, ()>,
    ticked: Listener<ipc::Service>,
    answered: Notifier<ipc::Service>,
    /// The newest sensor frame read.
    frame: Cell<SensorFrame>,
    /// The last commands sent and the tick they answer: an answer re-sent for that
    /// tick carries them again.
    sent: Cell<Option<(u64, Commands)>>,
}

impl std::fmt::Debug for ControllerNodes {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("ControllerNodes")
            .field("robot", &self.robot)
            .finish_non_exhaustive()
    }
}

impl ControllerNodes {
    /// Opens robot `robot`'s nodes on `node`.
    pub fn open(node: &Node<ipc::Service>, robot: &str) -> Result<ControllerNodes, PortError> {
        let sensors = subscriber(
            &pubsub::<SensorFrame>(node, robot, RobotFrame::Sensors)?,
            &format!("{robot} sensors"),
        )?;
        let commands = publisher(
            &pubsub::<CommandFrame>(node, robot, RobotFrame::Commands)?,
            &format!("{robot} commands"),
        )?;
        let (_, ticked) = event(node, robot, Event::Tick, false, true)?;
        let (answered, _) = event(node, robot, Event::Answer, true, false)?;
        Ok(ControllerNodes {
            robot: robot.to_string(),
            sensors,
            commands,
            ticked: ticked.expect("asked for a listener"),
            answered: answered.expect("asked for a notifier"),
            frame: Cell::new(SensorFrame::default()),
            sent: Cell::new(None),
        })
    }

    /// The robot's id.
    pub fn robot(&self) -> &str {
        &self.robot
    }

    /// The listener woken on every tick (attach it to a WaitSet).
    pub fn ticked(&self) -> &Listener<ipc::Service> {
        &self.ticked
    }

    /// The newest sensor frame: the one that arrived last, or, when none arrived
    /// since the last read, the previous one again (compare stamps to know).
    pub fn read(&self) -> Result<SensorFrame, PortError> {
        if let Some(f) = latest(&self.sensors)? {
            self.frame.set(f);
        }
        Ok(self.frame.get())
    }

    /// Publishes the commands and the answer of a tick in one frame, then notifies
    /// the world: one sample and one wake-up.
    pub fn send(&self, c: &Commands, answer: Answer) -> Result<(), PortError> {
        self.sent.set(Some((answer.stamp.tick, *c)));
        self.publish(CommandFrame {
            answer,
            commands: *c,
            has_commands: 1,
        })
    }

    /// Publishes an updated answer (a newer decision seen, the start gate's flags),
    /// then notifies the world. For the tick last answered with commands the frame
    /// carries those commands again; for any other, none.
    pub fn answer_only(&self, answer: Answer) -> Result<(), PortError> {
        let frame = match self.sent.get() {
            Some((tick, commands)) if tick == answer.stamp.tick => CommandFrame {
                answer,
                commands,
                has_commands: 1,
            },
            _ => CommandFrame {
                answer,
                ..CommandFrame::default()
            },
        };
        self.publish(frame)
    }

    fn publish(&self, frame: CommandFrame) -> Result<(), PortError> {
        send(&self.commands, frame, "commands")?;
        self.answered
            .notify()
            .map(|_| ())
            .map_err(|e| io_err(format!("{} answer", self.robot), e))
    }
}
