//! Mapping states to robot behaviors (the paper's §3.2.2, Fig. 8): every state a
//! robot performs becomes ordered steps of basic behaviors with stop events, from
//! the default templates or a mapping file.

pub mod file;
pub mod library;
pub mod primitive;
pub mod show;
pub mod templates;

use serde::Serialize;

use manyhands_shared::Hand;
use manyhands_shared::catalog::{Catalog, RobotType};
use manyhands_shared::program::{StateOrigin, Step};
use manyhands_shared::task::{BimanualClass, Role};
use manyhands_shared::teaching::StatesFile;

use crate::allocate::Allocation;
use crate::classify::Classification;
use file::{MappingError, MappingFile};
use primitive::{Primitive, forward_axis, primitive_of};

/// Where a state's steps came from.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum StepsFrom {
    /// The default template of its primitive.
    Template,
    /// The mapping file.
    MappingFile,
    /// The support robot's fixed program (rule 8).
    Support,
}

/// One state a robot will perform.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct PlannedState {
    /// Unique name within the robot.
    pub name: String,
    /// The demonstrated state it replicates (`None` for a support robot's states).
    pub origin: Option<StateOrigin>,
    /// Index of that state in the states file.
    #[serde(skip)]
    pub origin_index: Option<usize>,
    /// Its primitive, when it replicates a demonstrated state.
    pub primitive: Option<Primitive>,
    /// The steps.
    pub steps: Vec<Step>,
    /// Where the steps came from.
    pub from: StepsFrom,
    /// Expected duration, ms of robot time.
    pub expected_ms: u32,
    /// Deadline, ms of robot time.
    pub deadline_ms: u32,
    /// Starts with the object in the jaws.
    pub needs_grip: bool,
    /// Why the steps differ from the primitive's template, when they do (the
    /// demonstration's end kept holding: [`ENDS_HOLDING`]).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub note: Option<&'static str>,
}

/// What a robot does with its hand's last release when the object was not set down
/// before it, in words: the person let go after the task was done (the object stays
/// where the task left it only while the robots hold it), so the robot ends holding.
/// A release after a flip or a lowering is setting the object down and is kept.
pub const ENDS_HOLDING: &str = "the demonstration's end: the hand let go of an object it had not set down, so the robot keeps holding it";

/// Whether the robot's last state, a release of primitive `p`, is the person
/// letting go after the task rather than a part of it ([`ENDS_HOLDING`]);
/// `before` is what the same hand did before it, latest first. The release is
/// part of the task when it sets the object down: right after a flip (the flipped
/// object is set down standing, [`templates::release_after_flip`]), or after a
/// lowering, a pause between them or not (the object was put down). A flipped
/// object the hand then held still was kept up; letting go of it after that is the
/// demonstration's end.
fn ends_holding(before: &[Primitive], p: Primitive) -> bool {
    if p != Primitive::Release {
        return false;
    }
    if matches!(before.first(), Some(Primitive::Flip { .. }) | None) {
        return false;
    }
    !matches!(
        before.iter().find(|q| **q != Primitive::Hold),
        Some(Primitive::Lower { .. } | Primitive::Release)
    )
}

/// One robot's plan.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct RobotPlan {
    /// Robot id.
    pub id: String,
    /// Catalog type.
    pub robot_type: String,
    /// Role.
    pub role: Role,
    /// The hand replicated, if any.
    pub hand: Option<Hand>,
    /// The robot's forward axis in the demonstration's horizontal plane.
    pub forward: [f64; 2],
    /// Its states, in order.
    pub states: Vec<PlannedState>,
}

/// The whole mapping.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Mapping {
    /// One plan per allocated robot, allocation order.
    pub robots: Vec<RobotPlan>,
}

fn unique(names: &mut Vec<String>, name: &str) -> String {
    let mut k = 1;
    let mut n = name.to_string();
    while names.contains(&n) {
        k += 1;
        n = format!("{name} ({k})");
    }
    names.push(n.clone());
    n
}

/// Which demonstrated states a robot replicates: its hand's states (both hands'
/// for rule 3), skipping `Idle` and a `Keep State` without force.
fn replicated(
    role: Role,
    hand: Option<Hand>,
    main_hand: Option<Hand>,
    c: &Classification,
    bimanual: BimanualClass,
) -> Vec<usize> {
    let of_hand = |h: Hand| -> Vec<usize> {
        (0..c.states.len())
            .filter(|&i| c.states[i].hand == h)
            .collect()
    };
    match role {
        Role::Right | Role::Left => of_hand(hand.expect("hand roles carry their hand")),
        Role::Assist => main_hand.map(of_hand).unwrap_or_default(),
        Role::Both => {
            if bimanual == BimanualClass::Symmetric {
                of_hand(Hand::Right)
            } else {
                let mut v: Vec<usize> = (0..c.states.len()).collect();
                v.sort_by(|&a, &b| c.states[a].start_ms.total_cmp(&c.states[b].start_ms));
                v
            }
        }
        Role::Support => Vec::new(),
    }
}

fn type_of<'a>(catalog: &'a Catalog, name: &str) -> &'a RobotType {
    catalog
        .get(name)
        .expect("allocated robots come from the catalog")
}

/// Maps every allocated robot's states with the default templates, then applies the
/// mapping file's overrides (validated against each robot's behavior library).
pub fn map(
    allocation: &Allocation,
    classification: &Classification,
    states: &StatesFile,
    catalog: &Catalog,
    overrides: Option<(&MappingFile, &str)>,
) -> Result<Mapping, MappingError> {
    let c = classification;
    // Features are indexed apart from the states file; synchronisation speaks of the file.
    let file_index = |f: &crate::features::StateFeatures| {
        states
            .states
            .iter()
            .position(|s| s.hand == f.hand && s.name == f.name && s.start_ms == f.start_ms)
    };
    let mut robots = Vec::new();
    let main_hand = allocation.robots.iter().find_map(|r| r.hand);
    for a in &allocation.robots {
        let t = type_of(catalog, &a.robot_type);
        let idx = replicated(a.role, a.hand, main_hand, c, allocation.bimanual);
        let feats: Vec<&crate::features::StateFeatures> =
            idx.iter().map(|&i| &c.states[i]).collect();
        let forward = forward_axis(&feats);
        let mut names = Vec::new();
        let mut planned = Vec::new();
        if a.role == Role::Support {
            for s in templates::support_states(t) {
                planned.push(PlannedState {
                    name: unique(&mut names, s.name),
                    origin: None,
                    origin_index: None,
                    primitive: None,
                    steps: s.steps,
                    from: StepsFrom::Support,
                    expected_ms: s.expected_ms,
                    deadline_ms: s.deadline_ms,
                    needs_grip: s.needs_grip,
                    note: None,
                });
            }
        }
        // What each hand did so far, in order.
        let mut done: Vec<(Hand, Primitive)> = Vec::new();
        for (k, f) in feats.iter().enumerate() {
            let read = primitive_of(f, forward);
            let last = k + 1 == feats.len();
            let before: Vec<Primitive> = done
                .iter()
                .rev()
                .filter(|(h, _)| *h == f.hand)
                .map(|(_, q)| *q)
                .collect();
            done.push((f.hand, read));
            let note = (last && ends_holding(&before, read)).then_some(ENDS_HOLDING);
            let p = if note.is_some() {
                Primitive::Hold
            } else {
                read
            };
            let demo_ms = f.end_ms - f.start_ms;
            // A release right after a flip sets the flipped object down.
            let after_flip = matches!(before.first(), Some(Primitive::Flip { .. }));
            let steps = match p {
                Primitive::Release if after_flip => templates::release_after_flip(t, demo_ms),
                _ => templates::steps_for(p, t, demo_ms),
            };
            let (expected_ms, deadline_ms) = templates::timing(demo_ms);
            planned.push(PlannedState {
                name: unique(&mut names, &f.name),
                origin: Some(StateOrigin {
                    hand: f.hand,
                    name: f.name.clone(),
                    start_ms: f.start_ms,
                    end_ms: f.end_ms,
                }),
                origin_index: file_index(f),
                primitive: Some(p),
                steps,
                from: StepsFrom::Template,
                expected_ms,
                deadline_ms,
                needs_grip: p.needs_grip(),
                note,
            });
        }
        robots.push(RobotPlan {
            id: a.id.clone(),
            robot_type: a.robot_type.clone(),
            role: a.role,
            hand: a.hand,
            forward,
            states: planned,
        });
    }
    let mut mapping = Mapping { robots };
    if let Some((file, origin)) = overrides {
        apply_overrides(&mut mapping, file, origin, catalog)?;
    }
    Ok(mapping)
}

/// Every problem of the mapping file's state overrides against the mapping `m`
/// they would change, with the command line's messages (the command line stops at
/// the first): robots and states that are not there, empty states, behaviors and
/// sensors the robot's type lacks, values out of range, a state overridden twice.
pub fn override_problems(
    m: &Mapping,
    file: &MappingFile,
    origin: &str,
    catalog: &Catalog,
) -> Vec<MappingError> {
    let mut out = Vec::new();
    let mut seen: Vec<(&str, &str, usize)> = Vec::new();
    for (k, o) in file.state.iter().enumerate() {
        if let Some(&(_, _, first)) = seen.iter().find(|(r, n, _)| *r == o.robot && *n == o.name) {
            out.push(invalid(
                origin,
                format!("state[{k}]"),
                format!(
                    "{}/{} is overridden twice (also by state[{first}]); keep one",
                    o.robot, o.name
                ),
            ));
            continue;
        }
        seen.push((&o.robot, &o.name, k));
        out.extend(state_problems(m, k, o, origin, catalog));
    }
    out
}

fn invalid(origin: &str, field: String, reason: String) -> MappingError {
    MappingError::Invalid {
        path: origin.into(),
        field,
        reason,
    }
}

fn state_problems(
    m: &Mapping,
    k: usize,
    o: &file::StateOverride,
    origin: &str,
    catalog: &Catalog,
) -> Vec<MappingError> {
    let bad = |field: String, reason: String| invalid(origin, field, reason);
    let Some(plan) = m.robots.iter().find(|r| r.id == o.robot) else {
        let ids: Vec<&str> = m.robots.iter().map(|r| r.id.as_str()).collect();
        return vec![bad(
            format!("state[{k}].robot"),
            format!(
                "no robot {:?} in this allocation (robots: {})",
                o.robot,
                ids.join(", ")
            ),
        )];
    };
    let t = type_of(catalog, &plan.robot_type);
    let Some(state) = plan.states.iter().find(|s| s.name == o.name) else {
        let names: Vec<&str> = plan.states.iter().map(|s| s.name.as_str()).collect();
        return vec![bad(
            format!("state[{k}].name"),
            format!(
                "{} has no state {:?} (its states: {})",
                o.robot,
                o.name,
                names.join(", ")
            ),
        )];
    };
    if o.step.is_empty() {
        return vec![bad(
            format!("state[{k}].step"),
            "a state needs at least one step".into(),
        )];
    }
    let mut out = Vec::new();
    for (j, s) in o.step.iter().enumerate() {
        let at = format!("state[{k}].step[{j}]");
        if s.actions.is_empty() {
            out.push(bad(
                format!("{at}.actions"),
                "a step needs at least one behavior (wait, to do nothing until its event)".into(),
            ));
        }
        for (n, a) in s.actions.iter().enumerate() {
            if !library::supports(t, a) {
                out.push(bad(
                    format!("{at}.actions[{n}]"),
                    format!(
                        "{} ({}) has no behavior {:?}; its library: {}",
                        o.robot,
                        t.name,
                        a.name(),
                        library::behaviors(t).join(", ")
                    ),
                ));
            } else if let Err((key, why)) = library::check_action(t, a) {
                out.push(bad(format!("{at}.actions[{n}].{key}"), why));
            }
        }
        if let Some(sensor) = s
            .until
            .sensors()
            .into_iter()
            .find(|x| !library::sensors(t).contains(x))
        {
            out.push(bad(
                format!("{at}.until"),
                format!(
                    "{} ({}) has no {:?} sensor; its sensors: {}",
                    o.robot,
                    t.name,
                    sensor.name_and_unit().0,
                    library::sensors(t)
                        .iter()
                        .map(|x| x.name_and_unit().0)
                        .collect::<Vec<_>>()
                        .join(", ")
                ),
            ));
        } else if let Err((key, why)) = library::check_event(t, &s.until) {
            out.push(bad(format!("{at}.until.{key}"), why));
        }
        if s.timeout_ms == Some(0) {
            out.push(bad(
                format!("{at}.timeout_ms"),
                "timeout_ms must be above 0 (leave it out for the state's deadline)".into(),
            ));
        }
        // A step cannot outlive its state: the state is overdue first.
        if let Some(timeout_ms) = s.timeout_ms.filter(|t| *t > state.deadline_ms) {
            out.push(bad(
                format!("{at}.timeout_ms"),
                format!(
                    "{timeout_ms} ms is past the state's deadline ({} ms): a step times out at its state's deadline at the latest",
                    state.deadline_ms
                ),
            ));
        }
    }
    out
}

/// Puts the file's steps into the states they name, without checking them (the
/// studio shows what a file says before it is valid); overrides naming no state
/// of the mapping are left out.
pub fn apply_unchecked(m: &mut Mapping, file: &MappingFile) {
    for o in &file.state {
        let Some(state) = m
            .robots
            .iter_mut()
            .find(|r| r.id == o.robot)
            .and_then(|p| p.states.iter_mut().find(|s| s.name == o.name))
        else {
            continue;
        };
        state.steps = o
            .step
            .iter()
            .enumerate()
            .map(|(j, s)| Step {
                priority: j as u8,
                actions: s.actions.clone(),
                until: s.until.clone(),
                timeout_ms: s.timeout_ms.unwrap_or(state.deadline_ms),
            })
            .collect();
        state.from = StepsFrom::MappingFile;
        // The file's steps are what the robot does now, whatever the template's
        // reason was.
        state.note = None;
    }
}

fn apply_overrides(
    m: &mut Mapping,
    file: &MappingFile,
    origin: &str,
    catalog: &Catalog,
) -> Result<(), MappingError> {
    if let Some(e) = override_problems(m, file, origin, catalog)
        .into_iter()
        .next()
    {
        return Err(e);
    }
    apply_unchecked(m, file);
    Ok(())
}

impl Mapping {
    /// Resolves `robot/state` to indices.
    pub fn resolve(&self, reference: &str) -> Result<(u16, u16), String> {
        let (robot, state) = reference
            .split_once('/')
            .ok_or_else(|| format!("{reference:?} is not of the form robot/state"))?;
        let r = self
            .robots
            .iter()
            .position(|p| p.id == robot)
            .ok_or_else(|| format!("no robot {robot:?}"))?;
        let s = self.robots[r]
            .states
            .iter()
            .position(|s| s.name == state)
            .ok_or_else(|| {
                let names: Vec<&str> = self.robots[r]
                    .states
                    .iter()
                    .map(|s| s.name.as_str())
                    .collect();
                format!(
                    "{robot} has no state {state:?} (its states: {})",
                    names.join(", ")
                )
            })?;
        Ok((r as u16, s as u16))
    }

    /// Whether a primitive of this robot's states is a given one (for tests and docs).
    pub fn primitives(&self, robot: &str) -> Vec<Option<Primitive>> {
        self.robots
            .iter()
            .find(|r| r.id == robot)
            .map(|r| r.states.iter().map(|s| s.primitive).collect())
            .unwrap_or_default()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_last_release_is_kept_only_after_setting_the_object_down() {
        let lift = Primitive::Lift {
            dz: 0.15,
            forward: 0.0,
        };
        let lower = Primitive::Lower { dz: 0.15 };
        let flip = Primitive::Flip {
            dz: 0.3,
            forward: 0.0,
        };
        use Primitive::{Grasp, Hold, Release};
        // Latest first. Lifted and let go (task 3): the robot keeps holding.
        assert!(ends_holding(&[Hold, lift, Grasp], Release));
        assert!(ends_holding(&[lift, Grasp], Release));
        // Set down first, even with a pause before letting go: the release stays.
        assert!(!ends_holding(&[lower, lift], Release));
        assert!(!ends_holding(&[Hold, lower, lift], Release));
        // Right after a flip: set down standing. Held still after the flip: kept up.
        assert!(!ends_holding(&[flip], Release));
        assert!(ends_holding(&[Hold, flip], Release));
        // Only ever held (a grasp read as a hold) and let go: keeps holding.
        assert!(ends_holding(&[Hold], Release));
        // A release with nothing before it, or a state that is not a release.
        assert!(!ends_holding(&[], Release));
        assert!(!ends_holding(&[lift], Hold));
    }
}
