//! `teacher segment` on the four synthesised paper tasks agrees with the ground truth
//! (issue: mean IoU ≥ 0.8 and no missed grasp state at the default noise).

use manyhands_shared::PaperTask;
use manyhands_teacher::demo::assemble;
use manyhands_teacher::segment::{compare, propose};
use manyhands_teacher::synth::{DEFAULT_NOISE, SynthOptions, synthesize};

fn agreement(task: PaperTask, seed: u64, noise: f64) -> (f64, usize, String) {
    let s = synthesize(SynthOptions { task, seed, noise }).expect("valid options");
    let data = assemble(s.log.clone(), Some(s.frames.clone()));
    let proposal = propose(&data);
    let c = compare(&s.states, &proposal, &data);
    let mut report = String::new();
    for m in &c.matches {
        report.push_str(&format!(
            "  {:5} {:22} {:>6}-{:>6}  iou {:.2}  proposed {:?}\n",
            m.truth.hand.as_str(),
            m.truth.name,
            m.truth.start_ms,
            m.truth.end_ms,
            m.iou,
            m.proposed
                .as_ref()
                .map(|p| (p.name.clone(), p.start_ms, p.end_ms))
        ));
    }
    (c.mean_iou, c.missed_grasps.len(), report)
}

#[test]
fn proposals_agree_with_ground_truth_on_every_paper_task() {
    for task in PaperTask::ALL {
        for seed in [1, 2, 3] {
            let (mean, missed, report) = agreement(task, seed, DEFAULT_NOISE);
            eprintln!("{task} seed {seed}: mean IoU {mean:.3}, missed grasps {missed}\n{report}");
            assert!(
                mean >= 0.8,
                "{task} seed {seed}: mean IoU {mean:.3} < 0.8\n{report}"
            );
            assert_eq!(missed, 0, "{task} seed {seed}: missed a grasp\n{report}");
        }
    }
}
