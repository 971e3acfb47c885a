//! `fleet bench --quick` runs through and writes a well-formed report (speed itself
//! is never asserted: the figures are for the closing notes).

use std::time::Duration;

use manyhands_tests::{fleet, fleet_lock, processes_with, read_json};

#[test]
fn quick_bench_completes_and_writes_its_table() {
    let _guard = fleet_lock();
    let dir = tempfile::tempdir().expect("temp dir");
    let out = dir.path().join("bench");
    let o = fleet(
        &["bench", "--quick", "--out", out.to_str().expect("utf-8")],
        Duration::from_secs(300),
    );
    o.assert_success();
    let r = read_json(&out.join("bench.json"));
    assert_eq!(r["quick"], true);
    assert!(r["machine"]["cores"].as_u64().unwrap_or(0) >= 1);
    for base in ["zenoh_round_trip", "iceoryx2_round_trip"] {
        assert!(
            r["baselines"][base]["p50_us"].as_f64().unwrap_or(0.0) > 0.0,
            "{base} measured: {r:#}"
        );
    }
    let rows: Vec<u64> = r["rows"]
        .as_array()
        .expect("rows")
        .iter()
        .filter_map(|x| x["row"].as_u64())
        .collect();
    assert_eq!(rows, [1, 2, 3, 4, 5, 6, 7]);
    for c in r["rows"][0]["cases"].as_array().expect("row 1 cases") {
        assert!(
            c["latency"]["n"].as_u64().unwrap_or(0) > 10,
            "authorization round trips measured: {c}"
        );
        assert!(c["ratio_p50"].as_f64().is_some());
    }
    for k in ["SIGKILL", "SIGSTOP"] {
        assert_eq!(r["rows"][3][k]["n"], 5, "{k}: one sample per kill");
    }
    let md = std::fs::read_to_string(out.join("bench.md")).expect("bench.md");
    assert_eq!(o.stdout, md, "the table printed is the table written");
    for row in 1..=7 {
        assert!(
            md.lines().any(|l| l.starts_with(&format!("| {row} |"))),
            "row {row} in the table:\n{md}"
        );
    }
    assert!(
        !out.join("work").exists(),
        "the bench's scratch runs are removed"
    );
    assert!(
        processes_with("bench-peer").is_empty(),
        "no bench peer left running"
    );
}
