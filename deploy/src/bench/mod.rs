//! `fleet bench`: the fleet measured against the transports' own limits, side by
//! side, in one run on one machine (ratios, because the machine is shared and
//! noisy), every figure that has a target judged met or missed.
//!
//! Layout:
//! - [`harness`]: runs the baselines and rows in order, writes bench.json and
//!   bench.md ([`report`]: what bench.json holds; [`table`]: bench.md); [`scratch`]:
//!   its work directory and waits;
//! - [`baseline`]: raw zenoh (over TCP and over mutual TLS) and iceoryx2
//!   ping-pongs between two processes, measured before and after the rows
//!   compared with them;
//! - [`bus`]: the two bus configurations (plain TCP; the fleet's mutual TLS with
//!   certificates made for the bench and, for a master, its access control);
//! - [`light_fleet`]: a real master with light agents ([`peer::light`]: the real
//!   agent control of many robots per process, on programs of timed waits), over
//!   either bus;
//! - [`runs`]: real runs of the four paper tasks, read by three rows;
//! - [`rows`]: one module per row, each a typed struct with units in its field
//!   names, carrying its [`target::Target`] when it has one;
//! - [`peer`]: the other side of the measurements, as processes (`fleet bench-peer`);
//! - [`stats`], [`target`]: latency summaries; targets and verdicts.
//!
//! bench.json: `machine {cores, cpu, os}`, `quick`, `wall_s`,
//! `baselines {zenoh_round_trip, zenoh_tls_round_trip, iceoryx2_round_trip}`
//! (each `n, p50_us, p99_us, mean_us` of the faster measurement and
//! `other_measurement`; the TLS one with the fleet's certificates and TLS
//! settings, no access control), `rows` (below),
//! and `targets`: every judged figure as `{row, what, measured, samples, target
//! {bound, limit, unit, relative_to, min_samples}, verdict}` with `verdict` one of
//! `met`, `missed`, `met_on_too_few_samples`, `missed_on_too_few_samples`,
//! `not_measured`. The rows, by key:
//! - `authorization`: last completion report of a synchronization sent → next
//!   authorization received, 1, 3 and 8 robots on every synchronization point,
//!   each over plain TCP (`--insecure`) and over mutual TLS with the master's
//!   access control; `cases[] {transport, robots, latency, ratio_p50}` (the ratio
//!   over the zenoh baseline of the same transport), `baseline_p50_us`,
//!   `baseline_tls_p50_us`; target p50 ≤ 1.3× raw zenoh, same transport;
//! - `tls_cost`: the raw zenoh round trip over TLS against TCP: `tcp`, `tls`
//!   (latencies), `ratio_p50`, `added_p50_us`, `added_p99_us`;
//! - `control_tick`: sensors published → every agent's commands received (task 1,
//!   lockstep, the bus on mutual TLS); `transport`, `latency {p50_us, p99_us,
//!   n}`, `ratio_p50`, and the same task over plain TCP: `tcp_latency`,
//!   `tcp_ratio_p50`; target (TLS) ≤ 1.5× raw iceoryx2 (the tick is shared
//!   memory; TLS reaches it only through the decisions every agent must have
//!   seen);
//! - `lockstep`: `tasks[] {task, robots, ticks_per_s, real_time_factor,
//!   physics_share, ipc_share, success, runs_real_time_factor}` (each task run 3
//!   times, 1 with `--quick`, round by round; the figures are those of the run of
//!   median real-time factor, `runs_real_time_factor` every run's in order; target
//!   ≥ 100× real time each, judged on the median) and
//!   `physics_only[] {robots, ticks_per_s, real_time_factor}` (1, 3, 8, 32 robots
//!   standing in task 1's scene, no agents);
//! - `fault_detection`: SIGKILL / SIGSTOP of 1 of 3 light agents → every other
//!   agent holding; `sigkill`, `sigstop` (latencies, one sample per signal, µs);
//!   target SIGKILL p99 ≤ 10 ms over ≥ 50 kills (the full run's count);
//! - `scale`: one master, 8, 64 and 256 light agents × 20 states;
//!   `cases[] {agents, states_each, authorized_states, authorizations_per_s,
//!   master_cpu_s, master_peak_rss_kb}`; targets for 256: ≥ 20,000 states/s,
//!   master peak < 100 MB;
//! - `net_verification`: `net_20x10 {build_s, verify_s}` in process (target verify
//!   ≤ 50 ms), `decode_verify[] {robots, states, seconds, runs, file_bytes,
//!   before_kb, peak_kb}` for 20 × 10 and 256 × 10 in a child process;
//! - `teacher`: `paper_tasks[] {task, pipeline}` (synthesis … compilation) and
//!   `long_demonstrations[] {minutes, samples, import_s, sync_s, segment_s,
//!   classify_s, total_s, style}` for 1, 10 and 60 minutes; target 60 min < 1 s;
//! - `glove_import`: `teacher import` of a 1 GiB CSV (100 MiB with `--quick`):
//!   `size_mb, csv_bytes, samples, seconds, peak_rss_kb, mcap_bytes,
//!   peak_bytes_per_sample, peak_bytes_per_csv_byte, csv_mb_per_s`;
//! - `studio`: `teacher studio-bench` on a 60-minute demonstration: `minutes,
//!   glove_samples, open_s, points, views[] {view, views, p50_ms, max_ms,
//!   bytes_per_hand}`; target p50 ≤ 20 ms per view;
//! - `resources`: a task 4 run's `processes {name: {cpu_s, peak_rss_kb,
//!   incarnations}}`, `wall_s`, `sim_s`.

pub mod baseline;
pub mod bus;
pub mod harness;
pub mod light_fleet;
pub mod peer;
pub mod report;
pub mod rows;
pub mod runs;
pub mod scratch;
pub mod stats;
pub mod table;
pub mod target;

use std::path::PathBuf;

use clap::Args;

pub use harness::bench;

/// Arguments of `fleet bench`.
#[derive(Debug, Args)]
pub struct BenchArgs {
    /// A smoke run: fewer samples, a smaller import (about two minutes).
    #[arg(long)]
    pub quick: bool,
    /// Where to write bench.json and bench.md (default: bench/UNIX-TIME).
    #[arg(long)]
    pub out: Option<PathBuf>,
}

/// How much each row measures.
#[derive(Debug, Clone, Copy)]
pub struct Sizes {
    /// Round trips per baseline measurement.
    pub pings: usize,
    /// Synchronizations per authorization case.
    pub sync_states: usize,
    /// Fleets per signal in the fault row.
    pub kills: usize,
    /// Fleet sizes of the scale row.
    pub scale: &'static [usize],
    /// Ticks per physics-only case.
    pub physics_ticks: u64,
    /// Runs of each paper task (the lockstep row judges their median).
    pub paper_rounds: usize,
    /// Pipelines per paper task.
    pub pipeline_reps: usize,
    /// Lengths of the long demonstrations, minutes.
    pub long_minutes: &'static [f64],
    /// Size of the glove CSV imported, MiB.
    pub import_mb: u64,
}

impl Sizes {
    /// `--quick`.
    pub const QUICK: Sizes = Sizes {
        pings: 300,
        sync_states: 40,
        kills: 5,
        scale: &[8, 64, 256],
        physics_ticks: 300,
        paper_rounds: 1,
        pipeline_reps: 3,
        long_minutes: &[1.0, 10.0, 60.0],
        import_mb: 100,
    };
    /// The full run: as many samples as the targets ask for.
    pub const FULL: Sizes = Sizes {
        pings: 3000,
        sync_states: 200,
        kills: 50,
        scale: &[8, 64, 256],
        physics_ticks: 2000,
        paper_rounds: 3,
        pipeline_reps: 10,
        long_minutes: &[1.0, 10.0, 60.0],
        import_mb: 1024,
    };
}
