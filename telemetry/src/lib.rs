//! Tracing for every manyhands process, set up the same way.
//!
//! - [`init`], for the fleet's processes (world, master, agents): human-readable
//!   logs on stderr — which the launcher sends to the run's `logs/<process>.log` —
//!   filtered by `MANYHANDS_LOG` (else `RUST_LOG`, else [`DEFAULT_FILTER`]),
//!   coloured only on a terminal;
//! - [`console`], for a command a person runs at a terminal (`fleet`): only
//!   warnings and errors on stderr unless `-v`/`-q` or the environment say
//!   otherwise, everything from info up in a log file once there is one;
//! - in both, when `MANYHANDS_TRACE_DIR` is set (`fleet run` sets it to the run
//!   directory's `trace/`), every span and event also goes as one JSON object per
//!   line to `<dir>/<process>.jsonl`, with wall-clock timestamps: `fleet timeline`
//!   merges these files into the run's timeline.
//!
//! Field names the timeline relies on are constants here, so writers and the reader
//! agree: every event and span about the fleet carries [`RUN`], and where they apply
//! [`ROBOT`], [`STATE`] and [`SEQ`].
//!
//! Layout: this file holds [`init`], the JSON trace layer and the field names;
//! [`console`] the terminal commands' logging; [`signals`] SIGTERM and SIGINT as a
//! flag the loops check, the same in every process; [`acl`] the bus router's
//! access-control denials, counted.

pub mod acl;
pub mod console;
pub mod signals;

use std::io::IsTerminal;
use std::path::PathBuf;

use tracing_subscriber::fmt::format::FmtSpan;
use tracing_subscriber::layer::SubscriberExt;
use tracing_subscriber::util::SubscriberInitExt;
use tracing_subscriber::{EnvFilter, Layer};

/// Field: the run (fleet) id.
pub const RUN: &str = "run";
/// Field: the robot id.
pub const ROBOT: &str = "robot";
/// Field: the state's name.
pub const STATE: &str = "state";
/// Field: a decision's sequence number.
pub const SEQ: &str = "seq";

/// The environment variable naming the directory of JSON trace files.
pub const TRACE_DIR_ENV: &str = "MANYHANDS_TRACE_DIR";
/// The environment variable with the log filter (`RUST_LOG`'s syntax); it wins over
/// `RUST_LOG`.
pub const LOG_ENV: &str = "MANYHANDS_LOG";

/// zenoh, at warnings — but not its start-up chatter: "Unable to connect" while an
/// agent dials a master that does not listen yet (it retries, and connects),
/// "Scouting delay elapsed" and "Gossip is disabled" (the fleet's star topology
/// turns scouting and gossip off on purpose). Its errors still show.
pub const ZENOH_QUIET: &str = zenoh_quiet!();
macro_rules! zenoh_quiet {
    () => {
        "zenoh=warn,zenoh::net::runtime::orchestrator=error,zenoh::net::routing::hat=error"
    };
}
use zenoh_quiet;

/// The log filter of a fleet process when the environment names none: info, and
/// zenoh's warnings as [`ZENOH_QUIET`] says.
pub const DEFAULT_FILTER: &str = concat!("info,", zenoh_quiet!());

/// The filter the environment asks for: `MANYHANDS_LOG`, else `RUST_LOG` (unset or
/// empty: none).
pub fn env_filter() -> Option<String> {
    [LOG_ENV, "RUST_LOG"]
        .iter()
        .filter_map(|k| std::env::var(k).ok())
        .find(|v| !v.trim().is_empty())
}

/// The filter a fleet process logs with: the environment's, else [`DEFAULT_FILTER`].
/// The launcher hands it to its children as `MANYHANDS_LOG`.
pub fn process_filter() -> String {
    env_filter().unwrap_or_else(|| DEFAULT_FILTER.to_string())
}

/// `spec` as a filter; a spec that does not parse is reported on stderr and the
/// default used instead, so a typo never silences a process.
fn parse_filter(spec: &str, process: &str) -> EnvFilter {
    EnvFilter::try_new(spec).unwrap_or_else(|e| {
        eprintln!("{process}: ignoring the log filter {spec:?} ({e}); using {DEFAULT_FILTER:?}");
        EnvFilter::new(DEFAULT_FILTER)
    })
}

/// Where process `process` writes its JSON trace, if tracing to files is on.
pub fn trace_file(process: &str) -> Option<PathBuf> {
    std::env::var_os(TRACE_DIR_ENV).map(|d| PathBuf::from(d).join(format!("{process}.jsonl")))
}

/// The JSON trace layer of `process`, when tracing to files is on. Never fails the
/// process: a trace file that cannot be created is reported on stderr and skipped.
fn trace_layer<S>(process: &str) -> Option<impl Layer<S>>
where
    S: tracing::Subscriber + for<'a> tracing_subscriber::registry::LookupSpan<'a>,
{
    let path = trace_file(process)?;
    if let Some(dir) = path.parent() {
        let _ = std::fs::create_dir_all(dir);
    }
    match std::fs::OpenOptions::new()
        .create(true)
        .append(true)
        .open(&path)
    {
        Ok(f) => Some(
            tracing_subscriber::fmt::layer()
                .json()
                .with_writer(std::sync::Mutex::new(f))
                .with_span_events(FmtSpan::NEW | FmtSpan::CLOSE)
                .with_current_span(true)
                .with_span_list(true)
                .with_filter(EnvFilter::new(DEFAULT_FILTER)),
        ),
        Err(e) => {
            eprintln!("{process}: cannot write trace {}: {e}", path.display());
            None
        }
    }
}

/// Sets up tracing for fleet process `process` (`world`, `master`, `agent-lift-1`,
/// …): logs on stderr filtered by [`process_filter`], and the JSON trace.
pub fn init(process: &str) {
    init_with(process, false);
}

/// As [`init`], and counts what the bus's access control denies ([`acl`]): for the
/// process that routes the fleet's bus (the master).
pub fn init_router(process: &str) {
    init_with(process, true);
}

fn init_with(process: &str, count_acl: bool) {
    let stderr = tracing_subscriber::fmt::layer()
        .with_writer(std::io::stderr)
        .with_ansi(std::io::stderr().is_terminal())
        .with_filter(parse_filter(&process_filter(), process));
    let _ = tracing_subscriber::registry()
        .with(stderr)
        .with(trace_layer(process))
        .with(count_acl.then(acl::layer))
        .try_init();
}
