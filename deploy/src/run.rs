//! `fleet run`: a task end to end, as separate processes on one machine — the world,
//! the master, one agent per robot — over loopback (zenoh in peer mode, multicast
//! off, no router), and a run directory with everything they wrote.

use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU32, Ordering};
use std::time::{Duration, Instant};

use anyhow::{Context, Result, bail};
use serde_json::{Value, json};

use manyhands_shared::catalog::Catalog;
use manyhands_shared::program::{FleetProgram, ProgramHash, decode_program, encode_program};
use manyhands_world::Scene;

use crate::procs::{Proc, free_port};
use crate::result::from_journal;

/// How to run one trial.
#[derive(Debug, Clone)]
pub struct RunOptions {
    /// The scene, already perturbed if the trial wants it.
    pub scene: Scene,
    /// The catalog the world builds its robots from.
    pub catalog: Catalog,
    /// The compiled program (a `.fleet` file).
    pub program_path: PathBuf,
    /// Seed of the world's sensor noise.
    pub world_seed: u64,
    /// The run directory.
    pub out: PathBuf,
    /// Longest wall time for the whole run.
    pub timeout: Duration,
    /// Master's fault policy (`recover`, `reassign`, `restart`, `abort`).
    pub on_loss: String,
    /// Real-time factor (None: lockstep).
    pub realtime: Option<f64>,
    /// Lockstep no faster than this real-time factor (None: as fast as possible).
    pub pace: Option<f64>,
    /// Extra arguments for the master.
    pub master_args: Vec<String>,
    /// The run's id (zenoh fleet id, iceoryx2 prefix); unique on this machine when
    /// absent.
    pub run_id: Option<String>,
    /// The master's port on 127.0.0.1; a free one when absent.
    pub port: Option<u16>,
}

static RUNS: AtomicU32 = AtomicU32::new(0);

/// A short id unique on this machine while the process lives.
pub fn run_id() -> String {
    format!(
        "{:x}{:x}",
        std::process::id(),
        RUNS.fetch_add(1, Ordering::Relaxed)
    )
}

/// Writes `program` as `dir/task.fleet`.
pub fn write_program(program: &FleetProgram, dir: &Path) -> Result<PathBuf> {
    let (bytes, _) = encode_program(program);
    let path = dir.join("task.fleet");
    manyhands_shared::fsutil::write_atomic(&path, &bytes)
        .with_context(|| format!("cannot write {}", path.display()))?;
    Ok(path)
}

/// Reads and verifies a `.fleet` file.
pub fn read_program(path: &Path) -> Result<(FleetProgram, ProgramHash)> {
    let bytes = std::fs::read(path).with_context(|| format!("cannot read {}", path.display()))?;
    decode_program(&bytes).with_context(|| format!("{} is refused", path.display()))
}

/// What a run did.
#[derive(Debug, Clone)]
pub struct Outcome {
    /// The result object (written to `result.json`).
    pub result: Value,
    /// Whether the task succeeded.
    pub success: bool,
}

/// The processes of a running fleet.
#[derive(Debug)]
pub struct Fleet {
    /// The run's id (iceoryx2 prefix and zenoh fleet id).
    pub run: String,
    /// The master's endpoint.
    pub endpoint: String,
    /// The world.
    pub world: Proc,
    /// The master.
    pub master: Proc,
    /// One agent per robot: `(robot id, process)`.
    pub agents: Vec<(String, Proc)>,
    /// The run directory.
    pub dir: PathBuf,
    /// Arguments that start each robot's agent again.
    pub agent_args: Vec<(String, Vec<String>)>,
    /// Arguments that start the master again (it resumes from its journal).
    pub master_args: Vec<String>,
    /// What the processes left in shared memory (removed at shutdown).
    pub leftovers: Vec<String>,
    env: Vec<(String, String)>,
}

fn strings(items: &[&str]) -> Vec<String> {
    items.iter().map(|s| s.to_string()).collect()
}

/// Starts the world, the master and the agents.
pub fn launch(opts: &RunOptions) -> Result<Fleet> {
    let dir = &opts.out;
    std::fs::create_dir_all(dir.join("logs"))
        .with_context(|| format!("cannot create {}", dir.display()))?;
    let scene_path = dir.join("scene.toml");
    let catalog_path = dir.join("catalog.toml");
    manyhands_shared::fsutil::write_atomic(&scene_path, opts.scene.to_toml().as_bytes())?;
    manyhands_shared::fsutil::write_atomic(&catalog_path, opts.catalog.to_toml().as_bytes())?;
    let run = opts.run_id.clone().unwrap_or_else(run_id);
    let port = match opts.port {
        Some(p) => {
            // Refuse a taken port before anything starts.
            std::net::TcpListener::bind(("127.0.0.1", p))
                .with_context(|| format!("port {p} on 127.0.0.1 is not free"))?;
            p
        }
        None => free_port()?,
    };
    let endpoint = format!("tcp/127.0.0.1:{port}");
    let env = vec![
        (
            "MANYHANDS_LOG".to_string(),
            std::env::var("MANYHANDS_LOG").unwrap_or_else(|_| "info,zenoh=warn".into()),
        ),
        (
            "MANYHANDS_TRACE_DIR".to_string(),
            dir.join("trace").display().to_string(),
        ),
    ];
    let env_ref: Vec<(&str, &str)> = env.iter().map(|(k, v)| (k.as_str(), v.as_str())).collect();
    let log = |n: &str| dir.join("logs").join(format!("{n}.log"));
    let mut world_args = strings(&[
        "run",
        "--run-id",
        &run,
        "--seed",
        &opts.world_seed.to_string(),
    ]);
    world_args.extend(["--scene".into(), scene_path.display().to_string()]);
    world_args.extend(["--catalog".into(), catalog_path.display().to_string()]);
    world_args.extend(["--out".into(), dir.join("world").display().to_string()]);
    if let Some(rtf) = opts.realtime {
        world_args.extend(strings(&["--clock", "realtime", "--rtf", &rtf.to_string()]));
    } else if let Some(rtf) = opts.pace {
        world_args.extend(strings(&["--clock", "paced", "--rtf", &rtf.to_string()]));
    }
    let world = Proc::spawn("world", "world", &world_args, &log("world"), &env_ref)?;
    let mut master_args = strings(&[
        "run",
        "--fleet",
        &run,
        "--listen",
        &endpoint,
        "--on-loss",
        &opts.on_loss,
    ]);
    master_args.extend(["--program".into(), opts.program_path.display().to_string()]);
    master_args.extend([
        "--journal".into(),
        dir.join("journal.mhj").display().to_string(),
    ]);
    master_args.extend(opts.master_args.iter().cloned());
    let master = Proc::spawn("master", "master", &master_args, &log("master"), &env_ref)?;
    let mut agents = Vec::new();
    let mut agent_args = Vec::new();
    for r in &opts.scene.robot {
        let mut args = strings(&[
            "run",
            "--run-id",
            &run,
            "--robot",
            &r.id,
            "--type",
            &r.robot_type,
            "--connect",
            &endpoint,
        ]);
        args.extend(["--program".into(), opts.program_path.display().to_string()]);
        args.extend(["--grasp-height-m".into(), r.grasp_height_m.to_string()]);
        let name = format!("agent-{}", r.id);
        agents.push((
            r.id.clone(),
            Proc::spawn(&name, "robot-agent", &args, &log(&name), &env_ref)?,
        ));
        agent_args.push((r.id.clone(), args));
    }
    Ok(Fleet {
        run,
        endpoint,
        world,
        master,
        agents,
        dir: dir.clone(),
        agent_args,
        master_args,
        leftovers: Vec::new(),
        env,
    })
}

impl Fleet {
    /// Starts robot `id`'s agent again (after a crash or a kill).
    pub fn restart_agent(&mut self, id: &str) -> Result<()> {
        let args = self
            .agent_args
            .iter()
            .find(|(r, _)| r == id)
            .map(|(_, a)| a.clone())
            .context("no such robot")?;
        let env: Vec<(&str, &str)> = self
            .env
            .iter()
            .map(|(k, v)| (k.as_str(), v.as_str()))
            .collect();
        let name = format!("agent-{id}");
        let log = self.dir.join("logs").join(format!("{name}.log"));
        let p = Proc::spawn(&name, "robot-agent", &args, &log, &env)?;
        if let Some(slot) = self.agents.iter_mut().find(|(r, _)| r == id) {
            slot.1 = p;
        }
        Ok(())
    }

    /// Starts the master again; it resumes from its journal.
    pub fn restart_master(&mut self) -> Result<()> {
        let env: Vec<(&str, &str)> = self
            .env
            .iter()
            .map(|(k, v)| (k.as_str(), v.as_str()))
            .collect();
        let log = self.dir.join("logs").join("master.log");
        self.master = Proc::spawn("master", "master", &self.master_args, &log, &env)?;
        Ok(())
    }

    /// The agent process of robot `id`.
    pub fn agent(&mut self, id: &str) -> Option<&mut Proc> {
        self.agents
            .iter_mut()
            .find(|(r, _)| r == id)
            .map(|(_, p)| p)
    }

    /// Stops everything: agents hold then exit, the master closes its journal, the
    /// world writes its outputs.
    pub fn shutdown(&mut self) {
        for (_, a) in &mut self.agents {
            a.stop(Duration::from_secs(5));
        }
        self.master.stop(Duration::from_secs(5));
        // The world ends by itself once every controller has finished; give it time
        // to write its outputs before asking.
        if self.world.wait(Duration::from_secs(10)).is_none() {
            self.world.stop(Duration::from_secs(30));
        }
        // The last process to leave removes the run's shared memory; what a killed
        // process could not remove is removed here, and said.
        self.leftovers = manyhands_basic_nodes::config::leftovers(&self.run);
        if !self.leftovers.is_empty() {
            let _ = manyhands_basic_nodes::config::remove_run(&self.run);
        }
    }
}

/// Runs one trial end to end, calling `during` every 10 ms while the master runs
/// (fault injection, supervision), and writes `result.json` into the run directory.
pub fn run_with(
    opts: &RunOptions,
    mut during: impl FnMut(&mut Fleet, Duration) -> Result<()>,
) -> Result<Outcome> {
    let (program, hash) = read_program(&opts.program_path)?;
    let started = Instant::now();
    let mut fleet = launch(opts)?;
    let deadline = started + opts.timeout;
    let mut master_status = None;
    let mut failure = None;
    while Instant::now() < deadline {
        if let Some(s) = fleet.master.poll() {
            master_status = Some(s);
            break;
        }
        if let Some(s) = fleet.world.poll()
            && !s.success()
        {
            failure = Some(format!(
                "the world exited with {s}; see {}",
                fleet.world.log.display()
            ));
            break;
        }
        if let Err(e) = during(&mut fleet, started.elapsed()) {
            failure = Some(format!("{e:#}"));
            break;
        }
        std::thread::sleep(Duration::from_millis(10));
    }
    let timed_out = master_status.is_none() && failure.is_none();
    fleet.shutdown();
    let wall_s = started.elapsed().as_secs_f64();
    let result = assemble_result(
        opts,
        &fleet,
        &program,
        &hash,
        master_status.and_then(|s| s.code()),
        timed_out,
        wall_s,
    );
    manyhands_shared::fsutil::write_atomic(
        &opts.out.join("result.json"),
        serde_json::to_string_pretty(&result)?.as_bytes(),
    )?;
    if let Some(f) = failure {
        bail!("{f}");
    }
    if timed_out {
        bail!(
            "the run did not finish within {:?}; see {}",
            opts.timeout,
            opts.out.join("logs").display()
        );
    }
    let success = result["success"].as_bool().unwrap_or(false);
    Ok(Outcome { result, success })
}

/// Runs one trial end to end.
pub fn run(opts: &RunOptions) -> Result<Outcome> {
    run_with(opts, |_, _| Ok(()))
}

fn assemble_result(
    opts: &RunOptions,
    fleet: &Fleet,
    program: &FleetProgram,
    hash: &ProgramHash,
    master_exit: Option<i32>,
    timed_out: bool,
    wall_s: f64,
) -> Value {
    let world: Value = std::fs::read(opts.out.join("world").join("world-result.json"))
        .ok()
        .and_then(|b| serde_json::from_slice(&b).ok())
        .unwrap_or(json!({"error": "the world wrote no result"}));
    let journal = from_journal(&opts.out.join("journal.mhj"), program);
    let (journal, journal_error) = match journal {
        Ok(j) => (j, None),
        Err(e) => (Default::default(), Some(format!("{e:#}"))),
    };
    let completed = journal.closed.as_ref().map(|c| c.0);
    let success = world["success"].as_bool().unwrap_or(false) && completed == Some(true);
    json!({
        "task": program.task,
        "program_hash": hash.to_hex(),
        "run_id": fleet.run,
        "success": success,
        "world_success": world["success"],
        "program_completed": completed,
        "closed_reason": journal.closed.as_ref().map(|c| c.1.clone()),
        "master_exit": master_exit,
        "timed_out": timed_out,
        "sim_time_s": world["timing"]["sim_s"],
        "wall_time_s": wall_s,
        "robots": program.robots.iter().map(|r| json!({"id": r.id, "type": r.robot_type, "role": r.role})).collect::<Vec<_>>(),
        "states": journal.states,
        "authorizations": journal.authorizations,
        "holds": journal.holds,
        "faults": journal.faults,
        "leftovers_removed": fleet.leftovers,
        "journal": {"records": journal.records, "sequence_ok": journal.sequence_ok, "closed": journal.closed, "error": journal_error},
        "world": world,
    })
}
