//! Deriving the fleet's synchronisation from the demonstration's timeline.
//!
//! - Robots that share one hand's force (rule 7) perform every state together.
//! - States the two hands performed together (see [`crate::cooperation`]) start
//!   together on the robots replicating them (task 4's pull-out).
//! - A support robot finishes establishing its hold before any other robot starts
//!   (the paper: "the main robot had to rest at the beginning of the task until the
//!   parallel robot came to provide support").
//! - The demonstrated order between different hands is kept: a robot's state waits
//!   for the latest state of another hand's robot that ended (within 100 ms) before
//!   it started — unless an earlier wait or a joint start already implies it. (Table
//!   3's `Keep State` rows are exactly such waits: the left hand searches only after
//!   the right one holds the chair up.)

use manyhands_shared::program::Sync;
use manyhands_shared::task::Role;

use crate::allocate::Allocation;
use crate::mapping::Mapping;

/// Tolerance when comparing demonstrated boundaries of different hands, ms.
pub const ORDER_TOLERANCE_MS: f64 = 100.0;

/// The synchronisation implied by the demonstration.
pub fn derive(mapping: &Mapping, allocation: &Allocation) -> Vec<Sync> {
    let robots = &mapping.robots;
    let mut syncs = Vec::new();
    let mut together: Vec<Vec<(u16, u16)>> = Vec::new();

    // Robots sharing a hand's force act together in every state.
    let mut main: Option<usize> = None;
    for (r, plan) in robots.iter().enumerate() {
        match plan.role {
            Role::Right | Role::Left | Role::Both => main = Some(r),
            Role::Assist => {
                if let Some(m) = main {
                    for s in 0..plan.states.len().min(robots[m].states.len()) {
                        together.push(vec![(m as u16, s as u16), (r as u16, s as u16)]);
                    }
                }
            }
            Role::Support => {}
        }
    }
    // States the hands performed together.
    for pair in &allocation.together {
        let mut group = Vec::new();
        for (r, plan) in robots.iter().enumerate() {
            for (s, st) in plan.states.iter().enumerate() {
                if st.origin_index == Some(pair.right) || st.origin_index == Some(pair.left) {
                    group.push((r as u16, s as u16));
                }
            }
        }
        if group.len() >= 2 {
            together.push(group);
        }
    }
    // Support first.
    for (s_idx, sup) in robots
        .iter()
        .enumerate()
        .filter(|(_, p)| p.role == Role::Support)
    {
        let Some(last) = sup.states.len().checked_sub(1) else {
            continue;
        };
        for (r, plan) in robots.iter().enumerate() {
            if plan.role != Role::Support && !plan.states.is_empty() {
                syncs.push(Sync::AfterFinish {
                    before: (s_idx as u16, last as u16),
                    after: (r as u16, 0),
                });
            }
        }
    }
    // The demonstrated order between hands.
    let hand_robot =
        |r: usize| matches!(robots[r].role, Role::Right | Role::Left) && robots[r].hand.is_some();
    for b in (0..robots.len()).filter(|&b| hand_robot(b)) {
        let mut req: Vec<i64> = vec![-1; robots.len()];
        for (s, st) in robots[b].states.iter().enumerate() {
            let Some(origin) = &st.origin else { continue };
            for g in together
                .iter()
                .filter(|g| g.contains(&(b as u16, s as u16)))
            {
                for &(a, t) in g {
                    if a as usize != b {
                        req[a as usize] = req[a as usize].max(t as i64 - 1);
                    }
                }
            }
            for a in (0..robots.len())
                .filter(|&a| a != b && hand_robot(a) && robots[a].hand != robots[b].hand)
            {
                let latest = robots[a]
                    .states
                    .iter()
                    .enumerate()
                    .filter(|(_, x)| {
                        x.origin
                            .as_ref()
                            .is_some_and(|o| o.end_ms <= origin.start_ms + ORDER_TOLERANCE_MS)
                    })
                    .map(|(i, _)| i as i64)
                    .max();
                if let Some(i) = latest
                    && i > req[a]
                {
                    syncs.push(Sync::AfterFinish {
                        before: (a as u16, i as u16),
                        after: (b as u16, s as u16),
                    });
                    req[a] = i;
                }
            }
        }
    }
    syncs.extend(together.into_iter().map(|states| Sync::Together { states }));
    syncs
}
