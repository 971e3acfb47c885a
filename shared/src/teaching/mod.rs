//! The teaching-data model: glove samples, video frames, states and answers.

pub mod demo;
pub mod frames;
pub mod glove;
pub mod states;

pub use demo::TeachingData;
pub use frames::{SyncedFrame, VideoFrame};
pub use glove::{FORCE_SENSORS, GloveSample};
pub use states::{IDLE, KEEP_STATE, StateSpan, StatesFile};
