//! Bad teaching input through the `teacher` binary: every case exits non-zero with a
//! message naming the file and the line or field, never panics, and never replaces
//! an output file that was already there.

use std::path::Path;

use manyhands_tests::teacher;

const HEADER: &str = "t_ms,hand,f1,f2,f3,f4,f5,f6,f7,qw,qx,qy,qz,ax,ay,az,gx,gy,gz";

fn row(t: f64, hand: &str, f1: &str, qw: &str) -> String {
    format!("{t},{hand},{f1},0,0,0,0,0,0,{qw},0,0,0,0,0,0,0,0,0")
}

fn good_rows() -> Vec<String> {
    (0..200)
        .map(|k| {
            row(
                k as f64 * 35.0,
                "right",
                if (40..120).contains(&k) { "20" } else { "0.1" },
                "1",
            )
        })
        .collect()
}

/// Runs `teacher import FILE --out OUT` over a pre-existing OUT and checks the
/// failure: non-zero exit, every `needle` in stderr, OUT untouched, no panic.
fn refused(dir: &Path, file: &str, args: &[&str], needles: &[&str]) {
    let out = dir.join("out.mcap");
    std::fs::write(&out, b"previous contents").expect("seed output");
    let mut all = vec!["import", file];
    all.extend_from_slice(args);
    let out_s = out.to_string_lossy().into_owned();
    all.extend_from_slice(&["--out", &out_s]);
    let o = teacher(&all);
    assert_eq!(
        o.code(),
        Some(1),
        "expected a clean failure, got {:?}\n{}",
        o.status,
        o.stderr
    );
    assert!(!o.stderr.contains("panicked"), "panicked:\n{}", o.stderr);
    for n in needles {
        assert!(o.stderr.contains(n), "stderr lacks {n:?}:\n{}", o.stderr);
    }
    assert_eq!(
        std::fs::read(&out).expect("output still there"),
        b"previous contents",
        "output was replaced"
    );
    let leftovers: Vec<_> = std::fs::read_dir(dir)
        .expect("ls")
        .flatten()
        .filter(|e| e.file_name().to_string_lossy().contains(".tmp-"))
        .collect();
    assert!(
        leftovers.is_empty(),
        "temporary files left behind: {leftovers:?}"
    );
}

fn csv_case(name: &str, text: &str, needles: &[&str]) {
    let dir = tempfile::tempdir().expect("temp dir");
    let p = dir.path().join(name);
    std::fs::write(&p, text).expect("write case");
    let mut with_file = vec![name];
    with_file.extend_from_slice(needles);
    refused(dir.path(), &p.to_string_lossy(), &[], &with_file);
}

#[test]
fn missing_column_is_refused() {
    let text = "t_ms,hand,f1,f2,f3,f4,f5,f6,qw,qx,qy,qz,ax,ay,az,gx,gy,gz\n0,right,0,0,0,0,0,0,1,0,0,0,0,0,0,0,0,0\n";
    csv_case("missing.csv", text, &["line 1", "missing column(s) f7"]);
}

#[test]
fn renamed_column_is_refused() {
    let text = format!(
        "{}\n{}\n",
        HEADER.replace("qw", "w"),
        row(0.0, "right", "0", "1")
    );
    csv_case(
        "renamed.csv",
        &text,
        &["missing column(s) qw", "the header has"],
    );
}

#[test]
fn non_monotonic_time_is_refused() {
    let mut rows = good_rows();
    rows.insert(50, row(100.0, "right", "1", "1"));
    csv_case(
        "backwards.csv",
        &format!("{HEADER}\n{}\n", rows.join("\n")),
        &["line 52", "not after", "strictly increasing"],
    );
}

#[test]
fn nan_force_is_refused() {
    let mut rows = good_rows();
    rows[10] = row(350.0, "right", "NaN", "1");
    csv_case(
        "nan.csv",
        &format!("{HEADER}\n{}\n", rows.join("\n")),
        &["line 12", "column f1", "finite"],
    );
}

#[test]
fn negative_force_is_refused() {
    let mut rows = good_rows();
    rows[3] = row(105.0, "right", "-2", "1");
    csv_case(
        "negative.csv",
        &format!("{HEADER}\n{}\n", rows.join("\n")),
        &["line 5", "column f1", "negative force"],
    );
}

#[test]
fn quaternion_far_from_unit_is_refused() {
    let mut rows = good_rows();
    rows[7] = row(245.0, "right", "0", "0.9");
    csv_case(
        "quat.csv",
        &format!("{HEADER}\n{}\n", rows.join("\n")),
        &["line 9", "qw,qx,qy,qz", "quaternion norm 0.9"],
    );
}

#[test]
fn unknown_hand_in_the_glove_log_is_refused() {
    let mut rows = good_rows();
    rows[2] = row(70.0, "both", "0", "1");
    csv_case(
        "hand.csv",
        &format!("{HEADER}\n{}\n", rows.join("\n")),
        &["line 4", "column hand", "both"],
    );
}

#[test]
fn empty_file_is_refused() {
    csv_case("empty.csv", "", &["no header row"]);
    csv_case("header-only.csv", &format!("{HEADER}\n"), &["no samples"]);
}

#[test]
fn truncated_mcap_is_refused() {
    let dir = tempfile::tempdir().expect("temp dir");
    let csv = dir.path().join("g.csv");
    std::fs::write(&csv, format!("{HEADER}\n{}\n", good_rows().join("\n"))).expect("csv");
    let full = dir.path().join("full.mcap");
    teacher(&[
        "import",
        &csv.to_string_lossy(),
        "--out",
        &full.to_string_lossy(),
    ])
    .assert_success();
    let bytes = std::fs::read(&full).expect("mcap");
    for cut in [bytes.len() - 1, bytes.len() / 2, 20] {
        let t = dir.path().join(format!("cut{cut}.mcap"));
        std::fs::write(&t, &bytes[..cut]).expect("truncated");
        let name = t.file_name().expect("name").to_string_lossy().into_owned();
        refused(
            dir.path(),
            &t.to_string_lossy(),
            &[],
            &[&name, "not a complete MCAP file"],
        );
    }
}

fn states_case(states: &str, needles: &[&str]) {
    let dir = tempfile::tempdir().expect("temp dir");
    let csv = dir.path().join("g.csv");
    std::fs::write(&csv, format!("{HEADER}\n{}\n", good_rows().join("\n"))).expect("csv");
    let st = dir.path().join("states.toml");
    std::fs::write(&st, states).expect("states");
    let st_s = st.to_string_lossy().into_owned();
    let mut with_file = vec!["states.toml"];
    with_file.extend_from_slice(needles);
    refused(
        dir.path(),
        &csv.to_string_lossy(),
        &["--states", &st_s],
        &with_file,
    );
}

#[test]
fn overlapping_states_are_refused() {
    states_case(
        "[[states]]\nhand='right'\nname='grasp'\nstart_ms=1400\nend_ms=2500\n[[states]]\nhand='right'\nname='lift'\nstart_ms=2400\nend_ms=4000\n",
        &["state 2", "\"lift\"", "overlaps state 1"],
    );
}

#[test]
fn state_with_no_force_is_refused() {
    states_case(
        "[[states]]\nhand='right'\nname='reach'\nstart_ms=100\nend_ms=1000\n",
        &["state 1", "\"reach\"", "no force applied"],
    );
}

#[test]
fn unknown_hand_in_states_is_refused() {
    states_case(
        "[[states]]\nhand='third'\nname='grasp'\nstart_ms=1400\nend_ms=2500\n",
        &["line 2", "third"],
    );
}

#[test]
fn state_outside_the_recording_is_refused() {
    states_case(
        "[[states]]\nhand='right'\nname='grasp'\nstart_ms=1400\nend_ms=25000\n",
        &["outside the recording"],
    );
}

/// A glove log written in seconds where the column says milliseconds: refused
/// with the rate seen and what was likely meant, not taught as a 7-second task
/// done in 7 ms.
#[test]
fn times_in_seconds_are_refused_as_a_rate_no_glove_has() {
    let rows: Vec<String> = (0..200)
        .map(|k| row(k as f64 * 0.035, "right", "0.1", "1"))
        .collect();
    let text = format!("{HEADER}\n{}\n", rows.join("\n"));
    csv_case(
        "seconds.csv",
        &text,
        &[
            "the right hand's samples are 0.035",
            "28571 samples a second",
            "Are the times in seconds?",
        ],
    );
}

/// A demonstration directory is taken wherever a glove log is: its glove.csv,
/// frames.csv and states.toml.
#[test]
fn a_demonstration_directory_is_taken_by_classify() {
    let dir = tempfile::tempdir().expect("dir");
    let demo = dir.path().join("demo");
    let d = demo.to_str().expect("utf-8");
    teacher(&["synth", "--task", "task1", "--out", d]).assert_success();
    let o = teacher(&["classify", d, "--json"]);
    o.assert_success();
    assert!(o.stdout.contains("\"style\""), "{}", o.stdout);
    let empty = dir.path().join("empty");
    std::fs::create_dir(&empty).expect("dir");
    let o = teacher(&["classify", empty.to_str().expect("utf-8")]);
    assert_eq!(o.code(), Some(1));
    assert!(
        o.stderr.contains("a directory without glove.csv"),
        "{}",
        o.stderr
    );
}

/// Messages that name the next step name the right one for how the user got
/// there: no states → `teacher segment` on what was given; `segment --compare`
/// says what it wrote; `fleet run DIR` without a scene names `--scene` and
/// `scene.toml`.
#[test]
fn messages_name_the_next_step() {
    let dir = tempfile::tempdir().expect("dir");
    let demo = dir.path().join("demo");
    let d = demo.to_str().expect("utf-8");
    teacher(&["synth", "--task", "task1", "--out", d]).assert_success();
    let truth = demo.join("truth.toml");
    std::fs::rename(demo.join("states.toml"), &truth).expect("move the states away");
    let o = teacher(&["explain", d]);
    assert_eq!(o.code(), Some(1), "{}", o.stderr);
    assert!(
        o.stderr.contains(&format!(
            "propose them with `teacher segment {d} --out states.toml`"
        )),
        "{}",
        o.stderr
    );
    let proposed = dir.path().join("proposed.toml");
    let p = proposed.to_str().expect("utf-8");
    let o = teacher(&[
        "segment",
        d,
        "--out",
        p,
        "--compare",
        truth.to_str().expect("utf-8"),
    ]);
    o.assert_success();
    assert!(
        format!("{}{}", o.stdout, o.stderr).contains(&format!("wrote {p} (")),
        "{}\n{}",
        o.stdout,
        o.stderr
    );
    std::fs::rename(&truth, demo.join("states.toml")).expect("the states back");
    let o = manyhands_tests::fleet(&["run", d], std::time::Duration::from_secs(60));
    assert_eq!(o.code(), Some(1), "{}", o.stderr);
    assert!(
        o.stderr.contains("has no scene.toml: give --scene") && o.stderr.contains("scene.toml in"),
        "{}",
        o.stderr
    );
}
