//! Executing the coordination net: which states may start now, and what a robot's
//! completion changes. Pure logic over the program's net; the master process wraps
//! it with transport, journal and fault handling, and tests drive it directly.

use std::sync::Arc;

use manyhands_shared::program::{FleetProgram, Marking, TransitionKind};

/// One robot allowed to enter one state.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Grant {
    /// Robot index.
    pub robot: u16,
    /// State index.
    pub state: u16,
    /// Deterministic delay before the state starts, ms of robot time.
    pub delay_ms: u32,
    /// The start transition fired.
    pub transition: u32,
}

/// A report the net cannot accept.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[non_exhaustive]
pub enum CoordError {
    /// The robot index is not in the program.
    #[error("robot {0} is not in the program")]
    UnknownRobot(u16),
    /// The robot reported a state it was not authorized for, or twice.
    #[error("{robot} reported {state:?} finished, but it is not active in it")]
    NotActive {
        /// Robot id.
        robot: String,
        /// State name (or index).
        state: String,
    },
}

/// The state of the net during a run.
#[derive(Debug, Clone)]
pub struct Coordinator {
    program: Arc<FleetProgram>,
    marking: Marking,
    fired: Vec<u32>,
}

impl Coordinator {
    /// A coordinator at the net's initial marking.
    pub fn new(program: Arc<FleetProgram>) -> Coordinator {
        let marking = program.net.initial_marking();
        Coordinator {
            program,
            marking,
            fired: Vec::new(),
        }
    }

    /// The program.
    pub fn program(&self) -> &FleetProgram {
        &self.program
    }

    /// The current marking.
    pub fn marking(&self) -> &Marking {
        &self.marking
    }

    /// Every transition fired so far, in order (the journal replays them).
    pub fn fired(&self) -> &[u32] {
        &self.fired
    }

    /// Fires every enabled start transition; returns the grants they make.
    pub fn grants(&mut self) -> Vec<Grant> {
        let mut out = Vec::new();
        loop {
            let net = &self.program.net;
            let next = (0..net.transitions.len()).find(|&t| {
                matches!(net.transitions[t].kind, TransitionKind::Start { .. })
                    && net.enabled(&self.marking, t)
            });
            let Some(t) = next else { break };
            out.extend(self.fire_start(t));
        }
        out
    }

    fn fire_start(&mut self, t: usize) -> Vec<Grant> {
        let net = &self.program.net;
        net.fire(&mut self.marking, t);
        self.fired.push(t as u32);
        let tr = &net.transitions[t];
        match &tr.kind {
            TransitionKind::Start { members } => members
                .iter()
                .map(|&(robot, state)| Grant {
                    robot,
                    state,
                    delay_ms: tr.delay_ms,
                    transition: t as u32,
                })
                .collect(),
            TransitionKind::Finish { .. } => Vec::new(),
        }
    }

    /// Fires transition `t` as the journal recorded it (a restarted master catching
    /// up). Refuses a transition that is not enabled: the journal and the program
    /// disagree.
    pub fn replay(&mut self, t: u32) -> Result<(), CoordError> {
        let net = &self.program.net;
        if (t as usize) >= net.transitions.len() || !net.enabled(&self.marking, t as usize) {
            return Err(CoordError::NotActive {
                robot: "journal".into(),
                state: format!("transition {t}"),
            });
        }
        net.fire(&mut self.marking, t as usize);
        self.fired.push(t);
        Ok(())
    }

    /// Fires the start of `robot`'s `state` (a decision the journal lost, witnessed
    /// by an agent): refused unless that start is enabled now.
    pub fn start(&mut self, robot: u16, state: u16) -> Result<u32, CoordError> {
        let net = &self.program.net;
        let t = (0..net.transitions.len()).find(|&t| {
            matches!(&net.transitions[t].kind, TransitionKind::Start { members } if members.contains(&(robot, state)))
                && net.enabled(&self.marking, t)
        });
        match t {
            Some(t) => {
                self.fire_start(t);
                Ok(t as u32)
            }
            None => Err(CoordError::NotActive {
                robot: format!("robot {robot}"),
                state: format!("#{state} (its start is not enabled)"),
            }),
        }
    }

    /// Whether `robot` has finished `state` (states run in order).
    pub fn past(&self, robot: u16, state: u16) -> bool {
        self.done(robot) || self.current(robot).is_some_and(|c| c > state)
    }

    /// The first state of `robot` not yet finished: active, or the one it is ready for.
    pub fn current(&self, robot: u16) -> Option<u16> {
        self.program
            .net
            .places
            .iter()
            .enumerate()
            .find_map(|(i, p)| match p.kind {
                manyhands_shared::program::PlaceKind::Active { robot: r, state }
                | manyhands_shared::program::PlaceKind::Ready { robot: r, state }
                    if r == robot && self.marking.has(i as u32) =>
                {
                    Some(state)
                }
                _ => None,
            })
    }

    /// Robot `robot` finished its state `state`.
    pub fn finish(&mut self, robot: u16, state: u16) -> Result<(), CoordError> {
        let p = &self.program;
        if robot as usize >= p.robots.len() {
            return Err(CoordError::UnknownRobot(robot));
        }
        let not_active = || CoordError::NotActive {
            robot: p.robots[robot as usize].id.clone(),
            state: p.machines[robot as usize]
                .states
                .get(state as usize)
                .map(|s| s.name.clone())
                .unwrap_or_else(|| format!("#{state}")),
        };
        let t = p.net.finish_of(robot, state).ok_or_else(not_active)?;
        if !p.net.enabled(&self.marking, t) {
            return Err(not_active());
        }
        p.net.fire(&mut self.marking, t);
        self.fired.push(t as u32);
        Ok(())
    }

    /// The finish transition `finish` would fire, for the journal.
    pub fn last_fired(&self) -> Option<u32> {
        self.fired.last().copied()
    }

    /// The state robot `robot` is active in, if any.
    pub fn active(&self, robot: u16) -> Option<u16> {
        self.program
            .net
            .places
            .iter()
            .enumerate()
            .find_map(|(i, p)| match p.kind {
                manyhands_shared::program::PlaceKind::Active { robot: r, state }
                    if r == robot && self.marking.has(i as u32) =>
                {
                    Some(state)
                }
                _ => None,
            })
    }

    /// Whether robot `robot` has finished its last state.
    pub fn done(&self, robot: u16) -> bool {
        self.program.net.places.iter().enumerate().any(|(i, p)| {
            matches!(p.kind, manyhands_shared::program::PlaceKind::Done { robot: r } if r == robot)
                && self.marking.has(i as u32)
        })
    }

    /// Whether every robot is done.
    pub fn complete(&self) -> bool {
        self.program.net.is_final(&self.marking)
    }
}
