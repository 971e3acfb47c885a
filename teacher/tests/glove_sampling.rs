//! Real glove sampling: how well the proposals keep every grasp state (IoU ≥ 0.7
//! against the hand-made states) and the decision when the link loses samples (up
//! to 20 %), stamps them off by up to ±10 ms, loses one glove for 1 s, and the two
//! gloves' clocks are off the video's by up to 50 ms and drift against it by up to
//! 0.5 % — each alone and all together, over seeds, for the four paper tasks.
//!
//! The goal is every grasp and every decision under every condition. Reached for
//! stamps off by ±10 ms; not yet for the rest (a 1 s gap over a short grasp, task
//! 4's 0.7 s left grasp losing its `found` to a neighbour under losses, clocks
//! that push an already late grasp boundary past the bar, and the pull no longer
//! seen as done together by both hands). Each condition has the floor it reaches
//! today: a change that keeps fewer fails, one that keeps more raises the floor.

mod decide;

use decide::{decide, decision};
use manyhands_shared::{Hand, PaperTask};
use manyhands_teacher::demo::assemble;
use manyhands_teacher::segment::{compare, propose};
use manyhands_teacher::synth::sampling::{ClockError, Gap, Sampling};
use manyhands_teacher::synth::{DEFAULT_NOISE, SynthOptions, synthesize};

/// Seeds per task and condition.
const SEEDS: u64 = 6;
/// A grasp is kept when a proposed state overlaps it at least this much (IoU).
const KEPT_IOU: f64 = 0.7;

/// The conditions, by name; the gap falls in `active`'s hand, between its times.
/// Each condition's floors: the shares of grasps kept and of decisions kept.
type Floors = (f64, f64);

fn conditions(seed: u64, active: (Hand, f64, f64)) -> Vec<(&'static str, Sampling, Floors)> {
    let (hand, from, to) = active;
    // The gap somewhere in the hand's activity, from the seed.
    let share = (seed.wrapping_mul(0x9E37_79B9_7F4A_7C15) >> 11) as f64 / (1u64 << 53) as f64;
    let gap = Gap {
        hand,
        start_ms: from + share * (to - from - 1000.0).max(0.0),
        len_ms: 1000.0,
    };
    let right_clock = ClockError {
        offset_ms: 50.0,
        drift: 0.005,
    };
    let left_clock = ClockError {
        offset_ms: 0.0,
        drift: -0.005,
    };
    let none = Sampling::default();
    vec![
        (
            "20 % lost",
            Sampling {
                drop_share: 0.2,
                ..none
            },
            (0.9, 1.0),
        ),
        (
            "±10 ms stamps",
            Sampling {
                jitter_ms: 10.0,
                ..none
            },
            (1.0, 1.0),
        ),
        (
            "1 s gap",
            Sampling {
                gap: Some(gap),
                ..none
            },
            (0.8, 0.875),
        ),
        (
            "clocks 50 ms, ±0.5 %",
            Sampling {
                right_clock,
                left_clock,
                ..none
            },
            (0.93, 0.95),
        ),
        (
            "all together",
            Sampling {
                drop_share: 0.2,
                jitter_ms: 10.0,
                gap: Some(gap),
                right_clock,
                left_clock,
            },
            (0.63, 0.79),
        ),
    ]
}

#[test]
fn proposals_under_a_wireless_gloves_sampling_keep_grasps_and_decisions_above_their_floors() {
    let mut wrong = Vec::new();
    let mut cases = 0;
    let mut ious = Vec::new();
    // Per condition: (grasps kept, grasps, decisions kept, cases, IoU sum).
    let mut table: Vec<(&'static str, [f64; 5], Floors)> = Vec::new();
    for task in PaperTask::ALL {
        for seed in 1..=SEEDS {
            let s = synthesize(SynthOptions {
                task,
                seed,
                noise: DEFAULT_NOISE,
            })
            .expect("synth");
            let truth_data = assemble(s.log.clone(), Some(s.frames.clone()));
            let (_, truth_alloc) = decide(&truth_data, &s.states);
            let want = decision(&truth_alloc);
            // The gap in one working hand (each in turn, by seed), inside its activity.
            let working: Vec<(Hand, f64, f64)> = [Hand::Right, Hand::Left]
                .into_iter()
                .filter_map(|h| {
                    let mine = s
                        .states
                        .states
                        .iter()
                        .filter(|x| x.hand == h && x.name != "Idle" && x.name != "Keep State");
                    mine.fold(None, |acc: Option<(Hand, f64, f64)>, x| match acc {
                        Some((h, a, b)) => Some((h, a.min(x.start_ms), b.max(x.end_ms))),
                        None => Some((h, x.start_ms, x.end_ms)),
                    })
                })
                .collect();
            let active = working[seed as usize % working.len()];
            for (name, sampling, floors) in conditions(seed, active) {
                cases += 1;
                if !table.iter().any(|(n, _, _)| *n == name) {
                    table.push((name, [0.0; 5], floors));
                }
                let row = table.iter().position(|(n, _, _)| *n == name).expect("row");
                let case = format!("{task} seed {seed}, {name}");
                let log = sampling.apply(&s.log, seed);
                let data = assemble(log, Some(s.frames.clone()));
                let mut proposal = propose(&data);
                proposal.flipped = s.states.flipped;
                proposal.slipped = s.states.slipped;
                let cmp = compare(&s.states, &proposal, &data);
                for m in cmp
                    .matches
                    .iter()
                    .filter(|m| m.truth.name.contains("grasp"))
                {
                    ious.push(m.iou);
                    table[row].1[1] += 1.0;
                    table[row].1[4] += m.iou;
                    if m.iou >= KEPT_IOU {
                        table[row].1[0] += 1.0;
                    }
                    if m.iou < KEPT_IOU {
                        wrong.push(format!(
                            "{case}: grasp {} {}–{} ms best IoU {:.2} ({:?})",
                            m.truth.hand, m.truth.start_ms, m.truth.end_ms, m.iou, m.proposed
                        ));
                    }
                }
                let (_, a) = decide(&data, &proposal);
                let got = decision(&a);
                table[row].1[3] += 1.0;
                if got == want {
                    table[row].1[2] += 1.0;
                }
                if got != want {
                    wrong.push(format!("{case}: decides {got}\n  instead of {want}"));
                }
            }
        }
    }
    let mean = ious.iter().sum::<f64>() / ious.len().max(1) as f64;
    eprintln!(
        "{cases} cases, {} grasps, mean grasp IoU {mean:.3}",
        ious.len()
    );
    let mut under = Vec::new();
    for (name, [kept, grasps, same, n, iou], (grasp_floor, decision_floor)) in &table {
        let line = format!(
            "| {name} | {kept}/{grasps} grasps kept | mean IoU {:.2} | {same}/{n} decisions kept |",
            iou / grasps
        );
        eprintln!("{line}");
        if kept / grasps < *grasp_floor || same / n < *decision_floor {
            under.push(format!(
                "{line} under its floors {grasp_floor}, {decision_floor}"
            ));
        }
    }
    eprintln!("{}", wrong.join("\n"));
    assert!(
        under.is_empty(),
        "{}\nwhat was missed:\n{}",
        under.join("\n"),
        wrong.join("\n")
    );
}
