//! Demonstrations taken through the teacher — synthesise (for a paper task), load,
//! validate, classify, allocate, map, compile — with the same library calls as
//! `teacher compile`.

use std::path::Path;

use anyhow::{Context, Result};

use manyhands_shared::PaperTask;
use manyhands_shared::catalog::Catalog;
use manyhands_shared::program::FleetProgram;
use manyhands_shared::teaching::{StatesFile, TeachingData};
use manyhands_teacher::allocate::allocate;
use manyhands_teacher::classify::{AnswerSource, Answers, classify};
use manyhands_teacher::compile::{Input, compile, source_digest};
use manyhands_teacher::demo::{assemble, load_demo};
use manyhands_teacher::features::Signals;
use manyhands_teacher::mapping::map;
use manyhands_teacher::states::{load_states, validate_states};
use manyhands_teacher::synth::{DEFAULT_NOISE, SynthOptions, files_in, synthesize, write_to_dir};

/// Compiles teaching data and its states for `catalog`.
pub fn compile_teaching(
    task_name: &str,
    data: &TeachingData,
    states: &StatesFile,
    catalog: &Catalog,
) -> Result<FleetProgram> {
    let signals = Signals::new(data);
    let answers = Answers {
        flipped: states
            .flipped
            .context("the states file must answer `flipped` for a fleet run")?,
        flipped_from: AnswerSource::StatesFile,
        slipped: states
            .slipped
            .context("the states file must answer `slipped` for a fleet run")?,
        slipped_from: AnswerSource::StatesFile,
    };
    let c = classify(&signals, states, answers);
    let a = allocate(&c, states, &signals, catalog);
    let m = map(&a, &c, states, catalog, None)?;
    let compiled = compile(Input {
        task_name,
        classification: &c,
        allocation: &a,
        mapping: &m,
        mapping_file: None,
        catalog,
        source_digest: source_digest(data, states),
    })?;
    Ok(compiled.program)
}

/// Synthesises paper task `task` with `seed` and compiles it for the default catalog.
pub fn compile_paper_task(task: PaperTask, seed: u64) -> Result<FleetProgram> {
    let s = synthesize(SynthOptions {
        task,
        seed,
        noise: DEFAULT_NOISE,
    })?;
    let data = assemble(s.log.clone(), Some(s.frames.clone()));
    compile_teaching(task.as_str(), &data, &s.states, &Catalog::paper_default())
}

/// Synthesises paper task `task` into `dir` (glove.csv, frames.csv, states.toml).
pub fn synthesize_into(task: PaperTask, seed: u64, dir: &Path) -> Result<()> {
    let opts = SynthOptions {
        task,
        seed,
        noise: DEFAULT_NOISE,
    };
    let s = synthesize(opts)?;
    write_to_dir(&s, dir, opts).with_context(|| format!("cannot write {}", dir.display()))?;
    Ok(())
}

/// Loads and compiles the demonstration in `dir` (glove.csv, optional frames.csv,
/// states.toml with both answers).
pub fn compile_demo_dir(dir: &Path, name: &str, catalog: &Catalog) -> Result<FleetProgram> {
    let files = files_in(dir);
    let demo = load_demo(
        &files.glove,
        files.frames.exists().then_some(files.frames.as_path()),
    )?;
    let states = load_states(&files.states)?;
    validate_states(&states, &demo.data, &files.states.display().to_string())?;
    compile_teaching(name, &demo.data, &states, catalog)
}
