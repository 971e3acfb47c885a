//! Graphviz rendering of a fleet program, in the manner of the paper's Fig. 18(a):
//! one column per robot with its states and their behaviors, the joint starts as
//! bars across the columns, waits as arrows between them — and, below, the
//! coordination net itself with its places and transitions.

use std::fmt::Write as _;

use manyhands_shared::program::{Action, FleetProgram, PlaceKind, StopEvent, Sync, TransitionKind};

fn esc(s: &str) -> String {
    s.replace('\\', "\\\\")
        .replace('"', "\\\"")
        .replace('\n', "\\n")
}

/// A behavior in a few words.
pub fn action_summary(a: &Action) -> String {
    match a {
        Action::CloseGripper { force_n } => format!("close_gripper {force_n:.0} N"),
        Action::OpenGripper { opening_m } => format!("open_gripper {:.0} mm", opening_m * 1000.0),
        Action::Lift { speed_mps, comply } => {
            format!(
                "{} {:.0} mm/s{}",
                a.name(),
                speed_mps.abs() * 1000.0,
                if *comply { " (base follows)" } else { "" }
            )
        }
        Action::Drive { speed_mps } => format!("{} {:.0} mm/s", a.name(), speed_mps.abs() * 1000.0),
        Action::LiftTo { target } => match target {
            manyhands_shared::program::LiftTarget::Metres { m } => {
                format!("lift_to {:.0} mm", m * 1000.0)
            }
            manyhands_shared::program::LiftTarget::GraspSite => "lift_to grasp site".into(),
        },
        Action::Push { force_n, speed_mps } => {
            format!("push ≤ {force_n:.0} N at {:.0} mm/s", speed_mps * 1000.0)
        }
        Action::Turn { rate_radps } => format!("turn {:.0}°/s", rate_radps.to_degrees()),
        _ => a.name().to_string(),
    }
}

/// A stop event in a few words.
pub fn event_summary(e: &StopEvent) -> String {
    match e {
        StopEvent::Contact => "contact".into(),
        StopEvent::Reached => "reached".into(),
        // The sensors by the names the mapping uses (`lift_height`, with its unit).
        StopEvent::Value { sensor, cmp, value } => {
            let (name, unit) = sensor.name_and_unit();
            let op = match cmp {
                manyhands_shared::program::Cmp::AtLeast => "≥",
                manyhands_shared::program::Cmp::AtMost => "≤",
            };
            format!("{name} {op} {value:.3} {unit}")
        }
        StopEvent::Changed { sensor, by } => {
            let (name, unit) = sensor.name_and_unit();
            format!("{name} changed by {by:+.3} {unit}")
        }
        StopEvent::ForceAbove { newtons } => format!("force ≥ {newtons:.0} N"),
        StopEvent::ForceBelow { newtons } => format!("force ≤ {newtons:.0} N"),
        StopEvent::Distance { metres } => format!("distance ≤ {metres:.2} m"),
        StopEvent::Timeout { ms } => format!("after {:.1} s", *ms as f64 / 1000.0),
        StopEvent::Stalled { sensor, within, ms } => {
            let (name, unit) = sensor.name_and_unit();
            format!(
                "{name} still ±{within:.3} {unit} for {:.1} s",
                *ms as f64 / 1000.0
            )
        }
        StopEvent::AnyOf { events } => events
            .iter()
            .map(event_summary)
            .collect::<Vec<_>>()
            .join(" or "),
    }
}

/// The DOT text of a program.
pub fn to_dot(p: &FleetProgram) -> String {
    let mut out = String::new();
    let _ = writeln!(out, "digraph fleet {{");
    let _ = writeln!(
        out,
        "  graph [rankdir=TB, fontname=\"Helvetica\", label=\"{}\", labelloc=t, newrank=true];",
        esc(&format!("fleet program: {}", p.task.name))
    );
    let _ = writeln!(out, "  node [fontname=\"Helvetica\", fontsize=10];");
    for (r, m) in p.machines.iter().enumerate() {
        let slot = &p.robots[r];
        let _ = writeln!(out, "  subgraph cluster_robot_{r} {{");
        let _ = writeln!(
            out,
            "    label=\"{}\";",
            esc(&format!("{} ({}, {})", slot.id, slot.robot_type, slot.role))
        );
        let _ = writeln!(out, "    style=rounded;");
        for (s, st) in m.states.iter().enumerate() {
            let mut label = format!("{}\\n", esc(&st.name));
            for step in &st.steps {
                let acts: Vec<String> = step.actions.iter().map(action_summary).collect();
                label.push_str(&esc(&format!(
                    "{} until {}",
                    acts.join(" + "),
                    event_summary(&step.until)
                )));
                label.push_str("\\l");
            }
            let _ = writeln!(
                out,
                "    r{r}s{s} [shape=box, style=rounded, label=\"{label}\"];"
            );
        }
        for s in 1..m.states.len() {
            let _ = writeln!(out, "    r{r}s{} -> r{r}s{s};", s - 1);
        }
        let _ = writeln!(out, "  }}");
    }
    for (k, sync) in p.syncs.iter().enumerate() {
        match sync {
            Sync::Together { states } => {
                let _ = writeln!(
                    out,
                    "  together{k} [shape=box, label=\"\", width=1.5, height=0.04, style=filled, fillcolor=black];"
                );
                for (r, s) in states {
                    let _ = writeln!(
                        out,
                        "  together{k} -> r{r}s{s} [style=dashed, arrowhead=none, color=gray30];"
                    );
                }
                let members: Vec<String> =
                    states.iter().map(|(r, s)| format!("r{r}s{s}")).collect();
                let _ = writeln!(out, "  {{ rank=same; {} }}", members.join("; "));
            }
            Sync::AfterFinish { before, after } => {
                let _ = writeln!(
                    out,
                    "  r{}s{} -> r{}s{} [color=firebrick, style=bold, label=\"waits\", fontsize=8, constraint=false];",
                    before.0, before.1, after.0, after.1
                );
            }
            Sync::AfterStart {
                before,
                after,
                delay_ms,
            } => {
                let _ = writeln!(
                    out,
                    "  r{}s{} -> r{}s{} [color=navy, style=dotted, label=\"+{delay_ms} ms\", fontsize=8, constraint=false];",
                    before.0, before.1, after.0, after.1
                );
            }
        }
    }
    // The coordination net itself, laid out per robot: each robot's places and its
    // own transitions in a column of their own, joint starts and signals between
    // them; every label inside its node (outside labels overlap at this size).
    let _ = writeln!(out, "  subgraph cluster_net {{");
    let _ = writeln!(
        out,
        "    label=\"coordination net (condition/event Petri net)\"; style=dashed;"
    );
    let state = |r: u16, s: u16| {
        p.state_name(r, s)
            .map_or_else(|| format!("state {s}"), str::to_string)
    };
    let owner_of_place = |k: &PlaceKind| match k {
        PlaceKind::Ready { robot, .. } | PlaceKind::Active { robot, .. } => Some(*robot),
        _ => None,
    };
    let owner_of_transition = |k: &TransitionKind| match k {
        TransitionKind::Finish { robot, .. } => Some(*robot),
        TransitionKind::Start { members } if members.len() == 1 => Some(members[0].0),
        TransitionKind::Start { .. } => None,
    };
    let place_line = |i: usize| {
        let place = &p.net.places[i];
        let marked = if p.net.initial.contains(&(i as u32)) {
            "● "
        } else {
            ""
        };
        let label = match place.kind {
            PlaceKind::Ready { robot, state: st } => {
                format!("{marked}ready\\n{}", esc(&state(robot, st)))
            }
            PlaceKind::Active { robot, state: st } => {
                format!("{marked}in\\n{}", esc(&state(robot, st)))
            }
            _ => format!("{marked}{}", esc(&place.name)),
        };
        // The net's own name as the tooltip (the PNML document's name too).
        format!(
            "    p{i} [shape=ellipse, label=\"{label}\", tooltip=\"{}\", fontsize=8, margin=\"0.02,0.01\"];",
            esc(&place.name)
        )
    };
    let transition_line = |i: usize| {
        let t = &p.net.transitions[i];
        let (label, color) = match &t.kind {
            TransitionKind::Start { members } => (
                format!(
                    "start {}",
                    members
                        .iter()
                        .map(|(r, st)| format!("{} {}", p.robots[*r as usize].id, state(*r, *st)))
                        .collect::<Vec<_>>()
                        .join(" + ")
                ),
                "black",
            ),
            TransitionKind::Finish { robot, state: st } => {
                (format!("{} done", state(*robot, *st)), "gray40")
            }
        };
        format!(
            "    t{i} [shape=box, style=filled, fillcolor={color}, fontcolor=white, label=\"{}\", tooltip=\"{}\", fontsize=8, height=0.2];",
            esc(&label),
            esc(&t.name)
        )
    };
    for (r, robot) in p.robots.iter().enumerate() {
        let _ = writeln!(out, "  subgraph cluster_net_{r} {{");
        let _ = writeln!(out, "    label=\"{}\"; style=dotted;", esc(&robot.id));
        for (i, place) in p.net.places.iter().enumerate() {
            if owner_of_place(&place.kind) == Some(r as u16) {
                let _ = writeln!(out, "{}", place_line(i));
            }
        }
        for (i, t) in p.net.transitions.iter().enumerate() {
            if owner_of_transition(&t.kind) == Some(r as u16) {
                let _ = writeln!(out, "{}", transition_line(i));
            }
        }
        let _ = writeln!(out, "  }}");
    }
    for (i, place) in p.net.places.iter().enumerate() {
        if owner_of_place(&place.kind).is_none() {
            let _ = writeln!(out, "{}", place_line(i));
        }
    }
    for (i, t) in p.net.transitions.iter().enumerate() {
        if owner_of_transition(&t.kind).is_none() {
            let _ = writeln!(out, "{}", transition_line(i));
        }
        for p_ in &t.pre {
            let _ = writeln!(out, "    p{p_} -> t{i};");
        }
        for p_ in &t.post {
            let _ = writeln!(out, "    t{i} -> p{p_};");
        }
    }
    let _ = writeln!(out, "  }}");
    let _ = writeln!(out, "}}");
    out
}
