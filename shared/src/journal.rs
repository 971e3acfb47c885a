//! The master's journal: the record of a run, appended by the master, read by a
//! restarted master to resume and by `fleet timeline` to draw the run
//! (docs/formats.md §11).
//!
//! File: the magic `MHJOURNAL2\n`, then records of `[length u32 LE][CRC-32 u32 LE]
//! [payload]`, each payload an [`Entry`] in the project's codec. Records are flushed
//! to disk in batches.
//!
//! The journal never destroys what it holds. Only a torn *last* record — a crash
//! mid-write leaves a short record, or one failing its CRC, with nothing valid
//! after it — is dropped on open. A record that fails its CRC (or does not decode)
//! with a valid record anywhere after it is corruption: [`read`] and
//! [`Writer::open`] refuse it, naming the record and its offset, and leave the file
//! as it is.

use std::fs::File;
use std::io::{BufWriter, Read, Seek, SeekFrom, Write};
use std::path::Path;
use std::time::{Duration, Instant};

use serde::{Deserialize, Serialize};

use crate::codec::{from_bytes, limit, to_bytes};
use crate::program::ProgramHash;
use crate::protocol::{Decision, Report};

/// First bytes of a journal (format 2: decisions carry their seal).
pub const MAGIC: &[u8; 11] = b"MHJOURNAL2\n";

/// The first bytes of a journal of an earlier format, which this build refuses.
const OLDER_MAGIC: &[u8; 10] = b"MHJOURNAL1";

/// What a record says.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, bincode::Encode, bincode::Decode)]
pub enum Event {
    /// A master (incarnation `epoch`) opened the journal for `program`.
    Opened {
        /// The program.
        program: ProgramHash,
        /// The master's incarnation.
        epoch: u32,
        /// The fleet id.
        fleet: String,
    },
    /// A report from an agent, as received.
    Report(Report),
    /// A decision of the master, as published.
    Decision(Decision),
    /// A transition of the coordination net fired.
    Fired {
        /// Transition index.
        transition: u32,
    },
    /// Robot `robot` now serves program slot `slot`.
    SlotServed {
        /// Slot.
        slot: u16,
        /// Robot id.
        robot: String,
    },
    /// A robot joined (its liveliness token appeared).
    RobotUp {
        /// Robot id.
        robot: String,
        /// Its type.
        robot_type: String,
    },
    /// A fault: a robot lost, a step timed out, a message refused.
    Fault {
        /// The robot concerned, if any.
        robot: Option<String>,
        /// What happened.
        reason: String,
    },
    /// The run ended.
    Closed {
        /// Whether every robot finished.
        completed: bool,
        /// Why.
        reason: String,
    },
    /// The robot serving a slot was lost (recorded once per incarnation).
    Lost {
        /// The slot.
        slot: u16,
        /// The robot.
        robot: String,
        /// Its incarnation that was lost (0: not heard from since a master restart).
        incarnation: u64,
        /// Why, in words (`lift-1 lost: …`).
        reason: String,
    },
}

/// One record.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, bincode::Encode, bincode::Decode)]
pub struct Entry {
    /// Position in the journal, from 1, without gaps.
    pub seq: u64,
    /// Wall-clock time, ns since the Unix epoch.
    pub wall_ns: u64,
    /// What.
    pub event: Event,
}

/// What reading a journal found.
#[derive(Debug, Clone, PartialEq)]
pub struct Contents {
    /// The valid records, in order.
    pub entries: Vec<Entry>,
    /// Bytes of valid data (where appending continues).
    pub valid_len: u64,
    /// Whether a torn last record was dropped.
    pub torn: bool,
}

/// A journal that cannot be read at all.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum JournalError {
    /// I/O failed.
    #[error("{path}: {source}")]
    Io {
        /// The file.
        path: String,
        /// The error.
        source: std::io::Error,
    },
    /// A journal of an earlier format.
    #[error("{path}: a journal of an earlier manyhands (format 1); this build reads format 2")]
    OlderFormat {
        /// The file.
        path: String,
    },
    /// Not a journal.
    #[error("{path}: not a manyhands journal (bad magic)")]
    BadMagic {
        /// The file.
        path: String,
    },
    /// A record before the last is damaged: what follows it cannot be trusted to
    /// be the run, and nothing is dropped to make it readable.
    #[error(
        "{path}: record {record} at byte offset {offset} is damaged ({reason}) and valid records follow it: \
         the journal is corrupt, not torn; it was left untouched"
    )]
    Corrupt {
        /// The file.
        path: String,
        /// The damaged record's position, from 1.
        record: u64,
        /// Its byte offset in the file.
        offset: u64,
        /// What is wrong with it.
        reason: String,
        /// The records before it, readable (for `master journal`).
        before: Vec<Entry>,
    },
}

/// The longest record a journal holds, bytes: a length beyond it is damage, not a
/// record (a journal record is a report or a decision, a few hundred bytes).
pub const MAX_RECORD_LEN: usize = limit::JOURNAL_RECORD;

/// Reads a journal, dropping a torn last record.
pub fn read(path: &Path) -> Result<Contents, JournalError> {
    let shown = path.display().to_string();
    let mut bytes = Vec::new();
    File::open(path)
        .and_then(|mut f| f.read_to_end(&mut bytes))
        .map_err(|source| JournalError::Io {
            path: shown.clone(),
            source,
        })?;
    parse(&bytes, &shown)
}

/// Parses journal bytes.
pub fn parse(bytes: &[u8], origin: &str) -> Result<Contents, JournalError> {
    if bytes.starts_with(OLDER_MAGIC) {
        return Err(JournalError::OlderFormat {
            path: origin.into(),
        });
    }
    if bytes.len() < MAGIC.len() || &bytes[..MAGIC.len()] != MAGIC {
        return Err(JournalError::BadMagic {
            path: origin.into(),
        });
    }
    let mut at = MAGIC.len();
    let mut entries = Vec::new();
    while at < bytes.len() {
        match record_at(bytes, at) {
            Ok((e, next)) => {
                entries.push(e);
                at = next;
            }
            Err(reason) => {
                // Torn only if nothing valid follows: a crash tears the last write.
                if let Some(next) = next_valid(bytes, at) {
                    return Err(JournalError::Corrupt {
                        path: origin.into(),
                        record: entries.len() as u64 + 1,
                        offset: at as u64,
                        reason: format!("{reason}; a valid record starts at offset {next}"),
                        before: entries,
                    });
                }
                return Ok(Contents {
                    entries,
                    valid_len: at as u64,
                    torn: true,
                });
            }
        }
    }
    Ok(Contents {
        entries,
        valid_len: at as u64,
        torn: false,
    })
}

/// The record starting at `at` and where the next one starts, or what is wrong.
fn record_at(bytes: &[u8], at: usize) -> Result<(Entry, usize), String> {
    let rest = bytes.len() - at;
    if rest < 8 {
        return Err(format!("{rest} bytes, shorter than a record's header"));
    }
    let len = u32::from_le_bytes(bytes[at..at + 4].try_into().expect("4 bytes")) as usize;
    let crc = u32::from_le_bytes(bytes[at + 4..at + 8].try_into().expect("4 bytes"));
    if len > MAX_RECORD_LEN {
        return Err(format!("a length of {len} bytes"));
    }
    let start = at + 8;
    if bytes.len() - start < len {
        return Err(format!(
            "{len} bytes announced, {} present",
            bytes.len() - start
        ));
    }
    let payload = &bytes[start..start + len];
    if crc32fast::hash(payload) != crc {
        return Err("its checksum does not match".into());
    }
    let e = from_bytes::<Entry, { limit::JOURNAL_RECORD }>(payload)
        .map_err(|e| format!("it does not decode: {e}"))?;
    Ok((e, start + len))
}

/// The offset of the first valid record after a damaged one at `at`, if any: first
/// where the damaged record's own length says the next one starts, then at every
/// byte.
fn next_valid(bytes: &[u8], at: usize) -> Option<usize> {
    let announced = bytes
        .get(at..at + 4)
        .map(|b| u32::from_le_bytes(b.try_into().expect("4 bytes")) as usize)
        .filter(|&len| len <= MAX_RECORD_LEN)
        .map(|len| at + 8 + len);
    announced
        .into_iter()
        .chain(at + 1..bytes.len())
        .filter(|&o| o < bytes.len())
        .find(|&o| record_at(bytes, o).is_ok())
}

/// Appends records, flushing to disk in batches.
pub struct Writer {
    out: BufWriter<File>,
    next_seq: u64,
    pending: usize,
    last_sync: Instant,
    batch: Duration,
}

impl std::fmt::Debug for Writer {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Writer")
            .field("next_seq", &self.next_seq)
            .finish_non_exhaustive()
    }
}

impl Writer {
    /// Opens `path` for appending: creates it, or continues after its last valid
    /// record (truncating a torn last one). A corrupt journal is refused and left
    /// untouched. Returns the writer and what was there.
    pub fn open(path: &Path, batch: Duration) -> Result<(Writer, Vec<Entry>, bool), JournalError> {
        let shown = path.display().to_string();
        let io = |source| JournalError::Io {
            path: shown.clone(),
            source,
        };
        let (entries, valid_len, torn) =
            if path.exists() && std::fs::metadata(path).map_err(io)?.len() > 0 {
                let r = read(path)?;
                (r.entries, r.valid_len, r.torn)
            } else {
                (Vec::new(), 0, false)
            };
        let mut f = std::fs::OpenOptions::new()
            .create(true)
            .read(true)
            .write(true)
            .truncate(false)
            .open(path)
            .map_err(io)?;
        if valid_len == 0 {
            f.set_len(0).map_err(io)?;
            f.write_all(MAGIC).map_err(io)?;
            f.sync_all().map_err(io)?;
        } else {
            f.set_len(valid_len).map_err(io)?;
            f.seek(SeekFrom::End(0)).map_err(io)?;
        }
        let next_seq = entries.last().map(|e| e.seq + 1).unwrap_or(1);
        Ok((
            Writer {
                out: BufWriter::new(f),
                next_seq,
                pending: 0,
                last_sync: Instant::now(),
                batch,
            },
            entries,
            torn,
        ))
    }

    /// Appends an event; returns its sequence number. Durable after the next sync.
    pub fn append(&mut self, event: Event) -> std::io::Result<u64> {
        let wall_ns = std::time::SystemTime::now()
            .duration_since(std::time::UNIX_EPOCH)
            .map(|d| d.as_nanos() as u64)
            .unwrap_or(0);
        let e = Entry {
            seq: self.next_seq,
            wall_ns,
            event,
        };
        let payload = to_bytes(&e);
        self.out.write_all(&(payload.len() as u32).to_le_bytes())?;
        self.out
            .write_all(&crc32fast::hash(&payload).to_le_bytes())?;
        self.out.write_all(&payload)?;
        self.next_seq += 1;
        self.pending += 1;
        if self.last_sync.elapsed() >= self.batch {
            self.sync()?;
        }
        Ok(e.seq)
    }

    /// Flushes and syncs what is pending (call it on a timer too).
    pub fn sync(&mut self) -> std::io::Result<()> {
        if self.pending > 0 {
            self.out.flush()?;
            self.out.get_ref().sync_data()?;
            self.pending = 0;
        }
        self.last_sync = Instant::now();
        Ok(())
    }
}

impl Drop for Writer {
    fn drop(&mut self) {
        let _ = self.sync();
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn fault(n: u32) -> Event {
        Event::Fault {
            robot: None,
            reason: format!("fault {n}"),
        }
    }

    #[test]
    fn records_survive_and_a_torn_tail_is_dropped() {
        let dir = std::env::temp_dir().join(format!("mh-journal-{}", std::process::id()));
        std::fs::create_dir_all(&dir).expect("dir");
        let p = dir.join("j.mhj");
        {
            let (mut w, old, torn) = Writer::open(&p, Duration::from_millis(10)).expect("open");
            assert!(old.is_empty() && !torn);
            for n in 0..5 {
                w.append(fault(n)).expect("append");
            }
        }
        let full = std::fs::read(&p).expect("read");
        // Tear the last record in the middle.
        std::fs::write(&p, &full[..full.len() - 3]).expect("tear");
        let r = read(&p).expect("parse");
        assert!(r.torn);
        assert_eq!(r.entries.len(), 4);
        assert_eq!(
            r.entries.iter().map(|e| e.seq).collect::<Vec<_>>(),
            [1, 2, 3, 4]
        );
        // Reopening continues after the last good record, without a gap.
        let (mut w, old, torn) = Writer::open(&p, Duration::from_millis(10)).expect("reopen");
        assert!(torn && old.len() == 4);
        assert_eq!(w.append(fault(9)).expect("append"), 5);
        drop(w);
        let r = read(&p).expect("parse");
        assert!(!r.torn && r.entries.len() == 5);
        // A journal of the earlier format is refused, saying so.
        let mut older = full.clone();
        older[..OLDER_MAGIC.len()].copy_from_slice(OLDER_MAGIC);
        match parse(&older, "old.mhj") {
            Err(e @ JournalError::OlderFormat { .. }) => {
                assert!(e.to_string().contains("format 1"), "{e}")
            }
            other => panic!("a format-1 journal is refused as such: {other:?}"),
        }
        // A flipped bit in the middle is corruption: refused, the file untouched.
        let mut bad = std::fs::read(&p).expect("read");
        let mid = MAGIC.len() + 12;
        bad[mid] ^= 0xff;
        std::fs::write(&p, &bad).expect("damage");
        match Writer::open(&p, Duration::from_millis(10)) {
            Err(JournalError::Corrupt { record, offset, .. }) => {
                assert_eq!((record, offset), (1, MAGIC.len() as u64));
            }
            other => panic!("a damaged first record is corruption: {other:?}"),
        }
        assert_eq!(
            std::fs::read(&p).expect("read"),
            bad,
            "the file is untouched"
        );
        std::fs::remove_dir_all(&dir).expect("cleanup");
    }

    /// A journal of `n` records, in memory.
    fn journal(n: u32) -> Vec<u8> {
        let mut out = MAGIC.to_vec();
        for i in 0..n {
            let payload = to_bytes(&Entry {
                seq: i as u64 + 1,
                wall_ns: 1_000 + i as u64,
                event: fault(i),
            });
            out.extend_from_slice(&(payload.len() as u32).to_le_bytes());
            out.extend_from_slice(&crc32fast::hash(&payload).to_le_bytes());
            out.extend_from_slice(&payload);
        }
        out
    }

    #[test]
    fn every_flipped_bit_before_the_last_record_is_corruption() {
        let whole = journal(6);
        let last_start = {
            let c = parse(&journal(5), "x").expect("parse");
            c.valid_len as usize
        };
        for byte in MAGIC.len()..last_start {
            for bit in 0..8 {
                let mut b = whole.clone();
                b[byte] ^= 1 << bit;
                match parse(&b, "x") {
                    Err(JournalError::Corrupt { before, .. }) => {
                        assert!(before.len() < 5, "byte {byte} bit {bit}");
                    }
                    other => panic!("byte {byte} bit {bit}: {other:?}"),
                }
            }
        }
    }

    #[test]
    fn a_journal_cut_anywhere_is_torn_never_corrupt() {
        let whole = journal(4);
        let full = parse(&whole, "x").expect("parse");
        assert!(!full.torn && full.entries.len() == 4);
        for cut in MAGIC.len()..whole.len() {
            let c = parse(&whole[..cut], "x").unwrap_or_else(|e| panic!("cut {cut}: {e}"));
            assert!(
                c.valid_len as usize <= cut && c.entries.len() < 4,
                "cut {cut}"
            );
            assert_eq!(c.torn, c.valid_len as usize != cut, "cut {cut}");
        }
    }

    #[test]
    fn a_damaged_last_record_is_torn() {
        let mut b = journal(3);
        let n = b.len();
        b[n - 1] ^= 0x01;
        let c = parse(&b, "x").expect("parse");
        assert!(c.torn && c.entries.len() == 2);
    }
}
