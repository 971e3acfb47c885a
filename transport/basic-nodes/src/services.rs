//! Opening a robot's services with one set of QoS settings, whichever side comes first.

use iceoryx2::port::listener::Listener;
use iceoryx2::port::notifier::Notifier;
use iceoryx2::port::publisher::Publisher;
use iceoryx2::port::subscriber::Subscriber;
use iceoryx2::prelude::*;
use iceoryx2::service::port_factory::publish_subscribe::PortFactory as PubSubFactory;

use manyhands_shared::keys::{
    RobotFrame, answer_event, robot_frame_service, tick_event, wake_event,
};

use crate::error::{PortError, io_err, open_err};

/// The sizes of a publish/subscribe service, the same on every side that opens it.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Qos {
    /// Publishers at once.
    pub publishers: usize,
    /// Subscribers at once.
    pub subscribers: usize,
    /// Nodes using the service at once.
    pub nodes: usize,
    /// Samples a subscriber buffers (the oldest is overwritten past that).
    pub buffer: usize,
    /// Samples a publisher keeps for subscribers that come later.
    pub history: usize,
}

/// A robot's frames: publishers are the world, or a controller and its restarted
/// successor while the dead one's port still awaits cleanup; subscribers the
/// controller, its successor, and an observer; each reads the latest sample.
pub const ROBOT_QOS: Qos = Qos {
    publishers: 4,
    subscribers: 6,
    nodes: 12,
    buffer: 4,
    history: 1,
};

/// Nodes per event service.
const MAX_NODES: usize = 12;

/// Opens (or creates) the pub/sub service of `robot`'s frame `which`.
pub fn pubsub<T>(
    node: &Node<ipc::Service>,
    robot: &str,
    which: RobotFrame,
) -> Result<PubSubFactory<ipc::Service, T, ()>, PortError>
where
    T: std::fmt::Debug + ZeroCopySend + Copy + 'static,
{
    pubsub_named(node, &robot_frame_service(robot, which), ROBOT_QOS)
}

/// Opens (or creates) the pub/sub service `name` with sizes `q`.
pub fn pubsub_named<T>(
    node: &Node<ipc::Service>,
    name: &str,
    q: Qos,
) -> Result<PubSubFactory<ipc::Service, T, ()>, PortError>
where
    T: std::fmt::Debug + ZeroCopySend + Copy + 'static,
{
    let svc_name = ServiceName::new(name).map_err(|e| open_err(name, e))?;
    node.service_builder(&svc_name)
        .publish_subscribe::<T>()
        .max_publishers(q.publishers)
        .max_subscribers(q.subscribers)
        .max_nodes(q.nodes)
        .subscriber_max_buffer_size(q.buffer)
        .history_size(q.history)
        .subscriber_max_borrowed_samples(2)
        .enable_safe_overflow(true)
        .open_or_create()
        .map_err(|e| open_err(name, e))
}

/// A publisher on a factory.
pub fn publisher<T>(
    f: &PubSubFactory<ipc::Service, T, ()>,
    what: &str,
) -> Result<Publisher<ipc::Service, T, ()>, PortError>
where
    T: std::fmt::Debug + ZeroCopySend + Copy + 'static,
{
    f.publisher_builder()
        .max_loaned_samples(2)
        .create()
        .map_err(|e| open_err(format!("publisher {what}"), e))
}

/// A subscriber on a robot's frame, asking for the latest sample already
/// published.
pub fn subscriber<T>(
    f: &PubSubFactory<ipc::Service, T, ()>,
    what: &str,
) -> Result<Subscriber<ipc::Service, T, ()>, PortError>
where
    T: std::fmt::Debug + ZeroCopySend + Copy + 'static,
{
    subscriber_sized(f, what, ROBOT_QOS)
}

/// A subscriber buffering `q.buffer` samples, asking for the publishers' history.
pub fn subscriber_sized<T>(
    f: &PubSubFactory<ipc::Service, T, ()>,
    what: &str,
    q: Qos,
) -> Result<Subscriber<ipc::Service, T, ()>, PortError>
where
    T: std::fmt::Debug + ZeroCopySend + Copy + 'static,
{
    f.subscriber_builder()
        .buffer_size(q.buffer)
        .history_request(q.history)
        .create()
        .map_err(|e| open_err(format!("subscriber {what}"), e))
}

/// Which event service.
#[derive(Debug, Clone, Copy)]
pub enum Event {
    /// World → controller: a tick's sensors are out.
    Tick,
    /// Controller → world: a tick is answered.
    Answer,
    /// Inside an agent: a message from the master arrived.
    Wake,
}

fn event_name(robot: &str, e: Event) -> String {
    match e {
        Event::Tick => tick_event(robot),
        Event::Answer => answer_event(robot),
        Event::Wake => wake_event(robot),
    }
}

/// The two ends of an event service, each present when asked for.
pub type EventPorts = (
    Option<Notifier<ipc::Service>>,
    Option<Listener<ipc::Service>>,
);

/// Opens the event service, returning a notifier, a listener, or both, as asked.
pub fn event(
    node: &Node<ipc::Service>,
    robot: &str,
    e: Event,
    notifier: bool,
    listener: bool,
) -> Result<EventPorts, PortError> {
    let name = event_name(robot, e);
    let svc_name = ServiceName::new(&name).map_err(|err| open_err(&name, err))?;
    let svc = node
        .service_builder(&svc_name)
        .event()
        .max_notifiers(8)
        .max_listeners(8)
        .max_nodes(MAX_NODES)
        .open_or_create()
        .map_err(|err| open_err(&name, err))?;
    let n = if notifier {
        Some(
            svc.notifier_builder()
                .create()
                .map_err(|err| open_err(format!("notifier {name}"), err))?,
        )
    } else {
        None
    };
    let l = if listener {
        Some(
            svc.listener_builder()
                .create()
                .map_err(|err| open_err(format!("listener {name}"), err))?,
        )
    } else {
        None
    };
    Ok((n, l))
}

/// Sends `v` on `p`.
pub fn send<T>(p: &Publisher<ipc::Service, T, ()>, v: T, what: &str) -> Result<(), PortError>
where
    T: std::fmt::Debug + ZeroCopySend + Copy + 'static,
{
    p.send_copy(v)
        .map(|_| ())
        .map_err(|e| io_err(format!("send {what}"), e))
}

/// The latest sample on `s`, if any arrived.
pub fn latest<T>(s: &Subscriber<ipc::Service, T, ()>) -> Result<Option<T>, PortError>
where
    T: std::fmt::Debug + ZeroCopySend + Copy + 'static,
{
    let mut last = None;
    loop {
        match s.receive() {
            Ok(Some(sample)) => last = Some(*sample.payload()),
            Ok(None) => return Ok(last),
            Err(e) => return Err(io_err("receive", e)),
        }
    }
}

/// A WaitSet for a control loop (signals left to the process's own handlers).
pub fn waitset() -> Result<WaitSet<ipc::Service>, PortError> {
    WaitSetBuilder::new()
        .signal_handling_mode(SignalHandlingMode::Disabled)
        .create::<ipc::Service>()
        .map_err(|e| open_err("waitset", e))
}

/// Attaches `listener` to `waitset`: it wakes the waitset's waits.
pub fn attach<'w, 'l>(
    waitset: &'w WaitSet<ipc::Service>,
    listener: &'l Listener<ipc::Service>,
) -> Result<WaitSetGuard<'w, 'l, ipc::Service>, PortError> {
    waitset
        .attach_notification(listener)
        .map_err(|e| open_err("waitset attach", e))
}

/// Drains a listener's pending notifications (without waiting).
pub fn drain(l: &Listener<ipc::Service>) -> Result<u64, PortError> {
    l.try_wait(|_| {}).map_err(|e| io_err("listener", e))
}
