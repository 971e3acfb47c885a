//! A run from start to `result.json`: resolve a manifest into a [`Plan`] (teach the
//! demonstration, pick the scene and the catalog), supervise the fleet until the
//! master ends the run, stop everything, and write the run directory's result —
//! success by the world's predicate, simulated and wall time, states per robot,
//! authorizations, holds, faults, and what the supervisor did.

use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU32, Ordering};
use std::time::{Duration, Instant};

use anyhow::{Context, Result, bail};
use serde_json::{Value, json};

use manyhands_shared::PaperTask;
use manyhands_shared::catalog::Catalog;
use manyhands_shared::program::{FleetProgram, ProgramHash, decode_program, encode_program};
use manyhands_world::Scene;

use crate::manifest::Manifest;
use crate::result::from_journal;
use crate::supervisor::{End, Plan, Supervisor};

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

fn load_scene(spec: &str, spares: bool, catalog: &Catalog) -> Result<Scene> {
    match spec.parse::<PaperTask>() {
        Ok(t) => Ok(Scene::paper(t, spares)),
        Err(_) => Ok(Scene::load(Path::new(spec), catalog)?),
    }
}

/// What a manifest's run is made of, before any trial's perturbation.
#[derive(Debug, Clone)]
pub struct Prepared {
    /// The manifest.
    pub manifest: Manifest,
    /// The program and its file.
    pub program: FleetProgram,
    /// Its file in the run directory.
    pub program_path: PathBuf,
    /// The scene.
    pub scene: Scene,
}

/// Teaches (or loads) the program, picks the scene, checks everything that can be
/// checked before a run starts, and only then writes the run directory `dir` (the
/// demonstration and the program): a refused manifest leaves nothing behind. With
/// `spares`, the paper task's scene with its spare robots, and the spares added to
/// the manifest's robots.
pub fn prepare(mut manifest: Manifest, dir: &Path, spares: bool) -> Result<Prepared> {
    let parent = match dir.parent() {
        Some(p) if !p.as_os_str().is_empty() => p.to_path_buf(),
        _ => PathBuf::from("."),
    };
    std::fs::create_dir_all(&parent)
        .with_context(|| format!("cannot create {}", parent.display()))?;
    let staging = tempfile::Builder::new()
        .prefix(".preparing-")
        .tempdir_in(&parent)
        .with_context(|| format!("cannot make a staging directory in {}", parent.display()))?;
    let catalog = match &manifest.catalog {
        Some(p) => Catalog::load(p)?,
        None => Catalog::paper_default(),
    };
    let scene_spec = match (&manifest.scene, &manifest.task, &manifest.demo) {
        (Some(s), _, _) => s.clone(),
        (None, Some(t), _) => t.clone(),
        (None, None, Some(d)) if d.join("scene.toml").exists() => {
            d.join("scene.toml").display().to_string()
        }
        (None, None, Some(d)) => bail!(
            "no scene: {} has no scene.toml (see docs/formats.md, \"Scene\"); give `scene` \
             (task1 … task4 or a scene file) in the manifest, or --scene",
            d.display()
        ),
        _ => bail!(
            "no scene: give `scene` (task1 … task4 or a scene file) in the manifest or --scene"
        ),
    };
    let scene = load_scene(&scene_spec, spares, &catalog)?;
    // Without a catalog of its own, the fleet is what the scene has: the paper's
    // robot types, as many of each as stand in the scene (spares included, so the
    // master knows them and can hand them a lost robot's work).
    let catalog = match &manifest.catalog {
        Some(_) => catalog,
        None => scene.catalog(),
    };
    let synthesized = staging.path().join("demo");
    let program = if let Some(t) = &manifest.task {
        let task: PaperTask = t.parse().map_err(|e| anyhow::anyhow!("{e}"))?;
        crate::paper::synthesize_into(task, manifest.seed, &synthesized)?;
        crate::paper::compile_demo_dir(&synthesized, task.as_str(), &catalog)?
    } else if let Some(d) = &manifest.demo {
        if !d.is_dir() {
            bail!("{}: not a demonstration directory", d.display());
        }
        let name = d
            .file_name()
            .map(|n| n.to_string_lossy().into_owned())
            .unwrap_or_else(|| "demonstration".into());
        crate::paper::compile_demo_dir(d, &name, &catalog)?
    } else if let Some(p) = &manifest.program {
        read_program(p)?.0
    } else {
        bail!("the manifest names no task, demonstration or program");
    };
    // A manifest without robots runs the scene's robots, none restarted.
    if manifest.robot.is_empty() || spares {
        for r in &scene.robot {
            if !manifest.robot.iter().any(|m| m.id == r.id) {
                manifest.robot.push(crate::manifest::RobotSpec {
                    id: r.id.clone(),
                    robot_type: r.robot_type.clone(),
                    host: manifest.world.host.clone(),
                    restart: manifest
                        .robot
                        .first()
                        .map(|x| x.restart)
                        .unwrap_or_default(),
                });
            }
        }
    }
    manifest.check().map_err(anyhow::Error::msg)?;
    let states = crate::manifest::state_names(&program);
    for f in &manifest.fault {
        f.check(&manifest.robot)
            .map_err(|e| anyhow::anyhow!("{e} (nor in the scene)"))?;
        f.check_state(&states).map_err(anyhow::Error::msg)?;
    }
    crate::supervisor::launch::check_robots(&manifest, &scene, &catalog, &program)?;
    // Everything checks: the run directory gets its files.
    std::fs::create_dir_all(dir).with_context(|| format!("cannot create {}", dir.display()))?;
    if synthesized.exists() {
        std::fs::rename(&synthesized, dir.join("demo"))
            .with_context(|| format!("cannot move the demonstration into {}", dir.display()))?;
    }
    let program_path = write_program(&program, dir)?;
    Ok(Prepared {
        manifest,
        program,
        program_path,
        scene,
    })
}

/// One trial of a prepared run.
#[derive(Debug, Clone)]
pub struct Trial {
    /// The run directory.
    pub out: PathBuf,
    /// Perturb the scene as trial `k` (±2 cm, ±3°) and seed the world with `k`.
    pub perturb: Option<u64>,
    /// The run id (generated when absent).
    pub run_id: Option<String>,
    /// Longest wall time.
    pub timeout: Duration,
    /// Set by the launcher's SIGINT/SIGTERM handler: the run stops as the
    /// operator's stop (None: signals are not the run's business).
    pub interrupt: Option<std::sync::Arc<std::sync::atomic::AtomicBool>>,
}

/// What a run did.
#[derive(Debug, Clone)]
pub struct Outcome {
    /// The result object (written to `result.json`).
    pub result: Value,
    /// Whether the task succeeded (and every fault asked for was injected).
    pub success: bool,
    /// What ended it.
    pub end: End,
}

/// Runs one trial and writes `result.json`; `during` is called every loop of the
/// supervisor (tests and benchmarks watch or poke the fleet through it).
pub fn run_trial(
    p: &Prepared,
    t: &Trial,
    during: impl FnMut(&mut Supervisor) -> Result<()>,
) -> Result<Outcome> {
    let mut scene = p.scene.clone();
    let mut world_seed = p.manifest.seed;
    if let Some(k) = t.perturb {
        scene = scene.perturbed(k, 0.02, 3.0);
        world_seed = k;
    }
    std::fs::create_dir_all(&t.out)
        .with_context(|| format!("cannot create {}", t.out.display()))?;
    if t.out.join("journal.mhj").exists() {
        bail!(
            "{} holds an earlier run's journal; use another directory",
            t.out.display()
        );
    }
    let catalog = scene.catalog();
    let plan = Plan {
        run: t.run_id.clone().unwrap_or_else(run_id),
        dir: t.out.clone(),
        manifest: p.manifest.clone(),
        program_path: p.program_path.clone(),
        program: p.program.clone(),
        scene,
        catalog,
        world_seed,
        timeout: t.timeout,
    };
    let (_, hash) = read_program(&p.program_path)?;
    let started = Instant::now();
    let mut sup = Supervisor::launch(plan)?;
    if let Some(flag) = &t.interrupt {
        sup.stop_on(flag.clone());
    }
    let end = sup.run_until_done(during);
    // Even when the loop failed, everything is stopped and a result written.
    let end = end.unwrap_or_else(|e| End::MasterGaveUp(format!("could not be supervised: {e:#}")));
    sup.shutdown(&end);
    let wall_s = started.elapsed().as_secs_f64();
    let result = assemble_result(&sup, &hash, &end, wall_s);
    manyhands_shared::fsutil::write_atomic(
        &t.out.join("result.json"),
        serde_json::to_string_pretty(&result)?.as_bytes(),
    )?;
    let success = result["success"].as_bool().unwrap_or(false);
    Ok(Outcome {
        result,
        success,
        end,
    })
}

/// The program's robots as a result lists them.
pub fn robots_json(program: &FleetProgram) -> Value {
    program
        .robots
        .iter()
        .map(|r| json!({"id": r.id, "type": r.robot_type, "role": r.role}))
        .collect()
}

fn assemble_result(sup: &Supervisor, hash: &ProgramHash, end: &End, wall_s: f64) -> Value {
    let dir = &sup.plan.dir;
    let program = &sup.plan.program;
    let world: Value = std::fs::read(dir.join("world").join("world-result.json"))
        .ok()
        .and_then(|b| serde_json::from_slice(&b).ok())
        .unwrap_or(json!({"error": "the world wrote no result"}));
    let (journal, journal_error) = match from_journal(&dir.join("journal.mhj"), program) {
        Ok(j) => (j, None),
        Err(e) => (Default::default(), Some(format!("{e:#}"))),
    };
    let completed = journal.closed.as_ref().map(|c| c.0);
    let not_fired = sup.faults_not_fired();
    let success = world["success"].as_bool().unwrap_or(false)
        && completed == Some(true)
        && not_fired.is_empty();
    // What ended the run, truly: the master's own closing when it had the last
    // word, else what the launcher saw (the master may not have closed at all).
    let closed_reason = match (end, &journal.closed) {
        (End::MasterDone(_), Some(c)) => c.1.clone(),
        (_, Some(c)) if c.1 == end.reason() => c.1.clone(),
        (_, Some(c)) => format!("{} ({})", end.reason(), c.1),
        (_, None) => end.reason(),
    };
    let mut faults = sup.process_faults.clone();
    faults.extend(journal.faults.iter().cloned());
    let ids: Vec<(String, String)> = program
        .robots
        .iter()
        .zip(&program.machines)
        .map(|(r, m)| {
            let last = m.states.last().map(|s| s.name.clone()).unwrap_or_default();
            (r.id.clone(), last)
        })
        .collect();
    let why = crate::result::why_failed(
        &world,
        completed,
        &closed_reason,
        &not_fired,
        &journal.states,
        &ids,
    );
    json!({
        "task": program.task,
        "program_hash": hash.to_hex(),
        "run_id": sup.plan.run,
        "success": success,
        "world_success": world["success"],
        "program_completed": completed,
        "closed_reason": closed_reason,
        "why": why,
        "ended": end.json(),
        "faults_not_fired": not_fired,
        "sim_time_s": world["timing"]["sim_s"],
        "wall_time_s": wall_s,
        "security": sup.state()["security"]["mode"],
        "robots": robots_json(program),
        "states": journal.states,
        "authorizations": journal.authorizations,
        "holds": journal.holds,
        "holding": journal.holding,
        "faults": faults,
        "handovers": journal.handovers,
        "supervisor": sup.events,
        "resources": sup.usage(),
        "leftovers_removed": sup.leftovers,
        "journal": {"records": journal.records, "sequence_ok": journal.sequence_ok, "torn": journal.torn, "masters": journal.masters, "closed": journal.closed, "error": journal_error},
        "world": world,
    })
}
