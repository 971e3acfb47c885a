//! `fleet bench --quick` runs through and writes a well-formed report: every row
//! measured, every figure with a target judged in bench.json and in the table (speed
//! itself is never asserted: the figures are for the closing notes).

use std::path::Path;
use std::time::Duration;

use serde_json::{Value, json};

use manyhands_tests::{fleet, fleet_lock, processes_with, read_json};

/// The rows of bench.json, in table order.
const ROWS: [&str; 11] = [
    "authorization",
    "tls_cost",
    "control_tick",
    "lockstep",
    "fault_detection",
    "scale",
    "net_verification",
    "teacher",
    "glove_import",
    "studio",
    "resources",
];

fn numbers(v: &serde_json::Value, list: &str, field: &str) -> Vec<u64> {
    v[list]
        .as_array()
        .unwrap_or_else(|| panic!("{list} in {v:#}"))
        .iter()
        .filter_map(|x| x[field].as_u64())
        .collect()
}

#[test]
fn quick_bench_completes_and_writes_its_table() {
    let _guard = fleet_lock();
    let dir = tempfile::tempdir().expect("temp dir");
    let out = dir.path().join("bench");
    let o = fleet(
        &["bench", "--quick", "--out", out.to_str().expect("utf-8")],
        Duration::from_secs(600),
    );
    o.assert_success();
    let r = read_json(&out.join("bench.json"));
    assert_eq!(r["quick"], true);
    assert!(r["machine"]["cores"].as_u64().unwrap_or(0) >= 1);
    for base in [
        "zenoh_round_trip",
        "zenoh_tls_round_trip",
        "iceoryx2_round_trip",
    ] {
        assert!(
            r["baselines"][base]["p50_us"].as_f64().unwrap_or(0.0) > 0.0,
            "{base} measured: {r:#}"
        );
    }
    let rows = &r["rows"];
    for row in ROWS {
        assert!(rows[row].is_object(), "row {row} in bench.json: {rows:#}");
    }

    transports_measured_against_their_own_baselines(&r);
    rows_measured_what_they_name(rows);
    every_target_judged(&r, &out, &o.stdout);

    assert!(
        !out.join("work").exists(),
        "the bench's scratch runs are removed"
    );
    assert!(
        processes_with("bench-peer").is_empty(),
        "no bench peer left running"
    );
}

/// Every size over plain TCP and over mutual TLS with the master's access
/// control, each against the zenoh baseline of its transport.
fn transports_measured_against_their_own_baselines(r: &Value) {
    let rows = &r["rows"];
    let auth = &rows["authorization"];
    assert_eq!(numbers(auth, "cases", "robots"), [1, 1, 3, 3, 8, 8]);
    let transports: Vec<&str> = auth["cases"]
        .as_array()
        .expect("cases")
        .iter()
        .filter_map(|c| c["transport"].as_str())
        .collect();
    assert_eq!(transports, ["tcp", "tls", "tcp", "tls", "tcp", "tls"]);
    for c in auth["cases"].as_array().expect("cases") {
        assert!(
            c["latency"]["n"].as_u64().unwrap_or(0) > 10,
            "authorization round trips measured: {c}"
        );
        let base = match c["transport"].as_str() {
            Some("tls") => &r["baselines"]["zenoh_tls_round_trip"],
            _ => &r["baselines"]["zenoh_round_trip"],
        };
        let ratio = c["ratio_p50"].as_f64().expect("ratio");
        let p50 = c["latency"]["p50_us"].as_f64().expect("p50");
        let base_p50 = base["p50_us"].as_f64().expect("baseline p50");
        assert!(
            (ratio - p50 / base_p50).abs() < 1e-9,
            "the ratio is over its own transport's baseline: {c}"
        );
    }
    let tls = &rows["tls_cost"];
    for k in ["tcp", "tls"] {
        assert!(tls[k]["p50_us"].as_f64().unwrap_or(0.0) > 0.0, "{tls}");
    }
    assert_eq!(
        tls["tls"]["p50_us"], r["baselines"]["zenoh_tls_round_trip"]["p50_us"],
        "the TLS cost is read from this run's baselines"
    );
    let tick = &rows["control_tick"];
    assert_eq!(tick["transport"], "tls");
    for k in ["latency", "tcp_latency"] {
        assert!(
            tick[k]["p50_us"].as_f64().unwrap_or(0.0) > 0.0,
            "control tick {k}: {tick}"
        );
    }
}

/// Each other row measured what it names: the four paper tasks in lockstep, both
/// fault signals, light fleets of every size, the net's verification, the glove
/// import, the studio's views, the teacher's long demonstrations.
fn rows_measured_what_they_name(rows: &Value) {
    let tasks = rows["lockstep"]["tasks"]
        .as_array()
        .expect("lockstep tasks");
    assert_eq!(tasks.len(), 4, "the four paper tasks: {tasks:#?}");
    for t in tasks {
        // A quick run runs each task once; its figure is that run's.
        assert_eq!(
            t["runs_real_time_factor"],
            json!([t["real_time_factor"]]),
            "{t}"
        );
        assert!(t["real_time_factor"].as_f64().unwrap_or(0.0) > 0.0, "{t}");
    }
    for k in ["sigkill", "sigstop"] {
        assert_eq!(
            rows["fault_detection"][k]["n"], 5,
            "{k}: one sample per signal"
        );
    }
    // Light agents running the real agent control take every state of a timed
    // program, at every size: the master authorized all of them.
    let scale = &rows["scale"];
    assert_eq!(numbers(scale, "cases", "agents"), [8, 64, 256]);
    for c in scale["cases"].as_array().expect("scale cases") {
        assert_eq!(
            c["authorized_states"].as_u64(),
            c["agents"]
                .as_u64()
                .map(|n| n * c["states_each"].as_u64().unwrap_or(0)),
            "every state authorized: {c}"
        );
    }
    assert_eq!(
        numbers(&rows["net_verification"], "decode_verify", "robots"),
        [20, 256]
    );
    let import = &rows["glove_import"];
    assert_eq!(import["size_mb"], 100);
    assert!(import["samples"].as_u64().unwrap_or(0) > 0, "{import}");
    assert!(import["peak_rss_kb"].as_u64().unwrap_or(0) > 0, "{import}");
    assert!(
        !rows["studio"]["views"]
            .as_array()
            .is_none_or(|v| v.is_empty()),
        "studio views: {}",
        rows["studio"]
    );
    let minutes: Vec<f64> = rows["teacher"]["long_demonstrations"]
        .as_array()
        .expect("long demonstrations")
        .iter()
        .filter_map(|d| d["minutes"].as_f64())
        .collect();
    assert!(
        minutes.contains(&60.0),
        "the judged 60 minutes: {minutes:?}"
    );
}

/// Every figure with a target is judged, in bench.json and in the table.
fn every_target_judged(r: &Value, out: &Path, stdout: &str) {
    let targets = r["targets"].as_array().expect("targets");
    let judged_rows: Vec<&str> = targets.iter().filter_map(|t| t["row"].as_str()).collect();
    for row in [
        "authorization",
        "control_tick",
        "lockstep",
        "fault_detection",
        "scale",
        "net_verification",
        "teacher",
        "studio",
    ] {
        assert!(judged_rows.contains(&row), "{row} judged: {judged_rows:?}");
    }
    let md = std::fs::read_to_string(out.join("bench.md")).expect("bench.md");
    assert_eq!(stdout, md, "the table printed is the table written");
    for row in ROWS {
        assert!(
            md.lines().any(|l| l.starts_with(&format!("| {row} |"))),
            "row {row} in the table:\n{md}"
        );
    }
    let verdicts = md
        .lines()
        .filter(|l| l.starts_with("| ") && (l.contains(" | met") || l.contains(" | **missed**")))
        .count();
    assert_eq!(verdicts, targets.len(), "a verdict per target:\n{md}");
    for t in targets {
        let v = t["verdict"].as_str().unwrap_or("?");
        assert!(
            [
                "met",
                "missed",
                "met_on_too_few_samples",
                "missed_on_too_few_samples",
                "not_measured"
            ]
            .contains(&v),
            "{t}"
        );
    }
    // A quick run's 5 kills are fewer than the target's 50, and it says so.
    assert!(
        md.lines()
            .any(|l| l.starts_with("| fault_detection |") && l.contains("(5 of ≥ 50 samples)")),
        "{md}"
    );
}
