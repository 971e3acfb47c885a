//! Typed publish and subscribe on the fleet's keys: a message type carries its kind,
//! so what a key carries and how it is decoded cannot disagree.

use std::time::Instant;

use manyhands_shared::protocol::{Message, WireError, decode, encode};
use zenoh::{Session, Wait};

use crate::session::BusError;

/// Publishes `msg` on `key`.
pub fn publish<T: Message>(session: &Session, key: &str, msg: &T) -> Result<(), BusError> {
    session
        .put(key, encode(msg))
        .wait()
        .map_err(|e| BusError::Io {
            what: format!("publish on {key}"),
            reason: e.to_string(),
        })
}

/// Subscribes to `key` (an expression: `mh/F/report/*`) for messages of type `T`.
/// `f` gets the sample's key, its arrival time and the message, or why its bytes
/// were refused; it runs on zenoh's receive thread, so it must hand work on and
/// never block. The subscription lives as long as the session.
pub fn subscribe<T, F>(session: &Session, key: &str, f: F) -> Result<(), BusError>
where
    T: Message + Send + 'static,
    F: Fn(&str, Instant, Result<T, WireError>) + Send + Sync + 'static,
{
    session
        .declare_subscriber(key)
        .callback(move |s| {
            let at = Instant::now();
            f(
                s.key_expr().as_str(),
                at,
                decode::<T>(&s.payload().to_bytes()),
            );
        })
        .background()
        .wait()
        .map_err(|e| BusError::Io {
            what: format!("subscribe to {key}"),
            reason: e.to_string(),
        })
}
