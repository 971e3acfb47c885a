//! `fleet run TASK`: a task end to end as separate processes on this machine, once
//! or as seeded, perturbed trials; the README's main command.

use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Duration;

use anyhow::{Result, bail};
use serde_json::{Value, json};

use manyhands_shared::runtime::{ClockMode, OnLoss};

use crate::manifest::{Manifest, Restart, RestartWhen};
use crate::progress::Progress;
use crate::run::{Outcome, Prepared, Trial, prepare, run_trial};

/// Arguments of `fleet run`.
#[derive(Debug, clap::Args)]
pub struct RunArgs {
    /// task1 … task4, or a directory with glove.csv, frames.csv and states.toml.
    task: String,
    /// Seed of the synthesised demonstration (and of the world's sensor noise).
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// Run this many seeded trials, each with the placement perturbed (±2 cm, ±3°)
    /// and its own sensor noise, and report the success ratio.
    #[arg(long)]
    trials: Option<u64>,
    /// Print the result as JSON.
    #[arg(long)]
    json: bool,
    /// The run directory (default: runs/TASK-SEED, made unique).
    #[arg(long)]
    out: Option<PathBuf>,
    /// The scene: task1 … task4 or a scene file (default: the paper task's, or the
    /// demonstration directory's scene.toml).
    #[arg(long)]
    scene: Option<String>,
    /// The robot catalog (default: the paper's Table 2).
    #[arg(long)]
    catalog: Option<PathBuf>,
    /// Add the scene's spare robots (a lost robot's work can move to them).
    #[arg(long)]
    spares: bool,
    /// What the master does when a robot is lost.
    #[arg(long, default_value = "recover", value_parser = ["recover", "reassign", "restart", "abort"])]
    on_loss: String,
    /// Restart crashed agents (and the master) up to this many times each.
    #[arg(long, default_value_t = 0)]
    restarts: u32,
    /// Run in real time at this factor instead of lockstep.
    #[arg(long, value_parser = crate::cli::real_time_factor)]
    realtime: Option<f64>,
    /// Stay deterministic (lockstep) but run no faster than this real-time factor.
    #[arg(long, conflicts_with = "realtime", value_parser = crate::cli::real_time_factor)]
    pace: Option<f64>,
    /// Longest wall time of one trial, seconds.
    #[arg(long, default_value_t = 300.0, value_parser = crate::cli::wall_seconds)]
    timeout_s: f64,
    /// The run's id (zenoh keys, iceoryx2 prefix); generated when absent. Trials
    /// append `-K`.
    #[arg(long)]
    run_id: Option<String>,
    /// The master's port on 127.0.0.1 (a free one when absent). Trial K uses PORT+K.
    #[arg(long)]
    port: Option<u16>,
    /// Plain TCP on the fleet bus, no certificates or access control (warns).
    #[arg(long)]
    insecure: bool,
}

/// A run directory: the given one must not hold an earlier run (its journal would be
/// resumed); the default one is made unique.
pub fn run_dir(out: Option<PathBuf>, task: &str, seed: u64) -> Result<PathBuf> {
    if let Some(dir) = out {
        if dir.join("journal.mhj").exists() || dir.join("trial-0").exists() {
            bail!(
                "{} holds an earlier run; give another --out or remove it",
                dir.display()
            );
        }
        return Ok(dir);
    }
    let name = Path::new(task)
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_else(|| task.to_string());
    let base = PathBuf::from("runs").join(format!("{name}-{seed}"));
    let mut dir = base.clone();
    let mut n = 1;
    while dir.exists() {
        n += 1;
        dir = PathBuf::from(format!("{}.{n}", base.display()));
    }
    Ok(dir)
}

/// Points `runs/current` at `dir`, for `fleet status` and friends. Only runs
/// placed under `runs/` (no `--out`) are marked: a run put elsewhere on purpose
/// leaves the working directory alone.
pub fn mark_current(dir: &Path) {
    if !dir.starts_with("runs") {
        return;
    }
    let link = PathBuf::from("runs").join("current");
    if std::fs::create_dir_all("runs").is_ok()
        && let Ok(abs) = std::fs::canonicalize(dir)
    {
        let _ = std::fs::remove_file(&link);
        let _ = std::os::unix::fs::symlink(abs, &link);
    }
}

fn manifest_of(a: &RunArgs) -> Result<Manifest> {
    let mut m = Manifest::for_task("task1", &[]);
    m.task = None;
    match a.task.parse::<manyhands_shared::PaperTask>() {
        Ok(_) => m.task = Some(a.task.clone()),
        Err(_) => {
            let d = PathBuf::from(&a.task);
            if !d.is_dir() {
                bail!(
                    "{}: not a paper task (task1 … task4) and not a demonstration directory",
                    a.task
                );
            }
            if a.scene.is_none() && !d.join("scene.toml").exists() {
                bail!(
                    "{}: this demonstration has no scene.toml: give --scene (task1 … task4 \
                     for a paper scene, or a scene file; docs/formats.md §7), or put a \
                     scene.toml in {}",
                    a.task,
                    d.display()
                );
            }
            m.demo = Some(d);
        }
    }
    m.seed = a.seed;
    m.scene = a.scene.clone();
    m.catalog = a.catalog.clone();
    m.on_loss = OnLoss::parse(&a.on_loss).map_err(anyhow::Error::msg)?;
    if let Some(r) = a.realtime {
        m.clock = ClockMode::Realtime;
        m.rtf = r;
    } else if let Some(r) = a.pace {
        m.clock = ClockMode::Paced;
        m.rtf = r;
    }
    if let Some(p) = a.port {
        m.master.port = p;
    }
    if a.insecure {
        m.security = crate::manifest::BusSecurity::None;
    }
    if a.restarts > 0 {
        m.master.restart = Restart {
            policy: RestartWhen::OnFailure,
            max: a.restarts,
            backoff_ms: 300,
        };
    }
    m.check().map_err(anyhow::Error::msg)?;
    Ok(m)
}

/// Runs `fleet run`; with `--json`, a result is printed whatever happens.
pub fn run(a: RunArgs) -> Result<ExitCode> {
    let json = a.json;
    or_json_failure(json, run_inner(a))
}

/// With `--json`, an error before or outside a run is printed as a result too: a
/// JSON object that says it failed and why (exit status non-zero).
pub fn or_json_failure(json: bool, r: Result<ExitCode>) -> Result<ExitCode> {
    match r {
        Err(e) if json => {
            let v = json!({"success": false, "ended": {"by": "refused", "why": format!("{e:#}")}});
            println!("{}", serde_json::to_string_pretty(&v)?);
            eprintln!("fleet: error: {e:#}");
            Ok(ExitCode::FAILURE)
        }
        other => other,
    }
}

fn run_inner(a: RunArgs) -> Result<ExitCode> {
    if let Some(id) = &a.run_id {
        manyhands_shared::keys::check_name("--run-id", id).map_err(anyhow::Error::msg)?;
    }
    let dir = run_dir(a.out.clone(), &a.task, a.seed)?;
    let made = !dir.exists();
    let mut manifest = manifest_of(&a)?;
    let restart = if a.restarts > 0 {
        Restart {
            policy: RestartWhen::OnFailure,
            max: a.restarts,
            backoff_ms: 200,
        }
    } else {
        Restart::default()
    };
    manifest.robot.clear();
    let mut prepared = prepare(manifest, &dir, a.spares)?;
    for r in &mut prepared.manifest.robot {
        r.restart = restart;
    }
    crate::cli::log_into(&dir);
    announce(&prepared);
    let timeout = Duration::from_secs_f64(a.timeout_s);
    let interrupt = interrupt_flag()?;
    let Some(trials) = a.trials else {
        let trial = Trial {
            out: dir.clone(),
            perturb: None,
            run_id: a.run_id.clone(),
            timeout,
            interrupt: Some(interrupt.clone()),
        };
        let o = run_for_person(&prepared, &trial, &a.task, made, None)?;
        if a.json {
            println!("{}", serde_json::to_string_pretty(&o.result)?);
        } else {
            print_result(&o.result, &dir);
        }
        return Ok(exit_of(&o));
    };
    mark_current(&dir);
    let mut progress = Progress::new(&a.task, trials);
    let mut rows = Vec::new();
    let mut ok = 0;
    for k in 0..trials {
        let mut p = prepared.clone();
        if let Some(port) = a.port {
            p.manifest.master.port = port.saturating_add(k as u16);
        }
        if interrupt.load(Ordering::Relaxed) {
            progress.println(&format!("stopped by the operator before trial {k}"));
            break;
        }
        let trial = Trial {
            out: dir.join(format!("trial-{k}")),
            perturb: Some(k),
            run_id: a.run_id.as_ref().map(|r| format!("{r}-{k}")),
            timeout,
            interrupt: Some(interrupt.clone()),
        };
        let (success, note) = match run_trial(&p, &trial, |_| Ok(())) {
            Ok(o) => (
                o.success,
                o.result["closed_reason"].as_str().unwrap_or("").to_string(),
            ),
            Err(e) => (false, format!("{e:#}")),
        };

        ok += u64::from(success);
        if !success {
            progress.println(&format!(
                "trial {k} failed: {note} (see {})",
                trial.out.display()
            ));
        }
        progress.step(&format!("{ok} succeeded"));
        rows.push(json!({"trial": k, "success": success, "dir": trial.out, "note": note}));
    }
    progress.finish();
    let ratio = ok as f64 / trials.max(1) as f64;
    let summary = json!({"task": a.task, "trials": trials, "succeeded": ok, "success_ratio": ratio, "runs": rows});
    manyhands_shared::fsutil::write_atomic(
        &dir.join("trials.json"),
        serde_json::to_string_pretty(&summary)?.as_bytes(),
    )?;
    if a.json {
        println!("{}", serde_json::to_string_pretty(&summary)?);
    } else {
        println!(
            "{}: {ok}/{trials} trials succeeded ({:.0} %); run directory {}",
            a.task,
            ratio * 100.0,
            dir.display()
        );
    }
    if interrupt.load(Ordering::Relaxed) {
        let sig =
            manyhands_telemetry::signals::received().unwrap_or(nix::sys::signal::Signal::SIGTERM);
        return Ok(ExitCode::from(manyhands_telemetry::signals::exit_status(
            sig,
        )));
    }
    Ok(if ok == trials {
        ExitCode::SUCCESS
    } else {
        ExitCode::FAILURE
    })
}

/// What the teacher decided and where the program went: the rules in the log
/// (and on stderr with -v), one line for people unless -q.
pub fn announce(p: &Prepared) {
    let program = &p.program;
    for line in &program.explanation {
        tracing::info!(task = %program.task.name, "teacher: {line}");
    }
    let (_, hash) = manyhands_shared::program::encode_program(program);
    let robots: Vec<String> = program
        .robots
        .iter()
        .map(|r| format!("{} ({} robot, {})", r.id, r.robot_type, r.role))
        .collect();
    tracing::info!(task = %program.task.name, program = %hash.short(), path = %p.program_path.display(), "program compiled");
    if !crate::cli::quiet() {
        eprintln!(
            "{}: program {} for {} in {}",
            program.task.name,
            hash.short(),
            robots.join(", "),
            p.program_path.display()
        );
    }
}

/// Runs one trial with a spinner on the terminal saying what the supervisor last
/// did; the supervisor's events are logged as they come. `up` is called once, when
/// the fleet is up (the supervisor's loop has started).
pub fn run_watched(p: &Prepared, trial: &Trial, what: &str, up: impl FnOnce()) -> Result<Outcome> {
    let progress = Progress::spinner(what);
    let mut seen = 0;
    let mut up = Some(up);
    let o = run_trial(p, trial, |sup| {
        if let Some(f) = up.take() {
            f();
        }
        if sup.events.len() > seen {
            seen = sup.events.len();
            if let Some(e) = sup.events.last() {
                progress.note(&format!("— {}", event_words(e)));
            }
        }
        Ok(())
    });
    progress.finish();
    o
}

/// The operator's stop: SIGINT (Ctrl-C) and SIGTERM set the returned flag, which
/// the supervisor reads as an operator's stop (a second one hurries it).
pub fn interrupt_flag() -> Result<Arc<AtomicBool>> {
    let flag = Arc::new(AtomicBool::new(false));
    manyhands_telemetry::signals::install(flag.clone()).map_err(anyhow::Error::msg)?;
    Ok(flag)
}

/// Runs a prepared fleet for a person at a terminal: `runs/current` is moved to
/// `dir` and `notice` printed only once the fleet is up; a start refused before
/// that removes `dir` when this command made it (`made`), so a refused start
/// leaves nothing behind and moves nothing.
pub fn run_for_person(
    p: &Prepared,
    trial: &Trial,
    what: &str,
    made: bool,
    notice: Option<String>,
) -> Result<Outcome> {
    let dir = trial.out.clone();
    let launched = std::cell::Cell::new(false);
    let r = run_watched(p, trial, what, || {
        launched.set(true);
        mark_current(&dir);
        if let Some(n) = &notice
            && !crate::cli::quiet()
        {
            eprintln!("{n}");
        }
    });
    if r.is_err() && !launched.get() && made {
        let _ = std::fs::remove_dir_all(&dir);
    }
    r
}

/// The exit status of a finished run: success, failure, or the operator's signal
/// (130 for Ctrl-C, 143 for SIGTERM), said in words too.
pub fn exit_of(o: &Outcome) -> ExitCode {
    if let Some(code) = o.end.exit_status() {
        let hurried = o.result["supervisor"]
            .as_array()
            .into_iter()
            .flatten()
            .any(|e| e["event"] == "hurried");
        if hurried {
            eprintln!(
                "fleet: a second signal: every process was killed without waiting; the \
                 world's recording and the journal end where they were cut, and the run's \
                 shared memory was removed"
            );
        }
        return ExitCode::from(code);
    }
    if o.success {
        ExitCode::SUCCESS
    } else {
        ExitCode::FAILURE
    }
}

/// Prints a run's result for people: the verdict, the states in the order they
/// began (robot time), the faults, what the supervisor did in sentences, and how to
/// draw the timeline.
pub fn print_result(r: &Value, dir: &Path) {
    let verdict = if r["success"].as_bool() == Some(true) {
        "success"
    } else {
        "FAILED"
    };
    println!(
        "{}: {verdict} — {:.1} s simulated, {:.1} s wall; {}",
        r["task"]["name"].as_str().unwrap_or("?"),
        r["sim_time_s"].as_f64().unwrap_or(f64::NAN),
        r["wall_time_s"].as_f64().unwrap_or(f64::NAN),
        r["closed_reason"]
            .as_str()
            .unwrap_or("the master did not close the run"),
    );
    if let Some(why) = r["why"].as_str() {
        println!("  why: {why}");
    }
    let mut states: Vec<&Value> = r["states"].as_array().into_iter().flatten().collect();
    // Robots that start together (a joint start) in one order every run.
    states.sort_by(|a, b| {
        let key = |s: &Value| {
            (
                s["start_s"].as_f64().unwrap_or(f64::MAX),
                s["robot"].as_str().unwrap_or("").to_string(),
            )
        };
        let (ka, kb) = (key(a), key(b));
        ka.0.total_cmp(&kb.0).then_with(|| ka.1.cmp(&kb.1))
    });
    for s in states {
        println!(
            "  {:<10} {:<26} {:>7.2} – {}",
            s["robot"].as_str().unwrap_or("?"),
            s["state"].as_str().unwrap_or("?"),
            s["start_s"].as_f64().unwrap_or(f64::NAN),
            s["end_s"]
                .as_f64()
                .map(|x| format!("{x:.2} s"))
                .unwrap_or_else(|| "—".into()),
        );
    }
    for f in r["faults"].as_array().into_iter().flatten() {
        println!("  fault: {}", f.as_str().unwrap_or("?"));
    }
    for e in r["supervisor"].as_array().into_iter().flatten() {
        let at = match e["robot_s"].as_f64() {
            Some(t) => format!("at {t:.2} s robot time"),
            None => format!("at {:.2} s wall time", e["t_s"].as_f64().unwrap_or(0.0)),
        };
        println!("  {at}: {}", event_words(e));
    }
    println!("run directory: {}", dir.display());
    println!(
        "timeline: `fleet timeline {}` draws who waited for whom",
        dir.display()
    );
}

/// A supervisor's event in words.
pub fn event_words(e: &Value) -> String {
    let d = &e["detail"];
    let s = |k: &str| d[k].as_str().unwrap_or("?").to_string();
    match e["event"].as_str().unwrap_or("?") {
        "exited" => match d["restart"].as_u64() {
            Some(n) => format!(
                "{} {}; restarting it in {} ms (restart {n})",
                s("process"),
                s("exit"),
                d["restart_in_ms"]
            ),
            None => format!("{} {}; not restarted", s("process"), s("exit")),
        },
        "restarted" => format!("{} restarted (restart {})", s("process"), d["restart"]),
        "killed" => format!("{} {}", s("process"), s("why")),
        "signalled" => format!(
            "sent {} to {} ({}{})",
            s("signal"),
            s("process"),
            s("origin"),
            d["in_state"]
                .as_str()
                .map(|st| format!(", in {st}"))
                .unwrap_or_default()
        ),
        "continued" => format!("{} continued (SIGCONT)", s("process")),
        "partitioned" => format!(
            "cut {} off the bus for {} s ({})",
            s("robot"),
            d["for_s"],
            s("origin")
        ),
        "healed" => format!("{}'s link back", s("robot")),
        "hurried" => s("why"),
        other => format!("{other} {d}"),
    }
}
