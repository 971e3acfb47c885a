//! The one binary codec of manyhands: bincode 2 (standard configuration), with
//! bincode's own derives (serde's internally tagged enums, which the JSON and TOML
//! forms use, cannot go through a non-self-describing format).
//!
//! Everything that crosses a process boundary in binary — fleet programs, protocol
//! messages, journal records — goes through [`to_bytes`] and [`from_bytes`], each
//! behind its own versioned header, so the wire format can move without touching
//! callers. (bincode 3.0.0 is a tombstone; the crate is pinned at `=2.0.1`.)
//!
//! **Every decode is bounded.** bincode reads a container's length from the input
//! and, without a limit, allocates that much before it reads a byte of it: a 45-byte
//! message announcing a string of 2^40 bytes aborts the process. [`from_bytes`]
//! takes the most memory the decoded value may claim (`LIMIT`, bytes, one constant
//! per kind of payload: [`limit`]), refuses input longer than that before decoding,
//! and gives bincode the same limit, which it checks against every announced length
//! before allocating.

use bincode::{Decode, Encode};

/// The most a decoded value of each kind may hold, bytes (bincode counts the decoded
/// size: every primitive, every string's and container's announced length).
pub mod limit {
    /// An agent's report: a few names and a reason.
    pub const REPORT: usize = 64 << 10;
    /// A master's beat: its numbering and the journal's heads.
    pub const MASTER_BEAT: usize = 64 << 10;
    /// One decision: an authorization of up to a few thousand robots' states.
    pub const DECISION: usize = 1 << 20;
    /// An agent's heartbeat: its witness carries up to
    /// [`crate::protocol::WITNESS_KEPT`] decisions.
    pub const HEARTBEAT: usize = 4 << 20;
    /// One journal record: a report or a decision with its context.
    pub const JOURNAL_RECORD: usize = 4 << 20;
    /// A fleet program: the machines, net and catalog of many robots.
    pub const PROGRAM: usize = 64 << 20;
}

/// A payload did not decode.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[non_exhaustive]
pub enum DecodeError {
    /// Longer than the limit, or announcing a length beyond it: nothing of it was
    /// allocated.
    #[error("{0}")]
    OverLimit(String),
    /// Malformed: truncated, invalid, trailing bytes.
    #[error("{0}")]
    Malformed(String),
}

fn config() -> bincode::config::Configuration {
    bincode::config::standard()
}

/// Encodes a value.
pub fn to_bytes<T: Encode>(value: &T) -> Vec<u8> {
    bincode::encode_to_vec(value, config()).expect("encoding into a Vec cannot fail for our types")
}

/// Decodes a value that may hold at most `LIMIT` bytes once decoded, refusing
/// longer input, any announced length beyond the limit, and trailing bytes.
pub fn from_bytes<T: Decode<()>, const LIMIT: usize>(bytes: &[u8]) -> Result<T, DecodeError> {
    if bytes.len() > LIMIT {
        return Err(DecodeError::OverLimit(format!(
            "{} bytes, over the limit of {LIMIT} for this payload",
            bytes.len()
        )));
    }
    let (v, used) =
        bincode::decode_from_slice(bytes, config().with_limit::<LIMIT>()).map_err(|e| match e {
            bincode::error::DecodeError::LimitExceeded => DecodeError::OverLimit(format!(
                "it announces more than the limit of {LIMIT} bytes for this payload"
            )),
            e => DecodeError::Malformed(e.to_string()),
        })?;
    if used != bytes.len() {
        return Err(DecodeError::Malformed(format!(
            "{} trailing bytes after the payload",
            bytes.len() - used
        )));
    }
    Ok(v)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A varint (bincode's standard encoding) of `n` needing eight bytes.
    fn varint_u64(n: u64) -> Vec<u8> {
        let mut v = vec![253];
        v.extend_from_slice(&n.to_le_bytes());
        v
    }

    #[test]
    fn an_announced_length_beyond_the_limit_is_refused_before_allocating() {
        // A string announcing 2^40 bytes: without the limit this aborts the test
        // process ("memory allocation of 1099511627776 bytes failed").
        let bytes = varint_u64(1 << 40);
        let e = from_bytes::<String, { limit::REPORT }>(&bytes).expect_err("refused");
        assert!(matches!(e, DecodeError::OverLimit(_)), "{e}");
        assert!(
            e.to_string().contains("announces more than the limit"),
            "{e}"
        );
        let e = from_bytes::<Vec<u64>, { limit::REPORT }>(&bytes).expect_err("refused");
        assert!(matches!(e, DecodeError::OverLimit(_)), "{e}");
    }

    #[test]
    fn input_longer_than_the_limit_is_refused_unread() {
        let bytes = vec![0u8; 17];
        let e = from_bytes::<u8, 16>(&bytes).expect_err("refused");
        assert!(
            e.to_string().contains("17 bytes, over the limit of 16"),
            "{e}"
        );
    }

    #[test]
    fn values_within_the_limit_round_trip() {
        let v: Vec<String> = (0..100).map(|i| format!("robot-{i}")).collect();
        let back: Vec<String> = from_bytes::<_, { limit::REPORT }>(&to_bytes(&v)).expect("fits");
        assert_eq!(back, v);
    }
}
