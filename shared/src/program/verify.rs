//! Verification of a decoded program: what any reader (master, agent, inspector)
//! checks before trusting a `.fleet` file, beyond its hash — its shape, and that its
//! coordination net is the one its machines and synchronisations build and is
//! deadlock-free. The net is checked by the reduced exploration
//! ([`super::check::check_reduced`]): a compiled net costs one firing sequence, so
//! loading a program of hundreds of robots in joint states stays fast and small.

use super::FleetProgram;
use super::check::{Method, check_reduced};
use super::sync::build_net;

/// Verifies `p`; returns how its net was checked, or what is wrong, in words.
pub fn verify(p: &FleetProgram) -> Result<Method, String> {
    if p.robots.is_empty() {
        return Err("the program has no robots".into());
    }
    if p.machines.len() != p.robots.len() {
        return Err(format!(
            "{} robots but {} state machines",
            p.robots.len(),
            p.machines.len()
        ));
    }
    let mut ids = std::collections::BTreeSet::new();
    for (i, (r, m)) in p.robots.iter().zip(&p.machines).enumerate() {
        if !ids.insert(r.id.as_str()) {
            return Err(format!("robot id {:?} appears twice", r.id));
        }
        if m.robot != r.id {
            return Err(format!(
                "state machine {i} is for {:?}, but robot {i} is {:?}",
                m.robot, r.id
            ));
        }
        if p.catalog.get(&r.robot_type).is_none() {
            return Err(format!(
                "robot {} has type {:?}, which is not in the program's catalog",
                r.id, r.robot_type
            ));
        }
        if m.states.is_empty() {
            return Err(format!("robot {} has no states", r.id));
        }
        for s in &m.states {
            if s.steps.is_empty() {
                return Err(format!("robot {} state {:?} has no steps", r.id, s.name));
            }
            for (k, step) in s.steps.iter().enumerate() {
                let numbers = step.actions.iter().flat_map(|a| a.numbers());
                if numbers.chain(step.until.numbers()).any(|x| !x.is_finite()) {
                    return Err(format!(
                        "robot {} state {:?} step {k}: a value that is not a finite number",
                        r.id, s.name
                    ));
                }
            }
        }
    }
    let rebuilt = build_net(&p.machines, &p.syncs).map_err(|e| e.to_string())?;
    if rebuilt != p.net {
        return Err(
            "the coordination net is not the one its machines and synchronisations build".into(),
        );
    }
    check_reduced(&p.net).map_err(|e| format!("the coordination net fails its check: {e}"))
}
