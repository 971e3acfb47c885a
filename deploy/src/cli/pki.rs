//! `fleet pki`: make and inspect a fleet's certificates (a site's own, for a
//! manifest's `pki`; `fleet up` makes a run's own without it).

use std::net::IpAddr;
use std::path::PathBuf;
use std::process::ExitCode;

use anyhow::Result;
use clap::Subcommand;

/// What `fleet pki` does.
#[derive(Debug, Subcommand)]
pub enum PkiCommand {
    /// Make a certificate authority and one certificate per process into DIR.
    Make {
        /// Where (created).
        dir: PathBuf,
        /// The fleet's id (named in the authority's certificate).
        #[arg(long)]
        fleet: String,
        /// The robots (one `agent-<robot>` certificate each).
        #[arg(long = "robot", required = true)]
        robots: Vec<String>,
        /// The addresses the master listens on (its certificate names them).
        #[arg(long = "address", default_value = "127.0.0.1")]
        addresses: Vec<IpAddr>,
    },
    /// Say what a pki directory holds: names, addresses, validity, key modes.
    Show {
        /// The directory.
        dir: PathBuf,
    },
    /// Check a pki directory as `fleet up` does before it starts anything: every
    /// certificate signed by the directory's authority, valid now and named for its
    /// process, every key its certificate's and private, the master's certificate
    /// valid for its addresses. Exits 1 naming the first file that is wrong.
    Check {
        /// The directory.
        dir: PathBuf,
        /// The robots (default: every `agent-ROBOT.pem` in the directory).
        #[arg(long = "robot")]
        robots: Vec<String>,
        /// The addresses the master listens on.
        #[arg(long = "address", default_value = "127.0.0.1")]
        addresses: Vec<IpAddr>,
    },
}

/// Runs `fleet pki`.
pub fn pki(c: PkiCommand) -> Result<ExitCode> {
    match c {
        PkiCommand::Make {
            dir,
            fleet,
            robots,
            addresses,
        } => {
            manyhands_shared::keys::check_name("--fleet", &fleet).map_err(anyhow::Error::msg)?;
            for r in &robots {
                manyhands_shared::keys::check_name("--robot", r).map_err(anyhow::Error::msg)?;
            }
            let who = crate::pki::identities(&addresses, &robots);
            crate::pki::make_dir(&dir, &fleet, &who)?;
            crate::pki::check_dir(&dir, &who)?;
            print!("{}", crate::pki::show_dir(&dir)?);
        }
        PkiCommand::Show { dir } => print!("{}", crate::pki::show_dir(&dir)?),
        PkiCommand::Check {
            dir,
            robots,
            addresses,
        } => {
            let robots = if robots.is_empty() {
                crate::pki::robots_in(&dir)?
            } else {
                robots
            };
            let who = crate::pki::identities(&addresses, &robots);
            crate::pki::check_dir(&dir, &who)?;
            println!(
                "{}: {} identities checked: {}",
                dir.display(),
                who.len(),
                who.iter()
                    .map(|i| i.name.as_str())
                    .collect::<Vec<_>>()
                    .join(", ")
            );
        }
    }
    Ok(ExitCode::SUCCESS)
}
