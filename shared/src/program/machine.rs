//! One robot's program: a state machine whose states are ordered steps of basic
//! behaviors, each step running until its stop event (the paper's Fig. 8).

use serde::{Deserialize, Serialize};

use crate::hand::Hand;

/// A basic behavior a robot can perform (the paper's §3.2.2: open/close gripper, lift
/// up/down, move forward/backward, turn, hold, push, support, wait). Several actions
/// in one step run at once.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, bincode::Encode, bincode::Decode)]
#[serde(tag = "behavior", rename_all = "snake_case")]
pub enum Action {
    /// Open the jaws to `opening_m`.
    OpenGripper {
        /// Target jaw opening, metres.
        opening_m: f32,
    },
    /// Close the jaws until they squeeze with `force_n`.
    CloseGripper {
        /// Commanded grasping force, newtons (at most the tool's limit).
        force_n: f32,
    },
    /// Move the lift axis to a height.
    LiftTo {
        /// Where to.
        target: LiftTarget,
    },
    /// Move the lift axis up (positive) or down (negative).
    Lift {
        /// Lift speed, m/s; negative lowers.
        speed_mps: f32,
        /// Follow the object's horizontal pull with the base while lifting (a flip
        /// pivots the object about its far edge, so the grasp must travel forward).
        comply: bool,
    },
    /// Drive the base straight, forward (positive) or backward (negative).
    Drive {
        /// Base speed, m/s.
        speed_mps: f32,
    },
    /// Turn the base in place.
    Turn {
        /// Yaw rate, rad/s, counter-clockwise positive.
        rate_radps: f32,
    },
    /// Keep everything where it is: base stopped, lift and grip held.
    Hold,
    /// Drive forward against the object, pressing with at most `force_n`.
    Push {
        /// Largest contact force to press with, newtons.
        force_n: f32,
        /// Approach speed, m/s.
        speed_mps: f32,
    },
    /// Hold the object against slipping: keep the grip, base braked, lift held.
    Support,
    /// Do nothing (the base stopped), until the step's event.
    Wait,
}

impl Action {
    /// Every number the behavior carries.
    pub fn numbers(&self) -> Vec<f32> {
        match self {
            Action::OpenGripper { opening_m } => vec![*opening_m],
            Action::CloseGripper { force_n } => vec![*force_n],
            Action::LiftTo {
                target: LiftTarget::Metres { m },
            } => vec![*m],
            Action::LiftTo {
                target: LiftTarget::GraspSite,
            } => vec![],
            Action::Lift { speed_mps, .. } | Action::Drive { speed_mps } => vec![*speed_mps],
            Action::Turn { rate_radps } => vec![*rate_radps],
            Action::Push { force_n, speed_mps } => vec![*force_n, *speed_mps],
            Action::Hold | Action::Support | Action::Wait => vec![],
        }
    }

    /// The behavior's name as the behavior library lists it.
    pub fn name(&self) -> &'static str {
        match self {
            Action::OpenGripper { .. } => "open_gripper",
            Action::LiftTo { .. } => "lift_to",
            Action::CloseGripper { .. } => "close_gripper",
            Action::Lift { speed_mps, .. } if *speed_mps < 0.0 => "lift_down",
            Action::Lift { .. } => "lift_up",
            Action::Drive { speed_mps } if *speed_mps < 0.0 => "move_backward",
            Action::Drive { .. } => "move_forward",
            Action::Turn { .. } => "turn",
            Action::Hold => "hold",
            Action::Push { .. } => "push",
            Action::Support => "support",
            Action::Wait => "wait",
        }
    }
}

/// A lift height a program can name.
#[derive(
    Debug, Clone, Copy, PartialEq, Serialize, Deserialize, bincode::Encode, bincode::Decode,
)]
#[serde(tag = "to", rename_all = "snake_case")]
pub enum LiftTarget {
    /// An absolute height above the lift's lowest position, metres.
    Metres {
        /// The height.
        m: f32,
    },
    /// The height of the object's grasp feature at this robot's site. The gloves
    /// measure no absolute position, so this is deployment knowledge (the paper
    /// assumes "the position of the robots with reference to the object is known"):
    /// each agent is told its site's grasp height when it starts.
    GraspSite,
}

/// A robot sensor a stop event can watch (each is a basic node of the robot).
#[derive(
    Debug,
    Clone,
    Copy,
    PartialEq,
    Eq,
    Hash,
    Serialize,
    Deserialize,
    bincode::Encode,
    bincode::Decode,
)]
#[serde(rename_all = "snake_case")]
pub enum Sensor {
    /// Jaw force, newtons.
    JawForce,
    /// Jaw opening, metres.
    JawOpening,
    /// Lift height above its lowest position, metres.
    LiftHeight,
    /// Distance travelled by the base (odometry), metres.
    Travelled,
    /// Forward distance ray, metres.
    Distance,
    /// Horizontal load on the tool along the robot's forward axis, newtons.
    Load,
    /// Force the lift's motor exerts to hold the carriage and what it carries,
    /// newtons (drops when the floor takes an object's weight).
    LiftLoad,
}

/// Comparison of a stop event.
#[derive(
    Debug,
    Clone,
    Copy,
    PartialEq,
    Eq,
    Hash,
    Serialize,
    Deserialize,
    bincode::Encode,
    bincode::Decode,
)]
#[serde(rename_all = "snake_case")]
pub enum Cmp {
    /// At or above.
    AtLeast,
    /// At or below.
    AtMost,
}

/// When a step ends (the paper's events: contact, value; plus force, distance, timeout).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, bincode::Encode, bincode::Decode)]
#[serde(tag = "event", rename_all = "snake_case")]
pub enum StopEvent {
    /// The jaws touch something (the object or the environment).
    Contact,
    /// A sensor reaches a value.
    Value {
        /// Which sensor.
        sensor: Sensor,
        /// Which way.
        cmp: Cmp,
        /// The threshold, in the sensor's unit.
        value: f32,
    },
    /// The jaw force rises to at least `newtons`.
    ForceAbove {
        /// Threshold, newtons.
        newtons: f32,
    },
    /// The jaw force falls to at most `newtons`.
    ForceBelow {
        /// Threshold, newtons.
        newtons: f32,
    },
    /// The forward ray sees something within `metres`.
    Distance {
        /// Threshold, metres.
        metres: f32,
    },
    /// A sensor has changed by `by` since the step began (positive: risen by at
    /// least `by`; negative: fallen by at least `-by`).
    Changed {
        /// Which sensor.
        sensor: Sensor,
        /// Signed change, in the sensor's unit.
        by: f32,
    },
    /// Every positioning action of the step (`lift_to`, `open_gripper`) has reached
    /// its target.
    Reached,
    /// A time has passed since the step began (simulated or robot time).
    Timeout {
        /// Duration, milliseconds.
        ms: u32,
    },
    /// A sensor has stayed within `within` of one value for `ms`: what it drives has
    /// stopped moving (a rise blocked by the object's own geometry).
    Stalled {
        /// Which sensor.
        sensor: Sensor,
        /// Band, in the sensor's unit.
        within: f32,
        /// How long, milliseconds.
        ms: u32,
    },
    /// Any of these events (the first to fire ends the step).
    AnyOf {
        /// The events.
        events: Vec<StopEvent>,
    },
}

impl Sensor {
    /// The sensor's name and unit, as stop events are written.
    pub fn name_and_unit(self) -> (&'static str, &'static str) {
        match self {
            Sensor::JawForce => ("jaw_force", "N"),
            Sensor::JawOpening => ("jaw_opening", "m"),
            Sensor::LiftHeight => ("lift_height", "m"),
            Sensor::Travelled => ("travelled", "m"),
            Sensor::Distance => ("distance", "m"),
            Sensor::Load => ("load", "N"),
            Sensor::LiftLoad => ("lift_load", "N"),
        }
    }
}

impl std::fmt::Display for StopEvent {
    /// In words with units: `jaw_force ≥ 12 N`, `lift_height changed by +0.05 m`.
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            StopEvent::Contact => f.write_str("contact"),
            StopEvent::Value { sensor, cmp, value } => {
                let (n, u) = sensor.name_and_unit();
                let op = match cmp {
                    Cmp::AtLeast => "≥",
                    Cmp::AtMost => "≤",
                };
                write!(f, "{n} {op} {value} {u}")
            }
            StopEvent::ForceAbove { newtons } => write!(f, "jaw_force ≥ {newtons} N"),
            StopEvent::ForceBelow { newtons } => write!(f, "jaw_force ≤ {newtons} N"),
            StopEvent::Distance { metres } => write!(f, "distance ≤ {metres} m"),
            StopEvent::Changed { sensor, by } => {
                let (n, u) = sensor.name_and_unit();
                write!(f, "{n} changed by {by:+} {u}")
            }
            StopEvent::Reached => f.write_str("targets reached"),
            StopEvent::Timeout { ms } => write!(f, "{ms} ms passed"),
            StopEvent::Stalled { sensor, within, ms } => {
                let (n, u) = sensor.name_and_unit();
                write!(f, "{n} steady within {within} {u} for {ms} ms")
            }
            StopEvent::AnyOf { events } => {
                let parts: Vec<String> = events.iter().map(|e| e.to_string()).collect();
                write!(f, "any of ({})", parts.join("; "))
            }
        }
    }
}

impl StopEvent {
    /// Every number the event compares with (those of its alternatives too).
    pub fn numbers(&self) -> Vec<f32> {
        match self {
            StopEvent::Value { value: x, .. }
            | StopEvent::ForceAbove { newtons: x }
            | StopEvent::ForceBelow { newtons: x }
            | StopEvent::Distance { metres: x }
            | StopEvent::Changed { by: x, .. }
            | StopEvent::Stalled { within: x, .. } => vec![*x],
            StopEvent::AnyOf { events } => events.iter().flat_map(StopEvent::numbers).collect(),
            StopEvent::Contact | StopEvent::Reached | StopEvent::Timeout { .. } => vec![],
        }
    }

    /// The sensors the event watches (none for contact, reached and timeout).
    pub fn sensors(&self) -> Vec<Sensor> {
        match self {
            StopEvent::Value { sensor, .. }
            | StopEvent::Changed { sensor, .. }
            | StopEvent::Stalled { sensor, .. } => vec![*sensor],
            StopEvent::ForceAbove { .. } | StopEvent::ForceBelow { .. } => vec![Sensor::JawForce],
            StopEvent::Distance { .. } => vec![Sensor::Distance],
            StopEvent::Contact | StopEvent::Reached | StopEvent::Timeout { .. } => Vec::new(),
            StopEvent::AnyOf { events } => events.iter().flat_map(StopEvent::sensors).collect(),
        }
    }
}

/// One step of a state: actions run together until the stop event; steps run in
/// priority order (the order they were added, as the paper's mapping GUI does).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, bincode::Encode, bincode::Decode)]
pub struct Step {
    /// Order within the state; lower runs first.
    pub priority: u8,
    /// What the robot does during the step.
    pub actions: Vec<Action>,
    /// When the step ends.
    pub until: StopEvent,
    /// The step fails if its event has not fired by then, milliseconds.
    pub timeout_ms: u32,
}

/// Where a robot state came from in the demonstration.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, bincode::Encode, bincode::Decode)]
pub struct StateOrigin {
    /// The hand whose state this robot replicates.
    pub hand: Hand,
    /// The demonstrated state's name.
    pub name: String,
    /// Demonstrated start, ms.
    pub start_ms: f64,
    /// Demonstrated end, ms.
    pub end_ms: f64,
}

/// One state of a robot's program.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, bincode::Encode, bincode::Decode)]
pub struct RobotState {
    /// The state's name (the demonstration's, or the teacher's for added states).
    pub name: String,
    /// The demonstrated state it replicates; `None` for a state the allocator added
    /// (a support robot's approach and hold).
    pub origin: Option<StateOrigin>,
    /// The steps, in priority order.
    pub steps: Vec<Step>,
    /// Expected duration, ms of robot time (from the demonstration, scaled).
    pub expected_ms: u32,
    /// The state is overdue after this long, ms of robot time (working time: a held
    /// robot's clock stands still): the agent reports a fault, as for a step that
    /// times out. No step's timeout is later. 0: no deadline of the state's own
    /// (its steps' timeouts alone; timed test programs).
    pub deadline_ms: u32,
    /// The state starts with the object already in the robot's jaws. A robot that
    /// takes over another's work must replay from the last state where this is false.
    pub needs_grip: bool,
}

/// A robot's whole program: its states, run in order. A robot has no transitions
/// of its own to choose: each state begins when the master authorizes it (the
/// coordination net, built from this order and the synchronisations, says when),
/// completing the last one finishes the program, and a step or state that times
/// out is a fault the master decides on.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, bincode::Encode, bincode::Decode)]
pub struct StateMachine {
    /// The robot it runs on.
    pub robot: String,
    /// The states, in order; the first is initial.
    pub states: Vec<RobotState>,
}

impl StateMachine {
    /// The machine of `robot` running `states` in order.
    pub fn linear(robot: String, states: Vec<RobotState>) -> StateMachine {
        StateMachine { robot, states }
    }

    /// A linear machine of named states without steps or timing: all the coordination
    /// net is built from (its states' names and order). For net tests and generators;
    /// a program needs real steps (`verify` refuses a state without any).
    pub fn outline<S: AsRef<str>>(robot: String, names: &[S]) -> StateMachine {
        let states = names
            .iter()
            .map(|n| RobotState {
                name: n.as_ref().to_string(),
                origin: None,
                steps: vec![],
                expected_ms: 0,
                deadline_ms: 0,
                needs_grip: false,
            })
            .collect();
        StateMachine::linear(robot, states)
    }

    /// Index of the state named `name`.
    pub fn index_of(&self, name: &str) -> Option<usize> {
        self.states.iter().position(|s| s.name == name)
    }
}
