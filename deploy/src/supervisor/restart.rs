//! Supervised processes and their restart policies: a process that exits is started
//! again when its policy says so, after a doubling backoff, up to its maximum.

use std::path::Path;
use std::process::ExitStatus;
use std::time::{Duration, Instant};

use crate::manifest::{Restart, RestartWhen};
use crate::procs::Proc;

use super::usage::Usage;

/// One supervised process.
#[derive(Debug)]
pub(crate) struct Supervised {
    pub name: String,
    pub program: &'static str,
    pub args: Vec<String>,
    pub netns: Option<String>,
    pub restart: Restart,
    pub proc: Option<Proc>,
    pub restarts: u32,
    pub restart_at: Option<Instant>,
    /// Frozen by a STOP fault (not an exit).
    pub stopped: bool,
    /// Since when it has been seen stopped (SIGSTOP) by someone else than a fault.
    pub frozen_since: Option<Instant>,
    pub last_exit: Option<String>,
    pub usage: Usage,
}

/// What became of a process that exited.
#[derive(Debug, Clone, PartialEq)]
pub(crate) enum Exit {
    /// It will be started again in this long (restart number `n`).
    Restarting {
        /// The wait.
        wait: Duration,
        /// Which restart.
        n: u32,
    },
    /// Its policy gives up (or never restarts).
    GivenUp,
}

impl Supervised {
    pub fn new(
        name: &str,
        program: &'static str,
        args: Vec<String>,
        netns: Option<String>,
        restart: Restart,
    ) -> Supervised {
        Supervised {
            name: name.to_string(),
            program,
            args,
            netns,
            restart,
            proc: None,
            restarts: 0,
            restart_at: None,
            stopped: false,
            frozen_since: None,
            last_exit: None,
            usage: Usage::default(),
        }
    }

    /// Starts it, its output appended to `logs/<name>.log` under `dir`.
    pub fn spawn(&mut self, dir: &Path, env: &[(String, String)]) -> anyhow::Result<()> {
        let env: Vec<(&str, &str)> = env.iter().map(|(k, v)| (k.as_str(), v.as_str())).collect();
        let log = dir.join("logs").join(format!("{}.log", self.name));
        self.proc = Some(Proc::spawn_in(
            &self.name,
            self.program,
            &self.args,
            &log,
            &env,
            self.netns.as_deref(),
        )?);
        self.stopped = false;
        self.frozen_since = None;
        self.restart_at = None;
        Ok(())
    }

    /// The running incarnation's pid.
    pub fn pid(&self) -> Option<u32> {
        self.proc.as_ref().and_then(Proc::pid)
    }

    /// It exited with `status` at `now`: what its policy does.
    pub fn exited(&mut self, status: ExitStatus, now: Instant) -> Exit {
        self.proc = None;
        self.usage.exited();
        self.last_exit = Some(describe(status));
        let wants = match self.restart.policy {
            RestartWhen::Never => false,
            RestartWhen::OnFailure => !status.success(),
            RestartWhen::Always => true,
        };
        if wants && self.restarts < self.restart.max {
            self.restarts += 1;
            let wait = self.restart.backoff(self.restarts);
            self.restart_at = Some(now + wait);
            Exit::Restarting {
                wait,
                n: self.restarts,
            }
        } else {
            Exit::GivenUp
        }
    }
}

/// An exit status in words: `exited with 1`, `killed by signal 9 (SIGKILL)`.
pub fn describe(status: ExitStatus) -> String {
    use std::os::unix::process::ExitStatusExt;
    if let Some(code) = status.code() {
        // 128 + N: the process ended itself because signal N asked it to.
        let asked = (129..160)
            .contains(&code)
            .then(|| nix::sys::signal::Signal::try_from(code - 128).ok())
            .flatten();
        return match asked {
            Some(sig) => format!("exited with {code} (asked to stop by {})", sig.as_str()),
            None => format!("exited with {code}"),
        };
    }
    match status.signal() {
        Some(sig) => {
            let name = nix::sys::signal::Signal::try_from(sig)
                .map(|s| s.as_str().to_string())
                .unwrap_or_else(|_| "?".into());
            format!("killed by signal {sig} ({name})")
        }
        None => status.to_string(),
    }
}
