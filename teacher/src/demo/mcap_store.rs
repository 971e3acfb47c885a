//! Teaching data in MCAP: one channel per hand's glove stream, one for the frame
//! synchronisation, JSON messages with JSON schemas, the states and answers as an
//! attachment and the recording's facts as a metadata record. Any MCAP reader can
//! open the file; the teacher reads its own files back with [`read_teaching_mcap`].
//! The layout is docs/formats.md §9.

use std::borrow::Cow;
use std::collections::BTreeMap;
use std::io::{Cursor, Seek, Write};

use manyhands_shared::Hand;
use manyhands_shared::teaching::{GloveSample, StatesFile, SyncedFrame, TeachingData, VideoFrame};

use super::error::DemoError;
use super::glove_csv::QUAT_NORM_TOLERANCE;

/// Topic of the left glove's raw stream.
pub const TOPIC_LEFT: &str = "/glove/left";
/// Topic of the right glove's raw stream.
pub const TOPIC_RIGHT: &str = "/glove/right";
/// Topic of the frame synchronisation.
pub const TOPIC_FRAMES: &str = "/video/frames";
/// Name of the metadata record describing the recording.
pub const METADATA_NAME: &str = "manyhands.teaching";
/// Name of the attachment holding the states and answers.
pub const STATES_ATTACHMENT: &str = "states.toml";
/// Version of this layout, written into the metadata record.
pub const LAYOUT_VERSION: &str = "1";

const GLOVE_SCHEMA: &str = r##"{
  "$schema": "https://json-schema.org/draft/2020-12/schema",
  "title": "manyhands.GloveSample",
  "description": "One sample of one data glove (docs/formats.md §1).",
  "type": "object",
  "properties": {
    "t_ms": {"type": "number", "description": "time since the start of the demonstration, ms"},
    "hand": {"type": "string", "enum": ["left", "right"]},
    "forces_n": {"type": "array", "items": {"type": "number", "minimum": 0}, "minItems": 7, "maxItems": 7,
                 "description": "the seven force sensors, N"},
    "orientation": {"type": "object", "description": "glove IMU frame in the world frame, unit quaternion",
                    "properties": {"w": {"type": "number"}, "x": {"type": "number"}, "y": {"type": "number"}, "z": {"type": "number"}},
                    "required": ["w", "x", "y", "z"]},
    "accel_glove_mps2": {"$ref": "#/$defs/vec3", "description": "acceleration in the glove frame, gravity removed, m/s^2"},
    "accel_world_mps2": {"$ref": "#/$defs/vec3", "description": "acceleration in the world frame, gravity removed, m/s^2"}
  },
  "required": ["t_ms", "hand", "forces_n", "orientation", "accel_glove_mps2", "accel_world_mps2"],
  "$defs": {"vec3": {"type": "object", "properties": {"x": {"type": "number"}, "y": {"type": "number"}, "z": {"type": "number"}},
                     "required": ["x", "y", "z"]}}
}"##;

const FRAME_SCHEMA: &str = r#"{
  "$schema": "https://json-schema.org/draft/2020-12/schema",
  "title": "manyhands.SyncedFrame",
  "description": "A video frame paired with the latest sample of each hand at or before it (indices into /glove/left and /glove/right, in message order).",
  "type": "object",
  "properties": {
    "frame": {"type": "integer", "minimum": 0},
    "t_ms": {"type": "number"},
    "left": {"type": ["integer", "null"], "minimum": 0},
    "right": {"type": ["integer", "null"], "minimum": 0}
  },
  "required": ["frame", "t_ms", "left", "right"]
}"#;

fn ns(t_ms: f64) -> u64 {
    (t_ms.max(0.0) * 1.0e6).round() as u64
}

/// Encodes teaching data (and, when known, its states and answers) as MCAP bytes.
pub fn write_teaching_mcap(
    data: &TeachingData,
    states: Option<&StatesFile>,
) -> Result<Vec<u8>, mcap::McapError> {
    Ok(write_teaching_mcap_to(Cursor::new(Vec::new()), data, states)?.into_inner())
}

/// Writes teaching data (and, when known, its states and answers) as MCAP into `out`,
/// message by message (nothing but the current chunk is held in memory); returns
/// `out` once the file is complete.
pub fn write_teaching_mcap_to<W: Write + Seek>(
    out: W,
    data: &TeachingData,
    states: Option<&StatesFile>,
) -> Result<W, mcap::McapError> {
    let mut w = mcap::WriteOptions::new()
        .profile("manyhands-teaching")
        .library(concat!("manyhands-teacher ", env!("CARGO_PKG_VERSION")))
        .compression(None)
        .create(out)?;
    let glove_schema = w.add_schema(
        "manyhands.GloveSample",
        "jsonschema",
        GLOVE_SCHEMA.as_bytes(),
    )?;
    let frame_schema = w.add_schema(
        "manyhands.SyncedFrame",
        "jsonschema",
        FRAME_SCHEMA.as_bytes(),
    )?;
    let no_meta = BTreeMap::new();
    let ch_left = w.add_channel(glove_schema, TOPIC_LEFT, "json", &no_meta)?;
    let ch_right = w.add_channel(glove_schema, TOPIC_RIGHT, "json", &no_meta)?;
    let ch_frames = w.add_channel(frame_schema, TOPIC_FRAMES, "json", &no_meta)?;

    // One buffer for every message's JSON: no allocation per sample.
    let mut bytes = Vec::with_capacity(512);
    for (channel_id, stream) in [(ch_left, &data.left), (ch_right, &data.right)] {
        for (i, s) in stream.iter().enumerate() {
            bytes.clear();
            serde_json::to_writer(&mut bytes, s).expect("a glove sample always serialises");
            let header = mcap::records::MessageHeader {
                channel_id,
                sequence: i as u32,
                log_time: ns(s.t_ms),
                publish_time: ns(s.t_ms),
            };
            w.write_to_known_channel(&header, &bytes)?;
        }
    }
    for (i, f) in data.sync.iter().enumerate() {
        bytes.clear();
        serde_json::to_writer(&mut bytes, f).expect("a synced frame always serialises");
        let header = mcap::records::MessageHeader {
            channel_id: ch_frames,
            sequence: i as u32,
            log_time: ns(f.t_ms),
            publish_time: ns(f.t_ms),
        };
        w.write_to_known_channel(&header, &bytes)?;
    }
    let mut meta = BTreeMap::new();
    meta.insert("layout_version".to_string(), LAYOUT_VERSION.to_string());
    meta.insert(
        "frames_assumed".to_string(),
        data.frames_assumed.to_string(),
    );
    meta.insert("video".to_string(), data.video.clone().unwrap_or_default());
    meta.insert("left_samples".to_string(), data.left.len().to_string());
    meta.insert("right_samples".to_string(), data.right.len().to_string());
    meta.insert("frames".to_string(), data.frames.len().to_string());
    w.write_metadata(&mcap::records::Metadata {
        name: METADATA_NAME.into(),
        metadata: meta,
    })?;
    if let Some(states) = states {
        w.attach(&mcap::Attachment {
            log_time: 0,
            create_time: 0,
            name: STATES_ATTACHMENT.into(),
            media_type: "application/toml".into(),
            data: Cow::Owned(states.to_toml().into_bytes()),
        })?;
    }
    w.finish()?;
    Ok(w.into_inner())
}

/// Teaching data read back from MCAP, with the states attachment if the file had one.
#[derive(Debug, Clone, PartialEq)]
pub struct TeachingMcap {
    /// The recording.
    pub data: TeachingData,
    /// The states and answers stored with it, if any.
    pub states: Option<StatesFile>,
}

/// Decodes a teaching-data MCAP written by [`write_teaching_mcap`], checking every
/// sample as the CSV reader does. A truncated or corrupt file is an error, never a
/// silently shortened recording.
pub fn read_teaching_mcap(bytes: &[u8], origin: &str) -> Result<TeachingMcap, DemoError> {
    let err = |reason: String| mcap_error(origin, reason);
    // The crate reserves what a record announces before it checks it.
    super::mcap_lengths::check(bytes).map_err(|e| {
        err(format!(
            "not a complete MCAP file (truncated or corrupt): {e}"
        ))
    })?;
    let summary = mcap::Summary::read(bytes)
        .map_err(|e| {
            err(format!(
                "not a complete MCAP file (truncated or corrupt): {e}"
            ))
        })?
        .ok_or_else(|| {
            err("MCAP file has no summary section; it was not written by the teacher".into())
        })?;
    let meta = read_metadata(bytes, &summary, origin)?;
    let states = read_states(bytes, &summary, origin)?;
    let mut data = TeachingData {
        frames_assumed: meta
            .get("frames_assumed")
            .map(|v| v == "true")
            .unwrap_or(false),
        video: meta.get("video").filter(|v| !v.is_empty()).cloned(),
        ..TeachingData::default()
    };
    read_messages(bytes, &mut data, origin)?;
    for f in &data.sync {
        let bad = |hand: &str, i: Option<u32>, len: usize| {
            i.is_some_and(|i| i as usize >= len)
                .then(|| hand.to_string())
        };
        if let Some(hand) =
            bad("left", f.left, data.left.len()).or(bad("right", f.right, data.right.len()))
        {
            return Err(err(format!(
                "frame {} refers to a {hand} sample that is not in the file",
                f.frame
            )));
        }
    }
    if data.left.is_empty() && data.right.is_empty() {
        return Err(DemoError::Empty {
            path: origin.into(),
            what: "no glove samples".into(),
        });
    }
    Ok(TeachingMcap { data, states })
}

fn mcap_error(origin: &str, reason: String) -> DemoError {
    DemoError::Mcap {
        path: origin.into(),
        reason,
    }
}

/// The teaching metadata record, its layout version checked.
fn read_metadata(
    bytes: &[u8],
    summary: &mcap::Summary,
    origin: &str,
) -> Result<BTreeMap<String, String>, DemoError> {
    let err = |reason: String| mcap_error(origin, reason);
    let mut meta: Option<BTreeMap<String, String>> = None;
    for index in &summary.metadata_indexes {
        let m = mcap::read::metadata(bytes, index)
            .map_err(|e| err(format!("bad metadata record: {e}")))?;
        if m.name == METADATA_NAME {
            meta = Some(m.metadata);
        }
    }
    let meta = meta.ok_or_else(|| {
        err(format!(
            "no '{METADATA_NAME}' metadata record: not a teaching-data file"
        ))
    })?;
    let version = meta.get("layout_version").map(String::as_str).unwrap_or("");
    if version != LAYOUT_VERSION {
        return Err(err(format!(
            "teaching-data layout version {version:?}, this teacher reads {LAYOUT_VERSION:?}"
        )));
    }
    Ok(meta)
}

/// The states attachment, if the file has one.
fn read_states(
    bytes: &[u8],
    summary: &mcap::Summary,
    origin: &str,
) -> Result<Option<StatesFile>, DemoError> {
    let err = |reason: String| mcap_error(origin, reason);
    let mut states = None;
    for index in &summary.attachment_indexes {
        if index.name != STATES_ATTACHMENT {
            continue;
        }
        let a = mcap::read::attachment(bytes, index)
            .map_err(|e| err(format!("bad attachment: {e}")))?;
        let text = std::str::from_utf8(&a.data)
            .map_err(|_| err("states attachment is not UTF-8".into()))?;
        let parsed: StatesFile = toml::from_str(text)
            .map_err(|e| err(format!("states attachment: {}", e.to_string().trim_end())))?;
        states = Some(parsed);
    }
    Ok(states)
}

/// The glove samples and synced frames, each stream checked to be in time order.
fn read_messages(bytes: &[u8], data: &mut TeachingData, origin: &str) -> Result<(), DemoError> {
    let err = |reason: String| mcap_error(origin, reason);
    let stream =
        mcap::MessageStream::new(bytes).map_err(|e| err(format!("cannot read messages: {e}")))?;
    for (n, message) in stream.enumerate() {
        let m = message.map_err(|e| err(format!("message {n}: {e}")))?;
        let at = |reason: String| {
            err(format!(
                "{} message {}: {reason}",
                m.channel.topic, m.sequence
            ))
        };
        match m.channel.topic.as_str() {
            TOPIC_LEFT | TOPIC_RIGHT => {
                let hand = if m.channel.topic == TOPIC_LEFT {
                    Hand::Left
                } else {
                    Hand::Right
                };
                let s: GloveSample = serde_json::from_slice(&m.data)
                    .map_err(|e| at(format!("not a glove sample: {e}")))?;
                check_sample(&s, hand).map_err(at)?;
                let stream = if hand == Hand::Left {
                    &mut data.left
                } else {
                    &mut data.right
                };
                if let Some(prev) = stream.last()
                    && s.t_ms <= prev.t_ms
                {
                    return Err(at(format!(
                        "t_ms {} is not after the previous {}",
                        s.t_ms, prev.t_ms
                    )));
                }
                stream.push(s);
            }
            TOPIC_FRAMES => {
                let f: SyncedFrame = serde_json::from_slice(&m.data)
                    .map_err(|e| at(format!("not a synced frame: {e}")))?;
                if let Some(prev) = data.sync.last()
                    && f.t_ms <= prev.t_ms
                {
                    return Err(at(format!(
                        "frame t_ms {} is not after the previous {}",
                        f.t_ms, prev.t_ms
                    )));
                }
                data.frames.push(VideoFrame {
                    frame: f.frame,
                    t_ms: f.t_ms,
                });
                data.sync.push(f);
            }
            _ => {}
        }
    }
    Ok(())
}

fn check_sample(s: &GloveSample, hand: Hand) -> Result<(), String> {
    if s.hand != hand {
        return Err(format!("a {} sample on the {hand} channel", s.hand));
    }
    if !(s.t_ms.is_finite() && s.t_ms >= 0.0) {
        return Err(format!(
            "t_ms {} is not a finite, non-negative time",
            s.t_ms
        ));
    }
    if let Some((k, f)) = s
        .forces_n
        .iter()
        .enumerate()
        .find(|(_, f)| !(f.is_finite() && **f >= 0.0))
    {
        return Err(format!(
            "force f{} = {f} is not a finite, non-negative force",
            k + 1
        ));
    }
    let norm = s.orientation.norm();
    if !s.orientation.is_finite() || (norm - 1.0).abs() > QUAT_NORM_TOLERANCE {
        return Err(format!(
            "quaternion norm {norm} is further than {QUAT_NORM_TOLERANCE} from 1"
        ));
    }
    if !s.accel_glove_mps2.is_finite() || !s.accel_world_mps2.is_finite() {
        return Err("acceleration is not finite".into());
    }
    Ok(())
}
