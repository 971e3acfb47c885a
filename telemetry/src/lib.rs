//! Tracing for every manyhands process, set up the same way:
//!
//! - human-readable logs on stderr, filtered by `MANYHANDS_LOG` (default
//!   `info,zenoh=warn`), coloured only on a terminal;
//! - when `MANYHANDS_TRACE_DIR` is set (`fleet run` sets it to the run directory's
//!   `trace/`), every span and event also goes as one JSON object per line to
//!   `<dir>/<process>.jsonl`, with wall-clock timestamps: `fleet timeline` merges
//!   these files into the run's timeline.
//!
//! Field names the timeline relies on are constants here, so writers and the reader
//! agree: every event and span about the fleet carries [`RUN`], and where they apply
//! [`ROBOT`], [`STATE`] and [`SEQ`].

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
/// The environment variable with the log filter.
pub const LOG_ENV: &str = "MANYHANDS_LOG";

/// Where process `process` writes its JSON trace, if tracing to files is on.
pub fn trace_file(process: &str) -> Option<PathBuf> {
    std::env::var_os(TRACE_DIR_ENV).map(|d| PathBuf::from(d).join(format!("{process}.jsonl")))
}

/// Sets up tracing for process `process` (`world`, `master`, `agent-lift-1`, …).
/// Never fails the process: a trace file that cannot be created is reported on
/// stderr and skipped.
pub fn init(process: &str) {
    let filter =
        || EnvFilter::try_from_env(LOG_ENV).unwrap_or_else(|_| EnvFilter::new("info,zenoh=warn"));
    let stderr = tracing_subscriber::fmt::layer()
        .with_writer(std::io::stderr)
        .with_ansi(std::io::stderr().is_terminal());
    let file = trace_file(process).and_then(|path| {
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
                    .with_span_list(true),
            ),
            Err(e) => {
                eprintln!("{process}: cannot write trace {}: {e}", path.display());
                None
            }
        }
    });
    let _ = tracing_subscriber::registry()
        .with(stderr.with_filter(filter()))
        .with(file.map(|f| f.with_filter(EnvFilter::new("info,zenoh=warn,manyhands_agent=info"))))
        .try_init();
}
