//! The paper's two questions: from flags, the states file, or the terminal.

use std::io::{BufRead, IsTerminal, Write};

use anyhow::{Result, bail};

use crate::classify::{AnswerSource, Answers};

/// A yes/no flag value.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum YesNo {
    /// Yes.
    Yes,
    /// No.
    No,
}

/// The answer flags every classifying command takes.
#[derive(Debug, Clone, clap::Args)]
pub struct AnswerArgs {
    /// Answer to "Did you flip the object?" (overrides the states file).
    #[arg(long, value_enum)]
    pub flipped: Option<YesNo>,
    /// Answer to "Did the object slip?" (overrides the states file).
    #[arg(long, value_enum)]
    pub slipped: Option<YesNo>,
}

fn ask(question: &str) -> Result<bool> {
    let stdin = std::io::stdin();
    let mut line = String::new();
    for _ in 0..3 {
        eprint!("{question} [yes/no] ");
        std::io::stderr().flush()?;
        line.clear();
        if stdin.lock().read_line(&mut line)? == 0 {
            bail!("no answer to {question:?}: stdin closed");
        }
        match line.trim().to_lowercase().as_str() {
            "y" | "yes" => return Ok(true),
            "n" | "no" => return Ok(false),
            _ => eprintln!("please answer yes or no"),
        }
    }
    bail!("no valid answer to {question:?}")
}

fn one(
    flag: Option<YesNo>,
    file: Option<bool>,
    question: &str,
    flag_name: &str,
    origin: &str,
) -> Result<(bool, AnswerSource)> {
    if let Some(f) = flag {
        return Ok((f == YesNo::Yes, AnswerSource::Flag));
    }
    if let Some(v) = file {
        return Ok((v, AnswerSource::StatesFile));
    }
    if std::io::stdin().is_terminal() {
        return Ok((ask(question)?, AnswerSource::Terminal));
    }
    bail!(
        "the answer to {question:?} is neither in {origin} ({} = true|false) nor given as --{flag_name} yes|no, \
         and stdin is not a terminal to ask it",
        flag_name
    )
}

/// Resolves both answers: flags first, then the states file, then the terminal
/// (only when stdin is one); never more than the two questions.
pub fn resolve(
    args: &AnswerArgs,
    flipped: Option<bool>,
    slipped: Option<bool>,
    origin: &str,
) -> Result<Answers> {
    let (flipped, flipped_from) = one(
        args.flipped,
        flipped,
        "Did you flip the object?",
        "flipped",
        origin,
    )?;
    let (slipped, slipped_from) = one(
        args.slipped,
        slipped,
        "Did the object slip?",
        "slipped",
        origin,
    )?;
    Ok(Answers {
        flipped,
        flipped_from,
        slipped,
        slipped_from,
    })
}
