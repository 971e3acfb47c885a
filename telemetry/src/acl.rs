//! Access-control denials counted: zenoh's router drops what its access control
//! denies and says so only in TRACE events of its `access_control` module. This
//! layer listens to those events alone (its own filter; the process's logs are not
//! made any louder) and counts every denied *ingress data message* — a put, delete,
//! query or reply a peer sent and was refused — by identity (its certificate's
//! common name), action and key, in a table of bounded size, for the master's
//! status and its rate-limited summary line. Egress denials (the router not
//! forwarding to a peer that may not see it) and denied declarations (zenoh checks
//! each declaration against every kind in its interest protocol) are routine and
//! not counted.

use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::sync::Mutex;

use tracing::field::{Field, Visit};
use tracing_subscriber::Layer;
use tracing_subscriber::filter::Targets;

/// The zenoh module whose events say what the access control decided.
pub const TARGET: &str = "zenoh::net::routing::interceptor::access_control";
/// The data messages whose denial is counted. zenoh also checks every
/// declaration of a peer against each kind of declaration as part of its interest
/// protocol (a liveliness subscriber is checked as a queryable and a token too),
/// so denied declarations are routine and not counted.
const DATA: [&str; 4] = ["Put ", "Delete ", "Query ", "Reply "];
/// The most (identity, action, key) entries kept; the rest are counted together.
pub const MAX_ENTRIES: usize = 256;
/// Where denials beyond [`MAX_ENTRIES`] distinct entries are counted.
pub const OTHER: &str = "(others)";

/// What was denied so far.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct Denials {
    /// Every denial.
    pub total: u64,
    /// Per "IDENTITY: ACTION on KEY" (the identity is the certificate's subject
    /// when zenoh names it, else the zenoh session id).
    pub by: BTreeMap<String, u64>,
}

static DENIALS: Mutex<Option<Denials>> = Mutex::new(None);
/// zenoh session id → subject name, learned from events that name both.
static SUBJECTS: Mutex<BTreeMap<String, String>> = Mutex::new(BTreeMap::new());

/// The denials counted so far in this process.
pub fn denials() -> Denials {
    DENIALS
        .lock()
        .unwrap_or_else(|p| p.into_inner())
        .clone()
        .unwrap_or_default()
}

/// One denial, from one of zenoh's two phrasings:
/// `ZID on SUBJECT is unauthorized to ACTION on KEY` and
/// `Using cached result: ZID is unauthorized to ACTION on KEY`.
fn parse(message: &str) -> Option<(String, String)> {
    let message = message
        .strip_prefix("Using cached result: ")
        .unwrap_or(message);
    let (who, what) = message.split_once(" is unauthorized to ")?;
    if !what.contains("(ingress)") || !DATA.iter().any(|d| what.starts_with(d)) {
        return None;
    }
    let mut subjects = SUBJECTS.lock().unwrap_or_else(|p| p.into_inner());
    let who = match who.split_once(" on ") {
        Some((zid, subject)) => {
            let name = common_name(subject).unwrap_or(subject).to_string();
            if subjects.len() < MAX_ENTRIES || subjects.contains_key(zid) {
                subjects.insert(zid.to_string(), name.clone());
            }
            name
        }
        None => subjects
            .get(who)
            .cloned()
            .unwrap_or_else(|| who.to_string()),
    };
    Some((who, what.to_string()))
}

/// Learns the zenoh session id → certificate name an uncached decision shows, for
/// the cached ones, which name only the session.
fn learn(m: &str) {
    let Some((who, _)) = m
        .split_once(" is unauthorized to ")
        .or_else(|| m.split_once(" is authorized to "))
    else {
        return;
    };
    let Some((zid, subject)) = who.split_once(" on ") else {
        return;
    };
    let name = common_name(subject).unwrap_or(subject).to_string();
    let mut subjects = SUBJECTS.lock().unwrap_or_else(|p| p.into_inner());
    if subjects.len() < MAX_ENTRIES || subjects.contains_key(zid) {
        subjects.insert(zid.to_string(), name);
    }
}

/// The certificate's common name in zenoh's words for a subject
/// (`Interface(lo)+CertCommonName(agent-lift-1)+Transport(Tls)+…`).
fn common_name(subject: &str) -> Option<&str> {
    let rest = subject.split_once("CertCommonName(")?.1;
    rest.split_once(')').map(|(cn, _)| cn)
}

fn count(message: &str) {
    let Some((who, what)) = parse(message) else {
        return;
    };
    let mut d = DENIALS.lock().unwrap_or_else(|p| p.into_inner());
    let d = d.get_or_insert_with(Denials::default);
    d.total += 1;
    let entry = format!("{who}: {what}");
    let entry = if d.by.contains_key(&entry) || d.by.len() < MAX_ENTRIES {
        entry
    } else {
        OTHER.to_string()
    };
    *d.by.entry(entry).or_default() += 1;
}

/// The message of an event, formatted.
#[derive(Default)]
struct Message(String);

impl Visit for Message {
    fn record_debug(&mut self, field: &Field, value: &dyn std::fmt::Debug) {
        if field.name() == "message" {
            let _ = write!(self.0, "{value:?}");
        }
    }
    fn record_str(&mut self, field: &Field, value: &str) {
        if field.name() == "message" {
            self.0.push_str(value);
        }
    }
}

struct Counter;

thread_local! {
    /// The key whose permissions zenoh is computing on this thread (its cache of
    /// a declared key expression): the decisions that follow for that key are the
    /// computation's, not messages of a peer, and are not counted.
    static CACHING: std::cell::RefCell<Option<String>> = const { std::cell::RefCell::new(None) };
}

/// Takes one event of zenoh's access control, in order on its thread.
fn on_message(m: &str) {
    if let Some(rest) = m.strip_prefix("ACL (ingress): caching permissions for `") {
        let key = rest.split('`').next().unwrap_or("").to_string();
        CACHING.with(|c| *c.borrow_mut() = Some(key));
        return;
    }
    let cached = m.starts_with("Using cached result: ");
    let key = m.rsplit(" on ").next().unwrap_or("");
    let computing = !cached && CACHING.with(|c| c.borrow().as_deref() == Some(key));
    learn(m);
    if !computing {
        CACHING.with(|c| *c.borrow_mut() = None);
        if m.contains(" is unauthorized to ") {
            count(m);
        }
    }
}

impl<S: tracing::Subscriber> Layer<S> for Counter {
    fn on_event(&self, event: &tracing::Event<'_>, _: tracing_subscriber::layer::Context<'_, S>) {
        let mut m = Message::default();
        event.record(&mut m);
        on_message(&m.0);
    }
}

/// The counting layer, filtered to zenoh's access-control events.
pub fn layer<S>() -> impl Layer<S>
where
    S: tracing::Subscriber + for<'a> tracing_subscriber::registry::LookupSpan<'a>,
{
    Counter.with_filter(Targets::new().with_target(TARGET, tracing::Level::TRACE))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn both_phrasings_of_ingress_denials_are_counted_under_the_subject() {
        // A cache computed for a declared key: not a message of the peer.
        on_message("ACL (ingress): caching permissions for `mh/f/decision` ...");
        on_message(
            "a1b2 on Interface(lo)+CertCommonName(agent-lift-1)+Transport(Tls)+a1b2 is \
             unauthorized to Put (ingress) on mh/f/decision",
        );
        on_message("Using cached result: a1b2 is unauthorized to Put (ingress) on mh/f/decision");
        // A put on a key never declared: checked without a cache.
        on_message(
            "a1b2 on Interface(lo)+CertCommonName(agent-lift-1)+Transport(Tls)+a1b2 is \
             unauthorized to Put (ingress) on mh/f/report/lift-2",
        );
        on_message("Using cached result: ffee is unauthorized to Put (ingress) on mh/f/decision");
        on_message("a1b2 on agent-lift-1 is authorized to Put (ingress) on mh/f/report/lift-1");
        on_message("a1b2 on agent-lift-1 is unauthorized to Declare Subscriber (egress) on mh/f/x");
        let d = denials();
        assert_eq!(d.total, 3, "{d:?}");
        assert_eq!(d.by["agent-lift-1: Put (ingress) on mh/f/decision"], 1);
        assert_eq!(d.by["agent-lift-1: Put (ingress) on mh/f/report/lift-2"], 1);
        assert_eq!(d.by["ffee: Put (ingress) on mh/f/decision"], 1);
    }
}
