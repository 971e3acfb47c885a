//! Teach once, run first time: the states `teacher segment` proposes, given only
//! the person's two answers — no corrections — compile to a program that does the
//! task in the world, for every paper task, over seeds, both glove noise levels and
//! the trials' placement perturbation (±2 cm, ±3°).
//!
//! In process (`fleet sim`'s path: the master's core, the agents' control, the
//! world, lockstep): the suite's sweep is bounded; the 50-seed figures are in the
//! README. As processes: one seed per task through `fleet run DIR`.

use std::sync::Arc;

use manyhands_deploy::inproc;
use manyhands_deploy::paper::compile_teaching;
use manyhands_shared::PaperTask;
use manyhands_shared::catalog::Catalog;
use manyhands_shared::teaching::StatesFile;
use manyhands_teacher::demo::assemble;
use manyhands_teacher::segment::propose;
use manyhands_teacher::synth::noise::Noise;
use manyhands_teacher::synth::tasks::script;
use manyhands_teacher::synth::{
    DEFAULT_NOISE, MAX_NOISE, SynthOptions, Synthesized, render_task, synthesize,
};
use manyhands_world::Scene;

/// Seeds per task and noise level in the suite; `MANYHANDS_TEACH_ONCE_SEEDS`
/// asks for more (the README's figures are taken at 50).
const SEEDS: u64 = 20;
/// The share of runs per task that must succeed.
const AT_LEAST: f64 = 0.95;

fn seeds() -> u64 {
    std::env::var("MANYHANDS_TEACH_ONCE_SEEDS")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(SEEDS)
}
/// At most this many robot ticks per run (120 s of robot time).
const MAX_TICKS: u64 = 12_000;

/// What the person hands the teacher: the proposal and the two answers.
fn proposal_of(s: &Synthesized) -> StatesFile {
    let data = assemble(s.log.clone(), Some(s.frames.clone()));
    let mut p = propose(&data);
    p.flipped = s.states.flipped;
    p.slipped = s.states.slipped;
    p
}

/// Which states the person hands over.
#[derive(Debug, Clone, Copy, PartialEq)]
enum Taught {
    /// `teacher segment`'s, with the two answers.
    Proposal,
    /// The hand-made ones (the synthesised ground truth), for comparison.
    HandMade,
}

/// Runs `task` taught at `seed` and `noise`; `Ok(())` when the world's predicate
/// holds and every robot finished, else what happened.
fn taught_once(task: PaperTask, seed: u64, noise: f64, taught: Taught) -> Result<(), String> {
    let s = synthesize(SynthOptions { task, seed, noise }).map_err(|e| e.to_string())?;
    run_taught(task, &s, seed, taught)
}

/// Runs the synthesised demonstration `s` of `task` taught as `taught`, in the
/// task's scene perturbed by `seed`.
fn run_taught(task: PaperTask, s: &Synthesized, seed: u64, taught: Taught) -> Result<(), String> {
    let data = assemble(s.log.clone(), Some(s.frames.clone()));
    let states = match taught {
        Taught::Proposal => proposal_of(s),
        Taught::HandMade => s.states.clone(),
    };
    let program = compile_teaching(
        task.as_str(),
        &data,
        &states,
        "the proposal",
        &Catalog::paper_default(),
    )
    .map_err(|e| format!("does not compile: {e:#}"))?;
    let scene = Scene::paper(task, false).perturbed(seed, 0.02, 3.0);
    let (o, _) = inproc::run(Arc::new(program), scene, seed, 1.0, MAX_TICKS)
        .map_err(|e| format!("does not run: {e:#}"))?;
    if o.success && o.complete {
        return Ok(());
    }
    let d = &o.success_detail;
    Err(format!(
        "success {} complete {} dropped {} faults {:?}; at the end {:?}; max tilt {:.1}° clearance {:.3} m hinge {:.1}°",
        o.success,
        o.complete,
        o.dropped,
        o.faults,
        d.last,
        d.max_tilt_deg,
        d.max_clearance_m,
        d.max_hinge_deg
    ))
}

#[test]
fn proposals_alone_do_every_paper_task_in_the_world() {
    let seeds = seeds();
    let mut failed = Vec::new();
    let mut short = Vec::new();
    let mut table = Vec::new();
    for task in PaperTask::ALL {
        let mut task_ok = 0;
        for noise in [DEFAULT_NOISE, MAX_NOISE] {
            let mut ok = 0;
            for seed in 1..=seeds {
                match taught_once(task, seed, noise, Taught::Proposal) {
                    Ok(()) => ok += 1,
                    Err(e) => {
                        let truth = match taught_once(task, seed, noise, Taught::HandMade) {
                            Ok(()) => "succeeds".to_string(),
                            Err(e) => format!("fails too: {e}"),
                        };
                        failed.push(format!(
                            "{task} noise {noise} seed {seed}: {e}\n  (the hand-made states {truth})"
                        ))
                    }
                }
            }
            task_ok += ok;
            table.push(format!("{task} noise {noise}: {ok}/{seeds}"));
        }
        if (task_ok as f64) < AT_LEAST * (2 * seeds) as f64 {
            short.push(format!("{task}: {task_ok}/{}", 2 * seeds));
        }
    }
    eprintln!("{}\nfailed:\n{}", table.join("\n"), failed.join("\n"));
    // The runs are deterministic (seeded): a task under the bar is a regression.
    assert!(
        short.is_empty(),
        "tasks under {:.0} %: {}\n{}\nfailed:\n{}",
        AT_LEAST * 100.0,
        short.join(", "),
        table.join("\n"),
        failed.join("\n")
    );
}

/// Seeds per demonstration of [`other_demonstrations`].
const OTHER_SEEDS: u64 = 5;

/// Demonstrations other than the paper's four, by name: each task done briskly
/// (0.75 of its time) and slowly (1.5), and the one-hand tasks done by the left
/// hand (the right resting).
fn other_demonstrations() -> Vec<(
    String,
    PaperTask,
    manyhands_teacher::synth::tasks::TaskScript,
)> {
    let mut v = Vec::new();
    for task in PaperTask::ALL {
        for factor in [0.75, 1.5] {
            v.push((
                format!("{task} ×{factor} time"),
                task,
                script(task).stretched(factor),
            ));
        }
    }
    for task in [PaperTask::Task1, PaperTask::Task3] {
        v.push((
            format!("{task} by the left hand"),
            task,
            script(task).mirrored(),
        ));
    }
    v
}

#[test]
fn proposals_alone_do_demonstrations_other_than_the_papers() {
    let mut failed = Vec::new();
    let mut table = Vec::new();
    let mut short = Vec::new();
    for (name, task, ts) in other_demonstrations() {
        let mut ok = 0;
        for seed in 1..=OTHER_SEEDS {
            let s = render_task(
                &ts,
                seed.wrapping_mul(7919) ^ task as u64,
                Noise::glove(DEFAULT_NOISE),
            );
            match run_taught(task, &s, seed, Taught::Proposal) {
                Ok(()) => ok += 1,
                Err(e) => failed.push(format!("{name} seed {seed}: {e}")),
            }
        }
        table.push(format!("{name}: {ok}/{OTHER_SEEDS}"));
        if (ok as f64) < AT_LEAST * OTHER_SEEDS as f64 {
            short.push(name);
        }
    }
    eprintln!("{}\nfailed:\n{}", table.join("\n"), failed.join("\n"));
    assert!(
        short.is_empty(),
        "under {:.0} %: {}\n{}\nfailed:\n{}",
        AT_LEAST * 100.0,
        short.join(", "),
        table.join("\n"),
        failed.join("\n")
    );
}

/// Seeds per task as processes in the suite; `MANYHANDS_TEACH_ONCE_PROCESS_SEEDS`
/// asks for more (the README's figure is taken at 5).
const PROCESS_SEEDS: u64 = 2;

/// The whole path a person takes at the command line, as processes: `teacher
/// synth`, `teacher segment` into the demonstration's `states.toml`, the two
/// answers written into it, then `fleet run DIR` — real world, master and agents
/// over loopback zenoh with TLS and iceoryx2.
#[test]
fn proposals_alone_run_as_processes() {
    use manyhands_tests::{assert_clean, fleet, fleet_lock, free_port, read_json, run_id, teacher};
    use std::time::Duration;
    let seeds = std::env::var("MANYHANDS_TEACH_ONCE_PROCESS_SEEDS")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(PROCESS_SEEDS);
    let mut failed = Vec::new();
    for task in PaperTask::ALL {
        for seed in 2..2 + seeds {
            let _guard = fleet_lock();
            let tmp = tempfile::tempdir().expect("temp dir");
            let demo = tmp.path().join("demo");
            let d = demo.to_str().expect("utf-8 path");
            let seed_s = seed.to_string();
            teacher(&[
                "synth",
                "--task",
                task.as_str(),
                "--seed",
                &seed_s,
                "--out",
                d,
            ])
            .assert_success();
            let truth = std::fs::read_to_string(demo.join("states.toml")).expect("states");
            let states = demo.join("states.toml");
            teacher(&["segment", d, "--out", states.to_str().expect("utf-8 path")])
                .assert_success();
            // The person's two answers, as the studio writes them.
            let answer = |k: &str| {
                truth
                    .lines()
                    .find(|l| l.starts_with(k))
                    .expect("the synthesised states answer both questions")
                    .to_string()
            };
            let proposed = std::fs::read_to_string(&states).expect("proposal");
            std::fs::write(
                &states,
                format!("{}\n{}\n{proposed}", answer("flipped"), answer("slipped")),
            )
            .expect("answers");
            let out = tmp.path().join("run");
            let run = run_id(task.as_str());
            let port = free_port().to_string();
            let o = fleet(
                &[
                    "run",
                    d,
                    "--scene",
                    task.as_str(),
                    "--json",
                    "--out",
                    out.to_str().expect("utf-8 path"),
                    "--run-id",
                    &run,
                    "--port",
                    &port,
                    "--timeout-s",
                    "240",
                ],
                Duration::from_secs(300),
            );
            let r = read_json(&out.join("result.json"));
            if !(o.status.success() && r["success"] == true) {
                failed.push(format!("{task} seed {seed}: {}", r["why"]));
            }
            assert_clean(&run);
        }
    }
    assert!(failed.is_empty(), "{}", failed.join("\n"));
}
