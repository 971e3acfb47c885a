//! Real runs of the four paper tasks (`fleet run taskN`, lockstep, as processes,
//! on the default mutual TLS, each several times; task 1 once more over plain
//! TCP): the control tick, lockstep and resources rows read their `result.json`. Only the
//! figures the rows use are read; a figure missing from a result is `None` in the
//! row, never a made-up number.

use std::collections::BTreeMap;
use std::path::Path;

use anyhow::{Context, Result};
use serde::{Deserialize, Serialize};

use super::scratch::run_id;
use crate::procs::free_port;

/// The world's timing of a run, as `result.json` gives it.
#[derive(Debug, Clone, Default, Deserialize)]
#[serde(default)]
pub struct Timing {
    /// Ticks simulated.
    pub ticks: Option<u64>,
    /// Ticks per wall second.
    pub ticks_per_s: Option<f64>,
    /// Simulated seconds per wall second.
    pub real_time_factor: Option<f64>,
    /// Share of tick time in physics.
    pub physics_share: Option<f64>,
    /// Share of tick time in IPC and agents.
    pub ipc_share: Option<f64>,
    /// Sensors published → every controller's answer, median, µs.
    pub tick_round_trip_p50_us: Option<f64>,
    /// The same, 99th percentile, µs.
    pub tick_round_trip_p99_us: Option<f64>,
}

/// A process's cost over the run.
#[derive(Debug, Clone, Copy, Default, Serialize, Deserialize)]
#[serde(default)]
pub struct ProcessUsage {
    /// CPU seconds (user + system) over its incarnations.
    pub cpu_s: f64,
    /// Peak resident memory, kB.
    pub peak_rss_kb: u64,
    /// How many times it ran.
    pub incarnations: u32,
}

#[derive(Debug, Clone, Default, Deserialize)]
#[serde(default)]
struct World {
    timing: Timing,
}

/// What the rows read of one run's `result.json`.
#[derive(Debug, Clone, Default, Deserialize)]
#[serde(default)]
pub struct PaperRun {
    /// The task (`task1` …), set by the bench.
    #[serde(skip)]
    pub task: String,
    /// Whether the run succeeded.
    pub success: bool,
    /// The robots of the program.
    pub robots: Vec<serde::de::IgnoredAny>,
    /// Wall time, seconds.
    pub wall_time_s: Option<f64>,
    /// Simulated time, seconds.
    pub sim_time_s: Option<f64>,
    /// Each process's cost.
    pub resources: BTreeMap<String, ProcessUsage>,
    world: World,
}

impl PaperRun {
    /// The world's timing.
    pub fn timing(&self) -> &Timing {
        &self.world.timing
    }
}

/// The four paper tasks, each run `rounds` times under `work` on the fleet's
/// default bus (mutual TLS), round by round, so a slow spell of the machine falls
/// on every task rather than on one: per task, its runs in order.
pub fn paper_runs(work: &Path, rounds: usize) -> Result<Vec<Vec<PaperRun>>> {
    const TASKS: [&str; 4] = ["task1", "task2", "task3", "task4"];
    let mut runs: Vec<Vec<PaperRun>> = TASKS.iter().map(|_| Vec::new()).collect();
    for round in 0..rounds.max(1) {
        for (t, task_runs) in TASKS.iter().zip(&mut runs) {
            task_runs.push(paper_run(work, t, false, round)?);
        }
    }
    Ok(runs)
}

/// Paper task `t` run under `work` (its `round`-th run): over mutual TLS, or with
/// `insecure` over plain TCP.
pub fn paper_run(work: &Path, t: &str, insecure: bool, round: usize) -> Result<PaperRun> {
    let tag = match (insecure, round) {
        (false, 0) => t.to_string(),
        (false, r) => format!("{t}r{r}"),
        (true, 0) => format!("{t}tcp"),
        (true, r) => format!("{t}tcpr{r}"),
    };
    let dir = work.join(format!("run-{tag}"));
    let port = free_port()?.to_string();
    let mut args = vec![
        "run".to_string(),
        t.into(),
        "--out".into(),
        dir.display().to_string(),
        "--port".into(),
        port,
        "--run-id".into(),
        run_id(&tag),
    ];
    if insecure {
        args.push("--insecure".into());
    }
    let status = std::process::Command::new(crate::procs::bin_dir().join("fleet"))
        .args(&args)
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::null())
        .status()
        .context("fleet run")?;
    let path = dir.join("result.json");
    let text =
        std::fs::read_to_string(&path).with_context(|| format!("{t}: no result ({status})"))?;
    let mut r: PaperRun =
        serde_json::from_str(&text).with_context(|| format!("{}", path.display()))?;
    r.task = t.to_string();
    Ok(r)
}
