//! Authorization round trip: the last completion report of a synchronization sent →
//! the next authorization received, with 1, 3 and 8 robots waiting on every
//! synchronization point (light agents in one process, a real master process),
//! over plain TCP and over the fleet's mutual TLS with the master's access
//! control, each against the raw zenoh round trip between two processes over the
//! same transport, measured in the same run.

use std::path::Path;
use std::time::Duration;

use anyhow::Result;
use serde::Serialize;

use manyhands_shared::runtime::OnLoss;

use super::{Line, fmt};
use crate::bench::baseline::Baseline;
use crate::bench::bus::{BenchPki, Transport};
use crate::bench::light_fleet;
use crate::bench::stats::Latency;
use crate::bench::target::{Judged, Target};

/// The row's key.
pub const NAME: &str = "authorization";

/// Issue 17, item 1 (and issue 12, item 6, for TLS): p50 at most 1.3 times the
/// raw zenoh round trip's over the same transport.
pub const TARGET: Target =
    Target::at_most(1.3, "×").times("raw zenoh round trip p50, same transport");

/// Robots waiting on every synchronization point, one case each.
pub const ROBOTS: [usize; 3] = [1, 3, 8];

/// One fleet size on one transport.
#[derive(Debug, Clone, Serialize)]
pub struct Case {
    /// The bus: `tcp` or `tls`.
    pub transport: Transport,
    /// Robots waiting on every synchronization point.
    pub robots: usize,
    /// Round trips measured.
    pub latency: Option<Latency>,
    /// Its p50 over the zenoh baseline's of the same transport.
    pub ratio_p50: Option<f64>,
}

/// The row.
#[derive(Debug, Clone, Serialize)]
pub struct Row {
    /// What is measured.
    pub what: &'static str,
    /// What it is compared with.
    pub baseline: &'static str,
    /// The target of every case.
    pub target: Target,
    /// The zenoh baseline's p50 over TCP, µs.
    pub baseline_p50_us: f64,
    /// The zenoh baseline's p50 over TLS, µs.
    pub baseline_tls_p50_us: f64,
    /// Per transport and fleet size.
    pub cases: Vec<Case>,
}

/// What [`measure`] measured: transport, robots, round trips.
pub type Measured = Vec<(Transport, usize, Option<Latency>)>;

/// Round trips for each of [`ROBOTS`] over TCP and TLS (one after the other, so
/// both meet the same minute of the machine), `states` synchronizations each.
pub fn measure(work: &Path, states: usize, pki: &BenchPki) -> Result<Measured> {
    let mut out = Vec::new();
    for n in ROBOTS {
        for transport in [Transport::Tcp, Transport::Tls] {
            let program = light_fleet::program(n, states, 0);
            // A fleet that measured nothing (its run aborted on a loss) is run
            // once more rather than leave the case empty.
            let mut rtt = Vec::new();
            for attempt in 0..2 {
                let fleet = light_fleet::start(
                    work,
                    &format!("auth{n}{}{attempt}", transport.scheme()),
                    &program,
                    &[(0..n).collect()],
                    OnLoss::Abort,
                    (transport == Transport::Tls).then_some(pki),
                )?;
                rtt = fleet
                    .finish(Duration::from_secs(120))?
                    .into_iter()
                    .flat_map(|s| s.rtt_ns)
                    .collect();
                if !rtt.is_empty() {
                    break;
                }
                tracing::warn!(
                    robots = n,
                    transport = transport.scheme(),
                    attempt,
                    "the fleet measured no round trip: running it again"
                );
            }
            out.push((transport, n, Latency::of_ns(&rtt)));
        }
    }
    Ok(out)
}

impl Row {
    /// The cases measured, each over the zenoh baseline of its transport.
    pub fn new(cases: Measured, tcp: &Baseline, tls: &Baseline) -> Row {
        let base = |t: Transport| match t {
            Transport::Tcp => tcp.p50_us(),
            Transport::Tls => tls.p50_us(),
        };
        Row {
            what: "last completion report sent → next authorization received",
            baseline: "raw zenoh round trip over the same transport",
            target: TARGET,
            baseline_p50_us: tcp.p50_us(),
            baseline_tls_p50_us: tls.p50_us(),
            cases: cases
                .into_iter()
                .map(|(transport, robots, latency)| Case {
                    transport,
                    robots,
                    ratio_p50: latency.map(|l| l.p50_us / base(transport)),
                    latency,
                })
                .collect(),
        }
    }

    /// Its lines: one per transport and fleet size.
    pub fn lines(&self) -> Vec<Line> {
        self.cases
            .iter()
            .map(|c| {
                let l = c.latency.as_ref();
                let t = c.transport.label();
                let base = match c.transport {
                    Transport::Tcp => self.baseline_p50_us,
                    Transport::Tls => self.baseline_tls_p50_us,
                };
                Line::plain(
                    format!("authorization round trip, {t}, {} robot(s)", c.robots),
                    format!(
                        "p50 {} µs, p99 {} µs (n {})",
                        fmt(l.map(|l| l.p50_us), 1),
                        fmt(l.map(|l| l.p99_us), 1),
                        l.map_or(0, |l| l.n)
                    ),
                )
                .against(format!("zenoh {t} p50 {} µs", fmt(Some(base), 1)))
                .judged(Judged::new(
                    NAME,
                    format!("{t}, {} robot(s): p50 over zenoh {t} p50", c.robots),
                    c.ratio_p50,
                    None,
                    self.target,
                ))
            })
            .collect()
    }
}
