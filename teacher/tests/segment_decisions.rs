//! Proposals that compile: `teacher segment`'s states, given the person's two
//! answers, lead the allocator to the same decision as the ground-truth states —
//! executable, style, bimanual class, the robots and their roles, the Table 5
//! decision — for the four paper tasks at ten seeds (task 4 at thirty) and two
//! noise levels (the default and the glove's worst), and compile to a program with
//! the same robots.

mod decide;

use decide::{decide, decision};
use manyhands_shared::PaperTask;
use manyhands_shared::catalog::Catalog;
use manyhands_shared::teaching::{StatesFile, TeachingData};
use manyhands_teacher::allocate::Allocation;
use manyhands_teacher::classify::Classification;
use manyhands_teacher::compile::{Input, compile, source_digest};
use manyhands_teacher::demo::assemble;
use manyhands_teacher::mapping::map;
use manyhands_teacher::segment::propose;
use manyhands_teacher::states::validate_states;
use manyhands_teacher::synth::{DEFAULT_NOISE, MAX_NOISE, SynthOptions, synthesize};

/// Seeds per task and noise level. Task 4 gets more: its two hands' boundaries
/// must come out together, and its right hand's 2 s hold between the lift and the
/// pull, far from any still anchor, is where a drifting velocity estimate shows.
fn seeds(task: PaperTask) -> u64 {
    if task == PaperTask::Task4 { 30 } else { 10 }
}

/// The robots of the compiled program, or why it did not compile.
fn compiled_robots(
    data: &TeachingData,
    states: &StatesFile,
    c: &Classification,
    a: &Allocation,
) -> Result<Vec<String>, String> {
    let catalog = Catalog::paper_default();
    let m = map(a, c, states, &catalog, None).map_err(|e| e.to_string())?;
    let p = compile(Input {
        task_name: "proposal",
        classification: c,
        allocation: a,
        mapping: &m,
        mapping_file: None,
        catalog: &catalog,
        source_digest: source_digest(data, states),
    })
    .map_err(|e| e.to_string())?;
    Ok(p.program
        .robots
        .iter()
        .map(|r| format!("{} {}", r.id, r.role))
        .collect())
}

#[test]
fn proposals_lead_to_the_ground_truth_decision() {
    let mut wrong = Vec::new();
    let mut cases = 0;
    for task in PaperTask::ALL {
        for noise in [DEFAULT_NOISE, MAX_NOISE] {
            for seed in 1..=seeds(task) {
                cases += 1;
                let case = format!("{task} noise {noise} seed {seed}");
                let s = synthesize(SynthOptions { task, seed, noise }).expect("synth");
                let data = assemble(s.log.clone(), Some(s.frames.clone()));
                let mut proposal = propose(&data);
                if let Err(e) = validate_states(&proposal, &data, "proposal") {
                    wrong.push(format!("{case}: the proposal is refused: {e}"));
                    continue;
                }
                // The person adds the two answers only they know.
                proposal.flipped = s.states.flipped;
                proposal.slipped = s.states.slipped;
                let (tc, ta) = decide(&data, &s.states);
                let (pc, pa) = decide(&data, &proposal);
                let (want, got) = (decision(&ta), decision(&pa));
                if want != got {
                    let rules: Vec<String> = pa
                        .rules
                        .iter()
                        .map(|r| format!("    rule {} {:?}: {}", r.rule, r.outcome, r.detail))
                        .collect();
                    wrong.push(format!(
                        "{case}:\n  ground truth: {want}\n  proposal:     {got}\n{}\n{}",
                        rules.join("\n"),
                        proposal.to_toml()
                    ));
                    continue;
                }
                let truth_program = compiled_robots(&data, &s.states, &tc, &ta);
                let proposal_program = compiled_robots(&data, &proposal, &pc, &pa);
                if truth_program != proposal_program {
                    wrong.push(format!(
                        "{case}: programs differ: ground truth {truth_program:?}, proposal {proposal_program:?}"
                    ));
                }
            }
        }
    }
    assert!(
        wrong.is_empty(),
        "{} of {cases} proposals decide otherwise than the ground truth:\n{}",
        wrong.len(),
        wrong.join("\n")
    );
}
