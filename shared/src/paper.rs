//! The paper's four evaluation tasks (§4.1.2, Fig. 12), by name.

use std::fmt;
use std::str::FromStr;

use serde::{Deserialize, Serialize};

/// One of the four tasks the paper taught and ran.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum PaperTask {
    /// Flip the briefcase lying on the floor.
    Task1,
    /// Flip the weighing scale lying on the floor; it slips.
    Task2,
    /// Lift the weighing scale lying on a table (heavier than one robot can hold).
    Task3,
    /// Open the folding chair lying folded on the floor (two hands).
    Task4,
}

impl PaperTask {
    /// All four, in order.
    pub const ALL: [PaperTask; 4] = [
        PaperTask::Task1,
        PaperTask::Task2,
        PaperTask::Task3,
        PaperTask::Task4,
    ];

    /// `task1` … `task4`.
    pub fn as_str(self) -> &'static str {
        match self {
            PaperTask::Task1 => "task1",
            PaperTask::Task2 => "task2",
            PaperTask::Task3 => "task3",
            PaperTask::Task4 => "task4",
        }
    }

    /// What the task is, in the paper's words.
    pub fn description(self) -> &'static str {
        match self {
            PaperTask::Task1 => "flip the briefcase lying on the floor",
            PaperTask::Task2 => "flip the scale lying on the floor (it slips)",
            PaperTask::Task3 => "lift the scale lying on a table",
            PaperTask::Task4 => "open the folding chair lying on the floor",
        }
    }
}

impl fmt::Display for PaperTask {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.as_str())
    }
}

/// The name was not `task1` … `task4`.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("unknown paper task {0:?} (expected task1, task2, task3 or task4)")]
pub struct UnknownTask(pub String);

impl FromStr for PaperTask {
    type Err = UnknownTask;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        PaperTask::ALL
            .into_iter()
            .find(|t| t.as_str() == s.trim())
            .ok_or_else(|| UnknownTask(s.to_string()))
    }
}
