//! The `fleet` command line: one file per command family.

pub mod export;
pub mod pki;
pub mod run;
pub mod sim;
pub mod timeline;
pub mod up;
pub mod watch;

use std::process::ExitCode;

use anyhow::Result;
use clap::{Parser, Subcommand};
use manyhands_telemetry::console::Verbosity;

/// Launch and watch a fleet of small robots taught from one demonstration.
///
/// The terminal shows progress and results; every process's log is in the run
/// directory's logs/ (`fleet logs`), fleet's own in logs/fleet.log. On stderr fleet
/// prints warnings and errors: -v adds info (-vv debug), -q leaves errors only;
/// without either, MANYHANDS_LOG or RUST_LOG choose (e.g. RUST_LOG=info). With
/// --json, stdout carries one JSON document and nothing else.
#[derive(Debug, Parser)]
#[command(name = "fleet", version, about, long_about)]
struct Cli {
    /// Say more on stderr: -v info, -vv debug, -vvv trace.
    #[arg(short, long, action = clap::ArgAction::Count, global = true)]
    verbose: u8,
    /// Say less: errors and results only (no progress, no notes).
    #[arg(short, long, action = clap::ArgAction::Count, global = true, conflicts_with = "verbose")]
    quiet: u8,
    #[command(subcommand)]
    command: Command,
}

#[derive(Debug, Subcommand)]
enum Command {
    /// Run a task end to end as separate processes: task1…task4 (synthesised) or a
    /// demonstration directory.
    Run(run::RunArgs),
    /// Start and supervise a fleet from a manifest (deploy/manifests/*.toml).
    Up(up::UpArgs),
    /// The supervisor's and the master's view of a running fleet.
    Status {
        #[command(flatten)]
        which: up::Which,
        /// Print JSON.
        #[arg(long)]
        json: bool,
    },
    /// Print the logs of a run's processes.
    Logs(up::LogsArgs),
    /// Stop a running fleet cleanly: the run ends, robots hold, then everything exits.
    Down {
        #[command(flatten)]
        which: up::Which,
    },
    /// Signal a robot's agent (or the master): now, after a delay, or in a state.
    Kill(up::KillArgs),
    /// Cut a robot's zenoh traffic for a while.
    Partition(up::PartitionArgs),
    /// Print a running fleet's changes as JSON lines until its run ends.
    Watch(watch::WatchArgs),
    /// Run a paper task's program against the world inside this process (no transport).
    Sim(sim::SimArgs),
    /// Merge a run's traces into one Chrome/Perfetto trace, draw its timeline (SVG,
    /// PNG) and say who waited for whom at each synchronization.
    Timeline(timeline::TimelineArgs),
    /// Measure the fleet against raw zenoh and iceoryx2 round trips on this machine:
    /// bench.json and a Markdown table.
    Bench(crate::bench::BenchArgs),
    /// Clean up after runs whose launcher died: their shared memory, iceoryx2
    /// directory and socket; writes the result saying how they ended.
    Clean {
        /// A run directory, or a directory of runs (default: runs).
        #[arg(default_value = "runs")]
        dir: std::path::PathBuf,
    },
    /// Make or inspect a fleet's certificates (mutual TLS on the fleet bus).
    #[command(subcommand)]
    Pki(pki::PkiCommand),
    /// Write a manifest's fleet out for real machines: systemd units per host.
    #[command(subcommand)]
    Export(export::ExportCommand),
    /// The other side of a benchmark (echo peers, light agents).
    #[command(hide = true)]
    BenchPeer(crate::bench::peer::PeerArgs),
}

/// Whether `-q` asked for errors and results only: notes for people are left out.
pub fn quiet() -> bool {
    manyhands_telemetry::console::verbosity().is_quiet()
}

/// Sends fleet's own log to `dir/logs/fleet.log` (with what it logged before), now
/// that the run has a directory; a log that cannot be opened is a warning, never
/// the run's end.
pub fn log_into(dir: &std::path::Path) {
    let path = dir.join("logs").join("fleet.log");
    if let Err(e) = manyhands_telemetry::console::log_to(&path) {
        tracing::warn!("cannot write fleet's log {}: {e}", path.display());
    }
}

/// Parses a number flag, finite and within `min..=max` (a flag is checked like the
/// manifest's fields: `nan` or `1e30` is refused, never a panic later).
fn number_in(s: &str, min: f64, max: f64, unit: &str) -> Result<f64, String> {
    let v: f64 = s
        .trim()
        .parse()
        .map_err(|_| format!("{s:?} is not a number"))?;
    manyhands_shared::runtime::check_f64("value", v, min, max, unit)
        .map(|()| v)
        .map_err(|e| format!("{} is out of range: must be {}", e.value, e.allowed))
}

/// A wall-clock bound, seconds: more than nothing, at most a week.
pub fn wall_seconds(s: &str) -> Result<f64, String> {
    number_in(s, 0.001, 7.0 * 86_400.0, "s")
}

/// A span of robot time, seconds: from 0 to a day.
pub fn robot_seconds(s: &str) -> Result<f64, String> {
    number_in(s, 0.0, 86_400.0, "s")
}

/// A real-time factor, as the manifest's `rtf`.
pub fn real_time_factor(s: &str) -> Result<f64, String> {
    number_in(
        s,
        0.001,
        manyhands_shared::runtime::MAX_RTF,
        "simulated s per wall s",
    )
}

/// Runs the command line; the binary's whole `main`.
pub fn main() -> ExitCode {
    let cli = Cli::parse();
    manyhands_telemetry::console::init(
        "fleet",
        Verbosity {
            verbose: cli.verbose,
            quiet: cli.quiet,
        },
    );
    match dispatch(cli) {
        Ok(code) => code,
        Err(e) => {
            eprintln!("fleet: error: {e:#}");
            ExitCode::FAILURE
        }
    }
}

fn dispatch(cli: Cli) -> Result<ExitCode> {
    // Every command first cleans up after runs here whose launcher died.
    if !matches!(cli.command, Command::BenchPeer(_) | Command::Clean { .. }) {
        crate::cleanup::clean_under(std::path::Path::new("runs"));
        if let Some(dir) = run_dir_of(&cli.command) {
            crate::cleanup::clean_under(dir);
        }
    }
    match cli.command {
        Command::Run(a) => run::run(a),
        Command::Up(a) => up::up(a),
        Command::Status { which, json } => up::status(which, json),
        Command::Logs(a) => up::logs(a),
        Command::Down { which } => up::down(which),
        Command::Kill(a) => up::kill(a),
        Command::Partition(a) => up::partition(a),
        Command::Watch(a) => watch::watch(a),
        Command::Sim(a) => sim::sim(a),
        Command::Timeline(a) => timeline::timeline(a),
        Command::Bench(a) => crate::bench::bench(a),
        Command::Pki(c) => pki::pki(c),
        Command::Export(c) => export::export(c),
        Command::Clean { dir } => {
            let cleaned = crate::cleanup::clean_under(&dir);
            if cleaned.is_empty() {
                println!("nothing to clean up in {}", dir.display());
            }
            Ok(ExitCode::SUCCESS)
        }
        Command::BenchPeer(a) => crate::bench::peer::main(a),
    }
}

/// The run directory a command talks to, if it names one.
fn run_dir_of(c: &Command) -> Option<&std::path::Path> {
    match c {
        Command::Status { which, .. } | Command::Down { which } => Some(&which.run),
        Command::Logs(a) => Some(a.which()),
        Command::Kill(a) => Some(a.which()),
        Command::Partition(a) => Some(a.which()),
        _ => None,
    }
}
