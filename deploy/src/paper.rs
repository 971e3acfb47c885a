//! The paper's tasks taken through the teacher: synthesise, classify, allocate, map,
//! compile — the same library calls as `teacher compile`.

use anyhow::{Result, bail};

use manyhands_shared::catalog::Catalog;
use manyhands_shared::program::FleetProgram;
use manyhands_shared::PaperTask;
use manyhands_teacher::allocate::allocate;
use manyhands_teacher::classify::{AnswerSource, Answers, classify};
use manyhands_teacher::compile::{Input, compile, source_digest};
use manyhands_teacher::demo::assemble;
use manyhands_teacher::features::Signals;
use manyhands_teacher::mapping::map;
use manyhands_teacher::synth::{DEFAULT_NOISE, SynthOptions, synthesize};

/// Synthesises paper task `task` with `seed` and compiles it for the default catalog.
pub fn compile_paper_task(task: PaperTask, seed: u64) -> Result<FleetProgram> {
    let s = synthesize(SynthOptions { task, seed, noise: DEFAULT_NOISE })?;
    let data = assemble(s.log.clone(), Some(s.frames.clone()));
    let signals = Signals::new(&data);
    let (Some(flipped), Some(slipped)) = (s.states.flipped, s.states.slipped) else { bail!("synthesised states carry answers") };
    let answers = Answers { flipped, flipped_from: AnswerSource::StatesFile, slipped, slipped_from: AnswerSource::StatesFile };
    let c = classify(&signals, &s.states, answers);
    let catalog = Catalog::paper_default();
    let a = allocate(&c, &s.states, &signals, &catalog);
    let m = map(&a, &c, &s.states, &catalog, None)?;
    let compiled = compile(Input {
        task_name: task.as_str(),
        classification: &c,
        allocation: &a,
        mapping: &m,
        mapping_file: None,
        catalog: &catalog,
        source_digest: source_digest(&data, &s.states),
    })?;
    Ok(compiled.program)
}
