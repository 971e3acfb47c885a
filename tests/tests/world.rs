//! The simulated world as its own process, driven through iceoryx2 by scripted
//! controllers (`robot-agent script`, no master) and, for bad commands, by this test
//! acting as a controller: grip, lift and carry; a parallel gripper's grip; an
//! underpowered grip that lets the object go; a killed controller whose robot holds;
//! determinism; bad scenes and bad commands; a normal run's recording and a killed
//! world's. The world's clock and breakpoints are in `world_clock.rs`.

use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

use serde_json::{Value, json};

use manyhands_basic_nodes::ControllerNodes;
use manyhands_basic_nodes::clock::WorldClock;
use manyhands_basic_nodes::config::node;
use manyhands_basic_nodes::payload::{
    Answer, BaseCommand, Commands, GripperCommand, LiftCommand, answer_flags, gripper_mode,
    hold_reason, lift_mode,
};
use manyhands_basic_nodes::services::drain;
use manyhands_tests::world::{
    Sim, approach_and_grip, csv_column, csv_ticks, grips, read_mcap, scale_lifting_states, state,
    step,
};
use manyhands_tests::{ChildGuard, assert_clean, bin, read_json, run, run_id, wait_for};

/// Task 3's scale on its table, gripped by both lift robots and lifted 10 cm.
fn lift_the_scale(name: &str, extra: &[&str]) -> (Value, PathBuf, tempfile::TempDir) {
    let states = scale_lifting_states();
    let sim = Sim::start(
        name,
        &["--task", "task3"],
        extra,
        &[("lift-1", 0.20, states.clone()), ("lift-2", 0.20, states)],
    );
    sim.finish()
}

#[test]
fn two_lift_robots_grip_lift_and_hold_the_scale() {
    let (r, out, _dir) = lift_the_scale("lift", &[]);
    for robot in ["lift-1", "lift-2"] {
        let g = grips(&r, robot, "gripped");
        assert_eq!(g.len(), 1, "{robot} gripped once: {:#}", r["grip_events"]);
        assert!(grips(&r, robot, "slipped").is_empty(), "{robot} held on");
    }
    assert_eq!(
        r["success"], true,
        "the scale is clear of the table and level: {:#}",
        r["predicate"]
    );
    assert!(
        r["predicate"]["max_clearance_m"]
            .as_f64()
            .expect("clearance")
            > 0.05
    );
    assert_eq!(r["dropped"], false);
    for f in ["world.mcap", "world.csv", "trajectories.svg", "scene.toml"] {
        assert!(out.join(f).exists(), "the world wrote {f}");
    }
    a_finished_recording(&out, r["timing"]["ticks"].as_u64().expect("ticks"));
}

/// A normal run's recording: an indexed MCAP (summary, footer, metadata) whose
/// `/tf` and `/world` carry every second tick, and a CSV row per tick.
fn a_finished_recording(out: &Path, ticks: u64) {
    let v = read_mcap(&out.join("world.mcap"), false);
    assert_eq!(v["complete"], true, "{v}");
    let every_second = ticks.div_ceil(2);
    for (topic, n, schema) in [
        ("/scene", 1, "foxglove.SceneUpdate"),
        ("/tf", every_second, "foxglove.FrameTransforms"),
        ("/world", every_second, "manyhands.WorldTick"),
    ] {
        assert_eq!(v["counts"][topic], n, "{topic}: {v}");
        assert_eq!(v["statistics"][topic], n, "{topic}: the summary agrees");
        assert_eq!(v["schemas"][topic]["schema"], schema);
        assert_eq!(v["schemas"][topic]["message_encoding"], "json");
    }
    assert!(v["chunks"].as_u64() > Some(1), "written in chunks: {v}");
    assert_eq!(v["metadata"], json!(["manyhands.world"]));
    let streamed = read_mcap(&out.join("world.mcap"), true);
    assert_eq!(streamed["complete"], true, "a stream read finds the footer");
    assert_eq!(streamed["counts"], v["counts"]);
    let rows = csv_ticks(&out.join("world.csv"));
    assert_eq!(rows, (0..ticks).collect::<Vec<u64>>(), "a CSV row per tick");
}

#[test]
fn a_killed_world_leaves_its_recording_readable_up_to_its_death() {
    let states = scale_lifting_states();
    let mut sim = Sim::start(
        "wkill",
        &["--task", "task3"],
        &["--clock", "paced", "--rtf", "2"],
        &[("lift-1", 0.20, states.clone()), ("lift-2", 0.20, states)],
    );
    let csv = sim.out().join("world.csv");
    let clock = WorldClock::open(&sim.run).expect("the world's clock");
    let seen = wait_for(
        Duration::from_secs(60),
        "the world to have recorded 2.5 s",
        || csv_ticks(&csv).last().copied().filter(|&t| t >= 250),
    );
    let (death_tick, _) = clock.now().expect("clock").expect("the world's time");
    let _ = sim.world.child().kill();
    let status = sim.world.wait_timeout(Duration::from_secs(10));
    assert_eq!(
        std::os::unix::process::ExitStatusExt::signal(&status),
        Some(9),
        "the world was killed"
    );
    sim.stop_scripts();
    let out = sim.out();
    assert!(
        !out.join("world-result.json").exists(),
        "a killed world wrote no result"
    );

    let v = read_mcap(&out.join("world.mcap"), true);
    assert_eq!(v["complete"], false, "no footer: {v}");
    assert_eq!(v["counts"]["/scene"], 1, "the scene is there: {v}");
    assert_eq!(v["schemas"]["/world"]["schema"], "manyhands.WorldTick");
    let last_ns = v["last_log_time_ns"]["/world"]
        .as_u64()
        .expect("a /world message");
    let mcap_tick = (last_ns as f64 / 1e7).round() as u64;
    assert!(
        mcap_tick + 1 >= seen,
        "the MCAP reaches the last row seen before the kill: tick {mcap_tick} < {seen}"
    );
    assert_eq!(
        v["counts"]["/world"],
        mcap_tick / 2 + 1,
        "every second tick, none lost"
    );
    assert!(
        mcap_tick + 2 * FLUSH_EVERY_TICKS >= death_tick,
        "the MCAP reaches within two flushes of the world's time at the kill: {mcap_tick} vs {death_tick}"
    );
    let rows = csv_ticks(&csv);
    assert_eq!(
        rows,
        (0..rows.len() as u64).collect::<Vec<u64>>(),
        "the CSV's rows are whole and in order"
    );
    let csv_tick = *rows.last().expect("rows");
    assert!(
        csv_tick >= seen,
        "the CSV kept what it had: {csv_tick} < {seen}"
    );
    assert!(
        csv_tick.abs_diff(mcap_tick) <= FLUSH_EVERY_TICKS + 1,
        "the CSV and the MCAP end within a flush of each other: {csv_tick} vs {mcap_tick}"
    );
    eprintln!(
        "killed at tick {death_tick} (last row seen {seen}); recorded: MCAP {mcap_tick}, CSV {csv_tick}"
    );
    drop(clock);
    // The world could not clean up after itself; the supervisor's part.
    manyhands_basic_nodes::config::remove_run(&sim.run).expect("cleanup");
    assert_clean(&sim.run);
}

/// The world's flush interval (`manyhands_world::record::FLUSH_EVERY_TICKS`).
const FLUSH_EVERY_TICKS: u64 = 50;

#[test]
fn lockstep_runs_with_the_same_seed_and_commands_repeat_exactly() {
    let (a, _, _d1) = lift_the_scale("det1", &["--seed", "7"]);
    let (b, _, _d2) = lift_the_scale("det2", &["--seed", "7"]);
    assert_eq!(
        a["digest"], b["digest"],
        "same seed, same commands, same trajectories"
    );
    let (c, _, _d3) = lift_the_scale("det3", &["--seed", "8"]);
    assert_ne!(
        a["digest"], c["digest"],
        "another seed gives other sensor noise"
    );
}

#[test]
fn an_underpowered_grip_lets_the_scale_go() {
    // The catalog's lift robot squeezes with 8 N: its grip holds 2·0.6·8 ≈ 10 N, less
    // than its half of the 4 kg scale.
    let dir = tempfile::tempdir().expect("temp dir");
    let catalog = dir.path().join("weak.toml");
    std::fs::write(
        &catalog,
        "[[robot_type]]\nname = \"lift\"\ncount = 2\ngripper = \"vertical\"\ngrasp_force_n = 8.0\nmax_lift_kg = 3.0\ndof = 3\nmobile = true\n",
    )
    .expect("catalog");
    let mut states = approach_and_grip(0.12, 8.0, true);
    states.push(state(
        "lift",
        vec![step(
            json!([{"behavior": "lift_to", "target": {"to": "metres", "m": 0.30}}]),
            json!({"event": "reached"}),
        )],
    ));
    let sim = Sim::start(
        "weak",
        &[
            "--task",
            "task3",
            "--catalog",
            catalog.to_str().expect("utf-8"),
        ],
        &[],
        &[("lift-1", 0.20, states.clone()), ("lift-2", 0.20, states)],
    );
    let (r, _, _) = sim.finish();
    let slipped: Vec<Value> = ["lift-1", "lift-2"]
        .iter()
        .flat_map(|robot| grips(&r, robot, "slipped"))
        .collect();
    assert!(
        !slipped.is_empty(),
        "the weak grips let go: {:#}",
        r["grip_events"]
    );
    for s in &slipped {
        assert!(
            s["kind"]["load_n"].as_f64() > s["kind"]["capacity_n"].as_f64(),
            "a slip means load above capacity: {s}"
        );
    }
    assert_eq!(r["success"], false, "the scale was not lifted and held");
}

#[test]
fn a_parallel_robot_grips_the_scales_corner_tab() {
    let states = approach_and_grip(0.20, 18.0, false);
    let sim = Sim::start(
        "parallel",
        &["--task", "task2"],
        &[],
        &[("lift-1", 0.0, vec![]), ("parallel-1", 0.0, states)],
    );
    let (r, _, _) = sim.finish();
    let g = grips(&r, "parallel-1", "gripped");
    assert_eq!(g.len(), 1, "{:#}", r["grip_events"]);
    assert_eq!(g[0]["feature"], "corner tab");
}

#[test]
fn a_killed_controller_leaves_its_robot_holding_and_the_world_running() {
    let go = state(
        "go",
        vec![step(
            json!([{"behavior": "drive", "speed_mps": 0.1}]),
            json!({"event": "changed", "sensor": "travelled", "by": 0.05}),
        )],
    );
    let on = state(
        "on",
        vec![step(
            json!([{"behavior": "drive", "speed_mps": 0.1}]),
            json!({"event": "timeout", "ms": 100_000}),
        )],
    );
    let mut sim = Sim::start(
        "killed",
        &["--task", "task1"],
        &["--clock", "paced", "--rtf", "4"],
        &[("lift-1", 0.02, vec![go, on])],
    );
    let log = sim.log("lift-1");
    wait_for(
        Duration::from_secs(30),
        "the robot to have driven 5 cm",
        || {
            std::fs::read_to_string(&log)
                .ok()
                .filter(|t| t.contains("scripted state ended"))
                .map(|_| ())
        },
    );
    let killed_at = Instant::now();
    let _ = sim.scripts[0].child().kill();
    sim.scripts[0].wait_timeout(Duration::from_secs(5));
    let (r, out, _dir) = sim.finish();
    assert!(killed_at.elapsed() < Duration::from_secs(60));
    let holds = r["robots"][0]["holds"].as_array().expect("holds");
    let dead = holds
        .iter()
        .find(|h| h["reason"] == "controller dead")
        .unwrap_or_else(|| panic!("the world saw the controller die: {holds:#?}"));
    let from = dead["from_tick"].as_u64().expect("tick");
    assert!(
        r["timing"]["ticks"].as_u64().expect("ticks") > from + 100,
        "the world went on after the death"
    );
    let x = csv_column(&out.join("world.csv"), "lift-1_x_m");
    let at = |t: u64| {
        x.iter()
            .find(|(k, _)| *k >= t)
            .map(|(_, v)| *v)
            .expect("tick in csv")
    };
    assert!(at(from) > 0.05, "it had moved before the kill");
    let last = x.last().expect("rows").1;
    assert!(
        (last - at(from + 50)).abs() < 1e-3,
        "its base stopped: x {} at the hold, {last} at the end",
        at(from + 50)
    );
    assert_eq!(hold_reason::CONTROLLER_DEAD, 2);
}

#[test]
fn nan_and_out_of_range_commands_are_clamped_and_counted() {
    let dir = tempfile::tempdir().expect("temp dir");
    let run = run_id("nan");
    let out = dir.path().join("world");
    let mut world = ChildGuard::spawn(
        Command::new(bin("world"))
            .args([
                "run",
                "--run-id",
                &run,
                "--task",
                "task1",
                "--max-sim-s",
                "2",
            ])
            .arg("--out")
            .arg(&out)
            .stdin(Stdio::null())
            .stdout(Stdio::null())
            .stderr(Stdio::null()),
    );
    {
        // This test is lift-1's controller (and, leaving last, cleans up the run).
        let _cleanup = manyhands_basic_nodes::config::RunCleanup::new(&run);
        let n = wait_for(Duration::from_secs(20), "the world's services", || {
            let n = node(&run, "agent-lift-1").ok()?;
            let c = ControllerNodes::open(&n, "lift-1").ok()?;
            Some((n, c))
        });
        let (_node, c) = n;
        let deadline = Instant::now() + Duration::from_secs(60);
        let mut last = None;
        while Instant::now() < deadline && world.child().try_wait().expect("try_wait").is_none() {
            if drain(c.ticked()).expect("drain") == 0 {
                std::thread::sleep(Duration::from_millis(1));
                continue;
            }
            let f = c.read().expect("read");
            let stamp = f.stamp;
            let answer = Answer {
                stamp,
                decision_seq: 0,
                flags: answer_flags::READY,
                pid: std::process::id(),
            };
            if f.status.hold_reason == hold_reason::STARTING || last == Some(stamp.tick) {
                c.answer_only(answer).expect("answer");
                continue;
            }
            last = Some(stamp.tick);
            let bad = Commands {
                base: BaseCommand {
                    v_mps: f32::NAN,
                    w_radps: 1e9,
                },
                lift: LiftCommand {
                    mode: lift_mode::POSITION,
                    value: f32::INFINITY,
                },
                gripper: GripperCommand {
                    mode: gripper_mode::CLOSE,
                    value: -5.0,
                },
            };
            c.send(&bad, answer).expect("send");
        }
    }
    let status = world.wait_timeout(Duration::from_secs(30));
    assert!(status.success(), "the world survives bad commands");
    let r = read_json(&out.join("world-result.json"));
    assert!(
        r["robots"][0]["rejected_commands"].as_u64().expect("count") > 100,
        "counted: {:#}",
        r["robots"]
    );
    let x = csv_column(&out.join("world.csv"), "lift-1_x_m");
    assert!(
        x.iter().all(|(_, v)| v.is_finite() && v.abs() < 1.0),
        "nothing non-finite reached the physics"
    );
    assert_clean(&run);
}

#[test]
fn bad_scenes_are_refused_with_the_reason() {
    let dir = tempfile::tempdir().expect("temp dir");
    let good = std::fs::read_to_string(
        Path::new(env!("CARGO_MANIFEST_DIR")).join("../world/scenes/task1.toml"),
    )
    .expect("scene");
    let cases = [
        (
            "unknown.toml",
            good.replace("floor_friction", "floor_frictoin"),
            "floor_frictoin",
        ),
        (
            "type.toml",
            good.replace("type = \"lift\"", "type = \"hover\""),
            "hover",
        ),
        (
            "syntax.toml",
            format!("{good}\n[[robot]\nid = 3"),
            "syntax.toml",
        ),
    ];
    for (name, text, needle) in cases {
        let path = dir.path().join(name);
        std::fs::write(&path, text).expect("write");
        let id = run_id(&name.replace(".toml", ""));
        let o = run(
            Command::new(bin("world"))
                .args(["run", "--run-id", &id, "--out"])
                .arg(dir.path().join("out"))
                .arg("--scene")
                .arg(&path),
            Duration::from_secs(30),
        );
        assert!(!o.status.success(), "{name} is refused");
        assert!(
            o.stderr.contains(needle) && o.stderr.contains(name),
            "{name}: the error names the problem and the file: {}",
            o.stderr
        );
        assert!(!o.stderr.contains("panicked"), "{}", o.stderr);
        assert_clean(&id);
    }
}
