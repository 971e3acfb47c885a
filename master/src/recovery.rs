//! Assembling the fleet, and recovering from a lost robot.
//!
//! On the loss of an agent the master holds the fleet at once (every robot keeps its
//! grip and stops moving) and records the fault. Then, by policy:
//! 1. it waits for the agent to come back (a supervisor restarts it): the returning
//!    agent is resynchronised to its slot's state and step, re-reads its sensors and
//!    resumes (a step whose event already holds completes at once);
//! 2. otherwise it hands the slot to an idle robot of the same capability from the
//!    program's catalog (the same jaw orientation, at least the grasping force, a lift
//!    if the slot's robot had one: rules 1, 5 and 6 re-applied to the remainder). The
//!    new robot replays the slot's states since the robot last had nothing in its
//!    jaws (its own approach and grasp, from where it stands), while the fleet
//!    holds. A robot lost with the object in its jaws keeps holding it (its motors
//!    brake), and no other robot can take that grip over: then the run aborts;
//! 3. otherwise it aborts cleanly: every robot stopped and holding.
//!
//! The fleet resumes when the returning or new robot reports that it caught up.

use std::time::Instant;

use manyhands_shared::journal::Event;
use manyhands_shared::protocol::DecisionKind;

use crate::server::{Master, Phase, Stage};

/// How long a reassignment waits for an idle robot to be there (joined, its
/// heartbeat fresh) before it aborts.
const SPARE_WAIT: std::time::Duration = std::time::Duration::from_secs(5);

/// Waits for every robot of the program; starts the run when all are there.
pub(crate) fn assemble(m: &mut Master, deadline: Instant) -> anyhow::Result<()> {
    let missing: Vec<String> = m
        .slot_robot
        .iter()
        .enumerate()
        .filter_map(|(i, id)| {
            let want = &m.program.robots[i].robot_type;
            match m.registry.get(id) {
                None => Some(format!("{id} (no liveliness token)")),
                Some(r) if !r.token => Some(format!("{id} (no liveliness token)")),
                Some(r) if r.robot_type != *want => Some(format!(
                    "{id} (is a {} robot, the slot needs a {want})",
                    r.robot_type
                )),
                Some(r) if !r.joined => Some(format!("{id} (no Joined report yet)")),
                Some(_) => None,
            }
        })
        .collect();
    if missing.is_empty() {
        for (i, id) in m.slot_robot.clone().iter().enumerate() {
            m.journal.append(Event::SlotServed {
                slot: i as u16,
                robot: id.clone(),
            })?;
        }
        m.phase = Phase::Running;
        // The first decision authorizes the initial states and starts the run at
        // once: agents become ready on it, so the world's first tick and the first
        // states coincide (a separate start decision would let the world run ahead
        // of the authorizations, and runs would not repeat).
        let before = m.seq;
        m.authorize(None)?;
        if m.seq == before {
            m.decide(DecisionKind::Start, None)?;
        }
        return Ok(());
    }
    if Instant::now() >= deadline {
        anyhow::bail!(
            "the fleet did not assemble within {:?}: missing {}",
            m.cfg.assemble_timeout,
            missing.join(", ")
        );
    }
    Ok(())
}

fn fresh(m: &Master, robot: &str) -> bool {
    m.registry.get(robot).is_some_and(|r| {
        r.token
            && r.joined
            && r.last_heartbeat
                .is_some_and(|t| t.elapsed() < m.cfg.heartbeat_deadline)
    })
}

/// Tells `robot` to take up `slot`, replaying `catch_up` first.
fn resync(
    m: &mut Master,
    robot: &str,
    slot: u16,
    catch_up: Vec<u16>,
    from_step: bool,
) -> anyhow::Result<()> {
    let current = m.coord.current(slot).unwrap_or(0);
    let active = m.coord.active(slot).is_some();
    let s = m.slots[slot as usize].clone();
    let (step, baseline) = if from_step && s.active == Some(current) {
        (s.step, s.baseline)
    } else {
        (0, None)
    };
    m.decide(
        DecisionKind::Resync {
            robot: robot.to_string(),
            slot,
            catch_up,
            state: current,
            start: active,
            step,
            baseline,
        },
        None,
    )?;
    Ok(())
}

/// A robot sent `Joined`.
pub(crate) fn on_joined(_m: &mut Master, robot: &str, rejoined: bool) -> anyhow::Result<()> {
    if rejoined {
        tracing::info!(robot, "agent rejoined with a new incarnation");
    }
    Ok(())
}

/// A robot is lost: hold (already published) and choose the recovery.
pub(crate) fn on_loss(m: &mut Master, slot: u16, robot: &str) -> anyhow::Result<()> {
    if m.coord.done(slot) {
        // Its work is complete and its motors hold the object: carry on.
        tracing::info!(
            robot,
            "the lost robot had finished its program; the fleet goes on"
        );
        m.decide(DecisionKind::Resume, None)?;
        return Ok(());
    }
    let now = Instant::now();
    m.phase = Phase::Recovering {
        slot,
        lost: robot.to_string(),
        since: now,
        stage: Stage::AwaitRejoin {
            until: now + m.cfg.policy.rejoin_wait,
        },
    };
    if m.cfg.policy.rejoin_wait.is_zero() {
        reassign_or_abort(m, slot, robot)?;
    }
    Ok(())
}

/// Finds an idle robot that can do `slot`'s work.
fn spare_for(m: &Master, slot: u16) -> Option<String> {
    let want = m
        .program
        .catalog
        .get(&m.program.robots[slot as usize].robot_type)?;
    m.registry
        .robots
        .iter()
        .filter(|(id, r)| {
            !r.lost
                && r.joined_slot.is_none()
                && !m.slot_robot.contains(id)
                && fresh(m, id)
                && m.program.catalog.get(&r.robot_type).is_some_and(|t| {
                    t.gripper == want.gripper
                        && t.grasp_force_n >= want.grasp_force_n
                        && (!want.has_lift() || t.has_lift())
                        && t.mobile >= want.mobile
                })
        })
        .map(|(id, _)| id.clone())
        .next()
}

fn reassign_or_abort(m: &mut Master, slot: u16, lost: &str) -> anyhow::Result<()> {
    let current = m.coord.current(slot).unwrap_or(0);
    let states = &m.program.machines[slot as usize].states;
    // A lost robot whose jaws hold the object keeps holding it (its motors brake):
    // no other robot can take that grip over, so its work cannot be handed on.
    // `current` is the state running or next to run: it may start gripping, or,
    // running, be the grasp itself (its successor starts gripping: the jaws may be
    // closing on the object already).
    let needs = |i: u16| states.get(i as usize).is_some_and(|s| s.needs_grip);
    let gripping = needs(current) || (m.coord.active(slot) == Some(current) && needs(current + 1));
    let spare = if m.cfg.policy.reassign && !gripping {
        spare_for(m, slot)
    } else {
        None
    };
    // A spare may still be joining (a loss right at the start): look again shortly,
    // for a while, still taking the lost robot back should it return.
    if spare.is_none()
        && m.cfg.policy.reassign
        && !gripping
        && let Phase::Recovering { since, stage, .. } = &mut m.phase
        && since.elapsed() < SPARE_WAIT
    {
        *stage = Stage::AwaitRejoin {
            until: Instant::now() + std::time::Duration::from_millis(50),
        };
        return Ok(());
    }
    if let Some(spare) = spare {
        // Replay every state since the robot last had nothing to do with the object:
        // back from the current state over the states that start without the grip
        // (the spare's own approach and grasp, from where it stands).
        let mut replay_from = current as usize;
        while replay_from > 0 && !states[replay_from - 1].needs_grip {
            replay_from -= 1;
        }
        let catch_up: Vec<u16> = (replay_from as u16..current).collect();
        tracing::info!(%lost, %spare, slot, ?catch_up, current, "reassigning the lost robot's work");
        m.slot_robot[slot as usize] = spare.clone();
        m.journal.append(Event::SlotServed {
            slot,
            robot: spare.clone(),
        })?;
        m.faults.push(format!(
            "{lost}'s slot handed to {spare} (replaying {} state(s))",
            catch_up.len()
        ));
        resync(m, &spare, slot, catch_up, false)?;
        if let Phase::Recovering { stage, .. } = &mut m.phase {
            *stage = Stage::AwaitCatchUp { robot: spare };
        }
        return Ok(());
    }
    let why = if !m.cfg.policy.reassign {
        "reassignment is off".to_string()
    } else if gripping {
        format!(
            "it held the object in state {}, a grip no other robot can take over",
            states
                .get(current as usize)
                .map(|s| s.name.as_str())
                .unwrap_or("?")
        )
    } else {
        "no idle robot of the same capability is available".to_string()
    };
    m.finish(false, format!("{lost} was lost and {why}: aborted"))
}

/// A robot reports it caught up with its slot.
pub(crate) fn on_caught_up(m: &mut Master, robot: &str, slot: u16) -> anyhow::Result<()> {
    match m.phase.clone() {
        Phase::Recovering {
            stage: Stage::AwaitCatchUp { robot: r },
            ..
        } if r == robot => {
            m.registry.entry(robot, "").lost = false;
            m.phase = Phase::Running;
            m.decide(DecisionKind::Resume, None)?;
            m.authorize(None)?;
        }
        Phase::Resuming { mut pending, since } => {
            pending.retain(|p| p != robot);
            m.registry.entry(robot, "").lost = false;
            if pending.is_empty() {
                m.phase = Phase::Running;
                m.decide(DecisionKind::Resume, None)?;
                m.authorize(None)?;
            } else {
                m.phase = Phase::Resuming { pending, since };
            }
        }
        _ => tracing::debug!(robot, slot, "caught up outside a recovery"),
    }
    Ok(())
}

/// Timers of a recovery or a resumption.
pub(crate) fn tick(m: &mut Master) -> anyhow::Result<()> {
    match m.phase.clone() {
        Phase::Recovering {
            slot,
            lost,
            since,
            stage,
        } => match stage {
            Stage::AwaitRejoin { until } => {
                if fresh(m, &lost) {
                    tracing::info!(robot = %lost, "lost robot is back: resynchronising it");
                    m.registry.entry(&lost, "").lost = false;
                    resync(m, &lost, slot, vec![], true)?;
                    if let Phase::Recovering { stage, .. } = &mut m.phase {
                        *stage = Stage::AwaitCatchUp {
                            robot: lost.clone(),
                        };
                    }
                } else if Instant::now() >= until {
                    reassign_or_abort(m, slot, &lost)?;
                }
            }
            Stage::AwaitCatchUp { robot } => {
                if since.elapsed() > m.cfg.policy.recovery_timeout {
                    m.finish(
                        false,
                        format!("{robot} did not catch up with {lost}'s slot in time: aborted"),
                    )?;
                }
            }
        },
        Phase::Resuming { pending, since } => {
            // Resync each robot once, when it is there.
            for (slot, id) in m.slot_robot.clone().iter().enumerate() {
                if pending.contains(id)
                    && fresh(m, id)
                    && !m.registry.get(id).is_some_and(|r| r.lost)
                {
                    m.registry.entry(id, "").lost = true; // marks "resync sent" until it catches up
                    resync(m, id, slot as u16, vec![], true)?;
                }
            }
            if since.elapsed() > m.cfg.assemble_timeout {
                m.finish(
                    false,
                    format!(
                        "the fleet did not come back to the restarted master: waiting for {}",
                        pending.join(", ")
                    ),
                )?;
            }
        }
        _ => {}
    }
    Ok(())
}
