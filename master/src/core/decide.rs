//! Decisions: numbered once, journalled before they are published, and made durable
//! first when they let robots move or end the run; authorizations from the net; the
//! end of the run; the recovery's actions carried out.

use manyhands_shared::journal::Event;
use manyhands_shared::protocol::{Authorization, Decision, DecisionKind, seal};

use super::{Core, Effect, Phase};
use crate::recovery::{Action, Plan, SlotRecovery};

impl Core {
    /// Issues a decision: the next number, journalled, made durable first when it
    /// grants something, then published.
    pub(crate) fn decide(&mut self, kind: DecisionKind, in_reply_to: Option<(String, u64)>) {
        self.seq += 1;
        let mut d = Decision {
            program: self.hash,
            epoch: self.epoch,
            seq: self.seq,
            in_reply_to,
            kind,
            seal: [0; 16],
        };
        d.seal = seal(&self.settings.decision_key, &d);
        if self.recent.len() == super::RESEND_KEPT {
            self.recent.pop_front();
        }
        self.recent.push_back((d.clone(), None));
        let run = self.settings.fleet.as_str();
        tracing::info!(run, seq = d.seq, kind = decision_name(&d.kind), args = %decision_args(&d.kind), "decision");
        if let DecisionKind::Authorize(list) = &d.kind {
            for a in list {
                let state = self.program.state_name(a.slot, a.state).unwrap_or("?");
                tracing::info!(run, robot = %a.robot, state, slot = a.slot, seq = d.seq, "authorized");
            }
        }
        // An authorization goes out first and is made durable after: every agent
        // hears it and keeps it, and a master that died in between is succeeded by
        // one that takes it back from their witnesses before it decides anything
        // (`inbound::adopt`), so it never grants a state twice. What admits an
        // incarnation, resyncs a robot or ends the run is durable before anyone
        // hears of it. An `Ack` grants nothing and a `Hold` only stops robots: they
        // go out at once and reach the disk with the next batch (a restarted master
        // skips ahead in numbers, so one lost with a crash is never reused).
        let authorizes = matches!(d.kind, DecisionKind::Authorize(_));
        let witnessed = authorizes && self.run_on_disk;
        self.run_on_disk |= authorizes;
        let grants = !matches!(d.kind, DecisionKind::Ack | DecisionKind::Hold { .. });
        self.effects
            .push(Effect::Journal(Event::Decision(d.clone())));
        if witnessed {
            self.effects.push(Effect::Publish(d));
            self.effects.push(Effect::SyncSoon);
        } else {
            if grants {
                self.effects.push(Effect::Sync);
            }
            self.effects.push(Effect::Publish(d));
        }
    }

    /// Authorizes what the net allows now, answering `in_reply_to` (an `Ack` if
    /// nothing). While the fleet holds, authorizations still go out: the robots
    /// take them and wait for the resume.
    pub(crate) fn authorize(&mut self, in_reply_to: Option<(String, u64)>) {
        let before = self.coord.fired().len();
        let grants = self.coord.grants();
        // One record per firing: a joint start grants several robots at once.
        let fired: Vec<u32> = self.coord.fired()[before..].to_vec();
        for t in fired {
            self.effects
                .push(Effect::Journal(Event::Fired { transition: t }));
        }
        let auths: Vec<Authorization> = grants
            .iter()
            .map(|g| Authorization {
                robot: self.slot_robot[g.robot as usize].clone(),
                slot: g.robot,
                state: g.state,
                delay_ms: g.delay_ms,
            })
            .collect();
        if auths.is_empty() {
            if self.coord.complete() {
                // The last completion is answered by the end of the run itself, so
                // the world stops on the same tick every time.
                self.finish_replying(true, "every robot finished its program".into(), in_reply_to);
                return;
            }
            if in_reply_to.is_some() {
                self.decide(DecisionKind::Ack, in_reply_to);
            }
        } else {
            self.decide(DecisionKind::Authorize(auths), in_reply_to);
        }
        if self.coord.complete() {
            self.finish(true, "every robot finished its program".into());
        }
    }

    /// Ends the run.
    pub(crate) fn finish(&mut self, completed: bool, reason: String) {
        self.finish_replying(completed, reason, None)
    }

    fn finish_replying(
        &mut self,
        completed: bool,
        reason: String,
        in_reply_to: Option<(String, u64)>,
    ) {
        if matches!(self.phase, Phase::Done { .. }) {
            return;
        }
        self.decide(
            DecisionKind::Stop {
                reason: reason.clone(),
                completed,
            },
            in_reply_to,
        );
        self.effects.push(Effect::Journal(Event::Closed {
            completed,
            reason: reason.clone(),
        }));
        self.effects.push(Effect::Sync);
        tracing::info!(completed, %reason, "run over");
        self.phase = Phase::Done { completed, reason };
    }

    /// Carries out what the recovery decided.
    pub(crate) fn apply(&mut self, actions: Vec<Action>) {
        let taken_up: Vec<String> = actions
            .iter()
            .filter_map(|a| match a {
                Action::Resync { robot, .. } => Some(robot.clone()),
                _ => None,
            })
            .collect();
        // A robot taken up alone (the only slot recovering) resumes with the fleet
        // as soon as it has caught up: it need not hear the hold again.
        let alone = taken_up.len() == 1
            && self
                .recovery
                .slots()
                .iter()
                .filter(|s| **s != SlotRecovery::Healthy)
                .count()
                == 1;
        let mut hold_told = alone;
        for a in actions {
            if matches!(self.phase, Phase::Done { .. }) {
                return;
            }
            match a {
                Action::Fault {
                    slot,
                    robot,
                    incarnation,
                    reason,
                } => {
                    tracing::warn!(run = %self.settings.fleet, %robot, %reason, "fault");
                    self.faults.push(reason.clone());
                    self.effects.push(Effect::Journal(Event::Lost {
                        slot,
                        robot,
                        incarnation,
                        reason,
                    }));
                }
                Action::Hold { reason } => self.decide(DecisionKind::Hold { reason }, None),
                Action::Reassign { slot, from, to } => {
                    let n = super::facts::Facts(self).catch_up_len(slot);
                    tracing::info!(%from, %to, slot, "reassigning the lost robot's work");
                    self.slot_robot[slot as usize] = to.clone();
                    self.effects.push(Effect::Journal(Event::SlotServed {
                        slot,
                        robot: to.clone(),
                    }));
                    self.faults.push(format!(
                        "{from}'s slot handed to {to} (replaying {n} state(s))"
                    ));
                }
                Action::Resync { robot, slot, plan } => {
                    if !hold_told {
                        hold_told = true;
                        self.hold_for_take_up(&robot, &taken_up);
                    }
                    self.resync(&robot, slot, plan)
                }
                Action::Resume => {
                    self.decide(DecisionKind::Resume, None);
                    self.authorize(None);
                }
                Action::Abort { reason } => self.finish(false, reason),
            }
        }
    }

    /// The fleet holds whenever a robot is taken up (its slot is not healthy), but
    /// the robot may never have heard the hold: a new agent admitted after it went
    /// out, or one cut off then. Without it, it would run on once caught up while
    /// another slot still has no robot — a joint state with its partner missing.
    /// So the hold goes out again before the resyncs, unless the robot is the only
    /// one recovering; a hold stops the catch-ups under way too, so every other
    /// robot catching up (not among `taken_up`, the robots resynced now) is told
    /// to go on with the same resync.
    fn hold_for_take_up(&mut self, robot: &str, taken_up: &[String]) {
        self.decide(
            DecisionKind::Hold {
                reason: format!("{robot} is taken up: every robot holds until the fleet resumes"),
            },
            None,
        );
        let moving: Vec<(String, u16, Plan)> = self
            .recovery
            .slots()
            .iter()
            .enumerate()
            .filter_map(|(i, s)| match s {
                SlotRecovery::CatchingUp {
                    robot,
                    plan,
                    paused: false,
                    ..
                } if !plan.catch_up.is_empty() && !taken_up.contains(robot) => {
                    Some((robot.clone(), i as u16, plan.clone()))
                }
                _ => None,
            })
            .collect();
        for (robot, slot, plan) in moving {
            self.resync(&robot, slot, plan);
        }
    }

    /// Tells `robot` to take `slot` up: replay `plan.catch_up`, then the slot's
    /// current state (at its recorded step when `plan.from_step`).
    pub(crate) fn resync(&mut self, robot: &str, slot: u16, plan: Plan) {
        let current = self.coord.current(slot).unwrap_or(0);
        let active = self.coord.active(slot).is_some();
        let p = self.progress[slot as usize].clone();
        let (step, baseline) = if plan.from_step && p.active == Some(current) {
            (p.step, p.baseline)
        } else {
            (0, None)
        };
        let reports_seen = self.registry.get(robot).map(|r| r.report_seq).unwrap_or(0);
        // A spare (its plan does not resume a step) replays up to where the slot
        // is now: a witness taken since the plan was made may have moved it on.
        let catch_up = if plan.from_step {
            plan.catch_up
        } else {
            crate::recovery::Fleet::catch_up(&super::facts::Facts(self), slot)
        };
        self.decide(
            DecisionKind::Resync {
                robot: robot.to_string(),
                slot,
                catch_up,
                state: current,
                start: active,
                step,
                baseline,
                reports_seen,
            },
            None,
        );
    }
}

/// A decision's kind in one word, for logs and traces.
pub fn decision_name(k: &DecisionKind) -> &'static str {
    match k {
        DecisionKind::Start => "start",
        DecisionKind::Admit { .. } => "admit",
        DecisionKind::Authorize(_) => "authorize",
        DecisionKind::Ack => "ack",
        DecisionKind::Hold { .. } => "hold",
        DecisionKind::Resume => "resume",
        DecisionKind::Resync { .. } => "resync",
        DecisionKind::Stop { .. } => "stop",
    }
}

/// A decision's arguments in words, for logs and traces.
pub fn decision_args(k: &DecisionKind) -> String {
    match k {
        DecisionKind::Start | DecisionKind::Ack | DecisionKind::Resume => String::new(),
        DecisionKind::Admit {
            robot, incarnation, ..
        } => format!("{robot} as incarnation {incarnation}"),
        DecisionKind::Authorize(list) => list
            .iter()
            .map(|a| format!("{} slot {} state {}", a.robot, a.slot, a.state))
            .collect::<Vec<_>>()
            .join(", "),
        DecisionKind::Hold { reason } => reason.clone(),
        DecisionKind::Resync {
            robot,
            slot,
            catch_up,
            state,
            start,
            step,
            ..
        } => format!(
            "{robot} takes slot {slot} up: replays {} state(s), then state {state}{} at step {step}",
            catch_up.len(),
            if *start { " (running)" } else { "" }
        ),
        DecisionKind::Stop { reason, completed } => format!("completed {completed}: {reason}"),
    }
}
