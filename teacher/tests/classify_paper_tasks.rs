//! Each synthesised paper task classifies as the paper says (Tables 4 and 5): tasks
//! 1–3 one hand, task 4 two hands; task 1 flip non-slip, task 2 flip and slip, task 3
//! lift, task 4 flip non-slip with an asymmetric (pull-apart) coordination.

use manyhands_shared::task::{BimanualClass, GraspOrientation, ManipulationStyle};
use manyhands_shared::{Hand, PaperTask};
use manyhands_teacher::classify::{AnswerSource, Answers, Classification, classify};
use manyhands_teacher::demo::assemble;
use manyhands_teacher::features::Signals;
use manyhands_teacher::states::validate_states;
use manyhands_teacher::synth::{DEFAULT_NOISE, SynthOptions, synthesize};

fn classified(task: PaperTask, seed: u64) -> Classification {
    let s = synthesize(SynthOptions {
        task,
        seed,
        noise: DEFAULT_NOISE,
    })
    .expect("synth");
    let data = assemble(s.log.clone(), Some(s.frames.clone()));
    validate_states(&s.states, &data, "truth").expect("ground truth is valid");
    let answers = Answers {
        flipped: s.states.flipped.expect("synth answers"),
        flipped_from: AnswerSource::StatesFile,
        slipped: s.states.slipped.expect("synth answers"),
        slipped_from: AnswerSource::StatesFile,
    };
    classify(&Signals::new(&data), &s.states, answers)
}

#[test]
fn paper_tasks_classify_as_table_5() {
    let expected = [
        (
            PaperTask::Task1,
            vec![Hand::Right],
            ManipulationStyle::FlipNonSlip,
            BimanualClass::None,
            2,
        ),
        (
            PaperTask::Task2,
            vec![Hand::Right],
            ManipulationStyle::FlipSlip,
            BimanualClass::None,
            3,
        ),
        (
            PaperTask::Task3,
            vec![Hand::Right],
            ManipulationStyle::LiftPull,
            BimanualClass::None,
            1,
        ),
        (
            PaperTask::Task4,
            vec![Hand::Right, Hand::Left],
            ManipulationStyle::FlipNonSlip,
            BimanualClass::Asymmetric,
            5,
        ),
    ];
    for seed in [1, 5] {
        for (task, hands, style, bimanual, column) in &expected {
            let c = classified(*task, seed);
            assert_eq!(&c.hands_used, hands, "{task}: {:?}", c.reasons);
            assert_eq!(c.style, *style, "{task}");
            assert_eq!(c.bimanual, *bimanual, "{task}: {:?}", c.reasons);
            assert_eq!(c.table1_column, *column, "{task}");
        }
    }
}

#[test]
fn every_grasp_is_vertical_as_fig_16() {
    for task in PaperTask::ALL {
        let c = classified(task, 3);
        for f in c.states.iter().filter(|f| f.name == "grasp") {
            assert_eq!(
                f.grasp,
                GraspOrientation::Vertical,
                "{task} {} grasp",
                f.hand
            );
        }
    }
}

#[test]
fn forces_agree_with_fig_15_and_table_5() {
    let kgf = |n: f64| n / 9.806_65;
    let peak = |c: &Classification, hand: Hand| {
        c.states
            .iter()
            .filter(|f| f.hand == hand)
            .map(|f| f.peak_force_n)
            .fold(0.0, f64::max)
    };
    for task in [PaperTask::Task1, PaperTask::Task2] {
        let p = kgf(peak(&classified(task, 2), Hand::Right));
        assert!(
            p < 5.0,
            "{task}: {p:.2} kgf, the paper: no greater than 5 kgf"
        );
    }
    let p3 = kgf(peak(&classified(PaperTask::Task3, 2), Hand::Right));
    assert!(
        p3 > 5.0,
        "task3: {p3:.2} kgf, the paper: greater than 5 kgf"
    );
    let c4 = classified(PaperTask::Task4, 2);
    let (r, l) = (kgf(peak(&c4, Hand::Right)), kgf(peak(&c4, Hand::Left)));
    assert!(r <= 5.0, "task4 right {r:.2} kgf");
    assert!(
        (6.0..=7.5).contains(&l),
        "task4 left {l:.2} kgf, the paper: close to 7 kgf"
    );
}

#[test]
fn task4_windows_and_pull_out_match_section_4_2() {
    let c = classified(PaperTask::Task4, 4);
    let window = |hand: Hand| {
        let fs: Vec<_> = c.states.iter().filter(|f| f.hand == hand).collect();
        (
            fs.iter().map(|f| f.start_ms).fold(f64::MAX, f64::min),
            fs.iter().map(|f| f.end_ms).fold(0.0, f64::max),
        )
    };
    assert_eq!(window(Hand::Right), (5000.0, 20000.0));
    assert_eq!(window(Hand::Left), (13000.0, 20000.0));
    let pull = |hand: Hand| {
        c.states
            .iter()
            .find(|f| f.hand == hand && f.name == "pull_out")
            .expect("pull_out")
            .clone()
    };
    let (r, l) = (pull(Hand::Right), pull(Hand::Left));
    assert!(
        r.start_ms >= 15000.0 && r.end_ms <= 17500.0,
        "pull-out within 15–17 s"
    );
    assert!(
        r.displacement_m.y * l.displacement_m.y < 0.0,
        "the hands move in opposite directions: {:?} {:?}",
        r.displacement_m,
        l.displacement_m
    );
}
