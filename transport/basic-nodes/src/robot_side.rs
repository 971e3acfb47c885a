//! The controller's side of the basic nodes: what a robot agent opens to read its
//! robot's sensors and command its motors. An agent cannot tell a simulated robot
//! from a real one with the same services.

use iceoryx2::port::listener::Listener;
use iceoryx2::port::notifier::Notifier;
use iceoryx2::port::publisher::Publisher;
use iceoryx2::port::subscriber::Subscriber;
use iceoryx2::prelude::*;

use manyhands_shared::keys::BasicNode;

use crate::error::{PortError, io_err};
use crate::payload::*;
use crate::services::{Event, event, latest, publisher, pubsub, send, subscriber};

/// One robot's basic nodes, controller side.
pub struct ControllerNodes {
    robot: String,
    jaw_force: Subscriber<ipc::Service, JawForce, ()>,
    contact: Subscriber<ipc::Service, Contact, ()>,
    opening: Subscriber<ipc::Service, Opening, ()>,
    lift_height: Subscriber<ipc::Service, LiftHeight, ()>,
    odometry: Subscriber<ipc::Service, Odometry, ()>,
    imu: Subscriber<ipc::Service, Imu, ()>,
    range: Subscriber<ipc::Service, Range, ()>,
    load: Subscriber<ipc::Service, Load, ()>,
    status: Subscriber<ipc::Service, Status, ()>,
    base: Publisher<ipc::Service, BaseCommand, ()>,
    lift: Publisher<ipc::Service, LiftCommand, ()>,
    gripper: Publisher<ipc::Service, GripperCommand, ()>,
    answer: Publisher<ipc::Service, Answer, ()>,
    ticked: Listener<ipc::Service>,
    answered: Notifier<ipc::Service>,
    frame: std::cell::Cell<SensorFrame>,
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
        let (_, ticked) = event(node, robot, Event::Tick, false, true)?;
        let (answered, _) = event(node, robot, Event::Answer, true, false)?;
        Ok(ControllerNodes {
            robot: robot.to_string(),
            jaw_force: subr!(JawForce, BasicNode::JawForce),
            contact: subr!(Contact, BasicNode::Contact),
            opening: subr!(Opening, BasicNode::Opening),
            lift_height: subr!(LiftHeight, BasicNode::LiftHeight),
            odometry: subr!(Odometry, BasicNode::Odometry),
            imu: subr!(Imu, BasicNode::Imu),
            range: subr!(Range, BasicNode::Range),
            load: subr!(Load, BasicNode::Load),
            status: subr!(Status, BasicNode::Status),
            base: pubr!(BaseCommand, BasicNode::BaseMotor),
            lift: pubr!(LiftCommand, BasicNode::LiftMotor),
            gripper: pubr!(GripperCommand, BasicNode::GripperMotor),
            answer: pubr!(Answer, BasicNode::Answer),
            ticked: ticked.expect("asked for a listener"),
            answered: answered.expect("asked for a notifier"),
            frame: std::cell::Cell::new(SensorFrame::default()),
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

    /// Reads the newest sample of every sensor into the frame and returns it. Parts
    /// that sent nothing new keep their previous value; compare stamps to know.
    pub fn read(&self) -> Result<SensorFrame, PortError> {
        let mut frame = self.frame.get();
        macro_rules! upd {
            ($field:ident, $sub:ident) => {
                if let Some(v) = latest(&self.$sub)? {
                    frame.$field = v;
                }
            };
        }
        upd!(jaw_force, jaw_force);
        upd!(contact, contact);
        upd!(opening, opening);
        upd!(lift, lift_height);
        upd!(odometry, odometry);
        upd!(imu, imu);
        upd!(range, range);
        upd!(load, load);
        upd!(status, status);
        self.frame.set(frame);
        Ok(frame)
    }

    /// Publishes the commands and the answer of a tick, then notifies the world.
    pub fn send(&self, c: &CommandFrame, answer: Answer) -> Result<(), PortError> {
        send(&self.base, c.base, "base")?;
        send(&self.lift, c.lift, "lift")?;
        send(&self.gripper, c.gripper, "gripper")?;
        self.answer_only(answer)
    }

    /// Publishes an updated answer for a tick already answered (a newer decision
    /// seen), then notifies the world.
    pub fn answer_only(&self, answer: Answer) -> Result<(), PortError> {
        send(&self.answer, answer, "answer")?;
        self.answered
            .notify()
            .map(|_| ())
            .map_err(|e| io_err(format!("{} answer", self.robot), e))
    }
}
