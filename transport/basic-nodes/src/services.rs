//! Opening a robot's services with one set of QoS settings, whichever side comes first.

use iceoryx2::port::listener::Listener;
use iceoryx2::port::notifier::Notifier;
use iceoryx2::port::publisher::Publisher;
use iceoryx2::port::subscriber::Subscriber;
use iceoryx2::prelude::*;
use iceoryx2::service::port_factory::publish_subscribe::PortFactory as PubSubFactory;

use manyhands_shared::keys::{BasicNode, answer_event, basic_node_service, tick_event, wake_event};

use crate::error::{PortError, io_err, open_err};

/// Publishers per service: the world, or a controller and its restarted successor
/// while the dead one's port still awaits cleanup.
const MAX_PUBLISHERS: usize = 4;
/// Subscribers per service: the controller, its successor, and an observer.
const MAX_SUBSCRIBERS: usize = 6;
/// Nodes per service.
const MAX_NODES: usize = 12;

/// Opens (or creates) the pub/sub service of `robot`'s `node`.
pub fn pubsub<T>(
    node: &Node<ipc::Service>,
    robot: &str,
    which: BasicNode,
) -> Result<PubSubFactory<ipc::Service, T, ()>, PortError>
where
    T: std::fmt::Debug + ZeroCopySend + Copy + 'static,
{
    let name = basic_node_service(robot, which);
    let svc_name = ServiceName::new(&name).map_err(|e| open_err(&name, e))?;
    node.service_builder(&svc_name)
        .publish_subscribe::<T>()
        .max_publishers(MAX_PUBLISHERS)
        .max_subscribers(MAX_SUBSCRIBERS)
        .max_nodes(MAX_NODES)
        .subscriber_max_buffer_size(4)
        .history_size(1)
        .subscriber_max_borrowed_samples(2)
        .enable_safe_overflow(true)
        .open_or_create()
        .map_err(|e| open_err(&name, e))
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

/// A subscriber on a factory, asking for the latest sample already published.
pub fn subscriber<T>(
    f: &PubSubFactory<ipc::Service, T, ()>,
    what: &str,
) -> Result<Subscriber<ipc::Service, T, ()>, PortError>
where
    T: std::fmt::Debug + ZeroCopySend + Copy + 'static,
{
    f.subscriber_builder()
        .buffer_size(4)
        .history_request(1)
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

/// Drains a listener's pending notifications (without waiting).
pub fn drain(l: &Listener<ipc::Service>) -> Result<u64, PortError> {
    l.try_wait(|_| {}).map_err(|e| io_err("listener", e))
}
