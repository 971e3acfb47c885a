//! The studio's side of fleet runs. The teacher knows nothing of the fleet's bus:
//! it runs the `fleet` binary (beside `teacher`, or `--fleet`) — `fleet up` on a
//! manifest naming the compiled program, `fleet watch` for the live view, `fleet
//! kill`, `fleet partition` and `fleet down` for the page's buttons — and reads
//! the run directories those write ([`dirs`], [`replay`]).

pub mod dirs;
pub mod launcher;
pub mod replay;
pub mod request;
pub mod run;

use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

use serde_json::Value;

use launcher::Launcher;
use run::ActiveRun;

use super::error::ApiError;

/// Where the studio finds `fleet` and keeps runs.
#[derive(Debug, Clone)]
pub struct FleetConfig {
    /// The `fleet` binary.
    pub binary: PathBuf,
    /// The runs directory.
    pub runs: PathBuf,
}

impl Default for FleetConfig {
    /// `fleet` beside the running `teacher` (else on the PATH), and `runs/` in the
    /// working directory, as `fleet run` uses.
    fn default() -> Self {
        let beside = std::env::current_exe()
            .ok()
            .and_then(|e| e.parent().map(|d| d.join("fleet")))
            .filter(|p| p.is_file());
        FleetConfig {
            binary: beside.unwrap_or_else(|| PathBuf::from("fleet")),
            runs: std::path::absolute("runs").unwrap_or_else(|_| PathBuf::from("runs")),
        }
    }
}

/// The studio's fleet: its configuration, its launcher and the run it started last.
#[derive(Debug)]
pub struct Fleet {
    /// Binary and runs directory.
    pub config: FleetConfig,
    /// Starts children tied to the studio.
    pub launcher: Launcher,
    current: Mutex<Option<Arc<ActiveRun>>>,
}

/// What a short `fleet` command said.
#[derive(Debug)]
pub struct Said {
    /// Whether it succeeded.
    pub ok: bool,
    /// Its standard output.
    pub stdout: String,
    /// Its error, without `fleet: error: `.
    pub error: String,
}

impl Fleet {
    /// A fleet side with no run yet.
    pub fn new(config: FleetConfig) -> Fleet {
        Fleet {
            config,
            launcher: Launcher::new(),
            current: Mutex::new(None),
        }
    }

    /// The run the studio started last, if any.
    pub fn current(&self) -> Option<Arc<ActiveRun>> {
        self.current
            .lock()
            .unwrap_or_else(|e| e.into_inner())
            .clone()
    }

    /// Makes `run` the current one.
    pub fn set_current(&self, run: Arc<ActiveRun>) {
        *self.current.lock().unwrap_or_else(|e| e.into_inner()) = Some(run);
    }

    /// The watch lines of run `dir` while it is the current one.
    pub fn live_events(&self, dir: &Path) -> Option<Vec<Value>> {
        self.current().filter(|r| r.dir == dir).map(|r| r.events())
    }

    /// Runs `fleet ARGS` to its end (at most `timeout`).
    pub fn say(&self, args: &[String], timeout: Duration) -> Result<Said, ApiError> {
        let mut child = Command::new(&self.config.binary)
            .args(args)
            .stdin(Stdio::null())
            .stdout(Stdio::piped())
            .stderr(Stdio::piped())
            .spawn()
            .map_err(|e| {
                ApiError::internal(format!(
                    "cannot run {} (it is not beside the teacher binary: build it with `cargo build --release -p manyhands-deploy`): {e}",
                    self.config.binary.display()
                ))
            })?;
        let deadline = Instant::now() + timeout;
        loop {
            match child.try_wait() {
                Ok(Some(_)) => break,
                Ok(None) if Instant::now() < deadline => {
                    std::thread::sleep(Duration::from_millis(10));
                }
                _ => {
                    let _ = child.kill();
                    let _ = child.wait();
                    return Err(ApiError::internal(format!(
                        "fleet {} did not answer within {:.0} s",
                        args.first().map_or("", String::as_str),
                        timeout.as_secs_f64()
                    )));
                }
            }
        }
        let out = child
            .wait_with_output()
            .map_err(|e| ApiError::internal(format!("fleet: {e}")))?;
        let stderr = String::from_utf8_lossy(&out.stderr);
        let error = stderr
            .lines()
            .filter_map(|l| l.strip_prefix("fleet: error: "))
            .collect::<Vec<_>>()
            .join("\n");
        Ok(Said {
            ok: out.status.success(),
            stdout: String::from_utf8_lossy(&out.stdout).trim().to_string(),
            error: if error.is_empty() {
                stderr.trim().to_string()
            } else {
                error
            },
        })
    }

    /// Stops the current run cleanly, if one runs (the studio is closing).
    pub fn shutdown(&self) {
        if let Some(r) = self.current().filter(|r| !r.over()) {
            let args = vec![
                "down".to_string(),
                "--run".into(),
                r.dir.display().to_string(),
            ];
            if let Err(e) = self.say(&args, Duration::from_secs(70)) {
                eprintln!(
                    "teacher studio: the run in {} did not stop: {e}",
                    r.dir.display()
                );
            }
        }
    }
}
