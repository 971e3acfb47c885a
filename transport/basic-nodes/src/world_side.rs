//! The robot's side of the basic nodes: what the world (or a real robot's driver)
//! opens to publish sensors and take motor commands.

use iceoryx2::port::listener::Listener;
use iceoryx2::port::notifier::Notifier;
use iceoryx2::port::publisher::Publisher;
use iceoryx2::port::subscriber::Subscriber;
use iceoryx2::prelude::*;

use manyhands_shared::keys::BasicNode;

use crate::error::{PortError, io_err};
use crate::payload::*;
use crate::services::{Event, event, latest, publisher, pubsub, send, subscriber};

/// The latest command of each motor node, as received.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct Received {
    /// Base command, if one arrived since the last read.
    pub base: Option<BaseCommand>,
    /// Lift command.
    pub lift: Option<LiftCommand>,
    /// Gripper command.
    pub gripper: Option<GripperCommand>,
    /// The controller's answer.
    pub answer: Option<Answer>,
}

/// One robot's basic nodes, world side.
pub struct RobotNodes {
    robot: String,
    jaw_force: Publisher<ipc::Service, JawForce, ()>,
    contact: Publisher<ipc::Service, Contact, ()>,
    opening: Publisher<ipc::Service, Opening, ()>,
    lift_height: Publisher<ipc::Service, LiftHeight, ()>,
    odometry: Publisher<ipc::Service, Odometry, ()>,
    imu: Publisher<ipc::Service, Imu, ()>,
    range: Publisher<ipc::Service, Range, ()>,
    load: Publisher<ipc::Service, Load, ()>,
    status: Publisher<ipc::Service, Status, ()>,
    base: Subscriber<ipc::Service, BaseCommand, ()>,
    lift: Subscriber<ipc::Service, LiftCommand, ()>,
    gripper: Subscriber<ipc::Service, GripperCommand, ()>,
    answer: Subscriber<ipc::Service, Answer, ()>,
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
        macro_rules! pubr {
            ($t:ty, $n:expr) => {{
                let f = pubsub::<$t>(node, robot, $n)?;
                publisher(&f, &format!("{robot} {:?}", $n))?
            }};
        }
        macro_rules! subr {
            ($t:ty, $n:expr) => {{
                let f = pubsub::<$t>(node, robot, $n)?;
                subscriber(&f, &format!("{robot} {:?}", $n))?
            }};
        }
        let (tick, _) = event(node, robot, Event::Tick, true, false)?;
        let (_, answered) = event(node, robot, Event::Answer, false, true)?;
        Ok(RobotNodes {
            robot: robot.to_string(),
            jaw_force: pubr!(JawForce, BasicNode::JawForce),
            contact: pubr!(Contact, BasicNode::Contact),
            opening: pubr!(Opening, BasicNode::Opening),
            lift_height: pubr!(LiftHeight, BasicNode::LiftHeight),
            odometry: pubr!(Odometry, BasicNode::Odometry),
            imu: pubr!(Imu, BasicNode::Imu),
            range: pubr!(Range, BasicNode::Range),
            load: pubr!(Load, BasicNode::Load),
            status: pubr!(Status, BasicNode::Status),
            base: subr!(BaseCommand, BasicNode::BaseMotor),
            lift: subr!(LiftCommand, BasicNode::LiftMotor),
            gripper: subr!(GripperCommand, BasicNode::GripperMotor),
            answer: subr!(Answer, BasicNode::Answer),
            tick: tick.expect("asked for a notifier"),
            answered: answered.expect("asked for a listener"),
        })
    }

    /// The robot's id.
    pub fn robot(&self) -> &str {
        &self.robot
    }

    /// Publishes one tick's sensors, then notifies the controller.
    pub fn publish(&self, f: &SensorFrame) -> Result<(), PortError> {
        send(&self.jaw_force, f.jaw_force, "jaw_force")?;
        send(&self.contact, f.contact, "contact")?;
        send(&self.opening, f.opening, "opening")?;
        send(&self.lift_height, f.lift, "lift_height")?;
        send(&self.odometry, f.odometry, "odometry")?;
        send(&self.imu, f.imu, "imu")?;
        send(&self.range, f.range, "range")?;
        send(&self.load, f.load, "load")?;
        send(&self.status, f.status, "status")?;
        self.tick
            .notify()
            .map(|_| ())
            .map_err(|e| io_err(format!("{} tick", self.robot), e))
    }

    /// The latest command of each motor and the latest answer.
    pub fn receive(&self) -> Result<Received, PortError> {
        Ok(Received {
            base: latest(&self.base)?,
            lift: latest(&self.lift)?,
            gripper: latest(&self.gripper)?,
            answer: latest(&self.answer)?,
        })
    }

    /// The listener woken by the controller's answers (attach it to a WaitSet).
    pub fn answered(&self) -> &Listener<ipc::Service> {
        &self.answered
    }
}
