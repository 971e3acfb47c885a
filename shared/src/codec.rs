//! The one binary codec of manyhands: bincode 2 (standard configuration), with
//! bincode's own derives (serde's internally tagged enums, which the JSON and TOML
//! forms use, cannot go through a non-self-describing format).
//!
//! Everything that crosses a process boundary in binary — fleet programs, protocol
//! messages, journal records — goes through [`to_bytes`] and [`from_bytes`], each
//! behind its own versioned header, so the wire format can move without touching
//! callers. (bincode 3.0.0 is a tombstone; the crate is pinned at `=2.0.1`.)

use bincode::{Decode, Encode};

/// A payload did not decode.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("{0}")]
pub struct DecodeError(pub String);

fn config() -> bincode::config::Configuration {
    bincode::config::standard()
}

/// Encodes a value.
pub fn to_bytes<T: Encode>(value: &T) -> Vec<u8> {
    bincode::encode_to_vec(value, config()).expect("encoding into a Vec cannot fail for our types")
}

/// Decodes a value, refusing trailing bytes.
pub fn from_bytes<T: Decode<()>>(bytes: &[u8]) -> Result<T, DecodeError> {
    let (v, used) =
        bincode::decode_from_slice(bytes, config()).map_err(|e| DecodeError(e.to_string()))?;
    if used != bytes.len() {
        return Err(DecodeError(format!(
            "{} trailing bytes after the payload",
            bytes.len() - used
        )));
    }
    Ok(v)
}
