//! The fleet protocol's one codec: a four-byte header (`MH` + message kind + protocol
//! version) and the project's binary codec. Each message type carries its kind
//! ([`Message`]), so a payload's header and its type cannot disagree. A golden-bytes
//! test fails when the wire format changes by accident.
//!
//! Each kind has its own bound ([`Message::MAX_BYTES`], from
//! [`crate::codec::limit`]): a payload longer than it is refused unread, and no
//! length it announces is allocated beyond it.

use bincode::{Decode, Encode};

use crate::codec::{DecodeError, to_bytes};

/// The protocol version this build speaks.
pub const PROTOCOL_VERSION: u8 = 4;

/// A message of the fleet protocol: its type names its kind.
pub trait Message: Encode + Decode<()> {
    /// The header's kind byte for this type.
    const KIND: Kind;
    /// The most this kind's body may hold, bytes, on the wire and decoded.
    const MAX_BYTES: usize;
    /// Decodes a body within [`Self::MAX_BYTES`] (each implementation calls
    /// [`crate::codec::from_bytes`] with its own limit: a const generic cannot name
    /// a trait's constant).
    fn decode_body(bytes: &[u8]) -> Result<Self, DecodeError>;
}

/// Which message a payload carries.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[repr(u8)]
pub enum Kind {
    /// [`super::Decision`].
    Decision = b'D',
    /// [`super::MasterBeat`].
    MasterBeat = b'B',
    /// [`super::Report`].
    Report = b'R',
    /// [`super::Heartbeat`].
    Heartbeat = b'H',
}

/// A payload that is not a message of this protocol.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[non_exhaustive]
pub enum WireError {
    /// Shorter than a header, or not starting with `MH`.
    #[error("not a manyhands message ({len} bytes)")]
    NotOurs {
        /// Length of the payload.
        len: usize,
    },
    /// Another message kind than expected.
    #[error("expected a {expected:?} message, got kind byte {found:#04x}")]
    WrongKind {
        /// Expected kind.
        expected: Kind,
        /// Byte found.
        found: u8,
    },
    /// Another protocol version.
    #[error("protocol version {found}, this build speaks {PROTOCOL_VERSION}")]
    Version {
        /// Version found.
        found: u8,
    },
    /// Longer than its kind may be: refused before decoding.
    #[error("{len} bytes, over the limit of {max} for a {kind:?} message")]
    Oversized {
        /// The message's kind.
        kind: Kind,
        /// The body's length, bytes.
        len: usize,
        /// The kind's limit, bytes.
        max: usize,
    },
    /// The body announces a length beyond its kind's limit: refused before that
    /// much was allocated.
    #[error("a {kind:?} message whose body {why}")]
    Announces {
        /// The message's kind.
        kind: Kind,
        /// What it announced.
        why: String,
    },
    /// The body does not decode.
    #[error("malformed body: {0}")]
    Body(String),
}

/// Encodes a message.
pub fn encode<T: Message>(msg: &T) -> Vec<u8> {
    let body = to_bytes(msg);
    let mut out = Vec::with_capacity(4 + body.len());
    out.extend_from_slice(&[b'M', b'H', T::KIND as u8, PROTOCOL_VERSION]);
    out.extend_from_slice(&body);
    out
}

/// Decodes a message of type `T`.
pub fn decode<T: Message>(bytes: &[u8]) -> Result<T, WireError> {
    let kind = T::KIND;
    if bytes.len() < 4 || bytes[0] != b'M' || bytes[1] != b'H' {
        return Err(WireError::NotOurs { len: bytes.len() });
    }
    if bytes[2] != kind as u8 {
        return Err(WireError::WrongKind {
            expected: kind,
            found: bytes[2],
        });
    }
    if bytes[3] != PROTOCOL_VERSION {
        return Err(WireError::Version { found: bytes[3] });
    }
    let body = &bytes[4..];
    if body.len() > T::MAX_BYTES {
        return Err(WireError::Oversized {
            kind,
            len: body.len(),
            max: T::MAX_BYTES,
        });
    }
    T::decode_body(body).map_err(|e| match e {
        DecodeError::OverLimit(why) => WireError::Announces { kind, why },
        e => WireError::Body(e.to_string()),
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::program::ProgramHash;
    use crate::protocol::{Authorization, Decision, DecisionKind};

    #[test]
    fn decision_golden_bytes() {
        let d = Decision {
            program: ProgramHash([7; 32]),
            epoch: 1,
            seq: 42,
            in_reply_to: Some(("lift-1".into(), 3)),
            kind: DecisionKind::Authorize(vec![Authorization {
                robot: "lift-1".into(),
                slot: 0,
                state: 2,
                delay_ms: 0,
            }]),
            seal: [9; 16],
        };
        let bytes = encode(&d);
        let hex: String = bytes.iter().map(|b| format!("{b:02x}")).collect();
        assert_eq!(
            hex,
            "4d4844040707070707070707070707070707070707070707070707070707070707070707012a01066c6966742d3103020106\
             6c6966742d3100020009090909090909090909090909090909",
            "the wire format changed: bump PROTOCOL_VERSION and update this golden"
        );
        let back: Decision = decode(&bytes).expect("round trip");
        assert_eq!(back, d);
    }

    /// A red-team find: a 45-byte report on an agent's own key, whose robot name
    /// announces 2^40 bytes, aborted the master ("memory allocation of
    /// 1099511627776 bytes failed"). Each kind now refuses it before allocating.
    #[test]
    fn a_45_byte_message_announcing_a_terabyte_is_refused_unallocated() {
        fn bomb(kind: Kind) -> Vec<u8> {
            let mut b = vec![b'M', b'H', kind as u8, PROTOCOL_VERSION];
            b.extend_from_slice(&[7; 32]);
            if kind == Kind::Decision {
                // epoch 1, seq 1, then `in_reply_to: Some((robot, …))`.
                b.extend_from_slice(&[1, 1, 1]);
            }
            b.push(253);
            b.extend_from_slice(&(1u64 << 40).to_le_bytes());
            b
        }
        let r = bomb(Kind::Report);
        assert_eq!(r.len(), 45);
        for e in [
            decode::<crate::protocol::Report>(&r).expect_err("refused"),
            decode::<crate::protocol::Heartbeat>(&bomb(Kind::Heartbeat)).expect_err("refused"),
            decode::<Decision>(&bomb(Kind::Decision)).expect_err("refused"),
        ] {
            assert!(matches!(e, WireError::Announces { .. }), "{e}");
        }
        let mut long = vec![b'M', b'H', Kind::Report as u8, PROTOCOL_VERSION];
        long.resize(4 + crate::codec::limit::REPORT + 1, 0);
        assert!(matches!(
            decode::<crate::protocol::Report>(&long),
            Err(WireError::Oversized { .. })
        ));
    }

    /// A fuzzing find: a report whose baseline holds NaN decoded, and a NaN
    /// baseline satisfies no stop event it is compared in. Refused now.
    #[test]
    fn a_baseline_that_is_not_a_number_is_refused() {
        use crate::protocol::{Report, ReportKind, StepBaseline};
        let report = |b: StepBaseline| Report {
            program: ProgramHash([1; 32]),
            robot: "lift-1".into(),
            incarnation: 1,
            seq: 1,
            tick: 0,
            time_ns: 0,
            kind: ReportKind::StateStarted {
                slot: 0,
                state: 0,
                baseline: b,
            },
        };
        let fine = report(StepBaseline::default());
        assert_eq!(decode::<Report>(&encode(&fine)).expect("fine"), fine);
        for bad in [
            StepBaseline {
                travelled_m: f64::NAN,
                ..Default::default()
            },
            StepBaseline {
                lift_m: f32::INFINITY,
                ..Default::default()
            },
        ] {
            let e = decode::<Report>(&encode(&report(bad))).expect_err("refused");
            assert!(e.to_string().contains("not a finite number"), "{e}");
        }
    }

    #[test]
    fn garbage_wrong_kind_and_version_are_refused() {
        assert!(matches!(
            decode::<Decision>(b"hello"),
            Err(WireError::NotOurs { .. })
        ));
        let mut b = encode(&Decision {
            program: ProgramHash([0; 32]),
            epoch: 0,
            seq: 0,
            in_reply_to: None,
            kind: DecisionKind::Ack,
            seal: [0; 16],
        });
        assert!(matches!(
            decode::<crate::protocol::Report>(&b),
            Err(WireError::WrongKind { .. })
        ));
        b[3] = 9;
        assert!(matches!(
            decode::<Decision>(&b),
            Err(WireError::Version { found: 9 })
        ));
        b[3] = PROTOCOL_VERSION;
        b.truncate(10);
        assert!(matches!(decode::<Decision>(&b), Err(WireError::Body(_))));
    }
}
