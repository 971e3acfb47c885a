//! The harness: runs the baselines and the rows in order (each baseline measured
//! before and after the rows compared with it), shows progress, judges every figure
//! that has a target, writes bench.json and bench.md, removes its scratch runs.

use std::path::PathBuf;
use std::process::ExitCode;
use std::time::Instant;

use anyhow::{Context, Result};

use super::baseline::{Baseline, Baselines, iox_ping_pong, zenoh_ping_pong};
use super::bus::BenchPki;
use super::report::machine;
pub use super::report::{Machine, Report};
use super::rows::{self, Rows};
use super::runs::{paper_run, paper_runs};
use super::scratch::work_dir;
use super::{BenchArgs, Sizes};
use crate::progress::Progress;

/// How many rows the progress counts.
const STEPS: u64 = 11;

/// Measures everything; `out` holds the scratch runs meanwhile.
fn measure(out: &std::path::Path, sizes: &Sizes) -> Result<(Baselines, Rows)> {
    let work = work_dir(out)?;
    let mut progress = Progress::new("bench", STEPS);
    let pki = BenchPki::make(&work)?;
    let tcp_before = zenoh_ping_pong(&work, sizes.pings, None)?;
    let tls_before = zenoh_ping_pong(&work, sizes.pings, Some(&pki))?;
    let auth = rows::authorization::measure(&work, sizes.sync_states, &pki)?;
    let zenoh = Baseline::faster(tcp_before, zenoh_ping_pong(&work, sizes.pings, None)?);
    let zenoh_tls = Baseline::faster(tls_before, zenoh_ping_pong(&work, sizes.pings, Some(&pki))?);
    let authorization = rows::authorization::Row::new(auth, &zenoh, &zenoh_tls);
    progress.step("authorization round trip");
    let tls_cost = rows::tls::Row::new(&zenoh, &zenoh_tls);
    progress.step("TLS cost");
    let iox_before = iox_ping_pong(sizes.pings)?;
    let runs = paper_runs(&work, sizes.paper_rounds)?;
    let task1_tcp = paper_run(&work, "task1", true, 0)?;
    let iox = Baseline::faster(iox_before, iox_ping_pong(sizes.pings)?);
    let control_tick = rows::control_tick::Row::new(&runs[0][0], &task1_tcp, &iox);
    progress.step("control tick");
    let lockstep = rows::lockstep::measure(&runs, sizes.physics_ticks)?;
    progress.step("lockstep simulation");
    let fault_detection = rows::fault::measure(&work, sizes.kills)?;
    progress.step("fault detection");
    let scale = rows::scale::measure(&work, sizes.scale)?;
    progress.step("scale");
    let net_verification = rows::net::measure(&work)?;
    progress.step("net verification");
    let teacher = rows::teacher::measure(sizes.pipeline_reps, sizes.long_minutes)?;
    progress.step("teacher");
    let glove_import = rows::import::measure(sizes.import_mb)?;
    progress.step("glove import");
    let studio = rows::studio::measure(&work)?;
    progress.step("studio");
    let resources = rows::resources::Row::new(&runs[3][0]);
    progress.step("resources");
    progress.finish();
    let _ = std::fs::remove_dir_all(&work);
    Ok((
        Baselines {
            zenoh_round_trip: zenoh,
            zenoh_tls_round_trip: zenoh_tls,
            iceoryx2_round_trip: iox,
        },
        Rows {
            authorization,
            tls_cost,
            control_tick,
            lockstep,
            fault_detection,
            scale,
            net_verification,
            teacher,
            glove_import,
            studio,
            resources,
        },
    ))
}

/// Runs `fleet bench`.
pub fn bench(a: BenchArgs) -> Result<ExitCode> {
    let sizes = if a.quick { Sizes::QUICK } else { Sizes::FULL };
    let out = a.out.clone().unwrap_or_else(|| {
        PathBuf::from("bench").join(
            std::time::SystemTime::now()
                .duration_since(std::time::UNIX_EPOCH)
                .map(|d| d.as_secs())
                .unwrap_or(0)
                .to_string(),
        )
    });
    std::fs::create_dir_all(&out).with_context(|| format!("cannot create {}", out.display()))?;
    let started = Instant::now();
    let measured = measure(&out, &sizes);
    // A failed row leaves no scratch runs behind either.
    let _ = std::fs::remove_dir_all(out.join("work"));
    let (baselines, rows) = measured?;
    let report = Report {
        machine: machine(),
        quick: a.quick,
        wall_s: started.elapsed().as_secs_f64(),
        baselines,
        targets: rows.judged(),
        rows,
    };
    let md = super::table::markdown(&report);
    manyhands_shared::fsutil::write_atomic(
        &out.join("bench.json"),
        serde_json::to_string_pretty(&report)?.as_bytes(),
    )?;
    manyhands_shared::fsutil::write_atomic(&out.join("bench.md"), md.as_bytes())?;
    print!("{md}");
    eprintln!(
        "fleet bench: wrote {} and {}",
        out.join("bench.json").display(),
        out.join("bench.md").display()
    );
    Ok(ExitCode::SUCCESS)
}
