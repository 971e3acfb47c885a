//! The `fleet` command line.

use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::time::Duration;

use anyhow::{Context, Result};
use clap::{Parser, Subcommand};

use serde_json::json;

use manyhands_shared::PaperTask;
use manyhands_shared::catalog::Catalog;
use manyhands_world::Scene;

use crate::progress::Progress;
use crate::run::RunOptions;

/// Launch and watch a fleet of small robots taught from one demonstration.
#[derive(Debug, Parser)]
#[command(name = "fleet", version, about)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Debug, clap::Args)]
struct RunArgs {
    /// task1 … task4, or a directory with glove.csv, frames.csv and states.toml.
    task: String,
    /// Seed of the synthesised demonstration (and of the world's sensor noise).
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// Run this many seeded trials, each with the placement perturbed (±2 cm, ±3°)
    /// and its own sensor noise, and report the success ratio.
    #[arg(long)]
    trials: Option<u64>,
    /// Print the result as JSON.
    #[arg(long)]
    json: bool,
    /// The run directory (default: runs/<task>-<seed>, made unique).
    #[arg(long)]
    out: Option<PathBuf>,
    /// The scene: task1 … task4 or a scene file (default: the paper task's, or the
    /// demonstration directory's scene.toml).
    #[arg(long)]
    scene: Option<String>,
    /// The robot catalog (default: the paper's Table 2).
    #[arg(long)]
    catalog: Option<PathBuf>,
    /// Add the catalog's spare robots to the scene (a lost robot's work can move to them).
    #[arg(long)]
    spares: bool,
    /// What the master does when a robot is lost.
    #[arg(long, default_value = "recover", value_parser = ["recover", "reassign", "restart", "abort"])]
    on_loss: String,
    /// Run in real time at this factor instead of lockstep.
    #[arg(long)]
    realtime: Option<f64>,
    /// Stay deterministic (lockstep) but run no faster than this real-time factor.
    #[arg(long, conflicts_with = "realtime")]
    pace: Option<f64>,
    /// Longest wall time of one trial, seconds.
    #[arg(long, default_value_t = 300.0)]
    timeout_s: f64,
    /// The run's id (zenoh keys, iceoryx2 prefix); generated when absent. Trials
    /// append `-K`.
    #[arg(long)]
    run_id: Option<String>,
    /// The master's port on 127.0.0.1 (a free one when absent). Trial K uses PORT+K.
    #[arg(long)]
    port: Option<u16>,
}

#[derive(Debug, Subcommand)]
enum Command {
    /// Run a task end to end as separate processes: task1…task4 (synthesised) or a
    /// demonstration directory.
    Run(RunArgs),
    /// Run a paper task's program against the world inside this process (no transport).
    Sim {
        /// task1 … task4.
        task: PaperTask,
        /// Seed.
        #[arg(long, default_value_t = 1)]
        seed: u64,
        /// Print every state and grip event.
        #[arg(long)]
        verbose: bool,
        /// Print the world every N ticks.
        #[arg(long)]
        trace: Option<u64>,
        /// Run this many perturbed trials (±2 cm, ±3°, sensor noise) and report the ratio.
        #[arg(long)]
        trials: Option<u64>,
        /// Run the scene as trial K would perturb it.
        #[arg(long)]
        perturb: Option<u64>,
        /// Run this compiled program instead of the synthesised demonstration's.
        #[arg(long)]
        program: Option<PathBuf>,
    },
}

/// Runs the command line; the binary's whole `main`.
pub fn main() -> ExitCode {
    match run(Cli::parse()) {
        Ok(code) => code,
        Err(e) => {
            eprintln!("fleet: error: {e:#}");
            ExitCode::FAILURE
        }
    }
}

fn run(cli: Cli) -> Result<ExitCode> {
    match cli.command {
        Command::Sim {
            task,
            seed,
            verbose,
            trace,
            trials,
            perturb,
            program,
        } => {
            let program = match program {
                Some(p) => crate::run::read_program(&p)?.0,
                None => crate::paper::compile_paper_task(task, seed)?,
            };
            if let Some(n) = trials {
                let program = std::sync::Arc::new(program);
                let mut ok = 0;
                for k in 0..n {
                    let scene = manyhands_world::Scene::paper(task, false).perturbed(k, 0.02, 3.0);
                    let (o, _) = crate::inproc::run(program.clone(), scene, k, 1.0, 12_000)?;
                    if o.success && o.complete {
                        ok += 1;
                    } else {
                        println!(
                            "trial {k}: failed: faults {:?}, detail {:?}",
                            o.faults, o.success_detail.last
                        );
                    }
                }
                println!("{task}: {ok}/{n} trials succeeded");
                return Ok(ExitCode::SUCCESS);
            }
            let mut scene = manyhands_world::Scene::paper(task, false);
            let mut world_seed = seed;
            if let Some(k) = perturb {
                scene = scene.perturbed(k, 0.02, 3.0);
                world_seed = k;
            }
            let (o, world) =
                crate::inproc::run(std::sync::Arc::new(program), scene, world_seed, 1.0, 12_000)?;
            if let Some(every) = trace {
                for r in world.records.iter().filter(|r| r.tick % every.max(1) == 0) {
                    let robots: Vec<String> = r
                        .robots
                        .iter()
                        .map(|x| {
                            format!(
                                "x{:+.3} y{:+.3} lift{:.3}/{:.3} open{:.3} F{:4.1}",
                                x[0], x[1], x[3], x[7], x[4], x[5]
                            )
                        })
                        .collect();
                    let cmds: Vec<String> = r
                        .commands
                        .iter()
                        .map(|c| format!("v{:+.3}", c[0]))
                        .collect();
                    let b = &r.bodies[0];
                    println!(
                        "{:5} {} | {} | obj ({:+.3},{:+.3},{:+.3}) tilt {:5.1} clr {:+.3} hinge {:4.1}",
                        r.tick,
                        robots.join(" ; "),
                        cmds.join(" "),
                        b[0],
                        b[1],
                        b[2],
                        r.measures.tilt_deg,
                        r.measures.clearance_m,
                        r.measures.hinge_deg
                    );
                }
            }
            if verbose {
                for s in &o.states {
                    println!(
                        "  {:<11} {:<22} {:>6}–{:<6} {}",
                        s.robot,
                        s.state,
                        s.start_tick,
                        s.end_tick.map(|t| t.to_string()).unwrap_or_default(),
                        s.outcome
                    );
                }
                for g in &o.grips {
                    println!("  grip {:?}", g);
                }
            }
            println!(
                "{}",
                serde_json::to_string_pretty(&serde_json::json!({
                    "success": o.success, "complete": o.complete, "ticks": o.ticks, "faults": o.faults,
                    "dropped": o.dropped, "collisions": o.collisions, "success_detail": o.success_detail,
                }))?
            );
            Ok(if o.success {
                ExitCode::SUCCESS
            } else {
                ExitCode::FAILURE
            })
        }
        Command::Run(a) => run_task(a),
    }
}

/// A run directory: the given one must not hold an earlier run (its journal would be
/// resumed); the default one is made unique.
fn run_dir(out: Option<PathBuf>, task: &str, seed: u64) -> Result<PathBuf> {
    if let Some(dir) = out {
        if dir.join("journal.mhj").exists() || dir.join("trial-0").exists() {
            anyhow::bail!(
                "{} holds an earlier run; give another --out or remove it",
                dir.display()
            );
        }
        return Ok(dir);
    }
    let name = Path::new(task)
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_else(|| task.to_string());
    let base = PathBuf::from("runs").join(format!("{name}-{seed}"));
    let mut dir = base.clone();
    let mut n = 1;
    while dir.exists() {
        n += 1;
        dir = PathBuf::from(format!("{}.{n}", base.display()));
    }
    Ok(dir)
}

fn load_scene(spec: &str, spares: bool, catalog: &Catalog) -> Result<Scene> {
    match spec.parse::<PaperTask>() {
        Ok(t) => Ok(Scene::paper(t, spares)),
        Err(_) => Ok(Scene::load(Path::new(spec), catalog)?),
    }
}

fn run_task(a: RunArgs) -> Result<ExitCode> {
    if let Some(id) = &a.run_id {
        manyhands_shared::keys::check_name("--run-id", id).map_err(anyhow::Error::msg)?;
    }
    let dir = run_dir(a.out.clone(), &a.task, a.seed)?;
    let catalog = match &a.catalog {
        Some(p) => Catalog::load(p)?,
        None => Catalog::paper_default(),
    };
    // Teach: synthesise (a paper task) or load the demonstration, then compile.
    let (program, scene) = match a.task.parse::<PaperTask>() {
        Ok(t) => {
            let demo = dir.join("demo");
            crate::paper::synthesize_into(t, a.seed, &demo)?;
            let program = crate::paper::compile_demo_dir(&demo, t.as_str(), &catalog)?;
            let scene = load_scene(a.scene.as_deref().unwrap_or(t.as_str()), a.spares, &catalog)?;
            (program, scene)
        }
        Err(_) => {
            let demo = PathBuf::from(&a.task);
            if !demo.is_dir() {
                anyhow::bail!(
                    "{}: not a paper task (task1 … task4) and not a demonstration directory",
                    a.task
                );
            }
            let name = demo
                .file_name()
                .map(|n| n.to_string_lossy().into_owned())
                .unwrap_or_else(|| "demonstration".into());
            let program = crate::paper::compile_demo_dir(&demo, &name, &catalog)?;
            let spec = match &a.scene {
                Some(s) => s.clone(),
                None if demo.join("scene.toml").exists() => {
                    demo.join("scene.toml").display().to_string()
                }
                None => anyhow::bail!(
                    "{} has no scene.toml: give --scene task1 … task4 or a scene file",
                    demo.display()
                ),
            };
            (program, load_scene(&spec, a.spares, &catalog)?)
        }
    };
    std::fs::create_dir_all(&dir).with_context(|| format!("cannot create {}", dir.display()))?;
    let program_path = crate::run::write_program(&program, &dir)?;
    let base = RunOptions {
        scene: scene.clone(),
        catalog: scene.catalog(),
        program_path,
        world_seed: a.seed,
        out: dir.clone(),
        timeout: Duration::from_secs_f64(a.timeout_s),
        on_loss: a.on_loss.clone(),
        realtime: a.realtime,
        pace: a.pace,
        master_args: Vec::new(),
        run_id: a.run_id.clone(),
        port: a.port,
    };
    let Some(trials) = a.trials else {
        let o = crate::run::run(&base)?;
        if a.json {
            println!("{}", serde_json::to_string_pretty(&o.result)?);
        } else {
            print_result(&o.result, &dir);
        }
        return Ok(if o.success {
            ExitCode::SUCCESS
        } else {
            ExitCode::FAILURE
        });
    };
    let mut progress = Progress::new(&a.task, trials);
    let mut rows = Vec::new();
    let mut ok = 0;
    for k in 0..trials {
        let opts = RunOptions {
            scene: scene.perturbed(k, 0.02, 3.0),
            world_seed: k,
            out: dir.join(format!("trial-{k}")),
            run_id: a.run_id.as_ref().map(|r| format!("{r}-{k}")),
            port: a.port.map(|p| p.saturating_add(k as u16)),
            ..base.clone()
        };
        let (success, note) = match crate::run::run(&opts) {
            Ok(o) => (
                o.success,
                o.result["closed_reason"].as_str().unwrap_or("").to_string(),
            ),
            Err(e) => (false, format!("{e:#}")),
        };
        ok += u64::from(success);
        if !success {
            progress.println(&format!(
                "trial {k} failed: {note} (see {})",
                opts.out.display()
            ));
        }
        progress.step(&format!("{ok} succeeded"));
        rows.push(json!({"trial": k, "success": success, "dir": opts.out, "note": note}));
    }
    progress.finish();
    let ratio = ok as f64 / trials.max(1) as f64;
    let summary = json!({"task": a.task, "trials": trials, "succeeded": ok, "success_ratio": ratio, "runs": rows});
    manyhands_shared::fsutil::write_atomic(
        &dir.join("trials.json"),
        serde_json::to_string_pretty(&summary)?.as_bytes(),
    )?;
    if a.json {
        println!("{}", serde_json::to_string_pretty(&summary)?);
    } else {
        println!(
            "{}: {ok}/{trials} trials succeeded ({:.0} %); run directory {}",
            a.task,
            ratio * 100.0,
            dir.display()
        );
    }
    Ok(if ok == trials {
        ExitCode::SUCCESS
    } else {
        ExitCode::FAILURE
    })
}

fn print_result(r: &serde_json::Value, dir: &Path) {
    let verdict = if r["success"].as_bool() == Some(true) {
        "success"
    } else {
        "FAILED"
    };
    println!(
        "{}: {verdict} — {:.1} s simulated, {:.1} s wall; {}",
        r["task"]["name"].as_str().unwrap_or("?"),
        r["sim_time_s"].as_f64().unwrap_or(f64::NAN),
        r["wall_time_s"].as_f64().unwrap_or(f64::NAN),
        r["closed_reason"]
            .as_str()
            .unwrap_or("the master did not close the run"),
    );
    for s in r["states"].as_array().into_iter().flatten() {
        println!(
            "  {:<10} {:<26} {:>7.2} – {}",
            s["robot"].as_str().unwrap_or("?"),
            s["state"].as_str().unwrap_or("?"),
            s["start_s"].as_f64().unwrap_or(f64::NAN),
            s["end_s"]
                .as_f64()
                .map(|x| format!("{x:.2} s"))
                .unwrap_or_else(|| "—".into()),
        );
    }
    for f in r["faults"].as_array().into_iter().flatten() {
        println!("  fault: {}", f.as_str().unwrap_or("?"));
    }
    println!("run directory: {}", dir.display());
}
