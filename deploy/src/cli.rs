//! The `fleet` command line.

use std::path::PathBuf;
use std::process::ExitCode;

use anyhow::{Context, Result};
use clap::{Parser, Subcommand};

use manyhands_shared::PaperTask;
use manyhands_teacher::classify::{AnswerSource, Answers, classify};
use manyhands_teacher::demo::load_demo;
use manyhands_teacher::features::Signals;
use manyhands_teacher::states::{load_states, validate_states};
use manyhands_teacher::synth::{DEFAULT_NOISE, SynthOptions, files_in, synthesize, write_to_dir};

/// Launch and watch a fleet of small robots taught from one demonstration.
#[derive(Debug, Parser)]
#[command(name = "fleet", version, about)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Debug, Subcommand)]
enum Command {
    /// Run a task end to end: task1…task4 (synthesised) or a demonstration directory.
    Run {
        /// task1 … task4, or a directory with glove.csv, frames.csv and states.toml.
        task: String,
        /// Seed of the synthesised demonstration.
        #[arg(long, default_value_t = 1)]
        seed: u64,
        /// Where to write the run directory (default: runs/<task>-<seed>).
        #[arg(long)]
        out: Option<PathBuf>,
    },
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
        Command::Sim { task, seed, verbose, trace, trials, perturb } => {
            let program = crate::paper::compile_paper_task(task, seed)?;
            if let Some(n) = trials {
                let program = std::sync::Arc::new(program);
                let mut ok = 0;
                for k in 0..n {
                    let scene = manyhands_world::Scene::paper(task, false).perturbed(k, 0.02, 3.0);
                    let (o, _) = crate::inproc::run(program.clone(), scene, k, 1.0, 12_000)?;
                    if o.success {
                        ok += 1;
                    } else {
                        println!("trial {k}: failed: faults {:?}, detail {:?}", o.faults, o.success_detail.last);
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
            let (o, world) = crate::inproc::run(std::sync::Arc::new(program), scene, world_seed, 1.0, 12_000)?;
            if let Some(every) = trace {
                for r in world.records.iter().filter(|r| r.tick % every.max(1) == 0) {
                    let robots: Vec<String> = r.robots.iter().map(|x| format!("x{:+.3} y{:+.3} lift{:.3}/{:.3} open{:.3} F{:4.1}", x[0], x[1], x[3], x[7], x[4], x[5])).collect();
                    let cmds: Vec<String> = r.commands.iter().map(|c| format!("v{:+.3}", c[0])).collect();
                    let b = &r.bodies[0];
                    println!("{:5} {} | {} | obj ({:+.3},{:+.3},{:+.3}) tilt {:5.1} clr {:+.3} hinge {:4.1}", r.tick, robots.join(" ; "), cmds.join(" "), b[0], b[1], b[2], r.measures.tilt_deg, r.measures.clearance_m, r.measures.hinge_deg);
                }
            }
            if verbose {
                for s in &o.states {
                    println!("  {:<11} {:<22} {:>6}–{:<6} {}", s.robot, s.state, s.start_tick, s.end_tick.map(|t| t.to_string()).unwrap_or_default(), s.outcome);
                }
                for g in &o.grips {
                    println!("  grip {:?}", g);
                }
            }
            println!("{}", serde_json::to_string_pretty(&serde_json::json!({
                "success": o.success, "complete": o.complete, "ticks": o.ticks, "faults": o.faults,
                "dropped": o.dropped, "collisions": o.collisions, "success_detail": o.success_detail,
            }))?);
            Ok(if o.success { ExitCode::SUCCESS } else { ExitCode::FAILURE })
        }
        Command::Run { task, seed, out } => {
            let run_dir =
                out.unwrap_or_else(|| PathBuf::from("runs").join(format!("{task}-{seed}")));
            let demo_dir = match task.parse::<PaperTask>() {
                Ok(t) => {
                    let opts = SynthOptions {
                        task: t,
                        seed,
                        noise: DEFAULT_NOISE,
                    };
                    let s = synthesize(opts)?;
                    let dir = run_dir.join("demo");
                    write_to_dir(&s, &dir, opts)
                        .with_context(|| format!("cannot write {}", dir.display()))?;
                    println!(
                        "synthesised {t} ({}) into {}",
                        t.description(),
                        dir.display()
                    );
                    dir
                }
                Err(_) => PathBuf::from(&task),
            };
            let files = files_in(&demo_dir);
            let demo = load_demo(
                &files.glove,
                files.frames.exists().then_some(files.frames.as_path()),
            )?;
            let states = load_states(&files.states)?;
            validate_states(&states, &demo.data, &files.states.display().to_string())?;
            let answers = Answers {
                flipped: states
                    .flipped
                    .context("the states file must answer flipped for a fleet run")?,
                flipped_from: AnswerSource::StatesFile,
                slipped: states
                    .slipped
                    .context("the states file must answer slipped for a fleet run")?,
                slipped_from: AnswerSource::StatesFile,
            };
            let c = classify(&Signals::new(&demo.data), &states, answers);
            println!(
                "classified: {} hand(s), {} ({}), bimanual {}",
                c.hands_used.len(),
                c.style.paper_name(),
                c.style,
                c.bimanual
            );
            for r in &c.reasons {
                println!("  - {r}");
            }
            Ok(ExitCode::SUCCESS)
        }
    }
}
