//! `teacher segment`.

use std::path::PathBuf;
use std::process::ExitCode;

use anyhow::{Context, Result};

use super::{DemoArgs, input};
use crate::segment::{compare, propose};
use crate::states::{load_states, validate_states};

/// Arguments of `teacher segment`.
#[derive(Debug, clap::Args)]
pub struct Args {
    #[command(flatten)]
    demo: DemoArgs,
    /// Where to write the proposed states (TOML, for a person to edit).
    #[arg(long)]
    out: Option<PathBuf>,
    /// A hand-made states file to measure the proposal against.
    #[arg(long)]
    compare: Option<PathBuf>,
    /// Print the comparison as JSON.
    #[arg(long)]
    json: bool,
}

/// Runs `teacher segment`.
pub fn run(a: Args) -> Result<ExitCode> {
    let demo = input::demo(&a.demo)?;
    let proposal = propose(&demo.data);
    if let Some(out) = &a.out {
        let text = format!(
            "# States proposed by `teacher segment` from {}.\n# Edit names and boundaries, add flipped/slipped, and feed it back with --states.\n{}",
            a.demo.demo.display(),
            proposal.to_toml()
        );
        manyhands_shared::fsutil::write_atomic(out, text.as_bytes())
            .with_context(|| format!("cannot write {}", out.display()))?;
    }
    let Some(truth_path) = &a.compare else {
        if a.out.is_none() {
            print!("{}", proposal.to_toml());
        } else if let Some(out) = &a.out {
            println!("wrote {} ({} states)", out.display(), proposal.states.len());
        }
        return Ok(ExitCode::SUCCESS);
    };
    let truth = load_states(truth_path)?;
    validate_states(&truth, &demo.data, &truth_path.display().to_string())?;
    let c = compare(&truth, &proposal, &demo.data);
    if let Some(out) = &a.out {
        // Said on stderr: stdout is the comparison (JSON with --json).
        eprintln!("wrote {} ({} states)", out.display(), proposal.states.len());
    }
    if a.json {
        println!("{}", serde_json::to_string_pretty(&c)?);
        return Ok(ExitCode::SUCCESS);
    }
    println!(
        "{:<6} {:<24} {:>16}  {:>5}  {:>9} {:>9}  proposed",
        "hand", "state", "interval ms", "IoU", "Δstart", "Δend"
    );
    for m in &c.matches {
        let fmt_err = |e: Option<f64>| {
            e.map(|v| format!("{v:+.0} ms"))
                .unwrap_or_else(|| "—".into())
        };
        println!(
            "{:<6} {:<24} {:>7}–{:<8} {:>5.2}  {:>9} {:>9}  {}",
            m.truth.hand.as_str(),
            m.truth.name,
            m.truth.start_ms,
            m.truth.end_ms,
            m.iou,
            fmt_err(m.start_error_ms),
            fmt_err(m.end_error_ms),
            m.proposed
                .as_ref()
                .map(|p| format!("{} {}–{}", p.name, p.start_ms, p.end_ms))
                .unwrap_or_else(|| "none".into())
        );
    }
    println!(
        "mean IoU {:.3} over {} states; mean boundary error {:.0} ms; missed grasp states: {}",
        c.mean_iou,
        c.matches.len(),
        c.mean_boundary_error_ms,
        if c.missed_grasps.is_empty() {
            "none".to_string()
        } else {
            c.missed_grasps
                .iter()
                .map(|s| format!("{} {:?}", s.hand, s.name))
                .collect::<Vec<_>>()
                .join(", ")
        }
    );
    if c.unmatched.is_empty() {
        println!("every proposed state matches a hand-made state");
    } else {
        println!("proposed states matching no hand-made state:");
        for u in &c.unmatched {
            println!(
                "  {:<6} {:<24} {:>7}–{:<8} peak {:.1} N ({:.1} kgf) at {:.2} s",
                u.proposed.hand.as_str(),
                u.proposed.name,
                u.proposed.start_ms,
                u.proposed.end_ms,
                u.peak_force_n,
                manyhands_shared::task::n_to_kgf(u.peak_force_n),
                u.peak_at_ms / 1000.0
            );
        }
    }
    Ok(ExitCode::SUCCESS)
}
