//! Executing one state: its steps in priority order, each step's behaviors turned into
//! motor commands on every sensor tick until its stop event fires (the paper's Fig. 8).
//!
//! Pure logic over the basic nodes' payloads: no transport, no clock but the ticks'
//! stamps, so it runs the same under a simulated world, a real robot and a unit test.
//!
//! A state past its deadline (`RobotState::deadline_ms`, counted from its first
//! tick) times out as a step does: the agent reports a fault, the master decides.
//!
//! Commands for actuators a step does not mention: base stopped, lift and gripper
//! kept. A `lift` with `comply` also drives the base to follow the tool's forward load
//! (admittance, added to any `drive` of the same step): the object's pull moves the
//! robot, as a flip's arc requires.

use manyhands_basic_nodes::payload::{
    BaseCommand, Commands, GripperCommand, LiftCommand, SensorFrame, gripper_mode, lift_mode,
};
use manyhands_shared::program::{Action, Cmp, LiftTarget, RobotState, Sensor, StopEvent};
use manyhands_shared::protocol::StepBaseline;

/// Base speed per newton of forward load while complying, (m/s)/N.
pub const ADMITTANCE_MPS_PER_N: f32 = 0.08;
/// Loads below this are ignored while complying, newtons (sensor noise).
pub const ADMITTANCE_DEADBAND_N: f32 = 0.4;
/// Fastest complying base speed, m/s.
pub const ADMITTANCE_MAX_MPS: f32 = 0.2;
/// How close a positioning action must come to count as reached.
pub const REACH_TOLERANCE_M: f32 = 0.003;

/// Nanoseconds of robot time in `ms` milliseconds (programs count in ms, sensor
/// stamps in ns).
fn ns(ms: u32) -> u64 {
    std::time::Duration::from_millis(ms.into()).as_nanos() as u64
}

/// What the robot's site provides that a program cannot know.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Site {
    /// Lift height of this robot's grasp feature, metres.
    pub grasp_height_m: f32,
    /// Whether the robot has a lift axis.
    pub has_lift: bool,
    /// Travel of the lift, metres: a rise cannot go beyond it.
    pub lift_travel_m: f32,
}

/// Sensor values at the start of a step, for `Changed` events: the protocol's
/// [`StepBaseline`], which a resynchronised robot gets back from its master.
pub type Baseline = StepBaseline;

/// The baseline of a frame.
pub fn baseline_of(f: &SensorFrame) -> Baseline {
    Baseline {
        lift_m: f.lift.height_m,
        travelled_m: f.odometry.travelled_m,
        force_n: f.jaw_force.force_n,
        opening_m: f.opening.opening_m,
        distance_m: f.range.distance_m,
        load_n: f.load.forward_n,
        lift_load_n: f.load.vertical_n,
        time_ns: f.stamp.time_ns,
    }
}

/// The value of sensor `s` in a baseline.
fn baseline_value(b: &Baseline, s: Sensor) -> f64 {
    match s {
        Sensor::JawForce => b.force_n as f64,
        Sensor::JawOpening => b.opening_m as f64,
        Sensor::LiftHeight => b.lift_m as f64,
        Sensor::Travelled => b.travelled_m,
        Sensor::Distance => b.distance_m as f64,
        Sensor::Load => b.load_n as f64,
        Sensor::LiftLoad => b.lift_load_n as f64,
    }
}

/// What a tick of execution concluded.
#[derive(Debug, Clone, PartialEq)]
pub enum Progress {
    /// The current step goes on.
    Running,
    /// A step's event fired (its index); the next step begins on the next tick.
    StepDone(usize),
    /// The last step's event fired: the state is complete.
    StateDone,
    /// A step passed its timeout.
    TimedOut {
        /// The step.
        step: usize,
        /// Its event, for the report.
        event: String,
    },
}

/// Runs one state.
#[derive(Debug, Clone)]
pub struct StateRun {
    state: RobotState,
    site: Site,
    step: usize,
    baseline: Option<Baseline>,
    /// For `stalled` events: the value the sensor is staying near, and since when.
    still: Option<(f64, u64)>,
    /// A resumed step's clock restarts at its first tick (its baseline's time is
    /// from before the outage).
    reclock: bool,
    /// Robot time the state's deadline counts from: its first tick, moved on by
    /// the time it was held.
    began_ns: Option<u64>,
    done: bool,
}

fn sensor(f: &SensorFrame, s: Sensor) -> f64 {
    baseline_value(&baseline_of(f), s)
}

impl StateRun {
    /// Starts `state` at its first step.
    pub fn new(state: RobotState, site: Site) -> StateRun {
        StateRun {
            state,
            site,
            step: 0,
            baseline: None,
            still: None,
            reclock: false,
            began_ns: None,
            done: false,
        }
    }

    /// Resumes `state` at `step` with a known baseline (after a restart).
    pub fn resume(
        state: RobotState,
        site: Site,
        step: usize,
        baseline: Option<Baseline>,
    ) -> StateRun {
        let n = state.steps.len();
        StateRun {
            state,
            site,
            step: step.min(n),
            baseline,
            still: None,
            reclock: true,
            // How long the state ran before the outage is not known here: its
            // deadline counts again from the resumption.
            began_ns: None,
            done: step >= n,
        }
    }

    /// Stops the state's clocks for `dt_ns` (the robot was held): step timeouts,
    /// `timeout` and `stalled` events count working time only.
    pub fn pause(&mut self, dt_ns: u64) {
        if let Some(b) = self.baseline.as_mut() {
            b.time_ns += dt_ns;
        }
        if let Some((_, since)) = self.still.as_mut() {
            *since += dt_ns;
        }
        if let Some(t) = self.began_ns.as_mut() {
            *t += dt_ns;
        }
    }

    /// The state.
    pub fn state(&self) -> &RobotState {
        &self.state
    }

    /// The current step's index.
    pub fn step(&self) -> usize {
        self.step
    }

    /// The baseline of the current step, once it has begun.
    pub fn baseline(&self) -> Option<Baseline> {
        self.baseline
    }

    fn lift_target(&self, t: &LiftTarget) -> f32 {
        match t {
            LiftTarget::Metres { m } => *m,
            LiftTarget::GraspSite => self.site.grasp_height_m,
        }
    }

    fn reached(&self, f: &SensorFrame, actions: &[Action]) -> bool {
        actions.iter().all(|a| match a {
            Action::OpenGripper { opening_m } => {
                f.opening.opening_m >= opening_m - REACH_TOLERANCE_M
            }
            Action::LiftTo { target } => {
                !self.site.has_lift
                    || (f.lift.height_m - self.lift_target(target)).abs() <= REACH_TOLERANCE_M
            }
            _ => true,
        })
    }

    fn fired(
        &mut self,
        f: &SensorFrame,
        until: &StopEvent,
        actions: &[Action],
        base: &Baseline,
    ) -> bool {
        match until {
            StopEvent::Contact => f.contact.touching == 1,
            StopEvent::Value {
                sensor: s,
                cmp,
                value,
            } => match cmp {
                Cmp::AtLeast => sensor(f, *s) >= *value as f64,
                Cmp::AtMost => sensor(f, *s) <= *value as f64,
            },
            StopEvent::Changed { sensor: s, by } => {
                let d = sensor(f, *s) - baseline_value(base, *s);
                // A rise that would pass the top of the lift ends at the top.
                let at_top = *s == Sensor::LiftHeight
                    && *by > 0.0
                    && f.lift.height_m >= self.site.lift_travel_m - 0.01;
                at_top
                    || if *by >= 0.0 {
                        d >= *by as f64 - 1e-4
                    } else {
                        d <= *by as f64 + 1e-4
                    }
            }
            StopEvent::ForceAbove { newtons } => f.jaw_force.force_n >= *newtons,
            StopEvent::ForceBelow { newtons } => f.jaw_force.force_n <= *newtons,
            StopEvent::Distance { metres } => f.range.distance_m <= *metres,
            StopEvent::Reached => self.reached(f, actions),
            StopEvent::Timeout { ms } => f.stamp.time_ns.saturating_sub(base.time_ns) >= ns(*ms),
            StopEvent::Stalled {
                sensor: s,
                within,
                ms,
            } => {
                let (v, now) = (sensor(f, *s), f.stamp.time_ns);
                match self.still {
                    Some((v0, _)) if (v - v0).abs() > *within as f64 => {
                        self.still = Some((v, now));
                        false
                    }
                    Some((_, since)) => now.saturating_sub(since) >= ns(*ms),
                    None => {
                        self.still = Some((v, now));
                        false
                    }
                }
            }
            // Every event is evaluated (a `stalled` one keeps watching).
            StopEvent::AnyOf { events } => events
                .iter()
                .fold(false, |any, e| self.fired(f, e, actions, base) | any),
        }
    }

    /// The commands that keep everything where it is.
    pub fn hold() -> Commands {
        Commands {
            base: BaseCommand {
                v_mps: 0.0,
                w_radps: 0.0,
            },
            lift: LiftCommand {
                mode: lift_mode::HOLD,
                value: 0.0,
            },
            gripper: GripperCommand {
                mode: gripper_mode::HOLD,
                value: 0.0,
            },
        }
    }

    fn commands(&self, f: &SensorFrame, actions: &[Action]) -> Commands {
        let mut c = StateRun::hold();
        for a in actions {
            match a {
                Action::OpenGripper { opening_m } => {
                    c.gripper = GripperCommand {
                        mode: gripper_mode::OPEN,
                        value: *opening_m,
                    }
                }
                Action::CloseGripper { force_n } => {
                    c.gripper = GripperCommand {
                        mode: gripper_mode::CLOSE,
                        value: *force_n,
                    }
                }
                Action::LiftTo { target } => {
                    c.lift = LiftCommand {
                        mode: lift_mode::POSITION,
                        value: self.lift_target(target),
                    };
                }
                Action::Lift { speed_mps, comply } => {
                    c.lift = LiftCommand {
                        mode: lift_mode::VELOCITY,
                        value: *speed_mps,
                    };
                    if *comply {
                        let load = f.load.forward_n;
                        let beyond = if load.abs() <= ADMITTANCE_DEADBAND_N {
                            0.0
                        } else {
                            load - ADMITTANCE_DEADBAND_N * load.signum()
                        };
                        c.base.v_mps += (beyond * ADMITTANCE_MPS_PER_N)
                            .clamp(-ADMITTANCE_MAX_MPS, ADMITTANCE_MAX_MPS);
                    }
                }
                Action::Drive { speed_mps } => c.base.v_mps = *speed_mps,
                Action::Turn { rate_radps } => c.base.w_radps = *rate_radps,
                Action::Push { force_n, speed_mps } => {
                    c.base.v_mps = if -f.load.forward_n < *force_n {
                        *speed_mps
                    } else {
                        0.0
                    };
                }
                Action::Hold | Action::Support | Action::Wait => {}
            }
        }
        c
    }

    /// One tick: the commands to send and what happened.
    pub fn tick(&mut self, f: &SensorFrame) -> (Commands, Progress) {
        let stamp = f.stamp;
        if self.done || self.step >= self.state.steps.len() {
            self.done = true;
            return (StateRun::hold(), Progress::StateDone);
        }
        if self.reclock {
            self.reclock = false;
            if let Some(b) = self.baseline.as_mut() {
                b.time_ns = f.stamp.time_ns;
            }
        }
        let base = *self.baseline.get_or_insert_with(|| baseline_of(f));
        let began = *self.began_ns.get_or_insert(stamp.time_ns);
        let step = self.state.steps[self.step].clone();
        if self.fired(f, &step.until, &step.actions, &base) {
            let idx = self.step;
            self.step += 1;
            self.baseline = None;
            self.still = None;
            if self.step >= self.state.steps.len() {
                self.done = true;
                return (StateRun::hold(), Progress::StateDone);
            }
            return (StateRun::hold(), Progress::StepDone(idx));
        }
        if stamp.time_ns.saturating_sub(base.time_ns) > ns(step.timeout_ms) {
            return (
                StateRun::hold(),
                Progress::TimedOut {
                    step: self.step,
                    event: step.until.to_string(),
                },
            );
        }
        let deadline_ms = self.state.deadline_ms;
        if deadline_ms > 0 && stamp.time_ns.saturating_sub(began) > ns(deadline_ms) {
            return (
                StateRun::hold(),
                Progress::TimedOut {
                    step: self.step,
                    event: format!(
                        "{} (the state's {deadline_ms} ms deadline passed)",
                        step.until
                    ),
                },
            );
        }
        (self.commands(f, &step.actions), Progress::Running)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use manyhands_basic_nodes::payload::Stamp;
    use manyhands_shared::program::Step;

    /// A state of one step waiting for contact (which never comes here), the step
    /// timing out at `timeout_ms`, the state overdue after `deadline_ms`.
    fn waiting(timeout_ms: u32, deadline_ms: u32) -> RobotState {
        RobotState {
            name: "approach".into(),
            origin: None,
            steps: vec![Step {
                priority: 0,
                actions: vec![Action::Wait],
                until: StopEvent::Contact,
                timeout_ms,
            }],
            expected_ms: 1_000,
            deadline_ms,
            needs_grip: false,
        }
    }

    fn frame_at(ms: u64) -> SensorFrame {
        SensorFrame {
            stamp: Stamp {
                tick: ms / 10,
                time_ns: ms * 1_000_000,
            },
            ..SensorFrame::default()
        }
    }

    /// Ticks every 10 ms from `from_ms` until something else than `Running`.
    fn run_until_news(r: &mut StateRun, from_ms: u64, to_ms: u64) -> (u64, Progress) {
        for t in (from_ms..=to_ms).step_by(10) {
            let (_, p) = r.tick(&frame_at(t));
            if p != Progress::Running {
                return (t, p);
            }
        }
        (to_ms, Progress::Running)
    }

    #[test]
    fn a_state_past_its_deadline_times_out_as_a_step_does() {
        // The step alone would wait 60 s; the state is overdue after 2 s.
        let mut r = StateRun::new(waiting(60_000, 2_000), Site::default());
        let (t, p) = run_until_news(&mut r, 1_000, 10_000);
        assert_eq!(t, 3_010, "overdue 2 s after its first tick");
        match p {
            Progress::TimedOut { step, event } => {
                assert_eq!(step, 0);
                assert_eq!(event, "contact (the state's 2000 ms deadline passed)");
            }
            other => panic!("timed out, got {other:?}"),
        }
    }

    #[test]
    fn a_held_state_keeps_its_deadline_clock_still() {
        let mut r = StateRun::new(waiting(60_000, 2_000), Site::default());
        assert_eq!(run_until_news(&mut r, 0, 1_500).1, Progress::Running);
        // Held for 5 s of robot time: not working time.
        r.pause(5_000_000_000);
        let (t, p) = run_until_news(&mut r, 6_500, 20_000);
        assert!(matches!(p, Progress::TimedOut { .. }), "{p:?}");
        assert_eq!(
            t, 7_010,
            "2 s of working time: 1.5 s before the hold, 0.5 s after"
        );
    }

    #[test]
    fn without_a_deadline_the_step_timeout_alone_counts() {
        let mut r = StateRun::new(waiting(3_000, 0), Site::default());
        let (t, p) = run_until_news(&mut r, 0, 10_000);
        assert_eq!(t, 3_010);
        assert_eq!(
            p,
            Progress::TimedOut {
                step: 0,
                event: "contact".into()
            }
        );
    }
}
