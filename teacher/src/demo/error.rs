//! What can be wrong with teaching data handed to the teacher.

/// An error reading a glove log, frame times or a teaching-data MCAP file. Every
/// variant names the file and, where there is one, the line and the field.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum DemoError {
    /// The file could not be opened or read.
    #[error("{path}: cannot read: {reason}")]
    Io {
        /// The file.
        path: String,
        /// The operating system's reason.
        reason: String,
    },
    /// The file has no header row, or no data rows.
    #[error("{path}: {what}")]
    Empty {
        /// The file.
        path: String,
        /// What is missing ("no header row", "no samples").
        what: String,
    },
    /// Required columns are absent (renamed or missing).
    #[error("{path}: line {line}: missing column(s) {missing}; the header has: {found}")]
    MissingColumns {
        /// The file.
        path: String,
        /// Line of the header.
        line: u64,
        /// The required columns not found, comma-separated.
        missing: String,
        /// The columns the header does have, comma-separated.
        found: String,
    },
    /// A field's value is malformed or out of range.
    #[error("{path}: line {line}, column {column}: {reason} (value {value:?})")]
    Field {
        /// The file.
        path: String,
        /// One-based line number.
        line: u64,
        /// Column name.
        column: String,
        /// The text found.
        value: String,
        /// Why it is refused.
        reason: String,
    },
    /// A row is structurally broken (wrong number of fields, bad UTF-8, ...).
    #[error("{path}: line {line}: {reason}")]
    Row {
        /// The file.
        path: String,
        /// One-based line number.
        line: u64,
        /// The CSV reader's description.
        reason: String,
    },
    /// Time went backwards (or stood still) within one hand's stream.
    #[error(
        "{path}: line {line}: {stream} t_ms {t_ms} is not after the previous {stream} t_ms {prev_t_ms} (line {prev_line}); time must be strictly increasing"
    )]
    NotIncreasing {
        /// The file.
        path: String,
        /// Line of the offending row.
        line: u64,
        /// "left", "right" or "frame".
        stream: String,
        /// The offending time.
        t_ms: f64,
        /// The time before it.
        prev_t_ms: f64,
        /// The line of the time before it.
        prev_line: u64,
    },
    /// A hand's samples come at a rate no glove has: most likely times in seconds
    /// (or microseconds) where the column says milliseconds.
    #[error(
        "{path}: the {hand} hand's samples are {median_ms:.3} ms apart (the median of {samples}), \
         {rate_hz:.0} samples a second; a glove samples every {min_ms}–{max_ms} ms. {hint}"
    )]
    ImplausibleRate {
        /// The file.
        path: String,
        /// Which hand.
        hand: String,
        /// The median time between its samples, as written, ms.
        median_ms: f64,
        /// What that rate is, Hz.
        rate_hz: f64,
        /// How many samples it has.
        samples: usize,
        /// The shortest plausible interval, ms.
        min_ms: f64,
        /// The longest plausible interval, ms.
        max_ms: f64,
        /// What was most likely meant.
        hint: String,
    },
    /// A teaching-data MCAP file is truncated, corrupt or not ours.
    #[error("{path}: {reason}")]
    Mcap {
        /// The file.
        path: String,
        /// What is wrong.
        reason: String,
    },
}
