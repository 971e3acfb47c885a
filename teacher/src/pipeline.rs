//! The teaching pipeline, written once: a demonstration and its states
//! ([`Taught`]), classified ([`classify`]), allocated ([`allocate`]), mapped to
//! behaviors ([`map`]) and compiled into the verified, hashed program ([`compile`]).
//!
//! `teacher explain` stops after the allocation ([`allocate_lesson`]), `teacher map`
//! after the mapping ([`map_lesson`]), `teacher compile` and the fleet launcher
//! (`fleet run`, `fleet up`) go to the end ([`compile_lesson`]): the same calls, so
//! a program compiled by hand and one a fleet runs are the same bytes.

use std::path::Path;

use manyhands_shared::catalog::Catalog;
use manyhands_shared::teaching::{StatesFile, TeachingData};

use crate::allocate::{Allocation, allocate};
use crate::classify::{AnswerSource, Answers, Classification, classify};
use crate::compile::{CompileError, Compiled, Input, compile, source_digest};
use crate::demo::{Demo, DemoError, load_demo};
use crate::features::Signals;
use crate::mapping::file::{MappingError, MappingFile};
use crate::mapping::{Mapping, map};
use crate::states::{StatesError, load_states, validate_states};
use crate::synth::files_in;

/// Why the pipeline stopped, naming the file or the rule.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum PipelineError {
    /// The demonstration could not be read.
    #[error(transparent)]
    Demo(#[from] DemoError),
    /// The states file could not be read.
    #[error(transparent)]
    States(#[from] StatesError),
    /// Neither a states file nor states inside the demonstration.
    #[error(
        "{demo}: no states given: propose them with `teacher segment {demo} --out states.toml`, \
         check them, then pass --states states.toml (or import the demonstration with its states)"
    )]
    NoStates {
        /// The demonstration.
        demo: String,
    },
    /// The states contradict the recording (a state beyond its end, …).
    #[error("the states do not fit the recording: {0}")]
    Misfit(StatesError),
    /// The states file leaves one of the paper's two questions open, and nothing
    /// else may answer it (a fleet run asks no one).
    #[error("{origin}: no answer to {question:?}: add `{field} = true` or `{field} = false`")]
    Unanswered {
        /// The states file.
        origin: String,
        /// The question.
        question: &'static str,
        /// Its field in the states file.
        field: &'static str,
    },
    /// The allocation found the task not executable with the catalog.
    #[error(
        "the task is not executable with this catalog: rule {rule}: {why} (run `teacher explain` for every rule)"
    )]
    NotExecutable {
        /// The failing rule.
        rule: u8,
        /// Why.
        why: String,
    },
    /// The mapping file does not fit the allocation.
    #[error(transparent)]
    Mapping(#[from] MappingError),
    /// The program could not be built or verified.
    #[error(transparent)]
    Compile(#[from] CompileError),
}

/// A demonstration with its validated states.
#[derive(Debug, Clone)]
pub struct Taught {
    /// The recording.
    pub demo: Demo,
    /// The states and answers.
    pub states: StatesFile,
    /// Where the states came from, for messages.
    pub states_origin: String,
}

impl Taught {
    /// Loads a demonstration (glove CSV with optional frame times, or a teaching
    /// MCAP) and its states: from `states`, else from the MCAP's attachment; and
    /// checks the states against the recording.
    pub fn load(
        demo: &Path,
        frames: Option<&Path>,
        states: Option<&Path>,
    ) -> Result<Taught, PipelineError> {
        let loaded = load_demo(demo, frames)?;
        // A demonstration directory brings its own states file, as `fleet run` and
        // the studio take it.
        let dir_states = demo.is_dir().then(|| demo.join("states.toml"));
        let states = states.or(dir_states.as_deref().filter(|p| p.exists()));
        let (states, origin) = match states {
            Some(p) => (load_states(p)?, p.display().to_string()),
            None => match &loaded.embedded_states {
                Some(s) => (s.clone(), format!("{} (states attachment)", demo.display())),
                None => {
                    return Err(PipelineError::NoStates {
                        demo: demo.display().to_string(),
                    });
                }
            },
        };
        validate_states(&states, &loaded.data, &origin).map_err(PipelineError::Misfit)?;
        Ok(Taught {
            demo: loaded,
            states,
            states_origin: origin,
        })
    }

    /// Loads a demonstration directory: `glove.csv`, `frames.csv` when present,
    /// `states.toml` (what `teacher synth` writes, docs/formats.md §1–§3).
    pub fn from_dir(dir: &Path) -> Result<Taught, PipelineError> {
        let files = files_in(dir);
        let frames = files.frames.exists().then_some(files.frames.as_path());
        Taught::load(&files.glove, frames, Some(&files.states))
    }

    /// Both answers as the states file gives them; a question it leaves open is an
    /// error (for runs that ask no one).
    pub fn answers_from_states(&self) -> Result<Answers, PipelineError> {
        answers_in(&self.states, &self.states_origin)
    }
}

/// Both answers from `states` (read from `origin`); a question left open is an error.
pub fn answers_in(states: &StatesFile, origin: &str) -> Result<Answers, PipelineError> {
    let need = |v: Option<bool>, question, field| {
        v.ok_or_else(|| PipelineError::Unanswered {
            origin: origin.to_string(),
            question,
            field,
        })
    };
    Ok(Answers {
        flipped: need(states.flipped, "Did you flip the object?", "flipped")?,
        flipped_from: AnswerSource::StatesFile,
        slipped: need(states.slipped, "Did the object slip?", "slipped")?,
        slipped_from: AnswerSource::StatesFile,
    })
}

/// What the pipeline teaches from: one demonstration, its states and answers, the
/// catalog to allocate from, and optionally a mapping file (docs/formats.md §6).
#[derive(Debug, Clone, Copy)]
pub struct Lesson<'a> {
    /// The recording.
    pub data: &'a TeachingData,
    /// Its states.
    pub states: &'a StatesFile,
    /// The two answers.
    pub answers: Answers,
    /// The robots to allocate from.
    pub catalog: &'a Catalog,
    /// A mapping file and its path, overriding states and adding synchronisation.
    pub mapping_file: Option<(&'a MappingFile, &'a str)>,
}

/// The pipeline's results up to the mapping.
#[derive(Debug, Clone)]
pub struct Mapped {
    /// The classification.
    pub classification: Classification,
    /// The allocation (executable).
    pub allocation: Allocation,
    /// Every robot's states as steps of behaviors.
    pub mapping: Mapping,
}

/// Classifies and allocates (rules 1–8); the allocation says whether the task can
/// run, and why not (`teacher explain` prints either).
pub fn allocate_lesson(l: &Lesson<'_>) -> (Classification, Allocation) {
    let signals = Signals::new(l.data);
    let classification = classify(&signals, l.states, l.answers);
    let allocation = allocate(&classification, l.states, &signals, l.catalog);
    (classification, allocation)
}

/// Classifies, allocates and maps; fails with the allocation's reason when the task
/// cannot run.
pub fn map_lesson(l: &Lesson<'_>) -> Result<Mapped, PipelineError> {
    let (classification, allocation) = allocate_lesson(l);
    if let Some((rule, why)) = &allocation.failure {
        return Err(PipelineError::NotExecutable {
            rule: *rule,
            why: why.clone(),
        });
    }
    let mapping = map(
        &allocation,
        &classification,
        l.states,
        l.catalog,
        l.mapping_file,
    )?;
    Ok(Mapped {
        classification,
        allocation,
        mapping,
    })
}

/// The whole pipeline: the verified, hashed program of `l`, named `task_name`
/// (kept beside the hashed bytes: docs/formats.md §10).
pub fn compile_lesson(l: &Lesson<'_>, task_name: &str) -> Result<Compiled, PipelineError> {
    let m = map_lesson(l)?;
    Ok(compile(Input {
        task_name,
        classification: &m.classification,
        allocation: &m.allocation,
        mapping: &m.mapping,
        mapping_file: l.mapping_file,
        catalog: l.catalog,
        source_digest: source_digest(l.data, l.states),
    })?)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::demo::assemble;
    use crate::synth::{DEFAULT_NOISE, SynthOptions, synthesize};
    use manyhands_shared::PaperTask;

    fn lesson_parts(task: PaperTask) -> (TeachingData, StatesFile) {
        let s = synthesize(SynthOptions {
            task,
            seed: 1,
            noise: DEFAULT_NOISE,
        })
        .expect("synth");
        (assemble(s.log.clone(), Some(s.frames.clone())), s.states)
    }

    #[test]
    fn a_question_the_states_leave_open_is_named() {
        let (_, mut states) = lesson_parts(PaperTask::Task1);
        states.slipped = None;
        let e = answers_in(&states, "demo/states.toml").expect_err("open question");
        assert_eq!(
            e.to_string(),
            "demo/states.toml: no answer to \"Did the object slip?\": add `slipped = true` or `slipped = false`"
        );
    }

    #[test]
    fn a_task_the_catalog_cannot_do_stops_before_the_mapping() {
        let (data, states) = lesson_parts(PaperTask::Task4);
        let mut catalog = Catalog::paper_default();
        catalog.robot_type.retain(|t| t.name != "lift");
        let l = Lesson {
            data: &data,
            states: &states,
            answers: answers_in(&states, "states.toml").expect("answered"),
            catalog: &catalog,
            mapping_file: None,
        };
        let (_, a) = allocate_lesson(&l);
        assert!(!a.executable);
        match map_lesson(&l) {
            Err(PipelineError::NotExecutable { rule, why }) => {
                assert_eq!(Some((rule, why)), a.failure);
            }
            other => panic!("not executable, got {other:?}"),
        }
    }

    #[test]
    fn the_whole_pipeline_gives_the_program_of_its_parts() {
        let (data, states) = lesson_parts(PaperTask::Task2);
        let catalog = Catalog::paper_default();
        let l = Lesson {
            data: &data,
            states: &states,
            answers: answers_in(&states, "states.toml").expect("answered"),
            catalog: &catalog,
            mapping_file: None,
        };
        let m = map_lesson(&l).expect("maps");
        let c = compile_lesson(&l, "task2").expect("compiles");
        assert_eq!(c.program.robots.len(), m.mapping.robots.len());
        assert_eq!(c.program.task.name, "task2");
        let again = compile_lesson(&l, "task2").expect("compiles");
        assert_eq!(c.hash, again.hash, "deterministic");
    }
}
