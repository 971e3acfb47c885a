//! Compiling the paper's tasks: the programs' robots and coordination match Table 5
//! and §4.3, compilation is deterministic (golden digest of task 4), and bad
//! programs, mappings and synchronisations are refused with a reason.

use manyhands_shared::PaperTask;
use manyhands_shared::catalog::Catalog;
use manyhands_shared::program::{CodecError, FleetProgram, Sync, decode_program, encode_program};
use manyhands_shared::task::Role;
use manyhands_teacher::compile::{CompileError, Compiled};
use manyhands_teacher::demo::assemble;
use manyhands_teacher::mapping::file::{MappingError, MappingFile};
use manyhands_teacher::pipeline::{Lesson, answers_in, compile_lesson};
use manyhands_teacher::synth::{DEFAULT_NOISE, SynthOptions, synthesize};

/// The committed content hash of task 4 (seed 1, default noise, default catalog).
/// If a change moves it on purpose, update it here and say why in the commit.
const TASK4_GOLDEN: &str = include_str!("golden/task4.hash");

fn compiled(task: PaperTask, mapping: Option<&str>) -> Result<Compiled, String> {
    compiled_for(task, mapping, Catalog::paper_default())
}

fn compiled_for(
    task: PaperTask,
    mapping: Option<&str>,
    catalog: Catalog,
) -> Result<Compiled, String> {
    let s = synthesize(SynthOptions {
        task,
        seed: 1,
        noise: DEFAULT_NOISE,
    })
    .expect("synth");
    let data = assemble(s.log.clone(), Some(s.frames.clone()));
    let file = mapping
        .map(|m| MappingFile::parse(m, "mapping.toml"))
        .transpose()
        .map_err(|e| e.to_string())?;
    let lesson = Lesson {
        data: &data,
        states: &s.states,
        answers: answers_in(&s.states, "states.toml").expect("answered"),
        catalog: &catalog,
        mapping_file: file.as_ref().map(|f| (f, "mapping.toml")),
    };
    compile_lesson(&lesson, task.as_str()).map_err(|e| e.to_string())
}

fn program(task: PaperTask) -> FleetProgram {
    compiled(task, None).expect("compiles").program
}

fn together(p: &FleetProgram) -> Vec<Vec<(String, String)>> {
    p.syncs
        .iter()
        .filter_map(|s| match s {
            Sync::Together { states } => Some(
                states
                    .iter()
                    .map(|&(r, i)| {
                        (
                            p.robots[r as usize].id.clone(),
                            p.machines[r as usize].states[i as usize].name.clone(),
                        )
                    })
                    .collect(),
            ),
            _ => None,
        })
        .collect()
}

fn waits(p: &FleetProgram) -> Vec<((String, String), (String, String))> {
    let name = |(r, i): (u16, u16)| {
        (
            p.robots[r as usize].id.clone(),
            p.machines[r as usize].states[i as usize].name.clone(),
        )
    };
    p.syncs
        .iter()
        .filter_map(|s| match s {
            Sync::AfterFinish { before, after } => Some((name(*before), name(*after))),
            _ => None,
        })
        .collect()
}

fn pair(a: &str, b: &str) -> (String, String) {
    (a.into(), b.into())
}

#[test]
fn task1_is_one_lift_robot_with_no_synchronisation() {
    let p = program(PaperTask::Task1);
    assert_eq!(p.robots.len(), 1);
    assert_eq!(p.robots[0].robot_type, "lift");
    assert!(p.syncs.is_empty());
    let names: Vec<&str> = p.machines[0]
        .states
        .iter()
        .map(|s| s.name.as_str())
        .collect();
    assert_eq!(names, ["approach", "grasp", "flip", "release"]);
}

#[test]
fn task2_lift_robot_rests_until_the_parallel_robot_supports() {
    let p = program(PaperTask::Task2);
    let roles: Vec<(&str, Role)> = p
        .robots
        .iter()
        .map(|r| (r.robot_type.as_str(), r.role))
        .collect();
    assert_eq!(roles, [("lift", Role::Right), ("parallel", Role::Support)]);
    assert_eq!(
        waits(&p),
        vec![(pair("parallel-1", "support"), pair("lift-1", "approach"))]
    );
}

#[test]
fn task3_two_lift_robots_perform_every_state_together() {
    let p = program(PaperTask::Task3);
    assert_eq!(
        p.robots.iter().map(|r| r.role).collect::<Vec<_>>(),
        [Role::Right, Role::Assist]
    );
    let t = together(&p);
    assert_eq!(t.len(), p.machines[0].states.len());
    assert!(
        t.contains(&vec![pair("lift-1", "lift"), pair("lift-2", "lift")]),
        "{t:?}"
    );
}

#[test]
fn task4_robots_pull_out_simultaneously_after_the_right_holds() {
    let p = program(PaperTask::Task4);
    let t = together(&p);
    assert!(
        t.contains(&vec![
            pair("lift-1", "pull_out"),
            pair("lift-2", "pull_out")
        ]),
        "{t:?}"
    );
    assert_eq!(
        waits(&p),
        vec![(
            pair("lift-1", "hold vertical"),
            pair("lift-2", "searching vertical")
        )]
    );
    let names: Vec<&str> = p.machines[0]
        .states
        .iter()
        .map(|s| s.name.as_str())
        .collect();
    assert_eq!(
        names,
        [
            "searching horizontal",
            "found",
            "grasp",
            "hold vertical",
            "Keep State",
            "pull_out",
            "Keep State (2)"
        ]
    );
}

#[test]
fn compiling_twice_gives_identical_bytes_and_the_golden_digest() {
    let a = compiled(PaperTask::Task4, None).expect("compiles");
    let b = compiled(PaperTask::Task4, None).expect("compiles");
    assert!(a.bytes == b.bytes, "two compilations differ");
    assert_eq!(
        a.hash.to_hex(),
        TASK4_GOLDEN.trim(),
        "task 4's program changed; see tests/golden/task4.hash"
    );
    let (back, hash) = decode_program(&a.bytes).expect("decodes");
    assert_eq!(hash, a.hash);
    assert_eq!(back, a.program);
}

/// The hash names what the robots do; the task's label is metadata beside it.
#[test]
fn the_label_alone_does_not_change_the_hash() {
    let a = compiled(PaperTask::Task4, None).expect("compiles");
    let mut renamed = a.program.clone();
    renamed.task.name = "my-chair-demo".into();
    let (bytes, hash) = encode_program(&renamed);
    assert_eq!(hash, a.hash, "renaming the task changed the program hash");
    assert_ne!(bytes, a.bytes, "the label is still written");
    let (back, _) = decode_program(&bytes).expect("decodes");
    assert_eq!(back.task.name, "my-chair-demo");
    let mut other = a.program.clone();
    other.machines[0].states[0].expected_ms += 1;
    assert_ne!(
        encode_program(&other).1,
        a.hash,
        "what a robot does is hashed"
    );
}

/// A program whose hash is right but which carries a speed or an event value that
/// is not a number (written by another tool, or by hand) is refused on load,
/// naming the step: no robot is commanded a NaN.
#[test]
fn a_value_that_is_not_a_number_is_refused_on_load() {
    use manyhands_shared::program::{Action, StopEvent};
    let a = compiled(PaperTask::Task1, None).expect("compiles");
    let mut speed = a.program.clone();
    let step = &mut speed.machines[0].states[0].steps[0];
    step.actions = vec![Action::Drive {
        speed_mps: f32::NAN,
    }];
    let mut event = a.program.clone();
    event.machines[0].states[0].steps[0].until = StopEvent::AnyOf {
        events: vec![
            StopEvent::Contact,
            StopEvent::ForceAbove {
                newtons: f32::INFINITY,
            },
        ],
    };
    for bad in [speed, event] {
        let (bytes, _) = encode_program(&bad);
        let e = decode_program(&bytes).expect_err("refused");
        assert!(
            e.to_string()
                .contains("step 0: a value that is not a finite number"),
            "{e}"
        );
    }
}

#[test]
fn damaged_programs_are_refused() {
    let c = compiled(PaperTask::Task1, None).expect("compiles");
    let n = c.bytes.len();
    assert!(matches!(
        decode_program(&c.bytes[..n - 10]),
        Err(CodecError::Truncated { .. })
    ));
    assert!(matches!(
        decode_program(&c.bytes[..20]),
        Err(CodecError::Truncated { .. })
    ));
    let mut other = c.bytes.clone();
    other[8] = 9;
    assert!(matches!(
        decode_program(&other),
        Err(CodecError::Version {
            found: 9,
            expected: manyhands_shared::program::codec::FORMAT_VERSION
        })
    ));
    let mut flipped = c.bytes.clone();
    flipped[n - 3] ^= 0x40;
    assert!(matches!(
        decode_program(&flipped),
        Err(CodecError::HashMismatch { .. })
    ));
    assert!(matches!(
        decode_program(b"not a program at all"),
        Err(CodecError::BadMagic)
    ));
}

#[test]
fn mapping_naming_a_behavior_the_robot_lacks_is_refused() {
    let m = "[[state]]\nrobot = 'parallel-1'\nname = 'support grasp'\n[[state.step]]\nactions = [{ behavior = 'lift', speed_mps = 0.05, comply = false }]\nuntil = { event = 'reached' }\n";
    // The paper's parallel robot lifts (its two DoF are jaws and lift): one whose
    // tool is jaws alone has no lift behavior.
    assert!(compiled(PaperTask::Task2, Some(m)).is_ok());
    let mut jaws_only = Catalog::paper_default();
    for t in &mut jaws_only.robot_type {
        if t.name == "parallel" {
            t.dof = 1;
        }
    }
    let e = compiled_for(PaperTask::Task2, Some(m), jaws_only).unwrap_err();
    assert!(
        e.contains("mapping.toml")
            && e.contains("state[0].step[0].actions[0]")
            && e.contains("has no behavior \"lift_up\""),
        "{e}"
    );
}

#[test]
fn mapping_naming_a_state_that_does_not_exist_is_refused() {
    let m = "[[state]]\nrobot = 'lift-1'\nname = 'dance'\n[[state.step]]\nactions = [{ behavior = 'hold' }]\nuntil = { event = 'timeout', ms = 100 }\n";
    let e = compiled(PaperTask::Task1, Some(m)).unwrap_err();
    assert!(
        e.contains("state[0].name") && e.contains("no state \"dance\""),
        "{e}"
    );
    let m = "[[state]]\nrobot = 'lift-9'\nname = 'grasp'\nstep = []\n";
    let e = compiled(PaperTask::Task1, Some(m)).unwrap_err();
    assert!(e.contains("state[0].robot") && e.contains("lift-9"), "{e}");
}

#[test]
fn mapping_with_an_unknown_behavior_or_field_is_refused_with_its_line() {
    let e = MappingFile::parse("[[state]]\nrobot='lift-1'\nname='grasp'\n[[state.step]]\nactions=[{behavior='fly'}]\nuntil={event='reached'}\n", "m.toml")
        .unwrap_err();
    assert!(
        matches!(e, MappingError::Parse { .. })
            && e.to_string().contains("fly")
            && e.to_string().contains("line 5"),
        "{e}"
    );
    let e = MappingFile::parse("colour = 'red'\n", "m.toml").unwrap_err();
    assert!(e.to_string().contains("colour"), "{e}");
}

#[test]
fn a_mapping_override_replaces_the_template() {
    let m = "[[state]]\nrobot = 'lift-1'\nname = 'grasp'\n[[state.step]]\nactions = [{ behavior = 'close_gripper', force_n = 40.0 }]\nuntil = { event = 'force_above', newtons = 36.0 }\n";
    let p = compiled(PaperTask::Task1, Some(m))
        .expect("compiles")
        .program;
    let grasp = &p.machines[0].states[1];
    assert_eq!(grasp.steps.len(), 1);
    assert_eq!(
        grasp.steps[0].timeout_ms, grasp.deadline_ms,
        "default timeout is the deadline"
    );
}

#[test]
fn no_step_times_out_after_its_state_is_overdue() {
    for task in PaperTask::ALL {
        let p = program(task);
        for m in &p.machines {
            for st in &m.states {
                assert!(st.deadline_ms > 0, "{task} {} {:?}", m.robot, st.name);
                for (i, step) in st.steps.iter().enumerate() {
                    assert!(
                        step.timeout_ms <= st.deadline_ms,
                        "{task} {} {:?} step {i}: times out at {} ms, after the state's {} ms deadline",
                        m.robot,
                        st.name,
                        step.timeout_ms,
                        st.deadline_ms
                    );
                }
            }
        }
    }
}

#[test]
fn the_support_robots_states_are_timed_as_their_steps() {
    // Task 2's support robot replicates no hand: the teacher times its states, and
    // each state's deadline is its own steps' timeout (once 19 s against 40 s).
    let p = program(PaperTask::Task2);
    let support = p
        .robots
        .iter()
        .position(|r| r.role == Role::Support)
        .expect("task 2 has a support robot");
    let timing: Vec<(&str, u32, Vec<u32>)> = p.machines[support]
        .states
        .iter()
        .map(|s| {
            (
                s.name.as_str(),
                s.deadline_ms,
                s.steps.iter().map(|x| x.timeout_ms).collect(),
            )
        })
        .collect();
    assert_eq!(
        timing,
        [
            ("support approach", 24_000, vec![24_000, 24_000, 24_000]),
            ("support grasp", 17_000, vec![17_000]),
            ("support", 19_000, vec![19_000]),
        ]
    );
}

#[test]
fn a_mapping_step_timing_out_after_its_state_is_refused() {
    let m = "[[state]]\nrobot = 'lift-1'\nname = 'grasp'\n[[state.step]]\nactions = [{ behavior = 'close_gripper', force_n = 40.0 }]\nuntil = { event = 'force_above', newtons = 36.0 }\ntimeout_ms = 900000\n";
    let e = compiled(PaperTask::Task1, Some(m)).unwrap_err();
    assert!(
        e.contains("mapping.toml")
            && e.contains("state[0].step[0].timeout_ms")
            && e.contains("900000 ms is past the state's deadline"),
        "{e}"
    );
}

#[test]
fn synchronisation_that_deadlocks_is_refused_naming_the_waiting_states() {
    // lift-2 must finish its pull-out before lift-1 starts holding vertically, but
    // lift-2 may only start searching once lift-1 held vertically: a cycle.
    let m = "[[sync]]\nsync = 'after_finish'\nbefore = 'lift-2/pull_out'\nafter = 'lift-1/hold vertical'\n";
    let e = compiled(PaperTask::Task4, Some(m)).unwrap_err();
    assert!(
        e.contains("deadlock") && e.contains("lift-1 \"hold vertical\"") && e.contains("waits for"),
        "{e}"
    );
    let bad = "[[sync]]\nsync = 'after_finish'\nbefore = 'lift-2/nap'\nafter = 'lift-1/grasp'\n";
    let e = compiled(PaperTask::Task4, Some(bad)).unwrap_err();
    assert!(
        e.contains("sync[0]") && e.contains("no state \"nap\""),
        "{e}"
    );
}

#[test]
fn not_executable_tasks_do_not_compile() {
    // Task 3 with the default catalog compiles; the failure path is covered by the
    // allocation tests. Here: the error type carries the rule.
    let e = CompileError::NotExecutable {
        rule: 7,
        reason: "needs 3 lift robots".into(),
    };
    assert!(e.to_string().contains("rule 7"));
}

/// Both checkers on one net: the same dead markings, the same verdict.
fn both_checks(net: &manyhands_shared::program::CoordinationNet) -> Result<usize, String> {
    use manyhands_shared::program::check::{Method, check_exhaustive, check_reduced};
    use manyhands_shared::program::explore::explore;
    use manyhands_shared::program::reduce::explore_reduced;
    let (full, reduced) = (explore(net, 1_000_000), explore_reduced(net, 1_000_000));
    assert!(full.complete && reduced.complete);
    let sorted = |mut d: Vec<manyhands_shared::program::Marking>| {
        d.sort();
        d
    };
    assert_eq!(sorted(reduced.dead.clone()), sorted(full.dead.clone()));
    assert!(reduced.markings <= full.markings);
    match (check_exhaustive(net), check_reduced(net)) {
        (Ok(Method::Exhaustive { markings, dead }), Ok(Method::Reduced { dead: d, .. })) => {
            assert_eq!(dead, d);
            Ok(markings)
        }
        (Err(a), Err(b)) => {
            assert_eq!(a, b);
            Err(a.to_string())
        }
        (a, b) => panic!("the checkers disagree: {a:?} vs {b:?}"),
    }
}

#[test]
fn the_reduced_check_agrees_with_the_exhaustive_one_on_the_paper_programs() {
    for task in PaperTask::ALL {
        let p = program(task);
        let markings = both_checks(&p.net).unwrap_or_else(|e| panic!("{task:?}: {e}"));
        assert!(markings > 1, "{task:?}");
    }
    // Task 4 with the cycle of the test above: both name the same waiting states.
    let mut p = program(PaperTask::Task4);
    let at = |robot: &str, state: &str| {
        let r = p.robot_index(robot).expect("robot");
        let s = p.machines[r].index_of(state).expect("state");
        (r as u16, s as u16)
    };
    let cycle = Sync::AfterFinish {
        before: at("lift-2", "pull_out"),
        after: at("lift-1", "hold vertical"),
    };
    p.syncs.push(cycle);
    let net = manyhands_shared::program::build_net(&p.machines, &p.syncs).expect("builds");
    let e = both_checks(&net).expect_err("deadlocks");
    assert!(
        e.contains("deadlock") && e.contains("lift-1 \"hold vertical\""),
        "{e}"
    );
}
