//! What the proposal tests share: the allocator's decision for a demonstration and
//! its states, and that decision as one line a user would read.
#![allow(dead_code)]

use manyhands_shared::catalog::Catalog;
use manyhands_shared::teaching::{StatesFile, TeachingData};
use manyhands_teacher::allocate::{Allocation, allocate, table5};
use manyhands_teacher::classify::{AnswerSource, Answers, Classification, classify};
use manyhands_teacher::features::Signals;

/// Classifies and allocates `states` (which answer both questions) for the
/// paper's catalog.
pub fn decide(data: &TeachingData, states: &StatesFile) -> (Classification, Allocation) {
    let signals = Signals::new(data);
    let answers = Answers {
        flipped: states.flipped.expect("answer"),
        flipped_from: AnswerSource::StatesFile,
        slipped: states.slipped.expect("answer"),
        slipped_from: AnswerSource::StatesFile,
    };
    let c = classify(&signals, states, answers);
    let a = allocate(&c, states, &signals, &Catalog::paper_default());
    (c, a)
}

/// What a user sees of the decision, as one line.
pub fn decision(a: &Allocation) -> String {
    let robots: Vec<String> = a
        .robots
        .iter()
        .map(|r| format!("{} {} {}", r.id, r.robot_type, r.role))
        .collect();
    format!(
        "executable {}, style {}, bimanual {}, robots [{}], Table 5: {}",
        a.executable,
        a.style,
        a.bimanual,
        robots.join(", "),
        table5(a, &Catalog::paper_default()).decision
    )
}
