//! Logging for a command a person runs at a terminal (`fleet`): the terminal shows
//! what the command is for — its progress and its result — and the log goes to a
//! file.
//!
//! - stderr gets warnings and errors; `-v` adds info, `-vv` debug, `-vvv` trace,
//!   `-q` leaves errors only ([`Verbosity`]). Without a flag, `MANYHANDS_LOG` or
//!   `RUST_LOG` choose instead when set. zenoh's start-up chatter stays out
//!   ([`ZENOH_QUIET`]) unless a filter names it.
//! - The log file ([`log_to`]: `fleet` calls it with the run directory's
//!   `logs/fleet.log` once it has one) gets everything from info up, or what the
//!   environment's filter says, whatever the flags; events before it is named are
//!   kept (up to [`EARLY_LOG_BYTES`]) and written first.
//! - A progress bar that owns the terminal's last line can take the stderr lines
//!   ([`set_stderr_sink`]) and print them above itself.

use std::fs::File;
use std::io::{IsTerminal, Write};
use std::path::Path;
use std::sync::{Arc, Mutex, RwLock};

use tracing_subscriber::Layer;
use tracing_subscriber::layer::SubscriberExt;
use tracing_subscriber::util::SubscriberInitExt;

use crate::{DEFAULT_FILTER, ZENOH_QUIET, env_filter, parse_filter, trace_layer};

/// How much the terminal is told: `-v` count minus `-q` count.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct Verbosity {
    /// Times `-v` was given.
    pub verbose: u8,
    /// Times `-q` was given.
    pub quiet: u8,
}

impl Verbosity {
    /// Whether a flag was given (then it wins over the environment's filter).
    pub fn given(self) -> bool {
        self.verbose > 0 || self.quiet > 0
    }

    /// `-q`: errors and the result only.
    pub fn is_quiet(self) -> bool {
        self.quiet > self.verbose
    }

    /// The stderr filter the flags ask for.
    pub fn filter(self) -> String {
        let level = match i16::from(self.verbose) - i16::from(self.quiet) {
            i16::MIN..=-1 => "error",
            0 => "warn",
            1 => "info",
            2 => "debug",
            _ => "trace",
        };
        format!("{level},{ZENOH_QUIET}")
    }
}

/// The stderr filter: the flags' when given, else the environment's, else warnings.
pub fn stderr_filter(v: Verbosity) -> String {
    if v.given() {
        return v.filter();
    }
    env_filter().unwrap_or_else(|| v.filter())
}

/// Events logged before the log file is named are kept up to this many bytes.
pub const EARLY_LOG_BYTES: usize = 1 << 20;

/// Where the log file layer writes: nowhere yet (the first bytes are kept), or the
/// file.
enum Sink {
    Early(Vec<u8>),
    File(File),
}

static LOG_FILE: Mutex<Sink> = Mutex::new(Sink::Early(Vec::new()));

/// A line printer standing in for stderr (a progress bar's).
pub type StderrSink = Arc<dyn Fn(&[u8]) + Send + Sync>;

static STDERR_SINK: RwLock<Option<StderrSink>> = RwLock::new(None);

static VERBOSITY: RwLock<Verbosity> = RwLock::new(Verbosity {
    verbose: 0,
    quiet: 0,
});

/// The verbosity [`init`] was given (what else the command prints follows it).
pub fn verbosity() -> Verbosity {
    VERBOSITY.read().map(|v| *v).unwrap_or_default()
}

/// Writes to the log file, or keeps the bytes until there is one.
struct FileWriter;

impl Write for FileWriter {
    fn write(&mut self, buf: &[u8]) -> std::io::Result<usize> {
        let Ok(mut sink) = LOG_FILE.lock() else {
            return Ok(buf.len());
        };
        match &mut *sink {
            Sink::File(f) => f.write(buf),
            Sink::Early(kept) => {
                if kept.len() + buf.len() <= EARLY_LOG_BYTES {
                    kept.extend_from_slice(buf);
                }
                Ok(buf.len())
            }
        }
    }

    fn flush(&mut self) -> std::io::Result<()> {
        match LOG_FILE.lock().as_deref_mut() {
            Ok(Sink::File(f)) => f.flush(),
            _ => Ok(()),
        }
    }
}

/// Writes to stderr, or to the sink standing in for it.
struct StderrWriter;

impl Write for StderrWriter {
    fn write(&mut self, buf: &[u8]) -> std::io::Result<usize> {
        let sink = STDERR_SINK.read().ok().and_then(|s| s.clone());
        match sink {
            // The whole event at once (the formatter writes one buffer per event).
            Some(print) => {
                print(buf);
                Ok(buf.len())
            }
            None => std::io::stderr().write(buf),
        }
    }

    fn flush(&mut self) -> std::io::Result<()> {
        std::io::stderr().flush()
    }
}

/// Sends the log from now on to `path` (appended; its directory made), after what
/// was logged before. Called again, the new file takes over.
pub fn log_to(path: &Path) -> std::io::Result<()> {
    if let Some(dir) = path.parent() {
        std::fs::create_dir_all(dir)?;
    }
    let mut f = std::fs::OpenOptions::new()
        .create(true)
        .append(true)
        .open(path)?;
    let mut sink = LOG_FILE
        .lock()
        .map_err(|_| std::io::Error::other("the log's lock is poisoned"))?;
    if let Sink::Early(kept) = &*sink {
        f.write_all(kept)?;
    }
    *sink = Sink::File(f);
    Ok(())
}

/// Prints stderr's log lines through `sink` from now on (`None`: stderr again).
pub fn set_stderr_sink(sink: Option<StderrSink>) {
    if let Ok(mut s) = STDERR_SINK.write() {
        *s = sink;
    }
}

/// Sets up tracing for the command `process` with `v`.
pub fn init(process: &str, v: Verbosity) {
    if let Ok(mut g) = VERBOSITY.write() {
        *g = v;
    }
    let stderr = tracing_subscriber::fmt::layer()
        .with_writer(|| StderrWriter)
        .with_ansi(std::io::stderr().is_terminal())
        .with_filter(parse_filter(&stderr_filter(v), process));
    let file_filter = env_filter().unwrap_or_else(|| DEFAULT_FILTER.to_string());
    let file = tracing_subscriber::fmt::layer()
        .with_writer(|| FileWriter)
        .with_ansi(false)
        .with_filter(parse_filter(&file_filter, process));
    let _ = tracing_subscriber::registry()
        .with(stderr)
        .with(file)
        .with(trace_layer(process))
        .try_init();
}

#[cfg(test)]
mod tests {
    use super::*;
    use tracing_subscriber::EnvFilter;

    #[test]
    fn flags_choose_the_terminal_level() {
        let v = |verbose, quiet| Verbosity { verbose, quiet };
        assert!(v(0, 0).filter().starts_with("warn,zenoh=warn"));
        assert!(v(1, 0).filter().starts_with("info,"));
        assert!(v(2, 0).filter().starts_with("debug,"));
        assert!(v(5, 0).filter().starts_with("trace,"));
        assert!(v(0, 1).filter().starts_with("error,"));
        assert!(v(0, 1).is_quiet() && !v(1, 0).is_quiet() && !v(0, 0).is_quiet());
        for x in [v(0, 0), v(1, 0), v(0, 1)] {
            assert!(EnvFilter::try_new(x.filter()).is_ok(), "{x:?}");
        }
        assert!(EnvFilter::try_new(DEFAULT_FILTER).is_ok());
    }
}
