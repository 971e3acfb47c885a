//! The teaching data of one demonstration: both gloves' raw streams, the video
//! frames, and their synchronisation.

use serde::{Deserialize, Serialize};

use super::frames::{SyncedFrame, VideoFrame};
use super::glove::GloveSample;
use crate::hand::Hand;

/// Everything recorded during one demonstration.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct TeachingData {
    /// The left glove's samples, strictly increasing in time.
    pub left: Vec<GloveSample>,
    /// The right glove's samples, strictly increasing in time.
    pub right: Vec<GloveSample>,
    /// The video frames (given, or assumed at 30 fps over the glove log's span).
    pub frames: Vec<VideoFrame>,
    /// True when `frames` were assumed rather than read from a frame-times file.
    pub frames_assumed: bool,
    /// Each frame paired with the latest sample of each hand at or before it.
    pub sync: Vec<SyncedFrame>,
    /// Path of the video file, when there is one.
    pub video: Option<String>,
}

impl TeachingData {
    /// The raw stream of one hand.
    pub fn hand(&self, hand: Hand) -> &[GloveSample] {
        match hand {
            Hand::Left => &self.left,
            Hand::Right => &self.right,
        }
    }

    /// First and last sample time over both hands, milliseconds (`None` when empty).
    pub fn span_ms(&self) -> Option<(f64, f64)> {
        let firsts = [self.left.first(), self.right.first()];
        let lasts = [self.left.last(), self.right.last()];
        let start = firsts.iter().flatten().map(|s| s.t_ms).reduce(f64::min)?;
        let end = lasts.iter().flatten().map(|s| s.t_ms).reduce(f64::max)?;
        Some((start, end))
    }
}
