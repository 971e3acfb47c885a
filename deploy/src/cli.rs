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
