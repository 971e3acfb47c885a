//! The `world` command line.

use std::collections::BTreeMap;
use std::path::PathBuf;
use std::process::ExitCode;
use std::sync::Arc;
use std::sync::atomic::AtomicBool;
use std::time::Duration;

use anyhow::{Context, Result};
use clap::{Parser, Subcommand, ValueEnum};
use serde_json::json;

use manyhands_shared::PaperTask;
use manyhands_shared::catalog::Catalog;

use crate::runner::{ClockMode, RunConfig, run};
use crate::{Scene, World, plot, record};

/// The simulated world of the paper's small robots, served as basic nodes.
#[derive(Debug, Parser)]
#[command(name = "world", version, about)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
enum ClockArg {
    /// Advance when every controller has answered, as fast as possible.
    Lockstep,
    /// Lockstep, but no faster than --rtf.
    Paced,
    /// Advance with the wall clock times --rtf.
    Realtime,
}

#[derive(Debug, clap::Args)]
struct RunArgs {
    /// A scene file (TOML).
    #[arg(long, conflicts_with = "task")]
    scene: Option<PathBuf>,
    /// A paper task's built-in scene.
    #[arg(long)]
    task: Option<PaperTask>,
    /// With the built-in scene, add spare robots.
    #[arg(long)]
    spares: bool,
    /// Robot catalog (default: the paper's, with the scene's robot counts).
    #[arg(long)]
    catalog: Option<PathBuf>,
    /// The run's id: iceoryx2 prefix shared with the agents.
    #[arg(long)]
    run_id: String,
    /// Where to write the world's outputs.
    #[arg(long)]
    out: PathBuf,
    /// Seed of sensor noise.
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// Sensor noise multiplier (0: exact sensors).
    #[arg(long, default_value_t = 1.0)]
    noise: f32,
    /// Perturb the scene as trial K (±2 cm, ±3°).
    #[arg(long)]
    perturb: Option<u64>,
    /// Lockstep (deterministic, as fast as possible) or real time.
    #[arg(long, value_enum, default_value_t = ClockArg::Lockstep)]
    clock: ClockArg,
    /// Real-time factor for --clock realtime and paced.
    #[arg(long, default_value_t = 1.0)]
    rtf: f64,
    /// Lockstep: longest wait for a controller's answer, ms.
    #[arg(long, default_value_t = 1000)]
    answer_timeout_ms: u64,
    /// Longest wait for every controller to be ready, seconds.
    #[arg(long, default_value_t = 60.0)]
    start_timeout_s: f64,
    /// Stop after this much simulated time, seconds.
    #[arg(long, default_value_t = 300.0)]
    max_sim_s: f64,
    /// Longest pause at a breakpoint nobody releases, seconds.
    #[arg(long, default_value_t = 10.0)]
    breakpoint_timeout_s: f64,
}

#[derive(Debug, Subcommand)]
enum Command {
    /// Run the world until stopped (SIGTERM/SIGINT) or the maximum time.
    Run(RunArgs),
}

/// The scene to run (built in or from a file, perturbed on request) and the
/// catalog its robots come from.
fn load_scene(a: &RunArgs) -> Result<(Scene, Catalog)> {
    let base_scene = match (&a.scene, a.task) {
        (Some(p), _) => {
            let catalog = match &a.catalog {
                Some(c) => Catalog::load(c)?,
                None => Catalog::paper_default(),
            };
            Scene::load(p, &catalog)?
        }
        (None, Some(t)) => Scene::paper(t, a.spares),
        (None, None) => anyhow::bail!("give --scene FILE or --task task1|task2|task3|task4"),
    };
    let catalog = match &a.catalog {
        Some(c) => Catalog::load(c)?,
        None => base_scene.catalog(),
    };
    let scene = match a.perturb {
        Some(k) => base_scene.perturbed(k, 0.02, 3.0),
        None => base_scene,
    };
    Ok((scene, catalog))
}

/// A duration given in seconds on the command line as `--flag`.
fn seconds(flag: &str, s: f64) -> Result<Duration> {
    Duration::try_from_secs_f64(s)
        .map_err(|_| anyhow::anyhow!("{flag} {s}: give a number of seconds, 0 or more"))
}

/// How the world runs, from the command line.
fn run_config(a: &RunArgs) -> Result<RunConfig> {
    let mode = match a.clock {
        ClockArg::Lockstep => ClockMode::Lockstep,
        ClockArg::Paced => ClockMode::Paced { rtf: a.rtf },
        ClockArg::Realtime => ClockMode::Realtime { rtf: a.rtf },
    };
    Ok(RunConfig {
        run: a.run_id.clone(),
        mode,
        answer_timeout: Duration::from_millis(a.answer_timeout_ms),
        start_timeout: seconds("--start-timeout-s", a.start_timeout_s)?,
        max_sim_s: a.max_sim_s,
        breakpoint_timeout: seconds("--breakpoint-timeout-s", a.breakpoint_timeout_s)?,
        wall: manyhands_shared::clock::system(),
    })
}

fn run_world(a: RunArgs) -> Result<ExitCode> {
    manyhands_shared::keys::check_name("--run-id", &a.run_id).map_err(anyhow::Error::msg)?;
    let cfg = run_config(&a)?;
    let _cleanup = manyhands_basic_nodes::config::RunCleanup::new(&a.run_id);
    let (scene, catalog) = load_scene(&a)?;
    std::fs::create_dir_all(&a.out)
        .with_context(|| format!("cannot create {}", a.out.display()))?;
    let mut world = World::new(scene, &catalog, a.seed, a.noise)?;
    let stop = Arc::new(AtomicBool::new(false));
    manyhands_telemetry::signals::install(stop.clone()).map_err(anyhow::Error::msg)?;
    let write = |name: &str, bytes: &[u8]| {
        manyhands_shared::fsutil::write_atomic(&a.out.join(name), bytes)
            .with_context(|| format!("cannot write {name}"))
    };
    write("scene.toml", world.scene.to_toml().as_bytes())?;
    // Written as the run goes: a world killed mid-run leaves its recording.
    let mut recorder = record::Recorder::start(&world, &a.out)?;
    tracing::info!(run = %a.run_id, robots = world.robots.len(), "world ready, waiting for controllers");
    let outcome = run(&mut world, &cfg, &stop, &mut |w: &World| {
        if let Some(r) = w.records.last() {
            recorder.record(r);
        }
    });
    let report = match outcome {
        Ok(r) => r,
        Err(e) => {
            let mut meta = BTreeMap::new();
            meta.insert("error".to_string(), e.to_string());
            if let Err(re) = recorder.finish(meta) {
                tracing::warn!(error = %re, "recording not finished");
            }
            let text = json!({"error": e.to_string()});
            let _ = write("world-result.json", text.to_string().as_bytes());
            return Err(e.into());
        }
    };
    let success = world.success.succeeded();
    // Stopped by a signal: said with its name, and the exit status says it too
    // (128 + its number), so a launcher never takes it for the run's own end.
    let signal = manyhands_telemetry::signals::received()
        .filter(|_| report.stopped == crate::runner::STOPPED_REQUESTED);
    let stopped = match signal {
        Some(sig) => format!(
            "{} ({})",
            report.stopped,
            manyhands_telemetry::signals::name(sig)
        ),
        None => report.stopped.clone(),
    };
    let mut meta = BTreeMap::new();
    meta.insert("task".to_string(), world.scene.task.to_string());
    meta.insert("digest".to_string(), world.digest());
    meta.insert("success".to_string(), success.to_string());
    let recorded = recorder.finish(meta);
    if let Err(e) = plot::write(&world, &a.out) {
        tracing::warn!(error = %e, "trajectory plot not written");
    }
    let result = json!({
        "task": world.scene.task,
        "success": success,
        "achieved_at_s": world.success.achieved_at_tick.map(|t| t as f64 * crate::sim::DT_S as f64),
        "predicate": world.success,
        "conditions": world.success.conditions(),
        "why_not": world.success.why_not(),
        "fell_at_s": world.success.fell_at_tick.map(|t| t as f64 * crate::sim::DT_S as f64),
        "dropped": world.dropped(),
        "collided": !world.collisions.is_empty(),
        "collisions": world.collisions,
        "grip_events": world.grip_events,
        "digest": world.digest(),
        "clock": cfg.mode,
        "seed": a.seed,
        "robots": report.robots,
        "timing": report.timing,
        "stopped": stopped,
        "breakpoints": report.breakpoints,
    });
    write(
        "world-result.json",
        serde_json::to_string_pretty(&result)?.as_bytes(),
    )?;
    recorded.context("the world's recording failed")?;
    tracing::info!(
        success,
        ticks = report.timing.ticks,
        "world stopped: {stopped}",
    );
    Ok(match signal {
        Some(sig) => ExitCode::from(manyhands_telemetry::signals::exit_status(sig)),
        None => ExitCode::SUCCESS,
    })
}

/// Runs the command line; the binary's whole `main`.
pub fn main() -> ExitCode {
    manyhands_telemetry::init("world");
    manyhands_basic_nodes::config::quiet_logs();
    let cli = Cli::parse();
    let r = match cli.command {
        Command::Run(a) => run_world(a),
    };
    match r {
        Ok(c) => c,
        Err(e) => {
            eprintln!("world: error: {e:#}");
            ExitCode::FAILURE
        }
    }
}
