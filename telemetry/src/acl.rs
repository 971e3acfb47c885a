//! Access-control denials counted: zenoh's router drops what its access control
//! denies and says so only in TRACE events of its `access_control` module. This
//! layer listens to those events alone (its own filter; the process's logs are not
//! made any louder) and counts every denial by identity, action and key, in a table
//! of bounded size, for the master's status and its rate-limited summary line.

use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::sync::Mutex;

use tracing::field::{Field, Visit};
use tracing_subscriber::Layer;
use tracing_subscriber::filter::Targets;

/// The zenoh module whose events say what the access control decided.
pub const TARGET: &str = "zenoh::net::routing::interceptor::access_control";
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
    let mut subjects = SUBJECTS.lock().unwrap_or_else(|p| p.into_inner());
    let who = match who.split_once(" on ") {
        Some((zid, subject)) => {
            if subjects.len() < MAX_ENTRIES || subjects.contains_key(zid) {
                subjects.insert(zid.to_string(), subject.to_string());
            }
            subject.to_string()
        }
        None => subjects
            .get(who)
            .cloned()
            .unwrap_or_else(|| who.to_string()),
    };
    Some((who, what.to_string()))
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

impl<S: tracing::Subscriber> Layer<S> for Counter {
    fn on_event(&self, event: &tracing::Event<'_>, _: tracing_subscriber::layer::Context<'_, S>) {
        let mut m = Message::default();
        event.record(&mut m);
        if m.0.contains(" is unauthorized to ") {
            count(&m.0);
        }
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
    fn both_phrasings_are_counted_under_the_subject() {
        count("a1b2 on agent-lift-1 is unauthorized to Put on mh/f/decision");
        count("Using cached result: a1b2 is unauthorized to Put on mh/f/decision");
        count("Using cached result: ffee is unauthorized to Put on mh/f/decision");
        count("a1b2 on agent-lift-1 is authorized to Put on mh/f/report/lift-1");
        let d = denials();
        assert_eq!(d.total, 3);
        assert_eq!(d.by["agent-lift-1: Put on mh/f/decision"], 2);
        assert_eq!(d.by["ffee: Put on mh/f/decision"], 1);
    }
}
