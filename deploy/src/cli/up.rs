//! Day-to-day fleet commands: `fleet up MANIFEST` starts and supervises a fleet;
//! `fleet status`, `fleet logs`, `fleet down`, `fleet kill` and `fleet partition`
//! talk to the supervisor of a run directory (default `runs/current`).

use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::time::Duration;

use anyhow::{Context, Result, bail};
use serde_json::json;

use manyhands_shared::runtime::{ClockMode, FaultTarget, Signal};

use crate::cli::run::{
    announce, exit_of, interrupt_flag, or_json_failure, print_result, run_dir, run_for_person,
};
use crate::manifest::{FaultSpec, Manifest};
use crate::run::{Trial, prepare};
use crate::supervisor::{Request, request};

/// Arguments of `fleet up`.
#[derive(Debug, clap::Args)]
pub struct UpArgs {
    /// The manifest (deploy/manifests/task4.toml).
    manifest: PathBuf,
    /// The run directory (default: runs/MANIFEST-SEED, made unique).
    #[arg(long)]
    out: Option<PathBuf>,
    /// Print the result as JSON at the end.
    #[arg(long)]
    json: bool,
    /// Run paced at this real-time factor (1: as fast as a real fleet), whatever
    /// the manifest's `clock` says: still lockstep, so the run repeats, but slow
    /// enough for `fleet status`, `kill`, `partition` and `down` to act on.
    #[arg(long, value_name = "RTF", value_parser = crate::cli::real_time_factor)]
    pace: Option<f64>,
    /// Longest wall time, seconds.
    #[arg(long, default_value_t = 600.0, value_parser = crate::cli::wall_seconds)]
    timeout_s: f64,
    /// The run's id (generated when absent).
    #[arg(long)]
    run_id: Option<String>,
}

/// Which run directory a command talks to.
#[derive(Debug, clap::Args)]
pub struct Which {
    /// The run directory (default: runs/current, the last one started here).
    #[arg(long, default_value = "runs/current")]
    pub run: PathBuf,
}

impl KillArgs {
    /// The run directory it talks to.
    pub fn which(&self) -> &Path {
        &self.which.run
    }
}

impl PartitionArgs {
    /// The run directory it talks to.
    pub fn which(&self) -> &Path {
        &self.which.run
    }
}

impl LogsArgs {
    /// The run directory it talks to.
    pub fn which(&self) -> &Path {
        &self.which.run
    }
}

/// Arguments of `fleet kill`.
#[derive(Debug, clap::Args)]
pub struct KillArgs {
    /// The robot whose agent to signal, or `master`.
    robot: String,
    /// KILL, TERM, STOP or CONT.
    #[arg(long, default_value = "KILL", value_parser = ["KILL", "TERM", "STOP", "CONT"])]
    signal: String,
    /// When the robot enters this state (for `master`: `robot/state`).
    #[arg(long, conflicts_with = "after")]
    in_state: Option<String>,
    /// After this many seconds of robot time (the world's clock): from now, or
    /// from the state's start with --in-state.
    #[arg(long, value_parser = crate::cli::robot_seconds)]
    after: Option<f64>,
    /// After STOP, continue the process this many seconds later.
    #[arg(long, value_parser = crate::cli::robot_seconds)]
    resume_after: Option<f64>,
    #[command(flatten)]
    which: Which,
}

/// Arguments of `fleet partition`.
#[derive(Debug, clap::Args)]
pub struct PartitionArgs {
    /// The robot to cut off the fleet bus.
    robot: String,
    /// For this many seconds.
    #[arg(long = "for", default_value_t = 3.0, value_parser = crate::cli::robot_seconds)]
    for_s: f64,
    /// When the robot enters this state.
    #[arg(long)]
    in_state: Option<String>,
    #[command(flatten)]
    which: Which,
}

/// Arguments of `fleet logs`.
#[derive(Debug, clap::Args)]
pub struct LogsArgs {
    /// One process (`master`, `world`, `agent-lift-1`, or a robot id); all without.
    process: Option<String>,
    /// Only the last N lines of each.
    #[arg(long)]
    tail: Option<usize>,
    #[command(flatten)]
    which: Which,
}

/// Runs `fleet up`; with `--json`, a result is printed whatever happens.
pub fn up(a: UpArgs) -> Result<ExitCode> {
    let json = a.json;
    or_json_failure(json, up_inner(a))
}

fn up_inner(a: UpArgs) -> Result<ExitCode> {
    let mut manifest = Manifest::load(&a.manifest)?;
    if let Some(rtf) = a.pace {
        manifest.clock = ClockMode::Paced;
        manifest.rtf = rtf;
        manifest
            .check()
            .map_err(|e| anyhow::anyhow!("--pace {rtf}: {e}"))?;
    }
    let stem = a
        .manifest
        .file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_else(|| "fleet".into());
    let dir = run_dir(a.out.clone(), &stem, manifest.seed)?;
    let made = !dir.exists();
    let prepared = match prepare(manifest, &dir, false) {
        Ok(p) => p,
        Err(e) => {
            if made {
                let _ = std::fs::remove_dir_all(&dir);
            }
            return Err(e);
        }
    };
    crate::cli::log_into(&dir);
    announce(&prepared);
    tracing::info!(manifest = %a.manifest.display(), dir = %dir.display(), clock = ?prepared.manifest.clock, rtf = prepared.manifest.rtf, "fleet up");
    // runs/current names the run for commands without --run (see mark_current).
    let status = if dir.starts_with("runs") {
        "fleet status".to_string()
    } else {
        format!("fleet status --run {}", dir.display())
    };
    let notice = format!(
        "fleet up: {stem} in {} ({}); watch it with `{status}`",
        dir.display(),
        clock_words(&prepared.manifest),
    );
    let interrupt = interrupt_flag()?;
    let trial = Trial {
        out: dir.clone(),
        perturb: None,
        run_id: a.run_id,
        timeout: Duration::from_secs_f64(a.timeout_s),
        interrupt: Some(interrupt.clone()),
    };
    let o = run_for_person(&prepared, &trial, &stem, made, Some(notice))?;
    if a.json {
        println!("{}", serde_json::to_string_pretty(&o.result)?);
    } else {
        print_result(&o.result, &dir);
    }
    for f in o.result["faults_not_fired"]
        .as_array()
        .into_iter()
        .flatten()
    {
        eprintln!(
            "fleet up: a fault never came: {}",
            f.as_str().unwrap_or("?")
        );
    }
    Ok(exit_of(&o))
}

/// The manifest's clock, in words.
fn clock_words(m: &Manifest) -> String {
    match m.clock {
        ClockMode::Lockstep => "lockstep, as fast as the robots answer".into(),
        ClockMode::Paced => format!("paced at {}× real time", m.rtf),
        ClockMode::Realtime => format!("real time ×{}", m.rtf),
    }
}

fn resolve(run: &Path) -> PathBuf {
    std::fs::canonicalize(run).unwrap_or_else(|_| run.to_path_buf())
}

/// Runs `fleet status`.
pub fn status(w: Which, json_out: bool) -> Result<ExitCode> {
    let dir = resolve(&w.run);
    let sup = request(&dir, &Request::Status)?;
    let s = &sup.supervisor.unwrap_or_default();
    // The master's own view, over zenoh, like any client. A bad identity is an
    // error (exit 1), not a silent master.
    let master = match crate::operator::Operator::connect(s) {
        Ok(op) => {
            let v = op.status(Duration::from_secs(2));
            op.close();
            v
        }
        Err(e) if crate::operator::is_identity_error(&e) => {
            return Err(e.context("cannot ask the master as the fleet's operator"));
        }
        Err(_) => None,
    };
    if json_out {
        println!(
            "{}",
            serde_json::to_string_pretty(&json!({"supervisor": s, "master": master}))?
        );
        return Ok(ExitCode::SUCCESS);
    }
    println!(
        "run {} in {} — up {:.1} s",
        s["run"].as_str().unwrap_or("?"),
        dir.display(),
        s["uptime_s"].as_f64().unwrap_or(0.0)
    );
    for p in s["processes"].as_array().into_iter().flatten() {
        let state = if p["stopped"] == true {
            "stopped (SIGSTOP)".to_string()
        } else if p["running"] == true {
            format!("running, pid {}", p["pid"])
        } else {
            format!("exited ({})", p["last_exit"].as_str().unwrap_or("?"))
        };
        println!(
            "  {:<18} {:<28} restarts {} ({})",
            p["name"].as_str().unwrap_or("?"),
            state,
            p["restarts"],
            p["restart_policy"].as_str().unwrap_or("?")
        );
    }
    if let Some(cut) = s["partitioned"].as_array().filter(|c| !c.is_empty()) {
        println!(
            "  partitioned: {}",
            cut.iter()
                .filter_map(|x| x.as_str())
                .collect::<Vec<_>>()
                .join(", ")
        );
    }
    match master {
        Some(m) => {
            println!("master: {} — decision {}", m["status"], m["decision_seq"]);
            for r in m["robots"].as_array().into_iter().flatten() {
                println!(
                    "  {:<12} {:<9} {:<8} state {:<24} holding {}",
                    r["id"].as_str().unwrap_or("?"),
                    r["type"].as_str().unwrap_or("?"),
                    r["health"].as_str().unwrap_or("?"),
                    r["state"].as_str().unwrap_or("—"),
                    r["holding"]
                );
            }
        }
        None => println!("master: not answering"),
    }
    Ok(ExitCode::SUCCESS)
}

/// Runs `fleet down`.
pub fn down(w: Which) -> Result<ExitCode> {
    let dir = resolve(&w.run);
    request(&dir, &Request::Down)?;
    // The supervisor stops everything and removes its socket when done.
    let sock = crate::supervisor::socket_path(&dir);
    let deadline = std::time::Instant::now() + Duration::from_secs(60);
    while sock.exists() && std::time::Instant::now() < deadline {
        std::thread::sleep(Duration::from_millis(50));
    }
    if sock.exists() {
        bail!("the fleet in {} did not stop within 60 s", dir.display());
    }
    println!("fleet in {} is down", dir.display());
    Ok(ExitCode::SUCCESS)
}

/// Runs `fleet kill`.
pub fn kill(a: KillArgs) -> Result<ExitCode> {
    let dir = resolve(&a.which.run);
    let f = FaultSpec {
        target: FaultTarget::from(a.robot.clone()),
        signal: Some(Signal::parse(&a.signal).map_err(anyhow::Error::msg)?),
        partition_s: None,
        in_state: a.in_state.clone(),
        after_s: a.after.unwrap_or(0.0),
        resume_after_s: a.resume_after,
    };
    request(&dir, &Request::Fault { fault: f })?;
    println!(
        "{} will get SIG{}{}",
        a.robot,
        a.signal,
        a.in_state
            .map(|s| format!(" when it enters {s:?}"))
            .unwrap_or_default()
    );
    Ok(ExitCode::SUCCESS)
}

/// Runs `fleet partition`.
pub fn partition(a: PartitionArgs) -> Result<ExitCode> {
    let dir = resolve(&a.which.run);
    let f = FaultSpec {
        target: FaultTarget::from(a.robot.clone()),
        signal: None,
        partition_s: Some(a.for_s),
        in_state: a.in_state,
        after_s: 0.0,
        resume_after_s: None,
    };
    request(&dir, &Request::Fault { fault: f })?;
    println!("{} is cut off the fleet bus for {} s", a.robot, a.for_s);
    Ok(ExitCode::SUCCESS)
}

/// Runs `fleet logs`.
pub fn logs(a: LogsArgs) -> Result<ExitCode> {
    let dir = resolve(&a.which.run).join("logs");
    let mut names: Vec<String> = std::fs::read_dir(&dir)
        .with_context(|| format!("no logs in {}", dir.display()))?
        .flatten()
        .filter_map(|e| {
            e.file_name()
                .to_str()
                .and_then(|n| n.strip_suffix(".log"))
                .map(str::to_string)
        })
        .collect();
    names.sort();
    if let Some(p) = &a.process {
        let want = if names.contains(p) {
            p.clone()
        } else {
            manyhands_shared::keys::agent_process(p)
        };
        if !names.contains(&want) {
            bail!(
                "no process {p:?} in {}; there are: {}",
                dir.display(),
                names.join(", ")
            );
        }
        names = vec![want];
    }
    for n in names {
        let text = std::fs::read_to_string(dir.join(format!("{n}.log"))).unwrap_or_default();
        let lines: Vec<&str> = text.lines().collect();
        let from = a.tail.map(|t| lines.len().saturating_sub(t)).unwrap_or(0);
        for l in &lines[from..] {
            println!("{n:>16} | {l}");
        }
    }
    Ok(ExitCode::SUCCESS)
}
