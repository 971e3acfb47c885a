//! The `.fleet` file: a versioned header, a content hash, and the program in the
//! project's one binary codec. The master and the agents refuse a program whose hash
//! does not match, and a file that is truncated or from another format version.
//!
//! Layout (little-endian):
//!
//! | bytes | field |
//! |---|---|
//! | 8 | magic `MHFLEET\n` |
//! | 2 | format version ([`FORMAT_VERSION`]) |
//! | 2 | reserved, zero |
//! | 4 | payload length |
//! | 32 | BLAKE3 of the payload: the program's content hash |
//! | n | payload: bincode of [`FleetProgram`] |

use std::fmt;

use serde::{Deserialize, Serialize};

use super::FleetProgram;
use crate::codec::{from_bytes, to_bytes};

/// First bytes of every `.fleet` file.
pub const MAGIC: &[u8; 8] = b"MHFLEET\n";
/// The format version this build writes and reads.
pub const FORMAT_VERSION: u16 = 1;
const HEADER_LEN: usize = 8 + 2 + 2 + 4 + 32;

/// A program's content hash (BLAKE3 of its encoded payload).
#[derive(Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, bincode::Encode, bincode::Decode)]
pub struct ProgramHash(pub [u8; 32]);

/// In JSON and TOML a hash is its hex string.
impl Serialize for ProgramHash {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        s.serialize_str(&self.to_hex())
    }
}

impl<'de> Deserialize<'de> for ProgramHash {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> Result<ProgramHash, D::Error> {
        let text = String::deserialize(d)?;
        ProgramHash::from_hex(&text)
            .ok_or_else(|| serde::de::Error::custom(format!("{text:?} is not a 64-digit hex hash")))
    }
}

impl ProgramHash {
    /// Lowercase hex.
    pub fn to_hex(&self) -> String {
        self.0.iter().map(|b| format!("{b:02x}")).collect()
    }
    /// The first 12 hex digits, for messages.
    pub fn short(&self) -> String {
        self.to_hex()[..12].to_string()
    }
    /// Parses 64 hex digits.
    pub fn from_hex(s: &str) -> Option<ProgramHash> {
        if s.len() != 64 {
            return None;
        }
        let mut out = [0u8; 32];
        for (i, b) in out.iter_mut().enumerate() {
            *b = u8::from_str_radix(s.get(2 * i..2 * i + 2)?, 16).ok()?;
        }
        Some(ProgramHash(out))
    }
}

impl fmt::Debug for ProgramHash {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "ProgramHash({})", self.short())
    }
}

impl fmt::Display for ProgramHash {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&self.to_hex())
    }
}

/// Why a `.fleet` file is refused.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[non_exhaustive]
pub enum CodecError {
    /// Not a fleet program at all.
    #[error("not a manyhands fleet program (bad magic bytes)")]
    BadMagic,
    /// Written by another format version.
    #[error("fleet program format version {found}, this build reads version {expected}")]
    Version {
        /// The file's version.
        found: u16,
        /// The version this build reads.
        expected: u16,
    },
    /// Shorter than its header says.
    #[error("truncated fleet program: {have} bytes, the header announces {want}")]
    Truncated {
        /// Bytes present.
        have: usize,
        /// Bytes announced.
        want: usize,
    },
    /// The payload does not hash to the header's hash.
    #[error("fleet program hash mismatch: header says {header}, payload hashes to {actual}")]
    HashMismatch {
        /// Hash in the header.
        header: String,
        /// Hash of the payload.
        actual: String,
    },
    /// The payload does not decode.
    #[error("fleet program payload does not decode: {0}")]
    Payload(String),
    /// The payload decodes but the program fails verification.
    #[error("fleet program fails verification: {0}")]
    Invalid(String),
}

/// Encodes a program; identical programs give identical bytes.
pub fn encode_program(p: &FleetProgram) -> (Vec<u8>, ProgramHash) {
    let payload = to_bytes(p);
    let hash = ProgramHash(*blake3::hash(&payload).as_bytes());
    let mut out = Vec::with_capacity(HEADER_LEN + payload.len());
    out.extend_from_slice(MAGIC);
    out.extend_from_slice(&FORMAT_VERSION.to_le_bytes());
    out.extend_from_slice(&0u16.to_le_bytes());
    out.extend_from_slice(&(payload.len() as u32).to_le_bytes());
    out.extend_from_slice(&hash.0);
    out.extend_from_slice(&payload);
    (out, hash)
}

/// Decodes and verifies a `.fleet` file.
pub fn decode_program(bytes: &[u8]) -> Result<(FleetProgram, ProgramHash), CodecError> {
    if bytes.len() < MAGIC.len() || &bytes[..MAGIC.len()] != MAGIC {
        return Err(CodecError::BadMagic);
    }
    if bytes.len() < HEADER_LEN {
        return Err(CodecError::Truncated {
            have: bytes.len(),
            want: HEADER_LEN,
        });
    }
    let version = u16::from_le_bytes([bytes[8], bytes[9]]);
    if version != FORMAT_VERSION {
        return Err(CodecError::Version {
            found: version,
            expected: FORMAT_VERSION,
        });
    }
    let len = u32::from_le_bytes([bytes[12], bytes[13], bytes[14], bytes[15]]) as usize;
    let want = HEADER_LEN + len;
    if bytes.len() < want {
        return Err(CodecError::Truncated {
            have: bytes.len(),
            want,
        });
    }
    if bytes.len() > want {
        return Err(CodecError::Payload(format!(
            "{} bytes after the payload",
            bytes.len() - want
        )));
    }
    let mut header_hash = [0u8; 32];
    header_hash.copy_from_slice(&bytes[16..48]);
    let payload = &bytes[HEADER_LEN..];
    let actual = ProgramHash(*blake3::hash(payload).as_bytes());
    if actual.0 != header_hash {
        return Err(CodecError::HashMismatch {
            header: ProgramHash(header_hash).to_hex(),
            actual: actual.to_hex(),
        });
    }
    let program = from_bytes(payload).map_err(|e| CodecError::Payload(e.0))?;
    super::verify(&program).map_err(CodecError::Invalid)?;
    Ok((program, actual))
}
