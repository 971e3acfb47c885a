//! The fleet's coordination net: the dual-arm paper's condition/event Petri net
//! (its §V, Fig. 6, Tables II–III) generalised from two arms to N robots.
//!
//! Places are conditions: "robot r is ready for its state i", "robot r is active in
//! state i", "robot r is done", and signal places that carry "robot a finished (or
//! started) state i" to a transition of another robot. Transitions are events:
//! *start* transitions, fired by the master, put one or more robots into a state at
//! once (the paper's transition 7: "new task for left and right arm"); *finish*
//! transitions fire when a robot reports a state completed. A start transition may
//! carry a deterministic delay, as the paper's timed transitions do.
//!
//! Firing follows condition/event semantics: a transition is enabled when every input
//! condition holds and no output condition (that is not also an input) holds already.

use serde::{Deserialize, Serialize};

/// What a place stands for.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize, bincode::Encode, bincode::Decode)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum PlaceKind {
    /// Robot `robot` may start its state `state` (it has finished the one before).
    Ready {
        /// Robot index in the program.
        robot: u16,
        /// State index in that robot's machine.
        state: u16,
    },
    /// Robot `robot` is executing its state `state`.
    Active {
        /// Robot index.
        robot: u16,
        /// State index.
        state: u16,
    },
    /// Robot `robot` has finished its last state.
    Done {
        /// Robot index.
        robot: u16,
    },
    /// A condition one transition produces for another robot's start.
    Signal,
}

/// A condition of the net.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize, bincode::Encode, bincode::Decode)]
pub struct Place {
    /// Human-readable name, e.g. `lift-1 ready for "grasp"`.
    pub name: String,
    /// What the place stands for.
    pub kind: PlaceKind,
}

/// What a transition does.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize, bincode::Encode, bincode::Decode)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum TransitionKind {
    /// The master authorizes these robots to start these states, all at once.
    Start {
        /// `(robot, state)` pairs entering their states together.
        members: Vec<(u16, u16)>,
    },
    /// A robot reported its state completed.
    Finish {
        /// Robot index.
        robot: u16,
        /// State index.
        state: u16,
    },
}

/// An event of the net.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize, bincode::Encode, bincode::Decode)]
pub struct Transition {
    /// Human-readable name.
    pub name: String,
    /// What firing it means.
    pub kind: TransitionKind,
    /// Input places (pre-conditions).
    pub pre: Vec<u32>,
    /// Output places (post-conditions).
    pub post: Vec<u32>,
    /// Deterministic delay between becoming enabled and firing, ms of robot time.
    pub delay_ms: u32,
}

/// The coordination net of a fleet program.
#[derive(
    Debug, Clone, PartialEq, Eq, Default, Serialize, Deserialize, bincode::Encode, bincode::Decode,
)]
pub struct CoordinationNet {
    /// The conditions.
    pub places: Vec<Place>,
    /// The events.
    pub transitions: Vec<Transition>,
    /// The places marked at the start.
    pub initial: Vec<u32>,
}

/// Which places hold a token (a condition/event net is safe: at most one per place).
#[derive(
    Debug,
    Clone,
    PartialEq,
    Eq,
    Hash,
    PartialOrd,
    Ord,
    Serialize,
    Deserialize,
    bincode::Encode,
    bincode::Decode,
)]
pub struct Marking(pub Vec<u64>);

impl Marking {
    /// A marking with no token in `n` places.
    pub fn empty(n: usize) -> Marking {
        Marking(vec![0; n.div_ceil(64)])
    }
    /// Whether place `p` holds a token.
    pub fn has(&self, p: u32) -> bool {
        self.0[p as usize / 64] >> (p % 64) & 1 == 1
    }
    /// Puts or removes the token of place `p`.
    pub fn set(&mut self, p: u32, on: bool) {
        let (w, b) = (p as usize / 64, p % 64);
        if on {
            self.0[w] |= 1 << b;
        } else {
            self.0[w] &= !(1 << b);
        }
    }
    /// The marked places, in order.
    pub fn places(&self) -> Vec<u32> {
        let mut out = Vec::new();
        for (w, bits) in self.0.iter().enumerate() {
            let mut b = *bits;
            while b != 0 {
                let i = b.trailing_zeros();
                out.push(w as u32 * 64 + i);
                b &= b - 1;
            }
        }
        out
    }
}

impl CoordinationNet {
    /// Adds a place and returns its index.
    pub fn add_place(&mut self, name: String, kind: PlaceKind) -> u32 {
        self.places.push(Place { name, kind });
        (self.places.len() - 1) as u32
    }

    /// Adds a transition and returns its index.
    pub fn add_transition(
        &mut self,
        name: String,
        kind: TransitionKind,
        pre: Vec<u32>,
        post: Vec<u32>,
    ) -> u32 {
        self.transitions.push(Transition {
            name,
            kind,
            pre,
            post,
            delay_ms: 0,
        });
        (self.transitions.len() - 1) as u32
    }

    /// The initial marking.
    pub fn initial_marking(&self) -> Marking {
        let mut m = Marking::empty(self.places.len());
        for &p in &self.initial {
            m.set(p, true);
        }
        m
    }

    /// Whether transition `t` may fire in `m`.
    pub fn enabled(&self, m: &Marking, t: usize) -> bool {
        let tr = &self.transitions[t];
        tr.pre.iter().all(|&p| m.has(p))
            && tr.post.iter().all(|&p| !m.has(p) || tr.pre.contains(&p))
    }

    /// Every transition enabled in `m`.
    pub fn enabled_all(&self, m: &Marking) -> Vec<usize> {
        (0..self.transitions.len())
            .filter(|&t| self.enabled(m, t))
            .collect()
    }

    /// Fires `t` in `m` (the caller checked it is enabled).
    pub fn fire(&self, m: &mut Marking, t: usize) {
        let tr = &self.transitions[t];
        for &p in &tr.pre {
            m.set(p, false);
        }
        for &p in &tr.post {
            m.set(p, true);
        }
    }

    /// Whether firing `t` in `m` would put a second token on a place (a "contact":
    /// the net would not be a safe condition/event net).
    pub fn contact(&self, m: &Marking, t: usize) -> Option<u32> {
        let tr = &self.transitions[t];
        if !tr.pre.iter().all(|&p| m.has(p)) {
            return None;
        }
        tr.post
            .iter()
            .copied()
            .find(|&p| m.has(p) && !tr.pre.contains(&p))
    }

    /// The final marking: every robot done, nothing else.
    pub fn is_final(&self, m: &Marking) -> bool {
        self.places
            .iter()
            .enumerate()
            .all(|(i, p)| m.has(i as u32) == matches!(p.kind, PlaceKind::Done { .. }))
    }

    /// The finish transition of `(robot, state)`.
    pub fn finish_of(&self, robot: u16, state: u16) -> Option<usize> {
        self.transitions
            .iter()
            .position(|t| t.kind == TransitionKind::Finish { robot, state })
    }

    /// The start transition that puts `(robot, state)` into its state.
    pub fn start_of(&self, robot: u16, state: u16) -> Option<usize> {
        self.transitions.iter().position(|t| match &t.kind {
            TransitionKind::Start { members } => members.contains(&(robot, state)),
            TransitionKind::Finish { .. } => false,
        })
    }

    /// Whether every place has at most one output transition: no two events compete
    /// for one condition. In such a net an enabled transition stays enabled until it
    /// fires (persistence), which the checker exploits.
    pub fn conflict_free(&self) -> bool {
        let mut outputs = vec![0u32; self.places.len()];
        for t in &self.transitions {
            for &p in &t.pre {
                outputs[p as usize] += 1;
            }
        }
        outputs.iter().all(|&n| n <= 1)
    }
}
