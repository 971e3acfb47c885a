//! Loading a DEMO and its states the same way for every command.

use std::path::Path;

use anyhow::{Context, Result, bail};

use manyhands_shared::teaching::StatesFile;

use super::DemoArgs;
use crate::demo::{Demo, load_demo};
use crate::states::{load_states, validate_states};

/// A demonstration with its validated states.
pub struct Taught {
    /// The recording.
    pub demo: Demo,
    /// The states and answers.
    pub states: StatesFile,
    /// Where the states came from, for messages.
    pub states_origin: String,
}

/// Loads the DEMO.
pub fn demo(args: &DemoArgs) -> Result<Demo> {
    Ok(load_demo(&args.demo, args.frames.as_deref())?)
}

/// Loads the DEMO and its states: from `--states`, else from the MCAP's attachment.
pub fn taught(args: &DemoArgs, states: Option<&Path>) -> Result<Taught> {
    let demo = demo(args)?;
    let (states, origin) = match states {
        Some(p) => (load_states(p)?, p.display().to_string()),
        None => match &demo.embedded_states {
            Some(s) => (
                s.clone(),
                format!("{} (states attachment)", args.demo.display()),
            ),
            None => bail!(
                "{}: no states given: pass --states FILE (or import the demonstration with its states)",
                args.demo.display()
            ),
        },
    };
    validate_states(&states, &demo.data, &origin).context("the states do not fit the recording")?;
    Ok(Taught {
        demo,
        states,
        states_origin: origin,
    })
}
