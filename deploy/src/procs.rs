//! Child processes of a fleet: started with their output in log files, each in its
//! own process group, killed when dropped, waited for with a bound.

use std::path::{Path, PathBuf};
use std::process::{Child, Command, ExitStatus, Stdio};
use std::time::{Duration, Instant};

use nix::sys::signal::{Signal, kill};
use nix::unistd::Pid;

/// A running child.
#[derive(Debug)]
pub struct Proc {
    /// Its name (`world`, `master`, `agent-lift-1`).
    pub name: String,
    /// Its log file.
    pub log: PathBuf,
    child: Option<Child>,
    status: Option<ExitStatus>,
}

/// Where the workspace's binaries are: beside the running `fleet`.
pub fn bin_dir() -> PathBuf {
    std::env::current_exe()
        .ok()
        .and_then(|p| p.parent().map(Path::to_path_buf))
        .unwrap_or_else(|| PathBuf::from("."))
}

impl Proc {
    /// Starts `program args` with stdout and stderr appended to `log`.
    pub fn spawn(
        name: &str,
        program: &str,
        args: &[String],
        log: &Path,
        env: &[(&str, &str)],
    ) -> anyhow::Result<Proc> {
        Proc::spawn_in(name, program, args, log, env, None)
    }

    /// Starts `program args` inside network namespace `netns` when given (`ip netns
    /// exec` becomes the program: same process id, signals reach it).
    pub fn spawn_in(
        name: &str,
        program: &str,
        args: &[String],
        log: &Path,
        env: &[(&str, &str)],
        netns: Option<&str>,
    ) -> anyhow::Result<Proc> {
        let exe = bin_dir().join(program);
        let out = std::fs::OpenOptions::new()
            .create(true)
            .append(true)
            .open(log)
            .map_err(|e| anyhow::anyhow!("{}: {e}", log.display()))?;
        let err = out.try_clone()?;
        let mut cmd = match netns {
            Some(ns) => {
                let mut c = Command::new("ip");
                c.args(["netns", "exec", ns]).arg(&exe);
                c
            }
            None => Command::new(&exe),
        };
        cmd.args(args).stdin(Stdio::null()).stdout(out).stderr(err);
        for (k, v) in env {
            cmd.env(k, v);
        }
        // Its own process group: a signal to the fleet never hits `fleet` itself.
        std::os::unix::process::CommandExt::process_group(&mut cmd, 0);
        // And it dies with `fleet`: a killed launcher leaves no fleet behind.
        // SAFETY: the closure only makes one async-signal-safe system call.
        unsafe {
            std::os::unix::process::CommandExt::pre_exec(&mut cmd, || {
                nix::sys::prctl::set_pdeathsig(Signal::SIGKILL)
                    .map_err(|e| std::io::Error::from_raw_os_error(e as i32))
            });
        }
        let child = cmd
            .spawn()
            .map_err(|e| anyhow::anyhow!("cannot start {}: {e}", exe.display()))?;
        Ok(Proc {
            name: name.to_string(),
            log: log.to_path_buf(),
            child: Some(child),
            status: None,
        })
    }

    /// The process id.
    pub fn pid(&self) -> Option<u32> {
        self.child.as_ref().map(Child::id)
    }

    /// Sends a signal.
    pub fn signal(&self, sig: Signal) {
        if let Some(pid) = self.pid() {
            let _ = kill(Pid::from_raw(pid as i32), sig);
        }
    }

    /// Whether it has exited (and its status).
    pub fn poll(&mut self) -> Option<ExitStatus> {
        if self.status.is_none()
            && let Some(c) = &mut self.child
            && let Ok(Some(s)) = c.try_wait()
        {
            self.status = Some(s);
        }
        self.status
    }

    /// Waits at most `timeout` for it to exit.
    pub fn wait(&mut self, timeout: Duration) -> Option<ExitStatus> {
        self.wait_unless(timeout, &|| false)
    }

    /// Waits at most `timeout` for it to exit, or until `hurry` says to stop waiting.
    pub fn wait_unless(
        &mut self,
        timeout: Duration,
        hurry: &dyn Fn() -> bool,
    ) -> Option<ExitStatus> {
        let deadline = Instant::now() + timeout;
        while Instant::now() < deadline && !hurry() {
            if let Some(s) = self.poll() {
                return Some(s);
            }
            std::thread::sleep(Duration::from_millis(10));
        }
        self.poll()
    }

    /// Asks it to stop (SIGTERM), then kills it after `grace`.
    pub fn stop(&mut self, grace: Duration) -> Option<ExitStatus> {
        self.stop_unless(grace, &|| false)
    }

    /// Asks it to stop (SIGTERM), then kills it after `grace`, or at once when
    /// `hurry` says so.
    pub fn stop_unless(&mut self, grace: Duration, hurry: &dyn Fn() -> bool) -> Option<ExitStatus> {
        if self.poll().is_some() {
            return self.status;
        }
        self.signal(Signal::SIGCONT);
        self.signal(Signal::SIGTERM);
        if let Some(s) = self.wait_unless(grace, hurry) {
            return Some(s);
        }
        self.signal(Signal::SIGKILL);
        self.wait(Duration::from_secs(5))
    }
}

impl Drop for Proc {
    fn drop(&mut self) {
        if self.poll().is_none() {
            self.signal(Signal::SIGCONT);
            self.signal(Signal::SIGKILL);
            if let Some(c) = &mut self.child {
                let _ = c.wait();
            }
        }
    }
}

/// A free TCP port on 127.0.0.1 (bound and released: another process could take it
/// in between, which the caller detects when its listen fails).
pub fn free_port() -> anyhow::Result<u16> {
    let l = std::net::TcpListener::bind("127.0.0.1:0")?;
    Ok(l.local_addr()?.port())
}
