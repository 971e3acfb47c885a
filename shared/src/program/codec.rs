//! The `.fleet` file: a versioned header, the program's content hash, the task's
//! label, and the program in the project's one binary codec. The master and the
//! agents refuse a program whose hash does not match, and a file that is truncated
//! or from another format version.
//!
//! The hash names what the robots do: the robots, their state machines, the
//! synchronisation, the net, the catalog, the allocator's explanation and the
//! digest of the demonstration taught. The task's label (`task.name`: the
//! demonstration's directory or `--name`) is metadata, kept beside the hashed bytes,
//! so the same demonstration compiled under two names gives one hash. A damaged
//! label is caught by its own CRC-32.
//!
//! Layout (little-endian; docs/formats.md, "Fleet program"):
//!
//! | bytes | field |
//! |---|---|
//! | 8 | magic `MHFLEET\n` |
//! | 2 | format version ([`FORMAT_VERSION`]) |
//! | 2 | label length `m`, bytes |
//! | 4 | payload length `n` |
//! | 32 | BLAKE3 of the payload: the program's content hash |
//! | 4 | CRC-32 of the label |
//! | m | the label, UTF-8 |
//! | n | payload: bincode of [`FleetProgram`] with an empty `task.name` |

use std::fmt;

use serde::{Deserialize, Serialize};

use super::FleetProgram;
use crate::codec::{from_bytes, limit, to_bytes};

/// First bytes of every `.fleet` file.
pub const MAGIC: &[u8; 8] = b"MHFLEET\n";
/// The format version this build writes and reads (2: the label outside the hash).
pub const FORMAT_VERSION: u16 = 2;
const HEADER_LEN: usize = 8 + 2 + 2 + 4 + 32 + 4;
/// The longest label a file holds, bytes; a longer one is cut at a character boundary.
pub const MAX_LABEL_BYTES: usize = u16::MAX as usize;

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
    /// The label is not what was written.
    #[error("fleet program label is damaged: {0}")]
    Label(String),
    /// The payload does not decode.
    #[error("fleet program payload does not decode: {0}")]
    Payload(String),
    /// The payload decodes but the program fails verification.
    #[error("fleet program fails verification: {0}")]
    Invalid(String),
}

/// The label as written: at most [`MAX_LABEL_BYTES`], cut at a character boundary.
fn label_of(p: &FleetProgram) -> &str {
    let name = p.task.name.as_str();
    let mut end = name.len().min(MAX_LABEL_BYTES);
    while !name.is_char_boundary(end) {
        end -= 1;
    }
    &name[..end]
}

/// The hashed bytes of a program: everything but its label.
fn payload_of(p: &FleetProgram) -> Vec<u8> {
    let mut unlabelled = p.clone();
    unlabelled.task.name.clear();
    to_bytes(&unlabelled)
}

/// The content hash of a program, as [`encode_program`] writes it.
pub fn program_hash(p: &FleetProgram) -> ProgramHash {
    ProgramHash(*blake3::hash(&payload_of(p)).as_bytes())
}

/// Encodes a program; identical programs give identical bytes, and programs that
/// differ only in their label the same hash.
pub fn encode_program(p: &FleetProgram) -> (Vec<u8>, ProgramHash) {
    let payload = payload_of(p);
    let label = label_of(p).as_bytes();
    let hash = ProgramHash(*blake3::hash(&payload).as_bytes());
    let mut out = Vec::with_capacity(HEADER_LEN + label.len() + payload.len());
    out.extend_from_slice(MAGIC);
    out.extend_from_slice(&FORMAT_VERSION.to_le_bytes());
    out.extend_from_slice(&(label.len() as u16).to_le_bytes());
    out.extend_from_slice(&(payload.len() as u32).to_le_bytes());
    out.extend_from_slice(&hash.0);
    out.extend_from_slice(&crc32fast::hash(label).to_le_bytes());
    out.extend_from_slice(label);
    out.extend_from_slice(&payload);
    (out, hash)
}

/// Decodes and verifies a `.fleet` file.
pub fn decode_program(bytes: &[u8]) -> Result<(FleetProgram, ProgramHash), CodecError> {
    let (program, hash) = decode_unverified(bytes)?;
    super::verify(&program).map_err(CodecError::Invalid)?;
    Ok((program, hash))
}

/// Decodes a `.fleet` file, checking its layout, hash and label only.
fn decode_unverified(bytes: &[u8]) -> Result<(FleetProgram, ProgramHash), CodecError> {
    if bytes.len() < MAGIC.len() || &bytes[..MAGIC.len()] != MAGIC {
        return Err(CodecError::BadMagic);
    }
    if bytes.len() < 10 {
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
    if bytes.len() < HEADER_LEN {
        return Err(CodecError::Truncated {
            have: bytes.len(),
            want: HEADER_LEN,
        });
    }
    let label_len = u16::from_le_bytes([bytes[10], bytes[11]]) as usize;
    let len = u32::from_le_bytes([bytes[12], bytes[13], bytes[14], bytes[15]]) as usize;
    let want = HEADER_LEN + label_len + len;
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
    let crc = u32::from_le_bytes([bytes[48], bytes[49], bytes[50], bytes[51]]);
    let label = &bytes[HEADER_LEN..HEADER_LEN + label_len];
    let payload = &bytes[HEADER_LEN + label_len..];
    let actual = ProgramHash(*blake3::hash(payload).as_bytes());
    if actual.0 != header_hash {
        return Err(CodecError::HashMismatch {
            header: ProgramHash(header_hash).to_hex(),
            actual: actual.to_hex(),
        });
    }
    if crc32fast::hash(label) != crc {
        return Err(CodecError::Label(format!(
            "its CRC-32 is {:08x}, the header says {crc:08x}",
            crc32fast::hash(label)
        )));
    }
    let label =
        std::str::from_utf8(label).map_err(|e| CodecError::Label(format!("not UTF-8: {e}")))?;
    let mut program: FleetProgram = from_bytes::<_, { limit::PROGRAM }>(payload)
        .map_err(|e| CodecError::Payload(e.to_string()))?;
    if !program.task.name.is_empty() {
        return Err(CodecError::Payload(
            "the payload carries a task label, which belongs outside the hashed bytes".into(),
        ));
    }
    program.task.name = label.to_string();
    Ok((program, actual))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::catalog::Catalog;
    use crate::program::{CoordinationNet, TaskSummary};
    use crate::task::{BimanualClass, ManipulationStyle};

    fn program(name: &str) -> FleetProgram {
        FleetProgram {
            task: TaskSummary {
                name: name.into(),
                hands: 1,
                style: ManipulationStyle::LiftPull,
                bimanual: BimanualClass::None,
                source_digest: "00".into(),
                time_scale: 1.0,
            },
            robots: vec![],
            machines: vec![],
            syncs: vec![],
            net: CoordinationNet::default(),
            catalog: Catalog::paper_default(),
            explanation: vec![],
        }
    }

    #[test]
    fn the_label_is_kept_but_not_hashed() {
        let (a, ha) = encode_program(&program("task4"));
        let (b, hb) = encode_program(&program("my chair demo"));
        assert_eq!(ha, hb, "a label alone changed the hash");
        assert_eq!(ha, program_hash(&program("other")));
        assert_ne!(a, b);
        let mut other = program("task4");
        other.task.source_digest = "01".into();
        assert_ne!(
            encode_program(&other).1,
            ha,
            "the content must change the hash"
        );
        for (bytes, name) in [(a, "task4"), (b, "my chair demo")] {
            let (p, h) = decode_unverified(&bytes).expect("decodes");
            assert_eq!(h, ha);
            assert_eq!(p, program(name));
        }
    }

    #[test]
    fn a_damaged_label_is_caught() {
        let (mut bytes, _) = encode_program(&program("task4"));
        bytes[HEADER_LEN] ^= 0x20;
        assert!(
            matches!(decode_unverified(&bytes), Err(CodecError::Label(_))),
            "{:?}",
            decode_unverified(&bytes).err()
        );
    }

    #[test]
    fn a_long_label_is_cut_at_a_character_boundary() {
        let long = "é".repeat(MAX_LABEL_BYTES);
        assert!(label_of(&program(&long)).len() <= MAX_LABEL_BYTES);
        assert!(label_of(&program(&long)).chars().all(|c| c == 'é'));
    }
}
