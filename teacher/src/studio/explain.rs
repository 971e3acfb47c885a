//! The explanation of the open demonstration's saved states: the same steps and
//! the same JSON as `teacher explain DEMO --states FILE --json`, and the command
//! line's messages but where they name a flag: the page says what to do on it.

use manyhands_shared::catalog::Catalog;
use manyhands_shared::teaching::StatesFile;

use super::error::ApiError;
use super::opened::Opened;
use super::store::OnDisk;
use crate::allocate::{Allocation, allocate, answer_json};
use crate::classify::{AnswerSource, Answers, Classification, classify};
use crate::features::Signals;
use crate::states::validate_states;

/// The states the command line would take for this demonstration: the states
/// file when it exists, else the MCAP's attachment; with their origin for messages.
pub fn taught_states(
    opened: &Opened,
    disk: &OnDisk,
    origin: &str,
) -> Result<(StatesFile, String), ApiError> {
    match &disk.parsed {
        Some(Ok(s)) => Ok((s.clone(), origin.to_string())),
        Some(Err(e)) => Err(ApiError::unprocessable(e.to_string())),
        None => match &opened.embedded_states {
            Some(s) => Ok((
                s.clone(),
                format!("{} (states attachment)", opened.sources.demo.display()),
            )),
            // The page's words: what to do on the page, not the command line's flags.
            None => Err(ApiError::unprocessable(format!(
                "{}: no states yet: press “Propose states” on the Teach tab (or mark them \
                 on the lanes), then correct them",
                opened.sources.demo.display()
            ))),
        },
    }
}

/// The saved states taken through classification and allocation, as the command
/// line does before it explains, maps or compiles.
pub struct Allocated {
    /// The states and answers.
    pub states: StatesFile,
    /// Where they came from, for messages.
    pub origin: String,
    /// The classification.
    pub classification: Classification,
    /// The allocation (executable or not).
    pub allocation: Allocation,
}

/// Validates the saved states against the recording, reads both answers, then
/// classifies and allocates; the errors are the command line's.
pub fn allocated(
    opened: &Opened,
    disk: &OnDisk,
    origin: &str,
    catalog: &Catalog,
) -> Result<Allocated, ApiError> {
    let (states, origin) = taught_states(opened, disk, origin)?;
    validate_states(&states, &opened.data, &origin).map_err(|e| {
        ApiError::unprocessable(format!("the states do not fit the recording: {e}"))
    })?;
    let unanswered = |q: &str, field: &str| {
        ApiError::unprocessable(format!(
            "the answer to {q:?} is not in {origin} yet ({field} = true|false): answer it on the Teach tab"
        ))
        .with_field(field)
    };
    let flipped = states
        .flipped
        .ok_or_else(|| unanswered("Did you flip the object?", "flipped"))?;
    let slipped = states
        .slipped
        .ok_or_else(|| unanswered("Did the object slip?", "slipped"))?;
    let answers = Answers {
        flipped,
        flipped_from: AnswerSource::StatesFile,
        slipped,
        slipped_from: AnswerSource::StatesFile,
    };
    let signals = Signals::new(&opened.data);
    let classification = classify(&signals, &states, answers);
    let allocation = allocate(&classification, &states, &signals, catalog);
    Ok(Allocated {
        states,
        origin,
        classification,
        allocation,
    })
}

/// `teacher explain --json` on the saved states.
pub fn explain(
    opened: &Opened,
    disk: &OnDisk,
    origin: &str,
    catalog: &Catalog,
) -> Result<serde_json::Value, ApiError> {
    let a = allocated(opened, disk, origin, catalog)?;
    Ok(answer_json(&a.allocation, catalog))
}
