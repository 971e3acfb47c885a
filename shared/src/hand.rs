//! The two hands of a demonstration.

use std::fmt;
use std::str::FromStr;

use serde::{Deserialize, Serialize};

/// Which glove a sample, state or robot role belongs to.
#[derive(
    Debug,
    Clone,
    Copy,
    PartialEq,
    Eq,
    PartialOrd,
    Ord,
    Hash,
    Serialize,
    Deserialize,
    bincode::Encode,
    bincode::Decode,
)]
#[serde(rename_all = "lowercase")]
pub enum Hand {
    /// The demonstrator's left hand.
    Left,
    /// The demonstrator's right hand.
    Right,
}

impl Hand {
    /// Both hands, right first (the order the paper's tables use).
    pub const BOTH: [Hand; 2] = [Hand::Right, Hand::Left];

    /// The lowercase name used in every file format.
    pub fn as_str(self) -> &'static str {
        match self {
            Hand::Left => "left",
            Hand::Right => "right",
        }
    }

    /// The other hand.
    pub fn other(self) -> Hand {
        match self {
            Hand::Left => Hand::Right,
            Hand::Right => Hand::Left,
        }
    }

    /// Index into `[left, right]` arrays.
    pub fn index(self) -> usize {
        match self {
            Hand::Left => 0,
            Hand::Right => 1,
        }
    }
}

impl fmt::Display for Hand {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.as_str())
    }
}

/// The text was neither `left` nor `right`.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("unknown hand {0:?} (expected \"left\" or \"right\")")]
pub struct UnknownHand(pub String);

impl FromStr for Hand {
    type Err = UnknownHand;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        match s.trim() {
            "left" => Ok(Hand::Left),
            "right" => Ok(Hand::Right),
            other => Err(UnknownHand(other.to_string())),
        }
    }
}
