//! The journal on a thread of its own: the master's loop hands it records and goes
//! on; the thread writes them and makes them durable in groups (one `fdatasync`
//! for everything that came meanwhile). A sync the master must wait for — what
//! admits, resyncs or ends the run is on disk before it is published — is a
//! barrier; an authorization's sync is not waited for (its agents are its
//! witnesses: see `core::decide`). The first disk error stops the master.

use std::sync::mpsc::{Receiver, RecvTimeoutError, Sender, channel};
use std::sync::{Arc, Mutex};
use std::thread::JoinHandle;
use std::time::Duration;

use anyhow::{Result, anyhow};

use manyhands_shared::journal::{Event, Writer};

enum Cmd {
    Append(Event),
    /// Make everything before durable soon.
    SyncSoon,
    /// Make everything before durable, then answer.
    Sync(Sender<()>),
}

/// The journal's thread.
pub struct JournalThread {
    tx: Option<Sender<Cmd>>,
    failed: Arc<Mutex<Option<String>>>,
    handle: Option<JoinHandle<()>>,
}

impl std::fmt::Debug for JournalThread {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("JournalThread").finish_non_exhaustive()
    }
}

impl JournalThread {
    /// Starts the thread over `writer`; records not synced explicitly reach the
    /// disk within `batch`.
    pub fn start(writer: Writer, batch: Duration) -> Result<JournalThread> {
        let (tx, rx) = channel();
        let failed = Arc::new(Mutex::new(None));
        let f = failed.clone();
        let handle = std::thread::Builder::new()
            .name("journal".into())
            .spawn(move || run(writer, rx, batch, f))
            .map_err(|e| anyhow!("cannot start the journal's thread: {e}"))?;
        Ok(JournalThread {
            tx: Some(tx),
            failed,
            handle: Some(handle),
        })
    }

    fn send(&self, c: Cmd) -> Result<()> {
        self.check()?;
        self.tx
            .as_ref()
            .and_then(|tx| tx.send(c).ok())
            .ok_or_else(|| anyhow!("the journal's thread stopped"))
    }

    /// Appends a record (written and made durable by the thread).
    pub fn append(&self, e: Event) -> Result<()> {
        self.send(Cmd::Append(e))
    }

    /// Asks for everything appended so far to be made durable, without waiting.
    pub fn sync_soon(&self) -> Result<()> {
        self.send(Cmd::SyncSoon)
    }

    /// Makes everything appended so far durable; returns once it is.
    pub fn sync(&self) -> Result<()> {
        let (ack, done) = channel();
        self.send(Cmd::Sync(ack))?;
        done.recv().map_err(|_| {
            self.check()
                .err()
                .unwrap_or_else(|| anyhow!("the journal's thread stopped"))
        })
    }

    /// The thread's first disk error, if any.
    pub fn check(&self) -> Result<()> {
        match self.failed.lock().ok().and_then(|f| f.clone()) {
            Some(e) => Err(anyhow!("journal: {e}")),
            None => Ok(()),
        }
    }
}

impl Drop for JournalThread {
    fn drop(&mut self) {
        // Closing the channel ends the thread after it wrote and synced the rest.
        self.tx = None;
        if let Some(h) = self.handle.take() {
            let _ = h.join();
        }
    }
}

fn run(mut w: Writer, rx: Receiver<Cmd>, batch: Duration, failed: Arc<Mutex<Option<String>>>) {
    let fail = |e: std::io::Error| {
        tracing::error!(error = %e, "the journal cannot be written");
        if let Ok(mut f) = failed.lock() {
            f.get_or_insert_with(|| e.to_string());
        }
    };
    loop {
        let first = match rx.recv_timeout(batch) {
            Ok(c) => c,
            Err(RecvTimeoutError::Timeout) => {
                // Whatever was appended without a sync reaches the disk now.
                if let Err(e) = w.sync() {
                    return fail(e);
                }
                continue;
            }
            Err(RecvTimeoutError::Disconnected) => break,
        };
        // Everything that came meanwhile goes to disk with one sync.
        let mut acks = Vec::new();
        let mut sync = false;
        for c in std::iter::once(first).chain(rx.try_iter()) {
            match c {
                Cmd::Append(e) => {
                    if let Err(e) = w.append(e) {
                        return fail(e);
                    }
                }
                Cmd::SyncSoon => sync = true,
                Cmd::Sync(ack) => {
                    sync = true;
                    acks.push(ack);
                }
            }
        }
        if sync && let Err(e) = w.sync() {
            return fail(e);
        }
        for a in acks {
            let _ = a.send(());
        }
    }
    if let Err(e) = w.sync() {
        fail(e);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use manyhands_shared::journal::read;

    fn fault(n: u32) -> Event {
        Event::Fault {
            robot: None,
            reason: format!("fault {n}"),
        }
    }

    #[test]
    fn a_sync_returns_once_the_records_are_on_disk_and_the_rest_follow_on_drop() {
        let dir = std::env::temp_dir().join(format!("mh-jthread-{}", std::process::id()));
        std::fs::create_dir_all(&dir).expect("dir");
        let p = dir.join("j.mhj");
        let _ = std::fs::remove_file(&p);
        let (w, old, _) = Writer::open(&p, Duration::from_secs(60)).expect("open");
        assert!(old.is_empty());
        let j = JournalThread::start(w, Duration::from_secs(60)).expect("thread");
        for n in 0..3 {
            j.append(fault(n)).expect("append");
        }
        j.sync().expect("sync");
        assert_eq!(read(&p).expect("read").entries.len(), 3, "synced: on disk");
        j.append(fault(3)).expect("append");
        j.sync_soon().expect("sync soon");
        drop(j);
        let r = read(&p).expect("read");
        assert_eq!(
            r.entries.len(),
            4,
            "the rest is written when the thread ends"
        );
        assert!(!r.torn);
        let _ = std::fs::remove_dir_all(&dir);
    }
}
