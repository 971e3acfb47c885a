//! The mapping in words, as `teacher map --show` prints it and the studio's mapping
//! view shows it: per robot its states in order, each with where its steps came
//! from and each step's behaviors and stop event, values in the mapping file's
//! units.

use std::fmt::Write as _;

use manyhands_shared::program::{Action, LiftTarget, Step};

use super::{Mapping, PlannedState, RobotPlan, StepsFrom};

/// A behavior with its values, in the mapping file's units: `close_gripper 40 N`,
/// `lift_up 0.03 m/s (base follows)`.
pub fn action_text(a: &Action) -> String {
    let name = a.name();
    match a {
        Action::OpenGripper { opening_m } => format!("{name} {opening_m} m"),
        Action::CloseGripper { force_n } => format!("{name} {force_n} N"),
        Action::LiftTo {
            target: LiftTarget::GraspSite,
        } => format!("{name} grasp site"),
        Action::LiftTo {
            target: LiftTarget::Metres { m },
        } => format!("{name} {m} m"),
        Action::Lift { speed_mps, comply } => format!(
            "{name} {} m/s{}",
            speed_mps.abs(),
            if *comply { " (base follows)" } else { "" }
        ),
        Action::Drive { speed_mps } => format!("{name} {} m/s", speed_mps.abs()),
        Action::Turn { rate_radps } => format!("{name} {rate_radps} rad/s"),
        Action::Push { force_n, speed_mps } => format!("{name} ≤ {force_n} N at {speed_mps} m/s"),
        Action::Hold | Action::Support | Action::Wait => name.to_string(),
    }
}

/// A step in words: `close_gripper 40 N until jaw_force ≥ 36 N; timeout 19.6 s`.
pub fn step_text(s: &Step) -> String {
    let acts: Vec<String> = s.actions.iter().map(action_text).collect();
    format!(
        "{} until {}; timeout {:.1} s",
        acts.join(" + "),
        s.until,
        f64::from(s.timeout_ms) / 1000.0
    )
}

/// Where a state's steps came from, in words.
pub fn from_text(f: StepsFrom) -> &'static str {
    match f {
        StepsFrom::Template => "template",
        StepsFrom::MappingFile => "mapping file",
        StepsFrom::Support => "rule 8 support",
    }
}

/// A robot's heading line.
pub fn robot_text(r: &RobotPlan) -> String {
    format!(
        "{} ({}, {}{}), forward along demonstration ({:+.2}, {:+.2}):",
        r.id,
        r.robot_type,
        r.role,
        r.hand.map(|h| format!(", {h} hand")).unwrap_or_default(),
        r.forward[0],
        r.forward[1]
    )
}

/// A state's heading line (`i` from 0).
pub fn state_text(i: usize, s: &PlannedState) -> String {
    let origin = s
        .origin
        .as_ref()
        .map(|o| {
            format!(
                "{} {:?} {:.2}–{:.2} s",
                o.hand,
                o.name,
                o.start_ms / 1000.0,
                o.end_ms / 1000.0
            )
        })
        .unwrap_or_else(|| "added by rule 8".into());
    format!(
        "{}. {:?} — {} [{}; {}; expected {:.1} s, deadline {:.1} s]{}",
        i + 1,
        s.name,
        s.primitive.map(|p| p.name()).unwrap_or("support"),
        origin,
        from_text(s.from),
        f64::from(s.expected_ms) / 1000.0,
        f64::from(s.deadline_ms) / 1000.0,
        s.note.map(|n| format!(" — {n}")).unwrap_or_default()
    )
}

/// The whole mapping, one line per robot, state and step.
pub fn show(m: &Mapping) -> String {
    let mut out = String::new();
    for r in &m.robots {
        let _ = writeln!(out, "{}", robot_text(r));
        for (i, s) in r.states.iter().enumerate() {
            let _ = writeln!(out, "  {}", state_text(i, s));
            for (j, st) in s.steps.iter().enumerate() {
                let _ = writeln!(out, "       step {}: {}", j + 1, step_text(st));
            }
        }
    }
    out
}
