//! The teaching studio end to end: the real `teacher studio` binary serving a
//! synthesised demonstration (with its frame-coded video) to Debian's Chromium
//! driven by Playwright (`tests/python/studio_browser.py`). Screenshots of every
//! step are kept in `target/test-artifacts/studio/` (or `$MANYHANDS_ARTIFACTS/studio/`).

use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::Duration;

use manyhands_tests::studio::{self, artifacts, browser_lock, s, studio};
use manyhands_tests::{bin, run, teacher};

/// `teacher synth --video` into `dir`.
fn synth(task: &str, dir: &Path) {
    teacher(&[
        "synth",
        "--task",
        task,
        "--seed",
        "1",
        "--video",
        "--out",
        s(dir),
    ])
    .assert_success();
}

/// A temporary directory holding `task` synthesised (with its video) in `demo/`.
fn demo(task: &str) -> (tempfile::TempDir, PathBuf) {
    let tmp = tempfile::tempdir().expect("tmp");
    let dir = tmp.path().join("demo");
    synth(task, &dir);
    (tmp, dir)
}

fn browser(command: &str, url: &str, extra: &[&str]) -> serde_json::Value {
    studio::browser(
        "studio_browser.py",
        command,
        url,
        extra,
        Duration::from_secs(240),
    )
}

fn teach(task: &str, flipped: &str, slipped: &str, decision: &str) {
    let _lock = browser_lock();
    let tmp = tempfile::tempdir().expect("tmp");
    let dir = tmp.path().join(task);
    let runs = tmp.path().join("runs");
    synth(task, &dir);
    // The person starts from the proposals, not from the synthesiser's ground truth.
    std::fs::remove_file(dir.join("states.toml")).expect("remove ground truth");
    let st = studio(&[s(&dir), "--runs", s(&runs)], &tmp.path().join("home"));
    let r = browser(
        "teach",
        &st.url,
        &[
            "--dir",
            s(&dir),
            "--task",
            task,
            "--flipped",
            flipped,
            "--slipped",
            slipped,
            "--runs",
            s(&runs),
        ],
    );
    assert_eq!(r["decision"], decision, "{r}");
    let actions = r["person"]["actions"].as_u64().expect("actions");
    let total = &r["person"]["total"];
    eprintln!(
        "{task}: the scripted person taught it in {actions} actions, {} s of page time (paper: 390 s by hand); first render {} s; {:?}; \
         then mapped (defaults), compiled and ran it to success: {} actions and {} s in all",
        r["person"]["seconds"],
        r["first_render_s"],
        r["person"]["what"],
        total["actions"],
        total["seconds"]
    );
    std::fs::write(
        artifacts().join(format!("{task}.json")),
        serde_json::to_string_pretty(&r).expect("json"),
    )
    .expect("write result");
    // Taught once: the proposal and the two answers, no correction
    // (docs/studio-api.md, "The scripted person").
    assert_eq!(actions, 3, "{task}: {:?}", r["person"]["what"]);
    // The page compiled what the command line compiles, and the run succeeded.
    let fleet = &r["fleet"];
    let hash = fleet["hash"].as_str().expect("hash");
    assert!(
        r["compiled"].as_str().is_some_and(|c| c.ends_with(hash)),
        "the page's program {hash} is not teacher compile's: {}",
        r["compiled"]
    );
    let run_dir = PathBuf::from(fleet["dir"].as_str().expect("run dir"));
    let result = manyhands_tests::read_json(&run_dir.join("result.json"));
    assert_eq!(result["success"], true, "{}", result["closed_reason"]);
    assert_eq!(result["program_hash"], hash);
    manyhands_tests::assert_clean(result["run_id"].as_str().expect("run id"));
}

#[test]
fn task1_is_taught_in_the_browser() {
    teach("task1", "yes", "no", "one lift robot");
}

#[test]
fn task2_is_taught_in_the_browser() {
    teach(
        "task2",
        "yes",
        "yes",
        "one lift robot one parallel robot (support required)",
    );
}

#[test]
fn task3_is_taught_in_the_browser() {
    teach("task3", "no", "no", "two lift robots (force not enough)");
}

#[test]
fn task4_is_taught_in_the_browser() {
    teach(
        "task4",
        "yes",
        "no",
        "two lift robots (each hand assigned to one robot)",
    );
}

#[test]
fn states_are_edited_by_key_validated_live_and_marked_while_playing() {
    let _lock = browser_lock();
    let (tmp, dir) = demo("task1");
    let st = studio(&[s(&dir)], &tmp.path().join("home"));
    let r = browser("edit", &st.url, &["--dir", s(&dir)]);
    assert!(
        r["marked"]["end_ms"].as_f64() > r["marked"]["start_ms"].as_f64(),
        "{r}"
    );
}

#[test]
fn a_task_the_catalog_cannot_execute_shows_the_failed_rule() {
    let _lock = browser_lock();
    let (tmp, dir) = demo("task3");
    // One lift robot: task 3's 64 N needs two (rule 7).
    let catalog = tmp.path().join("catalog.toml");
    std::fs::write(
        &catalog,
        "[[robot_type]]\nname = \"lift\"\ncount = 1\ngripper = \"vertical\"\ngrasp_force_n = 49.0\nmax_lift_kg = 3.0\ndof = 3\nmobile = true\n",
    )
    .expect("catalog");
    let st = studio(
        &[s(&dir), "--catalog", s(&catalog)],
        &tmp.path().join("home"),
    );
    let r = browser(
        "notexec",
        &st.url,
        &["--dir", s(&dir), "--catalog", s(&catalog)],
    );
    assert_eq!(r["failed_rule"], 7, "{r}");
}

#[test]
fn a_change_on_disk_is_offered_never_overwritten() {
    let _lock = browser_lock();
    let (tmp, dir) = demo("task1");
    let st = studio(&[s(&dir)], &tmp.path().join("home"));
    browser("conflict", &st.url, &["--dir", s(&dir)]);
}

#[test]
fn bad_files_show_the_command_lines_error_in_the_page() {
    let _lock = browser_lock();
    let tmp = tempfile::tempdir().expect("tmp");
    let bad = tmp.path().join("bad");
    synth("task1", &bad);
    let glove = std::fs::read_to_string(bad.join("glove.csv")).expect("glove");
    let broken = glove.replacen(",right,", ",middle,", 1);
    std::fs::write(bad.join("glove.csv"), broken).expect("break it");
    let cli = teacher(&[
        "explain",
        s(&bad.join("glove.csv")),
        "--states",
        s(&bad.join("states.toml")),
    ]);
    let cli_error = cli
        .stderr
        .trim()
        .strip_prefix("teacher: error: ")
        .expect("CLI error")
        .to_string();

    let good = tmp.path().join("good");
    synth("task1", &good);
    std::fs::write(
        good.join("states.toml"),
        "[[states]]\nhand = \"right\"\nnmae = \"grasp\"\n",
    )
    .expect("bad states");
    let cli = teacher(&[
        "explain",
        s(&good.join("glove.csv")),
        "--states",
        s(&good.join("states.toml")),
    ]);
    let states_error = cli
        .stderr
        .trim()
        .strip_prefix("teacher: error: ")
        .expect("CLI error")
        .to_string();

    let st = studio(&[s(&bad)], &tmp.path().join("home"));
    browser(
        "badfile",
        &st.url,
        &[
            "--expect",
            &cli_error,
            "--good",
            s(&good),
            "--expect-states",
            &states_error,
        ],
    );
    assert_eq!(
        std::fs::read_to_string(good.join("states.toml")).expect("r"),
        "[[states]]\nhand = \"right\"\nnmae = \"grasp\"\n",
        "the unreadable file was left for the person to fix"
    );
}

#[test]
fn dropped_files_open_as_a_new_demonstration() {
    let _lock = browser_lock();
    let (tmp, dir) = demo("task3");
    let home = tmp.path().join("home");
    let st = studio(&[s(&dir)], &home);
    let r = browser("drop", &st.url, &["--dir", s(&dir)]);
    let dropped = PathBuf::from(r["dropped"].as_str().expect("dropped dir"));
    assert!(dropped.starts_with(home.join("dropped")), "{dropped:?}");
    assert_eq!(
        std::fs::read(dropped.join("dropped-glove.csv")).expect("copied"),
        std::fs::read(dir.join("glove.csv")).expect("original")
    );
}

/// The speed figures on a 60-minute demonstration (a benchmark, not a test):
/// `cargo test --release -p manyhands-tests --test studio -- --ignored --nocapture studio_speed`.
#[test]
#[ignore]
fn studio_speed_benchmark() {
    let _lock = browser_lock();
    let tmp = tempfile::tempdir().expect("tmp");
    let dir = tmp.path().join("long");
    let out = run(
        Command::new(bin("teacher")).args(["studio-bench", "--out", s(&dir), "--minutes", "60"]),
        Duration::from_secs(600),
    );
    out.assert_success();
    println!("{}", out.stdout);
    let st = studio(&[s(&dir)], &tmp.path().join("home"));
    let r = browser("bench", &st.url, &[]);
    println!("browser (headless Chromium, 1400×1000):");
    println!("| figure | value |\n|---|---:|");
    for (k, v) in r.as_object().expect("object") {
        println!("| {k} | {v} |");
    }
}
