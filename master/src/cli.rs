//! The `master` command line.

use std::path::PathBuf;
use std::process::ExitCode;
use std::time::Duration;

use anyhow::{Context, Result};
use clap::{Parser, Subcommand};

use manyhands_fleet_bus::security::SecurityArgs;
use manyhands_fleet_bus::{Role, Security};
use manyhands_shared::runtime::{
    DEFAULT_ASSEMBLE_TIMEOUT_S, DEFAULT_CATCH_UP_TIMEOUT_S, DEFAULT_HEARTBEAT_DEADLINE_MS,
    DEFAULT_REJOIN_WAIT_S, Deadlines, MAX_REJOIN_WAIT_S, OnLoss, check_f64,
};

use crate::config::{Config, policy};
use crate::server::Master;

/// The exit code of a master whose run ended without completing (aborted or
/// stopped).
pub const EXIT_NOT_COMPLETED: u8 = 4;

/// The fleet's master.
#[derive(Debug, Parser)]
#[command(name = "master", version, about)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Debug, clap::Args)]
struct RunArgs {
    /// The fleet's id.
    #[arg(long)]
    fleet: String,
    /// Listen on these zenoh endpoints (`tls/IP:PORT`; `tcp/…` with --insecure):
    /// the master is the fleet's router, every other process connects to it.
    #[arg(long, required = true)]
    listen: Vec<String>,
    #[command(flatten)]
    security: SecurityArgs,
    /// The router's access control (zenoh's `access_control` section, JSON5), as
    /// `fleet` generates it into the pki directory.
    #[arg(long, conflicts_with = "insecure")]
    acl: Option<PathBuf>,
    /// The program (`teacher compile` writes it).
    #[arg(long)]
    program: PathBuf,
    /// The journal file (resumed when it exists).
    #[arg(long)]
    journal: PathBuf,
    /// Seconds to wait for every robot.
    #[arg(long, default_value_t = DEFAULT_ASSEMBLE_TIMEOUT_S)]
    assemble_timeout_s: f64,
    /// A robot silent for this long is lost, ms (its agent holds two heartbeat
    /// periods earlier).
    #[arg(long, default_value_t = DEFAULT_HEARTBEAT_DEADLINE_MS)]
    heartbeat_deadline_ms: u64,
    /// What to do when a robot is lost: recover, reassign, restart or abort.
    #[arg(long, default_value = "recover")]
    on_loss: String,
    /// How long to wait for a lost robot's agent to come back, seconds.
    #[arg(long, default_value_t = DEFAULT_REJOIN_WAIT_S)]
    rejoin_wait_s: f64,
    /// Give up on a robot that has not caught up with its slot within this long, s.
    #[arg(long, default_value_t = DEFAULT_CATCH_UP_TIMEOUT_S)]
    catch_up_timeout_s: f64,
    /// A file the launcher writes the reason of a stop into before it signals.
    #[arg(long)]
    stop_reason_file: Option<PathBuf>,
    /// Keep answering status this long after the run, seconds.
    #[arg(long, default_value_t = 0.5)]
    linger_s: f64,
}

#[derive(Debug, Subcommand)]
enum Command {
    /// Run the master of a fleet.
    Run(Box<RunArgs>),
    /// Print a journal's records, one JSON object per line.
    Journal {
        /// The journal file.
        path: PathBuf,
    },
}

fn run_master(a: RunArgs) -> Result<ExitCode> {
    manyhands_shared::keys::check_name("--fleet", &a.fleet).map_err(anyhow::Error::msg)?;
    let listen_ip = a.listen.first().and_then(|e| endpoint_ip(e));
    let security = a.security.resolve("master", listen_ip)?;
    let acl = match &a.acl {
        Some(p) => Some(
            std::fs::read_to_string(p).with_context(|| format!("{}: cannot read", p.display()))?,
        ),
        None if matches!(security, Security::Tls(_)) => {
            anyhow::bail!("--acl: a secured master needs its access control (fleet writes it)")
        }
        None => None,
    };
    let role = Role::Router {
        listen: a.listen.clone(),
        acl,
    };
    let on_loss = OnLoss::parse(&a.on_loss).map_err(anyhow::Error::msg)?;
    let deadlines = Deadlines::from_ms(a.heartbeat_deadline_ms)?;
    check_f64(
        "--rejoin-wait-s",
        a.rejoin_wait_s,
        0.0,
        MAX_REJOIN_WAIT_S,
        "s",
    )?;
    check_f64(
        "--assemble-timeout-s",
        a.assemble_timeout_s,
        0.1,
        3600.0,
        "s",
    )?;
    check_f64(
        "--catch-up-timeout-s",
        a.catch_up_timeout_s,
        0.1,
        3600.0,
        "s",
    )?;
    let cfg = Config {
        fleet: a.fleet.clone(),
        role,
        security,
        program: a.program.clone(),
        journal: a.journal.clone(),
        assemble_timeout: Duration::from_secs_f64(a.assemble_timeout_s),
        deadlines,
        policy: policy(
            on_loss,
            Duration::from_secs_f64(a.rejoin_wait_s),
            Duration::from_secs_f64(a.catch_up_timeout_s),
        ),
    };
    let stop = std::sync::Arc::new(std::sync::atomic::AtomicBool::new(false));
    manyhands_telemetry::signals::install(stop.clone()).map_err(anyhow::Error::msg)?;
    let mut m = Master::start(cfg, manyhands_shared::clock::system())?;
    if let Some(p) = &a.stop_reason_file {
        m.stop_reason_from(p.clone());
    }
    tracing::info!(run = %a.fleet, "master running");
    let (completed, reason) = m.run_until(Duration::from_secs_f64(a.linger_s), &stop)?;
    println!(
        "{}",
        serde_json::json!({"completed": completed, "reason": reason})
    );
    // Not 2: that is a usage error, which a launcher must not take for the end of
    // a run.
    Ok(if completed {
        ExitCode::SUCCESS
    } else {
        ExitCode::from(EXIT_NOT_COMPLETED)
    })
}

fn print_journal(path: &std::path::Path) -> Result<ExitCode> {
    use manyhands_shared::journal::{JournalError, read};
    use std::io::Write;
    let print = |entries: &[manyhands_shared::journal::Entry]| {
        let mut out = std::io::stdout().lock();
        for e in entries {
            let line = serde_json::json!({"seq": e.seq, "wall_ns": e.wall_ns, "event": e.event});
            if writeln!(out, "{line}").is_err() {
                break;
            }
        }
    };
    match read(path) {
        Ok(c) => {
            print(&c.entries);
            if c.torn {
                eprintln!("{}: a torn last record was dropped", path.display());
            }
            Ok(ExitCode::SUCCESS)
        }
        Err(e @ JournalError::Corrupt { .. }) => {
            if let JournalError::Corrupt { before, .. } = &e {
                print(before);
            }
            eprintln!("master: error: {e}");
            Ok(ExitCode::from(3))
        }
        Err(e) => Err(e.into()),
    }
}

/// The IP address of an endpoint `proto/IP:PORT`.
fn endpoint_ip(e: &str) -> Option<std::net::IpAddr> {
    let addr = e.split_once('/')?.1;
    addr.parse::<std::net::SocketAddr>().ok().map(|a| a.ip())
}

/// Runs the command line; the binary's whole `main`.
pub fn main() -> ExitCode {
    let cli = Cli::parse();
    if matches!(cli.command, Command::Run(_)) {
        manyhands_telemetry::init_router("master");
    }
    let r = match cli.command {
        Command::Run(a) => run_master(*a),
        Command::Journal { path } => print_journal(&path),
    };
    match r {
        Ok(c) => c,
        Err(e) => {
            eprintln!("master: error: {e:#}");
            ExitCode::FAILURE
        }
    }
}
