//! The run's invariants, checked where they could first be broken: decision
//! numbers never reused, no state authorized twice, each loss journalled once per
//! robot incarnation until it is recovered, nobody working while a slot has no
//! robot (nor on a joint state whose partner is gone), every robot working only
//! on a state whose predecessors it has performed. A panic names the one broken.

use std::collections::BTreeSet;

use manyhands_shared::journal::Event;
use manyhands_shared::program::{FleetProgram, Sync};
use manyhands_shared::protocol::{Decision, DecisionKind, ReportKind};

use super::agent::Moved;
use super::world::{DT_MS, World};

/// The losses `journal` records whose robot has not caught up since (serving its
/// slot: a robot it was handed from may answer its own resync late), or the first
/// loss it records again before that.
pub(super) fn losses(
    program: &FleetProgram,
    journal: &[Event],
) -> Result<BTreeSet<(String, u64)>, (String, u64)> {
    let mut lost = BTreeSet::new();
    let mut serving: Vec<String> = program.robots.iter().map(|r| r.id.clone()).collect();
    for e in journal {
        match e {
            // Recorded now (the insert), unless already open.
            Event::Lost {
                robot, incarnation, ..
            } if !lost.insert((robot.clone(), *incarnation)) => {
                return Err((robot.clone(), *incarnation));
            }
            Event::SlotServed { slot, robot } => serving[*slot as usize] = robot.clone(),
            Event::Report(r) => {
                if let ReportKind::CaughtUp { slot } = r.kind
                    && serving[slot as usize] == r.robot
                {
                    lost.retain(|(x, _)| *x != r.robot);
                }
            }
            _ => {}
        }
    }
    Ok(lost)
}

impl World {
    /// A record going to the journal: a loss not recorded already.
    pub(super) fn check_journalled(&self, ev: &Event) {
        if let Event::Lost {
            robot, incarnation, ..
        } = ev
        {
            let open = losses(&self.program, &self.disk).unwrap_or_default();
            assert!(
                !open.contains(&(robot.clone(), *incarnation)),
                "(c) the loss of {robot} incarnation {incarnation} is journalled twice"
            );
        }
    }

    /// A decision going out now: numbered past every one before it, no state
    /// authorized twice, a joint state's member only while its partners have
    /// robots or the fleet holds.
    ///
    /// Authorized twice is allowed in one case only, the price of publishing an
    /// authorization before it is durable: the first never reached the disk, and
    /// every agent process that heard it admitted is dead or cut off — nobody is
    /// left to witness it in time (the whole fleet and its master died within one
    /// sync of the journal; or the others lost it on its way, and those that
    /// heard it were cut off until after the next master stopped gathering, or not
    /// admitted yet, their heartbeats saying nothing to a master).
    pub(super) fn check_published(&mut self, d: &Decision) {
        if let Some(last) = self.published.last() {
            assert!(
                (d.epoch, d.seq) > (last.epoch, last.seq) && d.seq > last.seq,
                "(a) decision {}/{} published after {}/{}",
                d.epoch,
                d.seq,
                last.epoch,
                last.seq
            );
        }
        if let DecisionKind::Authorize(list) = &d.kind {
            for a in list {
                if let Some(&first) = self.authorized.get(&(a.slot, a.state)) {
                    let on_disk = self
                        .disk
                        .iter()
                        .any(|e| matches!(e, Event::Decision(x) if x.seq == first));
                    let witness_alive = self.heard_by.get(&first).is_some_and(|hs| {
                        hs.iter().any(|(i, session)| {
                            let r = &self.robots[*i];
                            r.cut_until.is_none()
                                && r.proc.as_ref().is_some_and(|p| p.session == *session)
                        })
                    });
                    assert!(
                        !on_disk && !witness_alive,
                        "(b) slot {} state {} authorized twice (decision {}, first {first}: on disk {on_disk}, a witness alive {witness_alive})\n{}",
                        a.slot,
                        a.state,
                        d.seq,
                        self.story()
                    );
                    self.unwitnessed_regrants += 1;
                }
                self.authorized.insert((a.slot, a.state), d.seq);
                // A joint state's member goes out while its partner has no robot
                // only if the fleet holds: it waits for the resume.
                for p in self.partners(a.slot, a.state) {
                    let rec = self.core.recovery();
                    assert!(
                        !rec.slots()[p as usize].without_robot() || rec.holding(),
                        "(d) slot {} state {} authorized while partner slot {p} has no robot and the fleet moves",
                        a.slot,
                        a.state
                    );
                }
            }
        }
    }

    /// The other slots of the joint start `(slot, state)` belongs to.
    pub(super) fn partners(&self, slot: u16, state: u16) -> Vec<u16> {
        self.program
            .syncs
            .iter()
            .filter_map(|s| match s {
                Sync::Together { states } if states.contains(&(slot, state)) => Some(states),
                _ => None,
            })
            .flatten()
            .filter(|&&(s, _)| s != slot)
            .map(|&(s, _)| s)
            .collect()
    }

    /// Robot `i` worked on `m` now: only after every earlier state of the slot
    /// (performed by this robot: a spare replays them); and nobody works while a
    /// slot has no robot (a spare's catch-up excepted), nor on a joint state whose
    /// partner the master should have found lost by now.
    pub(super) fn check_moved(&mut self, i: usize, m: Moved) {
        let r = &self.robots[i];
        let missing: Vec<u16> = (0..m.state)
            .filter(|&s| !r.performed.contains(&(m.slot, s)))
            .collect();
        assert!(
            missing.is_empty(),
            "(e) {} works on slot {} state {} without having performed its states {missing:?}\n{}\nDISK\n{}",
            r.id,
            m.slot,
            m.state,
            self.story(),
            self.disk
                .iter()
                .filter(|e| !matches!(e, Event::Report(_)))
                .map(|e| format!("{e:?}").chars().take(150).collect::<String>())
                .collect::<Vec<_>>()
                .join("\n")
        );
        if m.finished {
            self.robots[i].performed.insert((m.slot, m.state));
        }
        // A robot that lost a decision on its way (a hold, perhaps) works on until
        // it hears a later one or a beat, and the master sends it again within
        // `LOST_NOTICED_MS` (checked as time passes).
        if m.catch_up || self.robots[i].lost.is_some() {
            return;
        }
        let r = &self.robots[i];
        let rec = self.core.recovery();
        for (s, sr) in rec.slots().iter().enumerate() {
            assert!(
                !sr.without_robot(),
                "(d) {} works on slot {} state {} while slot {s} has no robot ({})",
                r.id,
                m.slot,
                m.state,
                sr.name()
            );
        }
        let detect = self.settings.deadlines.heartbeat_deadline.as_millis() as u64 + 2 * DT_MS;
        for p in self.partners(m.slot, m.state) {
            if self.core.coordinator().active(p) != Some(m.state) {
                continue;
            }
            let partner = &self.core.slot_robots()[p as usize];
            let Some(pr) = self.robots.iter().find(|x| x.id == *partner) else {
                continue;
            };
            if let Some(t) = pr.unreachable_since {
                assert!(
                    self.now_ms - t <= detect,
                    "(d) {} works on joint state {} of slot {} while its partner {partner} has been unreachable for {} ms",
                    r.id,
                    m.state,
                    m.slot,
                    self.now_ms - t
                );
            }
        }
    }

    /// The journal as the e2e tests read it: no state authorized twice, each loss
    /// once per robot incarnation (until the robot caught up: a robot cut off,
    /// heard again and cut off again is lost twice).
    pub fn check_disk(&self) {
        let mut auth = BTreeSet::new();
        for e in &self.disk {
            if let Event::Decision(d) = e
                && let DecisionKind::Authorize(list) = &d.kind
            {
                for a in list {
                    assert!(
                        auth.insert((a.slot, a.state)),
                        "(b) the journal authorizes slot {} state {} twice",
                        a.slot,
                        a.state
                    );
                }
            }
        }
        if let Err((robot, inc)) = losses(&self.program, &self.disk) {
            panic!("(c) the journal records the loss of {robot} incarnation {inc} twice");
        }
    }

    /// The decisions' kinds, in words, for failure messages.
    pub fn story(&self) -> String {
        self.published
            .iter()
            .map(|d| {
                format!(
                    "{}/{} {} {}",
                    d.epoch,
                    d.seq,
                    crate::core::decide::decision_name(&d.kind),
                    crate::core::decide::decision_args(&d.kind)
                )
            })
            .collect::<Vec<_>>()
            .join("\n")
    }
}
