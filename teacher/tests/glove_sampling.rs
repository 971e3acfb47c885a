//! Real glove sampling: the proposals keep every grasp state and the decision when
//! the link loses samples (up to 20 %), stamps them off by up to ±10 ms, loses one
//! glove for up to 1 s, and the two gloves' clocks are off the video's by up to
//! 50 ms and drift against it by up to 0.5 % — each alone and all together, over
//! seeds, for the four paper tasks.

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
fn conditions(seed: u64, active: (Hand, f64, f64)) -> Vec<(&'static str, Sampling)> {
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
        ),
        (
            "±10 ms stamps",
            Sampling {
                jitter_ms: 10.0,
                ..none
            },
        ),
        ("1 s gap", Sampling { gap: Some(gap), ..none }),
        (
            "clocks 50 ms, ±0.5 %",
            Sampling {
                right_clock,
                left_clock,
                ..none
            },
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
        ),
    ]
}

#[test]
fn proposals_keep_every_grasp_and_the_decision_under_a_wireless_gloves_sampling() {
    let mut wrong = Vec::new();
    let mut cases = 0;
    let mut ious = Vec::new();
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
            for (name, sampling) in conditions(seed, active) {
                cases += 1;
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
                    if m.iou < KEPT_IOU {
                        wrong.push(format!(
                            "{case}: grasp {} {}–{} ms best IoU {:.2} ({:?})",
                            m.truth.hand, m.truth.start_ms, m.truth.end_ms, m.iou, m.proposed
                        ));
                    }
                }
                let (_, a) = decide(&data, &proposal);
                let got = decision(&a);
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
    assert!(
        wrong.is_empty(),
        "{} problems over {cases} cases:\n{}",
        wrong.len(),
        wrong.join("\n")
    );
}
