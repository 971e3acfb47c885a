//! The coordination net in PNML, checked by a tool nobody here wrote: pm4py reads
//! each file the teacher writes (`compile --emit pnml`, `inspect --emit pnml`),
//! builds its reachability graph under place/transition firing, and must find what
//! our checker reports — as many reachable markings, no dead marking but the final
//! one, the final marking reachable — for the four paper tasks through the binary,
//! and for seeded generated nets (joint starts, waits, supports, delays), including
//! deadlocking ones, whose dead markings must be the same. A rendering that cannot be
//! written leaves no file behind and names the path.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::Duration;

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde_json::Value;

use manyhands_shared::program::check::{NetError, check};
use manyhands_shared::program::explore::explore;
use manyhands_shared::program::pnml::to_pnml;
use manyhands_shared::program::reduce::explore_reduced;
use manyhands_shared::program::{CoordinationNet, Marking, StateMachine, Sync, build_net};
use manyhands_tests::{python, python_script, run, synth_and_compile, teacher};

fn s(p: &Path) -> String {
    p.to_string_lossy().into_owned()
}

/// pm4py's findings for each file, keyed by path.
fn pm4py(paths: &[PathBuf]) -> BTreeMap<String, Value> {
    let out = run(
        Command::new(python())
            .arg(python_script("pnml_check.py"))
            .args(paths),
        Duration::from_secs(120),
    );
    out.assert_success();
    let v: Value = serde_json::from_str(out.stdout.trim()).expect("the checker prints JSON");
    v.as_object()
        .expect("an object")
        .iter()
        .map(|(k, v)| (k.clone(), v.clone()))
        .collect()
}

/// `(reachable markings, dead markings)` from `teacher compile`'s or `inspect`'s line
/// "net: all N reachable markings explored, D dead (the final marking)".
fn our_figures(stdout: &str) -> (usize, usize) {
    let figures = || -> Option<(usize, usize)> {
        let rest = &stdout[stdout.find("net: all ")? + "net: all ".len()..];
        let (n, rest) = rest.split_once(" reachable markings explored, ")?;
        let (d, _) = rest.split_once(" dead")?;
        Some((n.parse().ok()?, d.parse().ok()?))
    };
    figures().unwrap_or_else(|| panic!("no exhaustive check figures in:\n{stdout}"))
}

/// The DOT render's label of each net node (`p3`, `t0`), unescaped.
fn dot_labels(dot: &str) -> BTreeMap<String, String> {
    let mut out = BTreeMap::new();
    for line in dot.lines().map(str::trim) {
        let Some((id, rest)) = line.split_once(" [") else {
            continue;
        };
        let is_net_node = (id.starts_with('p') || id.starts_with('t'))
            && id.len() > 1
            && id[1..].chars().all(|c| c.is_ascii_digit());
        let Some(start) = rest.find("tooltip=\"") else {
            continue;
        };
        if !is_net_node {
            continue;
        }
        let mut label = String::new();
        let mut chars = rest[start + "tooltip=\"".len()..].chars();
        while let Some(c) = chars.next() {
            match c {
                '"' => break,
                '\\' => label.extend(chars.next()),
                c => label.push(c),
            }
        }
        out.insert(id.to_string(), label);
    }
    out
}

/// A marking as the checker script prints it: place ids sorted as strings.
fn ids(m: &Marking) -> Vec<String> {
    let mut v: Vec<String> = m.places().iter().map(|p| format!("p{p}")).collect();
    v.sort();
    v
}

fn str_list(v: &Value) -> Vec<String> {
    v.as_array()
        .expect("a list")
        .iter()
        .map(|x| x.as_str().expect("a string").to_string())
        .collect()
}

fn markings_list(v: &Value) -> Vec<Vec<String>> {
    v.as_array().expect("a list").iter().map(str_list).collect()
}

#[test]
fn paper_tasks_pnml_has_the_reachability_graph_our_checker_reports() {
    let dir = tempfile::tempdir().expect("tmp");
    let mut ours = BTreeMap::new();
    let mut files = Vec::new();
    for task in ["task1", "task2", "task3", "task4"] {
        let d = dir.path().join(task);
        let fleet = d.join("task.fleet");
        let emit = ["--emit", "pnml", "--emit", "dot", "--emit", "json"];
        let o = synth_and_compile(task, &d, &fleet, &emit);
        o.assert_success();
        let pnml = d.join("task.pnml");
        assert!(
            o.stdout.contains(&format!("wrote {}", pnml.display())),
            "{}",
            o.stdout
        );
        let figures = our_figures(&o.stdout);
        // `inspect` writes the same document from the .fleet file, and the same figures.
        let again = d.join("inspected.pnml");
        let i = teacher(&[
            "inspect",
            &s(&fleet),
            "--emit",
            "pnml",
            "--emit-out",
            &s(&again),
        ]);
        i.assert_success();
        assert_eq!(our_figures(&i.stdout), figures);
        assert_eq!(
            std::fs::read(&pnml).expect("pnml"),
            std::fs::read(&again).expect("inspected pnml"),
            "{task}: compile and inspect write different documents"
        );
        ours.insert(s(&pnml), (task, figures, d.clone()));
        files.push(pnml);
    }
    let theirs = pm4py(&files);
    for (path, (task, (markings, dead), d)) in &ours {
        let v = &theirs[path];
        assert_eq!(
            v["plain_pt_net"], true,
            "{task}: not read as a plain P/T net"
        );
        assert_eq!(
            v["markings"], *markings,
            "{task}: reachable markings differ"
        );
        assert_eq!(
            v["ts_states"], *markings,
            "{task}: pm4py's transition system"
        );
        assert_eq!(
            *dead, 1,
            "{task}: our checker found dead markings besides the final one"
        );
        assert_eq!(
            v["dead"].as_array().map(Vec::len),
            Some(*dead),
            "{task}: dead markings"
        );
        assert_eq!(v["ts_dead_states"], 1, "{task}");
        assert_eq!(
            v["every_dead_is_final"], true,
            "{task}: pm4py finds a deadlock"
        );
        assert_eq!(
            v["final_reachable"], true,
            "{task}: final marking unreachable"
        );
        assert_eq!(
            markings_list(&v["dead"]),
            vec![str_list(&v["final"])],
            "{task}"
        );
        assert_eq!(
            v["guessed_final"], v["final"],
            "{task}: final marking conventions differ"
        );
        // Names as the DOT render has them, the marking as the program has it.
        let dot = std::fs::read_to_string(d.join("task.dot")).expect("dot");
        let labels = dot_labels(&dot);
        let mut names: BTreeMap<String, String> = BTreeMap::new();
        for key in ["places", "transitions"] {
            for (id, name) in v[key].as_object().expect("names") {
                names.insert(id.clone(), name.as_str().expect("a name").to_string());
            }
        }
        assert_eq!(
            names, labels,
            "{task}: PNML names differ from the DOT render's"
        );
        let program: Value =
            serde_json::from_str(&std::fs::read_to_string(d.join("task.json")).expect("json"))
                .expect("program JSON");
        let mut initial: Vec<String> = program["net"]["initial"]
            .as_array()
            .expect("initial places")
            .iter()
            .map(|p| format!("p{}", p.as_u64().expect("index")))
            .collect();
        initial.sort();
        assert_eq!(str_list(&v["initial"]), initial, "{task}: initial marking");
        eprintln!("{task}: {markings} reachable markings, pm4py agrees");
    }
}

/// State names that need escaping in XML, among plain ones.
const NAMES: [&str; 6] = [
    "grasp",
    "lift <up>",
    "\"hold\" & wait",
    "Keep State",
    "push 'n' pull",
    "release",
];

fn machines(rng: &mut ChaCha8Rng, lens: &[usize]) -> Vec<StateMachine> {
    lens.iter()
        .enumerate()
        .map(|(r, &n)| {
            let names: Vec<String> = (0..n)
                .map(|i| format!("{} {i}", NAMES[rng.gen_range(0..NAMES.len())]))
                .collect();
            StateMachine::outline(format!("robot-{r}"), &names)
        })
        .collect()
}

/// Random synchronisation: joint starts, waits and delayed starts consistent with a
/// random timeline, a support robot everyone waits for, and sometimes a wait or a
/// joint start against the timeline (which may deadlock).
fn syncs(rng: &mut ChaCha8Rng, lens: &[usize]) -> (Vec<Sync>, bool) {
    let times: Vec<Vec<u32>> = lens
        .iter()
        .map(|&n| {
            let mut t = rng.gen_range(0..3);
            (0..n)
                .map(|_| {
                    let now = t;
                    t += rng.gen_range(1..4);
                    now
                })
                .collect()
        })
        .collect();
    let mut out = Vec::new();
    let refs: Vec<(u16, u16)> = lens
        .iter()
        .enumerate()
        .flat_map(|(r, &n)| (0..n).map(move |s| (r as u16, s as u16)))
        .collect();
    let time = |(r, s): (u16, u16)| times[r as usize][s as usize];
    for &a in &refs {
        for &b in refs.iter().filter(|b| b.0 != a.0) {
            if time(a) < time(b) && rng.gen_bool(0.2) {
                out.push(Sync::AfterFinish {
                    before: a,
                    after: b,
                });
            }
            if time(a) == time(b) && a.0 < b.0 && rng.gen_bool(0.5) {
                out.push(Sync::Together { states: vec![a, b] });
            }
            if time(a) <= time(b) && rng.gen_bool(0.08) {
                out.push(Sync::AfterStart {
                    before: a,
                    after: b,
                    delay_ms: rng.gen_range(0..2000),
                });
            }
        }
    }
    let support = rng.gen_bool(0.3);
    if support {
        // Robot 0 supports: every other robot waits until its hold is established.
        let last = (0, (lens[0] - 1) as u16);
        for r in 1..lens.len() {
            out.push(Sync::AfterFinish {
                before: last,
                after: (r as u16, 0),
            });
        }
    }
    if rng.gen_bool(0.4) {
        let a = refs[rng.gen_range(0..refs.len())];
        let b = refs[rng.gen_range(0..refs.len())];
        if a.0 != b.0 {
            out.push(if rng.gen_bool(0.5) {
                Sync::AfterFinish {
                    before: a,
                    after: b,
                }
            } else {
                Sync::Together { states: vec![a, b] }
            });
        }
    }
    (out, support)
}

/// What a generated net was built from.
#[derive(Debug, Default)]
struct Made {
    joint_starts: usize,
    waits: usize,
    delayed_starts: usize,
    supports: usize,
}

/// A net of 2–4 robots with 1–3 states each (a few thousand markings at most).
fn generated_net(rng: &mut ChaCha8Rng, made: &mut Made) -> CoordinationNet {
    loop {
        let lens: Vec<usize> = (0..rng.gen_range(2..=4))
            .map(|_| rng.gen_range(1..=3))
            .collect();
        let m = machines(rng, &lens);
        let (sy, support) = syncs(rng, &lens);
        if let Ok(net) = build_net(&m, &sy) {
            made.supports += usize::from(support);
            for x in &sy {
                match x {
                    Sync::Together { .. } => made.joint_starts += 1,
                    Sync::AfterFinish { .. } => made.waits += 1,
                    Sync::AfterStart { .. } => made.delayed_starts += 1,
                }
            }
            return net;
        }
    }
}

#[test]
fn generated_nets_deadlock_exactly_where_pm4py_finds_a_deadlock() {
    const NETS: usize = 120;
    let dir = tempfile::tempdir().expect("tmp");
    let mut rng = ChaCha8Rng::seed_from_u64(18);
    let mut cases = Vec::new();
    let mut made = Made::default();
    for k in 0..NETS {
        let net = generated_net(&mut rng, &mut made);
        let x = explore(&net, 1_000_000);
        assert!(x.complete);
        // The reduced exploration keeps exactly these dead markings (pm4py's, below).
        let mut reduced = explore_reduced(&net, 1_000_000).dead;
        let mut all = x.dead.clone();
        reduced.sort();
        all.sort();
        assert_eq!(
            reduced, all,
            "net {k}: the reduced exploration's dead markings"
        );
        let deadlocks = x.deadlocks(&net).count();
        let verdict = check(&net);
        // Our checker refuses exactly the nets with a reachable deadlock.
        assert_eq!(
            matches!(verdict, Err(NetError::Deadlock(_))),
            deadlocks > 0,
            "net {k}: {verdict:?} with {deadlocks} deadlocks"
        );
        let path = dir.path().join(format!("net{k:03}.pnml"));
        let doc = to_pnml(&net, &format!("generated net {k}"))
            .expect("every built net has a P/T reading");
        std::fs::write(&path, doc).expect("write pnml");
        cases.push((path, net, x));
    }
    let paths: Vec<PathBuf> = cases.iter().map(|c| c.0.clone()).collect();
    let theirs = pm4py(&paths);
    let (mut deadlocking, mut markings, mut largest) = (0, 0, 0);
    for (path, net, x) in &cases {
        let v = &theirs[&s(path)];
        let name = path.file_name().expect("name").to_string_lossy();
        assert_eq!(v["plain_pt_net"], true, "{name}");
        assert_eq!(
            v["markings"], x.markings,
            "{name}: reachable markings differ"
        );
        let mut dead: Vec<Vec<String>> = x.dead.iter().map(ids).collect();
        dead.sort();
        assert_eq!(
            markings_list(&v["dead"]),
            dead,
            "{name}: dead markings differ"
        );
        let stuck = x.deadlocks(net).count() > 0;
        assert_eq!(v["every_dead_is_final"], !stuck, "{name}");
        assert_eq!(v["final_reachable"], x.final_reached(net), "{name}");
        for (i, p) in net.places.iter().enumerate() {
            assert_eq!(
                v["places"][format!("p{i}")],
                p.name.as_str(),
                "{name}: place {i}"
            );
        }
        for (i, t) in net.transitions.iter().enumerate() {
            assert_eq!(
                v["transitions"][format!("t{i}")],
                t.name.as_str(),
                "{name}: transition {i}"
            );
        }
        deadlocking += usize::from(stuck);
        markings += x.markings;
        largest = largest.max(x.markings);
    }
    eprintln!(
        "{NETS} generated nets ({made:?}), {deadlocking} deadlocking, {markings} reachable \
         markings in all (largest {largest}): pm4py agrees on every one"
    );
    assert!(made.joint_starts > 0 && made.delayed_starts > 0 && made.supports > 0);
    assert!(
        (10..=NETS - 10).contains(&deadlocking),
        "the generator should make both kinds: {deadlocking} of {NETS} deadlock"
    );
}

#[test]
fn a_rendering_that_cannot_be_written_leaves_nothing_and_names_the_path() {
    let dir = tempfile::tempdir().expect("tmp");
    let d = dir.path();
    let fleet = d.join("task.fleet");
    let compile = |emit_out: &Path| {
        synth_and_compile(
            "task2",
            d,
            &fleet,
            &["--emit", "pnml", "--emit-out", &s(emit_out)],
        )
    };
    // Into a folder that does not exist.
    let missing = d.join("no-such-dir").join("net.pnml");
    let o = compile(&missing);
    assert_eq!(o.code(), Some(1), "{}", o.stderr);
    assert!(
        o.stderr
            .contains(&format!("cannot write {}", missing.display())),
        "{}",
        o.stderr
    );
    assert!(!missing.exists());
    // Over a folder: the temporary file is made, the rename fails, nothing is left.
    let folder = d.join("net.pnml");
    std::fs::create_dir(&folder).expect("mkdir");
    std::fs::write(folder.join("keep"), b"x").expect("a file in it");
    let o = compile(&folder);
    assert_eq!(o.code(), Some(1), "{}", o.stderr);
    assert!(
        o.stderr
            .contains(&format!("cannot write {}", folder.display())),
        "{}",
        o.stderr
    );
    let left: Vec<String> = std::fs::read_dir(d)
        .expect("ls")
        .flatten()
        .map(|e| e.file_name().to_string_lossy().into_owned())
        .filter(|n| n.contains(".tmp-"))
        .collect();
    assert!(left.is_empty(), "temporary files left: {left:?}");
    // The program itself is never overwritten by a rendering.
    let before = std::fs::read(&fleet).expect("fleet");
    let o = teacher(&[
        "inspect",
        &s(&fleet),
        "--emit",
        "pnml",
        "--emit-out",
        &s(&fleet),
    ]);
    assert_eq!(o.code(), Some(1));
    assert!(
        o.stderr.contains("would overwrite the program"),
        "{}",
        o.stderr
    );
    assert_eq!(std::fs::read(&fleet).expect("fleet"), before);
    // And a good path gets the whole document.
    let good = d.join("good.pnml");
    teacher(&[
        "inspect",
        &s(&fleet),
        "--emit",
        "pnml",
        "--emit-out",
        &s(&good),
    ])
    .assert_success();
    let text = std::fs::read_to_string(&good).expect("pnml");
    assert!(text.trim_end().ends_with("</pnml>"), "{text}");
}
