//! Helpers for the end-to-end tests: finding the workspace's binaries, running them
//! with a bound on time, killing children on drop, and calling the independent
//! Python readers.
//!
//! Layout:
//! - this file: binaries, bounded runs ([`run`], [`fleet_up`]), children killed on
//!   drop, per-test run ids and ports, the fleet lock, the Python readers
//!   (`tests/python/`), and [`assert_clean`] (nothing left in shared memory);
//! - [`world`]: the world process with scripted controllers;
//! - [`netns`]: two hosts as network namespaces;
//! - [`unit`](mod@unit): systemd unit files read as systemd reads them;
//! - [`studio`]: the teaching studio and one browser, for the studio's tests;
//! - [`faults`]: a fault run through `fleet up` and what every fault run must show;
//! - [`secured`]: a secured fleet driven by an independent bus client.
//!
//! The tests themselves are in `tests/`, one file per theme: the teacher
//! (`teacher_*`, `teaching_data`, `pnml`, `formats_doc`), the world (`world`,
//! `world_clock`), fleets as processes (`fleet_*`, `multi_host`, `endings`,
//! `secure_bus`, `systemd_export`), faults (`faults`, `faults_together`),
//! timelines, the bench, the studio (`studio*`), and the command lines' output
//! (`quiet_output`, `closed_stdout`).

pub mod world;

pub mod netns;
pub mod studio;
pub mod unit;

pub mod faults;
pub mod secured;

use std::path::{Path, PathBuf};
use std::process::{Child, Command, ExitStatus, Stdio};
use std::time::{Duration, Instant};

/// Path of a binary built from this workspace (`teacher`, `master`, `fleet`, ...),
/// in the same target directory as the running test.
pub fn bin(name: &str) -> PathBuf {
    let exe = std::env::current_exe().expect("test executable path");
    // target/<profile>/deps/<test>-<hash>  →  target/<profile>/<name>
    let dir = exe
        .parent()
        .and_then(Path::parent)
        .expect("target profile directory");
    let p = dir.join(name);
    assert!(
        p.exists(),
        "binary {} is not built (run the tests through `cargo test --workspace`)",
        p.display()
    );
    p
}

/// The Python interpreter with the independent readers installed (`MANYHANDS_PYTHON`,
/// set by `.ci/run`; `python3` otherwise).
pub fn python() -> PathBuf {
    std::env::var_os("MANYHANDS_PYTHON")
        .map(PathBuf::from)
        .unwrap_or_else(|| PathBuf::from("python3"))
}

/// Path of a helper script in `tests/python/`.
pub fn python_script(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("python")
        .join(name)
}

/// What a finished command printed and how it ended.
#[derive(Debug)]
pub struct Output {
    /// Exit status.
    pub status: ExitStatus,
    /// Standard output.
    pub stdout: String,
    /// Standard error.
    pub stderr: String,
}

impl Output {
    /// Panics with both streams unless the command succeeded.
    pub fn assert_success(&self) -> &Self {
        assert!(
            self.status.success(),
            "command failed: {:?}\nstdout:\n{}\nstderr:\n{}",
            self.status,
            self.stdout,
            self.stderr
        );
        self
    }
    /// Exit code (`None` when killed by a signal).
    pub fn code(&self) -> Option<i32> {
        self.status.code()
    }
}

/// A child process that is killed when dropped.
#[derive(Debug)]
pub struct ChildGuard(pub Option<Child>);

impl ChildGuard {
    /// Spawns `cmd`.
    pub fn spawn(cmd: &mut Command) -> ChildGuard {
        ChildGuard(Some(
            cmd.spawn()
                .unwrap_or_else(|e| panic!("cannot start {cmd:?}: {e}")),
        ))
    }
    /// The child.
    pub fn child(&mut self) -> &mut Child {
        self.0.as_mut().expect("child present until drop")
    }
    /// Waits for the child to exit, at most `timeout`; kills it and panics past that.
    pub fn wait_timeout(&mut self, timeout: Duration) -> ExitStatus {
        let deadline = Instant::now() + timeout;
        loop {
            if let Some(status) = self.child().try_wait().expect("try_wait") {
                return status;
            }
            if Instant::now() >= deadline {
                let _ = self.child().kill();
                let _ = self.child().wait();
                panic!("process did not finish within {timeout:?}");
            }
            std::thread::sleep(Duration::from_millis(5));
        }
    }
}

impl Drop for ChildGuard {
    fn drop(&mut self) {
        if let Some(mut c) = self.0.take()
            && c.try_wait().ok().flatten().is_none()
        {
            let _ = c.kill();
            let _ = c.wait();
        }
    }
}

/// Runs `cmd` to completion within `timeout`, capturing its output.
pub fn run(cmd: &mut Command, timeout: Duration) -> Output {
    let dir = tempfile::tempdir().expect("temp dir for output");
    let (out_p, err_p) = (dir.path().join("stdout"), dir.path().join("stderr"));
    let out = std::fs::File::create(&out_p).expect("stdout file");
    let err = std::fs::File::create(&err_p).expect("stderr file");
    cmd.stdin(Stdio::null()).stdout(out).stderr(err);
    let mut child = ChildGuard::spawn(cmd);
    let status = child.wait_timeout(timeout);
    Output {
        status,
        stdout: std::fs::read_to_string(&out_p).unwrap_or_default(),
        stderr: std::fs::read_to_string(&err_p).unwrap_or_default(),
    }
}

/// Runs `teacher ARGS...` with a one-minute bound.
pub fn teacher(args: &[&str]) -> Output {
    run(
        Command::new(bin("teacher")).args(args),
        Duration::from_secs(60),
    )
}

/// Synthesises paper task `task` (seed 3) into `demo/` and compiles it with `teacher
/// compile … --out OUT EXTRA...`; returns what the compiler printed, unchecked.
pub fn synth_and_compile(task: &str, demo: &Path, out: &Path, extra: &[&str]) -> Output {
    let path = |p: &Path| p.to_str().expect("utf-8 path").to_string();
    teacher(&["synth", "--task", task, "--seed", "3", "--out", &path(demo)]).assert_success();
    let mut args = vec![
        "compile".to_string(),
        path(&demo.join("glove.csv")),
        "--states".into(),
        path(&demo.join("states.toml")),
        "--out".into(),
        path(out),
    ];
    args.extend(extra.iter().map(|a| a.to_string()));
    let args: Vec<&str> = args.iter().map(String::as_str).collect();
    teacher(&args)
}

/// Runs `fleet ARGS...` with a bound.
pub fn fleet(args: &[&str], timeout: Duration) -> Output {
    run(Command::new(bin("fleet")).args(args), timeout)
}

/// Runs `fleet up MANIFEST --out OUT --run-id RUN EXTRA...` with a bound.
pub fn fleet_up(
    manifest: &Path,
    out: &Path,
    run: &str,
    extra: &[&str],
    timeout: Duration,
) -> Output {
    let mut args = vec![
        "up",
        manifest.to_str().expect("utf-8 path"),
        "--out",
        out.to_str().expect("utf-8 path"),
        "--run-id",
        run,
    ];
    args.extend_from_slice(extra);
    fleet(&args, timeout)
}

/// Runs `fleet run TASK --out OUT` to success, on a free port and with a run id made
/// from `name`, holding [`fleet_lock`] while the fleet runs.
pub fn fleet_run_task(task: &str, out: &Path, name: &str) {
    let _guard = fleet_lock();
    let port = free_port().to_string();
    fleet(
        &[
            "run",
            task,
            "--out",
            out.to_str().expect("utf-8 path"),
            "--run-id",
            &run_id(name),
            "--port",
            &port,
            "--timeout-s",
            "240",
        ],
        Duration::from_secs(300),
    )
    .assert_success();
}

/// Serialises the tests of one binary that start whole fleets: on two cores, two
/// lockstep fleets at once only make each other slow.
pub fn fleet_lock() -> std::sync::MutexGuard<'static, ()> {
    static LOCK: std::sync::Mutex<()> = std::sync::Mutex::new(());
    LOCK.lock().unwrap_or_else(|e| e.into_inner())
}

/// A TCP port free on 127.0.0.1 at the time of asking, outside the kernel's
/// ephemeral range (`/proc/sys/net/ipv4/ip_local_port_range`, 32768–60999 by
/// default): a port the kernel hands out for port 0 may meanwhile go to the
/// launcher's own link proxies or to an outgoing connection's source, and the
/// master then cannot listen on it. The ports below that range are used (above
/// it when it starts too low); each test process starts at its own place and
/// never asks for a port twice.
pub fn free_port() -> u16 {
    use std::sync::atomic::{AtomicU32, Ordering};
    static NEXT: AtomicU32 = AtomicU32::new(0);
    let (eph_lo, eph_hi) = std::fs::read_to_string("/proc/sys/net/ipv4/ip_local_port_range")
        .ok()
        .and_then(|t| {
            let mut it = t.split_whitespace().map(|x| x.parse::<u32>().ok());
            Some((it.next()??, it.next()??))
        })
        .unwrap_or((32_768, 60_999));
    let (lo, hi) = if eph_lo >= 12_000 {
        (eph_lo.saturating_sub(12_000).max(1_024), eph_lo)
    } else {
        (eph_hi + 1, 65_536)
    };
    let span = (hi - lo).max(1);
    let start = std::process::id().wrapping_mul(2_654_435_761) % span;
    for _ in 0..span {
        let k = NEXT.fetch_add(1, Ordering::Relaxed);
        let port = (lo + (start + k) % span) as u16;
        if std::net::TcpListener::bind(("127.0.0.1", port)).is_ok() {
            return port;
        }
    }
    panic!("no free TCP port in {lo}–{hi}")
}

/// A run id unique to this test process and `name`.
pub fn run_id(name: &str) -> String {
    format!("t{}{name}", std::process::id())
}

/// Processes still running whose command line mentions `needle`.
pub fn processes_with(needle: &str) -> Vec<String> {
    let mut found = Vec::new();
    let me = std::process::id().to_string();
    for e in std::fs::read_dir("/proc").into_iter().flatten().flatten() {
        let name = e.file_name().to_string_lossy().into_owned();
        if !name.chars().all(|c| c.is_ascii_digit()) || name == me {
            continue;
        }
        if let Ok(cmd) = std::fs::read(e.path().join("cmdline")) {
            let cmd = String::from_utf8_lossy(&cmd).replace('\0', " ");
            // Zombies have an empty command line; they are not running.
            if cmd.contains(needle) {
                found.push(format!("{name}: {cmd}"));
            }
        }
    }
    found
}

/// Asserts run `run` left nothing behind: no process, no shared memory, no
/// iceoryx2 directory.
pub fn assert_clean(run: &str) {
    let procs = processes_with(&format!("--run-id {run}"));
    assert!(
        procs.is_empty(),
        "processes of run {run} left running: {procs:#?}"
    );
    let left = manyhands_basic_nodes::config::leftovers(run);
    assert!(
        left.is_empty(),
        "run {run} left shared memory behind: {left:#?}"
    );
}

/// Reads a JSON file.
pub fn read_json(path: &Path) -> serde_json::Value {
    let text = std::fs::read_to_string(path)
        .unwrap_or_else(|e| panic!("cannot read {}: {e}", path.display()));
    serde_json::from_str(&text).unwrap_or_else(|e| panic!("{} is not JSON: {e}", path.display()))
}

/// Waits until `f` returns `Some`, at most `timeout`, polling every 20 ms.
pub fn wait_for<T>(timeout: Duration, what: &str, mut f: impl FnMut() -> Option<T>) -> T {
    let deadline = Instant::now() + timeout;
    loop {
        if let Some(v) = f() {
            return v;
        }
        assert!(
            Instant::now() < deadline,
            "timed out after {timeout:?} waiting for {what}"
        );
        std::thread::sleep(Duration::from_millis(20));
    }
}
