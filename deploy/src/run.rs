//! `fleet run`: a task end to end, as separate processes on one machine — the world,
//! the master, one agent per robot — over loopback (zenoh in peer mode, multicast
//! off, no router), and a run directory with everything they wrote.

use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU32, Ordering};
use std::time::{Duration, Instant};

use anyhow::{Context, Result, bail};
use serde_json::{Value, json};

use manyhands_shared::PaperTask;
use manyhands_shared::program::{FleetProgram, decode_program, encode_program};
use manyhands_world::Scene;

use crate::procs::{Proc, free_port};
use crate::result::from_journal;

/// How to run.
#[derive(Debug, Clone)]
pub struct RunOptions {
    /// The paper task (its scene and demonstration).
    pub task: PaperTask,
    /// A program to run instead of compiling the synthesised demonstration.
    pub program: Option<PathBuf>,
    /// Seed of the synthesised demonstration.
    pub demo_seed: u64,
    /// Seed of the world (sensor noise) and, with `perturb`, of the placement.
    pub world_seed: u64,
    /// Perturb the scene (±2 cm, ±3°).
    pub perturb: bool,
    /// Include spare robots.
    pub spares: bool,
    /// The run directory.
    pub out: PathBuf,
    /// Longest wall time for the whole run.
    pub timeout: Duration,
    /// Master's fault policy (`recover`, `reassign`, `restart`, `abort`).
    pub on_loss: String,
    /// Real-time factor (None: lockstep).
    pub realtime: Option<f64>,
}

static RUNS: AtomicU32 = AtomicU32::new(0);

/// A short id unique on this machine while the process lives.
pub fn run_id() -> String {
    format!("{:x}{:x}", std::process::id(), RUNS.fetch_add(1, Ordering::Relaxed))
}

/// Compiles the paper task's demonstration into `dir/task.fleet`.
pub fn prepare_program(task: PaperTask, seed: u64, dir: &Path) -> Result<(FleetProgram, PathBuf)> {
    let program = crate::paper::compile_paper_task(task, seed)?;
    let (bytes, _) = encode_program(&program);
    let path = dir.join("task.fleet");
    manyhands_shared::fsutil::write_atomic(&path, &bytes)?;
    Ok((program, path))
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
    /// One agent per robot.
    pub agents: Vec<(String, Proc)>,
    /// The run directory.
    pub dir: PathBuf,
    /// The scene.
    pub scene: Scene,
    /// Args to restart an agent.
    pub agent_args: Vec<(String, Vec<String>)>,
}

/// Starts the world, the master and the agents.
pub fn launch(opts: &RunOptions, program_path: &Path) -> Result<Fleet> {
    let dir = &opts.out;
    std::fs::create_dir_all(dir.join("logs"))?;
    let run = run_id();
    let port = free_port()?;
    let endpoint = format!("tcp/127.0.0.1:{port}");
    let mut scene = Scene::paper(opts.task, opts.spares);
    if opts.perturb {
        scene = scene.perturbed(opts.world_seed, 0.02, 3.0);
    }
    let log = |n: &str| dir.join("logs").join(format!("{n}.log"));
    let mut world_args = vec![
        "run".into(),
        "--task".into(),
        opts.task.to_string(),
        "--run-id".into(),
        run.clone(),
        "--out".into(),
        dir.join("world").display().to_string(),
        "--seed".into(),
        opts.world_seed.to_string(),
    ];
    if opts.spares {
        world_args.push("--spares".into());
    }
    if opts.perturb {
        world_args.extend(["--perturb".into(), opts.world_seed.to_string()]);
    }
    if let Some(rtf) = opts.realtime {
        world_args.extend(["--clock".into(), "realtime".into(), "--rtf".into(), rtf.to_string()]);
    }
    let env = [("MANYHANDS_LOG", "info,zenoh=warn")];
    let world = Proc::spawn("world", "world", &world_args, &log("world"), &env)?;
    let master_args: Vec<String> = vec![
        "run".into(),
        "--fleet".into(),
        run.clone(),
        "--listen".into(),
        endpoint.clone(),
        "--program".into(),
        program_path.display().to_string(),
        "--journal".into(),
        dir.join("journal.mhj").display().to_string(),
        "--on-loss".into(),
        opts.on_loss.clone(),
    ];
    let master = Proc::spawn("master", "master", &master_args, &log("master"), &env)?;
    let mut agents = Vec::new();
    let mut agent_args = Vec::new();
    for r in &scene.robot {
        let args: Vec<String> = vec![
            "run".into(),
            "--run-id".into(),
            run.clone(),
            "--robot".into(),
            r.id.clone(),
            "--type".into(),
            r.robot_type.clone(),
            "--connect".into(),
            endpoint.clone(),
            "--program".into(),
            program_path.display().to_string(),
            "--grasp-height-m".into(),
            r.grasp_height_m.to_string(),
        ];
        let name = format!("agent-{}", r.id);
        agents.push((r.id.clone(), Proc::spawn(&name, "robot-agent", &args, &log(&name), &env)?));
        agent_args.push((r.id.clone(), args));
    }
    Ok(Fleet { run, endpoint, world, master, agents, dir: dir.clone(), scene, agent_args })
}

impl Fleet {
    /// Stops everything: agents hold then exit, the world writes its outputs.
    pub fn shutdown(&mut self) {
        for (_, a) in &mut self.agents {
            a.stop(Duration::from_secs(5));
        }
        self.master.stop(Duration::from_secs(5));
        self.world.stop(Duration::from_secs(20));
        let _ = manyhands_basic_nodes::config::remove_run(&self.run);
    }
}

/// Runs a task end to end and writes `result.json` into the run directory.
pub fn run(opts: &RunOptions) -> Result<Outcome> {
    std::fs::create_dir_all(&opts.out).with_context(|| format!("cannot create {}", opts.out.display()))?;
    let (program, program_path) = match &opts.program {
        Some(p) => {
            let bytes = std::fs::read(p).with_context(|| format!("cannot read {}", p.display()))?;
            let (program, _) = decode_program(&bytes).with_context(|| format!("{} is refused", p.display()))?;
            (program, p.clone())
        }
        None => prepare_program(opts.task, opts.demo_seed, &opts.out)?,
    };
    let started = Instant::now();
    let mut fleet = launch(opts, &program_path)?;
    // The run is over when the master exits (it stops the agents when done).
    let master_status = fleet.master.wait(opts.timeout);
    let timed_out = master_status.is_none();
    fleet.shutdown();
    let wall_s = started.elapsed().as_secs_f64();
    let world: Value = std::fs::read(opts.out.join("world").join("world-result.json"))
        .ok()
        .and_then(|b| serde_json::from_slice(&b).ok())
        .unwrap_or(json!({"error": "the world wrote no result"}));
    let journal = from_journal(&opts.out.join("journal.mhj"), &program).unwrap_or_default();
    let success = world["success"].as_bool().unwrap_or(false) && journal.closed.as_ref().is_some_and(|c| c.0);
    let result = json!({
        "task": opts.task,
        "run_id": fleet.run,
        "success": success,
        "world_success": world["success"],
        "program_completed": journal.closed.as_ref().map(|c| c.0),
        "master_exit": master_status.and_then(|s| s.code()),
        "timed_out": timed_out,
        "sim_time_s": world["timing"]["sim_s"],
        "wall_time_s": wall_s,
        "robots": program.robots.iter().map(|r| json!({"id": r.id, "type": r.robot_type, "role": r.role})).collect::<Vec<_>>(),
        "states": journal.states,
        "authorizations": journal.authorizations,
        "holds": journal.holds,
        "faults": journal.faults,
        "journal": {"records": journal.records, "sequence_ok": journal.sequence_ok, "closed": journal.closed},
        "world": world,
    });
    manyhands_shared::fsutil::write_atomic(&opts.out.join("result.json"), serde_json::to_string_pretty(&result)?.as_bytes())?;
    if timed_out {
        bail!("the run did not finish within {:?}; see {}", opts.timeout, opts.out.join("logs").display());
    }
    Ok(Outcome { result, success })
}
