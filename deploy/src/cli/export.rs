//! `fleet export`: a manifest's fleet written out for machines `fleet up` does not
//! supervise — `fleet export systemd MANIFEST --out DIR` (see [`crate::export`]).

use std::path::PathBuf;
use std::process::ExitCode;

use anyhow::Result;
use clap::Subcommand;

use crate::export::{Options, export_systemd, systemd::target_name};

/// What `fleet export` writes.
#[derive(Debug, Subcommand)]
pub enum ExportCommand {
    /// One systemd unit per process per host of the manifest (the master, the
    /// world, each robot's agent), with the program, the access control and the
    /// certificates they load as credentials; DIR/HOST/ goes onto that host's /.
    Systemd(SystemdArgs),
}

/// Arguments of `fleet export systemd`.
#[derive(Debug, clap::Args)]
pub struct SystemdArgs {
    /// The manifest (its hosts' addresses are where the processes run).
    manifest: PathBuf,
    /// The directory to write (new or empty).
    #[arg(long)]
    out: PathBuf,
    /// The fleet's name: units manyhands-FLEET-*.service, zenoh keys, iceoryx2
    /// prefix (default: the manifest's file name without .toml).
    #[arg(long)]
    fleet: Option<String>,
    /// Where the binaries (master, world, robot-agent) are on the hosts (default:
    /// the directory of this fleet binary).
    #[arg(long)]
    bin_dir: Option<PathBuf>,
    /// The user the processes run as, on every host (`root`: no User=).
    #[arg(long, default_value = "manyhands")]
    user: String,
    /// Only this host's units (repeatable; default: every host that runs a process).
    #[arg(long = "host")]
    hosts: Vec<String>,
}

/// Runs `fleet export`.
pub fn export(c: ExportCommand) -> Result<ExitCode> {
    let ExportCommand::Systemd(a) = c;
    let o = Options {
        manifest: a.manifest,
        out: a.out,
        fleet: a.fleet,
        bin_dir: a.bin_dir.unwrap_or_else(crate::procs::bin_dir),
        user: a.user,
        hosts: a.hosts,
    };
    let done = export_systemd(&o)?;
    println!(
        "fleet export systemd: fleet {} into {}",
        done.fleet,
        o.out.display()
    );
    for (host, dir, units) in &done.hosts {
        let names: Vec<String> = units
            .iter()
            .filter_map(|u| u.file_name().map(|n| n.to_string_lossy().into_owned()))
            .collect();
        println!("  host {host} ({}): {}", dir.display(), names.join(", "));
    }
    for program in ["master", "world", "robot-agent"] {
        let exe = o.bin_dir.join(program);
        if !exe.exists() && !crate::cli::quiet() {
            eprintln!(
                "fleet export systemd: note: {} is not here; install the binaries there on every host",
                exe.display()
            );
        }
    }
    if !crate::cli::quiet() {
        eprintln!(
            "on each host: cp -r {}/<host>/etc/. /etc/ && systemctl daemon-reload && systemctl start {}",
            o.out.display(),
            target_name(&done.fleet)
        );
    }
    Ok(ExitCode::SUCCESS)
}
