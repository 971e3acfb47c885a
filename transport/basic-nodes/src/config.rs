//! The iceoryx2 configuration of a run, and cleaning up after one.
//!
//! Every run (and every test) has its own prefix and root directory, so concurrent
//! runs never share a service and leftovers of a crashed run never confuse the next.

use iceoryx2::node::NodeView;
use iceoryx2::prelude::*;

use manyhands_shared::keys::{iceoryx2_prefix, iceoryx2_root};

use crate::error::PortError;

/// Silences iceoryx2's own console logging below errors; call once per process.
pub fn quiet_logs() {
    set_log_level(LogLevel::Error);
}

/// The iceoryx2 configuration of run `run`.
pub fn run_config(run: &str) -> Result<Config, PortError> {
    let mut cfg = Config::default();
    let prefix = iceoryx2_prefix(run);
    cfg.global.prefix = FileName::new(prefix.as_bytes())
        .map_err(|e| PortError::Config(format!("prefix {prefix:?}: {e:?}")))?;
    let root = iceoryx2_root(run);
    let path = Path::new(root.as_bytes())
        .map_err(|e| PortError::Config(format!("root {root:?}: {e:?}")))?;
    cfg.global.set_root_path(&path);
    // Dead nodes are the world's to find (it holds their robots) and reap: iceoryx2
    // would also remove them whenever any node is created or dropped. (It still does
    // when a service a dead node used is opened, which is why the world also watches
    // for nodes it saw alive going missing: see `manyhands_world::liveness`.)
    cfg.global.node.cleanup_dead_nodes_on_creation = false;
    cfg.global.node.cleanup_dead_nodes_on_destruction = false;
    Ok(cfg)
}

/// Creates this process's iceoryx2 node for run `run`, named `name`.
pub fn node(run: &str, name: &str) -> Result<Node<ipc::Service>, PortError> {
    let cfg = run_config(run)?;
    let node_name =
        NodeName::new(name).map_err(|e| PortError::Config(format!("node name {name:?}: {e:?}")))?;
    NodeBuilder::new()
        .name(&node_name)
        .config(&cfg)
        .signal_handling_mode(SignalHandlingMode::Disabled)
        .create::<ipc::Service>()
        .map_err(|e| PortError::Open {
            what: format!("node {name}"),
            reason: format!("{e:?}"),
        })
}

/// The nodes of a run by state, at one look.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct Census {
    /// Name and unique id of each node whose process is alive.
    pub alive: Vec<(String, u128)>,
    /// Name and unique id of each node whose process died; removing its stale
    /// resources was attempted on the way, so the survivors' services keep working.
    pub dead: Vec<(String, u128)>,
    /// Nodes whose state or name could not be read (missing permissions, half
    /// written, being removed).
    pub unreadable: usize,
}

/// Looks at every node of run `run`, removing the stale resources of the dead ones.
/// A dead node is reported until it is removed, and whoever looks first (or opens a
/// service it used) removes it: a process that must notice deaths also watches for
/// the nodes it saw alive going missing.
pub fn census(run: &str) -> Result<Census, PortError> {
    let cfg = run_config(run)?;
    let mut c = Census::default();
    let name =
        |d: &Option<iceoryx2::node::NodeDetails>| d.as_ref().map(|d| d.name().as_str().to_string());
    Node::<ipc::Service>::list(&cfg, |state| {
        match state {
            NodeState::Alive(view) => match name(view.details()) {
                Some(n) => c.alive.push((n, view.id().value())),
                None => c.unreadable += 1,
            },
            NodeState::Dead(view) => {
                match name(view.details()) {
                    Some(n) => c.dead.push((n, view.id().value())),
                    None => c.unreadable += 1,
                }
                let _ = view.try_remove_stale_resources();
            }
            NodeState::Inaccessible(_) | NodeState::Undefined(_) => c.unreadable += 1,
        }
        CallbackProgression::Continue
    })
    .map_err(|e| PortError::Open {
        what: "node list".into(),
        reason: format!("{e:?}"),
    })?;
    Ok(c)
}

/// Removes everything run `run` left in `/dev/shm` and its root directory. Call it
/// after every process of the run has exited.
pub fn remove_run(run: &str) -> std::io::Result<usize> {
    let prefix = iceoryx2_prefix(run);
    let mut removed = 0;
    if let Ok(entries) = std::fs::read_dir("/dev/shm") {
        for e in entries.flatten() {
            if e.file_name().to_string_lossy().starts_with(&prefix)
                && std::fs::remove_file(e.path()).is_ok()
            {
                removed += 1;
            }
        }
    }
    match std::fs::remove_dir_all(iceoryx2_root(run)) {
        Ok(()) => removed += 1,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => {}
        Err(e) => return Err(e),
    }
    Ok(removed)
}

/// What run `run` has left in `/dev/shm` and on disk (empty when clean).
pub fn leftovers(run: &str) -> Vec<String> {
    let prefix = iceoryx2_prefix(run);
    let mut out: Vec<String> = std::fs::read_dir("/dev/shm")
        .map(|it| {
            it.flatten()
                .map(|e| e.file_name().to_string_lossy().into_owned())
                .filter(|n| n.starts_with(&prefix))
                .map(|n| format!("/dev/shm/{n}"))
                .collect()
        })
        .unwrap_or_default();
    if std::path::Path::new(&iceoryx2_root(run)).exists() {
        out.push(iceoryx2_root(run));
    }
    out
}

/// Removes run `run`'s shared memory and iceoryx2 directory when dropped, if no node
/// of the run is alive any more: the last process of a run to leave cleans up (a
/// killed one cannot; `fleet` cleans up after those). Create it before any node, so
/// it is dropped after them.
#[derive(Debug)]
pub struct RunCleanup {
    run: String,
}

impl RunCleanup {
    /// Guards run `run`.
    pub fn new(run: &str) -> RunCleanup {
        RunCleanup {
            run: run.to_string(),
        }
    }
}

impl Drop for RunCleanup {
    fn drop(&mut self) {
        if census(&self.run).is_ok_and(|c| c.alive.is_empty()) {
            let _ = remove_run(&self.run);
        }
    }
}
