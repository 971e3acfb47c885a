//! Importing a demonstration: the glove log and frame-time CSVs (docs/formats.md §1,
//! §2), or a teaching-data MCAP file the teacher wrote; synchronising frames with
//! samples; storing teaching data as MCAP.
//!
//! CSVs are read streaming, record by record from the open file: what the teacher
//! keeps of a glove log is its samples (a fixed 152-byte struct each), never the
//! file's text, so memory is proportional to the samples, not to the file's bytes
//! (comments, padding, digits) and never a copy of them.

pub mod error;
pub mod frames_csv;
pub mod glove_csv;
pub mod mcap_lengths;
pub mod mcap_store;
pub mod synthetic;

use std::fs::File;
use std::io::Read;
use std::path::Path;

use manyhands_shared::teaching::{StatesFile, TeachingData};

pub use error::DemoError;
pub use frames_csv::{assumed_frames, read_frames_csv, synchronise};
pub use glove_csv::{GloveLog, read_glove_csv, write_glove_csv};
pub use mcap_store::{
    TeachingMcap, read_teaching_mcap, write_teaching_mcap, write_teaching_mcap_to,
};

/// The first bytes of every MCAP file.
const MCAP_MAGIC: &[u8] = b"\x89MCAP0\r\n";

/// A demonstration as the teacher's commands receive it.
#[derive(Debug, Clone, PartialEq)]
pub struct Demo {
    /// The teaching data.
    pub data: TeachingData,
    /// States and answers stored inside a teaching-data MCAP, if it had them.
    pub embedded_states: Option<StatesFile>,
}

/// Builds teaching data from a glove log and optional frame times.
pub fn assemble(
    log: GloveLog,
    frames: Option<Vec<manyhands_shared::teaching::VideoFrame>>,
) -> TeachingData {
    let frames_assumed = frames.is_none();
    let mut data = TeachingData {
        left: log.left,
        right: log.right,
        ..TeachingData::default()
    };
    let frames = frames.unwrap_or_else(|| {
        let (start, end) = data.span_ms().unwrap_or((0.0, 0.0));
        assumed_frames(start, end)
    });
    data.sync = synchronise(&frames, &data.left, &data.right);
    data.frames = frames;
    data.frames_assumed = frames_assumed;
    data
}

fn io_error(path: &Path) -> impl Fn(std::io::Error) -> DemoError + '_ {
    move |e| DemoError::Io {
        path: path.display().to_string(),
        reason: e.to_string(),
    }
}

fn open(path: &Path) -> Result<File, DemoError> {
    File::open(path).map_err(io_error(path))
}

/// Reads up to `buf.len()` bytes (fewer only at the end of the file).
fn read_head(f: &mut File, buf: &mut [u8]) -> std::io::Result<usize> {
    let mut n = 0;
    while n < buf.len() {
        match f.read(&mut buf[n..]) {
            Ok(0) => break,
            Ok(k) => n += k,
            Err(e) if e.kind() == std::io::ErrorKind::Interrupted => {}
            Err(e) => return Err(e),
        }
    }
    Ok(n)
}

/// Loads a DEMO: a teaching-data MCAP (recognised by its magic bytes) or a glove log
/// CSV, with `frames` the optional frame-times CSV (only meaningful for a CSV). The
/// CSVs are read streaming from the files; an MCAP is read whole (its reader needs
/// the summary at the end before the messages).
pub fn load_demo(path: &Path, frames: Option<&Path>) -> Result<Demo, DemoError> {
    // A demonstration directory (what `teacher synth` writes, what `fleet run` and
    // the studio take): its glove.csv, with its frames.csv when there is one.
    if path.is_dir() {
        let glove = path.join("glove.csv");
        if !glove.exists() {
            return Err(DemoError::Io {
                path: path.display().to_string(),
                reason: "a directory without glove.csv: give a glove CSV, a teaching-data \
                         MCAP, or a demonstration directory (glove.csv, frames.csv, states.toml)"
                    .into(),
            });
        }
        let dir_frames = path.join("frames.csv");
        let frames = frames.or(dir_frames.exists().then_some(dir_frames.as_path()));
        return load_demo(&glove, frames);
    }
    let mut file = open(path)?;
    let mut head = [0u8; MCAP_MAGIC.len()];
    let n = read_head(&mut file, &mut head).map_err(io_error(path))?;
    let origin = path.display().to_string();
    if head[..n] == *MCAP_MAGIC {
        if let Some(f) = frames {
            return Err(DemoError::Io {
                path: f.display().to_string(),
                reason: format!(
                    "--frames applies to a glove CSV, but {origin} is a teaching-data MCAP that carries its frames"
                ),
            });
        }
        let mut bytes = head.to_vec();
        file.read_to_end(&mut bytes).map_err(io_error(path))?;
        let m = read_teaching_mcap(&bytes, &origin)?;
        return Ok(Demo {
            data: m.data,
            embedded_states: m.states,
        });
    }
    let log = read_glove_csv(head[..n].chain(file), &origin)?;
    let frames = match frames {
        Some(f) => Some(read_frames_csv(open(f)?, &f.display().to_string())?),
        None => None,
    };
    Ok(Demo {
        data: assemble(log, frames),
        embedded_states: None,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::demo::glove_csv::{write_glove_header, write_glove_row};
    use crate::demo::synthetic::synthetic_sample;

    fn dir() -> tempfile::TempDir {
        tempfile::tempdir().expect("temp dir")
    }

    /// A glove CSV of `rows` synthetic rows, then `tail` verbatim.
    fn csv_file(d: &Path, rows: u64, tail: &str) -> std::path::PathBuf {
        let mut text = Vec::new();
        write_glove_header(&mut text).expect("header");
        for k in 0..rows {
            write_glove_row(&mut text, &synthetic_sample(k)).expect("row");
        }
        text.extend_from_slice(tail.as_bytes());
        let p = d.join("glove.csv");
        std::fs::write(&p, text).expect("write");
        p
    }

    #[test]
    fn a_streamed_csv_reads_like_the_same_bytes_in_memory() {
        let d = dir();
        // Far more than one read buffer, so records cross buffer boundaries.
        let p = csv_file(d.path(), 3000, "");
        let demo = load_demo(&p, None).expect("loads");
        let bytes = std::fs::read(&p).expect("read");
        let log = read_glove_csv(bytes.as_slice(), "x").expect("reads");
        assert_eq!(demo.data.left, log.left);
        assert_eq!(demo.data.right, log.right);
        assert_eq!(demo.data.left.len() + demo.data.right.len(), 3000);
    }

    #[test]
    fn an_error_far_into_a_streamed_file_names_its_line() {
        let d = dir();
        // Line 1 is the comment, line 2 the header, rows from line 3.
        let p = csv_file(
            d.path(),
            3000,
            "99999,right,1,0,0,0,0,0,0,1,0,0,0,0,0,0,0,0\n",
        );
        let e = load_demo(&p, None).unwrap_err();
        assert!(matches!(e, DemoError::Row { line: 3003, .. }), "{e}");
        assert!(e.to_string().contains("glove.csv"), "{e}");
    }

    #[test]
    fn a_file_shorter_than_the_mcap_magic_is_read_as_csv() {
        let d = dir();
        let p = d.path().join("tiny.csv");
        std::fs::write(&p, "t_ms\n").expect("write");
        let e = load_demo(&p, None).unwrap_err().to_string();
        assert!(
            e.contains("tiny.csv") && e.contains("missing column(s)"),
            "{e}"
        );
        std::fs::write(&p, &MCAP_MAGIC[..5]).expect("write");
        assert!(load_demo(&p, None).is_err());
        let gone = d.path().join("absent.csv");
        let e = load_demo(&gone, None).unwrap_err().to_string();
        assert!(e.contains("absent.csv") && e.contains("cannot read"), "{e}");
    }

    #[test]
    fn mcap_streamed_to_a_file_is_the_bytes_encoded_in_memory_and_reads_back() {
        let d = dir();
        let demo = load_demo(&csv_file(d.path(), 500, ""), None).expect("loads");
        let in_memory = write_teaching_mcap(&demo.data, None).expect("encodes");
        let p = d.path().join("demo.mcap");
        let file = std::fs::File::create(&p).expect("create");
        let w = write_teaching_mcap_to(std::io::BufWriter::new(file), &demo.data, None)
            .expect("writes");
        drop(w.into_inner().expect("flushes"));
        assert!(std::fs::read(&p).expect("read") == in_memory);
        let back = load_demo(&p, None).expect("reads back");
        assert_eq!(back.data, demo.data);
    }
}
