//! The teacher's second half through the binary: `explain --json` answers in the
//! interchange's shape with the right exit status, `compile` writes a program the
//! `inspect` command verifies and Graphviz renders, and bad catalogs, mappings and
//! programs are refused naming file and field.

use std::path::Path;
use std::process::Command;
use std::time::Duration;

use manyhands_tests::{run, teacher};

fn synth(task: &str, dir: &Path) {
    teacher(&[
        "synth",
        "--task",
        task,
        "--seed",
        "3",
        "--out",
        dir.to_str().expect("utf-8"),
    ])
    .assert_success();
}

fn s(p: &Path) -> String {
    p.to_string_lossy().into_owned()
}

#[test]
fn explain_json_has_the_interchange_fields_and_exit_status() {
    let dir = tempfile::tempdir().expect("tmp");
    synth("task4", dir.path());
    let o = teacher(&[
        "explain",
        &s(&dir.path().join("glove.csv")),
        "--states",
        &s(&dir.path().join("states.toml")),
        "--json",
    ]);
    o.assert_success();
    let v: serde_json::Value = serde_json::from_str(&o.stdout).expect("json");
    for field in [
        "executable",
        "hands",
        "style",
        "bimanual",
        "support_required",
        "trajectory_possible",
        "per_hand",
        "robots",
        "failed_rule",
        "rules",
    ] {
        assert!(v.get(field).is_some(), "missing {field}");
    }
    assert_eq!(v["executable"], true);
    assert_eq!(v["hands"], 2);
    assert_eq!(v["style"], "flip_non_slip");
    assert_eq!(v["bimanual"], "asymmetric");
    assert_eq!(v["trajectory_possible"], false);
    assert_eq!(v["failed_rule"], serde_json::Value::Null);
    assert_eq!(
        v["robots"],
        serde_json::json!([{"id": "lift-1", "type": "lift", "role": "right"}, {"id": "lift-2", "type": "lift", "role": "left"}])
    );
    let hands: Vec<&str> = v["per_hand"]
        .as_array()
        .expect("array")
        .iter()
        .map(|h| h["hand"].as_str().expect("hand"))
        .collect();
    assert_eq!(hands, ["right", "left"]);
    assert_eq!(v["per_hand"][0]["grasp"], "vertical");
    assert_eq!(v["rules"][0]["rule"], 3);
    assert_eq!(v["rules"][0]["outcome"], "fail");

    // With one lift robot only, task 3 cannot be executed: non-zero, rule 7 named.
    let one = dir.path().join("one.toml");
    std::fs::write(&one, "[[robot_type]]\nname='lift'\ncount=1\ngripper='vertical'\ngrasp_force_n=49.0\nmax_lift_kg=3.0\ndof=3\nmobile=true\n").expect("cat");
    let d3 = dir.path().join("t3");
    synth("task3", &d3);
    let o = teacher(&[
        "explain",
        &s(&d3.join("glove.csv")),
        "--states",
        &s(&d3.join("states.toml")),
        "--catalog",
        &s(&one),
        "--json",
    ]);
    assert_eq!(o.code(), Some(3), "{}", o.stderr);
    let v: serde_json::Value = serde_json::from_str(&o.stdout).expect("json");
    assert_eq!(v["executable"], false);
    assert_eq!(v["failed_rule"], 7);
    assert!(
        v["failure"]
            .as_str()
            .expect("reason")
            .starts_with("needs 2 lift robots to apply")
    );
    let text = teacher(&[
        "explain",
        &s(&d3.join("glove.csv")),
        "--states",
        &s(&d3.join("states.toml")),
        "--catalog",
        &s(&one),
    ]);
    assert_eq!(text.code(), Some(3));
    assert!(
        text.stdout
            .contains("not executable: rule 7: needs 2 lift robots"),
        "{}",
        text.stdout
    );
}

#[test]
fn compiled_programs_verify_and_render_with_graphviz() {
    let dir = tempfile::tempdir().expect("tmp");
    for task in ["task1", "task2", "task3", "task4"] {
        let d = dir.path().join(task);
        synth(task, &d);
        let fleet = d.join("task.fleet");
        teacher(&[
            "compile",
            &s(&d.join("glove.csv")),
            "--states",
            &s(&d.join("states.toml")),
            "--out",
            &s(&fleet),
            "--emit",
            "dot",
        ])
        .assert_success();
        let o = teacher(&["inspect", &s(&fleet)]);
        o.assert_success();
        assert!(
            o.stdout.contains("reachable markings explored"),
            "{}",
            o.stdout
        );
        let dot = d.join("task.dot");
        if Command::new("dot").arg("-V").output().is_err() {
            eprintln!(
                "Graphviz is not installed (.ci/prepare installs it): skipping the render of {task}"
            );
            continue;
        }
        let svg = run(
            Command::new("dot")
                .arg("-Tsvg")
                .arg(&dot)
                .arg("-o")
                .arg(d.join("task.svg")),
            Duration::from_secs(60),
        );
        svg.assert_success();
        let text = std::fs::read_to_string(d.join("task.svg")).expect("svg");
        assert!(
            text.contains("<svg") && text.contains("coordination net"),
            "{task}: not a rendering of the net"
        );
    }
}

#[test]
fn damaged_fleet_files_are_refused_by_inspect() {
    let dir = tempfile::tempdir().expect("tmp");
    synth("task1", dir.path());
    let fleet = dir.path().join("t.fleet");
    teacher(&[
        "compile",
        &s(&dir.path().join("glove.csv")),
        "--states",
        &s(&dir.path().join("states.toml")),
        "--out",
        &s(&fleet),
    ])
    .assert_success();
    let bytes = std::fs::read(&fleet).expect("fleet");
    let cases: [(&str, Vec<u8>, &str); 3] = [
        (
            "truncated.fleet",
            bytes[..bytes.len() - 7].to_vec(),
            "truncated",
        ),
        (
            "version.fleet",
            {
                let mut b = bytes.clone();
                b[8] = 2;
                b
            },
            "format version 2",
        ),
        (
            "hash.fleet",
            {
                let mut b = bytes.clone();
                let n = b.len();
                b[n - 1] ^= 1;
                b
            },
            "hash mismatch",
        ),
    ];
    for (name, b, needle) in cases {
        let p = dir.path().join(name);
        std::fs::write(&p, b).expect("write");
        let o = teacher(&["inspect", &s(&p)]);
        assert_eq!(o.code(), Some(1));
        assert!(
            o.stderr.contains(name) && o.stderr.contains(needle),
            "{name}: {}",
            o.stderr
        );
    }
}

#[test]
fn bad_catalogs_are_refused_naming_file_and_field() {
    let dir = tempfile::tempdir().expect("tmp");
    synth("task1", dir.path());
    let base = "[[robot_type]]\nname='lift'\ncount=2\ngripper='vertical'\ngrasp_force_n=49.0\nmax_lift_kg=3.0\ndof=3\nmobile=true\n";
    let cases = [
        (
            "unknown-field.toml",
            format!("{base}wheels=4\n"),
            vec!["unknown-field.toml", "wheels"],
        ),
        (
            "unknown-gripper.toml",
            base.replace("'vertical'", "'suction'"),
            vec!["unknown-gripper.toml", "suction"],
        ),
        (
            "zero.toml",
            base.replace("count=2", "count=0"),
            vec!["zero.toml", "no robots"],
        ),
        (
            "negative.toml",
            base.replace("49.0", "-49.0"),
            vec!["negative.toml", "robot_type[0]", "grasp_force_n"],
        ),
    ];
    for (name, text, needles) in cases {
        let p = dir.path().join(name);
        std::fs::write(&p, text).expect("write");
        let o = teacher(&[
            "explain",
            &s(&dir.path().join("glove.csv")),
            "--states",
            &s(&dir.path().join("states.toml")),
            "--catalog",
            &s(&p),
        ]);
        assert_eq!(o.code(), Some(1), "{name}: {}", o.stderr);
        assert!(!o.stderr.contains("panicked"));
        for n in needles {
            assert!(
                o.stderr.contains(n),
                "{name}: stderr lacks {n:?}: {}",
                o.stderr
            );
        }
    }
}

#[test]
fn questions_are_not_asked_without_a_terminal() {
    let dir = tempfile::tempdir().expect("tmp");
    synth("task1", dir.path());
    let states = dir.path().join("states.toml");
    let text = std::fs::read_to_string(&states).expect("states");
    let stripped: String = text
        .lines()
        .filter(|l| !l.starts_with("flipped") && !l.starts_with("slipped"))
        .collect::<Vec<_>>()
        .join("\n");
    std::fs::write(&states, stripped).expect("write");
    let o = teacher(&[
        "classify",
        &s(&dir.path().join("glove.csv")),
        "--states",
        &s(&states),
    ]);
    assert_eq!(o.code(), Some(1));
    assert!(
        o.stderr.contains("Did you flip the object?")
            && o.stderr.contains("--flipped yes|no")
            && o.stderr.contains("not a terminal"),
        "{}",
        o.stderr
    );
    let o = teacher(&[
        "classify",
        &s(&dir.path().join("glove.csv")),
        "--states",
        &s(&states),
        "--flipped",
        "yes",
        "--slipped",
        "no",
        "--json",
    ]);
    o.assert_success();
    assert!(o.stdout.contains("\"flip_non_slip\""));
}
