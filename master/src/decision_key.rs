//! The run's decision key: 32 random bytes in `<journal>.key` (mode 0600), made by
//! the run's first master and read by every master after it. Masters seal their
//! decisions with it, so a restarted master takes back from the agents' witnesses
//! only what one of them issued (`manyhands_shared::protocol::seal`).

use std::io::{Read, Write};
use std::os::unix::fs::OpenOptionsExt;
use std::path::{Path, PathBuf};

use anyhow::{Context, Result, bail};

/// Where the key of the journal at `journal` lives.
pub fn path_of(journal: &Path) -> PathBuf {
    journal.with_extension("key")
}

/// The key beside `journal`: read, or made when the run is new (`resuming` is
/// false). A resumed run without its key is refused: its agents' witnesses could
/// not be told from forgeries.
pub fn load_or_make(journal: &Path, resuming: bool) -> Result<[u8; 32]> {
    let p = path_of(journal);
    match std::fs::read(&p) {
        Ok(bytes) => <[u8; 32]>::try_from(bytes.as_slice()).map_err(|_| {
            anyhow::anyhow!(
                "{}: a decision key is 32 bytes, this file has {}",
                p.display(),
                bytes.len()
            )
        }),
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => {
            if resuming {
                bail!(
                    "{}: missing; the journal {} is resumed only with the key its first master made",
                    p.display(),
                    journal.display()
                );
            }
            let mut key = [0u8; 32];
            std::fs::File::open("/dev/urandom")
                .and_then(|mut f| f.read_exact(&mut key))
                .context("reading /dev/urandom for the decision key")?;
            let mut f = std::fs::OpenOptions::new()
                .write(true)
                .create_new(true)
                .mode(0o600)
                .open(&p)
                .with_context(|| format!("{}: cannot create", p.display()))?;
            f.write_all(&key)
                .and_then(|()| f.sync_all())
                .with_context(|| format!("{}: cannot write", p.display()))?;
            Ok(key)
        }
        Err(e) => Err(e).with_context(|| format!("{}: cannot read", p.display())),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_new_run_makes_its_key_and_a_resumed_one_reads_it_or_refuses() {
        let dir = std::env::temp_dir().join(format!("mh-key-{}", std::process::id()));
        std::fs::create_dir_all(&dir).expect("dir");
        let j = dir.join("journal.mhj");
        let _ = std::fs::remove_file(path_of(&j));
        let e = load_or_make(&j, true).expect_err("a resumed run without its key");
        assert!(e.to_string().contains("missing"), "{e}");
        let k = load_or_make(&j, false).expect("made");
        assert_eq!(load_or_make(&j, true).expect("read"), k);
        use std::os::unix::fs::PermissionsExt;
        let mode = std::fs::metadata(path_of(&j))
            .expect("meta")
            .permissions()
            .mode();
        assert_eq!(mode & 0o777, 0o600);
        std::fs::write(path_of(&j), b"short").expect("write");
        let e = load_or_make(&j, true).expect_err("a short key");
        assert!(e.to_string().contains("32 bytes"), "{e}");
        let _ = std::fs::remove_dir_all(&dir);
    }
}
