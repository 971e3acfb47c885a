//! A secured fleet as the bus tests drive it: `fleet run` paced, mutual TLS with
//! the access control (the default), an independent Python client holding any of
//! the run's identities, and the master's status asked as the operator.

use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::Duration;

use serde_json::Value;

use manyhands_shared::journal::{Event, read};

use crate::{
    ChildGuard, assert_clean, bin, free_port, python, python_script, read_json, run, run_id,
    wait_for,
};

/// A paced fleet run in a temp dir, secured (the default).
pub struct Fleet {
    /// The `fleet run` process.
    pub child: ChildGuard,
    /// The run's id.
    pub run: String,
    /// The run directory.
    pub out: PathBuf,
    /// The master's endpoint.
    pub endpoint: String,
    _dir: tempfile::TempDir,
}

/// Starts `task` paced at `pace` × real time.
pub fn start(task: &str, name: &str, pace: &str, extra: &[&str]) -> Fleet {
    let dir = tempfile::tempdir().expect("temp dir");
    let out = dir.path().join("run");
    let run = run_id(name);
    let port = free_port();
    let child = ChildGuard::spawn(
        Command::new(bin("fleet"))
            .args(["run", task, "--json", "--pace", pace, "--timeout-s", "150"])
            .args(["--run-id", &run, "--port", &port.to_string()])
            .args(extra)
            .arg("--out")
            .arg(&out)
            .stdin(Stdio::null())
            .stdout(Stdio::null())
            .stderr(Stdio::null()),
    );
    let f = Fleet {
        child,
        run,
        endpoint: format!("tls/127.0.0.1:{port}"),
        out,
        _dir: dir,
    };
    wait_for(Duration::from_secs(60), "the fleet's certificates", || {
        f.pki().join("operator.key").exists().then_some(())
    });
    f
}

impl Fleet {
    /// The run's certificates (`fleet run` makes them).
    pub fn pki(&self) -> PathBuf {
        self.out.join("pki")
    }
    /// The fleet's key `mh/RUN/what`.
    pub fn key(&self, what: &str) -> String {
        format!("mh/{}/{what}", self.run)
    }
    /// Runs a client plan; returns its lines.
    pub fn client(&self, plan: Value) -> Vec<Value> {
        let o = run(
            Command::new(python())
                .arg(python_script("bus_client.py"))
                .arg(plan.to_string()),
            Duration::from_secs(60),
        );
        o.assert_success();
        o.stdout
            .lines()
            .map(|l| serde_json::from_str(l).unwrap_or_else(|e| panic!("{l}: {e}")))
            .collect()
    }
    /// The client's step that opens a session as identity `name` of the run.
    pub fn open(&self, name: Option<&str>) -> Value {
        serde_json::json!({"open": {"endpoint": self.endpoint, "pki": self.pki(), "name": name}})
    }
    /// The master's status, asked as the operator.
    pub fn status(&self) -> Value {
        let lines = self
            .client(serde_json::json!([self.open(Some("operator")), {"get": self.key("status")}]));
        let replies = lines[1]["replies"].as_array().expect("replies");
        serde_json::from_str(replies[0].as_str().expect("a reply")).expect("status JSON")
    }
    /// Waits until the master says the run is running; its status then.
    pub fn running(&self) -> Value {
        wait_for(Duration::from_secs(60), "the fleet to run", || {
            let s = self.status();
            (s["status"]["phase"] == "running").then_some(s)
        })
    }
    /// Waits for the run's end (the run directory stays until the fleet drops).
    pub fn finish(&mut self) -> Value {
        let status = self.child.wait_timeout(Duration::from_secs(170));
        let result = read_json(&self.out.join("result.json"));
        assert!(status.success(), "the run succeeds: {result:#}");
        assert_clean(&self.run);
        result
    }
}

/// Bytes as lowercase hex, as the client takes them.
pub fn hex(bytes: &[u8]) -> String {
    bytes.iter().map(|b| format!("{b:02x}")).collect()
}

/// Refusals the master counted on `key`.
pub fn refused_on(status: &Value, key: &str) -> u64 {
    status["refused"]["by_key"][key]
        .as_object()
        .map(|m| m.values().filter_map(Value::as_u64).sum())
        .unwrap_or(0)
}

/// How many `RobotUp` records of `robot` the journal holds.
pub fn robot_ups(journal: &Path, robot: &str) -> usize {
    read(journal)
        .expect("journal")
        .entries
        .iter()
        .filter(|e| matches!(&e.event, Event::RobotUp { robot: r, .. } if r == robot))
        .count()
}
