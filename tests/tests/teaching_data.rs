//! Teaching data end to end through the `teacher` binary: synthesis, import into
//! MCAP, an independent MCAP reader, the MCAP round trip, and bad input.

use std::path::Path;
use std::process::Command;
use std::time::Duration;

use manyhands_tests::{python, python_script, run, teacher};

fn synth(task: &str, dir: &Path) {
    teacher(&[
        "synth",
        "--task",
        task,
        "--seed",
        "7",
        "--out",
        dir.to_str().expect("utf-8 path"),
    ])
    .assert_success();
}

#[test]
fn imported_mcap_is_readable_by_an_independent_reader() {
    let dir = tempfile::tempdir().expect("temp dir");
    synth("task4", dir.path());
    let d = |f: &str| dir.path().join(f).to_string_lossy().into_owned();
    teacher(&[
        "import",
        &d("glove.csv"),
        "--frames",
        &d("frames.csv"),
        "--states",
        &d("states.toml"),
        "--out",
        &d("demo.mcap"),
    ])
    .assert_success();

    let csv = std::fs::read_to_string(dir.path().join("glove.csv")).expect("csv");
    let rows = |hand: &str| {
        csv.lines()
            .filter(|l| l.contains(&format!(",{hand},")))
            .count() as u64
    };
    let frames = std::fs::read_to_string(dir.path().join("frames.csv"))
        .expect("frames")
        .lines()
        .count() as u64
        - 1;

    let out = run(
        Command::new(python())
            .arg(python_script("read_mcap.py"))
            .arg(d("demo.mcap")),
        Duration::from_secs(60),
    );
    out.assert_success();
    let v: serde_json::Value = serde_json::from_str(out.stdout.trim()).expect("reader prints JSON");
    assert_eq!(v["counts"]["/glove/left"], rows("left"));
    assert_eq!(v["counts"]["/glove/right"], rows("right"));
    assert_eq!(v["counts"]["/video/frames"], frames);
    assert_eq!(
        v["statistics"]["/glove/right"],
        rows("right"),
        "summary statistics agree with the messages"
    );
    assert_eq!(
        v["schemas"]["/glove/left"]["schema"],
        "manyhands.GloveSample"
    );
    assert_eq!(v["schemas"]["/glove/left"]["schema_encoding"], "jsonschema");
    assert_eq!(v["schemas"]["/glove/left"]["message_encoding"], "json");
    assert!(
        v["metadata"]
            .as_array()
            .expect("metadata")
            .iter()
            .any(|m| m == "manyhands.teaching")
    );
    assert!(
        v["attachments"]
            .as_array()
            .expect("attachments")
            .iter()
            .any(|a| a == "states.toml")
    );
}

#[test]
fn mcap_round_trip_classifies_like_the_csv() {
    let dir = tempfile::tempdir().expect("temp dir");
    synth("task2", dir.path());
    let d = |f: &str| dir.path().join(f).to_string_lossy().into_owned();
    teacher(&[
        "import",
        &d("glove.csv"),
        "--frames",
        &d("frames.csv"),
        "--states",
        &d("states.toml"),
        "--out",
        &d("demo.mcap"),
    ])
    .assert_success();
    let from_csv = teacher(&[
        "classify",
        &d("glove.csv"),
        "--frames",
        &d("frames.csv"),
        "--states",
        &d("states.toml"),
        "--json",
    ]);
    // The MCAP carries its own states: no --states needed.
    let from_mcap = teacher(&["classify", &d("demo.mcap"), "--json"]);
    from_csv.assert_success();
    from_mcap.assert_success();
    let a: serde_json::Value = serde_json::from_str(&from_csv.stdout).expect("json");
    let b: serde_json::Value = serde_json::from_str(&from_mcap.stdout).expect("json");
    assert_eq!(
        a["states"], b["states"],
        "every feature survives the MCAP round trip"
    );
    assert_eq!(b["style"], "flip_slip");
    // A second import of the MCAP writes identical bytes.
    teacher(&["import", &d("demo.mcap"), "--out", &d("again.mcap")]).assert_success();
    let same =
        std::fs::read(d("demo.mcap")).expect("a") == std::fs::read(d("again.mcap")).expect("b");
    assert!(same, "re-importing a teaching MCAP changed its bytes");
}

#[test]
fn synthesis_is_deterministic_and_seeded() {
    let (a, b, c) = (
        tempfile::tempdir().expect("a"),
        tempfile::tempdir().expect("b"),
        tempfile::tempdir().expect("c"),
    );
    synth("task1", a.path());
    synth("task1", b.path());
    teacher(&[
        "synth",
        "--task",
        "task1",
        "--seed",
        "8",
        "--out",
        c.path().to_str().expect("utf-8"),
    ])
    .assert_success();
    let read = |d: &Path| std::fs::read(d.join("glove.csv")).expect("glove");
    assert_eq!(read(a.path()), read(b.path()));
    assert_ne!(read(a.path()), read(c.path()));
}
