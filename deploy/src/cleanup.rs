//! Nothing left behind: a run whose launcher died (SIGKILL, a crash, a power cut)
//! leaves its shared memory, its iceoryx2 directory and its control socket, and no
//! result. The next `fleet` command in that directory (or `fleet clean`) finds such
//! runs — a `fleet.json` whose supervisor is not alive and no `result.json` — and
//! removes what they left, saying so, and writes a `result.json` saying how the run
//! ended. The children die with their launcher (they are started with a parent-death
//! signal), so no process is left to stop.

use std::path::{Path, PathBuf};

use serde_json::{Value, json};

/// A dead run that was cleaned up.
#[derive(Debug, Clone, PartialEq)]
pub struct Cleaned {
    /// Its run directory.
    pub dir: PathBuf,
    /// Its run id.
    pub run: String,
    /// What was removed.
    pub removed: Vec<String>,
}

fn alive(pid: i32) -> bool {
    // Signal 0 checks that the process exists; a zombie is not alive either.
    if nix::sys::signal::kill(nix::unistd::Pid::from_raw(pid), None).is_err() {
        return false;
    }
    std::fs::read_to_string(format!("/proc/{pid}/stat"))
        .ok()
        .and_then(|s| {
            s.rsplit(')')
                .next()
                .map(|r| r.trim_start().starts_with('Z'))
        })
        .is_none_or(|zombie| !zombie)
}

/// Whether `dir` holds a run whose launcher died before writing its result; its
/// supervisor's state if so.
fn dead_run(dir: &Path) -> Option<Value> {
    if dir.join("result.json").exists() {
        return None;
    }
    let state: Value = serde_json::from_slice(&std::fs::read(dir.join("fleet.json")).ok()?).ok()?;
    let pid = state["supervisor_pid"].as_i64()? as i32;
    (!alive(pid)).then_some(state)
}

/// Cleans up the run in `dir` if its launcher died; writes its `result.json`.
pub fn clean_dir(dir: &Path) -> std::io::Result<Option<Cleaned>> {
    let Some(state) = dead_run(dir) else {
        return Ok(None);
    };
    let run = state["run"].as_str().unwrap_or_default().to_string();
    let mut removed = Vec::new();
    if !run.is_empty() {
        removed.extend(manyhands_basic_nodes::config::leftovers(&run));
        manyhands_basic_nodes::config::remove_run(&run)?;
    }
    let sock = crate::supervisor::socket_path(dir);
    if sock.exists() {
        std::fs::remove_file(&sock)?;
        removed.push(sock.display().to_string());
    }
    let pid = state["supervisor_pid"].as_i64().unwrap_or(0);
    let why = format!(
        "the launcher (fleet, pid {pid}) died before the run ended; its processes died with it"
    );
    let program = std::fs::read(dir.join("task.fleet"))
        .map_err(|e| format!("cannot read task.fleet: {e}"))
        .and_then(|b| {
            manyhands_shared::program::decode_program(&b).map_err(|e| format!("task.fleet: {e}"))
        });
    let (program, journal, journal_error) = match program {
        Ok(p) => match crate::result::from_journal(&dir.join("journal.mhj"), &p.0) {
            Ok(j) => (Some(p), Some(j), None),
            Err(e) => (Some(p), None, Some(format!("{e:#}"))),
        },
        Err(e) => (None, None, Some(e)),
    };
    let world: Value = std::fs::read(dir.join("world").join("world-result.json"))
        .ok()
        .and_then(|b| serde_json::from_slice(&b).ok())
        .unwrap_or(json!({"error": "the world wrote no result (it died with the launcher)"}));
    // Every field a result documents (docs/formats.md §13), whatever ended the run:
    // what is not known is null or empty, never missing.
    let j = journal.unwrap_or_default();
    let result = json!({
        "task": program.as_ref().map(|(p, _)| json!(p.task)),
        "program_hash": program.as_ref().map(|(_, h)| h.to_hex()),
        "run_id": run,
        "success": false,
        "world_success": world["success"],
        "program_completed": j.closed.as_ref().map(|c| c.0),
        "closed_reason": why,
        "why": format!("the run did not finish: {why}"),
        "ended": {"by": "launcher died", "why": why},
        "faults_not_fired": [],
        "sim_time_s": world["timing"]["sim_s"],
        "wall_time_s": null,
        "security": state["security"]["mode"],
        "robots": program.as_ref().map(|(p, _)| crate::run::robots_json(p)).unwrap_or(json!([])),
        "states": j.states,
        "authorizations": j.authorizations,
        "holds": j.holds,
        "holding": j.holding,
        "faults": j.faults,
        "handovers": j.handovers,
        "supervisor": [],
        "launcher": state,
        "resources": {},
        "leftovers_removed": removed,
        "cleaned_up": removed,
        "journal": {"records": j.records, "sequence_ok": j.sequence_ok, "torn": j.torn, "masters": j.masters, "closed": j.closed, "error": journal_error},
        "world": world,
    });
    manyhands_shared::fsutil::write_atomic(
        &dir.join("result.json"),
        serde_json::to_string_pretty(&result)
            .unwrap_or_default()
            .as_bytes(),
    )?;
    Ok(Some(Cleaned {
        dir: dir.to_path_buf(),
        run,
        removed,
    }))
}

/// Cleans up every dead run in `root` and its immediate subdirectories (a run
/// directory, or `runs/`). Says on stderr what it removed.
pub fn clean_under(root: &Path) -> Vec<Cleaned> {
    let mut dirs = vec![root.to_path_buf()];
    if let Ok(entries) = std::fs::read_dir(root) {
        dirs.extend(entries.flatten().map(|e| e.path()).filter(|p| p.is_dir()));
    }
    let mut out = Vec::new();
    for d in dirs {
        match clean_dir(&d) {
            Ok(Some(c)) => {
                eprintln!(
                    "fleet: the run in {} ended with its launcher; removed {} (result.json says so)",
                    c.dir.display(),
                    if c.removed.is_empty() {
                        "nothing".to_string()
                    } else {
                        c.removed.join(", ")
                    }
                );
                out.push(c);
            }
            Ok(None) => {}
            Err(e) => eprintln!("fleet: cannot clean up {}: {e}", d.display()),
        }
    }
    out
}
